"""Rotational stiffness, series attachments and torque rods: against Exudyn, closed forms and
invariances, and the errors of bad input."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from builders import oracle_input, random_problem, random_rotation, transformed, with_elements
from exudyn_oracle import exudyn_frequencies

from mountopt.analysis.modal import analyse
from mountopt.model import build_system
from mountopt.problem import Body, Mount, Problem, Rod, Variant

TWO_PI = 2 * np.pi


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("n_bodies", [1, 2, 3])
def test_systems_with_every_element_match_exudyn(seed, n_bodies):
    rng = np.random.default_rng(7000 + 100 * n_bodies + seed)
    problem = with_elements(random_problem(rng, n_bodies=n_bodies), rng)
    system = build_system(problem)
    expected = exudyn_frequencies(*oracle_input(problem, system.variant))
    np.testing.assert_allclose(analyse(system).frequencies_hz, expected, rtol=1e-7)


def test_the_elements_change_the_frequencies_exudyn_checks():
    """The oracle comparison above would be empty if the new elements did nothing."""
    rng = np.random.default_rng(7201)
    plain = random_problem(rng, n_bodies=2)
    rich = with_elements(plain, rng)
    before = analyse(build_system(plain)).frequencies_hz
    after = analyse(build_system(rich)).frequencies_hz
    assert np.max(np.abs(after / before - 1)) > 0.05


def _single(mounts=(), rods=(), free=("x", "y", "z", "rx", "ry", "rz"), inertia=None) -> Problem:
    body = Body("block", 50.0, (0.1, -0.2, 0.3), inertia or (2.0, 3.0, 4.0, 0.0, 0.0, 0.0))
    variant = Variant("chosen", {"block": free})
    return Problem("single", (body,), tuple(mounts), (variant,), "block", rods=tuple(rods))


def test_rotational_stiffness_of_an_inclined_bushing_matches_its_closed_form():
    """A body held in translation on one rotated bushing with rotational stiffness only, and
    an isotropic inertia I: its rotations are the bushing's local axes, f = sqrt(k_t / I) / 2 pi."""
    rotation = random_rotation(np.random.default_rng(3))
    torsion = (400.0, 900.0, 2500.0)
    mount = Mount(
        "bushing",
        ("block", "ground"),
        (0.5, 0.0, 0.2),
        (0.0, 0.0, 0.0),
        tuple(map(tuple, rotation)),
        rotational_stiffness=torsion,
    )
    problem = _single([mount], free=("rx", "ry", "rz"), inertia=(2.0, 2.0, 2.0, 0.0, 0.0, 0.0))
    result = analyse(build_system(problem))
    np.testing.assert_allclose(result.frequencies_hz, np.sqrt(np.array(torsion) / 2.0) / TWO_PI)
    for j in range(3):  # each mode turns about one local axis
        axis = result.shapes[:, j] / np.linalg.norm(result.shapes[:, j])
        assert abs(axis @ rotation[j]) == pytest.approx(1.0)


def _attached(seed: int, stiffness, attachment, **extra) -> Mount:
    """A randomly rotated mount at the block's origin with an attachment in series."""
    rotation = random_rotation(np.random.default_rng(seed))
    return Mount(
        "m",
        ("block", "ground"),
        (0.0, 0.0, 0.0),
        tuple(stiffness),
        tuple(map(tuple, rotation)),
        attachment_stiffness=tuple(attachment),
        **extra,
    )


def test_an_attachment_in_series_on_a_rotated_mount_matches_its_closed_form():
    """A body free in translation only on one rotated mount with an attachment: along each
    local axis, k = k_mount k_attachment / (k_mount + k_attachment)."""
    stiffness, attachment = np.array([1e5, 2e5, 4e5]), np.array([3e5, 2e5, 1e5])
    mount = _attached(4, stiffness, attachment)
    result = analyse(build_system(_single([mount], free=("x", "y", "z"))))
    series = stiffness * attachment / (stiffness + attachment)
    np.testing.assert_allclose(result.frequencies_hz, np.sort(np.sqrt(series / 50.0) / TWO_PI))


def test_a_damped_mount_in_series_with_its_attachment_is_the_complex_series():
    """With a loss factor the mount is k (1 + i eta); in series with a lossless bracket ka,
    1/k* = 1/(k (1 + i eta)) + 1/ka: K and D take its real and imaginary parts."""
    stiffness, attachment, eta = np.array([1e5, 2e5, 4e5]), np.array([3e5, 2e5, 1e5]), 0.3
    mount = _attached(6, stiffness, attachment, loss_factor=eta)
    rotation = np.array(mount.rotation)
    system = build_system(_single([mount], free=("x", "y", "z")))
    series = 1 / (1 / (stiffness * (1 + 1j * eta)) + 1 / attachment)
    matrices = system.matrices()
    np.testing.assert_allclose(matrices.stiffness, rotation.T @ np.diag(series.real) @ rotation)
    np.testing.assert_allclose(matrices.damping, rotation.T @ np.diag(series.imag) @ rotation)
    real, imag = system.stiffness_at([5.0, 50.0])  # constant: the same at every frequency
    np.testing.assert_allclose(real[1], matrices.stiffness)
    np.testing.assert_allclose(imag[0], matrices.damping)


def test_a_torque_rod_acts_along_its_axis_with_the_series_stiffness():
    """A body free in translation on one rod to ground: one mode along the rod at
    sqrt(k / m) / 2 pi with 1/k = 1/k1 + 1/k2, and two unheld directions across it."""
    ends = ((0.1, -0.2, 0.3), (0.4, 0.2, 0.5))
    rod = Rod("rod", ("block", "ground"), ends, (2e5, 6e5))
    system = build_system(_single(rods=[rod], free=("x", "y", "z")))
    result = analyse(system)
    axial = 2e5 * 6e5 / 8e5
    np.testing.assert_allclose(result.frequencies_hz[:2], 0.0, atol=1e-6)
    assert result.frequencies_hz[2] == pytest.approx(np.sqrt(axial / 50.0) / TWO_PI)
    shape = result.shapes[:, 2] / np.linalg.norm(result.shapes[:, 2])
    assert abs(shape @ rod.axis) == pytest.approx(1.0)


def test_a_rod_is_an_axial_mount_anywhere_on_its_line():
    """For rigid bodies a rod's stretch is the same at every point of its line, so a mount
    on that line, stiff along the rod alone, gives the same K wherever it sits."""
    rng = np.random.default_rng(11)
    problem = random_problem(rng, n_bodies=2)
    rod = with_elements(problem, rng).rods[0]  # engine -> body
    axis = rod.axis
    w_along_rod = np.linalg.qr(np.column_stack([axis, rng.normal(size=(3, 2))]))[0].T[[1, 2, 0]]
    if np.linalg.det(w_along_rod) < 0:
        w_along_rod[0] *= -1
    with_rod = replace(problem, rods=(rod,))
    stiffness = build_system(with_rod).matrices().stiffness
    for t in (-0.7, 0.0, 0.4, 1.0, 2.5):
        point = np.asarray(rod.ends[0]) + t * (np.asarray(rod.ends[1]) - rod.ends[0])
        mount = Mount(
            "axial",
            rod.connects,
            tuple(point),
            (0.0, 0.0, rod.axial_stiffness),
            tuple(map(tuple, w_along_rod)),
        )
        as_mount = replace(problem, mounts=(*problem.mounts, mount))
        np.testing.assert_allclose(
            build_system(as_mount).matrices().stiffness, stiffness, rtol=1e-10, atol=1e-6
        )


def test_moving_the_whole_system_with_every_element_changes_no_frequency():
    rng = np.random.default_rng(21)
    problem = with_elements(random_problem(rng, n_bodies=3), rng)
    moved = transformed(problem, random_rotation(rng), rng.uniform(-1.0, 1.0, 3))
    np.testing.assert_allclose(
        analyse(build_system(moved)).frequencies_hz,
        analyse(build_system(problem)).frequencies_hz,
        rtol=1e-9,
    )


def test_the_force_through_a_rod_lies_along_it():
    rng = np.random.default_rng(5)
    problem = with_elements(random_problem(rng, n_bodies=2), rng)
    system = build_system(problem)
    q = rng.normal(size=system.size)
    rod = system.elements_at([10.0])[len(problem.mounts)]
    assert rod.name == problem.rods[0].name
    force = rod.real[0] @ rod.deflection @ q
    axis = problem.rods[0].axis
    np.testing.assert_allclose(np.cross(force, axis), 0.0, atol=1e-9 * np.abs(force).max())


def test_an_attachment_in_series_with_a_hydraulic_mount_at_each_frequency():
    """A frequency-dependent mount (a fluid along w) with an attachment: at every frequency
    the element's complex stiffness is the series of the mount's own k*(f) and ka."""
    from mountopt.problem import Hydraulic

    fluid = Hydraulic(axis=2, fluid_stiffness=4e5, fluid_mass=60.0, track_damping=2500.0)
    plain = Mount("m", ("block", "ground"), (0.1, -0.2, 0.3), (1e5, 2e5, 5e5), hydraulic=fluid)
    attached = replace(plain, attachment_stiffness=(3e5, 3e5, 8e5))
    frequencies = [2.0, 9.0, 14.0, 40.0]
    free = ("x", "y", "z")
    mount_alone = build_system(_single([plain], free=free)).stiffness_at(frequencies)
    with_bracket = build_system(_single([attached], free=free)).stiffness_at(frequencies)
    own = np.diagonal(mount_alone[0] + 1j * mount_alone[1], axis1=1, axis2=2)
    series = 1 / (1 / own + 1 / np.array(attached.attachment_stiffness))
    combined = np.diagonal(with_bracket[0] + 1j * with_bracket[1], axis1=1, axis2=2)
    np.testing.assert_allclose(combined, series, rtol=1e-12)
    assert np.ptp(own[:, 2].real) > 1e5  # the fluid does make it frequency dependent


def test_torque_rods_carry_a_static_load_by_their_static_stiffness():
    """A body held in translation by three rods to ground, along X, Y and Z, under 1 g down:
    the Z rod carries m g (its stretch m g / (k / ratio)), the others nothing; a rotational
    stiffness and an attachment enter K_s as they enter K, with the static factor."""
    from mountopt.analysis.static import analyse_static
    from mountopt.problem import LoadCase
    from mountopt.units import STANDARD_GRAVITY

    cg = np.array([0.1, -0.2, 0.3])
    rods = [
        Rod(f"rod_{a}", ("block", "ground"), (tuple(cg), tuple(cg + 0.4 * e)), (3e5, 6e5))
        for a, e in zip("xyz", np.eye(3), strict=True)
    ]
    case = LoadCase("curb", (0.0, 0.0, -STANDARD_GRAVITY))
    problem = replace(
        _single(rods=rods, free=("x", "y", "z")), load_cases=(case,), stiffness_ratio=1.3
    )
    (result,) = analyse_static(build_system(problem)).cases
    loads = {element.name: element for element in result.elements}
    weight = 50.0 * STANDARD_GRAVITY
    axial = 3e5 * 6e5 / 9e5 / 1.3
    np.testing.assert_allclose(loads["rod_z"].force, [0.0, 0.0, -weight], atol=1e-9)
    np.testing.assert_allclose(loads["rod_z"].deflection[2], -weight / axial)
    np.testing.assert_allclose(loads["rod_x"].force, 0.0, atol=1e-9)
    mount = Mount(
        "m",
        ("block", "ground"),
        (0.3, 0.1, 0.0),
        (1e5, 2e5, 3e5),
        attachment_stiffness=(4e5, 4e5, 4e5),
        static_stiffness=(5e4, 1e5, 2e5),
    )
    system = build_system(replace(problem, mounts=(mount,), rods=()))
    series = 1 / (1 / np.array([5e4, 1e5, 2e5]) + 1 / 4e5)  # static mount, rigid-steel bracket
    np.testing.assert_allclose(np.diag(system.matrices().static_stiffness), series)
    torsion = (500.0, 700.0, 900.0)
    bushing = Mount(
        "b", ("block", "ground"), tuple(cg), (0.0, 0.0, 0.0), rotational_stiffness=torsion
    )
    turning = replace(
        problem, mounts=(bushing,), rods=(), variants=_single(free=("rx", "ry", "rz")).variants
    )
    matrices = build_system(turning).matrices()
    np.testing.assert_allclose(matrices.stiffness, np.diag(torsion))
    np.testing.assert_allclose(matrices.static_stiffness, np.diag(torsion) / 1.3)


@pytest.mark.parametrize("seed", range(3))
def test_reversing_every_element_changes_no_matrix(seed):
    """An element's deflection only changes sign when its ends swap (`A = [P_a, -P_b]`), so
    M, K, D, K_s and the static forces stay. Reversed, the mounts to ground and the last rod
    have ground as their first end: each kind of element function, either way round. A
    mount's local deflection changes sign; a rod's stretch, along d = r2 - r1, does not."""
    rng = np.random.default_rng(7300 + seed)
    problem = with_elements(random_problem(rng, n_bodies=3), rng)
    reversed_ = replace(
        problem,
        mounts=tuple(replace(m, connects=m.connects[::-1]) for m in problem.mounts),
        rods=tuple(
            replace(r, connects=r.connects[::-1], ends=r.ends[::-1], stiffness=r.stiffness[::-1])
            for r in problem.rods
        ),
    )
    assert any(e.connects[0] == "ground" for e in reversed_.elements)
    before, after = build_system(problem), build_system(reversed_)
    for name in ("mass", "stiffness", "damping", "static_stiffness"):
        expected = getattr(before.matrices(), name)
        np.testing.assert_allclose(
            getattr(after.matrices(), name), expected, rtol=1e-12, atol=1e-9 * abs(expected).max()
        )
    maps, static = before.local_deflections()
    maps_reversed, static_reversed = after.local_deflections()
    sign = np.array([-1.0 if isinstance(e, Mount) else 1.0 for e in problem.elements])
    np.testing.assert_allclose(maps_reversed, sign[:, None, None] * maps, atol=1e-12)
    np.testing.assert_allclose(static_reversed, static, rtol=1e-12)
