"""The input forms of orientations and inertias: each is the same system as today's form,
checked against SciPy's rotations and against the real powertrains that were converted by
hand from their sources' Euler angles and tensors; and every bad form names its field."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest
import yaml
from conftest import OEM, ROOT, run_cli
from scipy.spatial.transform import Rotation

from mountopt.analysis.modal import analyse
from mountopt.errors import InputError
from mountopt.io.yaml import read_yaml
from mountopt.model import build_system
from mountopt.rotations import AXIS_NAMES, SEQUENCES, euler_angles, rotation_matrix
from mountopt.schema import load_problem, problem_from_document

PROBLEMS = ROOT / "problems"

# NVHteam's raw values (InputParameters.m @ 513c504), as the source stores them: the
# orientation o = [about X, about Y, about Z] in deg with A = Rz(o3) Ry(o2) Rx(o1), and the
# inertia tensor itself. nvhteam_123kg.yaml holds them converted by hand.
NVHTEAM_123KG_EULER = ([0, 0, 90], [0, 0, 0], [0, -10, 0])
NVHTEAM_123KG_TENSOR = [[5.163, 0.301, -0.3680], [0.301, 3.458, 0.222], [-0.3680, 0.222, 4.431]]
NVHTEAM_140KG_TENSOR = [
    [8.4930, -1.1870, -0.3680],
    [-1.1870, 3.5050, 1.4760],
    [-0.3680, 1.4760, 7.1470],
]


def _document(path):
    return read_yaml(path.read_text(), str(path)).values


def _frequencies(values, variant=None) -> np.ndarray:
    return analyse(build_system(problem_from_document(values), variant)).frequencies_hz


@pytest.mark.parametrize("sequence", SEQUENCES)
def test_euler_angles_compose_as_scipy_does(sequence):
    """A = R_s1 R_s2 R_s3 (the sequence's factors, left to right) is SciPy's intrinsic
    rotation of the same sequence; the angles are given about x, y, z whatever the order."""
    rng = np.random.default_rng(SEQUENCES.index(sequence))
    for angles in rng.uniform(-np.pi, np.pi, (5, 3)):
        in_order = [angles[AXIS_NAMES.index(axis)] for axis in sequence]
        expected = Rotation.from_euler(sequence.upper(), in_order).as_matrix()
        np.testing.assert_allclose(rotation_matrix(angles, sequence).T, expected, atol=1e-14)
        back = rotation_matrix(euler_angles(rotation_matrix(angles, sequence), sequence), sequence)
        np.testing.assert_allclose(back, rotation_matrix(angles, sequence), atol=1e-13)


def test_the_default_sequence_is_rz_ry_rx_with_columns_the_local_axes():
    a, b, c = np.radians([20.0, -35.0, 70.0])
    rx = np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])
    ry = np.array([[np.cos(b), 0, np.sin(b)], [0, 1, 0], [-np.sin(b), 0, np.cos(b)]])
    rz = np.array([[np.cos(c), -np.sin(c), 0], [np.sin(c), np.cos(c), 0], [0, 0, 1]])
    np.testing.assert_allclose(rotation_matrix([a, b, c]), (rz @ ry @ rx).T, atol=1e-15)


def test_nvhteam_123kg_as_its_source_stores_it_gives_the_hand_conversion():
    """Euler angles and the tensor, entered as NVHteam stores them, against the file that was
    converted by hand to direction angles and products of inertia."""
    hand = _document(PROBLEMS / "nvhteam_123kg.yaml")
    native = copy.deepcopy(hand)
    native["bodies"]["engine"]["inertia"] = {"tensor": NVHTEAM_123KG_TENSOR}
    for mount, angles in zip(native["mounts"], NVHTEAM_123KG_EULER, strict=True):
        mount["orientation"] = {"euler_deg": angles, "sequence": "zyx"}
    np.testing.assert_allclose(_frequencies(native), _frequencies(hand), rtol=1e-13)
    as_matrix = copy.deepcopy(native)
    for mount in as_matrix["mounts"]:
        angles = np.radians(mount["orientation"]["euler_deg"])
        mount["orientation"] = {"matrix": rotation_matrix(angles).tolist()}
    np.testing.assert_allclose(_frequencies(as_matrix), _frequencies(hand), rtol=1e-13)
    file = load_problem(PROBLEMS / "nvhteam_123kg_native.yaml")
    np.testing.assert_allclose(
        analyse(build_system(file)).frequencies_hz, _frequencies(hand), rtol=1e-13
    )


def test_reading_a_rotation_the_other_way_would_show():
    """The check above can fail: the transposed rotation (rows read as columns) moves modes."""
    hand = _document(PROBLEMS / "nvhteam_123kg.yaml")
    transposed = copy.deepcopy(hand)
    for mount, angles in zip(transposed["mounts"], NVHTEAM_123KG_EULER, strict=True):
        mount["orientation"] = {"matrix": rotation_matrix(np.radians(angles)).T.tolist()}
    assert np.abs(_frequencies(transposed) / _frequencies(hand) - 1).max() > 0.01


@pytest.mark.parametrize("variant", ["6dof", "13dof"])
def test_nvhteam_140kg_with_its_tensor_gives_the_hand_conversion(variant):
    hand = _document(PROBLEMS / "nvhteam_140kg_vehicle.yaml")
    native = copy.deepcopy(hand)
    native["bodies"]["engine"]["inertia"] = {"tensor": NVHTEAM_140KG_TENSOR}
    for mount in native["mounts"][:3]:
        mount["orientation"] = {"euler_deg": [0, 0, 0]}
    np.testing.assert_allclose(
        _frequencies(native, variant), _frequencies(hand, variant), rtol=1e-13
    )


def test_entering_the_tensor_as_products_moves_the_modes():
    """Why the forms matter: the 140 kg engine's tensor off-diagonals taken as products."""
    hand = _document(PROBLEMS / "nvhteam_140kg_vehicle.yaml")
    wrong = copy.deepcopy(hand)
    tensor = np.array(NVHTEAM_140KG_TENSOR)
    inertia = wrong["bodies"]["engine"]["inertia"]
    inertia.update(xy=tensor[0, 1], xz=tensor[0, 2], yz=tensor[1, 2])
    change = _frequencies(wrong, "6dof") / _frequencies(hand, "6dof") - 1
    assert np.abs(change).max() > 0.1


def _tensor_pair():
    """A real body's tensor whose off-diagonals, sign-flipped, break the triangle inequality."""
    rng = np.random.default_rng(0)
    for _ in range(100):
        rotation = Rotation.random(random_state=rng).as_matrix()
        tensor = rotation @ np.diag([0.6, 1.5, 2.0]) @ rotation.T
        flipped = 2 * np.diag(np.diag(tensor)) - tensor
        principal = np.linalg.eigvalsh(flipped)
        if principal[0] > 0 and principal[0] + principal[1] < principal[2]:
            return tensor
    raise AssertionError("no such tensor among 100 random rotations")


def _products_of(tensor, sign: float) -> dict:
    moments = {k: float(tensor[i, i]) for i, k in enumerate(("xx", "yy", "zz"))}
    pairs = {"xy": (0, 1), "xz": (0, 2), "yz": (1, 2)}
    return moments | {k: float(sign * tensor[i, j]) for k, (i, j) in pairs.items()}


def _with_engine_inertia(inertia: dict) -> dict:
    document = _document(OEM)
    document["bodies"]["engine"]["inertia"] = inertia
    return document


def test_off_diagonals_entered_as_products_are_warned_about():
    tensor = _tensor_pair()
    right = problem_from_document(_with_engine_inertia(_products_of(tensor, -1.0)))
    assert not [w for w in right.warnings if "engine" in w]
    wrong = problem_from_document(_with_engine_inertia(_products_of(tensor, 1.0)))
    (warning,) = [w for w in wrong.warnings if "engine" in w]
    assert "triangle inequality" in warning and "off-diagonals entered as products" in warning
    as_tensor = problem_from_document(_with_engine_inertia({"tensor": tensor.tolist()}))
    assert not [w for w in as_tensor.warnings if "engine" in w]
    flipped_tensor = 2 * np.diag(np.diag(tensor)) - tensor
    mistaken = problem_from_document(_with_engine_inertia({"tensor": flipped_tensor.tolist()}))
    (warning,) = [w for w in mistaken.warnings if "engine" in w]
    assert "products of inertia entered as the tensor's off-diagonals" in warning


def _write(tmp_path, change) -> str:
    document = _document(OEM)
    change(document)
    path = tmp_path / "problem.yaml"
    path.write_text(yaml.safe_dump(document, sort_keys=False))
    return path


def _orientation(value):
    def change(document):
        document["mounts"][0]["orientation"] = value

    return change


def _mount(key, value):
    def change(document):
        document["mounts"][0][key] = value

    return change


def _rod(ends, stiffness):
    def change(document):
        rod = {"ends": ends, "stiffness": stiffness}
        document["mounts"].append({"name": "tr", "connects": ["engine", "body"], "rod": rod})

    return change


BAD_FORMS = {
    "matrix not orthonormal": (
        _orientation({"matrix": [[1, 0.2, 0], [0, 1, 0], [0, 0, 1]]}),
        "mounts[0].orientation.matrix: its rows are not orthonormal",
    ),
    "matrix left-handed": (
        _orientation({"matrix": [[0, 1, 0], [1, 0, 0], [0, 0, 1]]}),
        "mounts[0].orientation.matrix: its rows form a left-handed frame (det T = -1)",
    ),
    "matrix shape": (
        _orientation({"matrix": [[1, 0, 0], [0, 1, 0]]}),
        "mounts[0].orientation.matrix: expected 3 rows of 3 numbers",
    ),
    "unknown sequence": (
        _orientation({"euler_deg": [0, 10, 0], "sequence": "zxz"}),
        "mounts[0].orientation.sequence: unknown sequence 'zxz'",
    ),
    "two forms": (
        _orientation({"euler_deg": [0, 10, 0], "matrix": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]}),
        "mounts[0].orientation: give one form",
    ),
    "old euler key": (
        _orientation({"euler_zyx": [90, 0, 0]}),
        "mounts[0].orientation: unknown key 'euler_zyx' (did you mean 'euler_deg'?)",
    ),
    "negative rotational stiffness": (
        _mount("rotational_stiffness", [100, -5, 0]),
        "mounts[0].rotational_stiffness: expected each to be a rotational stiffness from 0",
    ),
    "zero attachment": (
        _mount("attachment_stiffness", [100, 0, 100]),
        "mounts[0].attachment_stiffness: each axis needs a stiffness > 0",
    ),
    "coincident rod ends": (
        _rod([[1200, 0, 100], [1200, 0, 100]], [500, 500]),
        "mounts[7].rod.ends: the ends are 0 mm apart, less than the 1 mm a rod needs",
    ),
    "zero rod stiffness": (
        _rod([[1200, 0, 100], [1200, 300, 100]], [500, 0]),
        "mounts[7].rod.stiffness: each end's bushing needs a stiffness > 0",
    ),
    "tensor and products": (
        lambda d: d["bodies"]["engine"]["inertia"].update(tensor=NVHTEAM_123KG_TENSOR),
        "bodies.engine.inertia: give either xx, yy, zz (with products xy, xz, yz) or tensor",
    ),
    "off-diagonals as products, not positive definite": (
        lambda d: d["bodies"]["engine"].update(
            inertia={"xx": 1, "yy": 1, "zz": 1, "xy": 0.9, "xz": 0.9, "yz": 0.9}
        ),
        "bodies.engine.inertia: the tensor is not positive definite, with the signs of the "
        "off-diagonals flipped it is",
    ),
    "asymmetric tensor": (
        lambda d: d["bodies"]["engine"].update(
            inertia={"tensor": [[5, 1, 0], [0, 5, 0], [0, 0, 5]]}
        ),
        "bodies.engine.inertia.tensor: the tensor is not symmetric",
    ),
}


@pytest.mark.parametrize("name", sorted(BAD_FORMS))
def test_bad_forms_name_the_field_and_line(tmp_path, name):
    change, expected = BAD_FORMS[name]
    path = _write(tmp_path, change)
    document = read_yaml(path.read_text(), str(path))
    with pytest.raises(InputError) as error:
        problem_from_document(document.values, str(path), document)
    assert any(expected in m and "(line " in m for m in error.value.messages), error.value


def test_a_bad_form_exits_2_without_a_traceback(tmp_path):
    change, expected = BAD_FORMS["coincident rod ends"]
    result = run_cli("check", _write(tmp_path, change))
    assert result.returncode == 2 and expected in result.stderr
    assert "Traceback" not in result.stderr and result.stdout == ""


def test_check_verbose_prints_the_resolved_tensor_and_rotation():
    result = run_cli("check", PROBLEMS / "nvhteam_123kg_native.yaml", "--verbose")
    assert result.returncode == 0, result.stderr
    assert "x: [5.163, 0.301, -0.368]" in result.stdout  # the tensor, as stored
    assert "Euler angles [0, -10, 0] deg" in result.stdout
    assert "u: [0.984808, 0, 0.173648]" in result.stdout  # m3's u axis: (cos 10, 0, sin 10)
    document = json.loads(run_cli("check", PROBLEMS / "nvhteam_123kg.yaml", "--json").stdout)
    rotation = np.array(document["resolved"]["rotations"]["m3"])
    np.testing.assert_allclose(rotation, rotation_matrix(np.radians([0, -10, 0])), atol=1e-12)


def test_a_nearly_singular_tensors_small_moment_is_not_printed_as_0():
    """[[6, 5.99999, 0], [5.99999, 6, 0], [0, 0, 5]] has the moments 1e-5, 5 and 12: the
    warning names the 1e-5 that breaks the triangle inequality, not a 0.0."""
    tensor = [[6, 5.99999, 0], [5.99999, 6, 0], [0, 0, 5]]
    problem = problem_from_document(_with_engine_inertia({"tensor": tensor}))
    (warning,) = [w for w in problem.warnings if "engine" in w]
    assert "[1e-05, 5.0, 12.0]" in warning
