"""Figures, written atomically as PNG. Matplotlib runs headless (Agg)."""

from __future__ import annotations

import io
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from .report import write_atomic


def save(figure, path: str | Path) -> Path:
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=120, bbox_inches="tight", metadata={"Software": None})
    plt.close(figure)
    return write_atomic(path, buffer.getvalue())


def decoupling_chart(
    title: str, directions: list[str], series: dict[str, list[float | None]], path: str | Path
) -> Path:
    """Grouped bars of decoupling rates (%) per mode direction, like the paper's Fig. 9."""
    figure, axes = plt.subplots(figsize=(10, 4.8))
    width = 0.8 / max(len(series), 1)
    positions = np.arange(len(directions))
    styles = [{"color": c} for c in ("#9bb7d4", "#1f4e79", "#e8b38a", "#a0522d")]
    for k, (label, values) in enumerate(series.items()):
        heights = [np.nan if v is None else 100 * v for v in values]
        bars = axes.bar(
            positions + (k - (len(series) - 1) / 2) * width,
            heights,
            width,
            label=label,
            **styles[k % len(styles)],
        )
        axes.bar_label(bars, fmt="%.1f", fontsize=7, padding=2, rotation=90)
    axes.set_xticks(positions, [f"mode {d}" for d in directions])
    axes.set_ylabel("decoupling rate (%)")
    axes.set_ylim(0, 112)
    axes.set_title(title, fontsize=10)
    axes.legend(
        loc="upper center", bbox_to_anchor=(0.5, -0.08), ncol=len(series), fontsize=8, frameon=False
    )
    axes.grid(axis="y", alpha=0.3)
    return save(figure, path)


def pareto_chart(
    title: str, f1: list[float], f2_mm: list[float], optimal: list[bool], path: str | Path
) -> Path:
    """The F1-F2 trade-off: decoupling objective against body response."""
    figure, axes = plt.subplots(figsize=(7, 4.5))
    good = np.array(optimal, bool)
    f1_values, f2_values = np.array(f1, float), 1000 * np.array(f2_mm, float)  # in µm
    axes.plot(f1_values[good], f2_values[good], "o-", color="#1f4e79", label="verified optimal")
    if (~good).any():
        axes.plot(
            f1_values[~good],
            f2_values[~good],
            "x",
            color="#b22222",
            markersize=9,
            label="not optimal",
        )
    for k, (x, y) in enumerate(zip(f1_values, f2_values, strict=True)):
        axes.annotate(str(k + 1), (x, y), textcoords="offset points", xytext=(5, 4), fontsize=7)
    axes.set_xlabel("F1 = 6 - sum of decoupling rates (-)")
    axes.set_ylabel("F2: body CG displacement amplitude (µm)")
    axes.set_title(title, fontsize=10)
    axes.grid(alpha=0.3)
    axes.legend(fontsize=8)
    return save(figure, path)
