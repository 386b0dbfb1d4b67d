"""Prepare, solve and verify the decoupling optimization; multi-start.

`prepare` builds everything up to the NLP (system, design space, tracking, scaling,
formulation) so that a caller may inspect or export it; `solve` creates the solver, runs it from
a warm start and verifies the result with the numeric modal analysis, which uses no NLP
variable. The frequencies and rates reported are the verified ones.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field, replace

import casadi as ca
import numpy as np

from . import solvers
from .cache import StructureCache, clear_all
from .design import DesignSpace, design_space
from .errors import InputError
from .formulation import (
    Formulation,
    ResponseTarget,
    Tracking,
    formulate,
    make_scaling,
    tracking_at,
    unpack,
    warm_start,
)
from .modal import ModalResult, analyse, body_modes, mac
from .model import System, build_system
from .problem import Optimization, Problem
from .response import cg_displacement, harmonic_response, load_vector

AGREEMENT_TOLERANCE = 1e-6  # NLP eigenpairs vs. the numeric analysis (Hz relative; rates)
VIOLATION_TOLERANCE = 1e-6  # Hz for band and separation; fraction of range for design bounds
UNBOUNDED = 1e6  # epsilon of an F2 / F2_0 bound that does not bind


@dataclass(frozen=True)
class ModeReport:
    """A tracked mode as the numeric modal analysis gives it."""

    direction: str
    index: int  # 0-based, in the variant's frequency order
    frequency_hz: float
    decoupling: float  # energy fraction in the tracked direction
    energy: dict[str, float]


@dataclass(frozen=True)
class DesignReport:
    modes: tuple[ModeReport, ...]
    decoupling: float  # F1 = n - sum of the rates
    body_response_mm: float | None  # F2, in mm
    violation: float  # of band and separation, Hz


@dataclass(frozen=True)
class Solution:
    problem: str
    variant: str
    powertrain: str
    status: str  # "optimal" | "infeasible" | "not_converged" | "failed"
    message: str
    solver: str
    return_status: str
    iterations: int
    wall_s: float  # solver time, summed over starts
    build_s: float  # model, formulation and solver set-up
    evaluations: int
    objective: float | None  # the NLP's objective (weighted, normalized) at the solution
    design_values: np.ndarray  # SI
    design: dict[str, float | list[float]]  # file units, by path
    initial: DesignReport
    optimal: DesignReport
    max_violation: float
    starts: int = 1
    start_objectives: tuple[float | None, ...] = ()
    x: np.ndarray | None = field(default=None, repr=False)


@dataclass(frozen=True)
class Prepared:
    problem: Problem
    settings: Optimization
    system: System
    space: DesignSpace
    formulation: Formulation
    response: ResponseTarget | None  # the body response reported as F2
    initial: DesignReport
    build_s: float


def _settings(problem: Problem, solver: str | None) -> Optimization:
    if problem.optimization is None:
        raise InputError([f"{problem.source or 'problem'}: the file has no `optimization` block"])
    settings = problem.optimization
    return replace(settings, solver=solver) if solver else settings


def _response_target(problem: Problem, settings: Optimization) -> ResponseTarget | None:
    if settings.response_excitation is None or settings.response_body is None:
        return None
    return ResponseTarget(problem.excitations[settings.response_excitation], settings.response_body)


def _violation(settings: Optimization, tracking: Tracking, frequencies: np.ndarray) -> float:
    worst = 0.0
    if settings.frequency_band_hz:
        low, high = settings.frequency_band_hz
        worst = max(worst, float(np.max(np.maximum(low - frequencies, frequencies - high))))
    if settings.min_separation_hz is not None:
        for a, b in tracking.neighbours():
            worst = max(worst, settings.min_separation_hz - (frequencies[b] - frequencies[a]))
    return max(worst, 0.0)


def _mode_reports(result: ModalResult, tracking: Tracking, indices: list[int]) -> tuple:
    return tuple(
        ModeReport(
            direction=direction,
            index=j,
            frequency_hz=float(result.frequencies_hz[j]),
            decoupling=float(result.energy[row, j]),
            energy=dict(zip(result.dof_labels, map(float, result.energy[:, j]), strict=True)),
        )
        for direction, row, j in zip(tracking.directions, tracking.rows, indices, strict=True)
    )


def assess(
    formulation: Formulation,
    target: ResponseTarget | None,
    design: np.ndarray,
    shapes: np.ndarray | None = None,
) -> tuple[DesignReport, ModalResult, list[int]]:
    """The numeric analysis of a normalized design, with each tracked slot's mode.

    Without NLP shapes, slots take the modes `body_modes` assigns to their directions; with
    them, each slot takes the numeric mode of highest MAC. `target` is the body response to
    report (F2), whether or not it is in the objective.
    """
    system, space, tracking = formulation.system, formulation.space, formulation.tracking
    p = space.parameters(np.clip(design, 0.0, 1.0), system.parameters.nominal)
    matrices = system.matrices(p)
    result = analyse(system, p)
    if shapes is None:
        by_direction = {t.direction: t.mode_index for t in body_modes(result, tracking.body)}
        indices = [by_direction[d] for d in tracking.directions]
    else:
        indices = [
            int(np.argmax(mac(matrices.mass, shapes[:, j], result.shapes)))
            for j in range(shapes.shape[1])
        ]
    reports = _mode_reports(result, tracking, indices)
    frequencies = np.array([r.frequency_hz for r in reports])
    response_mm = None
    if target is not None:
        q = harmonic_response(
            matrices, target.excitation.frequency_hz, load_vector(system, target.excitation)
        )
        response_mm = 1000 * cg_displacement(system, q, target.body)
    report = DesignReport(
        modes=reports,
        decoupling=len(reports) - sum(r.decoupling for r in reports),
        body_response_mm=response_mm,
        violation=_violation(formulation.settings, tracking, frequencies),
    )
    return report, result, indices


def prepare(
    problem: Problem,
    solver: str | None = None,
    mode_order: tuple[str, ...] | None = None,
    design: np.ndarray | None = None,
    bound_response: bool = False,
) -> Prepared:
    """Builds the system, design space, tracking at the start, scaling and the NLP.

    `design` (normalized) sets the start whose frequency order the tracking takes.
    `bound_response` makes the epsilon-constraint NLP of the Pareto front: minimize F1 with
    F2 / F2_0 <= epsilon, a parameter.
    """
    start = time.perf_counter()
    settings = _settings(problem, solver)
    if bound_response:
        settings = replace(settings, decoupling_weight=1.0, response_weight=0.0)
    solvers.resolve(settings.solver, settings.solver_options, where="optimization.solver.name")
    system = build_system(problem, settings.variant)
    space = design_space(settings.variables, system.parameters)
    x_initial = space.normalized(space.initial)
    at_initial = analyse(system, space.parameters(x_initial, system.parameters.nominal))
    at_start = (
        at_initial
        if design is None
        else analyse(system, space.parameters(design, system.parameters.nominal))
    )
    tracking, _ = tracking_at(
        system, at_start, problem.powertrain, mode_order or settings.mode_order
    )
    _, tracked_initial = tracking_at(system, at_initial, problem.powertrain)
    target = _response_target(problem, settings)
    if bound_response and target is None:
        raise InputError(
            [
                "optimization.objective.body_response.excitation: the Pareto front of F1 and F2 "
                "needs an excitation for the body response"
            ]
        )
    # No response variables unless F2 is in the objective or bounded.
    in_nlp = target if settings.response_weight > 0 or bound_response else None
    scaling = make_scaling(system, space, tracked_initial, settings, target)
    formulation = formulate(system, space, tracking, scaling, settings, in_nlp, bound_response)
    initial, _, _ = assess(formulation, target, x_initial)
    return Prepared(
        problem, settings, system, space, formulation, target, initial, time.perf_counter() - start
    )


SOLVERS: StructureCache[ca.Function] = StructureCache(size=32)


def create_solver(prepared: Prepared) -> ca.Function:
    """The NLP solver of the prepared problem's structure and solver settings.

    Built once per process and kept (the last 32): the problem's numbers are NLP parameters,
    so another problem of the same structure (topology, design variables, tracked modes)
    reuses it. Building is mostly CasADi's symbolic Hessian; reuse skips it."""
    settings = prepared.settings
    options = json.dumps(settings.solver_options, sort_keys=True, default=repr)
    key = (prepared.formulation.structure, settings.solver, options)
    return SOLVERS.get(
        key,
        lambda: solvers.build(prepared.formulation.nlp(), settings.solver, settings.solver_options),
    )


def clear_caches() -> None:
    """Forget every built solver, NLP template and system function (for cold timings)."""
    clear_all()


def _bounds(formulation: Formulation, parameter: float | None = None) -> dict[str, np.ndarray]:
    bounds = {
        "lbx": formulation.lbx,
        "ubx": formulation.ubx,
        "lbg": formulation.lbg,
        "ubg": formulation.ubg,
    }
    # No bound on F2 by default; a finite stand-in for inf, which would make g infinite.
    bounds["p"] = formulation.parameter_values(UNBOUNDED if parameter is None else parameter)
    return bounds


def _disagreements(
    report: DesignReport, indices: list[int], frequencies: np.ndarray, rates: np.ndarray
) -> list[str]:
    problems = []
    if len(set(indices)) < len(indices):
        problems.append("two tracked eigenpairs converged to the same mode")
    for mode, frequency, rate in zip(report.modes, frequencies, rates, strict=True):
        if abs(mode.frequency_hz - frequency) > AGREEMENT_TOLERANCE * max(1.0, frequency):
            problems.append(
                f"mode {mode.direction}: the NLP's {frequency:.7f} Hz is not the "
                f"analysis' {mode.frequency_hz:.7f} Hz"
            )
        elif abs(mode.decoupling - rate) > AGREEMENT_TOLERANCE:
            problems.append(
                f"mode {mode.direction}: the NLP's rate {rate:.7f} is not the "
                f"analysis' {mode.decoupling:.7f}"
            )
    return problems


def _impossible_band(settings: Optimization, modes: int) -> str | None:
    band, separation = settings.frequency_band_hz, settings.min_separation_hz
    if band is None or separation is None or modes < 2:
        return None
    needed = (modes - 1) * separation
    if band[1] - band[0] >= needed:
        return None
    return (
        f"the band {band[0]:g}-{band[1]:g} Hz cannot hold {modes} modes {separation:g} Hz "
        f"apart (that needs {needed:g} Hz)"
    )


def verify(prepared: Prepared, run: solvers.SolverRun, build_s: float) -> Solution:
    """Re-analyses the solver's design numerically and decides the final status.

    Not optimal when the NLP's eigenpairs disagree with the analysis beyond 1e-6 (a mode
    swapped, or two slots found the same mode) or a constraint is violated beyond 1e-6.
    """
    formulation, space = prepared.formulation, prepared.space
    if run.x is None:
        design = space.normalized(space.initial)
        return _solution(
            prepared,
            run,
            design,
            prepared.initial,
            build_s,
            run.status,
            run.message or f"{run.solver} failed",
        )
    design, frequencies, shapes = unpack(formulation, run.x)
    report, _, indices = assess(formulation, prepared.response, design, shapes)
    rates = np.array(formulation.terms(run.x)[2]).ravel()
    problems = _disagreements(report, indices, frequencies, rates)
    bound_violation = float(np.max(np.maximum(-design, design - 1.0), initial=0.0))
    violation = max(report.violation, bound_violation)
    if violation > VIOLATION_TOLERANCE:
        problems.append(f"constraints violated by {violation:.3g} in the verified design")
    status, message = run.status, run.return_status
    if status == "optimal" and problems:
        status = "not_converged"
    if problems:
        message = f"{run.return_status}; verification: " + "; ".join(problems)
    hint = _impossible_band(prepared.settings, len(frequencies))
    if status != "optimal" and hint:
        message = f"{message}; {hint}"
    return _solution(prepared, run, design, report, build_s, status, message, violation)


def _solution(
    prepared: Prepared,
    run: solvers.SolverRun,
    design: np.ndarray,
    report: DesignReport,
    build_s: float,
    status: str,
    message: str,
    violation: float | None = None,
) -> Solution:
    space = prepared.space
    values = space.values(np.clip(design, 0.0, 1.0))
    return Solution(
        problem=prepared.problem.name,
        variant=prepared.system.variant.name,
        powertrain=prepared.problem.powertrain,
        status=status,
        message=message,
        solver=prepared.settings.solver,
        return_status=run.return_status,
        iterations=run.iterations,
        wall_s=run.wall_s,
        build_s=build_s,
        evaluations=run.evaluations,
        objective=run.objective,
        design_values=values,
        design=space.by_path(values),
        initial=prepared.initial,
        optimal=report,
        max_violation=report.violation if violation is None else violation,
        x=run.x,
    )


def solve(
    prepared: Prepared,
    design: np.ndarray | None = None,
    solver: ca.Function | None = None,
    x0: np.ndarray | None = None,
    parameter: float | None = None,
) -> Solution:
    """One solve, verified. It starts from the NLP point `x0`, or else from the warm start of
    a normalized design (default: the initial one). `parameter` is the Pareto front's epsilon."""
    start = time.perf_counter()
    solver = solver or create_solver(prepared)
    build_s = prepared.build_s + time.perf_counter() - start
    if x0 is None:
        x_design = prepared.space.normalized(prepared.space.initial) if design is None else design
        x0 = warm_start(prepared.formulation, x_design)
    bounds = _bounds(prepared.formulation, parameter)
    run = solvers.run(solver, prepared.settings.solver, x0, bounds)
    return verify(prepared, run, build_s)


def _better(candidate: Solution, best: Solution | None) -> bool:
    if best is None:
        return True
    rank = {"optimal": 0, "not_converged": 1, "infeasible": 2, "failed": 3}
    if rank[candidate.status] != rank[best.status]:
        return rank[candidate.status] < rank[best.status]
    return (candidate.optimal.decoupling, candidate.objective or np.inf) < (
        best.optimal.decoupling,
        best.objective or np.inf,
    )


def multi_start(
    problem: Problem,
    starts: int = 0,
    seed: int = 0,
    solver: str | None = None,
    progress: Callable[[Iterable], Iterable] | None = None,
) -> Solution:
    """The nominal start plus `starts` seeded random designs inside the bounds; the best
    verified solution wins. Each start tracks the modes in its own frequency order, unless the
    file fixes one. A solver is built once per tracking order and then reused (`create_solver`)."""
    base = prepare(problem, solver)
    rng = np.random.default_rng(seed)
    designs = [base.space.normalized(base.space.initial)]
    designs += [rng.uniform(0.0, 1.0, base.space.size) for _ in range(starts)]
    best, objectives, wall, build = None, [], 0.0, base.build_s
    for design in (progress or (lambda items: items))(designs):
        prepared = base if design is designs[0] else prepare(problem, solver, design=design)
        begin = time.perf_counter()
        nlp_solver = create_solver(prepared)
        build += time.perf_counter() - begin + (0.0 if prepared is base else prepared.build_s)
        solution = solve(prepared, design, nlp_solver)
        wall += solution.wall_s
        objectives.append(solution.objective if solution.status == "optimal" else None)
        if _better(solution, best):
            best = solution
    assert best is not None
    return replace(
        best, starts=len(designs), start_objectives=tuple(objectives), wall_s=wall, build_s=build
    )


def failed_solution(problem: Problem, solver: str | None, message: str) -> Solution:
    """A solution marked failed, at the initial design, for a solver that crashed."""
    prepared = prepare(problem, solver)
    run = solvers.SolverRun(
        "failed", prepared.settings.solver, "crashed", 0, 0.0, None, None, message=message
    )
    return verify(prepared, run, prepared.build_s)


@dataclass(frozen=True)
class ParetoFront:
    """F1-F2 trade-off points, from min F1 (no bound on F2) down to min F2."""

    epsilons: tuple[float, ...]  # bounds on F2 / F2_0; inf for the first point
    points: tuple[Solution, ...]
    response_scale_mm: float  # F2_0


def pareto_front(
    problem: Problem,
    points: int = 9,
    solver: str | None = None,
    progress: Callable[[Iterable], Iterable] | None = None,
) -> ParetoFront:
    """The epsilon-constraint method: min F1 s.t. F2 / F2_0 <= epsilon, for epsilon evenly
    spaced between the F2 of the min-F1 design and the least F2, each solve warm-started from
    the one before."""
    front = prepare(problem, solver, bound_response=True)
    nlp_solver = create_solver(front)
    settings = _settings(problem, solver)
    f2_problem = replace(
        problem, optimization=replace(settings, decoupling_weight=0.0, response_weight=1.0)
    )
    minimum = solve(prepare(f2_problem, solver))
    scale_mm = 1000 * front.formulation.scaling.response
    first = solve(front, solver=nlp_solver)
    if first.optimal.body_response_mm is None or minimum.optimal.body_response_mm is None:
        raise InputError(["optimization.objective.body_response: no body response to bound"])
    high = first.optimal.body_response_mm / scale_mm
    low = minimum.optimal.body_response_mm / scale_mm
    epsilons = [np.inf, *np.linspace(high, low, max(points - 1, 1) + 1)[1:]]
    solutions, x = [first], first.x
    for epsilon in (progress or (lambda items: items))(epsilons[1:]):
        solution = solve(front, solver=nlp_solver, x0=x, parameter=float(epsilon))
        if solution.status == "optimal":
            x = solution.x
        solutions.append(solution)
    return ParetoFront(tuple(float(e) for e in epsilons), tuple(solutions), scale_mm)
