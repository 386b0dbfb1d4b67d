"""What `mountopt robustness` prints and writes: pass rates, the worst samples, the spread of
each tracked mode, and the histograms."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..studies.robustness import PASS_TOLERANCE, PERCENTILES, Rates, Robustness, Worst
from ..tolerances import ToleranceSet
from . import plots
from .files import csv_text, to_json, write_atomic
from .tables import counted, optional, text_table

KEYS = tuple(f"p{p:02d}" for p in PERCENTILES)  # p01, p50, p99


def _found(value: float) -> float | None:
    """None where no sample had its modes found (every fixed point lost: NaN)."""
    return float(value) if np.isfinite(value) else None


def _percentiles(values: tuple[float, ...]) -> dict:
    return {key: _found(v) for key, v in zip(KEYS, values, strict=True)}


def sample_document(worst: Worst, tolerances: ToleranceSet, source: str) -> dict:
    """A sample as the built part: each stiffness as a factor of its design value, each
    position as an offset (mm)."""
    stiffness, position = {}, {}
    for toleranced, u in zip(tolerances.parameters, worst.deviations, strict=True):
        if toleranced.relative:
            stiffness[toleranced.label] = 1.0 + toleranced.tolerance * float(u)
        else:
            position[toleranced.label] = 1e3 * toleranced.tolerance * float(u)
    document = {"index": worst.index, "source": source, "stiffness_factor": stiffness}
    if position:
        document["position_offset_mm"] = position
    return document


def _worst_document(rates: Rates, tolerances: ToleranceSet, source: str) -> dict | None:
    worst = rates.worst
    if worst is None:
        return None
    return {
        "criterion": worst.criterion,
        "margin": _found(worst.margin),
        "sample": sample_document(worst, tolerances, source),
    }


def _rates_document(rates: Rates, tolerances: ToleranceSet, source: str) -> dict:
    return {
        "pass_rate": rates.pass_rate,
        "criteria": {c.key: c.pass_rate for c in rates.criteria},
        "worst": _worst_document(rates, tolerances, source),
        "unconverged": rates.unconverged,
    }


def robustness_document(result: Robustness) -> dict:
    """`{samples, pass_rate, criteria: {NAME: pass_rate}, worst: {criterion, margin, sample},
    modes: [{direction, frequency_hz: {p01, p50, p99}, decoupling: {p01, p50, p99}}]}`, and
    what they were taken of: the design, the tolerances, the corners, what was left out."""
    monte = result.monte_carlo
    tolerances = result.tolerances
    document = {
        "problem": result.problem,
        "variant": result.variant,
        "design": result.design,
        "tolerances": {
            "description": tolerances.describe(),
            "distribution": str(tolerances.distribution),
            "parameters": [t.name for t in tolerances.parameters],
        },
        "seed": result.seed,
        "samples": 0 if monte is None else monte.samples,
        "pass_rate": None if monte is None else monte.pass_rate,
        "criteria": {} if monte is None else {c.key: c.pass_rate for c in monte.criteria},
        "worst": None if monte is None else _worst_document(monte, tolerances, "monte_carlo"),
        "modes": [
            {
                "direction": m.direction,
                "frequency_hz": _percentiles(m.frequency_hz),
                "decoupling": _percentiles(m.decoupling),
            }
            for m in result.modes
        ],
        "corners": None,
        "left_out": dict(result.left_out),
        "unconverged_samples": 0 if monte is None else monte.unconverged,
    }
    if monte is not None and monte.predicted is not None:
        document["predicted_pass_rate"] = monte.predicted
    if result.corners is not None:
        document["corners"] = {
            "count": result.corners.samples,
            "total": result.corner_total,
            **_rates_document(result.corners, tolerances, "corner"),
        }
    return document


def _percent(value: float | None) -> str:
    return "-" if value is None else f"{100 * value:.2f} %"


def _rate_rows(rates: Rates) -> list[list[str]]:
    rows = [
        [
            c.label,
            f"{optional(c.nominal_margin, '.4g')} {c.unit}".rstrip(),
            _percent(c.pass_rate),
            f"{optional(_found(c.worst.margin), '.4g')} {c.unit}".rstrip(),
            str(c.worst.index),
        ]
        for c in rates.criteria
    ]
    if not rows:  # every constraint left out (or none): nothing was checked
        return [["none checked", "", "-", "", ""]]
    rows.append(["all the checked ones", "", _percent(rates.pass_rate), "", ""])
    return rows


def _deviations(worst: Worst, tolerances: ToleranceSet) -> str:
    parts = []
    for toleranced, u in zip(tolerances.parameters, worst.deviations, strict=True):
        if toleranced.relative:
            parts.append(f"{toleranced.label} x{1 + toleranced.tolerance * u:.3f}")
        else:
            parts.append(f"{toleranced.label} {1e3 * toleranced.tolerance * u:+.2f} mm")
    return ", ".join(parts)


def _lost_line(count: int, name: str, in_percentiles: bool) -> str:
    """Where `count` samples or corners lost a tracked mode's fixed point."""
    line = (
        f"at {count} {name}(s) a tracked mode's fixed point f = f(K'(f)) did not converge: "
        "counted as failing every constraint"
    )
    return line + (", left out of the percentiles" if in_percentiles else "")


def format_robustness(result: Robustness) -> str:
    tolerances = result.tolerances
    monte = result.monte_carlo
    lines = [
        f"{result.problem}: robustness of {result.design} (variant {result.variant})",
        f"tolerances: {tolerances.describe()}",
    ]
    header = ["constraint", "nominal margin", "pass rate", "worst margin", "worst sample"]
    if monte is not None:
        lines += [
            f"Monte Carlo: {counted(monte.samples, 'sample')} (seed {result.seed}), "
            f"run {result.executor}",
            "",
            text_table(header, _rate_rows(monte)),
        ]
        if monte.predicted is not None:
            lines.append(f"predicted by the first-order model: {_percent(monte.predicted)}")
    if monte is not None and monte.unconverged:
        lines.append(_lost_line(monte.unconverged, "sample", in_percentiles=True))
    if result.corners is not None:
        corners = result.corners
        which = (
            f"all {corners.samples} corners"
            if corners.samples == result.corner_total
            else f"a sample of {corners.samples} of the {result.corner_total} corners "
            f"(seed {result.seed})"
        )
        lines += ["", f"Corners of the tolerance box: {which}", ""]
        lines.append(text_table([*header[:-1], "worst corner"], _rate_rows(corners)))
        if corners.unconverged:
            lines.append(_lost_line(corners.unconverged, "corner", in_percentiles=monte is None))
    for key, reason in result.left_out:
        lines.append(f"left out: {key}: {reason}")
    for name, rates in (("sample", monte), ("corner", result.corners)):
        if rates is None or rates.worst is None:
            continue
        if rates.unconverged == rates.samples:  # no margin was computed anywhere
            lines += ["", f"worst {name}: none, no {name} had its modes found"]
            continue
        worst = rates.worst
        label = next(c.label for c in rates.criteria if c.key == worst.criterion)
        which = (
            "the constraint that fails most often" if rates.pass_rate < 1 else "every one passes"
        )
        lines += [
            "",
            f"worst {name} of {label} ({which}): {name} {worst.index} (counted from 0, as in "
            f"the JSON), margin {optional(_found(worst.margin), '.4g')}",
            "  " + _deviations(worst, tolerances),
        ]
    spread = [
        [
            m.direction,
            f"{m.nominal_hz:.4f}",
            *(optional(_found(v), ".4f") for v in m.frequency_hz),
            f"{100 * m.nominal_rate:.2f}",
            *(optional(_found(v), ".2f", 100) for v in m.decoupling),
        ]
        for m in result.modes
    ]
    percentiles = [f"p{p}" for p in PERCENTILES]
    lines += [
        "",
        "Tracked modes: frequency (Hz) and decoupling rate (%), nominal and percentiles:",
        text_table(
            ["mode", "f nominal", *(f"f {p}" for p in percentiles), "rate nominal"]
            + [f"rate {p}" for p in percentiles],
            spread,
        ),
    ]
    return "\n".join(lines) + "\n"


def _outside(values: np.ndarray, edges: list[tuple[float, float]]) -> float:
    """The share of `values` outside any of the (lower, upper) edges."""
    out = np.zeros(len(values), bool)
    for low, high in edges:
        out |= (values < low - PASS_TOLERANCE) | (values > high + PASS_TOLERANCE)
    return float(out.mean())


def _panels(result: Robustness) -> tuple[list, list]:
    """Histograms of the samples whose modes were all found."""
    found = ~np.isnan(result.frequencies_hz).any(axis=1)
    frequencies, rates = result.frequencies_hz[found], result.rates[found]
    frequency, rate = [], []
    for j, mode in enumerate(result.modes):
        limits: list[tuple[float, str]] = []
        edges = []
        if result.band is not None:
            limits += [(result.band[0], "band"), (result.band[1], "band")]
            edges.append(result.band)
        if mode.direction in result.windows:
            low, high = result.windows[mode.direction]
            limits += [(low, "window"), (high, "window")]
            edges.append((low, high))
        values = frequencies[:, j]
        title = f"mode {mode.direction}"
        if edges and len(values):
            title += f": {100 * _outside(values, edges):.1f} % outside"
        frequency.append(plots.HistogramPanel(title, values, mode.nominal_hz, tuple(limits)))
        least = result.minimum_rates.get(mode.direction)
        title = f"mode {mode.direction}"
        if least is not None and len(rates):
            title += f": {100 * _outside(rates[:, j], [(least, np.inf)]):.1f} % below"
        rate.append(
            plots.HistogramPanel(
                title,
                100 * rates[:, j],
                100 * mode.nominal_rate,
                () if least is None else ((100 * least, "least rate"),),
            )
        )
    return frequency, rate


def robustness_rows(result: Robustness) -> tuple[list[str], list[list]]:
    header = ["direction", "frequency_nominal_hz"]
    header += [f"frequency_{k}_hz" for k in KEYS] + ["decoupling_nominal"]
    header += [f"decoupling_{k}" for k in KEYS]
    rows = [
        [
            m.direction,
            m.nominal_hz,
            *_percentiles(m.frequency_hz).values(),
            m.nominal_rate,
            *_percentiles(m.decoupling).values(),
        ]
        for m in result.modes
    ]
    return header, rows


def write_robustness(result: Robustness, out: Path) -> list[Path]:
    written = [
        write_atomic(out / "robustness.json", to_json(robustness_document(result))),
        write_atomic(out / "robustness.csv", csv_text(*robustness_rows(result))),
    ]
    frequency, rate = _panels(result)
    count = len(result.frequencies_hz)
    shown = counted(count, "sample")
    if result.unconverged:
        shown = f"{count - result.unconverged} of {count} samples (the rest not converged)"
    title = f"{result.problem}: {shown}, {result.tolerances.describe()}"
    jobs = [
        (
            plots.histogram_chart,
            (title, frequency, "frequency (Hz)", out / "robustness_frequencies.png"),
        ),
        (plots.histogram_chart, (title, rate, "decoupling rate (%)", out / "robustness_rates.png")),
    ]
    return written + plots.draw_all(jobs)


def summary_line(rates: Rates) -> str:
    """`pass rate 15.85 % (frequency_band_hz 22.65 %, min_separation_hz 68.38 %)`."""
    each = ", ".join(f"{c.key} {_percent(c.pass_rate)}" for c in rates.criteria)
    return f"pass rate {_percent(rates.pass_rate)} ({each})"
