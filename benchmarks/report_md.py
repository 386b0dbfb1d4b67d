"""results/bench.md: the readable side of results/bench.json."""

from __future__ import annotations

from typing import Any

METHOD_LABELS = {
    "mountopt": "**mountopt, default** (reduced, exact-Hessian SQP), cold",
    "mountopt_cached": "**mountopt, default**, solver cached for the structure",
    "mountopt_reduced_ipopt": "mountopt, reduced, IPOPT, cold",
    "mountopt_reduced_ipopt_cached": "mountopt, reduced, IPOPT, solver cached",
    "mountopt_full_ipopt": "mountopt, full space, IPOPT, cold",
    "mountopt_full_ipopt_disk": "mountopt, full space, IPOPT, solver from the disk cache",
    "mountopt_full_ipopt_cached": "mountopt, full space, IPOPT, solver cached",
    "mountopt_full_sqpmethod": "mountopt, full space, sqpmethod BFGS, cold",
    "mountopt_full_sqpmethod_cached": "mountopt, full space, sqpmethod BFGS, solver cached",
    "analytic_peer": "**analytic-gradient peer**: reduced-space SLSQP, numpy eigh, exact "
    "sensitivities",
    "slsqp_fd": "SLSQP + forward differences (Isight/NLPQL emulated)",
    "differential_evolution": "differential evolution",
    "differential_evolution_vectorized": "differential evolution, vectorized (batch eigh)",
}
MOUNTOPT = [key for key in METHOD_LABELS if key.startswith("mountopt")]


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
                f"{r['F1']:.7f}",
                f"{r['max_violation']:.2g}",
                seconds(r["time"]),
                str(r["time"]["runs"]),
                f"{r['evaluations']:,}",
                str(r["iterations"]),
                ratio(r["ratios"]["peer"]),
                ratio(r["ratios"]["default"]),
                ratio(r["ratios"]["default_cached"]),
            ]
        )
    split = []
    for key in MOUNTOPT:
        r = section["methods"][key]
        first = r["first_run_in_process_s"]
        split.append(
            [
                METHOD_LABELS[key].replace("**", ""),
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
        "design. Every run is interleaved with the others in this one process.",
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
                "time / peer",
                "time / default cold",
                "time / default cached",
            ],
            rows,
        ),
        "",
        "mountopt's time split (ms, medians); `solve` holds the warm start, the NLP solve and "
        "the verification, `solver call` the NLP solve alone, `solver's own` that call less the "
        "time in the NLP's functions (the solver's QPs or linear algebra, and bookkeeping):",
        "",
        *table(
            [
                "configuration",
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
        "- **Default**: the reduced transcription (the 18 design variables are the NLP; the "
        "tracked eigenpairs come from numpy's eigh at each design, with exact derivatives by "
        "modal expansion and the exact Hessian assembled from the eigen-residuals' block "
        "structure) and the `sqp` preset (CasADi's sqpmethod with that exact Hessian and "
        "qpOASES). Full space: the eigenpairs as NLP variables held by residuals, CasADi's "
        "symbolic Hessian (the NLP `export` writes).",
        "- Cold: every cache is cleared before each run, the disk cache too, so everything is "
        "built: the system function, the NLP and its solver. Cached: a problem of the same "
        "structure with other numbers (the engine's mass and inertia "
        f"x{section['primer_mass_factor']:g}) was solved first, untimed, and its solver is "
        "reused; the timed run still prepares, warm-starts, solves and verifies the oem problem "
        "itself. This is what every problem after the first of a topology costs in one process "
        "(a multi-start, a DOE, a Pareto front). Disk: that problem was solved in an earlier "
        "process (the memory cleared, the disk cache kept).",
        "- The analytic peer (`benchmarks/analytic_peer.py`) is what a skilled engineer would "
        "write without CasADi: SciPy SLSQP on the normalized design alone, M factorized once, "
        "one hand-assembled K and one `numpy.linalg.eigh` per evaluation, df/dp = phi' dK/dp "
        "phi / (8 pi^2 f) and the shapes' derivatives by modal expansion, dK/dp written by hand "
        "(checked against CasADi's in its tests), modes followed by MAC; ftol 1e-9. Its time "
        "starts from a prepared system (untimed) and includes building its hand model.",
        "- mountopt's evaluations are CasADi's counts of f, g, their derivatives and Hessian "
        "calls; a baseline's are numeric modal analyses (one per distinct design).",
        "- SLSQP-FD: SciPy SLSQP on x in [0, 1]^18, forward differences with step 0.1 % of "
        "max(1, |x|) (backward at the upper bound), at most 40 iterations, ftol 1e-6 "
        "(Isight's NLPQL defaults). Each analysis is M and K from the CasADi model reduced to "
        "the design parameters, `scipy.linalg.eigh` and mountopt's mode assignment.",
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


def scaling(rows: list[dict[str, Any]], growth: dict[str, float | None]) -> list[str]:
    body = []
    for r in rows:
        default, cached = r["mountopt"], r["mountopt_cached"]
        full, full_cached = r["mountopt_full_ipopt"], r["mountopt_full_ipopt_cached"]
        peer, slsqp = r["analytic_peer"], r["slsqp_fd"]
        body.append(
            [
                str(r["dof"]),
                str(r["mounts"]),
                str(r["design_variables"]),
                milliseconds(default["time"]["median"]),
                milliseconds(cached["time"]["median"]),
                str(default["iterations"]),
                f"{default['F1']:.4f} {default['status']}",
                milliseconds(full["time"]["median"]),
                milliseconds(full_cached["time"]["median"]),
                f"{full['F1']:.4f} {full['status']}",
                milliseconds(peer["time"]["median"]),
                str(peer["iterations"]),
                f"{peer['F1']:.4f}",
                milliseconds(slsqp["time"]["median"]),
                f"{slsqp['F1']:.4f}",
                ratio(peer["time"]["median"] / default["time"]["median"]),
                ratio(peer["time"]["median"] / cached["time"]["median"]),
            ]
        )
    exponents = ", ".join(f"{k} {v:.2f}" for k, v in growth.items() if v is not None)
    return [
        "## 2. Cost against problem size",
        "",
        "Seeded random systems from `mountopt.synthetic` (engine on ground: 6 DOF; engine and "
        "car body: 12; engine, subframe and car body: 18), randomly oriented elements. Design: "
        "every engine mount's position (+-10 mm) and stiffness (+-30 %); band [0.5 f_min, "
        "2 f_max] of the start, separation 1 Hz or half the start's smallest gap. Times in ms "
        "(build + solve, verified), medians; F1 from our re-analysis.",
        "",
        *table(
            [
                "DOF",
                "mounts",
                "variables",
                "default cold",
                "default cached",
                "iter",
                "default F1",
                "full IPOPT cold",
                "full IPOPT cached",
                "full F1",
                "peer",
                "peer iter",
                "peer F1",
                "SLSQP-FD",
                "SLSQP-FD F1",
                "peer / default cold",
                "peer / default cached",
            ],
            body,
        ),
        "",
        f"Growth exponents b of time ~ n^b against the number of variables n, over the 12-DOF "
        f"rows (least squares on logarithms): {exponents}.",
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
        "The console script run as a new process, from the repository root, each command once "
        "first (uncounted: it writes Python's bytecode caches, as an installed package has "
        "them). Paired commands run in turn, A B A B ..., and the ratio is taken pair by pair; "
        "the bare processes import what the command needs (casadi, pydantic, yaml, click; for "
        "`solve` also matplotlib, drawing a small Agg figure into a PNG). `libraries_in_use` "
        "imports the same and puts them to use as `modes` does, and no more: one pydantic "
        "model validated, one tabulate table (the floor of any command that validates its "
        "file with pydantic and prints with tabulate).",
        "",
        *table(["command", "wall time (s)", "runs", "exit codes", "paired ratio"], rows),
        "",
    ]


ALTERNATIVE_LABELS = {
    "system_mapped_build (used)": "system function: one SX function per element kind "
    "(built from its springs over the 12 coordinates of its two bodies), mapped over the "
    "elements in MX and added into the free DOFs by constant 0/1 matrices, the element "
    "functions built too (used)",
    "element_functions_build": "of which the element functions (oem: two kinds, and the body)",
    "system_sx_inline_build": "the same inlined into one SX function (what the full-space NLP "
    "builds on; the cost of an SX assembly of every element)",
    "system_evaluation_us (used)": "one evaluation of M, K, D, K_s and the elements' maps "
    "through zero-copy buffers, mapped MX (us, used)",
    "system_sx_evaluation_us": "the same, the SX function (us)",
    "system_dm_evaluation_us": "the mapped one by a DM call (us)",
    "element_jacobian_build": "an element's dK/dq by CasADi's jacobian",
    "element_jacobian_cse_build": "the same with common subexpressions merged (cse)",
    "element_jacobian_instructions": "its instructions",
    "element_jacobian_cse_instructions": "its instructions with cse",
    "element_deflection_build (used)": "W and dW/dr of an element, dK in closed form (used)",
    "reduced_criteria_hessian_load": "the reduced criteria's Hessian Function loaded from disk "
    "(its build is inside the cold prepare above)",
    "full_ipopt_solver_build": "full-space IPOPT solver built (symbolic Hessian)",
    "full_ipopt_solver_load": "the same loaded from disk (used by the disk cache)",
}

# Measured while choosing (oem.yaml, this machine, CPU time at load averages of 5 to 8; not
# rerun by `make bench`, which measures the ones above).
EARLIER = [
    "casadi.rootfinder on the eigen-residuals, numpy's eigenpairs as its guess, CasADi's "
    "implicit derivatives (exact Hessian): the IPOPT solver took 198 ms to build and 92 ms to "
    "solve (15 iterations); with a limited-memory Hessian 59 ms and 76 ms (30 iterations)",
    "a Python Callback with analytic Jacobian (DM interface) and IPOPT's limited-memory "
    "Hessian: 31 iterations and 60 ms on oem; on 96 variables infeasible after 1114 iterations",
    "the Hessian of the eigen-residuals' Lagrangian in (x, z) by symbolic differentiation: 50 ms "
    "to build on oem, 620 ms on 96 variables; assembled from the block structure instead, it "
    "costs the criteria's small Hessian and one element's W and dW/dr",
    "d vec(K)/dx by CasADi's jacobian of the system function: 2-6 ms on oem, 100 ms on 96 "
    "variables; from each element's W in closed form instead, nothing to build per structure",
    "exact-Hessian SQP without a reduced space: stalls (sqpmethod-exact row of the solver "
    "table); sqpmethod with eigen-clip convexification: fails at the first QP",
    "zero-copy buffers (`eval_buffer`) against DM arguments in the callbacks: 2 us against about "
    "60 us per call",
    "the system function as one SX assembly of every element's springs over all the bodies' "
    "coordinates (3 x 6B maps per spring), a variant's free DOFs sliced out: 40-45 ms to build "
    "on oem (2 ms per element and spring kind), 150 ms on 96 variables; replaced by the mapped "
    "element functions above. Building SX from Python costs about 25 us per CasADi call "
    "(a product of two scalars, a vertcat of three), whatever the size",
    "qpOASES options for the reduced `sqp` (hessian_type posdef or semidef, regularisation "
    "off): the same iterations and F1, solve times within the machine's noise on oem and at 96 "
    "variables (oem 7.6-9.9 ms against 9.8-11.3 ms, 96 variables 39-47 ms against 46-59 ms, "
    "5 runs each); posdef is not even right here (the reflected Hessian can be singular). "
    "The Schur-complement variant fails. DAQP instead of qpOASES (dense dual active set): "
    "the same status, F1 and iterations on 42 random problems, about 13 % less time, but on a "
    "flat optimum (three engine DOFs free, a wide band) its QPs fail where the reflected "
    "Hessian is singular, with its proximal term too (eps_prox 1e-8 to 1e-4), and IPOPT has "
    "to take over; qpOASES solves it. qrqp: 20-50x slower; proxqp: 1.5-5x slower",
    "the reflection of the reduced Hessian (|lambda|, one symmetric eigendecomposition per "
    "iteration): 96 x 96 by numpy 743 us, SciPy's evr 950 us, evd 795 us; it is never already "
    "convex on oem or at 96 variables (7 and 12 iterations), so a Cholesky test first would "
    "only add its 48 us",
    "the system function inlined to SX after the mapped build: 4-5 ms more to build on oem, "
    "4-16 us less per evaluation (the table above, in two runs), so at most 0.4 ms less per "
    "solve: not worth it cold",
    "the console script's process: the interpreter's teardown after the exit handlers costs "
    "about 0.1-0.15 s of a `solve` (11 %, 10 paired runs), and the garbage collector's passes "
    "during start-up about 13 % of a `modes` (15 paired runs); both are now skipped or rarer. "
    "A figure worker forked at the start (matplotlib imported on the other core during the "
    "solve) took the `solve` process from 1.84x to about 1.38x of the bare imports and figure, "
    "the quick exit to about 1.16x",
]


def alternatives(results: dict[str, Any]) -> list[str]:
    rows = [[ALTERNATIVE_LABELS.get(k, k), f"{v:.3g}"] for k, v in results.items()]
    return [
        "## Build-cost alternatives",
        "",
        "oem.yaml, measured in this run (ms, medians, unless marked):",
        "",
        *table(["alternative", "value"], rows),
        "",
        "Measured while choosing the reduced transcription (not rerun here):",
        "",
        *[f"- {line}." for line in EARLIER],
        "",
    ]


def render(document: dict[str, Any]) -> str:
    lines = [
        *header(document),
        *targets(document),
        *same_problem(document["same_problem"]),
        *scaling_comparison(document["scaled_vs_unscaled"]),
        *scaling(document["scaling"], document.get("growth", {})),
        *throughput(document["batch"]),
        *(alternatives(document["build_alternatives"]) if "build_alternatives" in document else []),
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
