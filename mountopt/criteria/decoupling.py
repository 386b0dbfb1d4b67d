"""Decoupling: the tracked modes' energy fractions in their own directions (the paper's F1,
Eq. 41), optionally weighted per mode.

    F1 = sum_j w_j (1 - E_j),   E_j = phi_j[r_j] (M phi_j)[r_j]

with m tracked modes, phi_j mass-normalized, r_j the DOF of mode j's direction and w_j = 1
unless `weights` gives it: with every weight 1 this is the paper's `m - sum_j E_j`, and F1 = 0
is a fully decoupled system. In the objective it enters as `w F1 / F1_0`, normalized by its
value at the initial design. In the file: `objective.decoupling: {weight: 1.0}` (the default),
or `{weight: 1, weights: {rz: 2, z: 2}}`. The weights are NLP parameters, so one NLP serves any
weights.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import casadi as ca
import numpy as np
from pydantic import Field

from ..errors import InputError
from ..schema.fields import NonNegativeNumber, StrictModel
from .base import (
    BatchCheck,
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


class DecouplingIn(StrictModel):
    weight: NonNegativeNumber = 1.0
    weights: dict[str, NonNegativeNumber] = Field(default_factory=dict)


@dataclass(frozen=True)
class Decoupling(Criterion):
    weight: float = 1.0
    weights: tuple[tuple[str, float], ...] = ()  # (direction, w_j) where not 1

    key: ClassVar[str] = "decoupling"
    section: ClassVar[Section] = Section.OBJECTIVE
    block: ClassVar[Any] = DecouplingIn
    default: ClassVar[Any] = DecouplingIn()

    @classmethod
    def from_block(cls, block: DecouplingIn, context: Conversion) -> Decoupling:
        errors = context.direction_errors(block.weights, within=("weights",))
        if errors:
            raise InputError(errors)
        return cls(block.weight, tuple(block.weights.items()))

    def weighs(self, modes: int) -> bool:
        """A weight above 0, and some mode's own weight above 0 (those not given are 1)."""
        given = [w for _, w in self.weights]
        return self.weight > 0 and (len(given) < modes or any(w > 0 for w in given))

    def mode_weights(self, directions: tuple[str, ...]) -> np.ndarray:
        """w_j of each tracked direction, in the tracking's order."""
        given = dict(self.weights)
        return np.array([given.get(d, 1.0) for d in directions])

    @staticmethod
    def symbolic(structure: Any, model: SymbolicModel, data: Data) -> Terms:
        weights = data("mode_weights", model.energy.numel())
        # sum(w) - w'E rather than w'(1 - E): with every w_j = 1 each product is exact and the
        # sums run in the same order, so F1 is bitwise `m - sum(E)`, the unweighted form.
        f1 = ca.sum1(weights) - ca.dot(weights, model.energy)
        objective = data("weight") * f1 / data("initial")
        return Terms(objective=objective, outputs={"F1": f1})

    def numeric(self, setup: Setup) -> Numbers:
        initial = self.check(setup.initial, setup).value
        data = {
            "weight": self.weight,
            "initial": max(initial, 1e-12),
            "mode_weights": self.mode_weights(setup.tracking.directions),
        }
        return Numbers(data=data)

    def check(self, analysis, setup: Setup) -> Check:
        count = len(analysis.modes)
        weights = self.mode_weights(analysis.tracking.directions)
        label = f"F1 = {count} - sum of the {count} decoupling rates"
        if np.any(weights != 1.0):
            given = ", ".join(f"{d} {w:g}" for d, w in self.weights)
            label = f"F1 = sum of w_j (1 - rate_j) over the {count} modes (w: {given}; else 1)"
        return Check(
            key=self.key,
            section=self.section,
            label=label,
            value=float(weights.sum() - (weights * analysis.rates).sum()),
            unit="",
        )

    def batch_check(self, batch, setup: Setup) -> BatchCheck:
        weights = np.asarray(self.mode_weights(setup.tracking.directions), float)
        values = (weights * (1.0 - batch.rates)).sum(axis=1)  # the weighted F1, per design
        return BatchCheck(self.key, self.section, values, np.zeros(len(values)))
