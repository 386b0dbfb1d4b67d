"""Problems with the per-mode criteria, for the tests: oem.yaml with lines spliced into its
`optimization` block, and the numeric quantities of a design that the NLP must reproduce."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from conftest import OEM

from mountopt.analysis.modal import analyse, body_modes
from mountopt.schema import load_problem

SEPARATION_LINE = (
    "    min_separation_hz: 1.0       # between neighbours in the starting frequency order\n"
)
DECOUPLING_LINE = "    decoupling: {weight: 1.0}    #"

# Each of these is ACTIVE at its optimum on oem.yaml (the unconstrained optimum has the z rate
# 65.89 %, rz at 11.956 Hz and left u/w = 0.172): see the solves below.
MINIMUM = "    min_decoupling: {default: 0.5, z: 0.66}\n"
WINDOW = "    frequency_windows_hz: {rz: [8, 11.8]}\n"
RATIO = (
    "    stiffness_ratios:\n"
    "      - {mount: left, ratio: u/w, lower: 0.2, upper: 0.3}\n"
    "      - {mount: rear, ratio: (u+w)/v, upper: 1.0}\n"
)
WEIGHTS = "{weight: 1.0, weights: {rz: 2, z: 2}}"


def oem_text(constraints: str = "", decoupling: str | None = None, edits=()) -> str:
    """oem.yaml with `constraints` (indented lines) added to its constraints block, its
    `decoupling` block replaced, and each (old, new) of `edits` applied."""
    text = OEM.read_text()
    assert SEPARATION_LINE in text and DECOUPLING_LINE in text
    text = text.replace(SEPARATION_LINE, SEPARATION_LINE + constraints)
    if decoupling is not None:
        text = text.replace(DECOUPLING_LINE, f"    decoupling: {decoupling}    #")
    for old, new in edits:
        assert old in text, old
        text = text.replace(old, new)
    return text


def oem_file(folder: Path, constraints: str = "", decoupling: str | None = None, edits=()) -> Path:
    path = folder / "oem_per_mode.yaml"
    path.write_text(oem_text(constraints, decoupling, edits))
    return path


def oem_with(folder: Path, constraints: str = "", decoupling: str | None = None, edits=()):
    return load_problem(oem_file(folder, constraints, decoupling, edits))


def numeric(prepared, design: np.ndarray) -> dict[str, np.ndarray]:
    """The tracked modes' frequencies and rates from the numeric modal analysis, labelled by
    the assignment rule, and the design's parameter vector (no clipping to the bounds)."""
    system, space = prepared.system, prepared.space
    p = space.parameters(design, system.parameters.nominal)
    modes = {m.direction: m for m in body_modes(analyse(system, p), prepared.problem.powertrain)}
    tracked = [modes[d] for d in prepared.tracking.directions]
    return {
        "frequencies": np.array([m.frequency_hz for m in tracked]),
        "rates": np.array([m.decoupling for m in tracked]),
        "p": p,
    }
