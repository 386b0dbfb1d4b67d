"""The study commands through the real console script: files, JSON and bad arguments."""

from __future__ import annotations

import json

import pytest
from conftest import OEM, run_cli

STUDIES = {
    "sweep": (
        ["sweep", OEM, "--factors", "0.5,1,2", "--mounts", "left,rear"],
        ["sweep.csv", "sweep_u.png", "sweep_v.png", "sweep_w.png"],
    ),
    "local": (
        ["sensitivity", OEM, "--positions"],
        [
            "sensitivity_local.csv",
            "sensitivity_local_frequency.png",
            "sensitivity_local_decoupling.png",
        ],
    ),
    "sobol": (
        ["sensitivity", OEM, "--method", "sobol", "--samples", "64"],
        ["sensitivity_sobol.csv", "sensitivity_sobol_frequency.png"],
    ),
    "frf": (
        [
            "frf",
            OEM,
            "--excitation",
            "idle",
            "--variants",
            "6dof,12dof",
            "--points",
            "60",
            "--loss-factor",
            "0.1",
        ],
        ["frf.csv", "frf_engine.png", "frf_body.png", "frf_forces.png"],
    ),
    "compare": (["compare", OEM], ["compare.md", "compare.csv", "mode_shapes.png"]),
}


@pytest.mark.parametrize("name", sorted(STUDIES))
def test_each_study_writes_its_files_and_one_json_document(tmp_path, name):
    arguments, files = STUDIES[name]
    result = run_cli(*arguments, "--out", tmp_path, "--json")
    assert result.returncode == 0, result.stderr
    json.loads(result.stdout)  # exactly one document
    for file in files:
        assert (tmp_path / file).stat().st_size > 0, file
    assert not list(tmp_path.glob(".*.tmp"))  # atomic writes leave nothing behind


def test_an_undamped_frf_says_so(tmp_path):
    result = run_cli("frf", OEM, "--excitation", "idle", "--points", "20", "--out", tmp_path)
    assert result.returncode == 0
    assert "undamped" in result.stderr


BAD_ARGUMENTS = {
    "unknown mount": (["sweep", OEM, "--mounts", "left,lft"], "--mounts: unknown mount 'lft'"),
    "unknown direction": (
        ["sweep", OEM, "--directions", "u,q"],
        "--directions: unknown direction 'q'",
    ),
    "factor zero": (["sweep", OEM, "--factors", "1,0"], "--factors: every factor must be"),
    "factor text": (["sweep", OEM, "--factors", "1,big"], "--factors: expected numbers"),
    "empty range": (
        ["frf", OEM, "--excitation", "idle", "--range", "50:1"],
        "--range: needs 0 < LOW < HIGH",
    ),
    "bad range": (
        ["frf", OEM, "--excitation", "idle", "--range", "1-50"],
        "--range: expected LOW:HIGH",
    ),
    "unknown excitation": (
        ["frf", OEM, "--excitation", "road"],
        "--excitation: unknown excitation 'road'",
    ),
    "unknown variant": (
        ["frf", OEM, "--excitation", "idle", "--variants", "6dof,7dof"],
        "unknown variant '7dof'",
    ),
    "samples": (
        ["sensitivity", OEM, "--method", "sobol", "--samples", "100"],
        "--samples: must be a power of 2",
    ),
}


@pytest.mark.parametrize("name", sorted(BAD_ARGUMENTS))
def test_bad_arguments_exit_2_with_a_clear_message(tmp_path, name):
    arguments, expected = BAD_ARGUMENTS[name]
    result = run_cli(*arguments, "--out", tmp_path / "out", "--json")
    assert result.returncode == 2, result.stderr
    assert expected in result.stderr and "Traceback" not in result.stderr
    assert result.stdout == "" and not (tmp_path / "out").exists()


def test_local_sensitivity_with_positions_prints_their_derivatives_per_mm(tmp_path):
    """--positions adds the positions' derivatives: the text's largest one per mode is the
    CSV's (elasticities of a position would depend on the origin, so per mm)."""
    import csv

    result = run_cli("sensitivity", OEM, "--positions", "--out", tmp_path)
    assert result.returncode == 0, result.stderr
    assert "the largest derivatives by the mount positions, per mm" in result.stdout
    rows = list(csv.DictReader((tmp_path / "sensitivity_local.csv").open()))
    positions = [
        r for r in rows if r["response"] == "frequency_y" and ".position." in r["parameter"]
    ]
    top = max(positions, key=lambda r: abs(float(r["derivative_per_file_unit"])))
    name = top["parameter"].removeprefix("mounts.")
    assert f"{name} {float(top['derivative_per_file_unit']):+.3g}" in result.stdout
