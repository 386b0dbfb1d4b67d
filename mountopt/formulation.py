"""The decoupling NLP: eigenpairs (and harmonic responses) as variables held by residuals.

Everything is pure CasADi SX built from the same `System.function` that the numeric analysis
evaluates, so the NLP can be exported exactly.

Variables, each scaled to order 1:
- the normalized design `x in [0, 1]`;
- the tracked modes' frequencies `f_j` in Hz (the band is their bounds);
- their shapes in diagonally scaled coordinates, `phi_j = S psi_j` with `S = diag(M0)^(-1/2)`,
  so that `psi_j' (S M S) psi_j = 1` gives entries of order 1;
- with a body-response objective, the complex response `q = S a w` split into real and
  imaginary parts, with `a` its initial size.

Constraints: `(S K S - (2 pi f_j)^2 S M S) psi_j / w_ref^2 = 0`, `psi_j' S M S psi_j = 1`, the
response residual scaled alike, and `f_b - f_a >= separation` between neighbours in the tracking
order. Objective: `w1 F1 / F1_0 + w2 F2 / F2_0`, with `F1 = n - sum_j E_j` (the energy fraction
of mode j in its tracked DOF) and F2 the body's CG displacement amplitude (m).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from .design import DesignSpace
from .modal import ModalResult, TrackedMode, analyse, body_modes
from .model import System
from .problem import Excitation, Optimization
from .response import harmonic_response, load_vector, translation_rows

TWO_PI = 2 * np.pi


@dataclass(frozen=True)
class Tracking:
    """Which modes the NLP follows: one per direction of `body`, in a fixed order."""

    body: str
    directions: tuple[str, ...]  # slot j follows the mode of this direction
    rows: tuple[int, ...]  # slot j's DOF row in the system
    order: tuple[int, ...]  # slots in ascending frequency order: the separation neighbours

    def neighbours(self) -> list[tuple[int, int]]:
        return list(zip(self.order, self.order[1:], strict=False))


def tracking_at(
    system: System, result: ModalResult, body: str, mode_order: tuple[str, ...] | None = None
) -> tuple[Tracking, list[TrackedMode]]:
    tracked = body_modes(result, body)
    directions = tuple(t.direction for t in tracked)
    rows = tuple(system.dof_index(body, d) for d in directions)
    if mode_order:
        order = tuple(directions.index(d) for d in mode_order)
    else:
        order = tuple(sorted(range(len(tracked)), key=lambda j: tracked[j].frequency_hz))
    return Tracking(body, directions, rows, order), tracked


@dataclass(frozen=True)
class ResponseTarget:
    excitation: Excitation
    body: str


@dataclass(frozen=True)
class Scaling:
    dof: np.ndarray  # S: phi = S psi
    omega2: float  # (2 pi f_ref)^2 divides every residual
    decoupling: float  # F1 at the initial design
    response: float  # F2 at the initial design (m)
    amplitude: float  # a: q = S a w


@dataclass(frozen=True)
class Layout:
    n_design: int
    n_modes: int
    n_dofs: int
    with_response: bool

    @property
    def frequencies(self) -> slice:
        return slice(self.n_design, self.n_design + self.n_modes)

    @property
    def shapes(self) -> slice:
        start = self.n_design + self.n_modes
        return slice(start, start + self.n_modes * self.n_dofs)

    @property
    def response(self) -> slice:
        start = self.shapes.stop
        return slice(start, start + (2 * self.n_dofs if self.with_response else 0))


@dataclass(frozen=True)
class Formulation:
    """The NLP `min f(x) s.t. lbg <= g(x) <= ubg, lbx <= x <= ubx`, with names and layout."""

    system: System
    space: DesignSpace
    tracking: Tracking
    scaling: Scaling
    layout: Layout
    settings: Optimization
    response: ResponseTarget | None
    x: ca.SX
    parameter: ca.SX  # epsilon of the Pareto front's F2 bound, or empty
    objective: ca.SX
    constraints: ca.SX
    terms: ca.Function  # x -> (F1, F2, E): E holds each slot's energy fraction
    lbx: np.ndarray
    ubx: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    variable_names: tuple[str, ...]
    constraint_names: tuple[str, ...]
    equality_count: int = field(default=0)

    def nlp(self) -> dict:
        problem = {"x": self.x, "f": self.objective, "g": self.constraints}
        if self.parameter.numel():
            problem["p"] = self.parameter
        return problem


def reference_omega2(settings: Optimization) -> float:
    band = settings.frequency_band_hz
    centre = 0.5 * (band[0] + band[1]) if band else 10.0
    return float((TWO_PI * centre) ** 2)


def make_scaling(
    system: System,
    space: DesignSpace,
    tracked: list[TrackedMode],
    settings: Optimization,
    response: ResponseTarget | None,
) -> Scaling:
    p0 = space.parameters(space.normalized(space.initial), system.parameters.nominal)
    matrices = system.matrices(p0)
    f1 = len(tracked) - sum(t.decoupling for t in tracked)
    f2, amplitude = 1.0, 1.0
    if response is not None:
        q = harmonic_response(
            matrices, response.excitation.frequency_hz, load_vector(system, response.excitation)
        )
        scaled = q * np.sqrt(np.diag(matrices.mass))
        amplitude = float(np.abs(scaled).max()) or 1.0
        rows = translation_rows(system, response.body)
        f2 = float(np.sqrt(np.sum(np.abs(q[rows]) ** 2))) or 1.0
    return Scaling(
        dof=1.0 / np.sqrt(np.diag(matrices.mass)),
        omega2=reference_omega2(settings),
        decoupling=max(f1, 1e-12),
        response=f2,
        amplitude=amplitude,
    )


def formulate(
    system: System,
    space: DesignSpace,
    tracking: Tracking,
    scaling: Scaling,
    settings: Optimization,
    response: ResponseTarget | None = None,
    bound_response: bool = False,
) -> Formulation:
    """The NLP. With `bound_response`, a parameter `epsilon` bounds F2 / F2_0 from above
    (the epsilon-constraint method of the Pareto front)."""
    n, m = system.size, len(tracking.directions)
    layout = Layout(space.size, m, n, response is not None)
    design = ca.SX.sym("x", space.size)
    frequency = ca.SX.sym("f", m)
    shapes = ca.SX.sym("psi", n, m)
    response_vars = ca.SX.sym("w", n, 2) if response is not None else ca.SX(n, 0)
    p = space.parameters(design, system.parameters.nominal)
    mass, stiffness, damping = system.symbolic(p)
    s = ca.diag(ca.DM(scaling.dof))
    mass_s, stiffness_s, damping_s = s @ mass @ s, s @ stiffness @ s, s @ damping @ s

    residuals, normalizations, energies = [], [], []
    for j in range(m):
        psi = shapes[:, j]
        momentum = mass_s @ psi
        eigenvalue = (TWO_PI * frequency[j]) ** 2
        residuals.append((stiffness_s @ psi - eigenvalue * momentum) / scaling.omega2)
        normalizations.append(ca.dot(psi, momentum) - 1)
        energies.append(psi[tracking.rows[j]] * momentum[tracking.rows[j]])
    energy = ca.vertcat(*energies)
    decoupling = m - ca.sum1(energy)

    response_residuals, body_response = [], ca.SX(0)
    if response is not None:
        omega2 = (TWO_PI * response.excitation.frequency_hz) ** 2
        dynamic = stiffness_s - omega2 * mass_s
        forces = ca.DM(scaling.dof * load_vector(system, response.excitation) / scaling.amplitude)
        real, imag = response_vars[:, 0], response_vars[:, 1]
        response_residuals = [
            (dynamic @ real - damping_s @ imag - forces) / scaling.omega2,
            (damping_s @ real + dynamic @ imag) / scaling.omega2,
        ]
        rows = translation_rows(system, response.body)
        weights = ca.DM((scaling.dof[rows] * scaling.amplitude) ** 2)
        body_response = ca.sqrt(ca.dot(weights, real[rows] ** 2 + imag[rows] ** 2))

    separation = [frequency[b] - frequency[a] for a, b in tracking.neighbours()]
    objective = settings.decoupling_weight * decoupling / scaling.decoupling
    if response is not None and settings.response_weight > 0:
        objective += settings.response_weight * body_response / scaling.response

    equalities = ca.vertcat(*residuals, *normalizations, *response_residuals)
    epsilon = ca.SX.sym("epsilon") if bound_response and response is not None else ca.SX(0, 1)
    upper_bounds = [body_response / scaling.response - epsilon] if epsilon.numel() else []
    constraints = ca.vertcat(equalities, *separation, *upper_bounds)
    n_sep = len(separation)
    n_upper = len(upper_bounds)
    min_sep = settings.min_separation_hz if settings.min_separation_hz is not None else -np.inf
    band = settings.frequency_band_hz or (0.0, np.inf)
    x = ca.vertcat(design, frequency, ca.vec(shapes), ca.vec(response_vars))
    n_free = n * m + (2 * n if response is not None else 0)
    names = _variable_names(system, space, tracking, response is not None)
    return Formulation(
        system=system,
        space=space,
        tracking=tracking,
        scaling=scaling,
        layout=layout,
        settings=settings,
        response=response,
        x=x,
        parameter=epsilon,
        objective=objective,
        constraints=constraints,
        terms=ca.Function(
            "terms", [x], [decoupling, body_response, energy], ["x"], ["F1", "F2", "E"]
        ),
        lbx=np.r_[np.zeros(space.size), np.full(m, band[0]), np.full(n_free, -np.inf)],
        ubx=np.r_[np.ones(space.size), np.full(m, band[1]), np.full(n_free, np.inf)],
        lbg=np.r_[np.zeros(equalities.numel()), np.full(n_sep, min_sep), np.full(n_upper, -np.inf)],
        ubg=np.r_[np.zeros(equalities.numel()), np.full(n_sep, np.inf), np.zeros(n_upper)],
        variable_names=names,
        constraint_names=_constraint_names(system, tracking, response is not None)
        + ("body_response_bound",) * n_upper,
        equality_count=equalities.numel(),
    )


def _variable_names(
    system: System, space: DesignSpace, tracking: Tracking, with_response: bool
) -> tuple[str, ...]:
    names = list(space.names)
    names += [f"f[{d}]" for d in tracking.directions]
    names += [f"psi[{d}][{dof}]" for d in tracking.directions for dof in system.dof_labels]
    if with_response:
        names += [f"w_re[{dof}]" for dof in system.dof_labels]
        names += [f"w_im[{dof}]" for dof in system.dof_labels]
    return tuple(names)


def _constraint_names(system: System, tracking: Tracking, with_response: bool) -> tuple[str, ...]:
    names = [f"residual[{d}][{dof}]" for d in tracking.directions for dof in system.dof_labels]
    names += [f"normalization[{d}]" for d in tracking.directions]
    if with_response:
        names += [f"response_re[{dof}]" for dof in system.dof_labels]
        names += [f"response_im[{dof}]" for dof in system.dof_labels]
    names += [
        f"separation[{tracking.directions[b]}-{tracking.directions[a]}]"
        for a, b in tracking.neighbours()
    ]
    return tuple(names)


def warm_start(formulation: Formulation, design: np.ndarray) -> np.ndarray:
    """The NLP point of a normalized design, from the numeric modal analysis and response.

    Each slot takes the numeric mode that `body_modes` assigns to its direction.
    """
    system, space, scaling = formulation.system, formulation.space, formulation.scaling
    p = space.parameters(design, system.parameters.nominal)
    result = analyse(system, p)
    by_direction = {t.direction: t for t in body_modes(result, formulation.tracking.body)}
    frequencies, shapes = [], []
    for direction in formulation.tracking.directions:
        mode = by_direction[direction]
        frequencies.append(mode.frequency_hz)
        shapes.append(result.shapes[:, mode.mode_index] / scaling.dof)
    parts = [design, np.array(frequencies), np.concatenate(shapes)]
    if formulation.response is not None:
        excitation = formulation.response.excitation
        q = harmonic_response(
            system.matrices(p), excitation.frequency_hz, load_vector(system, excitation)
        )
        w = q / (scaling.dof * scaling.amplitude)
        parts += [w.real, w.imag]
    return np.concatenate(parts)


def unpack(formulation: Formulation, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Normalized design, frequencies (Hz) and mass-normalized shapes (columns) of an NLP point."""
    layout = formulation.layout
    shapes = x[layout.shapes].reshape(layout.n_modes, layout.n_dofs).T
    return x[: layout.n_design], x[layout.frequencies], shapes * formulation.scaling.dof[:, None]
