"""Separation: neighbouring tracked modes at least a minimum apart.

    f_b - f_a >= s   for each pair (a, b) of neighbours in a fixed order

The order is the modes' frequency order at the start of the solve, or `mode_order` where the
file fixes one. A design is checked in its own frequency order (or `mode_order`), which the
NLP's rows keep wherever they hold. The order is data, not structure: row k of the NLP's
separation block is `P_k f >= s`, with the pair matrix P (row k: -1 at the k-th pair's lower
mode, +1 at its upper one) an NLP parameter. So one NLP, and one solver, serve every order,
and a search that starts in many orders builds its solver once. In the file:
`constraints.min_separation_hz: 1.0` (default 1.0; `null` for none) and, optionally,
`constraints.mode_order: [x, rx, z, y, rz, ry]`.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import pairwise
from typing import Any, ClassVar

import casadi as ca
import numpy as np

from ..schema.fields import NonNegativeNumber
from .band import Band
from .base import (
    BatchCheck,
    Block,
    Check,
    Conversion,
    Criterion,
    Data,
    Numbers,
    Section,
    Setup,
    SymbolicModel,
    Terms,
)


@dataclass(frozen=True)
class Separation(Criterion):
    min_hz: float

    key: ClassVar[str] = "min_separation_hz"
    section: ClassVar[Section] = Section.CONSTRAINT
    block: ClassVar[Any] = NonNegativeNumber | None
    default: ClassVar[Any] = 1.0

    @classmethod
    def from_block(cls, block: float | None, context: Conversion) -> Separation | None:
        return None if block is None else cls(block)

    def pairs(self, setup: Setup) -> tuple[tuple[int, int], ...]:
        """The neighbour pairs (slots a, b with f_b >= f_a + s) in the tracking order."""
        order = setup.start_order
        if setup.settings.mode_order:
            directions = setup.tracking.directions
            order = tuple(directions.index(d) for d in setup.settings.mode_order)
        return tuple(pairwise(order))

    @staticmethod
    def symbolic(structure: Any, model: SymbolicModel, data: Data) -> Terms:
        f = model.frequencies
        m = f.numel()
        if m < 2:
            return Terms()
        pairs = ca.reshape(data("pairs", (m - 1) * m), m - 1, m)  # column-major, as numeric
        labels = tuple(f"separation[{k + 1}]" for k in range(m - 1))
        return Terms(inequalities=(Block("separation", pairs @ f, labels, unit="Hz"),))

    def numeric(self, setup: Setup) -> Numbers:
        count = len(setup.tracking)
        if count < 2:
            return Numbers()
        matrix = np.zeros((count - 1, count))
        for k, (a, b) in enumerate(self.pairs(setup)):
            matrix[k, a], matrix[k, b] = -1.0, 1.0
        bounds = (np.full(count - 1, self.min_hz), np.full(count - 1, np.inf))
        return Numbers(data={"pairs": matrix.ravel(order="F")}, bounds={"separation": bounds})

    def explain_infeasible(self, settings, modes: int) -> str | None:
        band = settings.criterion(Band)
        if band is None or modes < 2:
            return None
        needed = (modes - 1) * self.min_hz
        if band.upper_hz - band.lower_hz >= needed:
            return None
        return (
            f"the band {band.lower_hz:g}-{band.upper_hz:g} Hz cannot hold {modes} modes "
            f"{self.min_hz:g} Hz apart (that needs {needed:g} Hz)"
        )

    def batch_check(self, batch, setup: Setup) -> BatchCheck:
        frequencies = batch.frequencies_hz
        if len(setup.start_order) < 2:  # as `check`: no quantity, nothing violated
            empty = np.full(len(batch), np.nan)
            return BatchCheck(self.key, self.section, empty, np.zeros(len(batch)))
        if setup.settings.mode_order:
            lower, upper = (list(side) for side in zip(*self.pairs(setup), strict=True))
            gaps = frequencies[:, upper] - frequencies[:, lower]
        else:
            gaps = np.diff(np.sort(frequencies, axis=1), axis=1)
        return BatchCheck.of_margins(self, gaps - self.min_hz)

    def check(self, analysis, setup: Setup) -> Check:
        frequencies = analysis.frequencies_hz
        label = f"separation >= {self.min_hz:g} Hz"
        if len(setup.start_order) < 2:
            return Check(self.key, self.section, label, None, "Hz")
        pairs = self.checked_pairs(setup, frequencies)
        margins = [frequencies[b] - frequencies[a] - self.min_hz for a, b in pairs]
        worst = int(np.argmin(margins))
        a, b = pairs[worst]
        directions = analysis.tracking.directions
        return Check(
            key=self.key,
            section=self.section,
            label=label,
            value=float(margins[worst]),
            unit="Hz",
            violation=max(0.0, -float(margins[worst])),
            detail=f"closest pair: {directions[a]} - {directions[b]}, "
            f"{frequencies[b] - frequencies[a]:.4f} Hz apart",
        )

    def checked_pairs(self, setup: Setup, frequencies: np.ndarray) -> tuple[tuple[int, int], ...]:
        """The pairs a design is checked on: the file's `mode_order`, else the design's own
        frequency order. Without a fixed order the requirement is that neighbours lie `s`
        apart whichever mode is which, so a design whose labels swap (a part as built, a
        sample of the tolerances) is judged by its frequencies alone. At a feasible point
        of the NLP the two agree: its rows keep the start order."""
        if setup.settings.mode_order:
            return self.pairs(setup)
        return tuple(pairwise(int(j) for j in np.argsort(frequencies, kind="stable")))
