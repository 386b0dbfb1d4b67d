"""Invariances of the analyses beyond the modes (`test_physics.py` has those): the statics, the
TRA, the harmonic response, isolation and one local solve under a rigid motion x -> R x + t of
the whole problem (every point, axis, inertia tensor, load, gravity and the crank axis; in SI
dataclasses by `builders.transformed`, and once in a rewritten problem file), and the
linearity and reciprocity of the static and harmonic responses (K, K_s, M and D are
symmetric). Every motion and random system is seeded; hypothesis draws the seeds, its
examples derandomized."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import yaml
from builders import edited_oem, random_problem, random_rotation, transformed, with_elements
from conftest import OEM as OEM_PATH
from conftest import ROOT
from hypothesis import given, settings
from hypothesis import strategies as st

from mountopt.analysis.isolation import speed_response
from mountopt.analysis.response import frequency_responses
from mountopt.analysis.static import analyse_static
from mountopt.analysis.tra import analyse_tra
from mountopt.model import build_system
from mountopt.optimize import prepare, solve
from mountopt.problem import (
    Amplitude,
    Excitation,
    Load,
    LoadCase,
    OrderExcitation,
    PointLoad,
    Problem,
)
from mountopt.schema import load_problem, problem_from_document
from mountopt.solvers import Status
from mountopt.studies.frf import frequency_response
from mountopt.studies.isolation import isolation_study
from mountopt.units import STANDARD_GRAVITY

HYDRO = ROOT / "problems" / "nvhteam_140kg_hydromount.yaml"
SEEDS = st.integers(0, 2**32 - 1)
FEW = settings(max_examples=8, deadline=None, derandomize=True)


def _unit(rng: np.random.Generator) -> np.ndarray:
    vector = rng.normal(size=3)
    return vector / np.linalg.norm(vector)


def _motion(seed: int) -> tuple[np.ndarray, np.ndarray]:
    """A random rotation and a shift of up to 5 m along each axis."""
    rng = np.random.default_rng(seed)
    return random_rotation(rng), rng.uniform(-5.0, 5.0, 3)


def _loaded(problem: Problem, rng: np.random.Generator) -> Problem:
    """The problem with a random crank axis, a load case of gravity and a force off the CG of
    every body, a single-frequency excitation of every body, and an order excitation: a torque
    about the crank axis and, out of phase, a force along a random axis off the CG."""
    points = [
        PointLoad(
            b.name,
            tuple(rng.uniform(-500.0, 500.0, 3)),
            tuple(rng.uniform(-50.0, 50.0, 3)),
            tuple(np.add(b.cg, rng.uniform(-0.4, 0.4, 3))),
        )
        for b in problem.bodies
    ]
    crank = _unit(rng)
    case = LoadCase("random", tuple(STANDARD_GRAVITY * _unit(rng)), tuple(points))
    single = Excitation(
        "single",
        float(rng.uniform(5.0, 40.0)),
        tuple(
            Load(b.name, tuple(rng.uniform(-100, 100, 3)), tuple(rng.uniform(-20, 20, 3)))
            for b in problem.bodies
        ),
    )
    engine = problem.body(problem.powertrain)
    order = OrderExcitation(
        "order",
        (600.0, 3000.0),
        2.0,
        engine.name,
        torque=Amplitude((600.0, 3000.0), (40.0, 80.0)),
        torque_axis=tuple(crank),
        torque_phase=float(rng.uniform(0, 2 * np.pi)),
        force=Amplitude((600.0,), (150.0,)),
        force_axis=tuple(_unit(rng)),
        force_at=tuple(np.add(engine.cg, rng.uniform(-0.3, 0.3, 3))),
    )
    return replace(
        problem,
        crank_axis=tuple(crank),
        load_cases=(case,),
        excitations={"single": single, "order": order},
    )


def _random_loaded(seed: int, n_bodies: int = 3) -> Problem:
    """A random loaded system; for an odd seed with rotational stiffness on every mount,
    attachments on some and torque rods (`builders.with_elements`)."""
    rng = np.random.default_rng(seed)
    problem = random_problem(rng, n_bodies=n_bodies)
    if seed % 2:
        problem = with_elements(problem, rng)
    return _loaded(problem, rng)


def _close(after, before, rtol: float = 1e-9) -> None:
    """Equal to `rtol` of the largest entry (zeros stay zeros to that scale)."""
    before, after = np.asarray(before), np.asarray(after)
    scale = float(np.max(np.abs(before), initial=0.0))
    np.testing.assert_allclose(after, before, rtol=rtol, atol=rtol * scale)


# --- statics -----------------------------------------------------------------------------


def _assert_statics_move_rigidly(problem: Problem, moved: Problem, rotation, variant=None):
    before = analyse_static(build_system(problem, variant))
    after = analyse_static(build_system(moved, variant))
    for case, turned in zip(before.cases, after.cases, strict=True):
        for element, same in zip(case.elements, turned.elements, strict=True):
            assert same.name == element.name
            _close(same.deflection, element.deflection)  # local u, v, w: they turn along
            _close(same.force, element.force)
            if element.margin is not None:
                assert same.margin == pytest.approx(element.margin, abs=1e-9)
        for body, same in zip(case.bodies, turned.bodies, strict=True):
            _close(same.translation, rotation @ body.translation)
            _close(same.rotation, rotation @ body.rotation)


@pytest.mark.parametrize("variant", ["12dof", "9dof", "6dof"])
@pytest.mark.parametrize("seed", range(2))
def test_a_rigid_motion_leaves_the_oem_mounts_local_loads_and_turns_the_cg_motion(
    oem, variant, seed
):
    rotation, shift = _motion(seed)
    for turn in (np.eye(3), rotation):  # a translation alone, then a full rigid motion
        moved = transformed(oem, turn, shift)
        _assert_statics_move_rigidly(oem, moved, turn, variant)


@FEW
@given(problem_seed=SEEDS, motion_seed=SEEDS)
def test_a_rigid_motion_leaves_a_random_systems_local_loads(problem_seed, motion_seed):
    problem = _random_loaded(problem_seed)
    rotation, shift = _motion(motion_seed)
    _assert_statics_move_rigidly(problem, transformed(problem, rotation, shift), rotation)


def _point_motion(case, body: str, point: np.ndarray, problem: Problem) -> np.ndarray:
    """The static displacement of a point of a body: u + theta x (r - cg)."""
    motion = next(b for b in case.bodies if b.name == body)
    arm = point - np.asarray(problem.body(body).cg)
    return motion.translation + np.cross(motion.rotation, arm)


@FEW
@given(seed=SEEDS)
def test_static_deflections_are_reciprocal_between_two_points(seed):
    """Maxwell-Betti: a unit force a at point A (on body X) moves point B (on body Y) along b
    by as much as a unit force b at B moves A along a."""
    rng = np.random.default_rng(seed)
    problem = random_problem(rng, n_bodies=3)
    x, y = (problem.bodies[k] for k in rng.choice(3, size=2))
    a, b = _unit(rng), _unit(rng)
    point_a = np.add(x.cg, rng.uniform(-0.5, 0.5, 3))
    point_b = np.add(y.cg, rng.uniform(-0.5, 0.5, 3))
    cases = (
        LoadCase("at_a", loads=(PointLoad(x.name, tuple(a), (0.0, 0.0, 0.0), tuple(point_a)),)),
        LoadCase("at_b", loads=(PointLoad(y.name, tuple(b), (0.0, 0.0, 0.0), tuple(point_b)),)),
    )
    at_a, at_b = analyse_static(build_system(problem), cases=cases).cases
    assert b @ _point_motion(at_a, y.name, point_b, problem) == pytest.approx(
        a @ _point_motion(at_b, x.name, point_a, problem), rel=1e-9
    )


# --- the torque roll axis ----------------------------------------------------------------


def _tra_pair(problem: Problem, seed: int, variant=None):
    rotation, shift = _motion(seed)
    moved = transformed(problem, rotation, shift)
    return analyse_tra(build_system(problem, variant)), analyse_tra(build_system(moved, variant))


@pytest.mark.parametrize("seed", range(3))
def test_a_rigid_motion_turns_the_tra_and_etra_and_keeps_their_angle_offset_and_purity(oem, seed):
    problems = (("12dof", oem), (None, _random_loaded(seed, n_bodies=2)))
    rotation, shift = _motion(seed)
    for variant, problem in problems:
        before, after = _tra_pair(problem, seed, variant)
        _close(after.tra, rotation @ before.tra)
        _close(after.crank_axis, rotation @ before.crank_axis)
        _close(after.etra.direction, rotation @ before.etra.direction)
        _close(after.etra_point, rotation @ before.etra_point + shift)
        assert after.angle_deg == pytest.approx(before.angle_deg, rel=1e-7, abs=1e-9)
        assert after.offset_m == pytest.approx(before.offset_m, rel=1e-9)
        assert after.etra.pitch == pytest.approx(before.etra.pitch, rel=1e-9, abs=1e-15)
        assert after.roll_mode == before.roll_mode
        assert after.roll_frequency_hz == pytest.approx(before.roll_frequency_hz, rel=1e-9)
        assert after.tra_purity == pytest.approx(before.tra_purity, rel=1e-9)


@pytest.mark.parametrize("seed", range(3))
def test_a_translation_keeps_the_tra_residual(oem, seed):
    _, shift = _motion(seed)
    before = analyse_tra(build_system(oem, "12dof"))
    after = analyse_tra(build_system(transformed(oem, np.eye(3), shift), "12dof"))
    assert after.residual == pytest.approx(before.residual, rel=1e-9)


@pytest.mark.parametrize("seed", range(2))
def test_a_rotation_keeps_the_tra_residual(oem, seed):
    """It failed with S = diag(M)^(-1/2), the inertia's diagonal in vehicle axes (oem: 0.0691 as
    given, 0.0815 rotated); the M^-1 norm is the same in every frame."""
    before, after = _tra_pair(oem, seed, "12dof")
    assert after.residual == pytest.approx(before.residual, rel=1e-9)


# --- the harmonic response ---------------------------------------------------------------


def _assert_frf_moves_rigidly(before, after, rotation) -> None:
    for response, turned in zip(before.responses, after.responses, strict=True):
        for name, force in response.forces.items():
            _close(np.linalg.norm(turned.forces[name], axis=1), np.linalg.norm(force, axis=1))
            _close(turned.forces[name], force @ rotation.T)  # vehicle axes: they turn
        for name, motion in response.bodies.items():
            _close(turned.bodies[name][:, :3], motion[:, :3] @ rotation.T)
            _close(turned.bodies[name][:, 3:], motion[:, 3:] @ rotation.T)


@pytest.mark.parametrize("seed", range(2))
def test_a_rigid_motion_keeps_the_frf_force_magnitudes_of_oem_and_a_hydraulic_mount(oem, seed):
    rotation, shift = _motion(seed)
    options = {"frequency_range": (1.0, 50.0), "points": 40, "loss_factor": 0.1}
    for problem in (oem, load_problem(HYDRO)):
        before = frequency_response(problem, "idle", **options)
        after = frequency_response(transformed(problem, rotation, shift), "idle", **options)
        _assert_frf_moves_rigidly(before, after, rotation)


@FEW
@given(problem_seed=SEEDS, motion_seed=SEEDS)
def test_a_rigid_motion_keeps_a_random_systems_frf_force_magnitudes(problem_seed, motion_seed):
    problem = _random_loaded(problem_seed)
    rotation, shift = _motion(motion_seed)
    options = {"frequency_range": (1.0, 60.0), "points": 25}
    before = frequency_response(problem, "single", **options)
    after = frequency_response(transformed(problem, rotation, shift), "single", **options)
    _assert_frf_moves_rigidly(before, after, rotation)


def _scaled(loads, factor: float) -> tuple[Load, ...]:
    return tuple(
        replace(
            load,
            force=tuple(factor * np.asarray(load.force)),
            moment=tuple(factor * np.asarray(load.moment)),
        )
        for load in loads
    )


@FEW
@given(seed=SEEDS, a=st.floats(-3.0, 3.0), b=st.floats(-3.0, 3.0))
def test_the_frf_is_linear_in_the_load(seed, a, b):
    rng = np.random.default_rng(seed)
    problem = _random_loaded(seed)
    first = problem.excitations["single"]
    second = replace(
        first,
        loads=tuple(
            Load(load.body, tuple(rng.uniform(-100, 100, 3)), tuple(rng.uniform(-20, 20, 3)))
            for load in first.loads
        ),
    )
    mixed = replace(  # both sets of loads, scaled, in one excitation: on the same bodies
        first, loads=(*_scaled(first.loads, a), *_scaled(second.loads, b))
    )
    excitations = {"first": first, "second": second, "mixed": mixed}
    problem = replace(problem, excitations=excitations)
    options = {"frequency_range": (1.0, 60.0), "points": 15}
    (one,), (two,), (both,) = (
        frequency_response(problem, name, **options).responses for name in excitations
    )
    for name, force in both.forces.items():
        _close(force, a * one.forces[name] + b * two.forces[name], rtol=1e-9)
    for name, motion in both.bodies.items():
        _close(motion, a * one.bodies[name] + b * two.bodies[name], rtol=1e-9)


def _transfer_matrix(system, frequency_hz: float) -> np.ndarray:
    """H (n, n): column j the response to a unit generalized load on DOF j."""
    unit = np.eye(system.size)
    return np.column_stack(
        [frequency_responses(system, [frequency_hz], unit[j])[0] for j in range(system.size)]
    )


def _damped(problem: Problem, eta: float) -> Problem:
    return replace(problem, mounts=tuple(replace(m, loss_factor=eta) for m in problem.mounts))


@FEW
@given(seed=SEEDS, frequency_hz=st.floats(0.5, 80.0), eta=st.sampled_from([0.0, 0.05, 0.3]))
def test_the_response_at_dof_i_to_a_load_at_j_is_that_at_j_to_a_load_at_i(seed, frequency_hz, eta):
    problem = _damped(random_problem(np.random.default_rng(seed), n_bodies=3), eta)
    transfer = _transfer_matrix(build_system(problem), frequency_hz)
    _close(transfer.T, transfer, rtol=1e-8)


@pytest.mark.parametrize("frequency_hz", [3.0, 11.0, 25.0, 60.0])
def test_a_hydraulic_mounts_frequency_dependent_response_is_reciprocal(frequency_hz):
    system = build_system(load_problem(HYDRO))
    assert system.frequency_dependent
    transfer = _transfer_matrix(system, frequency_hz)
    _close(transfer.T, transfer, rtol=1e-8)


# --- isolation ---------------------------------------------------------------------------


def _assert_isolation_moves_rigidly(before, after) -> None:
    for variant, turned in zip(before.variants, after.variants, strict=True):
        for element, same in zip(variant.response.elements, turned.response.elements, strict=True):
            _close(same.force_magnitude, element.force_magnitude)
            if element.isolation_db is None:
                assert same.isolation_db is None
            else:
                np.testing.assert_allclose(same.isolation_db, element.isolation_db, atol=1e-8)


@pytest.mark.parametrize("seed", range(2))
def test_a_rigid_motion_keeps_the_isolation_of_oem_and_of_a_hydraulic_mount(oem, seed):
    rotation, shift = _motion(seed)
    for problem, excitation in ((oem, "idle_to_drive"), (load_problem(HYDRO), "idle")):
        moved = transformed(problem, rotation, shift)
        before = isolation_study(problem, excitation, points=25)
        _assert_isolation_moves_rigidly(before, isolation_study(moved, excitation, points=25))


@FEW
@given(problem_seed=SEEDS, motion_seed=SEEDS)
def test_a_rigid_motion_keeps_a_random_systems_isolation(problem_seed, motion_seed):
    problem = _random_loaded(problem_seed)
    rotation, shift = _motion(motion_seed)
    moved = transformed(problem, rotation, shift)
    for excitation in ("order", "single"):
        before = isolation_study(problem, excitation, points=12)
        _assert_isolation_moves_rigidly(before, isolation_study(moved, excitation, points=12))


@FEW
@given(seed=SEEDS)
def test_an_order_excitation_is_the_sum_of_its_torque_and_its_force(seed):
    """The torque's phase is relative to the force's: torque alone plus force alone is both."""
    problem = _random_loaded(seed)
    system = build_system(problem)
    both = problem.excitations["order"]
    alone = (replace(both, force=None), replace(both, torque=None))
    q = [speed_response(system, excitation, 10).q for excitation in (both, *alone)]
    _close(q[0], q[1] + q[2], rtol=1e-9)
    assert np.abs(q[1]).max() > 0 and np.abs(q[2]).max() > 0


@FEW
@given(seed=SEEDS)
def test_a_harmonic_point_force_response_is_reciprocal_between_two_mounts(seed):
    """A unit force a at mount A's point on the engine moves mount B's point on the engine
    along b by as much as a unit force b at B moves A's point along a (the force's moment
    arm of `force_at` against the points' kinematics)."""
    rng = np.random.default_rng(seed)
    problem = _damped(random_problem(rng, n_bodies=2), 0.1)
    system = build_system(problem)
    engine_mounts = [m for m in problem.mounts if m.connects[0] == problem.powertrain]
    i, j = rng.choice(len(engine_mounts), size=2, replace=False)
    a, b = _unit(rng), _unit(rng)

    def pushed(mount, along):
        return OrderExcitation(
            "unit",
            (900.0, 1500.0),
            2.0,
            problem.powertrain,
            force=Amplitude((900.0,), (1.0,)),
            force_axis=tuple(along),
            force_at=mount.position,
        )

    at_i = speed_response(system, pushed(engine_mounts[i], a), 5)
    at_j = speed_response(system, pushed(engine_mounts[j], b), 5)
    moved_j = at_i.element(engine_mounts[j].name).first_side @ b
    moved_i = at_j.element(engine_mounts[i].name).first_side @ a
    _close(moved_j, moved_i, rtol=1e-9)


# --- a rotated problem file --------------------------------------------------------------


def _rotated_oem_document(oem: Problem, rotation: np.ndarray, shift_mm: np.ndarray) -> dict:
    """problems/oem.yaml moved rigidly as a user would write it: points in mm, the inertia as
    a tensor, orientations as matrices, the crank axis, gravity, the idle loads and the order
    force's axis (vertical by default: written out) turned. The design bounds are dropped (a
    box rotates into no box); the limits are on local axes and stay."""
    document = yaml.safe_load(OEM_PATH.read_text())

    def turned(vector) -> list[float]:
        return [float(c) for c in rotation @ np.asarray(vector, float)]

    for name, body in document["bodies"].items():
        body["cg"] = [float(c) for c in rotation @ np.asarray(body["cg"]) + shift_mm]
        tensor = rotation @ oem.body(name).inertia_tensor() @ rotation.T
        body["inertia"] = {"tensor": tensor.tolist()}
    for mount in document["mounts"]:
        mount["position"] = [float(c) for c in rotation @ np.asarray(mount["position"]) + shift_mm]
        axes = np.asarray(oem.mount(mount["name"]).rotation) @ rotation.T
        mount["orientation"] = {"matrix": axes.tolist()}
    document["powertrain"]["crank_axis"] = turned(document["powertrain"]["crank_axis"])
    for case in document["load_cases"].values():
        case["gravity"] = turned(case["gravity"])
    for load in document["excitations"]["idle"]["loads"].values():
        load["force"], load["moment"] = turned(load["force"]), turned(load["moment"])
    document["excitations"]["idle_to_drive"]["force"]["along"] = turned([0, 0, 1])
    for key in ("optimization", "reference"):
        document.pop(key)
    return document


@pytest.mark.parametrize("seed", range(2))
def test_a_rotated_problem_file_gives_the_same_loads_axes_and_isolation(oem, seed):
    rotation, shift = _motion(seed)
    moved = problem_from_document(_rotated_oem_document(oem, rotation, 1e3 * shift))
    for variant in ("12dof", "9dof", "6dof"):
        _assert_statics_move_rigidly(oem, moved, rotation, variant)
    before, after = analyse_tra(build_system(oem)), analyse_tra(build_system(moved))
    _close(after.tra, rotation @ before.tra)
    _close(after.etra_point, rotation @ before.etra_point + shift)
    assert after.angle_deg == pytest.approx(before.angle_deg, rel=1e-7)
    assert after.offset_m == pytest.approx(before.offset_m, rel=1e-9)
    assert after.tra_purity == pytest.approx(before.tra_purity, rel=1e-9)
    options = {"frequency_range": (1.0, 50.0), "points": 20, "loss_factor": 0.1}
    _assert_frf_moves_rigidly(
        frequency_response(oem, "idle", **options),
        frequency_response(moved, "idle", **options),
        rotation,
    )
    _assert_isolation_moves_rigidly(
        isolation_study(oem, "idle_to_drive", points=20),
        isolation_study(moved, "idle_to_drive", points=20),
    )


# --- the optimization --------------------------------------------------------------------


def _statics_and_tra_in_force(document) -> None:
    """The eTRA within 15 deg of the TRA and 80 mm of the CG, and every load case within
    60 mm and 3 kN per axis of the engine mounts (the static limit binds at the optimum)."""
    document["optimization"]["constraints"].update(
        static_limits=True, tra_angle_deg=15, tra_offset_mm=80
    )
    for mount in ("left", "right", "rear"):
        document["limits"]["deflection_mm"][mount] = [60, 60, 60]
        document["limits"]["force_n"][mount] = [3000, 3000, 3000]


def _isolation_and_tra_residual_in_force(document) -> None:
    """An active isolation of 34 dB and the rms transmitted force over idle_to_drive, and the
    TRA residual in the objective."""
    document["optimization"]["constraints"]["isolation_db"] = {
        "excitation": "idle_to_drive",
        "min": 34,
        "points": 7,
    }
    document["optimization"]["objective"].update(
        transmitted_force={"excitation": "idle_to_drive", "measure": "rms", "points": 4},
        tra={"weight": 0.5},
    )


CHANGES = {
    "paper": None,
    "statics_and_tra": _statics_and_tra_in_force,
    "isolation_and_tra_residual": _isolation_and_tra_residual_in_force,
}


@pytest.mark.parametrize("change", CHANGES.values(), ids=CHANGES.keys())
def test_translating_the_problem_and_its_bounds_keeps_the_local_optimum(oem, change):
    problem = oem if change is None else problem_from_document(yaml.safe_load(edited_oem(change)))
    shift = np.array([3.0, -2.0, 1.5])
    first, second = (solve(prepare(p)) for p in (problem, transformed(problem, np.eye(3), shift)))
    assert first.status is Status.OPTIMAL and second.status is Status.OPTIMAL
    assert second.objective == pytest.approx(first.objective, rel=1e-7)
    assert second.optimal.decoupling == pytest.approx(first.optimal.decoupling, rel=1e-7)
    for check in first.optimal.checks:  # every criterion's value: F1, F2, margins, levels
        value = second.optimal.check(check.key).value
        assert value == pytest.approx(check.value, rel=1e-6, abs=1e-6)
    for name in ("left", "right", "rear"):
        moved = np.asarray(second.design[f"mounts.{name}.position"])
        _close(moved - 1e3 * shift, first.design[f"mounts.{name}.position"], rtol=1e-6)
