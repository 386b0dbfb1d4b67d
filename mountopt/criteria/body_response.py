"""Body response: the CG displacement amplitude of one body under a harmonic excitation (the
paper's F2, Eq. 42).

    F2 = sqrt(|q_x|^2 + |q_y|^2 + |q_z|^2),   (K + i D - w^2 M) q = f

with q the body's complex CG translations, D the structural damping of the loss factors and f
the excitation's loads at the bodies' CGs (with frequency-dependent elements, K'(f) + i K''(f)
at the excitation's frequency). In the objective it enters as `w F2 / F2_0`. In the
NLP the response is a variable held by its residual, split into real and imaginary parts
(CasADi has no complex SX), so no linear solve is differentiated. In the file:
`objective.body_response: {weight: 0.0, excitation: idle, body: body}`; with weight 0 and an
excitation, F2 is reported but not optimized. The body defaults to the heaviest free body other
than the powertrain.

F2 is a norm, whose derivatives blow up where it nears 0, and a design of almost no body
response exists wherever a few design variables can null the body's few free translations
(vehicle13's body moves in z alone): there the weighted objective is least at a kink, where no
solver's convergence test holds. So the NLP takes smooth forms of the same problems. A weighted
F2 enters by its epigraph: a variable t >= 1e-8 with `t - (F2 / F2_0)^2 / t >= 0` (t >= F2 / F2_0;
concave in t and the response, as the quadratic-over-linear function is convex, so an SQP's
convexified Hessian keeps its curvature, where `t^2 >= (F2 / F2_0)^2` made the reduced SQP stall),
and the term `w t`.
The Pareto front (`mountopt pareto`) bounds F2 and minimizes it alone. Its bound
F2 / F2_0 <= epsilon enters as
`((F2 / F2_0)^2 - epsilon^2) / (2 epsilon) <= 0`, the same set, equal to `F2 / F2_0 - epsilon` to
first order at the bound; the front's end of least F2 minimizes `(F2 / F2_0)^2`, which has the
same minimizers as F2.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import casadi as ca
import numpy as np

from ..analysis.isolation import load_grid
from ..analysis.response import frequency_responses, translation_rows
from ..errors import InputError, unknown_name
from ..problem import Excitation
from ..schema.fields import Name, NonNegativeNumber, StrictModel
from ..units import to_mm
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
from .harmonic import amplitudes, grid_data, grid_start, grid_terms, moves_nothing, unreached

UNBOUNDED = 1e6  # epsilon of an F2 / F2_0 bound that does not bind (inf would make g infinite)
# The epigraph variable's lower bound (t - ratio^2 / t needs t > 0): the least F2 / F2_0 that a
# weighted F2 resolves, where a design nulls the body's response.
EPIGRAPH_FLOOR = 1e-8


class BodyResponseIn(StrictModel):
    weight: NonNegativeNumber = 0.0
    excitation: Name | None = None
    body: Name | None = None


@dataclass(frozen=True)
class Structure:
    rows: tuple[int, ...]  # the body's CG translation rows
    in_objective: bool
    bounded: bool  # F2 / F2_0 <= epsilon, a parameter: the Pareto front's constraint
    squared: bool  # the objective's term is w (F2 / F2_0)^2 (F2 alone minimized)


@dataclass(frozen=True)
class BodyResponse(Criterion):
    excitation: Excitation
    body: str
    weight: float = 0.0
    bounded: bool = False
    squared: bool = False  # the front's end of least F2, where F2 is the only objective term

    key: ClassVar[str] = "body_response"
    section: ClassVar[Section] = Section.OBJECTIVE
    block: ClassVar[Any] = BodyResponseIn
    default: ClassVar[Any] = BodyResponseIn()

    @classmethod
    def from_block(cls, block: BodyResponseIn, context: Conversion) -> BodyResponse | None:
        if block.weight == 0 and block.excitation is None:
            return None
        errors = []
        if block.excitation is None:
            errors.append(context.error(("excitation",), "required when the weight is above 0"))
        elif block.excitation not in context.excitations:
            message = unknown_name("excitation", block.excitation, context.excitations)
            errors.append(context.error(("excitation",), message))
        elif not isinstance(context.excitations[block.excitation], Excitation):
            message = (
                f"F2 is the response at one frequency; '{block.excitation}' is a speed range "
                "(use transmitted_force or isolation_db for it)"
            )
            errors.append(context.error(("excitation",), message))
        elif still := moves_nothing(context.excitations[block.excitation], context):
            errors.append(context.error(("excitation",), f"{still}, or leave F2 out"))
        body = block.body
        if body is None:
            others = [
                b
                for name, b in context.bodies.items()
                if name != context.powertrain and context.free.get(name)
            ]
            body = max(others, key=lambda b: b.mass).name if others else None
        if body is None:
            message = (
                f"no body but the powertrain moves in variant '{context.variant}', so F2 has "
                "no default body (the heaviest other free one): name the body, e.g. "
                f"`body: {context.powertrain}` for the powertrain's own CG"
            )
            errors.append(context.error(("body",), message))
        elif body not in context.bodies:
            errors.append(context.error(("body",), unknown_name("body", body, context.bodies)))
        elif not context.free.get(body):
            message = f"'{body}' has no free DOF in variant '{context.variant}': it cannot move"
            errors.append(context.error(("body",), message))
        elif not errors and (
            apart := unreached(context.excitations[block.excitation], body, context)
        ):
            errors.append(context.error(("body",), apart))
        if errors:
            raise InputError(errors)
        return cls(context.excitations[block.excitation], body, block.weight)

    @property
    def in_nlp(self) -> bool:
        return self.weight > 0 or self.bounded

    def structure(self, setup: Setup) -> Structure | None:
        if not self.in_nlp:
            return None
        rows = tuple(translation_rows(setup.system, self.body))
        return Structure(rows, self.weight > 0, self.bounded, self.squared)

    @staticmethod
    def symbolic(structure: Structure | None, model: SymbolicModel, data: Data) -> Terms:
        if structure is None:
            return Terms()
        grid = grid_terms(model, data, 1)
        rows = list(structure.rows)
        real, imag, amplitude = grid.real[0], grid.imag[0], grid.amplitude[0]
        scaled = ca.sum1(real[rows] ** 2 + imag[rows] ** 2)  # of order 1: q = a S w
        weight, initial = data("weight"), data("initial")
        f2 = amplitude * ca.sqrt(scaled)
        # a / F2_0 before squaring: a^2 and F2_0^2 underflow to 0 where the loads are faint
        ratio_squared = (amplitude / initial) ** 2 * scaled
        bound = ()
        if structure.bounded:
            epsilon = data("epsilon")
            excess = (ratio_squared - epsilon**2) / (2 * epsilon)
            bound = (Block("body_response_bound", excess, ("body_response_bound",)),)
        variables, inequalities, objective = grid.variables, bound, None
        if structure.in_objective and structure.squared:
            objective = weight * ratio_squared
        elif structure.in_objective:  # the norm's epigraph: t >= F2 / F2_0 as t >= ratio^2 / t
            epigraph = model.variable("body_response_t", 1, 1)
            variables += (Block("body_response_t", epigraph, ("body_response_t",)),)
            inequalities += (
                Block(
                    "body_response_epigraph",
                    epigraph - ratio_squared / epigraph,
                    ("body_response_epigraph",),
                    reformulation=True,
                ),
                Block("body_response_t_sign", epigraph, ("body_response_t",), reformulation=True),
            )
            objective = weight * epigraph
        return Terms(
            variables=variables,
            equalities=grid.equalities,
            inequalities=inequalities,
            objective=objective,
            outputs={"F2": f2},
        )

    def _response(self, analysis) -> np.ndarray:
        grid = load_grid(analysis.system, self.excitation, 1)
        return frequency_responses(analysis.system, grid.frequencies_hz, grid.loads, analysis.p)[0]

    def displacement(self, analysis) -> float:
        """F2 in m."""
        q = self._response(analysis)
        rows = translation_rows(analysis.system, self.body)
        return float(np.hypot.reduce(np.abs(q[rows])))  # no square to underflow

    def _amplitude(self, setup: Setup) -> np.ndarray:
        return amplitudes(self._response(setup.initial)[None], setup.dof_scale)

    def numeric(self, setup: Setup) -> Numbers:
        if not self.in_nlp:
            return Numbers()
        grid = load_grid(setup.system, self.excitation, 1)
        data = grid_data(grid, self._amplitude(setup), np.array([setup.residual_scale]))
        data |= {"initial": self.displacement(setup.initial) or 1.0, "weight": self.weight}
        bounds = {}
        if self.bounded:
            data["epsilon"] = UNBOUNDED
            bounds["body_response_bound"] = (-np.inf, 0.0)
        if self._epigraph:
            bounds["body_response_epigraph"] = (0.0, np.inf)
            bounds["body_response_t_sign"] = (EPIGRAPH_FLOOR, np.inf)
        return Numbers(data=data, bounds=bounds)

    @property
    def _epigraph(self) -> bool:
        return self.weight > 0 and not self.squared

    def initial(self, analysis, setup: Setup) -> dict[str, np.ndarray]:
        if not self.in_nlp:
            return {}
        q = self._response(analysis)[None]
        start = {"w": grid_start(q, setup.dof_scale, self._amplitude(setup))}
        if self._epigraph:
            ratio = self.displacement(analysis) / (self.displacement(setup.initial) or 1.0)
            start["body_response_t"] = np.array([ratio])
        return start

    def check(self, analysis, setup: Setup) -> Check:
        return Check(
            key=self.key,
            section=self.section,
            label=f"F2, the CG displacement amplitude of '{self.body}' under "
            f"'{self.excitation.name}'",
            value=float(to_mm(self.displacement(analysis))),
            unit="mm",
        )
