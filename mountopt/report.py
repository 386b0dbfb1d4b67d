"""Output: readable tables, JSON documents and atomic file writes."""

from __future__ import annotations

import csv
import io
import json
import os
import tempfile
from itertools import groupby
from pathlib import Path
from typing import Any

import numpy as np

from .modal import ModalResult
from .model import System
from .problem import DIRECTIONS, Problem
from .studies import VariantModes


def write_atomic(path: str | Path, content: str | bytes) -> Path:
    """Writes a file so that readers see the old content or the new, never half of it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    data = content.encode("utf-8") if isinstance(content, str) else content
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(handle, "wb") as stream:
            stream.write(data)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(temporary, 0o666 & ~umask)  # mkstemp's 0600 is not what a results file wants
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise
    return path


def to_json(document: Any) -> str:
    return json.dumps(document, indent=2, allow_nan=False) + "\n"


# --- modes ----------------------------------------------------------------------------------


def modes_document(system: System, result: ModalResult) -> dict:
    return {
        "problem": system.problem.name,
        "variant": system.variant.name,
        "dof": system.size,
        "modes": [
            {
                "index": mode.index + 1,
                "frequency_hz": mode.frequency_hz,
                "body": mode.body,
                "direction": mode.direction,
                "decoupling": mode.decoupling,
                "energy": mode.energy,
            }
            for mode in result.modes
        ],
    }


def _energy_header(labels: tuple[str, ...], width: int) -> tuple[str, str]:
    groups = []
    for body, members in groupby(labels, key=lambda label: label.split(".")[0]):
        count = len(list(members))
        groups.append(body[: width * count - 1].center(width * count))
    directions = "".join(label.split(".")[1].rjust(width) for label in labels)
    return "".join(groups), directions


def format_modes(system: System, result: ModalResult) -> str:
    """Frequency, dominant DOF, decoupling rate and the energy row (%) of every mode."""
    width = 7
    groups, directions = _energy_header(system.dof_labels, width)
    lead = f"{'mode':>4}  {'f (Hz)':>9}  {'dominant':<12} {'rate %':>6}  |"
    lines = [
        f"{system.problem.name}",
        f"variant {system.variant.name}: {system.size} DOF. Kinetic energy distribution "
        "(%) of each mode over the free DOFs:",
        "",
        " " * len(lead) + groups,
        lead + directions,
        "-" * (len(lead) + len(directions)),
    ]
    for mode in result.modes:
        energy = "".join(f"{100 * e:{width}.1f}" for e in mode.energy.values())
        dominant = f"{mode.body}.{mode.direction}"
        lines.append(
            f"{mode.index + 1:>4}  {mode.frequency_hz:9.4f}  {dominant:<12} "
            f"{100 * mode.decoupling:6.1f}  |{energy}"
        )
    return "\n".join(line.rstrip() for line in lines) + "\n"


# --- variant comparison -----------------------------------------------------------------------


def comparison_document(problem: Problem, comparisons: list[VariantModes]) -> dict:
    return {
        "problem": problem.name,
        "powertrain": problem.powertrain,
        "variants": [
            {
                "variant": c.variant,
                "dof": c.dof,
                "modes": [
                    {
                        "direction": m.direction,
                        "index": m.mode_index + 1,
                        "frequency_hz": m.frequency_hz,
                        "decoupling": m.decoupling,
                        "reference_frequency_hz": m.reference_frequency_hz,
                        "reference_decoupling": m.reference_decoupling,
                        "frequency_deviation": m.frequency_deviation,
                    }
                    for m in c.modes
                ],
            }
            for c in comparisons
        ],
    }


def comparison_rows(comparisons: list[VariantModes]) -> tuple[list[str], list[list]]:
    header = [
        "variant",
        "dof",
        "direction",
        "mode_index",
        "frequency_hz",
        "reference_hz",
        "deviation",
        "decoupling",
        "reference_decoupling",
    ]
    rows = [
        [
            c.variant,
            c.dof,
            m.direction,
            m.mode_index + 1,
            m.frequency_hz,
            m.reference_frequency_hz,
            m.frequency_deviation,
            m.decoupling,
            m.reference_decoupling,
        ]
        for c in comparisons
        for m in c.modes
    ]
    return header, rows


def _optional(value: float | None, spec: str) -> str:
    return "-" if value is None else format(value, spec)


def comparison_markdown(problem: Problem, comparisons: list[VariantModes]) -> str:
    lines = [
        f"# {problem.name}: the {problem.powertrain} modes of every variant",
        "",
        "Ours beside the problem's reference values ('-' where it has none). Deviation is "
        "ours / reference - 1; rates in %.",
        "",
    ]
    header = ["mode"]
    for c in comparisons:
        header += [f"{c.variant} f (Hz)", "ref", "dev %", "rate %", "ref %"]
    rows = []
    for direction in (m.direction for m in comparisons[0].modes):
        row = [direction]
        for c in comparisons:
            m = next(x for x in c.modes if x.direction == direction)
            deviation = m.frequency_deviation
            reference_rate = m.reference_decoupling
            row += [
                f"{m.frequency_hz:.4f}",
                _optional(m.reference_frequency_hz, ".4f"),
                _optional(None if deviation is None else 100 * deviation, "+.1f"),
                f"{100 * m.decoupling:.2f}",
                _optional(None if reference_rate is None else 100 * reference_rate, ".2f"),
            ]
        rows.append(row)
    return "\n".join(lines + _markdown_table(header, rows)) + "\n"


def _cell(value: float | None, spec: str, width: int) -> str:
    return ("-" if value is None else format(value, spec)).rjust(width)


def _comparison_block(
    comparisons: list[VariantModes], title: str, columns: tuple[str, ...], row
) -> list[str]:
    width = 9
    block = width * len(columns)
    lines = [
        title,
        f"{'mode':<6}"
        + "".join(f"{c.variant} ({c.dof} DOF)".center(block + 2) for c in comparisons),
    ]
    lines.append(
        " " * 6
        + "".join(("".join(h.rjust(width) for h in columns)).ljust(block + 2) for _ in comparisons)
    )
    directions = [m.direction for m in comparisons[0].modes] if comparisons else []
    for direction in directions:
        cells = []
        for comparison in comparisons:
            mode = next((m for m in comparison.modes if m.direction == direction), None)
            cells.append(("".join(row(mode, width)) if mode else "").ljust(block + 2))
        lines.append((f"{direction:<6}" + "".join(cells)).rstrip())
    return [line.rstrip() for line in lines]


def format_comparison(problem: Problem, comparisons: list[VariantModes]) -> str:
    """The powertrain modes of every variant beside the reference (for oem.yaml, Table 7)."""

    def frequency_row(mode, width):
        deviation = mode.frequency_deviation
        return [
            _cell(mode.frequency_hz, ".4f", width),
            _cell(mode.reference_frequency_hz, ".4f", width),
            _cell(None if deviation is None else 100 * deviation, "+.1f", width),
        ]

    def decoupling_row(mode, width):
        reference = mode.reference_decoupling
        return [
            _cell(100 * mode.decoupling, ".2f", width),
            _cell(None if reference is None else 100 * reference, ".2f", width),
            _cell(
                None if reference is None else 100 * (mode.decoupling - reference), "+.2f", width
            ),
        ]

    lines = [
        f"{problem.name}: the {problem.powertrain} modes of every variant, ours beside the "
        "problem's reference values ('-' where it has none).",
        "",
    ]
    lines += _comparison_block(
        comparisons,
        "Natural frequency (Hz); dev = ours/reference - 1",
        ("ours", "ref", "dev %"),
        frequency_row,
    )
    lines.append("")
    lines += _comparison_block(
        comparisons,
        "Decoupling rate (%); diff in percentage points",
        ("ours", "ref", "diff"),
        decoupling_row,
    )
    return "\n".join(lines) + "\n"


# --- check ----------------------------------------------------------------------------------


def check_document(problem: Problem, systems: list[System], warnings: list[str]) -> dict:
    return {
        "problem": problem.name,
        "source": problem.source,
        "valid": True,
        "powertrain": problem.powertrain,
        "bodies": [{"name": b.name, "mass_kg": b.mass, "cg_m": list(b.cg)} for b in problem.bodies],
        "mounts": [
            {
                "name": m.name,
                "connects": list(m.connects),
                "position_m": list(m.position),
                "stiffness_n_per_m": list(m.stiffness),
                "loss_factor": m.loss_factor,
            }
            for m in problem.mounts
        ],
        "variants": [
            {"name": s.variant.name, "dof": s.size, "free": list(s.dof_labels)} for s in systems
        ],
        "warnings": warnings,
    }


def format_check(problem: Problem, systems: list[System], warnings: list[str]) -> str:
    lines = [
        f"{problem.source}: valid",
        f"  name:       {problem.name}",
        f"  powertrain: {problem.powertrain}",
        "  bodies:",
    ]
    for body in problem.bodies:
        cg = ", ".join(f"{1000 * c:g}" for c in body.cg)
        lines.append(f"    {body.name:<12} {body.mass:g} kg, CG ({cg}) mm")
    lines.append(f"  mounts:     {len(problem.mounts)}")
    for mount in problem.mounts:
        k = ", ".join(f"{s / 1000:g}" for s in mount.stiffness)
        lines.append(f"    {mount.name:<12} {' - '.join(mount.connects):<16} k = ({k}) N/mm")
    lines.append("  variants:")
    for system in systems:
        lines.append(f"    {system.variant.name:<12} {system.size} DOF")
    lines.append(f"  warnings:   {len(warnings)}")
    return "\n".join(lines) + "\n"


# --- optimization ---------------------------------------------------------------------------


def _tracked_mode_documents(report, powertrain: str) -> list[dict]:
    return [
        {
            "index": mode.index + 1,
            "frequency_hz": mode.frequency_hz,
            "body": powertrain,
            "direction": mode.direction,
            "decoupling": mode.decoupling,
            "energy": mode.energy,
        }
        for mode in report.modes
    ]


def solution_document(solution) -> dict:
    """The `solve --json` document; frequencies and rates are the verified ones."""
    return {
        "status": solution.status,
        "solver": solution.solver,
        "iterations": solution.iterations,
        "wall_s": solution.wall_s,
        "objective": solution.objective,
        "objectives": {
            "decoupling": solution.optimal.decoupling,
            "body_response": solution.optimal.body_response_mm,
        },
        "design": solution.design,
        "initial": {"modes": _tracked_mode_documents(solution.initial, solution.powertrain)},
        "optimal": {"modes": _tracked_mode_documents(solution.optimal, solution.powertrain)},
        "max_violation": solution.max_violation,
        "message": solution.message,
        "return_status": solution.return_status,
        "problem": solution.problem,
        "variant": solution.variant,
        "build_s": solution.build_s,
        "starts": solution.starts,
        "units": {
            "design": "file units (mm, N/mm)",
            "body_response": "mm",
            "max_violation": "Hz (band, separation) or fraction of range (design bounds)",
        },
    }


def _percent(value: float | None) -> str:
    return "-" if value is None else f"{100 * value:.2f}"


def fig9_rows(solution, reference) -> list[list[str]]:
    before = reference.decoupling if reference else {}
    after = reference.optimized_decoupling if reference else {}
    rows = []
    for initial, optimal in zip(solution.initial.modes, solution.optimal.modes, strict=True):
        d = initial.direction
        rows.append(
            [
                d,
                f"{initial.frequency_hz:.4f}",
                f"{optimal.frequency_hz:.4f}",
                _percent(initial.decoupling),
                _percent(optimal.decoupling),
                _percent(before.get(d)),
                _percent(after.get(d)),
            ]
        )
    return rows


FIG9_HEADER = [
    "mode",
    "f before (Hz)",
    "f after (Hz)",
    "rate before %",
    "rate after %",
    "paper before %",
    "paper after %",
]


def _text_table(header: list[str], rows: list[list[str]]) -> list[str]:
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(header)]
    line = "  ".join(h.rjust(w) for h, w in zip(header, widths, strict=True))
    return [line, "-" * len(line)] + [
        "  ".join(c.rjust(w) for c, w in zip(row, widths, strict=True)) for row in rows
    ]


def _markdown_table(header: list[str], rows: list[list[str]]) -> list[str]:
    return ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)] + [
        "| " + " | ".join(row) + " |" for row in rows
    ]


def format_solution(solution, problem: Problem) -> str:
    reference = problem.reference.get(solution.variant)
    lines = [
        f"{problem.name}: decoupling optimization of variant {solution.variant}",
        f"status: {solution.status} ({solution.message})",
        f"solver: {solution.solver}, {solution.iterations} iterations, "
        f"solve {solution.wall_s:.3f} s, set-up {solution.build_s:.3f} s"
        + (f", {solution.starts} starts" if solution.starts > 1 else ""),
        f"F1 = 6 - sum of rates: {solution.initial.decoupling:.6f} -> "
        f"{solution.optimal.decoupling:.6f} (verified by the numeric modal analysis)",
    ]
    if solution.optimal.body_response_mm is not None:
        lines.append(
            f"F2 body CG displacement: {solution.initial.body_response_mm:.4g} -> "
            f"{solution.optimal.body_response_mm:.4g} mm"
        )
    lines.append(f"max constraint violation: {solution.max_violation:.2e}")
    lines += ["", "Engine modes before and after (Fig. 9):"]
    lines += _text_table(FIG9_HEADER, fig9_rows(solution, reference))
    return "\n".join(lines) + "\n"


def design_rows(solution, problem: Problem) -> list[list[str]]:
    rows = []
    variables = problem.optimization.variables if problem.optimization else ()
    for variable in variables:
        value = solution.design[variable.path]
        values = [value] if isinstance(value, float) else value
        for k, number in enumerate(values):
            rows.append(
                [
                    variable.path + ("" if len(values) == 1 else f"[{k}]"),
                    f"{variable.initial[k] * variable.to_file:.6g}",
                    f"{number:.6g}",
                    f"{variable.lower[k] * variable.to_file:.6g} .. "
                    f"{variable.upper[k] * variable.to_file:.6g}",
                ]
            )
    return rows


def solution_markdown(solution, problem: Problem, excitation_note: str) -> str:
    reference = problem.reference.get(solution.variant)
    optimal = "optimal and verified" if solution.status == "optimal" else "NOT OPTIMAL"
    lines = [
        f"# Decoupling optimization: {problem.name}",
        "",
        f"- **Status: {solution.status}** ({optimal}). {solution.message}",
        f"- Solver: `{solution.solver}`, {solution.iterations} iterations, "
        f"{solution.wall_s:.3f} s solve, {solution.build_s:.3f} s set-up, "
        f"{solution.starts} start(s).",
        f"- Variant `{solution.variant}`; the six `{solution.powertrain}` modes are tracked.",
        f"- F1 = 6 - sum of decoupling rates: {solution.initial.decoupling:.6f} -> "
        f"{solution.optimal.decoupling:.6f}. NLP objective (weighted, normalized): "
        f"{solution.objective if solution.objective is None else f'{solution.objective:.8f}'}.",
    ]
    if solution.optimal.body_response_mm is not None:
        lines.append(
            f"- F2, the body CG displacement amplitude: {solution.initial.body_response_mm:.4g} ->"
            f" {solution.optimal.body_response_mm:.4g} mm. {excitation_note}"
        )
    lines += [
        f"- Max constraint violation, re-checked by the numeric modal analysis: "
        f"{solution.max_violation:.2e}.",
        "",
        "Every frequency and rate below comes from a numeric modal analysis of the optimal design "
        "(no NLP variable); the paper's columns are its Fig. 9 values.",
        "",
    ]
    lines += _markdown_table(FIG9_HEADER, fig9_rows(solution, reference))
    lines += ["", "## Design", ""]
    lines += _markdown_table(
        ["variable", "initial", "optimum", "bounds"], design_rows(solution, problem)
    )
    return "\n".join(lines) + "\n"


def csv_text(header: list[str], rows: list[list]) -> str:
    """A CSV table; numbers are written with repr precision, so the file is exact."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(header)
    writer.writerows(rows)
    return buffer.getvalue()


def pareto_rows(front) -> tuple[list[str], list[list]]:
    directions = [m.direction for m in front.points[0].optimal.modes]
    header = ["point", "epsilon", "status", "F1", "F2_mm"]
    header += [f"rate_{d}" for d in directions] + [f"f_{d}_hz" for d in directions]
    rows = []
    for k, (epsilon, point) in enumerate(zip(front.epsilons, front.points, strict=True)):
        rows.append(
            [
                k + 1,
                epsilon if np.isfinite(epsilon) else "inf",
                point.status,
                point.optimal.decoupling,
                point.optimal.body_response_mm,
            ]
            + [m.decoupling for m in point.optimal.modes]
            + [m.frequency_hz for m in point.optimal.modes]
        )
    return header, rows


def pareto_document(front) -> dict:
    header, rows = pareto_rows(front)
    return {
        "problem": front.points[0].problem,
        "variant": front.points[0].variant,
        "method": "epsilon-constraint: min F1 s.t. F2 / F2_0 <= epsilon",
        "F2_0_mm": front.response_scale_mm,
        "points": [
            {**dict(zip(header, row, strict=True)), "design": point.design}
            for row, point in zip(rows, front.points, strict=True)
        ],
    }


def format_pareto(front) -> str:
    _, rows = pareto_rows(front)
    table = [
        [str(r[0]), f"{r[1]:.4f}" if r[1] != "inf" else "inf", r[2], f"{r[3]:.6f}", f"{r[4]:.4g}"]
        for r in rows
    ]
    lines = [
        f"{front.points[0].problem}: F1-F2 front, variant {front.points[0].variant}",
        "epsilon bounds F2 / F2_0; F2 is the body CG displacement amplitude in mm",
        "",
    ]
    return (
        "\n".join(lines + _text_table(["point", "epsilon", "status", "F1", "F2 (mm)"], table))
        + "\n"
    )


# --- studies ----------------------------------------------------------------------------------


def _array(values) -> list:
    return [None if not np.isfinite(v) else float(v) for v in np.ravel(values)]


def sweep_document(result) -> dict:
    return {
        "problem": result.problem,
        "variant": result.variant,
        "factors": list(result.factors),
        "directions": list(result.directions),
        "nominal_hz": _array(result.nominal_hz),
        "cases": [
            {
                "mount": case.mount,
                "component": case.component,
                "frequencies_hz": case.frequencies_hz.tolist(),
                "normalized": result.normalized(case).tolist(),
                "mac": case.mac.tolist(),
            }
            for case in result.cases
        ],
    }


def format_sweep(result) -> str:
    lines = [
        f"{result.problem}, variant {result.variant}: f / f nominal of the "
        "tracked modes, at the largest and smallest factor",
        "",
    ]
    low, high = int(np.argmin(result.factors)), int(np.argmax(result.factors))
    header = (
        ["stiffness"]
        + [f"{d} x{result.factors[low]:g}" for d in result.directions]
        + [f"{d} x{result.factors[high]:g}" for d in result.directions]
    )
    rows = [
        [f"{case.mount}.{case.component}"]
        + [f"{v:.3f}" for v in result.normalized(case)[low]]
        + [f"{v:.3f}" for v in result.normalized(case)[high]]
        for case in result.cases
    ]
    return "\n".join(lines + _text_table(header, rows)) + "\n"


def local_sensitivity_document(result) -> dict:
    return {
        "problem": result.problem,
        "variant": result.variant,
        "method": "local",
        "directions": list(result.directions),
        "parameters": list(result.parameters),
        "frequencies_hz": _array(result.frequencies_hz),
        "decoupling": _array(result.decoupling),
        "frequency_derivative_si": result.frequency_derivative.tolist(),
        "decoupling_derivative_si": result.decoupling_derivative.tolist(),
        "frequency_elasticity": [_array(r) for r in result.frequency_elasticity],
        "decoupling_elasticity": [_array(r) for r in result.decoupling_elasticity],
    }


def _top(values: np.ndarray, names, count: int = 3) -> str:
    values = np.nan_to_num(values)
    order = np.argsort(-np.abs(values))[:count]
    return ", ".join(f"{names[k]} {values[k]:+.3f}" for k in order)


def format_local_sensitivity(result) -> str:
    names = [n.removeprefix("mounts.") for n in result.parameters]
    lines = [
        f"{result.problem}, variant {result.variant}: the largest elasticities "
        "(k / y) dy / dk at the nominal design",
        "",
    ]
    rows = [
        [
            f"mode {d}",
            _top(result.frequency_elasticity[a], names),
            _top(result.decoupling_elasticity[a], names),
        ]
        for a, d in enumerate(result.directions)
    ]
    return "\n".join(lines + _text_table(["response", "frequency", "decoupling rate"], rows)) + "\n"


def sobol_document(result) -> dict:
    return {
        "problem": result.problem,
        "variant": result.variant,
        "method": "sobol",
        "model_runs": result.samples,
        "variables": list(result.variables),
        "first_order": {k: _array(v) for k, v in result.first_order.items()},
        "total": {k: _array(v) for k, v in result.total.items()},
        "first_order_conf": {k: _array(v) for k, v in result.first_order_conf.items()},
        "total_conf": {k: _array(v) for k, v in result.total_conf.items()},
    }


def format_sobol(result) -> str:
    names = [n.removeprefix("mounts.") for n in result.variables]
    lines = [
        f"{result.problem}, variant {result.variant}: the largest total Sobol indices "
        f"({result.samples} model runs)",
        "",
    ]
    rows = [[key, _top(result.total[key], names)] for key in result.total]
    return "\n".join(lines + _text_table(["response", "total index ST"], rows)) + "\n"


def frf_document(study) -> dict:
    variants = []
    for response in study.responses:
        peaks = {}
        for body, amplitudes in response.bodies.items():
            for k, direction in enumerate(DIRECTIONS):
                magnitude = np.abs(amplitudes[:, k])
                if magnitude.any():
                    j = int(np.argmax(magnitude))
                    peaks[f"{body}.{direction}"] = {
                        "frequency_hz": float(response.frequencies_hz[j]),
                        "amplitude": float(1000 * magnitude[j]),
                    }
        variants.append({"variant": response.variant, "peaks": peaks})
    return {
        "problem": study.problem,
        "excitation": study.excitation,
        "damping": study.damping,
        "units": {"translation": "mm", "rotation": "mrad", "force": "N"},
        "variants": variants,
    }


def format_frf(study) -> str:
    document = frf_document(study)
    lines = [
        f"{study.problem}: response to '{study.excitation}' ({study.damping})",
        "",
        "Largest CG amplitude of each body (mm or mrad) and where it occurs:",
    ]
    rows = []
    for variant in document["variants"]:
        for key, peak in variant["peaks"].items():
            rows.append(
                [variant["variant"], key, f"{peak['frequency_hz']:.2f}", f"{peak['amplitude']:.4g}"]
            )
    return "\n".join(lines + _text_table(["variant", "DOF", "at (Hz)", "peak"], rows)) + "\n"
