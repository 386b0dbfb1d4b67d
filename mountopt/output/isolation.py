"""What `mountopt isolation` prints and writes: a summary table, `isolation_<excitation>.csv`
and figures against engine speed."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..analysis.isolation import SpeedResponse, acceleration
from ..problem import DIRECTIONS, Problem
from ..studies.isolation import IsolationStudy
from ..units import to_mm
from . import plots
from .files import csv_text, write_atomic
from .tables import grid_point, text_table


def _finite(values) -> list[float | None]:
    return [float(v) if np.isfinite(v) else None for v in np.ravel(values)]


def _cg(response: SpeedResponse, body: str) -> np.ndarray:
    """(F, 6) complex CG amplitudes of a body (m, rad); zero where a DOF is held."""
    amplitudes = np.zeros((len(response.q), 6), complex)
    for k, direction in enumerate(DIRECTIONS):
        label = f"{body}.{direction}"
        if label in response.dof_labels:
            amplitudes[:, k] = response.q[:, response.dof_labels.index(label)]
    return amplitudes


def isolation_document(study: IsolationStudy) -> dict:
    rpm = study.rpm
    mounts, powertrain = [], []
    for result in study.variants:
        response = result.response
        frequencies = response.grid.frequencies_hz
        for element in response.elements:
            isolation = element.isolation_db
            mounts.append(
                {
                    "name": element.name,
                    "variant": result.variant,
                    "connects": list(element.connects),
                    "force_n": _finite(element.force_magnitude),
                    "force_axes_n": {
                        axis: _finite(np.abs(element.force[:, k])) for k, axis in enumerate("xyz")
                    },
                    "engine_side_acceleration_m_s2": _finite(
                        acceleration(element.first_side, frequencies)
                    ),
                    "body_side_acceleration_m_s2": _finite(
                        acceleration(element.second_side, frequencies)
                    ),
                    "isolation_db": None if isolation is None else _finite(isolation),
                }
            )
        cg = to_mm(np.abs(_cg(response, study.powertrain)))  # mm and mrad alike
        powertrain.append(
            {
                "variant": result.variant,
                "body": study.powertrain,
                "translation_mm": {d: _finite(cg[:, k]) for k, d in enumerate("xyz")},
                "rotation_mrad": {
                    d: _finite(cg[:, 3 + k]) for k, d in enumerate(("rx", "ry", "rz"))
                },
            }
        )
    return {
        "problem": study.problem,
        "excitation": study.excitation,
        "order": study.order,
        "rpm": None if rpm is None else _finite(rpm),
        "frequency_hz": _finite(study.frequencies_hz),
        "damping": study.damping,
        "stiffness": {r.variant: r.stiffness for r in study.variants},
        "mounts": mounts,
        "powertrain": powertrain,
    }


def _at(study: IsolationStudy, index: int) -> str:
    if study.rpm is not None:
        return f"{grid_point(study.rpm[index], 0)} rpm"
    return f"{grid_point(study.frequencies_hz[index], 2)} Hz"


FIXED_SIDE_NOTE = (
    '"-" under least (dB): the element\'s second body is the rigid ground (or held), which does '
    "not move, so the acceleration ratio is undefined; judge that element by the force it passes"
)


def format_isolation(study: IsolationStudy) -> str:
    frequencies = study.frequencies_hz
    if study.rpm is not None:
        span = (
            f"order {study.order:g}, {study.rpm[0]:g}-{study.rpm[-1]:g} rpm "
            f"({frequencies[0]:.4g}-{frequencies[-1]:.4g} Hz), {len(frequencies)} points"
        )
    else:
        span = f"one frequency, {frequencies[0]:g} Hz"
    lines = [
        f"{study.problem}: isolation under '{study.excitation}' ({span})",
        f"{study.damping}; {study.variants[0].stiffness}",
        "",
        "Force each element passes to its second body (magnitude), and the isolation "
        "20 log10(|a engine side| / |a body side|):",
    ]
    header = ["variant", "element", "peak |F| (N)", "at", "rms |F| (N)", "least (dB)", "at"]
    rows, fixed, fixed_first = [], False, {}
    for result in study.variants:
        for element in result.response.elements:
            magnitude = element.force_magnitude
            if not magnitude.any():
                continue
            peak = int(np.argmax(magnitude))
            row = [result.variant, element.name, f"{magnitude[peak]:.4g}", _at(study, peak)]
            row.append(f"{np.sqrt(np.mean(magnitude**2)):.4g}")
            isolation = element.isolation_db
            if isolation is None:
                row += ["-", ""]
                if element.second_moves:
                    fixed_first[element.name] = element.connects[0]
                else:
                    fixed = True
            else:
                least = int(np.nanargmin(isolation))  # NaN: a speed with no load
                row += [f"{isolation[least]:.2f}", _at(study, least)]
            rows.append(row)
    lines.append(text_table(header, rows))
    if fixed:
        lines.append(FIXED_SIDE_NOTE)
    lines += [
        f'"-" for {name}: its first body, the engine side, is the rigid ground (or held), '
        f"which does not move: it has no isolation either (its connects lists {first} first)"
        for name, first in fixed_first.items()
    ]
    lines += ["", f"CG response of '{study.powertrain}' (largest amplitude and where):"]
    rows = []
    for result in study.variants:
        cg = to_mm(np.abs(_cg(result.response, study.powertrain)))
        row = [result.variant]
        for k in range(len(DIRECTIONS)):
            peak = int(np.argmax(cg[:, k]))
            row.append(f"{cg[peak, k]:.3g} @ {_at(study, peak)}")
        rows.append(row)
    units = [f"{d} ({'mm' if k < 3 else 'mrad'})" for k, d in enumerate(DIRECTIONS)]
    lines.append(text_table(["variant", *units], rows))
    return "\n".join(lines) + "\n"


def isolation_rows(study: IsolationStudy) -> tuple[list[str], list[list]]:
    """One row per variant and point: forces (N), accelerations (m/s^2), isolation (dB) and
    the powertrain's CG amplitudes (mm, mrad)."""
    first = study.variants[0].response
    header = ["variant", "rpm", "frequency_hz"]
    for element in first.elements:
        name = element.name
        header += [f"{name}.force_{axis}_n" for axis in "xyz"] + [f"{name}.force_n"]
        header += [f"{name}.engine_side_m_s2", f"{name}.body_side_m_s2", f"{name}.isolation_db"]
    header += [
        f"{study.powertrain}.{d}_{'mm' if k < 3 else 'mrad'}" for k, d in enumerate(DIRECTIONS)
    ]
    rows = []
    for result in study.variants:
        response = result.response
        frequencies = response.grid.frequencies_hz
        columns = []
        for element in response.elements:
            columns += [np.abs(element.force[:, k]) for k in range(3)]
            columns.append(element.force_magnitude)
            columns.append(acceleration(element.first_side, frequencies))
            columns.append(acceleration(element.second_side, frequencies))
            isolation = element.isolation_db
            columns.append(np.full(len(frequencies), np.nan) if isolation is None else isolation)
        cg = to_mm(np.abs(_cg(response, study.powertrain)))
        columns += [cg[:, k] for k in range(6)]
        rpm = response.grid.rpm
        for k, frequency in enumerate(frequencies):
            row = [result.variant, "" if rpm is None else float(rpm[k]), float(frequency)]
            row += ["" if not np.isfinite(c[k]) else float(c[k]) for c in columns]
            rows.append(row)
    return header, rows


def figure_names(excitation: str, powertrain: str) -> dict[str, str]:
    """The file of each figure `write_isolation` may draw for an excitation, by what it shows
    (some only where there is something to draw)."""
    stem = f"isolation_{excitation}"
    return {kind: f"{stem}_{kind}.png" for kind in ("forces", "db")} | {
        "cg": f"{stem}_{powertrain}.png"
    }


def figure_clashes(excitation: str, powertrain: str) -> list[str]:
    """The powertrain named after another figure's kind (`db`, `forces`): its CG figure,
    isolation_<excitation>_<powertrain>.png, would be that figure's file."""
    names = figure_names(excitation, powertrain)
    return [
        f"bodies.{powertrain}: isolation draws the powertrain's CG response as "
        f"{names['cg']}, which is also the file of its figure of {shows}: rename the body"
        for kind, shows in (("forces", "the element forces"), ("db", "the isolation in dB"))
        if names[kind] == names["cg"]
    ]


def write_isolation(study: IsolationStudy, problem: Problem, out: Path) -> list[Path]:
    """isolation_<excitation>.csv and, over a speed range, three figures against rpm: the
    element forces, the isolation in dB, and the powertrain's CG response."""
    stem = f"isolation_{study.excitation}"
    header, rows = isolation_rows(study)
    written = [write_atomic(out / f"{stem}.csv", csv_text(header, rows))]
    if study.rpm is None:
        return written  # one point: nothing to draw against speed
    title = f"{study.problem}: '{study.excitation}', engine order {study.order:g}\n{study.damping}"
    forces, levels = {}, {}
    for name in (e.name for e in study.variants[0].response.elements):
        force_series, level_series = {}, {}
        for result in study.variants:
            element = result.response.element(name)
            rpm = result.response.grid.rpm
            if element.force_magnitude.any():
                force_series[result.variant] = (rpm, element.force_magnitude)
            if element.isolation_db is not None:
                level_series[result.variant] = (rpm, element.isolation_db)
        if force_series:
            forces[f"force {name} passes to {element.connects[1]}"] = force_series
        if level_series:
            levels[f"isolation by {name}"] = level_series
    cg = {}
    for k, direction in enumerate(DIRECTIONS):
        series = {}
        for result in study.variants:
            amplitude = to_mm(np.abs(_cg(result.response, study.powertrain)[:, k]))
            if amplitude.any():
                series[result.variant] = (result.response.grid.rpm, amplitude)
        if series:
            cg[f"{study.powertrain} CG, {direction}"] = series
    cg_labels = {panel: "amplitude (mrad)" if ", r" in panel else "amplitude (mm)" for panel in cg}
    names = figure_names(study.excitation, study.powertrain)
    figures = [
        (title, forces, dict.fromkeys(forces, "|force| (N)"), out / names["forces"]),
        (title, cg, cg_labels, out / names["cg"]),
    ]
    jobs = [
        (plots.response_chart, (*figure, "engine speed (rpm)")) for figure in figures if figure[1]
    ]
    if levels:
        path = out / names["db"]
        arguments = (title, levels, dict.fromkeys(levels, "isolation (dB)"), path)
        jobs.append((plots.response_chart, (*arguments, "engine speed (rpm)", False)))
    return written + plots.draw_all(jobs)
