"""The result files of a solve: solution.json, report.md, decoupling.png, optimized.yaml."""

from __future__ import annotations

from pathlib import Path

from . import plots, report
from .optimize import Solution
from .problem import Problem
from .schema import write_design_values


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
