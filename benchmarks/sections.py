"""The measurements of `bench.py`, one function per section, each returning plain data."""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import scipy.linalg
from analytic_peer import analytic_slsqp
from baselines import BaselineRun, evolution, slsqp_fd
from common import Timing, check, repeat, timed

from mountopt.analysis.modal import batch_analysis, batch_body_modes
from mountopt.criteria import Band, Separation
from mountopt.optimize import (
    SOLVERS,
    Prepared,
    Solution,
    clear_caches,
    create_solver,
    prepare,
    search,
    solve,
)
from mountopt.optimize.multistart import LOCAL
from mountopt.problem import Problem, SearchSettings
from mountopt.solvers import Status
from mountopt.synthetic import decoupling_problem, scaled_body
from mountopt.transcription.full_space import transcribe

ROOT = Path(__file__).resolve().parents[1]
OEM = ROOT / "problems" / "oem.yaml"
CONSOLE_SCRIPT = Path(sys.executable).parent / "mountopt"
PRIMER_MASS_FACTOR = 1.15  # the cached runs' solver was built for the engine 15 % heavier


@dataclass(frozen=True)
class Budget:
    """Repetitions and sizes: the full run, or `--quick` to show that everything works."""

    repeats: int = 9  # mountopt and SLSQP-FD on oem.yaml, interleaved
    de_generations: int = 300
    de_population: int = 15  # SciPy's popsize: members = popsize * variables
    de_scalar_repeats: int = 2
    de_vector_repeats: int = 3
    scaling_grid: tuple[tuple[int, int], ...] = (
        *((bodies, mounts) for bodies in (1, 2, 3) for mounts in (3, 4, 6, 8)),
        (2, 16),  # 96 variables on 12 DOF: the large case of the targets
    )
    scaling_repeats: int = 3
    batch_designs: int = 100_000
    loop_designs: int = 3_000
    batch_repeats: int = 5
    search_problems: int = 14  # per size
    search_sizes: tuple[int, ...] = (1, 2, 3)  # bodies: 6, 12 and 18 DOF
    reference_starts: int = 256
    startup_repeats: int = 5
    monte_carlo_samples: int = 1_000_000  # the tolerances' Monte Carlo, in this process
    dask_samples: int = 200_000  # per run on 1, 2 and 4 local dask workers
    dask_workers: tuple[int, ...] = (1, 2, 4)


QUICK = Budget(
    repeats=2,
    de_generations=3,
    de_population=5,
    de_vector_repeats=1,
    scaling_grid=((1, 3), (2, 3), (2, 4)),
    scaling_repeats=1,
    batch_designs=4_000,
    loop_designs=200,
    batch_repeats=1,
    search_problems=1,
    search_sizes=(1,),
    reference_starts=8,
    startup_repeats=1,
    monte_carlo_samples=20_000,
    dask_samples=20_000,
    dask_workers=(1, 2),
)


# --- mountopt on one problem --------------------------------------------------------------


@dataclass(frozen=True)
class MountoptRun:
    prepare_s: float
    create_s: float
    solve_s: float  # warm start, the NLP solve and the verification
    prepared: Prepared
    solution: Solution
    evaluations: int  # every n_call_nlp_* count of the solver's statistics
    solver_reused: bool  # create_solver found it in the cache
    evaluation_s: float  # wall time in the NLP's functions, from the solver's statistics

    @property
    def build_s(self) -> float:
        return self.prepare_s + self.create_s

    @property
    def total_s(self) -> float:
        return self.build_s + self.solve_s


@dataclass(frozen=True)
class Configuration:
    """How mountopt runs: solver and transcription (None: the defaults), and what it may
    reuse. Cold: nothing (every cache cleared, the disk's too). Cached: the solver built for
    the primer, a problem of the same structure with other numbers, in this process. Disk:
    the primer solved in an earlier process (memory cleared, the disk cache kept)."""

    solver: str | None
    transcription: str | None
    reuse: str = "cold"  # "cold", "cached" or "disk"


def run_mountopt(problem: Problem, configuration: Configuration, primer: Problem) -> MountoptRun:
    """From the Problem to a verified Solution: prepare, create_solver, solve; each timed."""
    solver, transcription = configuration.solver, configuration.transcription
    clear_caches()
    if configuration.reuse != "cold":
        solve(prepare(primer, solver, transcription=transcription))
    if configuration.reuse == "disk":
        clear_caches(memory_only=True)
    prepare_s, prepared = timed(lambda: prepare(problem, solver, transcription=transcription))
    hits = SOLVERS.hits
    create_s, function = timed(lambda: create_solver(prepared))
    solve_s, solution = timed(lambda: solve(prepared, solver=function))
    return MountoptRun(
        prepare_s,
        create_s,
        solve_s,
        prepared,
        solution,
        solution.evaluations,
        SOLVERS.hits > hits,
        solution.function_s,
    )


DEFAULT = Configuration(None, None)
CONFIGURATIONS = {  # the default first: every ratio refers to it
    "mountopt": DEFAULT,
    "mountopt_cached": replace(DEFAULT, reuse="cached"),
    "mountopt_reduced_ipopt": Configuration("ipopt", "reduced"),
    "mountopt_reduced_ipopt_cached": Configuration("ipopt", "reduced", "cached"),
    "mountopt_full_ipopt": Configuration("ipopt", "full"),
    "mountopt_full_ipopt_disk": Configuration("ipopt", "full", "disk"),
    "mountopt_full_ipopt_cached": Configuration("ipopt", "full", "cached"),
    "mountopt_full_sqpmethod": Configuration("sqpmethod", "full"),
    "mountopt_full_sqpmethod_cached": Configuration("sqpmethod", "full", "cached"),
}


def solution_design(prepared: Prepared, solution: Solution) -> np.ndarray:
    """The normalized design the solver returned (not clipped), or the initial one."""
    if solution.x is None:
        return prepared.space.normalized(prepared.space.initial)
    return prepared.transcription.unpack(solution.x)[0]


def mountopt_summary(runs: list[MountoptRun]) -> dict[str, Any]:
    last = runs[-1]
    solution = last.solution
    return {
        "time": Timing.of([r.total_s for r in runs]).as_dict(),
        "build": Timing.of([r.build_s for r in runs]).as_dict(),
        "prepare": Timing.of([r.prepare_s for r in runs]).as_dict(),
        "create_solver": Timing.of([r.create_s for r in runs]).as_dict(),
        "solve": Timing.of([r.solve_s for r in runs]).as_dict(),
        "solver_call": Timing.of([r.solution.wall_s for r in runs]).as_dict(),
        # The solver's own work: the solver call less the time in the NLP's functions.
        "solver_own": Timing.of([r.solution.wall_s - r.evaluation_s for r in runs]).as_dict(),
        "iterations": solution.iterations,
        "evaluations": last.evaluations,
        "solver": last.prepared.settings.solver.name,
        "transcription": last.prepared.settings.solver.transcription,
        "solver_reused": all(r.solver_reused for r in runs),
        "solution_evaluations": solution.evaluations,
        "status": solution.status,
        "return_status": solution.return_status,
        "nlp": {
            "variables": last.prepared.transcription.nlp.size[0],
            "constraints": last.prepared.transcription.nlp.size[1],
        },
        **check(last.prepared, solution_design(last.prepared, solution)),
    }


def time_baseline(
    problem: Problem, method: Callable[[Prepared], BaselineRun], repeats: int
) -> tuple[Timing, list[BaselineRun]]:
    """A baseline's runs, each from a freshly prepared system (untimed: mountopt's `prepare`
    builds more than a baseline needs). Its own set-up, the reduced M, K function, is timed."""
    times, runs = [], []
    for _ in range(repeats):
        prepared = prepare(problem)
        elapsed, run = timed(lambda p=prepared: method(p))
        times.append(elapsed)
        runs.append(run)
    return Timing.of(times), runs


def baseline_summary(prepared: Prepared, timing: Timing, runs: list[BaselineRun]) -> dict:
    last = runs[-1]
    return {
        "time": timing.as_dict(),
        "evaluations": last.evaluations,
        "iterations": last.iterations,
        "status": "success" if last.success else "stopped",
        "return_status": last.message,
        **check(prepared, last.design),
    }


def same_problem(budget: Budget, log: Callable[[str], None]) -> dict[str, Any]:
    """oem.yaml: mountopt's configurations, the analytic peer and the emulated workflows,
    interleaved in one process."""
    from mountopt.schema import load_problem

    problem = load_problem(OEM)
    primer = scaled_body(problem, problem.powertrain, PRIMER_MASS_FACTOR)
    first = {
        name: timed(lambda c=configuration: run_mountopt(problem, c, primer))[0]
        for name, configuration in CONFIGURATIONS.items()
        if configuration.reuse == "cold"
    }
    prepared = prepare(problem)
    slsqp_fd(prepared)  # warm-up, as the mountopt runs had theirs
    analytic_slsqp(prepared)
    runs: dict[str, list] = {name: [] for name in CONFIGURATIONS}
    baselines = {"analytic_peer": analytic_slsqp, "slsqp_fd": slsqp_fd}
    baseline_runs: dict[str, list] = {name: [] for name in baselines}
    baseline_times: dict[str, list[float]] = {name: [] for name in baselines}
    for k in range(budget.repeats):
        log(f"  oem repetition {k + 1}/{budget.repeats}")
        for name, configuration in CONFIGURATIONS.items():
            runs[name].append(run_mountopt(problem, configuration, primer))
        for name, method in baselines.items():
            timing, baseline = time_baseline(problem, method, 1)
            baseline_times[name].append(timing.median)
            baseline_runs[name] += baseline
    methods = {
        name: mountopt_summary(runs[name]) | {"first_run_in_process_s": first.get(name)}
        for name in CONFIGURATIONS
    }
    for name in baselines:
        timing = Timing.of(baseline_times[name])
        methods[name] = baseline_summary(prepared, timing, baseline_runs[name])
    methods.update(differential_evolution_runs(problem, prepared, budget, log))
    references = {
        "default": methods["mountopt"]["time"]["median"],
        "default_cached": methods["mountopt_cached"]["time"]["median"],
        "peer": methods["analytic_peer"]["time"]["median"],
    }
    for result in methods.values():
        result["ratios"] = {k: result["time"]["median"] / v for k, v in references.items()}
    return {
        "problem": str(OEM.relative_to(ROOT)),
        "initial_F1": float(prepared.initial.decoupling),
        "design_variables": prepared.space.size,
        "primer_mass_factor": PRIMER_MASS_FACTOR,
        "methods": methods,
    }


def differential_evolution_runs(
    problem: Problem, prepared: Prepared, budget: Budget, log: Callable[[str], None]
) -> dict[str, Any]:
    results = {}
    for name, vectorized, repeats in (
        ("differential_evolution", False, budget.de_scalar_repeats),
        ("differential_evolution_vectorized", True, budget.de_vector_repeats),
    ):
        log(f"  {name} ({repeats} run(s), {budget.de_generations} generations)")
        timing, runs = time_baseline(
            problem,
            lambda p, v=vectorized: evolution(p, budget.de_generations, budget.de_population, 0, v),
            repeats,
        )
        summary = baseline_summary(prepared, timing, runs)
        summary["budget"] = {
            "max_generations": budget.de_generations,
            "popsize": budget.de_population,
            "members": budget.de_population * prepared.space.size,
            "seed": 0,
            "polish": False,
            "updating": "deferred" if vectorized else "immediate",
        }
        results[name] = summary
    return results


# --- scaled against unscaled formulation --------------------------------------------------


def unscaled(prepared: Prepared) -> Prepared:
    """The same NLP in physical units: identity DOF scaling and omega2 = 1."""
    setup = replace(prepared.setup, scaled=False)
    return replace(
        prepared, setup=setup, transcription=transcribe(setup, prepared.settings.criteria)
    )


def scaling_comparison(log: Callable[[str], None]) -> dict[str, Any]:
    from mountopt.schema import load_problem

    problem = load_problem(OEM)
    rows = {}
    for solver in ("ipopt", "sqpmethod"):
        for label, transform in (("scaled", lambda p: p), ("unscaled", unscaled)):
            log(f"  {solver}, {label}")
            prepared = transform(prepare(problem, solver, transcription="full"))
            function = create_solver(prepared)
            elapsed, solution = timed(lambda p=prepared, f=function: solve(p, solver=f))
            rows[f"{solver}_{label}"] = {
                "iterations": solution.iterations,
                "status": solution.status,
                "return_status": solution.return_status,
                "solve_s": elapsed,
                **check(prepared, solution_design(prepared, solution)),
            }
    return rows


# --- cost against problem size ------------------------------------------------------------


SCALING_CONFIGURATIONS = {
    name: CONFIGURATIONS[name]
    for name in ("mountopt", "mountopt_cached", "mountopt_full_ipopt", "mountopt_full_ipopt_cached")
}


def scaling(budget: Budget, log: Callable[[str], None]) -> list[dict[str, Any]]:
    rows = []
    for bodies, mounts in budget.scaling_grid:
        problem = decoupling_problem(seed=100 * bodies + mounts, n_bodies=bodies, n_mounts=mounts)
        primer = scaled_body(problem, problem.powertrain, PRIMER_MASS_FACTOR)
        log(f"  {problem.name}")
        results = {
            name: mountopt_summary(
                [run_mountopt(problem, c, primer) for _ in range(budget.scaling_repeats)]
            )
            for name, c in SCALING_CONFIGURATIONS.items()
        }
        prepared = prepare(problem)
        baselines = {}
        for name, method in (("analytic_peer", analytic_slsqp), ("slsqp_fd", slsqp_fd)):
            timing, baseline = time_baseline(problem, method, budget.scaling_repeats)
            baselines[name] = baseline_summary(prepared, timing, baseline)
        rows.append(
            {
                "problem": problem.name,
                "bodies": bodies,
                "dof": prepared.system.size,
                "mounts": mounts,
                "design_variables": prepared.space.size,
                "initial_F1": float(prepared.initial.decoupling),
                "band_hz": _band(prepared),
                "min_separation_hz": _separation(prepared),
                **results,
                **baselines,
            }
        )
    return rows


def growth(rows: list[dict[str, Any]], method: str, dof: int = 12) -> float | None:
    """The exponent b of time ~ a n^b (n design variables), least squares on logarithms, over
    the rows of `dof` DOF."""
    chosen = [r for r in rows if r["dof"] == dof and method in r]
    if len(chosen) < 2:
        return None
    n = np.log([r["design_variables"] for r in chosen])
    t = np.log([r[method]["time"]["median"] for r in chosen])
    return float(np.polyfit(n, t, 1)[0])


# --- batch modal analysis -----------------------------------------------------------------


def random_parameters(prepared: Prepared, count: int, seed: int) -> np.ndarray:
    """Parameter vectors of oem with the 18 engine-mount positions and stiffnesses drawn
    uniformly within their optimization bounds."""
    space = prepared.space
    designs = np.random.default_rng(seed).uniform(0.0, 1.0, (count, space.size))
    parameters = np.tile(prepared.system.parameters.nominal, (count, 1))
    parameters[:, space.indices] = space.lower + designs * space.span
    return parameters


def scipy_loop(prepared: Prepared, parameters: np.ndarray) -> np.ndarray:
    """One design at a time: `system.matrices(p)`, then `scipy.linalg.eigh`."""
    frequencies = np.empty((len(parameters), prepared.system.size))
    for k, p in enumerate(parameters):
        matrices = prepared.system.matrices(p)
        eigenvalues = scipy.linalg.eigh(matrices.stiffness, matrices.mass)[0]
        frequencies[k] = np.sqrt(np.clip(eigenvalues, 0.0, None)) / (2 * np.pi)
    return frequencies


def batch(budget: Budget, log: Callable[[str], None]) -> dict[str, Any]:
    from mountopt.schema import load_problem

    prepared = prepare(load_problem(OEM))
    system = prepared.system
    parameters = random_parameters(prepared, budget.batch_designs, seed=1)
    batch_analysis(system, parameters[:2000])  # warm-up: the reduced function is cached
    log(f"  batch_analysis of {budget.batch_designs} designs")
    analysis, results = repeat(lambda: batch_analysis(system, parameters), budget.batch_repeats)
    with_modes, _ = repeat(
        lambda: batch_body_modes(batch_analysis(system, parameters), prepared.problem.powertrain),
        budget.batch_repeats,
    )
    log(f"  scipy loop over {budget.loop_designs} designs")
    loop_parameters = parameters[: budget.loop_designs]
    loop, loop_results = repeat(lambda: scipy_loop(prepared, loop_parameters), budget.batch_repeats)
    agreement = np.max(
        np.abs(results[-1].frequencies_hz[: budget.loop_designs] - loop_results[-1])
        / loop_results[-1]
    )
    return {
        "dof": system.size,
        "varied_parameters": prepared.space.size,
        "designs": budget.batch_designs,
        "loop_designs": budget.loop_designs,
        "threads": 2,
        "batch_analysis": analysis.as_dict(),
        "batch_with_body_modes": with_modes.as_dict(),
        "scipy_loop": loop.as_dict(),
        "batch_per_s": budget.batch_designs / analysis.median,
        "batch_with_body_modes_per_s": budget.batch_designs / with_modes.median,
        "loop_per_s": budget.loop_designs / loop.median,
        "speedup": (budget.batch_designs / analysis.median) / (budget.loop_designs / loop.median),
        "max_relative_frequency_difference": float(agreement),
    }


# --- the Monte Carlo of the tolerances -----------------------------------------------------


def _rates(result) -> dict[str, Any]:
    rates = result.monte_carlo
    return {
        "pass_rate": rates.pass_rate,
        "criteria": {c.key: c.pass_rate for c in rates.criteria},
    }


def monte_carlo(budget: Budget, log: Callable[[str], None]) -> dict[str, Any]:
    """oem.yaml's +-10 % uniform tolerances on its 21 stiffnesses at the nominal optimum
    (results/oem/optimized.yaml): the million samples in this process (2 threads), then the
    same seeded work on 1, 2 and 4 local dask workers, checked equal."""
    from mountopt.parallel import executor
    from mountopt.schema import load_problem
    from mountopt.studies.robustness import robustness

    problem = load_problem(OEM)
    design = load_problem(ROOT / "results" / "oem" / "optimized.yaml")
    robustness(problem, design, samples=20_000)  # warm-up: the reduced functions built
    samples = budget.monte_carlo_samples
    log(f"  {samples:,} samples in this process")
    elapsed, result = timed(lambda: robustness(problem, design, samples=samples, seed=0))
    local = {
        "samples": samples,
        "parameters": len(result.tolerances),
        "tolerances": result.tolerances.describe(),
        "time_s": elapsed,
        "per_s": samples / elapsed,
        **_rates(result),
    }
    reference = robustness(problem, design, samples=budget.dask_samples, seed=1)
    runs = []
    for workers in budget.dask_workers:
        with executor(f"local:{workers}") as runner:
            robustness(problem, design, samples=workers * 16_384, executor=runner)  # warm-up
            log(f"  {budget.dask_samples:,} samples on {workers} local dask workers")
            elapsed, on_dask = timed(
                lambda runner=runner: robustness(
                    problem, design, samples=budget.dask_samples, seed=1, executor=runner
                )
            )
        runs.append(
            {
                "workers": workers,
                "time_s": elapsed,
                "per_s": budget.dask_samples / elapsed,
                "same_as_in_process": bool(
                    np.array_equal(on_dask.frequencies_hz, reference.frequencies_hz)
                    and _rates(on_dask) == _rates(reference)
                ),
            }
        )
    return {
        "in_process": local,
        "dask": {"samples": budget.dask_samples, "runs": runs},
        "cores": os.cpu_count(),
    }


# --- the global search -------------------------------------------------------------------


SAME_F1 = 1e-4  # relative: a method "reaches" the reference's F1 within this
SEARCH_SEEDS = 2000  # the bench's problems; the defaults were tuned on seeds 1000-1013


def search_problems(budget: Budget) -> list[Problem]:
    """Seeded random problems with the wide bounds of real studies (0.5x-2x, +-20 mm)."""
    return [
        decoupling_problem(SEARCH_SEEDS + seed, n_bodies=bodies, wide=True)
        for bodies in budget.search_sizes
        for seed in range(budget.search_problems)
    ]


def _search_run(problem: Problem, settings: SearchSettings | None) -> dict[str, Any]:
    """A search (or, with `LOCAL`, one solve from the initial design) from cold caches."""
    clear_caches()
    elapsed, solution = timed(lambda: search(problem, settings))
    optimal = solution.status is Status.OPTIMAL
    return {
        "F1": float(solution.optimal.decoupling) if optimal else None,
        "time_s": elapsed,
        "starts": solution.starts,
        "stop": str(solution.search.stop),
        "distinct_optima": solution.search.distinct_optima,
    }


def _evolution_run(problem: Problem, seconds: float, budget: Budget) -> dict[str, Any]:
    """Differential evolution (batched analyses) stopped once it has used `seconds`."""
    prepared = prepare(problem)
    elapsed, run = timed(
        lambda: evolution(prepared, 100_000, budget.de_population, 0, True, time_limit=seconds)
    )
    checked = check(prepared, run.design)
    feasible = checked["max_violation"] <= 1e-6
    return {
        "F1": checked["F1"] if feasible else None,
        "time_s": elapsed,
        "evaluations": run.evaluations,
        "generations": run.iterations,
        "max_violation": checked["max_violation"],
    }


SEARCH_METHODS = {  # name: the settings of `search` (LOCAL: one solve, no screening)
    "single": LOCAL,
    "starts_16": SearchSettings(starts=16),
    "default": SearchSettings(),
}


def global_search(budget: Budget, log: Callable[[str], None]) -> dict[str, Any]:
    """Hit rates on random problems: the share on which each method reaches the best F1 of a
    `reference_starts`-start search (no early stop) within `SAME_F1` relative."""
    reference = SearchSettings(starts=budget.reference_starts, hits=0)
    rows, problems = [], search_problems(budget)
    for problem in problems:
        log(f"  {problem.name} ({len(rows) + 1} of {len(problems)})")
        runs = {"reference": _search_run(problem, reference)}
        runs.update({name: _search_run(problem, s) for name, s in SEARCH_METHODS.items()})
        runs["evolution"] = _evolution_run(problem, runs["default"]["time_s"], budget)
        best_f1 = runs["reference"]["F1"]
        known = min(r["F1"] for r in runs.values() if r["F1"] is not None)
        for run in runs.values():
            run["hit"] = _reaches(run["F1"], best_f1)
            run["hit_best_known"] = _reaches(run["F1"], known)
        dof = 6 * len(problem.bodies)
        rows.append({"problem": problem.name, "dof": dof, "best_known_F1": known, **runs})
    return {
        "problems": len(rows),
        "reference_starts": budget.reference_starts,
        "same_F1": SAME_F1,
        "defaults": SearchSettings().__dict__,
        "rows": rows,
        "summary": _search_summary(rows),
        "oem": _oem_search(log),
    }


def _reaches(f1: float | None, reference: float | None) -> bool:
    return f1 is not None and reference is not None and f1 <= reference * (1 + SAME_F1)


def _search_summary(rows: list[dict[str, Any]]) -> dict[str, Any]:
    summary = {}
    for name in ("single", *tuple(SEARCH_METHODS)[1:], "evolution", "reference"):
        for dof in (None, *sorted({r["dof"] for r in rows})):
            chosen = [r[name] for r in rows if dof is None or r["dof"] == dof]
            summary[f"{name}@{dof or 'all'}"] = {
                "problems": len(chosen),
                "hit_rate": float(np.mean([r["hit"] for r in chosen])),
                "hit_rate_best_known": float(np.mean([r["hit_best_known"] for r in chosen])),
                "median_time_s": float(np.median([r["time_s"] for r in chosen])),
                "max_time_s": float(np.max([r["time_s"] for r in chosen])),
                "mean_starts": float(np.mean([r.get("starts", 0) for r in chosen])),
            }
    return summary


def _oem_search(log: Callable[[str], None]) -> dict[str, Any]:
    from mountopt.schema import load_problem

    log("  the default search on oem.yaml")
    problem = load_problem(OEM)
    clear_caches()
    elapsed, solution = timed(lambda: search(problem))
    return {
        "time_s": elapsed,
        "screen_s": solution.search.screen_s,
        "starts": solution.starts,
        "best_hits": solution.search.best_hits,
        "distinct_optima": solution.search.distinct_optima,
        "stop": str(solution.search.stop),
        "best_F1": float(solution.optimal.decoupling),
        "status": str(solution.status),
    }


# --- start-up of the command line ---------------------------------------------------------


def _run_once(command: list[str], environment: dict[str, str]) -> tuple[float, int, str]:
    start = time.perf_counter()
    done = subprocess.run(
        command, cwd=ROOT, env=environment, capture_output=True, text=True, timeout=300
    )
    elapsed = time.perf_counter() - start
    error = (done.stderr.strip().splitlines()[-1:] or [""])[0] if done.returncode else ""
    return elapsed, done.returncode, error


def command_times(
    arguments: list[str], repeats: int, environment: dict[str, str]
) -> dict[str, Any]:
    times, codes, error = [], [], ""
    _run_once([str(CONSOLE_SCRIPT), *arguments], environment)  # warm-up: caches, not counted
    for _ in range(repeats):
        elapsed, code, message = _run_once([str(CONSOLE_SCRIPT), *arguments], environment)
        times.append(elapsed)
        codes.append(code)
        error = message or error
    return {"time": Timing.of(times).as_dict(), "exit_codes": codes, "error": error}


def _quoted(part: str) -> str:
    return f'"{part}"' if " " in part else part


def paired_times(
    commands: dict[str, list[str]], repeats: int, environment: dict[str, str]
) -> dict[str, Any]:
    """Whole-process times of two commands run in turn, A B A B ..., and the ratio A / B of
    each pair: a ratio that holds while the machine's speed drifts."""
    (name_a, a), (name_b, b) = commands.items()
    for command in (a, b):  # warm-up: bytecode and file caches, not counted
        _run_once(command, environment)
    runs: dict[str, list] = {name_a: [], name_b: []}
    for _ in range(repeats):
        for name, command in ((name_a, a), (name_b, b)):
            runs[name].append(_run_once(command, environment))
    ratios = [ra[0] / rb[0] for ra, rb in zip(runs[name_a], runs[name_b], strict=True)]
    result: dict[str, Any] = {
        name: {
            "command": " ".join(
                Path(command[0]).name if k == 0 else _quoted(part) for k, part in enumerate(command)
            ),
            "time": Timing.of([r[0] for r in done]).as_dict(),
            "exit_codes": [r[1] for r in done],
        }
        for (name, command), done in zip(commands.items(), runs.values(), strict=True)
    }
    result["ratio"] = Timing.of(ratios).as_dict()
    return result


# What a bare process of the same libraries costs: the floor of a command's process.
IMPORTS = "import casadi, pydantic, yaml, click"
FIGURE = (
    "; import io; from matplotlib.figure import Figure; figure = Figure(); "
    "figure.subplots().bar([0, 1], [1, 2]); figure.savefig(io.BytesIO(), format='png')"
)
# The same libraries put to use as `modes` uses them, and no more: `import pydantic` alone
# loads little, its schema machinery (and its scan of the installed packages for plugins)
# comes with the first model; tabulate reads its version from the package metadata.
LIBRARIES_IN_USE = (
    "; import tabulate; Model = pydantic.create_model('Model', x=(float, ...)); "
    "Model.model_validate({'x': 1.0}); tabulate.tabulate([[1.0, 2.0]], headers=['a', 'b'])"
)


def startup(budget: Budget, environment: dict[str, str], log: Callable[[str], None]) -> dict:
    """Whole-process wall time of the console script, as a user waits for it, each command
    paired with the bare process of what it imports (A B A B ...)."""
    problem = str(OEM.relative_to(ROOT))
    script, python = str(CONSOLE_SCRIPT), sys.executable
    results = {}
    with tempfile.TemporaryDirectory() as folder:
        log(f"  mountopt --version ({budget.startup_repeats} runs)")
        results["version"] = {"command": "mountopt --version"} | command_times(
            ["--version"], budget.startup_repeats, environment
        )
        pairs = {
            "solve_vs_imports": {
                "solve": [
                    script,
                    "solve",
                    problem,
                    "--local",
                    "--out",
                    os.path.join(folder, "oem"),
                ],
                "imports_and_figure": [python, "-c", IMPORTS + FIGURE],
            },
            "modes_vs_imports": {
                "modes": [script, "modes", problem],
                "imports": [python, "-c", IMPORTS],
            },
            "libraries_vs_imports": {
                "libraries_in_use": [python, "-c", IMPORTS + LIBRARIES_IN_USE],
                "imports": [python, "-c", IMPORTS],
            },
            "frf_vs_compare": {
                "frf": [
                    script,
                    "frf",
                    problem,
                    "--excitation",
                    "idle",
                    "--loss-factor",
                    "0.1",
                    "--out",
                    folder,
                ],
                "compare": [script, "compare", problem, "--out", folder],
            },
        }
        for name, commands in pairs.items():
            log(f"  {' against '.join(commands)}, paired ({budget.startup_repeats} pairs)")
            results[name] = paired_times(commands, budget.startup_repeats, environment)
    results["solve_vs_imports"]["solve"]["command"] = (
        f"mountopt solve {problem} --local --out <tmp>"
    )
    return results


def _band(prepared: Prepared) -> list[float]:
    band = prepared.settings.criterion(Band)
    return [band.lower_hz, band.upper_hz] if band else []


def _separation(prepared: Prepared) -> float | None:
    separation = prepared.settings.criterion(Separation)
    return separation.min_hz if separation else None


# --- what a build could be: the alternatives measured -------------------------------------


def _median_ms(function: Callable[[], Any], runs: int) -> float:
    return 1e3 * repeat(function, runs)[0].median


def build_alternatives(budget: Budget, log: Callable[[str], None]) -> dict[str, Any]:
    """oem.yaml: each build-cost alternative against the one mountopt uses (ms, medians)."""
    import casadi as ca

    from mountopt import model
    from mountopt.numeric import Buffered, dense
    from mountopt.schema import load_problem

    log("  build alternatives")
    runs = max(3, budget.startup_repeats)
    problem = load_problem(OEM)
    prepared = prepare(problem)
    system = prepared.system

    def build_elements() -> list:
        model.ELEMENT_FUNCTIONS.clear()
        model.BODY_FUNCTIONS.clear()
        return [model.element_function(e) for e in problem.elements] + [model.body_function()]

    def build_system_function() -> ca.Function:
        build_elements()  # cold: the element functions too
        return model._build_function(problem, system.topology)

    def inlined_to_sx() -> ca.Function:
        p = ca.SX.sym("p", len(system.parameters))
        return ca.Function("system", [p], function.call([p], True, False))

    values = system.parameters.nominal
    results: dict[str, Any] = {
        "system_mapped_build (used)": _median_ms(build_system_function, runs),
        "element_functions_build": _median_ms(build_elements, runs),
    }
    function = build_system_function()
    results["system_sx_inline_build"] = _median_ms(inlined_to_sx, runs)
    mapped_buffer = Buffered(dense(function))
    expanded_buffer = Buffered(dense(inlined_to_sx()))
    results["system_evaluation_us (used)"] = 1e3 * _median_ms(lambda: mapped_buffer(values), 200)
    results["system_sx_evaluation_us"] = 1e3 * _median_ms(lambda: expanded_buffer(values), 200)
    results["system_dm_evaluation_us"] = 1e3 * _median_ms(lambda: function(values), 200)

    def element_jacobian(options: dict) -> ca.Function:
        mount, cg_a, cg_b = (ca.SX.sym(n, k) for n, k in (("m", 16), ("a", 3), ("b", 3)))
        deflection = model._mount_deflection(mount, cg_a, cg_b)
        stiffness = deflection.T @ ca.diag(mount[3:6]) @ deflection
        jacobian = ca.jacobian(ca.vec(stiffness), mount[:6])
        return ca.Function("dk", [mount, cg_a, cg_b], [jacobian], options)

    results["element_jacobian_build"] = _median_ms(lambda: element_jacobian({}), runs)
    results["element_jacobian_cse_build"] = _median_ms(
        lambda: element_jacobian({"cse": True}), runs
    )
    results["element_jacobian_instructions"] = element_jacobian({}).n_instructions()
    results["element_jacobian_cse_instructions"] = element_jacobian({"cse": True}).n_instructions()
    results["element_deflection_build (used)"] = _median_ms(
        lambda: (model.MOUNT_FUNCTIONS.clear(), model.mount_deflection()), runs
    )
    hessian = prepared.transcription.evaluator._hessian.function
    saved = hessian.serialize()
    results["reduced_criteria_hessian_load"] = _median_ms(
        lambda: ca.Function.deserialize(saved), runs
    )
    full = prepare(problem, "ipopt", transcription="full")
    with tempfile.TemporaryDirectory() as folder:
        path = os.path.join(folder, "solver.casadi")

        def build_full() -> Any:
            clear_caches()
            return create_solver(full)

        results["full_ipopt_solver_build"] = _median_ms(build_full, runs)
        build_full().save(path)
        results["full_ipopt_solver_load"] = _median_ms(lambda: ca.Function.load(path), runs)
    return results
