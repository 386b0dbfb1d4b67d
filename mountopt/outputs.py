"""The result files of a solve: solution.json, report.md, decoupling.png, optimized.yaml."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from . import plots, report
from .optimize import Solution
from .problem import DIRECTIONS, Problem
from .schema import write_design_values
from .studies.compare import VariantModes, compare_mode_shapes
from .studies.frf import FrfStudy, frf_rows
from .studies.sensitivity import LocalSensitivity, SobolResult, local_rows, sobol_rows
from .studies.sweep import SweepResult, sweep_rows


def excitation_note(problem: Problem) -> str:
    settings = problem.optimization
    if settings is None or settings.response_excitation is None:
        return ""
    excitation = problem.excitations[settings.response_excitation]
    loads = "; ".join(
        f"{load.body}: force {list(load.force)} N, moment {list(load.moment)} N m"
        for load in excitation.loads
    )
    return (
        f"F2 is the Euclidean norm of the complex CG translation amplitudes of "
        f"`{settings.response_body}` under excitation `{excitation.name}` "
        f"({excitation.frequency_hz:g} Hz; {loads}, in phase), with the elements' loss factors "
        "as structural damping. The paper gives no excitation magnitudes: these are assumptions."
    )


def write_solution(solution: Solution, problem: Problem, out: Path) -> list[Path]:
    """Writes every result file atomically; a failed or infeasible solve is marked in each."""
    reference = problem.reference.get(solution.variant)
    directions = [m.direction for m in solution.initial.modes]
    series = {
        "ours, initial": [m.decoupling for m in solution.initial.modes],
        f"ours, {solution.status}": [m.decoupling for m in solution.optimal.modes],
    }
    if reference and reference.decoupling:
        series["paper, before"] = [reference.decoupling.get(d) for d in directions]
    if reference and reference.optimized_decoupling:
        series["paper, after (NLPQL)"] = [reference.optimized_decoupling.get(d) for d in directions]
    header = (
        f"Written by `mountopt solve` from {Path(problem.source).name}: the design values below\n"
        f"are the solution (status: {solution.status}, solver {solution.solver}, "
        f"F1 = {solution.optimal.decoupling:.6f}).\n"
        "Everything else is as in the original file."
    )
    source_text = Path(problem.source).read_text(encoding="utf-8")
    return [
        report.write_atomic(
            out / "solution.json", report.to_json(report.solution_document(solution))
        ),
        report.write_atomic(
            out / "report.md", report.solution_markdown(solution, problem, excitation_note(problem))
        ),
        plots.decoupling_chart(
            f"{problem.name}\nvariant {solution.variant}: decoupling rates of the "
            f"{solution.powertrain} modes ({solution.status})",
            directions,
            series,
            out / "decoupling.png",
        ),
        report.write_atomic(
            out / "optimized.yaml", write_design_values(source_text, solution.design, header)
        ),
    ]


def write_pareto(front, problem: Problem, out: Path) -> list[Path]:
    header, rows = report.pareto_rows(front)
    excitation = problem.optimization.response_excitation if problem.optimization else None
    return [
        report.write_atomic(out / "pareto.csv", report.csv_text(header, rows)),
        plots.pareto_chart(
            f"{problem.name}\nvariant {front.points[0].variant}: F1-F2 front "
            f"(epsilon-constraint), excitation '{excitation}'",
            [p.optimal.decoupling for p in front.points],
            [p.optimal.body_response_mm for p in front.points],
            [p.status == "optimal" for p in front.points],
            out / "pareto.png",
        ),
    ]


# --- the studies ----------------------------------------------------------------------------


def write_modes(document: dict, out: Path) -> list[Path]:
    labels = list(document["modes"][0]["energy"]) if document["modes"] else []
    header = ["index", "frequency_hz", "body", "direction", "decoupling", *labels]
    rows = [
        [
            m["index"],
            m["frequency_hz"],
            m["body"],
            m["direction"],
            m["decoupling"],
            *m["energy"].values(),
        ]
        for m in document["modes"]
    ]
    stem = f"modes_{document['variant']}"
    return [
        report.write_atomic(out / f"{stem}.csv", report.csv_text(header, rows)),
        report.write_atomic(out / f"{stem}.json", report.to_json(document)),
    ]


def _short(name: str) -> str:
    """mounts.left.stiffness.u -> left k_u; mounts.left.position.x -> left x."""
    _, mount, field, component = name.split(".")
    return f"{mount} k_{component}" if field == "stiffness" else f"{mount} {component}"


def write_sweep(result: SweepResult, out: Path) -> list[Path]:
    header, rows = sweep_rows(result)
    written = [report.write_atomic(out / "sweep.csv", report.csv_text(header, rows))]
    for component in dict.fromkeys(case.component for case in result.cases):
        panels = {
            f"{case.mount} mount, k_{component} scaled": result.normalized(case)
            for case in result.cases
            if case.component == component
        }
        written.append(
            plots.sweep_chart(
                f"{result.problem}, variant {result.variant}: natural frequencies as the "
                f"{component}-stiffness of one mount is scaled",
                result.factors,
                panels,
                result.directions,
                out / f"sweep_{component}.png",
            )
        )
    return written


def write_local_sensitivity(result: LocalSensitivity, out: Path) -> list[Path]:
    header, rows = local_rows(result)
    stiffness = result.is_stiffness()
    names = tuple(_short(n) for n, s in zip(result.parameters, stiffness, strict=True) if s)
    written = [report.write_atomic(out / "sensitivity_local.csv", report.csv_text(header, rows))]
    for kind, elasticity in (
        ("frequency", result.frequency_elasticity),
        ("decoupling", result.decoupling_elasticity),
    ):
        responses = {
            f"{kind} of mode {d}": elasticity[a, stiffness] for a, d in enumerate(result.directions)
        }
        written.append(
            plots.sensitivity_chart(
                f"{result.problem}, variant {result.variant}: local {kind} elasticities "
                f"(k / y) dy / dk at the nominal design",
                responses,
                names,
                "elasticity (-)",
                out / f"sensitivity_local_{kind}.png",
            )
        )
    return written


def write_sobol(result: SobolResult, out: Path) -> list[Path]:
    header, rows = sobol_rows(result)
    names = tuple(_short(n) for n in result.variables)
    written = [report.write_atomic(out / "sensitivity_sobol.csv", report.csv_text(header, rows))]
    for kind in ("frequency", "decoupling"):
        responses = {f"{kind} of mode {d}": result.total[f"{kind}_{d}"] for d in result.directions}
        written.append(
            plots.sensitivity_chart(
                f"{result.problem}, variant {result.variant}: total Sobol indices of the {kind} "
                f"({result.samples} model runs, SALib)",
                responses,
                names,
                "total Sobol index ST (-)",
                out / f"sensitivity_sobol_{kind}.png",
            )
        )
    return written


def write_frf(study: FrfStudy, problem: Problem, out: Path) -> list[Path]:
    header, rows = frf_rows(study)
    written = [report.write_atomic(out / "frf.csv", report.csv_text(header, rows))]
    title = f"{study.problem}: response to excitation '{study.excitation}'\n{study.damping}"
    for body in problem.body_names:
        panels, ylabels = {}, {}
        for k, direction in enumerate(DIRECTIONS):
            panel = f"{body} CG, {direction}"
            rotation = direction.startswith("r")
            ylabels[panel] = "amplitude (mrad)" if rotation else "amplitude (mm)"
            panels[panel] = {
                r.variant: (r.frequencies_hz, 1000 * np.abs(r.bodies[body][:, k]))
                for r in study.responses
                if np.any(r.bodies[body][:, k])
            }
        written.append(plots.response_chart(title, panels, ylabels, out / f"frf_{body}.png"))
    mounts = list(study.responses[0].forces)
    force_panels = {
        f"force through {m}": {
            r.variant: (r.frequencies_hz, np.linalg.norm(r.forces[m], axis=1))
            for r in study.responses
            if np.any(r.forces[m])
        }
        for m in mounts
    }
    written.append(
        plots.response_chart(
            title, force_panels, dict.fromkeys(force_panels, "|force| (N)"), out / "frf_forces.png"
        )
    )
    return written


def write_compare(problem: Problem, comparisons: list[VariantModes], out: Path) -> list[Path]:
    header, rows = report.comparison_rows(comparisons)
    written = [
        report.write_atomic(out / "compare.csv", report.csv_text(header, rows)),
        report.write_atomic(out / "compare.md", report.comparison_markdown(problem, comparisons)),
    ]
    shapes = compare_mode_shapes(problem)
    if shapes is not None:
        directions, dofs, energies = shapes
        written.append(
            plots.mode_shape_chart(
                f"{problem.name}: kinetic energy of each {problem.powertrain} mode over the "
                f"{problem.powertrain}'s DOFs, by variant",
                directions,
                dofs,
                energies,
                out / "mode_shapes.png",
            )
        )
    return written
