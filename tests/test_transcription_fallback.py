"""Which transcription a problem gets: the default reduced one where it takes the problem, else
the full one with a note that names the field and why; an explicit `--transcription reduced`
that it cannot take is bad input (exit 2, nothing written)."""

from __future__ import annotations

import json

import pytest
import yaml
from builders import edited_oem, setting
from conftest import ROOT, run_cli

from mountopt.errors import InputError
from mountopt.optimize import prepare, solve
from mountopt.schema import load_problem, problem_from_document


def _variable(entry: dict):
    def change(document):
        document["optimization"]["variables"].append(entry)

    return change


def _oem(change):
    return problem_from_document(yaml.safe_load(edited_oem(change)), "oem (edited)")


OEM_CASES = {  # what the reduced transcription does not take: the field its note names
    "optimization.constraints.static_limits": setting(
        ("optimization", "constraints", "static_limits"), True
    ),
    "optimization.constraints.tra_angle_deg": setting(
        ("optimization", "constraints", "tra_angle_deg"), 15
    ),
    "optimization.frame": setting(("optimization", "frame"), "tra"),
    "optimization.robust": setting(("optimization", "robust"), {"method": "worst_case"}),
    "optimization.variables: mounts.left.orientation.euler_deg.z": _variable(
        {"path": "mounts.left.orientation.euler_deg.z", "lower": -10, "upper": 10}
    ),
    "optimization.variables: mounts.left.rotational_stiffness.u": _variable(
        {"path": "mounts.left.rotational_stiffness.u", "lower": 0, "upper": 100}
    ),
}
FILE_CASES = {
    "nvhteam_140kg_hydromount.yaml": (  # a table mount, and the transmitted force
        "mounts[0] (m1): its stiffness depends on frequency",
        "optimization.objective.transmitted_force: brings NLP variables of its own",
    ),
    "vehicle13.yaml": ("optimization.constraints.clear_of: tracks other bodies' modes",),
}


def _cases():
    for field, change in OEM_CASES.items():
        yield pytest.param(lambda change=change: _oem(change), (field,), id=field)
    for name, fields in FILE_CASES.items():
        path = ROOT / "problems" / name
        yield pytest.param(lambda path=path: load_problem(path), fields, id=name)


@pytest.mark.parametrize(("problem", "fields"), list(_cases()))
def test_the_default_falls_back_to_full_and_says_why(problem, fields):
    problem = problem()
    prepared = prepare(problem)
    assert prepared.settings.solver.transcription == "full"
    assert prepared.settings.solver.name == (problem.optimization.solver.name or "ipopt")
    for field in fields:
        assert field in prepared.fallback
    with pytest.raises(InputError) as raised:
        prepare(problem, transcription="reduced")
    for field in fields:
        assert any(
            m.startswith("transcription: the reduced transcription cannot take ") and field in m
            for m in raised.value.messages
        ), raised.value.messages


def test_a_problem_the_reduced_transcription_takes_gets_it_without_a_note(oem):
    prepared = prepare(oem)
    assert prepared.settings.solver.transcription == "reduced" and prepared.fallback == ""


def test_a_criterion_on_the_design_alone_stays_reduced_and_agrees_with_full():
    """The TRA residual weighs K(x) itself (no variables of its own): the reduced transcription
    takes it, and reaches the full one's optimum."""
    problem = _oem(setting(("optimization", "objective", "tra"), {"weight": 1.0}))
    reduced = solve(prepare(problem))
    full = solve(prepare(problem, "ipopt", transcription="full"))
    assert reduced.transcription == "reduced" and reduced.fallback == ""
    assert reduced.status == full.status == "optimal"
    assert reduced.objective == pytest.approx(full.objective, abs=1e-6)


@pytest.fixture(scope="module")
def framed(tmp_path_factory):
    """oem.yaml with its rates in the TRA frame, which the reduced transcription does not take."""
    path = tmp_path_factory.mktemp("framed") / "framed.yaml"
    path.write_text(edited_oem(OEM_CASES["optimization.frame"]))
    return path


def test_the_cli_notes_the_fallback_in_its_output_and_files(framed, tmp_path):
    out = tmp_path / "out"
    done = run_cli("solve", str(framed), "--local", "--out", str(out))
    assert done.returncode == 0, done.stderr
    note = "transcription: full, as the default reduced one cannot take optimization.frame: tra"
    assert note in done.stdout
    assert "solver: ipopt (full transcription)" in done.stdout
    document = json.loads((out / "solution.json").read_text())
    assert document["transcription"] == "full"
    assert document["transcription_fallback"].startswith("optimization.frame: tra")
    assert note in (out / "report.md").read_text()


def test_an_explicit_reduced_transcription_it_cannot_take_exits_2_and_writes_nothing(
    framed, tmp_path
):
    out = tmp_path / "out"
    done = run_cli("solve", str(framed), "--local", "--transcription", "reduced", "--out", str(out))
    assert done.returncode == 2
    error = "error: --transcription: the reduced transcription cannot take optimization.frame: tra"
    assert error in done.stderr, done.stderr
    assert "Traceback" not in done.stderr and not out.exists()
