"""The TRA-eigenvector residual: how far the rigid rotation about the TRA is from a mode of the
powertrain on a held base (every other body held, as for the eTRA).

    R = sqrt(r' M^-1 r / f' M^-1 f),   f = K q_T,   r = f - rho M q_T,
    q_T = [0; tra],   rho = q_T' K q_T / q_T' M q_T

over the powertrain's six CG coordinates, with the dynamic stiffness K (the modes' stiffness).
The M^-1 norm gives the force and moment rows one unit and does not depend on the axes (a
diagonal weight such as diag(M)^-1 would: the inertia's diagonal turns with the frame).
R = 0 exactly when the TRA rotation is a mode. In the objective it enters as `w R^2 / R_0^2`
(the square is smooth where R = 0). In the file: `optimization.objective.tra: {weight: w}`;
with weight 0, R is reported but not optimized. Needs `powertrain: {body, crank_axis}`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import casadi as ca
import numpy as np

from ..analysis.tra import powertrain_rows, tra_residual
from ..schema.fields import NonNegativeNumber, StrictModel
from .base import Check, Conversion, Criterion, Data, Numbers, Section, Setup, SymbolicModel, Terms
from .tra import problem_tra, require_tra


class TraIn(StrictModel):
    weight: NonNegativeNumber = 0.0


@dataclass(frozen=True)
class TraResidual(Criterion):
    weight: float = 0.0

    key: ClassVar[str] = "tra"
    section: ClassVar[Section] = Section.OBJECTIVE
    block: ClassVar[Any] = TraIn | None
    default: ClassVar[Any] = None

    @classmethod
    def from_block(cls, block: TraIn | None, context: Conversion) -> TraResidual | None:
        if block is None:
            return None
        require_tra(context)
        return cls(block.weight)

    def structure(self, setup: Setup) -> tuple[int, ...] | None:
        if self.weight == 0:
            return None
        return tuple(powertrain_rows(setup.system, "optimization.objective.tra"))

    @staticmethod
    def symbolic(structure: tuple[int, ...] | None, model: SymbolicModel, data: Data) -> Terms:
        if structure is None:
            return Terms()
        rows = list(structure)
        stiffness, mass = model.stiffness[rows, rows], model.mass[rows, rows]
        inverse = ca.reshape(data("mass_inverse", 36), 6, 6)  # M is no design variable
        shape = ca.vertcat(ca.DM.zeros(3), data("tra", 3))
        force, momentum = stiffness @ shape, mass @ shape
        rho = ca.dot(shape, force) / ca.dot(shape, momentum)
        residual = force - rho * momentum
        squared = ca.dot(residual, inverse @ residual) / ca.dot(force, inverse @ force)
        return Terms(
            objective=data("weight") * squared / data("initial"),
            outputs={"residual": ca.sqrt(squared)},
        )

    def _residual(self, analysis, setup: Setup) -> float:
        rows = powertrain_rows(setup.system, "optimization.objective.tra")
        block = np.ix_(rows, rows)
        matrices = analysis.matrices
        return tra_residual(matrices.stiffness[block], matrices.mass[block], problem_tra(setup))

    def numeric(self, setup: Setup) -> Numbers:
        if self.weight == 0:
            return Numbers()
        rows = powertrain_rows(setup.system, "optimization.objective.tra")
        mass = setup.initial.matrices.mass[np.ix_(rows, rows)]
        return Numbers(
            data={
                "mass_inverse": np.linalg.inv(mass).ravel(order="F"),
                "tra": problem_tra(setup),
                "weight": self.weight,
                "initial": max(self._residual(setup.initial, setup) ** 2, 1e-12),
            }
        )

    def check(self, analysis, setup: Setup) -> Check:
        return Check(
            self.key,
            self.section,
            "TRA-eigenvector residual sqrt(r' M^-1 r / f' M^-1 f)",
            self._residual(analysis, setup),
            "",
        )
