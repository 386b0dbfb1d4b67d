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
