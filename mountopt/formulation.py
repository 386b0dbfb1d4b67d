"""The decoupling NLP: eigenpairs (and harmonic responses) as variables held by residuals.

Everything is pure CasADi SX built from the same `System.function` that the numeric analysis
evaluates, so the NLP can be exported exactly. Every number (nominal values, design bounds,
scaling, weights, loads) is an NLP parameter: the expressions depend only on the `Structure`,
so one `Template`, and one solver built on it, serve every problem of that structure.
`Formulation.numeric` folds a problem's numbers back in, for export.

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

from dataclasses import dataclass

import casadi as ca
import numpy as np

from .cache import StructureCache
from .design import DesignSpace
from .modal import ModalResult, TrackedMode, analyse, body_modes
from .model import System, Topology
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
class Structure:
    """What fixes the NLP's expressions. Every number (nominal values, bounds of the design,
    scaling, weights, loads) is an NLP parameter, so problems of one structure share one NLP
    and one solver."""

    topology: Topology
    parameter_count: int
    fixed: tuple[int, ...]  # parameters held as NLP parameters: the nonzero, undesigned ones
    design: tuple[int, ...]  # parameters the design sets
    tracking: Tracking
    response_rows: tuple[int, ...] | None  # the body's translation rows; None: no response
    response_in_objective: bool
    bound_response: bool

    @property
    def n_dofs(self) -> int:
        return len(self.topology.dofs)

    def data_sizes(self) -> tuple[tuple[str, int], ...]:
        """The NLP parameter vector's segments, in order (epsilon, if any, comes after)."""
        sizes = [
            ("nominal", len(self.fixed)),
            ("design_lower", len(self.design)),
            ("design_span", len(self.design)),
            ("dof_scale", self.n_dofs),
            ("omega2_ref", 1),
            ("decoupling_0", 1),
            ("decoupling_weight", 1),
        ]
        if self.response_rows is not None:
            sizes += [
                ("response_0", 1),
                ("response_weight", 1),
                ("amplitude", 1),
                ("excitation_omega2", 1),
                ("load", self.n_dofs),
            ]
        return tuple(sizes)


@dataclass(frozen=True)
class Template:
    """The symbolic NLP of a structure: `f(x, data)`, `g(x, data, epsilon)`."""

    x: ca.SX
    data: ca.SX
    epsilon: ca.SX  # the Pareto front's bound on F2 / F2_0, or empty
    objective: ca.SX
    constraints: ca.SX
    terms: ca.Function  # (x, data) -> (F1, F2, E): E holds each slot's energy fraction
    equality_count: int
    separation_count: int
    upper_count: int


@dataclass(frozen=True)
class Formulation:
    """The NLP `min f(x, p) s.t. lbg <= g(x, p) <= ubg, lbx <= x <= ubx` of one problem: a
    shared template and this problem's parameter values, with names and layout."""

    system: System
    space: DesignSpace
    tracking: Tracking
    scaling: Scaling
    layout: Layout
    settings: Optimization
    response: ResponseTarget | None
    structure: Structure
    template: Template
    data_values: np.ndarray
    lbx: np.ndarray
    ubx: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    variable_names: tuple[str, ...]
    constraint_names: tuple[str, ...]

    @property
    def x(self) -> ca.SX:
        return self.template.x

    @property
    def epsilon(self) -> ca.SX:
        return self.template.epsilon

    @property
    def parameter(self) -> ca.SX:
        return ca.vertcat(self.template.data, self.template.epsilon)

    @property
    def objective(self) -> ca.SX:
        return self.template.objective

    @property
    def constraints(self) -> ca.SX:
        return self.template.constraints

    @property
    def equality_count(self) -> int:
        return self.template.equality_count

    def parameter_values(self, epsilon: float) -> np.ndarray:
        """The NLP parameter vector: this problem's data, then epsilon if the NLP has one."""
        return np.r_[self.data_values, [epsilon] * self.epsilon.numel()]

    def terms(self, x) -> list:
        """F1, F2 and E at an NLP point (numeric or symbolic)."""
        return self.template.terms(x, self.data_values)

    def nlp(self) -> dict:
        return {"x": self.x, "p": self.parameter, "f": self.objective, "g": self.constraints}

    def numeric(self) -> tuple[ca.SX, ca.SX]:
        """The objective and constraints with this problem's data written in as constants,
        which CasADi folds: expressions of `x` and `epsilon` alone, for export."""
        folded = ca.Function(
            "nlp",
            [self.x, self.template.data, self.epsilon],
            [
                self.objective,
                self.constraints,
            ],
        )(self.x, ca.DM(self.data_values), self.epsilon)
        return folded[0], folded[1]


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


TEMPLATES: StructureCache[Template] = StructureCache(size=64)


def structure_of(
    system: System,
    space: DesignSpace,
    tracking: Tracking,
    settings: Optimization,
    response: ResponseTarget | None,
    bound_response: bool,
) -> Structure:
    designed = {int(i) for i in space.indices}
    nonzero = np.flatnonzero(system.parameters.nominal)
    return Structure(
        topology=system.topology,
        parameter_count=len(system.parameters),
        fixed=tuple(int(i) for i in nonzero if int(i) not in designed),
        design=tuple(int(i) for i in space.indices),
        tracking=tracking,
        response_rows=None if response is None else tuple(translation_rows(system, response.body)),
        response_in_objective=response is not None and settings.response_weight > 0,
        bound_response=bound_response and response is not None,
    )


def data_values(
    structure: Structure,
    system: System,
    space: DesignSpace,
    scaling: Scaling,
    settings: Optimization,
    response: ResponseTarget | None,
) -> np.ndarray:
    """This problem's numbers, in the order of `structure.data_sizes()`."""
    values = [
        system.parameters.nominal[list(structure.fixed)],
        space.lower,
        space.span,
        scaling.dof,
        scaling.omega2,
        scaling.decoupling,
        settings.decoupling_weight,
    ]
    if response is not None:
        values += [
            scaling.response,
            settings.response_weight,
            scaling.amplitude,
            (TWO_PI * response.excitation.frequency_hz) ** 2,
            load_vector(system, response.excitation),
        ]
    return np.concatenate([np.atleast_1d(np.asarray(v, float)) for v in values])


def template(structure: Structure, function: ca.Function) -> Template:
    """The symbolic NLP of a structure, built once per process. `function` is the system's
    `p -> (M, K, D)`, which the structure's topology fixes."""
    return TEMPLATES.get(structure, lambda: _build_template(structure, function))


def _build_template(structure: Structure, function: ca.Function) -> Template:
    n, tracking = structure.n_dofs, structure.tracking
    m = len(tracking.directions)
    data = {name: ca.SX.sym(name, size) for name, size in structure.data_sizes()}
    design = ca.SX.sym("x", len(structure.design))
    frequency = ca.SX.sym("f", m)
    shapes = ca.SX.sym("psi", n, m)
    rows = structure.response_rows
    response_vars = ca.SX.sym("w", n, 2) if rows is not None else ca.SX(n, 0)
    p = ca.SX.zeros(structure.parameter_count)  # exact zeros, which CasADi folds away
    for k, index in enumerate(structure.fixed):
        p[index] = data["nominal"][k]
    for k, index in enumerate(structure.design):
        p[index] = data["design_lower"][k] + design[k] * data["design_span"][k]
    mass, stiffness, damping = function(p)
    # S M S psi is evaluated as s * (M (s * psi)): S is a parameter, and forming S M S would
    # add n^2 products to the expressions (and to their Hessian).
    s = data["dof_scale"]
    omega2_ref = data["omega2_ref"]

    residuals, normalizations, energies = [], [], []
    for j in range(m):
        phi = s * shapes[:, j]
        momentum = mass @ phi
        eigenvalue = (TWO_PI * frequency[j]) ** 2
        residuals.append(s * (stiffness @ phi - eigenvalue * momentum) / omega2_ref)
        normalizations.append(ca.dot(phi, momentum) - 1)
        energies.append(phi[tracking.rows[j]] * momentum[tracking.rows[j]])
    energy = ca.vertcat(*energies)
    decoupling = m - ca.sum1(energy)
    objective = data["decoupling_weight"] * decoupling / data["decoupling_0"]

    response_residuals, body_response = [], ca.SX(0)
    if rows is not None:
        omega2 = data["excitation_omega2"]
        real, imag = s * response_vars[:, 0], s * response_vars[:, 1]
        forces = data["load"] / data["amplitude"]
        response_residuals = [
            s * (stiffness @ real - omega2 * (mass @ real) - damping @ imag - forces) / omega2_ref,
            s * (damping @ real + stiffness @ imag - omega2 * (mass @ imag)) / omega2_ref,
        ]
        translation = list(rows)
        amplitude2 = data["amplitude"] ** 2
        body_response = ca.sqrt(
            amplitude2 * ca.sum1(real[translation] ** 2 + imag[translation] ** 2)
        )
        if structure.response_in_objective:
            objective += data["response_weight"] * body_response / data["response_0"]

    separation = [frequency[b] - frequency[a] for a, b in tracking.neighbours()]
    equalities = ca.vertcat(*residuals, *normalizations, *response_residuals)
    epsilon = ca.SX.sym("epsilon") if structure.bound_response else ca.SX(0, 1)
    upper_bounds = [body_response / data["response_0"] - epsilon] if epsilon.numel() else []
    x = ca.vertcat(design, frequency, ca.vec(shapes), ca.vec(response_vars))
    data_vector = ca.vertcat(*data.values())
    return Template(
        x=x,
        data=data_vector,
        epsilon=epsilon,
        objective=objective,
        constraints=ca.vertcat(equalities, *separation, *upper_bounds),
        terms=ca.Function(
            "terms",
            [x, data_vector],
            [decoupling, body_response, energy],
            ["x", "p"],
            ["F1", "F2", "E"],
        ),
        equality_count=equalities.numel(),
        separation_count=len(separation),
        upper_count=len(upper_bounds),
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
    structure = structure_of(system, space, tracking, settings, response, bound_response)
    shared = template(structure, system.function)
    n, m = system.size, len(tracking.directions)
    min_sep = settings.min_separation_hz if settings.min_separation_hz is not None else -np.inf
    band = settings.frequency_band_hz or (0.0, np.inf)
    n_free = n * m + (2 * n if response is not None else 0)
    n_eq, n_sep, n_upper = shared.equality_count, shared.separation_count, shared.upper_count
    return Formulation(
        system=system,
        space=space,
        tracking=tracking,
        scaling=scaling,
        layout=Layout(space.size, m, n, response is not None),
        settings=settings,
        response=response,
        structure=structure,
        template=shared,
        data_values=data_values(structure, system, space, scaling, settings, response),
        lbx=np.r_[np.zeros(space.size), np.full(m, band[0]), np.full(n_free, -np.inf)],
        ubx=np.r_[np.ones(space.size), np.full(m, band[1]), np.full(n_free, np.inf)],
        lbg=np.r_[np.zeros(n_eq), np.full(n_sep, min_sep), np.full(n_upper, -np.inf)],
        ubg=np.r_[np.zeros(n_eq), np.full(n_sep, np.inf), np.zeros(n_upper)],
        variable_names=_variable_names(system, space, tracking, response is not None),
        constraint_names=_constraint_names(system, tracking, response is not None)
        + ("body_response_bound",) * n_upper,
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
