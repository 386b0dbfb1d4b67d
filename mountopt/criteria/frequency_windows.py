"""Frequency windows: a band of its own for chosen tracked modes.

    lo_j <= f_j <= hi_j   for each mode j given a window

In the file: `constraints.frequency_windows_hz: {rz: [8, 12]}`, keyed by tracked direction.
Each window must lie inside the global band (`frequency_band_hz`) when there is one. The
frequencies are plain NLP variables, so each window becomes their bounds, and where the band
bounds the same frequency the tighter bound holds.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated, Any, ClassVar

import numpy as np

from ..errors import InputError
from ..schema.fields import vector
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
    labelled,
)

Window = Annotated[tuple[float, float], vector(2, minimum=0.0)]


def _window_error(direction: str, window: tuple[float, float], band: Band | None) -> str | None:
    lower, upper = window
    if lower >= upper:
        return f"the lower edge {lower:g} Hz must lie below the upper {upper:g} Hz"
    if band is not None and (lower < band.lower_hz or upper > band.upper_hz):
        return (
            f"the window {lower:g}-{upper:g} Hz of mode {direction} must lie inside the "
            f"frequency band {band.lower_hz:g}-{band.upper_hz:g} Hz "
            "(optimization.constraints.frequency_band_hz)"
        )
    return None


@dataclass(frozen=True)
class FrequencyWindows(Criterion):
    windows: tuple[tuple[str, float, float], ...]  # (direction, lower Hz, upper Hz)

    key: ClassVar[str] = "frequency_windows_hz"
    section: ClassVar[Section] = Section.CONSTRAINT
    block: ClassVar[Any] = dict[str, Window] | None
    default: ClassVar[Any] = None

    @classmethod
    def from_block(
        cls, block: dict[str, tuple[float, float]] | None, context: Conversion
    ) -> FrequencyWindows | None:
        if not block:
            return None
        errors = context.direction_errors(block)
        band = next((c for c in context.criteria if isinstance(c, Band)), None)
        for direction, window in block.items():
            if direction in context.tracked and (problem := _window_error(direction, window, band)):
                errors.append(context.error((direction,), problem))
        if errors:
            raise InputError(errors)
        ordered = [d for d in context.tracked if d in block]
        return cls(tuple((d, *block[d]) for d in ordered))

    def structure(self, setup: Setup) -> tuple[int, ...]:
        """The tracked slots that have a window."""
        directions = setup.tracking.directions
        return tuple(directions.index(d) for d, _, _ in self.windows)

    @staticmethod
    def symbolic(structure: tuple[int, ...], model: SymbolicModel, data: Data) -> Terms:
        directions = model.tracking.directions
        labels = labelled("window", [directions[j] for j in structure])
        block = Block("windows", model.frequencies[list(structure)], labels, unit="Hz")
        return Terms(inequalities=(block,))

    @property
    def edges(self) -> tuple[np.ndarray, np.ndarray]:
        """The windows' lower and upper edges (Hz), in tracking order."""
        return np.array([w[1] for w in self.windows]), np.array([w[2] for w in self.windows])

    def numeric(self, setup: Setup) -> Numbers:
        return Numbers(bounds={"windows": self.edges})

    def batch_check(self, batch, setup: Setup) -> BatchCheck:
        frequencies = batch.frequencies_hz[:, list(self.structure(setup))]
        lower, upper = self.edges
        return BatchCheck.of_margins(self, np.minimum(frequencies - lower, upper - frequencies))

    def check(self, analysis, setup: Setup) -> Check:
        frequencies = analysis.frequencies_hz[list(self.structure(setup))]
        lower, upper = self.edges
        margins = np.minimum(frequencies - lower, upper - frequencies)
        worst = int(np.argmin(margins))
        direction, lo, hi = self.windows[worst]
        return Check(
            key=self.key,
            section=self.section,
            label="frequency windows "
            + ", ".join(f"{d} {a:g}-{b:g}" for d, a, b in self.windows)
            + " Hz",
            value=float(margins[worst]),
            unit="Hz",
            violation=max(0.0, -float(margins[worst])),
            detail=f"closest to an edge: mode {direction} at {frequencies[worst]:.4f} Hz "
            f"(window {lo:g}-{hi:g})",
        )
