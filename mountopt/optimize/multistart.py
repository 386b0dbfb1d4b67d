"""The search for the best of many local optima: screening, distinct starts, local solves.

1. **Screening.** A Latin hypercube sample of the normalized design box (seeded) goes through
   the batched modal analysis. Each design is scored by its F1 plus `PENALTY_PER_HZ` times its
   constraint violation (the criteria's `batch_check`). The separation pairs of a local solve
   follow its start's frequency order, so each design's violation is taken in its own order:
   the problem that a solve started there would solve.
2. **Starts that cover the mode orders.** The file's initial design first. Then the orders
   that the screening finds, ranked by their best score, are visited in turn, round after
   round: each visit starts from the order's best-scored design at least `SPACING` (the
   normalized distance `|x_a - x_b| / sqrt(d)`) from the order's earlier starts; an order
   with no such design left halves its spacing. Two orders are two NLPs, so two basins.
3. **Refinements.** Every `REFINE_EVERY`-th start moves the best verified optimum so far by a
   normal step of `PERTURBATION` per normalized variable (and so does every start once the
   screened ones run out): better optima often lie next to a good one.
4. **Local solves**, one per start, each verified (`solve`), all with one solver (the mode
   order is NLP data). The search stops when `hits` independent starts (the initial and the
   screened ones; refinements start from a found optimum, so they do not count) have reached
   the best verified objective within `tolerance`, when `starts` solves have run, or at the
   safety cap `time_s`.

What this establishes is the best of the local optima found, and how often the starts
reached it. It is not a proof of global optimality; another start may still find better.
A rerun with the same settings and seed repeats every step, the stop included, unless the
time cap stops it (it is far above what the defaults need, and the result says so).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterable
from dataclasses import asdict, dataclass, replace
from enum import StrEnum

import numpy as np

from ..analysis.tracked import TrackedBatch, analyse_batch
from ..arguments import PROBLEM_MADE_BY, require_instance
from ..criteria import Decoupling, Section
from ..criteria.base import Setup
from ..design import DesignSpace
from ..errors import InputError
from ..parallel import Executor, InProcess, digest, kept
from ..problem import Optimization, Problem, SearchSettings
from ..solvers import Status
from .local import Prepared, Solution, create_solver, prepare, require_prepared_of, solve

PENALTY_PER_HZ = 10.0  # screening score: F1 + this times the constraint violation (Hz)
SPACING = 0.4  # first least normalized distance between two starts of one mode order
REFINE_EVERY = 4  # every 4th start refines the best optimum so far (0: never)
PERTURBATION = 0.1  # the refinement's normal step, normalized
SPREAD = ("best", "median", "worst")

Progress = Callable[[Iterable], Iterable]


class Stop(StrEnum):
    """Why the search stopped."""

    CONFIRMED = "confirmed"  # `hits` independent starts reached the best verified optimum
    STARTS = "starts"  # the start budget ran out
    CANDIDATES = "candidates"  # no screened design left, nor a verified optimum to refine
    TIME = "time"  # the safety cap on the search's time
    HELD = "held"  # every design variable held (lower = upper): one design, one start
    INFEASIBLE = "infeasible"  # a criterion proves that no design can be feasible: one start

    def describe(self, settings: SearchSettings) -> str:
        return {
            Stop.CONFIRMED: f"{settings.hits} independent starts reached the best",
            Stop.STARTS: f"the budget of {settings.starts} starts ran out",
            Stop.CANDIDATES: "no screened design was left, nor an optimum to refine",
            Stop.TIME: f"the safety cap of {settings.time_s:g} s was reached (a rerun may "
            "stop elsewhere)",
            Stop.HELD: "every design variable is held (lower = upper): there is one design",
            Stop.INFEASIBLE: "a criterion shows that no design can be feasible",
        }[self]


@dataclass(frozen=True)
class Screening:
    """Designs of the sample, scored; arrays with the design first."""

    designs: np.ndarray  # (N, d) normalized
    orders: np.ndarray  # (N, m) each design's tracked slots in ascending frequency
    objective: np.ndarray  # (N,) F1 where the decoupling is in the objective, else 0
    violation: np.ndarray  # (N,) summed constraint violation (Hz), in each design's own order

    @property
    def score(self) -> np.ndarray:
        return self.objective + PENALTY_PER_HZ * self.violation

    def __len__(self) -> int:
        return len(self.designs)


@dataclass(frozen=True)
class LocalOptimum:
    """A distinct verified local optimum and the starts that reached it."""

    objective: float  # the NLP objective (weighted, normalized)
    decoupling: float  # F1
    hits: int
    order: tuple[str, ...]  # tracked directions in ascending frequency at the optimum
    first_start: int  # 1-based: the first start that reached it
    body_response_mm: float | None = None  # F2, where the problem defines it

    def to_json(self) -> dict:
        response = {} if self.body_response_mm is None else {"F2_mm": self.body_response_mm}
        return {
            "objective": self.objective,
            "F1": self.decoupling,
            **response,
            "hits": self.hits,
            "mode_order": list(self.order),
            "first_start": self.first_start,
        }


@dataclass(frozen=True)
class SearchSummary:
    """How a search went: what it screened, the starts it ran, the optima they reached."""

    settings: SearchSettings
    screened: int
    starts: int  # local solves run, the initial design's included
    results: tuple[float | None, ...]  # each start's verified F1, None where not optimal
    optima: tuple[LocalOptimum, ...]  # distinct verified local optima, best first
    stop: Stop
    screen_s: float = 0.0  # wall-clock times: for timings.json only
    elapsed_s: float = 0.0

    @property
    def distinct_optima(self) -> int:
        return len(self.optima)

    @property
    def best_hits(self) -> int:
        return self.optima[0].hits if self.optima else 0

    @property
    def spread(self) -> tuple[float, float, float] | None:
        """Best, median and worst F1 of the starts' verified local optima."""
        found = [f for f in self.results if f is not None]
        if not found:
            return None
        return min(found), float(np.median(found)), max(found)

    def to_json(self) -> dict:
        """The `search` block of the `--json` document (no wall-clock time in it)."""
        spread = self.spread
        return {
            "screened": self.screened,
            "starts": self.starts,
            "distinct_optima": self.distinct_optima,
            "best_hits": self.best_hits,
            "budget_s": self.settings.time_s,
            "stop": str(self.stop),
            "settings": {
                "screen": self.settings.screen,
                "starts": self.settings.starts,
                "hits": self.settings.hits,
                "tolerance": self.settings.tolerance,
                "seed": self.settings.seed,
            },
            "F1": None if spread is None else dict(zip(SPREAD, spread, strict=True)),
            "optima": [optimum.to_json() for optimum in self.optima],
        }


@dataclass(frozen=True)
class Found:
    """A search's best solution and the prepared problem (start order) that produced it."""

    solution: Solution
    prepared: Prepared


LOCAL = SearchSettings(screen=0, starts=1, hits=1)  # one solve from the initial design


def local_settings(settings: SearchSettings) -> SearchSettings:
    """`--local`: one start, from the initial design, and no screening."""
    return replace(settings, screen=LOCAL.screen, starts=LOCAL.starts, hits=LOCAL.hits)


# --- screening ----------------------------------------------------------------------------


def sample(size: int, count: int, seed: int) -> np.ndarray:
    """`count` points of a Latin hypercube in [0, 1]^size, seeded: each variable's range cut
    into `count` equal strata with one point in each (the strata shuffled per variable), the
    point uniform within its stratum. A few lines of numpy: `scipy.stats.qmc` would do it too,
    but importing `scipy.stats` costs every `mountopt solve` 0.3-0.6 s."""
    rng = np.random.default_rng(seed)
    strata = rng.permuted(np.tile(np.arange(count), (size, 1)), axis=1).T
    return (strata + rng.random((count, size))) / count


SCREEN_CHUNK = 1024  # designs per task of the screening


def screen_chunk(task: tuple[Problem, Optimization, np.ndarray]) -> tuple[np.ndarray, ...]:
    """Each design's mode order, objective and violation (a task: it may run anywhere)."""
    problem, settings, designs = task
    setup = kept(digest(("screen", problem, settings)), lambda: Setup.build(problem, settings))
    space, system = setup.space, setup.system
    parameters = space.parameter_rows(designs, system.parameters.nominal)
    varying = tuple(sorted(set(space.layout.written)))
    batch = analyse_batch(system, parameters, setup.tracking, varying)
    orders = _nlp_orders(batch, setup)
    return orders, _objective(batch, setup), _violation(batch, setup, orders)


def screen(
    prepared: Prepared, count: int, seed: int, executor: Executor | None = None
) -> Screening:
    """The sample of the design box, analysed in batches (on `executor`) and scored."""
    designs = sample(prepared.space.size, count, seed)
    tasks = [
        (prepared.problem, prepared.settings, designs[start : start + SCREEN_CHUNK])
        for start in range(0, count, SCREEN_CHUNK)
    ]
    parts = (executor or InProcess()).map(screen_chunk, tasks)
    orders, objective, violation = (np.concatenate(p) for p in zip(*parts, strict=True))
    return Screening(designs, orders, objective, violation)


def _nlp_orders(batch: TrackedBatch, setup: Setup) -> np.ndarray:
    """The mode order of the NLP that a solve started at each design would solve: the
    design's own frequency order, or the file's `mode_order` for all."""
    if not setup.settings.mode_order:
        return batch.orders
    return np.tile(_fixed_order(setup), (len(batch), 1))


def _fixed_order(setup: Setup) -> np.ndarray:
    directions = setup.tracking.directions
    return np.array([directions.index(d) for d in setup.settings.mode_order])


def _objective(batch: TrackedBatch, setup: Setup) -> np.ndarray:
    """F1 where the decoupling is minimized; the other objective terms (the body response)
    have no batch form, so the screening leaves them out."""
    decoupling = setup.settings.criterion(Decoupling)
    if decoupling is None or decoupling.weight == 0:
        return np.zeros(len(batch))
    return decoupling.batch_check(batch, setup).value


def _violation(batch: TrackedBatch, setup: Setup, orders: np.ndarray) -> np.ndarray:
    """Each design's summed constraint violation under the setup that a solve started there
    would have: the start order `orders` of its row."""
    constraints = [c for c in setup.settings.criteria if c.section is Section.CONSTRAINT]
    total = np.zeros(len(batch))
    keys, inverse = np.unique(orders, axis=0, return_inverse=True)
    for k, key in enumerate(keys):
        rows = np.flatnonzero(inverse.ravel() == k)
        group, own = batch.subset(rows), replace(setup, start_order=tuple(map(int, key)))
        for criterion in constraints:
            checked = criterion.batch_check(group, own)
            if checked is not None:
                total[rows] += checked.violation
    return total


def distinct_starts(
    screening: Screening, initial: np.ndarray, initial_order: np.ndarray, count: int
) -> list[int]:
    """Up to `count` screened designs as starts, covering the mode orders in turn.

    The orders are ranked by their best score and visited round after round; each visit
    takes the order's best-scored design at least the order's spacing (first `SPACING`) from
    its earlier starts, the initial design among them. An order with no such design left
    halves its spacing, so the list ends only when the sample does."""
    if count <= 0 or not len(screening):
        return []
    designs, scale = screening.designs, np.sqrt(screening.designs.shape[1])
    members: dict[bytes, list[int]] = {}
    score = screening.score
    # A design whose fixed point was lost (NaN) has no mode order: its sorted NaNs would
    # form an order of their own, visited every round.
    for index in np.argsort(score, kind="stable")[: int(np.isfinite(score).sum())]:
        members.setdefault(screening.orders[index].tobytes(), []).append(int(index))
    taken: dict[bytes, list[np.ndarray]] = {key: [] for key in members}
    taken.setdefault(initial_order.tobytes(), []).append(initial)
    spacing = dict.fromkeys(members, SPACING)
    chosen: list[int] = []
    while len(chosen) < count and any(members.values()):
        for key, candidates in members.items():
            if len(chosen) == count:
                break
            pick = _next_start(designs, candidates, taken[key], spacing[key] * scale)
            while pick is None and candidates:
                spacing[key] /= 2
                pick = _next_start(designs, candidates, taken[key], spacing[key] * scale)
            if pick is not None:
                candidates.remove(pick)
                taken[key].append(designs[pick])
                chosen.append(pick)
    return chosen


def _next_start(
    designs: np.ndarray, candidates: list[int], taken: list[np.ndarray], distance: float
) -> int | None:
    """The first candidate (best score first) at least `distance` from every taken design."""
    if not taken:
        return candidates[0] if candidates else None
    near = np.array(taken)
    for index in candidates:
        if np.min(np.linalg.norm(near - designs[index], axis=1)) >= distance:
            return index
    return None


# --- the search ---------------------------------------------------------------------------


def _start_order(prepared: Prepared) -> np.ndarray:
    """The mode order of the prepared NLP, as `Screening.orders` gives it."""
    if prepared.settings.mode_order:
        return _fixed_order(prepared.setup)
    return np.array(prepared.setup.start_order)


def mode_order_of(solution: Solution) -> tuple[str, ...]:
    """The tracked directions of a solution's optimum in ascending frequency."""
    modes = sorted(solution.optimal.modes, key=lambda m: m.frequency_hz)
    return tuple(m.direction for m in modes)


def _same(value: float, best: float, tolerance: float) -> bool:
    return abs(value - best) <= tolerance * max(abs(best), 1e-12)


def _optima(solutions: list[Solution], tolerance: float) -> tuple[LocalOptimum, ...]:
    """The distinct verified optima of the starts (objectives within `tolerance`, relative,
    are one), best first."""
    optimal = [(k, s) for k, s in enumerate(solutions) if s.status is Status.OPTIMAL]
    optimal.sort(key=lambda item: (item[1].objective, item[0]))
    groups: list[list[tuple[int, Solution]]] = []
    for item in optimal:
        if groups and _same(item[1].objective, groups[-1][0][1].objective, tolerance):
            groups[-1].append(item)
        else:
            groups.append([item])
    return tuple(
        LocalOptimum(
            objective=float(group[0][1].objective),
            decoupling=float(group[0][1].optimal.decoupling),
            hits=len(group),
            order=mode_order_of(min(group, key=lambda item: item[0])[1]),
            first_start=1 + min(k for k, _ in group),
            body_response_mm=group[0][1].optimal.body_response_mm,
        )
        for group in groups
    )


def _any_optimal(solutions: list[Solution]) -> bool:
    return any(s.status is Status.OPTIMAL for s in solutions)


def _independent_hits(
    solutions: list[Solution], independent: list[bool], settings: SearchSettings
) -> int:
    """How many independent starts (the initial design and the screened ones, not the
    refinements of a found optimum) reached the best verified objective."""
    values = [s.objective for s in solutions if s.status is Status.OPTIMAL]
    if not values:
        return 0
    best = min(values)
    return sum(
        s.status is Status.OPTIMAL and free and _same(s.objective, best, settings.tolerance)
        for s, free in zip(solutions, independent, strict=True)
    )


def _perturbed(
    space: DesignSpace, solutions: list[Solution], rng: np.random.Generator
) -> np.ndarray:
    """A refinement start: the best verified optimum so far, each normalized variable moved
    by a normal step of `PERTURBATION` (clipped to the bounds). Better optima often lie next
    to a good one, in a neighbouring combination of active bounds."""
    best = _best(solutions)
    design = space.normalized(solutions[best].design_values)
    return np.clip(design + rng.normal(0.0, PERTURBATION, design.size), 0.0, 1.0)


def _best(solutions: list[Solution]) -> int:
    """The index of the best start: a verified optimum of the least objective, else the
    design that violates the constraints least (then the best status)."""

    def rank(k: int) -> tuple:
        solution = solutions[k]
        optimal = solution.status is Status.OPTIMAL
        violation = 0.0 if optimal else solution.max_violation
        objective = np.inf if solution.objective is None else solution.objective
        return not optimal, violation, solution.status.rank, objective, k

    return min(range(len(solutions)), key=rank)


def _proven_infeasible(prepared: Prepared) -> list[str]:
    """What the criteria prove: no design can meet them, by the settings alone (the same
    reasons the file's check warns of) or by the system at every design."""
    settings, modes = prepared.settings, len(prepared.tracking)
    return [
        reason
        for c in settings.criteria
        for reason in (
            c.explain_infeasible(settings, modes),
            c.explain_for_every_design(prepared.setup),
        )
        if reason
    ]


def explore(
    problem: Problem,
    settings: SearchSettings | None = None,
    solver: str | None = None,
    progress: Progress | None = None,
    bound_response: bool = False,
    executor: Executor | None = None,
    transcription: str | None = None,
    prepared: Prepared | None = None,
) -> Found:
    """The search (see the module's text) with `settings`, by default the file's
    `optimization.search`. `bound_response` searches the Pareto front's epsilon-constraint
    NLP (with epsilon unbounded: min F1). The screening runs on `executor` (default: in this
    process), in tasks whose results do not depend on where they run. With more than one
    worker, the starts whose designs are already known (the screened ones, up to the next
    refinement) are solved ahead on the workers, and taken in turn: the search stops where
    it would stop here, with the same result. `transcription` is `prepare`'s; `prepared` is
    `prepare(problem, solver, bound_response=..., transcription=...)` where the caller has it
    (the first start's)."""
    begin = time.perf_counter()
    require_prepared_of("explore", "prepared", prepared, problem)
    base = prepared or prepare(
        problem, solver, bound_response=bound_response, transcription=transcription
    )
    settings = settings or base.settings.search
    held = not np.any(base.space.span > 0)
    hopeless = _proven_infeasible(base)
    if held or hopeless:  # no box to sample, or no start could succeed: one is enough
        settings = local_settings(settings)
    initial = base.space.normalized(base.space.initial)
    screening = screen(base, settings.screen, settings.seed, executor) if settings.screen else None
    screen_s = time.perf_counter() - begin
    candidates = (
        []
        if screening is None
        else distinct_starts(screening, initial, _start_order(base), settings.starts - 1)
    )
    queue = [screening.designs[k] for k in candidates] if screening is not None else []
    rng = np.random.default_rng(settings.seed)
    solutions: list[Solution] = []
    designs: list[np.ndarray] = []
    independent: list[bool] = []
    ahead: dict[int, Solution] = {}  # solved on the cluster before their turn
    build = base.build_s
    stop = Stop.STARTS
    for k in (progress or (lambda items: items))(range(settings.starts)):
        refine = bool(REFINE_EVERY) and k % REFINE_EVERY == REFINE_EVERY - 1
        refine = refine and _any_optimal(solutions)
        if k == 0:
            design = initial
        elif refine or not queue:
            if not _any_optimal(solutions):
                stop = Stop.CANDIDATES
                break
            design = _perturbed(base.space, solutions, rng)
            refine = True
        else:
            design = queue.pop(0)
        if k not in ahead and executor is not None and executor.workers > 1 and not refine:
            start = Start(problem, solver, bound_response, transcription)
            ahead = _solve_ahead(executor, start, k, design, queue)
        if k in ahead:
            solution = ahead.pop(k)
        else:
            prepared = (
                base
                if k == 0
                else _prepare_start(problem, solver, design, bound_response, transcription)
            )
            started = time.perf_counter()
            function = create_solver(prepared)
            build += time.perf_counter() - started + (prepared.build_s if k else 0.0)
            solution = solve(prepared, design, function)
        solutions.append(solution)
        designs.append(design)
        independent.append(not refine)
        if settings.hits and _independent_hits(solutions, independent, settings) >= settings.hits:
            stop = Stop.CONFIRMED
            break
        if time.perf_counter() - begin > settings.time_s:
            stop = Stop.TIME
            break
    best = _best(solutions)
    if held:
        stop = Stop.HELD
    elif hopeless:
        stop = Stop.INFEASIBLE
    summary = SearchSummary(
        settings=settings,
        screened=0 if screening is None else len(screening),
        starts=len(solutions),
        results=tuple(
            s.optimal.decoupling if s.status is Status.OPTIMAL else None for s in solutions
        ),
        optima=_optima(solutions, settings.tolerance),
        stop=stop,
        screen_s=screen_s,
        elapsed_s=time.perf_counter() - begin,
    )
    solution = replace(
        solutions[best],
        search=summary,
        wall_s=sum(s.wall_s for s in solutions),
        build_s=build,
    )
    prepared = (
        base
        if best == 0
        else _prepare_start(problem, solver, designs[best], bound_response, transcription)
    )
    return Found(solution, prepared)


def _prepare_start(
    problem: Problem,
    solver: str | None,
    design: np.ndarray,
    bound_response: bool,
    transcription: str | None,
) -> Prepared:
    return prepare(
        problem, solver, design=design, bound_response=bound_response, transcription=transcription
    )


@dataclass(frozen=True)
class Start:
    """What every start of one search shares: the problem and how `prepare` takes it."""

    problem: Problem
    solver: str | None
    bound_response: bool
    transcription: str | None


def solve_start(task: tuple[Start, np.ndarray, bool]) -> Solution:
    """One start of the search, prepared and solved (a task: it may run anywhere; the
    solver is built once per process and structure, as here)."""
    start, design, initial = task
    problem, solver, bound_response = start.problem, start.solver, start.bound_response
    with _ONE_SOLVE:  # a cached CasADi solver is not safe to call from two threads
        prepared = prepare(
            problem,
            solver,
            design=None if initial else design,
            bound_response=bound_response,
            transcription=start.transcription,
        )
        return solve(prepared, design, create_solver(prepared))


_ONE_SOLVE = threading.Lock()  # per process: a worker with several threads solves in turn


def _solve_ahead(
    executor: Executor, start: Start, k: int, design: np.ndarray, queue: list[np.ndarray]
) -> dict[int, Solution]:
    """Starts k, k + 1, ... solved at once on the executor's workers: as many as it has,
    up to the next refinement (whose design depends on the optima before it) and the end of
    the queue. The search takes them in turn and stops where it would have stopped anyway,
    so the result is the one of a search in this process (the rest are discarded)."""
    count = min(executor.workers, len(queue) + 1)
    if REFINE_EVERY:
        phase = k % REFINE_EVERY
        count = min(count, REFINE_EVERY if phase == REFINE_EVERY - 1 else REFINE_EVERY - 1 - phase)
    upcoming = [design, *queue[: count - 1]]
    tasks = [(start, d, k + j == 0) for j, d in enumerate(upcoming)]
    return dict(zip(range(k, k + count), executor.map(solve_start, tasks), strict=True))


def _check_search_settings(settings: SearchSettings) -> None:
    """Settings made in a script take the rules of the file's `optimization.search`: else a
    count of 0 or 2.5 starts failed deep in the search (min() of no solves, range(2.5))."""
    from pydantic import ValidationError

    from ..schema.messages import validation_messages
    from ..schema.models import SearchIn

    try:
        SearchIn.model_validate(asdict(settings))
    except ValidationError as error:
        messages = validation_messages(error, None, ())
        raise InputError([f"settings.{message}" for message in messages]) from None


def search(
    problem: Problem,
    settings: SearchSettings | None = None,
    solver: str | None = None,
    progress: Progress | None = None,
    executor: Executor | None = None,
    transcription: str | None = None,
    prepared: Prepared | None = None,
) -> Solution:
    """The best verified local optimum that the search finds, with its `SearchSummary`
    (`solution.search`). `settings` default to the file's `optimization.search`; `prepared`
    is `prepare(problem, solver, transcription=transcription)` where the caller has it. With
    `optimization.robust` in force, the robust optimum, checked by a Monte Carlo of the
    tolerances beside the nominal optimum (`solution.robustness`, see `robust_search`)."""
    require_instance("search", problem, Problem, PROBLEM_MADE_BY)
    if settings is not None:
        require_instance("search", settings, SearchSettings, "mountopt.problem", "settings")
        _check_search_settings(settings)
    if problem.optimization is not None and problem.optimization.robust is not None:
        from .robust import robust_search

        return robust_search(problem, settings, solver, progress, executor, transcription)
    found = explore(
        problem,
        settings,
        solver,
        progress,
        executor=executor,
        transcription=transcription,
        prepared=prepared,
    )
    return found.solution
