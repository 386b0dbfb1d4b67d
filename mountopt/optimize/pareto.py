"""The F1-F2 front by the epsilon-constraint method, its end points found by the search."""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass, replace
from enum import Enum
from typing import TYPE_CHECKING

import numpy as np

from ..arguments import PROBLEM_MADE_BY, require_instance, require_integer
from ..criteria import BodyResponse, Decoupling
from ..errors import InputError
from ..limits import MAX_PARETO_POINTS, check_count
from ..problem import Problem
from ..solvers import Status
from .local import (
    Prepared,
    Solution,
    create_solver,
    failed_solution,
    front_terms,
    off_the_front,
    prepare,
    require_prepared_of,
    settings_of,
    solve,
)
from .multistart import explore, mode_order_of

if TYPE_CHECKING:
    import casadi as ca

# The front's last bound sits this far (relative) above the least F2: at the least F2 exactly,
# the feasible set is one point and its constraint is degenerate, where SQP steps stall.
LAST_MARGIN = 1e-6


class FrontEnd(Enum):
    """The end of the front whose chain of warm starts reached a point."""

    MIN_F1 = "min F1"
    MIN_F2 = "min F2"


@dataclass(frozen=True)
class ParetoFront:
    """F1-F2 trade-off points, from min F1 (no bound on F2) down to min F2. Where an end is
    not a verified optimum (no feasible design: the search's least infeasible one), no bound
    between them is solved: `points` are the two ends, min F1 and min F2 (`ends_only`).
    `reached_from` names, point by point, the end whose sweep gave it."""

    epsilons: tuple[float, ...]  # bounds on F2 / F2_0; inf for the first point (and both ends)
    points: tuple[Solution, ...]
    reached_from: tuple[FrontEnd, ...]
    response_scale_mm: float  # F2_0: F2 at the file's initial design, mm
    ends_only: bool = False

    @property
    def swept_back(self) -> bool:
        """Whether a point of the traced front came from the sweep from the min-F2 end."""
        return not self.ends_only and FrontEnd.MIN_F2 in self.reached_from


def left_out_of_front(problem: Problem) -> list[str]:
    """Warnings of the weighted objective terms that the front leaves out."""
    return [
        f"optimization.objective.{c.key}: the front trades F1 against F2 alone, so this "
        "weighted term is left out of its objective (`solve` takes it)"
        for c in off_the_front(problem.optimization)
    ]


def pareto_front(
    problem: Problem,
    points: int = 9,
    solver: str | None = None,
    progress: Callable[[Iterable], Iterable] | None = None,
    transcription: str | None = None,
    front: Prepared | None = None,
) -> ParetoFront:
    """The epsilon-constraint method: min F1 s.t. F2 / F2_0 <= epsilon, for epsilon evenly spaced
    between the F2 of the min-F1 design and the least F2, each solve warm-started from the one
    before. Where a point of that sweep fails, or the two ends lie in different mode orders (two
    NLPs: the separation pairs follow the start's order, so no sweep crosses from one to the
    other), the bounds are swept again from the min-F2 end in its own order, and each point is
    the better verified optimum of the two (`ParetoFront.reached_from`). Both ends are searched
    (`search.explore`, with the file's `optimization.search`): the best of many local optima,
    not one start's. `transcription` is `prepare`'s; `front` is `prepare(problem, solver,
    bound_response=True, transcription=transcription)` where the caller has it. Where an end is
    not a verified optimum (infeasible: no design meets the constraints), the front is the two
    ends alone: its bounds would span the F2 of designs that are not on it."""
    require_instance("pareto_front", problem, Problem, PROBLEM_MADE_BY)
    check_count("points", require_integer("points", points), 2, MAX_PARETO_POINTS)
    require_prepared_of("pareto_front", "front", front, problem)
    settings = front_terms(settings_of(problem, solver))
    response = settings.criterion(BodyResponse)
    f2_settings = settings.with_criterion(Decoupling(0.0)).with_criterion(
        replace(response, weight=1.0, squared=True)
    )
    f2_problem = replace(problem, optimization=f2_settings)
    minimum = explore(f2_problem, solver=solver, transcription=transcription).solution
    found = explore(
        problem, solver=solver, bound_response=True, transcription=transcription, prepared=front
    )
    first, front = found.solution, found.prepared
    nlp_solver = create_solver(front)
    scale_mm = front.initial.body_response_mm
    if first.optimal.body_response_mm is None or minimum.optimal.body_response_mm is None:
        raise InputError(["optimization.objective.body_response: no body response to bound"])
    if first.status is not Status.OPTIMAL or minimum.status is not Status.OPTIMAL:
        ends = (FrontEnd.MIN_F1, FrontEnd.MIN_F2)
        return ParetoFront((np.inf, np.inf), (first, minimum), ends, scale_mm, ends_only=True)
    high = first.optimal.body_response_mm / scale_mm
    low = minimum.optimal.body_response_mm / scale_mm
    spaced = np.linspace(high, low * (1 + LAST_MARGIN), points)[1:]
    epsilons = (float(np.inf), *map(float, spaced))
    bounds = epsilons[1:]
    progress = progress or (lambda items: items)
    forward = _sweep(front, nlp_solver, first.x, progress(bounds))
    one_order = mode_order_of(first) == mode_order_of(minimum)
    if one_order and all(s.status is Status.OPTIMAL for s in forward):
        return ParetoFront(
            epsilons, (first, *forward), (FrontEnd.MIN_F1,) * len(epsilons), scale_mm
        )
    # within the bounds: an interior-point solver's optimum may sit a relaxation beyond them
    start = np.clip(front.space.normalized(minimum.design_values), 0.0, 1.0)
    back = prepare(problem, solver, design=start, bound_response=True, transcription=transcription)
    backward = _sweep(back, create_solver(back), None, progress(bounds[::-1]), start)[::-1]
    chosen = [_better(f, b) for f, b in zip(forward, backward, strict=True)]
    front_points = (first, *(solution for solution, _ in chosen))
    sides = (FrontEnd.MIN_F1, *(side for _, side in chosen))
    return ParetoFront(epsilons, front_points, sides, scale_mm)


def _sweep(
    prepared: Prepared,
    nlp_solver: ca.Function,
    x: np.ndarray | None,
    bounds: Iterable[float],
    design: np.ndarray | None = None,
) -> list[Solution]:
    """One solve per bound, in turn, each from the last verified optimum (the first from the
    NLP point `x`, or else from the normalized `design`)."""
    solutions = []
    for epsilon in bounds:
        solution = solve(prepared, design, nlp_solver, x0=x, parameter=epsilon)
        if solution.status is Status.OPTIMAL:
            x = solution.x
        solutions.append(solution)
    return solutions


def _better(forward: Solution, backward: Solution) -> tuple[Solution, FrontEnd]:
    """The point of the two sweeps at one bound: a verified optimum before any other, then
    the lower F1 (the forward one where they tie)."""
    if backward.status is not Status.OPTIMAL:
        return forward, FrontEnd.MIN_F1
    if forward.status is not Status.OPTIMAL:
        return backward, FrontEnd.MIN_F2
    if backward.optimal.decoupling < forward.optimal.decoupling:
        return backward, FrontEnd.MIN_F2
    return forward, FrontEnd.MIN_F1


def crashed_front(
    problem: Problem, solver: str | None, message: str, front: Prepared
) -> ParetoFront:
    """The front of a solver that crashed: its initial design alone, marked failed (`front`
    as in `pareto_front`)."""
    name = front.settings.solver.name
    point = failed_solution(problem, solver, f"{name}: {message}", prepared=front)
    return ParetoFront(
        (float("inf"),), (point,), (FrontEnd.MIN_F1,), front.initial.body_response_mm
    )
