"""Linear statics, the torque roll axis and the frames against closed forms, invariances and
the formulas of other open tools (nvh-calculation, NVHteam) on their own data."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from builders import random_rotation, tensor_to_inertia
from conftest import ROOT
from scipy.spatial.transform import Rotation

from mountopt.analysis.frames import Frame, dof_transform, rotation
from mountopt.analysis.modal import analyse
from mountopt.analysis.static import analyse_static, load_vector
from mountopt.analysis.tra import (
    analyse_tra,
    elastic_axis,
    misalignment_deg,
    torque_roll_axis,
    tra_residual,
)
from mountopt.model import build_system
from mountopt.problem import (
    DIRECTIONS,
    Body,
    Limits,
    LoadCase,
    Mount,
    PointLoad,
    Problem,
    Variant,
)
from mountopt.schema import load_problem
from mountopt.units import STANDARD_GRAVITY

PROBLEMS = ROOT / "problems"


def _point_mass_on_three_springs(stiffness, rotation_rows, static=None, ratio=1.0) -> Problem:
    """A body held in translation only, by one mount at its CG with local axes `rotation_rows`."""
    body = Body("mass", 25.0, (0.1, -0.2, 0.3), (1.0, 1.0, 1.0, 0.0, 0.0, 0.0))
    mount = Mount(
        "spring",
        ("mass", "ground"),
        body.cg,
        stiffness,
        tuple(map(tuple, rotation_rows)),
        static_stiffness=static,
    )
    return Problem(
        "point mass",
        (body,),
        (mount,),
        (Variant("xyz", {"mass": ("x", "y", "z")}),),
        "mass",
        stiffness_ratio=ratio,
        load_cases=(LoadCase("gravity", (0.0, 0.0, -STANDARD_GRAVITY)),),
    )


@pytest.mark.parametrize("seed", range(3))
def test_one_mass_on_three_orthogonal_springs_sags_m_g_over_k(seed):
    rng = np.random.default_rng(seed)
    axes = random_rotation(rng)
    stiffness = tuple(rng.uniform(1e4, 1e5, 3))
    gravity = np.array([0.0, 0.0, -STANDARD_GRAVITY])
    weight_local = 25.0 * axes @ gravity  # the weight along each spring
    for static, ratio, expected_k in (
        (None, 1.0, np.array(stiffness)),
        (None, 1.3, np.array(stiffness) / 1.3),
        (tuple(0.5 * np.array(stiffness)), 1.3, 0.5 * np.array(stiffness)),
    ):
        problem = _point_mass_on_three_springs(stiffness, axes, static, ratio)
        (case,) = analyse_static(build_system(problem)).cases
        (element,) = case.elements
        np.testing.assert_allclose(element.deflection, weight_local / expected_k, rtol=1e-12)
        np.testing.assert_allclose(element.force, weight_local, rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(
            case.bodies[0].translation, axes.T @ (weight_local / expected_k), rtol=1e-12
        )


def _symmetric_four_mounts(crank=(0.0, 1.0, 0.0), k=(1.2e5, 0.8e5, 2.0e5), half=(0.3, 0.2)):
    """A body with a diagonal inertia tensor on four equal mounts at (+-a, +-b, 0) from its CG."""
    a, b = half
    cg = np.array([1.0, 0.5, 0.2])
    body = Body("engine", 150.0, tuple(cg), (9.0, 5.0, 11.0, 0.0, 0.0, 0.0))
    mounts = tuple(
        Mount(f"m{i}", ("engine", "ground"), tuple(cg + np.array([sx * a, sy * b, 0.0])), k)
        for i, (sx, sy) in enumerate([(1, 1), (1, -1), (-1, 1), (-1, -1)])
    )
    return Problem(
        "symmetric",
        (body,),
        mounts,
        (Variant("6dof", {"engine": DIRECTIONS}),),
        "engine",
        crank_axis=crank,
    )


@pytest.mark.parametrize("crank", [(0.0, 1.0, 0.0), (1.0, 0.0, 0.0)])
def test_a_symmetric_layout_with_diagonal_inertia_has_the_crank_axis_as_tra_and_etra(crank):
    result = analyse_tra(build_system(_symmetric_four_mounts(crank)))
    np.testing.assert_allclose(result.tra, crank, atol=1e-15)
    np.testing.assert_allclose(result.etra.direction, crank, atol=1e-12)
    assert result.angle_deg < 1e-6 and result.offset_m < 1e-12
    assert result.residual < 1e-12 and result.tra_purity == pytest.approx(1.0, abs=1e-12)


def test_a_pure_torque_on_a_symmetric_layout_turns_it_without_translation():
    a, kw, torque = 0.3, 2.0e5, 250.0
    problem = _symmetric_four_mounts(k=(1.2e5, 0.8e5, kw), half=(a, 0.2))
    cg = problem.bodies[0].cg
    case = LoadCase("torque", loads=(PointLoad("engine", (0, 0, 0), (0, torque, 0), cg),))
    (result,) = analyse_static(build_system(problem), cases=[case]).cases
    (body,) = result.bodies
    assert np.abs(body.translation).max() < 1e-15
    # Rotation about Y at z = 0 compresses each mount along w by a * theta: k_theta = 4 kw a^2.
    np.testing.assert_allclose(body.rotation, [0.0, torque / (4 * kw * a**2), 0.0], atol=1e-15)


def test_a_force_off_the_cg_adds_its_moment_and_gravity_acts_on_free_bodies_only(oem):
    system = build_system(oem, "6dof")
    engine = oem.body("engine")
    at = np.array(engine.cg) + np.array([0.1, -0.2, 0.05])
    force = np.array([10.0, 20.0, -30.0])
    case = LoadCase(
        "both", (1.0, 0.0, 0.0), (PointLoad("engine", tuple(force), (1, 2, 3), tuple(at)),)
    )
    expected = np.r_[
        force + engine.mass * np.array([1.0, 0, 0]),
        np.array([1, 2, 3]) + np.cross(at - engine.cg, force),
    ]
    np.testing.assert_allclose(load_vector(system, case), expected, rtol=1e-14)


def test_engine_mount_deflections_do_not_depend_on_whether_the_body_is_free(oem):
    """The body moves rigidly under the engine mounts: their relative deflections are those
    of the engine on a rigid base (linear statics), although the body's own weight moves it."""
    cases = tuple(c for c in oem.load_cases)
    rigid = analyse_static(build_system(oem, "6dof"), cases=cases)
    elastic = analyse_static(build_system(oem, "12dof"), cases=cases)
    for one, other in zip(rigid.cases, elastic.cases, strict=True):
        for name in ("left", "right", "rear"):
            first = next(e for e in one.elements if e.name == name)
            second = next(e for e in other.elements if e.name == name)
            np.testing.assert_allclose(second.deflection, first.deflection, rtol=1e-9, atol=1e-12)


def test_limits_are_checked_on_the_largest_absolute_value_per_axis(oem):
    system = build_system(oem, "6dof")
    (curb,) = analyse_static(system, cases=oem.load_cases[:1]).cases
    left = next(e for e in curb.elements if e.name == "left")
    worst = np.abs(left.deflection).max()  # w, about 5.3 mm, downward
    for scale, within in ((1.01, True), (0.99, False)):
        limits = Limits(deflection=((scale * worst,) * 3,) + (None,) * 6, force=())
        (case,) = analyse_static(
            build_system(replace(oem, limits=limits), "6dof"), cases=oem.load_cases[:1]
        ).cases
        assert next(e for e in case.elements if e.name == "left").within_limits is within
        assert next(e for e in case.elements if e.name == "right").within_limits is None


def test_nvhteam_gravity_sag_is_their_formula_with_k_over_1_5():
    """nlcn.m: stc = |(K_e / 1.5)^-1 [0; 0; m 9.81; 0; 0; 0]|, K_e their dynamic stiffness."""
    problem = load_problem(PROBLEMS / "nvhteam_123kg.yaml")
    system = build_system(problem)
    (case,) = analyse_static(system).cases
    mass = problem.body("engine").mass
    theirs = np.linalg.solve(system.matrices().stiffness / 1.5, [0, 0, mass * 9.81, 0, 0, 0])
    ours = np.r_[case.bodies[0].translation, case.bodies[0].rotation]
    np.testing.assert_allclose(np.abs(ours), np.abs(theirs) * STANDARD_GRAVITY / 9.81, rtol=1e-10)


# nvh-calculation's baseline as its defaults.js stores it (mm, N/mm static, kg m^2 tensor).
NVHCALC_CG = np.array([2349.47, -40.89, 138.59])
NVHCALC_TENSOR = np.array([[3.932, 1.371, -0.848], [1.371, 1.924, 0.149], [-0.848, 0.149, 5.237]])
NVHCALC_MOUNTS = [
    ([2362.4, 395.0, 279.0], [77, 26, 96]),
    ([2337.8, -481.0, 280.0], [96, 26, 77]),
    ([2000.0, -50.0, -100.0], [100, 100, 100]),
]


def _nvhcalc_etra() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """engine_calc.py's TRA, eTRA and eTRA point, restated: K = sum B' diag(k) B (mm, N/mm),
    B = [I | -[r]x], q = K^-1 [0, 0, 0, 0, T, 0], eTRA = theta / |theta|, and the point
    CG + theta x u / |theta|^2."""
    stiffness = np.zeros((6, 6))
    for position, k in NVHCALC_MOUNTS:
        x, y, z = np.array(position) - NVHCALC_CG
        b = np.array([[1, 0, 0, 0, z, -y], [0, 1, 0, -z, 0, x], [0, 0, 1, y, -x, 0]], float)
        stiffness += 1.30 * b.T @ np.diag(k) @ b
    q = np.linalg.solve(stiffness, [0, 0, 0, 0, 1000.0, 0])
    theta = q[3:]
    tra = np.linalg.solve(NVHCALC_TENSOR, [0, 1.0, 0])
    return (
        tra / np.linalg.norm(tra),
        theta / np.linalg.norm(theta),
        NVHCALC_CG + np.cross(theta, q[:3]) / (theta @ theta),
    )


def test_tra_and_etra_of_the_nvh_calculation_baseline_are_theirs():
    result = analyse_tra(build_system(load_problem(PROBLEMS / "nvhcalc_110kg.yaml")))
    tra, etra, point = _nvhcalc_etra()
    np.testing.assert_allclose(result.tra, tra, rtol=1e-12)
    np.testing.assert_allclose(result.etra.direction, etra, rtol=1e-9)
    np.testing.assert_allclose(1000 * result.etra_point, point, rtol=1e-9)
    assert result.angle_deg == pytest.approx(misalignment_deg(tra, etra), rel=1e-9)
    assert result.angle_deg > 15  # "poor" by their grading: < 5 excellent, < 15 acceptable


def test_the_tra_reads_products_of_inertia_with_their_minus_sign():
    """The sign trap of /work/notes/literature.md section 5: an eng-tips thread expects
    TRA = (0.992113, 0.0347851, 0.120426) about a crank along X for a tensor whose
    off-diagonals are (-0.1678, -0.5385, +0.0947); as products those are xy = 0.1678,
    xz = 0.5385, yz = -0.0947."""
    body = Body("engine", 1.0, (0, 0, 0), (2.519, 4.458, 4.409, 0.1678, 0.5385, -0.0947))
    tra = torque_roll_axis(body.inertia_tensor(), np.array([1.0, 0, 0]))
    np.testing.assert_allclose(tra, [0.992113, 0.0347851, 0.120426], atol=5e-7)


def _decoupled_stiffness(rng, mass, tra, eigenvalue):
    """An SPD K of which the TRA rotation q_T is a mode: lam M q_T q_T' M / (q_T' M q_T) plus a
    random SPD part that annihilates q_T (literature.md section 5, tra4.py)."""
    shape = np.r_[np.zeros(3), tra]
    momentum = mass @ shape
    projector = np.eye(6) - np.outer(shape, momentum) / (momentum @ shape)
    random = rng.normal(size=(6, 6))
    base = random @ random.T * 1e5 + np.diag([3e5, 3e5, 3e5, 2e4, 2e4, 2e4])
    return (
        eigenvalue * np.outer(momentum, momentum) / (shape @ momentum)
        + projector.T @ base @ projector
    )


def test_the_tra_is_a_mode_exactly_when_the_etra_is_the_tra_through_the_cg():
    rng = np.random.default_rng(2)
    tensor = np.array([[8.493, -1.187, -0.368], [-1.187, 3.505, 1.476], [-0.368, 1.476, 7.147]])
    mass = np.zeros((6, 6))
    mass[:3, :3], mass[3:, 3:] = 139.5 * np.eye(3), tensor
    crank = np.array([0.0, 1.0, 0.0])
    tra = torque_roll_axis(tensor, crank)
    decoupled = _decoupled_stiffness(rng, mass, tra, (2 * np.pi * 12) ** 2)
    perturbation = rng.normal(size=(6, 6))
    perturbation = (
        (perturbation + perturbation.T) / np.linalg.norm(perturbation) * np.linalg.norm(decoupled)
    )
    slopes = []
    for size in (0.0, 1e-6, 1e-5, 1e-4):
        stiffness = decoupled + size * perturbation
        axis = elastic_axis(stiffness, crank)
        measures = np.array(
            [
                tra_residual(stiffness, mass, tra),
                misalignment_deg(tra, axis.direction),
                np.linalg.norm(axis.offset),
                np.linalg.norm(axis.translation),
            ]
        )
        if size == 0:
            assert measures.max() < 1e-12
        else:
            slopes.append(measures / size)
    # Off the decoupled K, all four leave zero together, in proportion to the perturbation.
    assert np.min(slopes) > 0
    np.testing.assert_allclose(slopes, [slopes[0]] * 3, rtol=0.01)


def test_a_screw_response_along_the_tra_is_not_a_mode():
    """Angle and offset 0 need not make the TRA a mode: K^-1 [0; c] = [s tra; tra] with a
    pitch s is a screw about the TRA through the CG. The condition is no CG translation."""
    tensor = np.diag([9.0, 5.0, 11.0])
    mass = np.zeros((6, 6))
    mass[:3, :3], mass[3:, 3:] = 150.0 * np.eye(3), tensor
    crank = np.array([0.0, 1.0, 0.0])
    tra = torque_roll_axis(tensor, crank)
    response = np.r_[0.05 * tra, tra]
    loads = np.r_[np.zeros(3), crank]
    rng = np.random.default_rng(0)
    basis = np.linalg.qr(np.c_[response, rng.normal(size=(6, 5))])[0][:, 1:]
    stiffness = np.outer(loads, loads) / (loads @ response) + basis @ basis.T * 1e5
    axis = elastic_axis(stiffness, crank)
    assert misalignment_deg(tra, axis.direction) < 1e-6 and np.linalg.norm(axis.offset) < 1e-12
    assert axis.pitch == pytest.approx(0.05)
    assert tra_residual(stiffness, mass, tra) > 0.1


def test_energy_in_any_frame_sums_to_one_and_is_non_negative_in_the_principal_one(oem):
    system = build_system(oem, "6dof")
    for frame in Frame:
        result = analyse(system, transform=dof_transform(system, frame))
        np.testing.assert_allclose(result.energy.sum(axis=0), 1.0, atol=1e-12)
        if frame is Frame.PRINCIPAL:  # M is diagonal there: E = phi'^2 M'_kk
            assert result.energy.min() > -1e-12
    axes = rotation(oem, Frame.TRA)
    np.testing.assert_allclose(axes @ axes.T, np.eye(3), atol=1e-14)
    tra = torque_roll_axis(oem.body("engine").inertia_tensor(), np.array(oem.crank_axis))
    np.testing.assert_allclose(axes[1], tra, atol=1e-14)  # ry of the TRA frame is the TRA


def test_every_frame_is_the_vehicle_frame_for_an_axis_aligned_body():
    problem = _symmetric_four_mounts()
    for frame in Frame:
        np.testing.assert_allclose(rotation(problem, frame), np.eye(3), atol=1e-15)


def test_principal_axes_follow_a_rotated_tensor():
    turn = Rotation.from_rotvec([0.2, -0.1, 0.15]).as_matrix()  # columns: the principal axes
    tensor = turn @ np.diag([4.0, 7.0, 9.0]) @ turn.T
    problem = _symmetric_four_mounts()
    body = replace(problem.bodies[0], inertia=tensor_to_inertia(tensor))
    np.testing.assert_allclose(
        rotation(replace(problem, bodies=(body,)), Frame.PRINCIPAL), turn.T, atol=1e-12
    )
