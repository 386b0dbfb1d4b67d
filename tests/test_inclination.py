"""Mount inclination as a design variable: exact derivatives, an orthonormal rotation, a
better optimum than the fixed angles' (verified by re-analysis of the written file), and the
angles written back in the file's own orientation form."""

from __future__ import annotations

import copy

import casadi as ca
import numpy as np
import pytest
import yaml
from conftest import OEM
from derivatives import assert_derivatives_match, design_point

from mountopt import optimize
from mountopt.analysis.modal import analyse, body_modes
from mountopt.io.yaml import read_yaml
from mountopt.model import build_system
from mountopt.rotations import rotation_matrix
from mountopt.schema import load_problem, problem_from_document, write_design_values
from mountopt.solvers import Status

ANGLES = [
    {"path": "mounts.left.orientation.euler_deg", "lower": [-15] * 3, "upper": [15] * 3},
    {"path": "mounts.rear.orientation.euler_deg.y", "lower": -15, "upper": 15},
]


def _document(left_orientation="angles") -> dict:
    """oem.yaml with the left mount's (axis-aligned) orientation in one of the forms."""
    document = read_yaml(OEM.read_text(), str(OEM)).values
    left = document["mounts"][0]
    form = {
        "angles": left["orientation"],
        "matrix": {"matrix": np.eye(3).tolist()},
        "euler": {"euler_deg": [0, 0, 0], "sequence": "zyx"},
    }.get(left_orientation)
    if form is None:
        del left["orientation"]
    else:
        left["orientation"] = form
    return document


def _with_angles(document: dict) -> dict:
    document = copy.deepcopy(document)
    document["optimization"]["variables"] += copy.deepcopy(ANGLES)
    return document


@pytest.fixture(scope="module")
def free():
    return optimize.prepare(problem_from_document(_with_angles(_document())))


@pytest.fixture(scope="module")
def solutions(oem, free):
    fixed = optimize.solve(optimize.prepare(oem))
    start = free.space.normalized(np.r_[fixed.design_values, np.zeros(4)])
    prepared = optimize.prepare(free.problem, design=start)
    return fixed, optimize.solve(prepared, design=start)


@pytest.mark.parametrize("seed", [None, 5])
def test_derivatives_by_the_angles_match_finite_differences(free, seed):
    size = free.space.size
    angles = range(size - 4, size)
    gradient = assert_derivatives_match(free, design_point(free, seed), angles)
    assert np.abs(gradient[-4:]).max() > 1e-3  # the angles do move F1


def test_the_designed_rotation_is_orthonormal_and_starts_at_the_nominal_axes(free):
    space, nominal = free.space, free.system.parameters.nominal
    x = ca.SX.sym("x", space.size)
    rotation_of = ca.Function("rotation", [x], [space.parameters(x, nominal)])
    left = space.layout.rotations[0].indices
    for design in np.random.default_rng(1).uniform(0.0, 1.0, (5, space.size)):
        rotation = np.array(rotation_of(design)).ravel()[list(left)].reshape(3, 3)
        np.testing.assert_allclose(rotation @ rotation.T, np.eye(3), atol=1e-14)
        assert np.linalg.det(rotation) == pytest.approx(1.0)
    at_start = np.array(rotation_of(space.normalized(space.initial))).ravel()
    np.testing.assert_allclose(at_start, nominal, atol=1e-15)


def test_undesigned_axis_aligned_mounts_stay_exact_zeros_in_the_nlp(oem, free):
    """The right mount is not designed: of its rotation entries only the three ones are NLP
    parameters (its zeros fold away), and the rear mount's fixed angles (exactly 0) fold too."""
    fixed_names = [free.system.parameters.names[i] for i in free.transcription.structure.fixed]
    right = [n.removeprefix("mounts.right.rotation.") for n in fixed_names if ".right.rot" in n]
    assert right == ["u.x", "v.y", "w.z"]
    assert free.space.fixed_angles.size == 0
    assert optimize.prepare(oem).transcription.nlp.size == (96, 83)  # oem's NLP as before


def _f1(problem) -> float:
    result = analyse(build_system(problem, problem.optimization.variant))
    tracked = body_modes(result, problem.powertrain)
    return len(tracked) - sum(t.decoupling for t in tracked)


def test_freeing_the_inclination_improves_on_the_fixed_angle_optimum(solutions):
    fixed, free = solutions
    assert fixed.status is Status.OPTIMAL and free.status is Status.OPTIMAL, free.message
    assert free.optimal.decoupling < fixed.optimal.decoupling - 0.01
    angles = free.design["mounts.left.orientation.euler_deg"]
    assert max(abs(a) for a in angles) > 0.5  # the angles moved (deg)
    # Re-analysis of the written file alone, with no NLP variable: the same F1.
    text = write_design_values(OEM.read_text(), free.design, "free angles")
    written = problem_from_document(read_yaml(text, "optimized").values)
    assert _f1(written) == pytest.approx(free.optimal.decoupling, abs=1e-6)


@pytest.mark.parametrize("form", ["angles", "matrix", "euler", "none"])
def test_the_angles_are_written_in_the_files_own_form(solutions, form):
    _, free = solutions
    text = yaml.safe_dump(_document(form), sort_keys=False)
    written = write_design_values(text, free.design, "free angles")
    left = yaml.safe_load(written)["mounts"][0]["orientation"]
    expected_keys = {
        "angles": {"u", "v", "w"},
        "matrix": {"matrix"},
        "euler": {"euler_deg", "sequence"},
        "none": {"euler_deg"},
    }[form]
    assert set(left) == expected_keys
    angles = np.radians(free.design["mounts.left.orientation.euler_deg"])
    problem = problem_from_document(read_yaml(written, "optimized").values)
    np.testing.assert_allclose(
        np.array(problem.mount("left").rotation), rotation_matrix(angles), atol=1e-11
    )
    rear = np.radians([0.0, free.design["mounts.rear.orientation.euler_deg.y"], 0.0])
    np.testing.assert_allclose(
        np.array(problem.mount("rear").rotation), rotation_matrix(rear), atol=1e-11
    )


def test_solve_writes_an_optimized_file_that_loads_and_reproduces_f1(tmp_path, solutions):
    from mountopt.output.optimization import write_solution

    _, free = solutions
    source = tmp_path / "free.yaml"
    source.write_text(yaml.safe_dump(_with_angles(_document("euler")), sort_keys=False))
    problem = load_problem(source)
    write_solution(free, problem, tmp_path / "out")
    optimized = load_problem(tmp_path / "out" / "optimized.yaml")
    assert _f1(optimized) == pytest.approx(free.optimal.decoupling, abs=1e-6)
    left = yaml.safe_load((tmp_path / "out" / "optimized.yaml").read_text())["mounts"][0]
    assert left["orientation"]["euler_deg"] == pytest.approx(
        free.design["mounts.left.orientation.euler_deg"]
    )


def test_an_inclination_of_a_rod_or_an_unknown_angle_is_an_error():
    from mountopt.errors import InputError

    for path, message in (
        ("mounts.left.orientation.euler_deg.w", "has no component 'w'"),
        ("mounts.left.attachment_stiffness", "has no attachment_stiffness to design"),
    ):
        document = _document()
        document["optimization"]["variables"].append({"path": path, "lower": 0, "upper": 1})
        with pytest.raises(InputError, match=message):
            problem_from_document(document)
