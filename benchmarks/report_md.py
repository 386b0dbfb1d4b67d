"""results/bench.md: the readable side of results/bench.json."""

from __future__ import annotations

from typing import Any

METHOD_LABELS = {
    "mountopt_ipopt": "mountopt, IPOPT (build + solve), cold",
    "mountopt_ipopt_cached": "mountopt, IPOPT (build + solve), solver cached for the structure",
    "mountopt_sqpmethod": "mountopt, sqpmethod BFGS (build + solve), cold",
    "mountopt_sqpmethod_cached": "mountopt, sqpmethod BFGS (build + solve), solver cached",
    "slsqp_fd": "SLSQP + forward differences (Isight/NLPQL emulated)",
    "differential_evolution": "differential evolution",
    "differential_evolution_vectorized": "differential evolution, vectorized (batch eigh)",
}


def table(header: list[str], rows: list[list[str]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    return lines + ["| " + " | ".join(row) + " |" for row in rows]


def seconds(timing: dict[str, float]) -> str:
    return f"{timing['median']:.4g} [{timing['minimum']:.4g}, {timing['maximum']:.4g}]"


def ratio(value: float) -> str:
    return f"{value:,.0f}" if value >= 100 else f"{value:.3g}"


def milliseconds(value: float) -> str:
    return f"{1000 * value:.1f}"


def header(document: dict[str, Any]) -> list[str]:
    m = document["machine"]
    return [
        "# mountopt benchmarks",
        "",
        f"{document['mode']} run of `{document['command']}` on {m['date']}, "
        f"{document['elapsed_s']:.0f} s in all.",
        "",
        f"- machine: {m['cpu']}, {m['cores']} cores, {m['platform']}; "
        f"OPENBLAS_NUM_THREADS={m['openblas_threads']} in the benchmark process (OpenBLAS's "
        "own threads make SciPy's SLSQP up to about 4x slower here; the console-script runs "
        "keep the caller's environment)",
        f"- versions: python {m['python']}, casadi {m['casadi']}, IPOPT {m['ipopt']} "
        f"(casadi's), numpy {m['numpy']}, scipy {m['scipy']}",
        "- times are wall-clock medians of repeated runs, [min, max]; ratios are taken "
        "between medians measured in this same run. The machine is shared, so expect noise: "
        "the 1-minute load average went "
        + " -> ".join(f"{v:.1f}" for v in document["load_average_1min"].values())
        + " over the sections.",
        "",
    ]


def targets(document: dict[str, Any]) -> list[str]:
    rows = [
        [t["target"], t["measured"], "met" if t["met"] else "**missed**", t.get("note", "")]
        for t in document["targets"]
    ]
    return ["## Targets", "", *table(["target", "measured", "", "note"], rows), ""]


def same_problem(section: dict[str, Any]) -> list[str]:
    rows = []
    for key, label in METHOD_LABELS.items():
        r = section["methods"][key]
        rows.append(
            [
                label,
                f"{r['F1']:.6f}",
                f"{r['max_violation']:.2g}",
                seconds(r["time"]),
                str(r["time"]["runs"]),
                f"{r['evaluations']:,}",
                str(r["iterations"]),
                ratio(r["ratio_to_ipopt"]),
                ratio(r["ratio_to_ipopt_cached"]),
            ]
        )
    split = []
    for key in ("mountopt_ipopt", "mountopt_ipopt_cached", "mountopt_sqpmethod"):
        r = section["methods"][key]
        first = r["first_run_in_process_s"]
        split.append(
            [
                METHOD_LABELS[key].split(" (")[0] + (", cached" if "cached" in key else ", cold"),
                milliseconds(r["prepare"]["median"]),
                milliseconds(r["create_solver"]["median"]),
                milliseconds(r["build"]["median"]),
                milliseconds(r["solve"]["median"]),
                milliseconds(r["solver_call"]["median"]),
                milliseconds(r["solver_own"]["median"]),
                milliseconds(r["time"]["median"]),
                "-" if first is None else milliseconds(first),
                f"{r['nlp']['variables']} x {r['nlp']['constraints']}",
            ]
        )
    de = section["methods"]["differential_evolution"]["budget"]
    return [
        f"## 1. The same problem: {section['problem']}, {section['design_variables']} variables "
        "(section 4.3)",
        "",
        f"From the same initial design (F1 = {section['initial_F1']:.6f}), bounds and "
        "constraints (band 5-15 Hz on the six tracked engine modes, 1 Hz between neighbours in "
        "the starting order). F1 and the violation (max of band and separation in Hz and of "
        "bounds as a fraction of range) come from our own numeric re-analysis of each returned "
        "design.",
        "",
        *table(
            [
                "method",
                "F1",
                "max violation",
                "time (s)",
                "runs",
                "model evaluations",
                "iterations",
                "time / IPOPT cold",
                "time / IPOPT cached",
            ],
            rows,
        ),
        "",
        "mountopt's time split (ms, medians); `solve` holds the warm start, the NLP solve and "
        "the verification, `solver call` the NLP solve alone, `solver's own` that call less the "
        "time in the NLP's functions (IPOPT's linear algebra, MUMPS, and bookkeeping):",
        "",
        *table(
            [
                "solver",
                "prepare",
                "create_solver",
                "build",
                "solve",
                "solver call",
                "solver's own",
                "build + solve",
                "first run in process",
                "NLP size",
            ],
            split,
        ),
        "",
        "- Cold: every cache is cleared before each run, so the solver, with CasADi's "
        "symbolic Hessian, is built. Cached: a problem of the same structure with other "
        f"numbers (the engine's mass and inertia x{section['primer_mass_factor']:g}) was "
        "solved first, untimed, and its solver is reused; the timed run still loads, "
        "prepares, warm-starts, solves and verifies the oem problem itself. This is what "
        "every problem after the first of a topology costs in one process: a multi-start, "
        "a DOE of loads or masses, a Pareto front, a script that loops over variants.",
        "- `time / IPOPT cold` and `cached` divide by the median build + solve of those two "
        "IPOPT rows.",
        "- mountopt's evaluations are CasADi's counts of f, g, grad f, jac g and Hessian calls "
        "(sqpmethod: fg and jac fg); "
        "a baseline's are numeric modal analyses (one per distinct design, which gives the "
        "objective and every constraint, as one simulation run does in Isight).",
        "- SLSQP-FD: SciPy SLSQP on x in [0, 1]^18, forward differences with step 0.1 % of "
        "max(1, |x|) (backward at the upper bound), at most 40 iterations, ftol 1e-6 "
        "(Isight's NLPQL defaults). Each analysis is M and K from the CasADi model reduced to "
        "the design parameters, `scipy.linalg.eigh` and mountopt's mode assignment: as cheap "
        "as we could make it. A baseline's time starts from a prepared system (untimed) and "
        "includes building that reduced function.",
        f"- Differential evolution: SciPy, seed {de['seed']}, {de['max_generations']} "
        f"generations at most, popsize {de['popsize']} ({de['members']} members), constraints "
        "as a NonlinearConstraint, no polishing. The vectorized run analyses each generation "
        "with `modal.batch_analysis` and needs SciPy's deferred updating; the scalar one uses "
        "the default immediate updating, so the two do not search alike.",
        "",
    ]


def scaling_comparison(rows: dict[str, Any]) -> list[str]:
    body = [
        [
            name.replace("_", ", "),
            str(r["iterations"]),
            r["status"],
            f"{r['F1']:.6f}",
            f"{r['max_violation']:.2g}",
            milliseconds(r["solve_s"]),
        ]
        for name, r in rows.items()
    ]
    return [
        "### Scaled against unscaled formulation (oem.yaml)",
        "",
        "Unscaled: the same NLP in SI units, with identity DOF scaling (the shape variables "
        "are the mass-normalized phi) and omega2 = 1 (the residuals are K phi - w^2 M phi in "
        "N/m); the frequencies stay in Hz. Built with `formulate` from a changed `Scaling`, no "
        "library change.",
        "",
        *table(
            ["solver, formulation", "iterations", "status", "F1", "max violation", "solve (ms)"],
            body,
        ),
        "",
    ]


def scaling(rows: list[dict[str, Any]]) -> list[str]:
    body = []
    for r in rows:
        ipopt, slsqp = r["mountopt_ipopt"], r["slsqp_fd"]
        body.append(
            [
                str(r["dof"]),
                str(r["mounts"]),
                str(r["design_variables"]),
                f"{ipopt['nlp']['variables']} x {ipopt['nlp']['constraints']}",
                milliseconds(ipopt["build"]["median"]),
                milliseconds(ipopt["solve"]["median"]),
                str(ipopt["iterations"]),
                f"{r['initial_F1']:.4f} -> {ipopt['F1']:.4f}",
                ipopt["status"],
                milliseconds(slsqp["time"]["median"]),
                f"{slsqp['evaluations']:,}",
                str(slsqp["iterations"]),
                f"{slsqp['F1']:.4f}",
                f"{slsqp['max_violation']:.2g}",
                ratio(slsqp["time"]["median"] / ipopt["time"]["median"]),
            ]
        )
    return [
        "## 2. Cost against problem size",
        "",
        "Seeded random systems from `mountopt.synthetic` (engine on ground: 6 DOF; engine and "
        "car body: 12; engine, subframe and car body: 18), randomly oriented elements. Design: "
        "every engine mount's position (+-10 mm) and stiffness (+-30 %); band [0.5 f_min, "
        "2 f_max] of the start, separation 1 Hz or half the start's smallest gap.",
        "",
        *table(
            [
                "DOF",
                "mounts",
                "variables",
                "NLP size",
                "IPOPT build (ms)",
                "IPOPT solve (ms)",
                "IPOPT iter",
                "IPOPT F1",
                "status",
                "SLSQP-FD (ms)",
                "SLSQP evals",
                "SLSQP iter",
                "SLSQP F1",
                "SLSQP violation",
                "SLSQP / IPOPT",
            ],
            body,
        ),
        "",
    ]


def throughput(batch: dict[str, Any]) -> list[str]:
    rows = [
        [
            "`modal.batch_analysis` (stacked numpy eigh, energy distribution)",
            f"{batch['designs']:,}",
            seconds(batch["batch_analysis"]),
            f"{batch['batch_per_s']:,.0f}",
        ],
        [
            "the same plus `batch_body_modes`",
            f"{batch['designs']:,}",
            seconds(batch["batch_with_body_modes"]),
            f"{batch['batch_with_body_modes_per_s']:,.0f}",
        ],
        [
            "Python loop: `system.matrices(p)`, `scipy.linalg.eigh`",
            f"{batch['loop_designs']:,}",
            seconds(batch["scipy_loop"]),
            f"{batch['loop_per_s']:,.0f}",
        ],
    ]
    return [
        "## Batch evaluation (DOE, Monte Carlo)",
        "",
        f"{batch['dof']}-DOF oem designs, the {batch['varied_parameters']} engine-mount "
        "positions and stiffnesses drawn uniformly within their bounds; batch on "
        f"{batch['threads']} threads. Speed-up {batch['speedup']:.1f}x; the frequencies agree "
        f"within {batch['max_relative_frequency_difference']:.1e} (relative).",
        "",
        *table(["method", "designs", "time (s)", "designs / s"], rows),
        "",
    ]


def monte_carlo(section: dict[str, Any]) -> list[str]:
    local = section["in_process"]
    rows = [
        [
            "in this process (`batch_analysis` on 2 threads)",
            f"{local['samples']:,}",
            f"{local['time_s']:.2f}",
            f"{local['per_s']:,.0f}",
            "-",
        ]
    ]
    for run in section["dask"]["runs"]:
        rows.append(
            [
                f"`--scheduler local:{run['workers']}`",
                f"{section['dask']['samples']:,}",
                f"{run['time_s']:.2f}",
                f"{run['per_s']:,.0f}",
                "yes" if run["same_as_in_process"] else "NO",
            ]
        )
    criteria = ", ".join(f"{k} {100 * v:.2f} %" for k, v in local["criteria"].items())
    return [
        "## Monte Carlo of the tolerances",
        "",
        f"oem.yaml's nominal optimum under {local['tolerances']} ({local['parameters']} "
        f"toleranced stiffnesses), band and separation checked in every sample: pass rate "
        f"{100 * local['pass_rate']:.2f} % ({criteria}). On {section['cores']} cores; dask "
        "workers are local processes of one thread each, which run the same seeded chunks.",
        "",
        *table(["run", "samples", "time (s)", "samples / s", "same results"], rows),
        "",
    ]


SEARCH_LABELS = {
    "single": "one solve from the initial design (`--local`)",
    "starts_16": "search, at most 16 starts (`--starts 16`)",
    "default": "the default search",
    "evolution": "differential evolution, the default search's time",
}


def search(section: dict[str, Any]) -> list[str]:
    summary, sizes = section["summary"], sorted({r["dof"] for r in section["rows"]})
    header = ["method", "reaches the reference", "reaches the best known"]
    header += [f"{dof} DOF" for dof in sizes] + ["median time (s)", "max (s)", "mean starts"]
    rows = []
    for name, label in SEARCH_LABELS.items():
        whole = summary[f"{name}@all"]
        rows.append(
            [
                label,
                f"{100 * whole['hit_rate']:.1f} %",
                f"{100 * whole['hit_rate_best_known']:.1f} %",
                *(f"{100 * summary[f'{name}@{dof}']['hit_rate']:.0f} %" for dof in sizes),
                f"{whole['median_time_s']:.3f}",
                f"{whole['max_time_s']:.2f}",
                f"{whole['mean_starts']:.1f}" if name != "evolution" else "-",
            ]
        )
    reference = summary["reference@all"]
    oem = section["oem"]
    defaults = section["defaults"]
    return [
        "## 3. The global search: hit rates on random problems",
        "",
        f"{section['problems']} seeded random problems from `mountopt.synthetic` "
        f"({len(sizes)} sizes, {section['problems'] // len(sizes)} each; seeds 2000 on, where "
        "the defaults were chosen on seeds 1000-1013), every engine mount's stiffness within "
        "0.5x-2x and position within +-20 mm. A method reaches the reference if its verified "
        f"F1 is within {section['same_F1']:g} (relative) of the best F1 of a "
        f"{section['reference_starts']}-start search without early stop (median "
        f"{reference['median_time_s']:.1f} s); the best known is the least F1 that any method "
        "here found. Times from cold caches (each solver built), in one process.",
        "",
        *table(header, rows),
        "",
        f"- The defaults: {defaults['screen']} screened designs, at most {defaults['starts']} "
        f"starts, stop when {defaults['hits']} independent starts reach the best, tolerance "
        f"{defaults['tolerance']:g}, safety cap {defaults['time_s']:g} s.",
        "- Differential evolution: SciPy, vectorized (batched analyses), popsize 15, no "
        "polishing, stopped after the generation that passes the default search's time on the "
        "same problem; its F1 counts only where its design meets every constraint.",
        f"- oem.yaml, the default search in process: {oem['time_s']:.2f} s "
        f"({oem['screen_s']:.2f} s screening, {oem['starts']} starts, best reached by "
        f"{oem['best_hits']}, {oem['distinct_optima']} distinct optima, stop: {oem['stop']}); "
        f"F1 = {oem['best_F1']:.6f} ({oem['status']}).",
        "",
    ]


def _command_row(result: dict[str, Any], ratio: str = "") -> list[str]:
    return [
        f"`{result['command']}`",
        seconds(result["time"]),
        str(result["time"]["runs"]),
        ", ".join(map(str, sorted(set(result["exit_codes"])))),
        ratio,
    ]


def startup(results: dict[str, Any]) -> list[str]:
    rows = []
    for result in results.values():
        if "ratio" in result:  # paired: A B A B ..., the ratio of each pair
            first, second = (key for key in result if key != "ratio")
            ratio = f"{result['ratio']['median']:.2f} [{result['ratio']['minimum']:.2f}, "
            ratio += f"{result['ratio']['maximum']:.2f}] ({first} / {second})"
            rows += [_command_row(result[first], ratio), _command_row(result[second])]
        else:
            rows.append(_command_row(result))
    return [
        "## Start-up: what a user waits for",
        "",
        "The console script run as a new process, from the repository root. Paired commands run "
        "in turn, A B A B ..., and the ratio is taken pair by pair.",
        "",
        *table(["command", "wall time (s)", "runs", "exit codes", "paired ratio"], rows),
        "",
    ]


def render(document: dict[str, Any]) -> str:
    lines = [
        *header(document),
        *targets(document),
        *same_problem(document["same_problem"]),
        *scaling_comparison(document["scaled_vs_unscaled"]),
        *scaling(document["scaling"]),
        *throughput(document["batch"]),
        *monte_carlo(document["monte_carlo"]),
        *search(document["search"]),
        *startup(document["startup"]),
        "## Reproduce",
        "",
        "`make bench` (or `.venv/bin/python benchmarks/bench.py`); `--quick` runs a small "
        "version in seconds, `--out DIR` writes bench.json and bench.md elsewhere.",
        "",
    ]
    return "\n".join(lines)
