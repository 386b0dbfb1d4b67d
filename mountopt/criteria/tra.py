"""The elastic torque axis against the torque roll axis: two constraints.

With the powertrain free and every other body held, the static response to a unit crank
torque is `[u; theta] = K_s^-1 [0; c]` (a variable held by its residual, see `statics`); the
TRA is `tra = I^-1 c / |I^-1 c|` (a number of the problem: the inertia is not designed).

- `tra_angle_deg: A`: the eTRA within A degrees of the TRA, `arccos |tra . etra| <= A`,
  written smoothly as `s (sin^2 angle - sin^2 A) + A <= A`, `sin^2 angle = |tra x theta|^2 /
  |theta|^2`, with `s = 1 / sin 2A` per degree: the row equals the angle at the limit and has
  its slope (1 per degree) there, so that the solver's tolerance and its multiplier are in
  degrees;
- `tra_offset_mm: L`: the eTRA line within L of the CG, `|theta x u| / |theta|^2 <= L`,
  written as `|r|^2 / 2L + L / 2 <= L` with `r = theta x u / |theta|^2` in mm (again equal
  to the offset, and of its slope, at the limit).

theta is never 0 (`theta . c = [u; theta]' K_s [u; theta] > 0`), so both are smooth. Both
need `powertrain: {body, crank_axis}` and the powertrain free in all six DOFs.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated, Any, ClassVar

import casadi as ca
import numpy as np
from pydantic import Field

from ..analysis.tra import (
    CRANK_AXIS_FIELD,
    ElasticAxis,
    elastic_axis,
    misalignment_deg,
    powertrain_rows,
    torque_roll_axis,
)
from ..errors import InputError
from ..problem import DIRECTIONS
from ..schema.fields import PositiveNumber
from ..units import DEGREE, MM, to_mm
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
from .statics import amplitude, held_response, scaled


def require_tra(context: Conversion) -> None:
    """The errors of a TRA criterion without a crank axis or a fully free powertrain."""
    errors = []
    if context.crank_axis is None:
        errors.append(
            context.error(
                (),
                f"needs {CRANK_AXIS_FIELD}: write `powertrain: {{body: {context.powertrain}, "
                "crank_axis: [x, y, z]}`",
            )
        )
    held = [d for d in DIRECTIONS if d not in context.free.get(context.powertrain, ())]
    if held:
        errors.append(
            context.error(
                (),
                f"needs every DOF of '{context.powertrain}' free; variant '{context.variant}' "
                f"holds {', '.join(held)}",
            )
        )
    if errors:
        raise InputError(errors)


def fraction_check(
    criterion: Criterion, label: str, value: float, limit: float, detail: str
) -> Check:
    """A limit's margin as a fraction of it, `1 - value / limit`: a solver's tolerance is
    relative to the size of what it holds (a design on its bounds within 1e-8 of the span
    moves a 60 mm offset by about 1e-6 mm)."""
    margin = 1.0 - value / limit
    return Check(
        criterion.key,
        criterion.section,
        f"{label}: 1 - value / limit",
        margin,
        "",
        violation=max(0.0, -margin),
        detail=detail,
    )


def problem_tra(setup: Setup) -> np.ndarray:
    body = setup.problem.body(setup.problem.powertrain)
    return torque_roll_axis(body.inertia_tensor(), np.asarray(setup.problem.crank_axis))


def _block(matrix: np.ndarray, rows: list[int]) -> np.ndarray:
    return matrix[np.ix_(rows, rows)]


@dataclass(frozen=True)
class _ElasticAxisCriterion(Criterion):
    """The eTRA response as variables, shared by the angle and the offset."""

    def structure(self, setup: Setup) -> tuple[int, ...]:
        return tuple(powertrain_rows(setup.system, f"optimization.constraints.{self.key}"))

    @classmethod
    def etra(cls, rows: tuple[int, ...], model: SymbolicModel, data: Data):
        """u and theta (up to one positive factor) of the unit crank torque."""
        rows = list(rows)
        crank = data("crank", 3)
        held = held_response(
            model,
            f"{cls.key}_etra",
            model.static_stiffness[rows, rows],
            model.dof_scale[rows],
            ca.vertcat(ca.DM.zeros(3), crank),
            data("amplitude"),
            tuple(model.dof_labels[k] for k in rows),
        )
        return held, held.response[:3], held.response[3:]

    def _response(self, setup: Setup, matrices) -> np.ndarray:
        axis = self.axis_of(matrices, setup)
        return np.r_[axis.translation, axis.rotation]

    def etra_numbers(self, setup: Setup) -> dict[str, Any]:
        rows = list(self.structure(setup))
        response = self._response(setup, setup.initial.matrices)
        return {
            "crank": np.asarray(setup.problem.crank_axis, float),
            "amplitude": amplitude(response, setup.dof_scale[rows]),
        }

    def initial(self, analysis, setup: Setup) -> dict[str, np.ndarray]:
        rows = list(self.structure(setup))
        size = self.etra_numbers(setup)["amplitude"]
        response = self._response(setup, analysis.matrices)
        return {f"{self.key}_etra": scaled(response, setup.dof_scale[rows], size)}

    def batch_axes(self, batch, setup: Setup) -> tuple[np.ndarray, np.ndarray]:
        """u and theta (N, 3 each) of the unit crank torque at every design of the batch."""
        rows = list(self.structure(setup))
        stiffness = batch.statics.static_stiffness[:, rows][:, :, rows]
        torque = np.r_[np.zeros(3), np.asarray(setup.problem.crank_axis, float)]
        response = np.linalg.solve(stiffness, np.broadcast_to(torque, (len(batch), 6))[..., None])
        return response[:, :3, 0], response[:, 3:, 0]

    def axis_of(self, matrices, setup: Setup) -> ElasticAxis:
        rows = list(self.structure(setup))
        return elastic_axis(
            _block(matrices.static_stiffness, rows), np.asarray(setup.problem.crank_axis)
        )


@dataclass(frozen=True)
class TraAngle(_ElasticAxisCriterion):
    max_deg: float = 0.0

    key: ClassVar[str] = "tra_angle_deg"
    section: ClassVar[Section] = Section.CONSTRAINT
    block: ClassVar[Any] = Annotated[PositiveNumber, Field(lt=90)] | None
    default: ClassVar[Any] = None

    @classmethod
    def from_block(cls, block: float | None, context: Conversion) -> TraAngle | None:
        if block is None:
            return None
        require_tra(context)
        return cls(block)

    @staticmethod
    def symbolic(structure: tuple[int, ...], model: SymbolicModel, data: Data) -> Terms:
        held, _, theta = TraAngle.etra(structure, model, data)
        normal = ca.cross(data("tra", 3), theta)
        angle = data("scale") * ca.dot(normal, normal) / ca.dot(theta, theta) + data("shift")
        return Terms(
            variables=(held.variables,),
            equalities=(held.residuals,),
            inequalities=(Block("tra_angle", angle, ("tra_angle_deg",), "deg"),),
            outputs={"angle": angle},
        )

    def numeric(self, setup: Setup) -> Numbers:
        limit = self.max_deg * DEGREE
        scale = 1.0 / (DEGREE * np.sin(2 * limit))  # slope 1 per degree at the limit
        data = {
            **self.etra_numbers(setup),
            "tra": problem_tra(setup),
            "scale": scale,
            "shift": self.max_deg - scale * np.sin(limit) ** 2,  # the limit's own value there
        }
        return Numbers(data=data, bounds={"tra_angle": (-np.inf, self.max_deg)})

    def batch_check(self, batch, setup: Setup) -> BatchCheck:
        _, theta = self.batch_axes(batch, setup)
        tra = problem_tra(setup)
        cosine = np.abs(theta @ tra) / (np.linalg.norm(theta, axis=1) * np.linalg.norm(tra))
        angle = np.degrees(np.arccos(np.minimum(cosine, 1.0)))
        return BatchCheck.of_margins(self, (1.0 - angle / self.max_deg)[:, None])

    def check(self, analysis, setup: Setup) -> Check:
        angle = misalignment_deg(
            problem_tra(setup), self.axis_of(analysis.matrices, setup).direction
        )
        return fraction_check(
            self,
            f"eTRA within {self.max_deg:g} deg of the TRA",
            angle,
            self.max_deg,
            f"angle {angle:.4g} deg",
        )


@dataclass(frozen=True)
class TraOffset(_ElasticAxisCriterion):
    max_m: float = 0.0

    key: ClassVar[str] = "tra_offset_mm"
    section: ClassVar[Section] = Section.CONSTRAINT
    block: ClassVar[Any] = PositiveNumber | None
    default: ClassVar[Any] = None

    @classmethod
    def from_block(cls, block: float | None, context: Conversion) -> TraOffset | None:
        if block is None:
            return None
        require_tra(context)
        return cls(block * MM)

    @staticmethod
    def symbolic(structure: tuple[int, ...], model: SymbolicModel, data: Data) -> Terms:
        held, u, theta = TraOffset.etra(structure, model, data)
        offset = ca.cross(theta, u) / ca.dot(theta, theta) / MM
        distance = data("scale") * ca.dot(offset, offset) + data("shift")
        return Terms(
            variables=(held.variables,),
            equalities=(held.residuals,),
            inequalities=(Block("tra_offset", distance, ("tra_offset_mm",), "mm"),),
            outputs={"offset": distance},
        )

    def numeric(self, setup: Setup) -> Numbers:
        limit = float(to_mm(self.max_m))
        scale = 1.0 / (2 * limit)  # slope 1 per mm at the limit
        data = {**self.etra_numbers(setup), "scale": scale, "shift": limit / 2}
        return Numbers(data=data, bounds={"tra_offset": (-np.inf, limit)})

    def batch_check(self, batch, setup: Setup) -> BatchCheck:
        u, theta = self.batch_axes(batch, setup)
        offset = np.cross(theta, u) / np.einsum("si,si->s", theta, theta)[:, None]
        distance = to_mm(np.linalg.norm(offset, axis=1))
        return BatchCheck.of_margins(self, (1.0 - distance / float(to_mm(self.max_m)))[:, None])

    def check(self, analysis, setup: Setup) -> Check:
        offset = float(to_mm(np.linalg.norm(self.axis_of(analysis.matrices, setup).offset)))
        limit = float(to_mm(self.max_m))
        return fraction_check(
            self, f"eTRA within {limit:g} mm of the CG", offset, limit, f"offset {offset:.4g} mm"
        )
