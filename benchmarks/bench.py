"""mountopt against the tools an engineer would otherwise use: `make bench`.

Writes results/bench.json (every raw number) and results/bench.md (the tables, the machine,
the versions and each target met or missed). `--quick` runs small budgets, only to show that
everything works; `--out DIR` writes elsewhere.

The benchmark process runs with OPENBLAS_NUM_THREADS=1 unless the caller set it: on this
2-core machine OpenBLAS threads make SciPy's SLSQP several times slower on these tiny
matrices, and the comparison should favour no one. The console-script timings use the
caller's own environment (with bytecode caches allowed), each command run once uncounted
first.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import report_md  # no numpy: it must load after the BLAS thread count is set

ROOT = Path(__file__).resolve().parents[1]
TARGET_PEER_COLD = 2.0  # oem, cold: at least this much faster than the analytic peer
TARGET_PEER_CACHED = 3.0
TARGET_PEER_LARGE_COLD = 2.0  # 96 variables, cold
LARGE = (2, 16)  # bodies and mounts of the large case: 96 variables on 12 DOF
TARGET_SLSQP_RATIO = 50.0
TARGET_DE_RATIO = 1000.0
TARGET_BATCH_PER_S = 50_000.0
TARGET_SOLVE_PROCESS_S = 2.0
TARGET_SOLVE_TO_IMPORTS = 1.25  # the whole solve process against the bare imports and figure
TARGET_MODES_TO_IMPORTS = 1.3
TARGET_VERSION_S = 0.1
TARGET_FRF_TO_COMPARE = 1.5
TARGET_SEARCH_HIT_RATE = 0.95
TARGET_MONTE_CARLO_SAMPLES = 1_000_000
SAME_OBJECTIVE = 1e-6  # F1 "at least as good" within this


def _log(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


def arguments(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="small budgets, a few seconds")
    parser.add_argument(
        "--out", type=Path, default=ROOT / "results", help="folder for bench.json and bench.md"
    )
    return parser.parse_args(argv)


def _as_good(method: dict[str, Any], reference: dict[str, Any]) -> bool:
    """F1 at least as good as the reference's, and the method's design feasible."""
    return method["F1"] <= reference["F1"] + SAME_OBJECTIVE and method["max_violation"] <= 1e-6


def _milliseconds(seconds: float) -> str:
    value = 1e3 * seconds
    return f"{value:,.0f}" if value >= 10 else f"{value:.2g}"


REFERENCES = {"mountopt": "cold", "mountopt_cached": "solver cached"}


def _ratio_target(
    methods: dict[str, Any], baseline: str, label: str, threshold: float, reference: str
) -> dict[str, Any]:
    ours, other = methods[reference], methods[baseline]
    ratio = other["time"]["median"] / ours["time"]["median"]
    good = _as_good(ours, other)
    per_evaluation = other["time"]["median"] / other["evaluations"]
    # The model-evaluation cost at which the baseline's evaluations alone would take
    # `threshold` times mountopt's time (an external FE or MBS run costs far more than ours).
    break_even = threshold * ours["time"]["median"] / other["evaluations"]
    # The solver's own work (outside our functions) is a floor no model build or cache removes.
    floor = ours["solver_own"]["median"]
    return {
        "name": f"{reference}_vs_{baseline}",
        "target": f"mountopt (build + solve, {REFERENCES[reference]}) >= {threshold:g}x "
        f"faster than {label}, objective at least as good",
        "measured": f"{report_md.ratio(ratio)}x ({1000 * ours['time']['median']:.1f} ms vs "
        f"{other['time']['median']:.3g} s); F1 {ours['F1']:.6f} vs {other['F1']:.6f}",
        "value": ratio,
        "objective_as_good": good,
        "baseline_s_per_evaluation": per_evaluation,
        "break_even_s_per_evaluation": break_even,
        "solver_own_s": floor,
        "ceiling_ratio": other["time"]["median"] / floor,
        "note": f"{other['evaluations']:,} model evaluations at {1e6 * per_evaluation:.0f} us "
        f"each, overheads included; {threshold:g}x would hold from "
        f"{_milliseconds(break_even)} ms per evaluation. The solver's own work alone (its QPs "
        f"or linear algebra, and bookkeeping) takes {_milliseconds(floor)} ms, so no build "
        f"could pass {report_md.ratio(other['time']['median'] / floor)}x",
        "met": bool(ratio >= threshold and good),
    }


COLD_BOUND = ("the cold prepare (CasADi's builds of the system and the criteria)", "prepare")


def _split(run: dict[str, Any]) -> str:
    """Where a mountopt run's time goes (ms): prepare, solver creation, the solver call (its
    own work, the rest in our functions), and the warm start and verification."""
    prepare, create = run["prepare"]["median"], run["create_solver"]["median"]
    call, own = run["solver_call"]["median"], run["solver_own"]["median"]
    rest = run["solve"]["median"] - call
    return (
        f"prepare {_milliseconds(prepare)} ms, solver built {_milliseconds(create)} ms, solve "
        f"{_milliseconds(call)} ms ({_milliseconds(own)} ms the solver's own, "
        f"{_milliseconds(call - own)} ms our functions, {run['iterations']} iterations), "
        f"start and verification {_milliseconds(rest)} ms"
    )


def _peer_target(
    ours: dict[str, Any],
    peer: dict[str, Any],
    threshold: float,
    name: str,
    what: str,
    bound: tuple[str, str],
) -> dict[str, Any]:
    """`bound`: the part of our run (its label, its key in the time split) to set against the
    time the target allows."""
    ratio = peer["time"]["median"] / ours["time"]["median"]
    good = _as_good(ours, peer)
    return {
        "name": name,
        "target": f"{what}: mountopt >= {threshold:g}x faster than the analytic-gradient peer "
        "(reduced-space SLSQP, numpy), with the same or a better F1",
        "measured": f"{ratio:.2f}x ({1000 * ours['time']['median']:.1f} ms vs "
        f"{1000 * peer['time']['median']:.1f} ms); F1 {ours['F1']:.7f} vs {peer['F1']:.7f}",
        "value": ratio,
        "objective_as_good": good,
        "note": _split(ours)
        + f"; the peer: {peer['iterations']} iterations"
        + _budget(peer, threshold, bound[0], 1000 * ours[bound[1]]["median"]),
        "met": bool(ratio >= threshold and good),
    }


def _large_target(rows: list[dict[str, Any]], exponents: dict[str, float | None]) -> dict:
    bodies, mounts = LARGE
    row = next((r for r in rows if (r["bodies"], r["mounts"]) == LARGE), None)
    shown = ", ".join(
        f"{name} {value:.2f}" for name, value in exponents.items() if value is not None
    )
    if row is None:
        return {
            "name": "large_cold_vs_peer",
            "target": f"{6 * mounts} variables ({mounts} mounts, {6 * bodies} DOF), cold: "
            f"mountopt >= {TARGET_PEER_LARGE_COLD:g}x faster than the analytic-gradient peer",
            "measured": "not run (quick)",
            "value": None,
            "growth_exponents": exponents,
            "note": f"growth exponents of time against the number of variables: {shown}",
            "met": False,
        }
    target = _peer_target(
        row["mountopt"],
        row["analytic_peer"],
        TARGET_PEER_LARGE_COLD,
        "large_cold_vs_peer",
        f"{row['design_variables']} variables ({mounts} mounts, {row['dof']} DOF), cold",
        COLD_BOUND,
    )
    target["growth_exponents"] = exponents
    target["note"] += f". Growth exponents b of time ~ n^b over the {row['dof']}-DOF rows: {shown}"
    return target


def _paired_target(
    paired: dict[str, Any], threshold: float, name: str, what: str, floor: str, note: str = ""
) -> dict[str, Any]:
    ratio = paired["ratio"]["median"]
    first, second = (key for key in paired if key != "ratio")
    ok = all(code == 0 for key in (first, second) for code in paired[key]["exit_codes"])
    return {
        "name": name,
        "target": f"the whole {what} process within {threshold:g}x of {floor}",
        "measured": f"{ratio:.2f}x, median of paired runs ({paired[first]['time']['median']:.2f} s "
        f"vs {paired[second]['time']['median']:.2f} s)" + ("" if ok else " (exit code not 0)"),
        "value": ratio,
        "note": note,
        "met": bool(ratio <= threshold and ok),
    }


ABOVE_IMPORTS = (
    "above the bare imports: mountopt's own modules and what they load of the libraries "
    "(about 60 modules on this path, about 0.17 s measured apart, with pydantic's schema "
    "machinery; creating about 150 frozen dataclasses, about 100 of them ours, takes about "
    "75 ms of it, because Python 3.11 compiles each generated method on its own, about 0.5 ms "
    "a class) and the work ({work}); `python -X importtime` shows the modules"
)


def _libraries_floor(startup: dict[str, Any], threshold: float) -> str:
    """What the libraries alone cost once put to use, against the same bare imports."""
    paired = startup.get("libraries_vs_imports")
    if paired is None:
        return ""
    ratio = paired["ratio"]["median"]
    verdict = (
        "so no command that validates with pydantic and prints with tabulate could pass"
        if ratio >= threshold
        else f"which leaves {threshold - ratio:.2f}x of the bare imports for mountopt itself"
    )
    return (
        f". The floor: the same `python -c` that also puts those libraries to use as `modes` "
        f"does (one pydantic model validated, which loads pydantic's schema machinery and "
        f"scans the installed packages for plugins; one tabulate table, whose import reads "
        f"the package metadata) takes {ratio:.2f}x of the bare imports (median of paired "
        f"runs, {paired['ratio']['minimum']:.2f}-{paired['ratio']['maximum']:.2f}), {verdict}"
    )


def _budget(peer: dict[str, Any], threshold: float, part: str, part_ms: float) -> str:
    """The time the target allows against a part of ours that no build could skip."""
    allowed = 1000 * peer["time"]["median"] / threshold
    return f"; the target allows {allowed:.1f} ms, and {part} alone takes {part_ms:.1f} ms"


def _with_cached_bound(
    target: dict[str, Any], cached: dict[str, Any], peer: dict[str, Any], threshold: float
) -> dict[str, Any]:
    """A cold run is a cached one plus the build: where the cached run alone takes longer
    than the cold target allows, no build, however cheap, meets it."""
    allowed, cached_s = peer["time"]["median"] / threshold, cached["time"]["median"]
    if cached_s > allowed:
        target["note"] += (
            f"; even the cached run, which reuses every build of the structure, takes "
            f"{1000 * cached_s:.1f} ms, so a cheaper build alone cannot meet this target: the "
            "solve and verification would have to be faster too"
        )
    return target


def evaluate_targets(document: dict[str, Any]) -> list[dict[str, Any]]:
    methods = document["same_problem"]["methods"]
    batch_rate = document["batch"]["batch_per_s"]
    startup = document["startup"]
    solve = startup["solve_vs_imports"]["solve"]
    solve_s = solve["time"]["median"]
    solve_ok = all(code == 0 for code in solve["exit_codes"])
    version_s = startup["version"]["time"]["median"]
    imports = "a bare `python -c` that imports casadi, pydantic, yaml and click"
    return [
        _with_cached_bound(
            _peer_target(
                methods["mountopt"],
                methods["analytic_peer"],
                TARGET_PEER_COLD,
                "cold_vs_peer",
                "oem.yaml, cold (build + solve)",
                COLD_BOUND,
            ),
            methods["mountopt_cached"],
            methods["analytic_peer"],
            TARGET_PEER_COLD,
        ),
        _peer_target(
            methods["mountopt_cached"],
            methods["analytic_peer"],
            TARGET_PEER_CACHED,
            "cached_vs_peer",
            "oem.yaml, solver cached",
            ("the solver call", "solver_call"),
        ),
        _large_target(document["scaling"], document["growth"]),
        _paired_target(
            startup["solve_vs_imports"],
            TARGET_SOLVE_TO_IMPORTS,
            "solve_process_vs_imports",
            "`mountopt solve problems/oem.yaml --local` (one local start, its figure included)",
            imports + " and draws a matplotlib (Agg) figure into a PNG",
            ABOVE_IMPORTS.format(
                work="reading the file, prepare, a forked solve, the verification, the tables, "
                "writing four files and two figures (the bar chart and the three-view layout, "
                "about 0.17 s and 0.32 s of drawing, in parallel), where the bare one draws one "
                "small bar chart; matplotlib is imported by a figure worker forked at the start, "
                "on the other core, while the solve runs"
            ),
        ),
        _paired_target(
            startup["modes_vs_imports"],
            TARGET_MODES_TO_IMPORTS,
            "modes_process_vs_imports",
            "`mountopt modes problems/oem.yaml`",
            imports,
            ABOVE_IMPORTS.format(work="reading and validating the file, the analysis, the table")
            + _libraries_floor(startup, TARGET_MODES_TO_IMPORTS),
        ),
        {
            "name": "version_process",
            "target": f"`mountopt --version` process < {TARGET_VERSION_S:g} s",
            "measured": f"{version_s:.3f} s",
            "value": version_s,
            "met": bool(version_s < TARGET_VERSION_S),
        },
        *(
            _ratio_target(methods, baseline, label, threshold, reference)
            for baseline, label, threshold in (
                ("slsqp_fd", "SLSQP-FD (NLPQL emulated)", TARGET_SLSQP_RATIO),
                ("differential_evolution", "differential evolution", TARGET_DE_RATIO),
            )
            for reference in REFERENCES
        ),
        {
            "name": "batch_throughput",
            "target": f"batch modal analysis >= {TARGET_BATCH_PER_S:,.0f} 12-DOF designs/s",
            "measured": f"{batch_rate:,.0f} designs/s",
            "value": batch_rate,
            "met": bool(batch_rate >= TARGET_BATCH_PER_S),
        },
        {
            "name": "solve_process",
            "target": f"`mountopt solve problems/oem.yaml --local` process "
            f"< {TARGET_SOLVE_PROCESS_S:g} s",
            "measured": f"{solve_s:.2f} s" + ("" if solve_ok else " (exit code not 0)"),
            "value": solve_s,
            "met": bool(solve_s < TARGET_SOLVE_PROCESS_S and solve_ok),
        },
        _paired_target(
            startup["frf_vs_compare"],
            TARGET_FRF_TO_COMPARE,
            "frf_process",
            "`mountopt frf` (3 variants, 491 points, its figures)",
            "a `mountopt compare` process",
        ),
        _search_target(document["search"]),
        _monte_carlo_target(document["monte_carlo"]),
    ]


def _monte_carlo_target(section: dict[str, Any]) -> dict[str, Any]:
    local = section["in_process"]
    same = all(run["same_as_in_process"] for run in section["dask"]["runs"])
    return {
        "name": "monte_carlo",
        "target": f"{TARGET_MONTE_CARLO_SAMPLES:,} Monte Carlo samples of the 12-DOF oem "
        "batched on 2 cores, in a stated time; dask workers give the same numbers",
        "measured": f"{local['samples']:,} samples in {local['time_s']:.1f} s "
        f"({local['per_s']:,.0f} / s); dask runs " + ("the same" if same else "DIFFERENT"),
        "value": local["time_s"],
        "met": bool(local["samples"] >= TARGET_MONTE_CARLO_SAMPLES and same),
    }


def _search_target(section: dict[str, Any]) -> dict[str, Any]:
    default = section["summary"]["default@all"]
    rate = default["hit_rate"]
    return {
        "name": "search_hit_rate",
        "target": f"the default search reaches the best F1 of a {section['reference_starts']}-"
        f"start search within {section['same_F1']:g} (relative) on >= "
        f"{100 * TARGET_SEARCH_HIT_RATE:.0f} % of {section['problems']} random problems",
        "measured": f"{100 * rate:.1f} % (best known of all methods: "
        f"{100 * default['hit_rate_best_known']:.1f} %), median {default['median_time_s']:.2f} s",
        "value": rate,
        "met": bool(rate >= TARGET_SEARCH_HIT_RATE),
    }


def run(quick: bool, environment: dict[str, str]) -> dict[str, Any]:
    # Imported here, after the BLAS thread count is set.
    import sections
    from common import machine

    budget = sections.QUICK if quick else sections.Budget()
    start = time.perf_counter()
    document: dict[str, Any] = {
        "mode": "quick" if quick else "full",
        "command": "benchmarks/bench.py" + (" --quick" if quick else ""),
        "machine": machine(),
        "budget": budget.__dict__,
    }
    steps = (
        ("same_problem", "1. oem.yaml: mountopt and the baselines", sections.same_problem),
        ("scaled_vs_unscaled", "scaled against unscaled", None),
        ("scaling", "2. cost against problem size", sections.scaling),
        ("batch", "batch modal analysis", sections.batch),
        ("build_alternatives", "build-cost alternatives", sections.build_alternatives),
        ("monte_carlo", "the Monte Carlo of the tolerances", sections.monte_carlo),
        ("search", "3. the global search: hit rates on random problems", sections.global_search),
    )
    load = {"start": os.getloadavg()[0]}
    for key, title, function in steps:
        _log(title)
        document[key] = (
            sections.scaling_comparison(_log) if function is None else function(budget, _log)
        )
        load[key] = os.getloadavg()[0]
    from sections import growth

    document["growth"] = {
        name: growth(document["scaling"], name)
        for name in ("mountopt", "mountopt_cached", "mountopt_full_ipopt", "analytic_peer")
    }
    _log("start-up of the console script")
    document["startup"] = sections.startup(budget, environment, _log)
    load["startup"] = os.getloadavg()[0]
    document["load_average_1min"] = load  # after each section: the machine is shared
    document["elapsed_s"] = time.perf_counter() - start
    document["targets"] = evaluate_targets(document)
    return document


def write(document: dict[str, Any], folder: Path) -> list[Path]:
    from mountopt.output.files import to_json, write_atomic

    return [
        write_atomic(folder / "bench.json", to_json(_finite(document))),
        write_atomic(folder / "bench.md", report_md.render(document)),
    ]


def _finite(value: Any) -> Any:
    """JSON has no NaN or infinity: those become null; numpy scalars become Python ones."""
    import numpy as np

    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float):
        return value if value == value and abs(value) != float("inf") else None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_finite(v) for v in value]
    return value


@contextlib.contextmanager
def solver_chatter_discarded() -> Iterator[None]:
    """Solvers print banners (qpOASES) on file descriptor 1; the benchmark prints to stderr."""
    sys.stdout.flush()
    saved = os.dup(1)
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
    try:
        yield
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)
        os.close(devnull)


def main(argv: list[str] | None = None) -> int:
    options = arguments(argv)
    # The console-script runs keep the caller's environment, except that Python may use and
    # write its bytecode caches, as an installed package has them (pip compiles on install).
    environment = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    with solver_chatter_discarded():
        document = run(options.quick, environment)
    for path in write(document, options.out):
        _log(f"wrote {path}")
    for target in document["targets"]:
        _log(f"{'met' if target['met'] else 'MISSED'}: {target['target']}: {target['measured']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
