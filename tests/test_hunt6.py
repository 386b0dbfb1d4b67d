"""Defects found by trying today's additions (batched fixed points, held variables, the
write-back, ...) as a user and as a reviewer."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml
from test_dynamic import TABLE_PROBLEM, UNDAMPED_FLUID

from mountopt.schema import problem_from_document

# test_dynamic's undamped fluid, whose design loses a mode, with a box and tolerances
UNDAMPED = (
    UNDAMPED_FLUID
    + """optimization:
  variables:
    - {path: mounts.left.stiffness, lower: [50, 50, 100], upper: [200, 300, 400]}
  constraints: {frequency_band_hz: [3, 40], min_separation_hz: 0.5}
tolerances: {stiffness_percent: 1}
"""
)


@pytest.fixture
def no_recovery(monkeypatch):
    """The fixed-point analysis as it was before a lost mode took an unclaimed solution of the
    scan: the way to have lost modes (rare now) for the tests of how they are reported."""
    from mountopt.analysis import dynamic_modes

    monkeypatch.setattr(dynamic_modes, "_recover", lambda *args: args[-1])


def test_a_monte_carlo_where_every_sample_lost_a_mode_writes_null_not_nan(tmp_path, no_recovery):
    """The design's own fixed point does not converge (two modes on one eigenpair), so no
    sample has its modes found: the percentiles and the worst margin do not exist. They were
    NaN, and writing robustness.json raised (allow_nan=False), then the histograms of no
    samples did: a traceback and nothing written."""
    from mountopt.output.robustness import format_robustness, write_robustness
    from mountopt.studies.robustness import robustness

    result = robustness(problem_from_document(yaml.safe_load(UNDAMPED)), samples=20)
    assert result.unconverged == 20
    write_robustness(result, tmp_path)
    document = json.loads((tmp_path / "robustness.json").read_text())
    assert document["worst"]["margin"] is None
    assert all(v is None for m in document["modes"] for v in m["frequency_hz"].values())
    assert "nan" not in (tmp_path / "robustness.csv").read_text()
    text = format_robustness(result)
    assert "nan" not in text and "worst sample: none, no sample had its modes found" in text
    assert np.isnan(result.frequencies_hz).all()


def test_the_search_takes_no_start_at_a_screened_design_whose_modes_were_lost():
    """The batched fixed points give NaN where a mode was lost; such a design's sorted NaNs
    made the mode order (0, 1, ..., m-1), an order class of its own that each round of
    `distinct_starts` visited: a start at a design the screening could not score."""
    from mountopt.optimize.multistart import Screening, distinct_starts

    rng = np.random.default_rng(0)
    designs = rng.uniform(0, 1, (40, 3))
    orders = np.tile([1, 0, 2], (40, 1))
    violation = np.zeros(40)
    lost = np.arange(40) % 4 == 0
    orders[lost] = [0, 1, 2]  # np.argsort of a row of NaN
    violation[lost] = np.nan
    screening = Screening(designs, orders, rng.uniform(0, 1, 40), violation)
    starts = distinct_starts(screening, designs[1], np.array([1, 0, 2]), 12)
    assert len(starts) == 12
    assert not any(lost[i] for i in starts)


def test_tra_with_modal_frequency_hz_says_the_modes_take_that_frequency():
    """The roll mode is one of K'(12 Hz)'s modes (as `modes` gives them): tra said 'the modes at
    their own frequencies'. Its frequency is the eigenfrequency of K'(12 Hz) of the highest
    MAC with the rotation about the TRA."""
    from mountopt.analysis.modal import mac
    from mountopt.analysis.tra import analyse_tra, tra_shape
    from mountopt.model import build_system
    from mountopt.output.statics import format_tra

    document = yaml.safe_load(TABLE_PROBLEM)
    document |= {"powertrain": {"body": "engine", "crank_axis": [0, 1, 0]}}
    system = build_system(problem_from_document(document | {"modal_frequency_hz": 12}))
    result = analyse_tra(system)
    line = format_tra(result).splitlines()[-1]
    assert "own frequencies" not in line and "12 Hz" in line
    mass = system.matrices().mass
    inverse = np.linalg.inv(np.linalg.cholesky(mass))
    values, vectors = np.linalg.eigh(inverse @ system.stiffness_at([12.0])[0][0] @ inverse.T)
    roll = int(np.argmax(mac(mass, tra_shape(result.tra), inverse.T @ vectors)))
    assert result.roll_frequency_hz == pytest.approx(np.sqrt(values[roll]) / (2 * np.pi), 1e-12)


def test_one_designed_axis_of_a_table_mount_keeps_the_table_s_row_on_the_others():
    """`mounts.c.stiffness.w` designed on a table mount whose file gives no `stiffness`: the
    write-back inserted `stiffness: [0, 0, w]` (the zeros of a left-out rotational
    stiffness), so optimized.yaml had no u, v stiffness at all. The others are the default,
    the table's first row, and the file reads back to the design."""
    from mountopt.model import build_system
    from mountopt.schema.load import write_design_values

    written = write_design_values(TABLE_PROBLEM, {"mounts.c.stiffness.w": 250.0}, "")
    entry = yaml.safe_load(written)["mounts"][2]
    assert entry["stiffness"] == [100, 100, 250]
    system = build_system(problem_from_document(yaml.safe_load(written)))
    index = system.parameters.index
    values = [system.parameters.nominal[index(f"mounts.c.stiffness.{a}")] for a in "uvw"]
    assert values == pytest.approx([1e5, 1e5, 2.5e5], rel=1e-12)  # N/m


def test_corners_whose_fixed_points_were_lost_are_counted_as_corners(no_recovery):
    """The hydraulic set at +-10 %: some corners lose a mode, as some samples do. The count
    was taken of the Monte Carlo's samples alone (the corners' unreported), and of the corners
    where there was no Monte Carlo, printed as 'sample(s)' beside `samples: 0` in the JSON.
    Each set now counts its own, checked against the one-design analysis of each corner."""
    from conftest import ROOT

    from mountopt.analysis.modal import analyse
    from mountopt.output.robustness import format_robustness, robustness_document
    from mountopt.studies.robustness import CORNER_STREAM, design_vector, robustness, study_setup
    from mountopt.tolerances import corner_deviations, corners, tolerance_set

    document = yaml.safe_load((ROOT / "problems" / "nvhteam_140kg_hydromount.yaml").read_text())
    document["tolerances"] = {"stiffness_percent": 10}
    problem = problem_from_document(document)
    result = robustness(problem, samples=0, with_corners=True)
    design = design_vector(problem, None)[0]
    setup = study_setup(problem, design)
    tolerances = tolerance_set(setup.system, problem.tolerances, setup.space.written)
    box = corners(len(tolerances), np.random.default_rng([0, CORNER_STREAM]))
    rows = tolerances.parameters_at(design, corner_deviations(box.codes, len(tolerances)))
    lost = sum(not analyse(setup.system, p).stiffness.converged for p in rows)
    assert lost > 0 and len(rows) == result.corners.samples
    assert result.corners.unconverged == lost
    report = robustness_document(result)
    assert report["unconverged_samples"] == 0 and report["corners"]["unconverged"] == lost
    assert f"at {lost} corner(s)" in format_robustness(result)
    assert "sample(s) a tracked mode" not in format_robustness(result)


def test_a_write_back_into_a_crlf_file_keeps_its_line_endings():
    """An inserted key (and the header) ended in LF alone inside a CRLF file."""
    from mountopt.schema import write_design_values

    crlf = TABLE_PROBLEM.replace("\n", "\r\n")
    text = write_design_values(crlf, {"mounts.c.stiffness": [120.0, 130.0, 250.0]}, "header")
    assert text.count("\n") == text.count("\r\n") > 0
    assert "stiffness: [120, 130, 250]\r\n" in text and text.startswith("# header\r\n")
