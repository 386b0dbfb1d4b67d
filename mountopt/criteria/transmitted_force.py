"""Transmitted force: what the engine mounts pass to the body over an excitation's speed range.

At each point k of the excitation's grid (`points` speeds over its rpm range; one point for a
single-frequency excitation) the chosen elements pass the forces
`F_ik = (K'_i(f_k) + i K''_i(f_k)) (u_A - u_B)` to their second bodies, and

    |F_k|^2 = sum over the chosen elements i and x, y, z of |F_ik|^2

(the root-sum-square over the elements). The measure is

- `peak`: max_k |F_k|. The maximum is not smooth, so the NLP holds it in an epigraph
  variable: minimize t subject to `t >= |F_k|^2 / P_0^2` at every point, and the objective
  term is `w sqrt(t)`; at the optimum `sqrt(t) = max_k |F_k| / P_0`;
- `rms`: `sqrt(mean_k |F_k|^2)`, smooth as it stands.

Either enters the objective normalized by its value at the initial design (P_0), so the term
starts at its weight. The responses are NLP variables held by their residuals (see
`harmonic`). In the file:
`objective.transmitted_force: {excitation: idle_to_drive, measure: peak, weight: 1.0}`, with
optional `points` (default 21) and `mounts` (default: every element on the powertrain).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum
from typing import Annotated, Any, ClassVar, Literal

import casadi as ca
import numpy as np
from pydantic import Field

from ..analysis.isolation import SpeedResponse
from ..errors import InputError, did_you_mean, unknown_name
from ..problem import Excitation, OrderExcitation
from ..schema.fields import Name, NonNegativeNumber, StrictModel
from .base import (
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
from .harmonic import OnGrid, apart, grid_terms, moves_nothing, reached

DEFAULT_POINTS = 21


class Measure(StrEnum):
    PEAK = "peak"
    RMS = "rms"


class TransmittedForceIn(StrictModel):
    excitation: Name
    measure: Literal["peak", "rms"] = "peak"
    weight: NonNegativeNumber = 1.0
    points: Annotated[int, Field(ge=2, le=400)] = DEFAULT_POINTS
    mounts: list[Name] | None = None


def chosen_elements(
    context: Conversion, names: list[str] | None, default: list[str], where: tuple
) -> tuple[str, ...]:
    """The named elements (checked), or `default` when none are named."""
    if names is None:
        return tuple(default)
    unknown = [n for n in names if n not in context.mounts]
    if unknown:
        known = ", ".join(context.mounts)
        named = ", ".join(f"{name}{did_you_mean(name, context.mounts)}" for name in unknown)
        message = f"unknown mount(s) {named} (known: {known})"
        raise InputError([context.error(where, message)])
    if not names:
        raise InputError([context.error(where, "name at least one mount")])
    return tuple(dict.fromkeys(names))


def excitation_of(context: Conversion, name: str) -> Excitation | OrderExcitation:
    if name not in context.excitations:
        message = unknown_name("excitation", name, context.excitations)
        raise InputError([context.error(("excitation",), message)])
    excitation = context.excitations[name]
    still = moves_nothing(excitation, context)
    if still:
        raise InputError([context.error(("excitation",), still)])
    return excitation


def grid_points(excitation: Excitation | OrderExcitation, points: int) -> int:
    return points if isinstance(excitation, OrderExcitation) else 1


@dataclass(frozen=True)
class Structure:
    points: int
    elements: tuple[int, ...]  # positions among the system's elements
    measure: Measure


@dataclass(frozen=True)
class TransmittedForce(OnGrid, Criterion):
    excitation: Excitation | OrderExcitation
    mounts: tuple[str, ...]
    measure: Measure = Measure.PEAK
    weight: float = 1.0
    points: int = DEFAULT_POINTS

    key: ClassVar[str] = "transmitted_force"
    section: ClassVar[Section] = Section.OBJECTIVE
    block: ClassVar[Any] = TransmittedForceIn | None
    default: ClassVar[Any] = None

    @classmethod
    def from_block(
        cls, block: TransmittedForceIn | None, context: Conversion
    ) -> TransmittedForce | None:
        if block is None:
            return None
        excitation = excitation_of(context, block.excitation)
        on_powertrain = [n for n, m in context.mounts.items() if context.powertrain in m.connects]
        mounts = chosen_elements(context, block.mounts, on_powertrain, ("mounts",))
        moved = reached(excitation, context)
        if not any(moved.intersection(context.mounts[m].connects) for m in mounts):
            message = (
                f"{apart(', '.join(mounts), excitation, context)}, so the force through them "
                "is 0 at every design; name a mount the loads reach"
            )
            raise InputError([context.error(("mounts",), message)])
        points = grid_points(excitation, block.points)
        return cls(excitation, mounts, Measure(block.measure), block.weight, points)

    def _indices(self, setup: Setup) -> tuple[int, ...]:
        names = [m.name for m in setup.problem.mounts]
        return tuple(names.index(m) for m in self.mounts)

    def structure(self, setup: Setup) -> Structure | None:
        if self.weight == 0:
            return None
        return Structure(self.points, self._indices(setup), self.measure)

    @staticmethod
    def symbolic(structure: Structure | None, model: SymbolicModel, data: Data) -> Terms:
        if structure is None:
            return Terms()
        grid = grid_terms(model, data, structure.points, "transmitted_force_")
        scale = data("scale")  # P_0: the measure at the initial design
        squares = []
        for k in range(structure.points):
            elements = model.elements(grid.frequencies[k])
            total = 0
            for i in structure.elements:
                element = elements[i]
                deflection = element.first - element.second
                re, im = deflection @ grid.real[k], deflection @ grid.imag[k]
                force_re = element.real @ re - element.imag @ im
                force_im = element.imag @ re + element.real @ im
                total += ca.sumsqr(force_re) + ca.sumsqr(force_im)
            # a / P_0 before squaring: a^2 and P_0^2 underflow to 0 where the loads are faint
            squares.append((grid.amplitude[k] / scale) ** 2 * total)
        squares = ca.vertcat(*squares)
        weight = data("weight")
        variables, inequalities = grid.variables, ()
        if structure.measure is Measure.PEAK:
            bound = model.variable("transmitted_force_t", 1, 1)
            variables += (Block("transmitted_force_t", bound, ("transmitted_force_t",)),)
            labels = tuple(f"transmitted_force_epigraph[{k}]" for k in range(structure.points))
            inequalities = (
                Block("transmitted_force_epigraph", bound - squares, labels, reformulation=True),
            )
            relative = ca.sqrt(bound)
        else:
            relative = ca.sqrt(ca.sum1(squares) / structure.points)
        return Terms(
            variables=variables,
            equalities=grid.equalities,
            inequalities=inequalities,
            objective=weight * relative,
            outputs={"relative": relative, "squares": squares},
        )

    def _magnitudes(self, response: SpeedResponse) -> np.ndarray:
        """|F_k| at each point: the root-sum-square over the chosen elements (N)."""
        each = np.array([response.element(m).force_magnitude for m in self.mounts])
        return np.hypot.reduce(each, axis=0)  # no square to underflow under faint loads

    def value(self, response: SpeedResponse) -> float:
        magnitudes = self._magnitudes(response)
        peak = float(magnitudes.max())
        if self.measure is Measure.PEAK or peak == 0.0:
            return peak
        return peak * float(np.sqrt(np.mean((magnitudes / peak) ** 2)))  # no square underflows

    def numeric(self, setup: Setup) -> Numbers:
        if self.weight == 0:
            return Numbers()
        data = self.grid_numbers(setup) | {
            "scale": self.value(self.response(setup.initial)) or 1.0,
            "weight": self.weight,
        }
        bounds = {}
        if self.measure is Measure.PEAK:
            bounds["transmitted_force_epigraph"] = (0.0, np.inf)
        return Numbers(data=data, bounds=bounds)

    def initial(self, analysis, setup: Setup) -> dict[str, np.ndarray]:
        if self.weight == 0:
            return {}
        start = {"transmitted_force_w": self.grid_start(analysis, setup)}
        if self.measure is Measure.PEAK:
            scale = self.value(self.response(setup.initial)) or 1.0
            start["transmitted_force_t"] = np.array(
                [(self.value(self.response(analysis)) / scale) ** 2]
            )
        return start

    def check(self, analysis, setup: Setup) -> Check:
        response = self.response(analysis)
        magnitudes = self._magnitudes(response)
        worst = int(np.argmax(magnitudes))
        where = f"{response.grid.rpm[worst]:.0f} rpm, " if response.grid.rpm is not None else ""
        return Check(
            key=self.key,
            section=self.section,
            label=f"{self.measure} force through {', '.join(self.mounts)} under "
            f"'{self.excitation.name}'",
            value=self.value(response),
            unit="N",
            detail=f"largest at {where}{response.grid.frequencies_hz[worst]:.2f} Hz: "
            f"{magnitudes[worst]:.4g} N",
        )
