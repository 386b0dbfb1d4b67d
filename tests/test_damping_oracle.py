"""The damping matrix and the harmonic response against Exudyn, an independent multibody code.

mountopt damps each spring structurally, `k (1 + i eta)`: D is the imaginary part of the
complex stiffness. Exudyn (`exudyn_oracle.exudyn_linearized`) builds the same system with a
dashpot `c = eta k / w` beside each damped spring (the mounts' translational and rotational
springs, the rods; not the lossless brackets), which at w has the same dynamic stiffness,
and linearizes it with `mbs.ComputeLinearizedSystem`: M, K and C. Condensing out the massless
intermediate node of each bracket gives `Z = K + i w C` of the bodies' coordinates, whose
real part is mountopt's K (for a damped mount in series with a bracket it is not the undamped
series stiffness) and whose imaginary part is its D (at w0 = 2 pi 10 Hz, and `w0 C` itself
where nothing is condensed). A table's element takes scipy's PCHIP of the table at f.

The responses: at each point f of the grid, Exudyn's system tuned to f gives
`(K + i w C - w^2 M)^-1 F`, with F Exudyn's own ODE2 right-hand side of the loads (a force and
moment at the CG; a force off the CG and a torque), against `frf`, `isolation` and the
harmonic response. Each element's transmitted force comes from Exudyn's linearization of that
element alone, every coordinate free: `Z_e q` in the translation rows of its first body is
the force it passes to its second, and the negative of the rows of its second. Both ends'
displacements are `t + theta x (r - cg)` of the bodies' amplitudes, and the isolation
`20 log10(|u_A| / |u_B|)`.

Tolerances. The matrices: both codes add a few double products per entry, so they agree to
about 1e-15 of the largest entry (measured: below 2e-15); 1e-12 of the largest entry leaves a
margin of over 100. The responses: a linear solve loses up to the condition number of
`Z - w^2 M` (below 2e3 on these grids, which pass the modes), so 1e-10 of the largest
amplitude, or of the largest force, bounds 1e4 times 1e-15 (measured: 3e-14). An isolation
in dB is `20 / ln 10 = 8.7` times the relative error of a displacement ratio: 1e-9 dB
(measured: 4e-14 dB). A loss factor on the wrong element, D from the unrotated stiffness, an
undamped rotational spring or rod, or the series with the bracket's `k''^2` dropped from its
denominator, each moves D by 2e-4 of its largest entry or more.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from builders import oracle_input, random_problem, with_elements
from exudyn_oracle import GROUND, Linearized, exudyn_linearized
from scipy.interpolate import PchipInterpolator

from mountopt.analysis.isolation import SpeedResponse, speed_response
from mountopt.analysis.response import harmonic_responses, load_vector
from mountopt.model import System, build_system
from mountopt.problem import (
    DIRECTIONS,
    Amplitude,
    DynamicTable,
    Excitation,
    Load,
    OrderExcitation,
    Problem,
    Rod,
    Variant,
)
from mountopt.studies.frf import frequency_response

F0 = 10.0  # Hz: the frequency of the matrix check, the first point of every grid
W0 = 2 * np.pi * F0
GRID_HZ = np.linspace(F0, 50.0, 5)  # 10, 20, ..., 50 Hz: near and above the modes
MATRIX_RTOL = 1e-12
RESPONSE_RTOL = 1e-10
DB_ATOL = 1e-9

AT_CG = "at_cg"  # single frequency: force and moment at the engine's CG
OFF_CG = "off_cg"  # engine order: a force off the CG along a slanted axis, and a torque
FORCE, MOMENT = (30.0, -20.0, 100.0), (10.0, 50.0, -5.0)
OFFSET = np.array([0.31, -0.22, 0.17])  # m, from the engine's CG
ORDER_FORCE, ORDER_TORQUE = 120.0, 60.0
FORCE_AXIS = tuple(np.array([0.3, -0.4, 1.0]) / np.linalg.norm([0.3, -0.4, 1.0]))
TORQUE_AXIS = tuple(np.array([0.2, 1.0, 0.1]) / np.linalg.norm([0.2, 1.0, 0.1]))


def with_excitations(problem: Problem) -> Problem:
    """The problem with a load at the engine's CG at F0 and an order excitation off it whose
    grid is GRID_HZ (second order at 300-1500 rpm, five points)."""
    engine = problem.body("engine")
    at_cg = Excitation(AT_CG, F0, (Load("engine", FORCE, MOMENT),))
    off_cg = OrderExcitation(
        OFF_CG,
        rpm=(30 * GRID_HZ[0], 30 * GRID_HZ[-1]),
        order=2.0,
        body="engine",
        torque=Amplitude((300.0,), (ORDER_TORQUE,)),
        torque_axis=TORQUE_AXIS,
        force=Amplitude((300.0,), (ORDER_FORCE,)),
        force_axis=FORCE_AXIS,
        force_at=tuple(np.asarray(engine.cg) + OFFSET),
    )
    return replace(problem, excitations={AT_CG: at_cg, OFF_CG: off_cg})


def exudyn_loads(problem: Problem) -> dict[str, list[dict]]:
    """Both excitations' loads in the oracle's form."""
    off_cg = problem.excitations[OFF_CG]
    return {
        AT_CG: [{"body": "engine", "force": FORCE, "moment": MOMENT}],
        OFF_CG: [
            {
                "body": "engine",
                "force": ORDER_FORCE * np.asarray(FORCE_AXIS),
                "moment": ORDER_TORQUE * np.asarray(TORQUE_AXIS),
                "at": off_cg.force_at,
            }
        ],
    }


def close(actual, expected, rtol: float, what: str) -> None:
    """|actual - expected| <= rtol * max |expected|, entry by entry."""
    actual, expected = np.asarray(actual), np.asarray(expected)
    scale = np.max(np.abs(expected))
    assert scale > 0, f"{what}: nothing to compare"
    error = np.max(np.abs(actual - expected))
    assert error <= rtol * scale, f"{what}: off by {error / scale:.2e} of its largest entry"


def table_at(table: DynamicTable, stiffness, frequency: float) -> tuple[np.ndarray, np.ndarray]:
    """k'(f) and eta(f) along u, v, w of a table: scipy's PCHIP in ln f, the end values held
    outside (README, "Complex stiffness per element")."""
    x = np.log(table.frequencies_hz)
    at = np.clip(np.log(frequency), x[0], x[-1])
    rows = np.asarray(table.stiffness, float)
    shape = PchipInterpolator(x, rows / rows[0])(at)
    return np.asarray(stiffness) * shape, PchipInterpolator(x, np.asarray(table.loss_factor))(at)


def oracle(
    problem: Problem, variant: Variant, frequency: float, loads=(), element: int | None = None
) -> Linearized:
    """Exudyn's system with dashpots tuned to `frequency` (Hz), a table's element taking its
    k'(f) and eta(f) there; `element`: that element alone, every coordinate free."""
    bodies, elements, free = oracle_input(problem, variant)
    for data, mount in zip(elements, problem.elements, strict=True):
        if mount.dynamic is not None:
            stiffness, loss = table_at(mount.dynamic, mount.stiffness, frequency)
            data.update(stiffness=stiffness, loss_factor=loss)
    if element is not None:
        elements, free = [elements[element]], {body: DIRECTIONS for body in problem.body_names}
    return exudyn_linearized(bodies, elements, free, 2 * np.pi * frequency, loads)


def in_order(linearized: Linearized, labels) -> np.ndarray:
    """Where each of `labels` ((body, DOF), mountopt's order) sits among Exudyn's coordinates."""
    assert set(linearized.labels) == set(labels)
    return np.array([linearized.labels.index(dof) for dof in labels])


def check_matrices(system: System) -> None:
    """M, K and D (constant elements), and K'(f0) and K''(f0), against Exudyn's M, Re Z0 and
    Im Z0 (and w0 C itself where nothing is condensed)."""
    linearized = oracle(system.problem, system.variant, F0)
    order = in_order(linearized, system.dofs)
    square = np.ix_(order, order)
    stiffness = linearized.complex_stiffness(W0)[square]
    matrices = system.matrices()
    close(matrices.mass, linearized.mass[square], MATRIX_RTOL, "M")
    [real], [imag] = system.stiffness_at(F0)
    close(real, stiffness.real, MATRIX_RTOL, "K'(f0)")
    close(imag, stiffness.imag, MATRIX_RTOL, "K''(f0)")
    if not system.frequency_dependent:
        close(matrices.stiffness, stiffness.real, MATRIX_RTOL, "K")
        close(matrices.damping, stiffness.imag, MATRIX_RTOL, "D")
        if len(linearized.damping) == system.size:
            close(matrices.damping, W0 * linearized.damping[square], MATRIX_RTOL, "D = w0 C")


def exudyn_responses(system: System, loads: list[dict]) -> tuple[np.ndarray, np.ndarray]:
    """Exudyn's generalized load and `(K + i w C - w^2 M)^-1 F` of its system tuned to each
    point of GRID_HZ, both in mountopt's order of the free DOFs."""
    load, responses = None, []
    for frequency in GRID_HZ:
        linearized = oracle(system.problem, system.variant, frequency, loads)
        order = in_order(linearized, system.dofs)
        square, omega = np.ix_(order, order), 2 * np.pi * frequency
        dynamic = linearized.complex_stiffness(omega)[square] - omega**2 * linearized.mass[square]
        load = linearized.load[order]
        responses.append(np.linalg.solve(dynamic, load))
    return load, np.array(responses)


def every_coordinate(problem: Problem) -> list[tuple[str, str]]:
    return [(body, d) for body in problem.body_names for d in DIRECTIONS]


def full(system: System, q: np.ndarray) -> np.ndarray:
    """(F, 6 bodies) amplitudes of every body coordinate, held ones zero."""
    labels = every_coordinate(system.problem)
    result = np.zeros((len(q), len(labels)), complex)
    result[:, [labels.index(dof) for dof in system.dofs]] = q
    return result


def exudyn_element_forces(system: System, q_full: np.ndarray) -> dict[str, np.ndarray]:
    """(F, 3) force each element passes to its second body, from Exudyn's linearization of
    that element alone over every coordinate at each frequency: the translation rows of its
    first body of `Z_e q`; where the second is a body, the negative of its rows too (they
    must agree)."""
    problem, labels = system.problem, every_coordinate(system.problem)
    forces = {}
    for index, element in enumerate(problem.elements):
        first, second = element.connects
        force = []
        for k, frequency in enumerate(GRID_HZ):
            linearized = oracle(problem, system.variant, frequency, element=index)
            order = in_order(linearized, labels)
            stiffness = linearized.complex_stiffness(2 * np.pi * frequency)
            generalized = stiffness[np.ix_(order, order)] @ q_full[k]
            start = 6 * problem.body_names.index(first)
            force.append(generalized[start : start + 3])
            if second != GROUND:
                start = 6 * problem.body_names.index(second)
                close(-generalized[start : start + 3], force[-1], RESPONSE_RTOL, "reaction")
        forces[element.name] = np.array(force)
    return forces


def end_points(element) -> tuple[np.ndarray, np.ndarray]:
    """The element's point on its first body and on its second."""
    if isinstance(element, Rod):
        return tuple(np.asarray(end, float) for end in element.ends)
    return np.asarray(element.position, float), np.asarray(element.position, float)


def displacement(problem: Problem, q_full: np.ndarray, body: str, point: np.ndarray):
    """(F, 3) `t + theta x (r - cg)` of a body's point; zero for ground."""
    if body == GROUND:
        return np.zeros((len(q_full), 3), complex)
    start = 6 * problem.body_names.index(body)
    arm = point - np.asarray(problem.body(body).cg)
    return q_full[:, start : start + 3] + np.cross(q_full[:, start + 3 : start + 6], arm)


def check_forces(ours: dict, expected: dict, what: str) -> None:
    largest = max(np.max(np.abs(f)) for f in expected.values())
    for name, force in expected.items():
        error = np.max(np.abs(ours[name] - force))
        assert error <= RESPONSE_RTOL * largest, f"{what}: force of {name} off by {error:.2e} N"


def frf_response(problem: Problem, variant: str, loss_factor: float | None = None):
    """`mountopt frf`'s study of the load at the CG over GRID_HZ, for one variant."""
    study = frequency_response(
        problem, AT_CG, [variant], (GRID_HZ[0], GRID_HZ[-1]), len(GRID_HZ), loss_factor=loss_factor
    )
    [response] = study.responses
    np.testing.assert_array_equal(response.frequencies_hz, GRID_HZ)
    return response


def cg_amplitudes(response, problem: Problem) -> np.ndarray:
    """(F, 6 bodies) the study's CG amplitudes of every body, in `every_coordinate`'s order."""
    return np.concatenate([response.bodies[b] for b in problem.body_names], axis=1)


def check_frf(system: System, load: np.ndarray, expected: np.ndarray) -> None:
    """`mountopt frf`'s load, CG amplitudes of every body and element forces, and the
    harmonic response of the constant K + i D that the body-response criterion takes."""
    problem = system.problem
    forces = load_vector(system, problem.excitations[AT_CG])
    close(forces, load, MATRIX_RTOL, "F at the CG")
    if not system.frequency_dependent:
        ours = harmonic_responses(system.matrices(), GRID_HZ, forces)
        close(ours, expected, RESPONSE_RTOL, "harmonic responses")
    response = frf_response(problem, system.variant.name)
    q_full = full(system, expected)
    close(cg_amplitudes(response, problem), q_full, RESPONSE_RTOL, "frf: CG amplitudes")
    check_forces(response.forces, exudyn_element_forces(system, q_full), "frf")


def check_isolation(system: System, response: SpeedResponse, expected: np.ndarray) -> None:
    """`mountopt isolation`'s amplitudes, element forces, end displacements and dB."""
    problem = system.problem
    np.testing.assert_allclose(response.grid.frequencies_hz, GRID_HZ, rtol=1e-15)
    close(response.q, expected, RESPONSE_RTOL, "isolation: amplitudes")
    q_full = full(system, expected)
    forces = exudyn_element_forces(system, q_full)
    check_forces({e.name: e.force for e in response.elements}, forces, "isolation")
    scale = np.max(np.abs(q_full))
    for element in problem.elements:
        ours = response.element(element.name)
        first_point, second_point = end_points(element)
        first = displacement(problem, q_full, element.connects[0], first_point)
        second = displacement(problem, q_full, element.connects[1], second_point)
        np.testing.assert_allclose(ours.first_side, first, rtol=0, atol=RESPONSE_RTOL * scale)
        np.testing.assert_allclose(ours.second_side, second, rtol=0, atol=RESPONSE_RTOL * scale)
        if not np.any(second):  # ground, or a held body
            assert ours.isolation_db is None
            continue
        expected_db = 20 * np.log10(np.linalg.norm(first, axis=1) / np.linalg.norm(second, axis=1))
        np.testing.assert_allclose(ours.isolation_db, expected_db, rtol=0, atol=DB_ATOL)


def check_against_exudyn(problem: Problem, variant: str | None = None) -> None:
    problem = with_excitations(problem)
    system = build_system(problem, variant)
    check_matrices(system)
    loads = exudyn_loads(problem)

    load, expected = exudyn_responses(system, loads[AT_CG])
    check_frf(system, load, expected)
    single = speed_response(system, problem.excitations[AT_CG], 1)  # `isolation`: one point
    close(single.q[0], expected[0], RESPONSE_RTOL, "isolation at one frequency")

    load, expected = exudyn_responses(system, loads[OFF_CG])
    response = speed_response(system, problem.excitations[OFF_CG], len(GRID_HZ))
    shape = response.grid.loads.shape
    close(response.grid.loads, np.broadcast_to(load, shape), MATRIX_RTOL, "F off the CG")
    check_isolation(system, response, expected)


# --- oem.yaml, with loss factors -----------------------------------------------------------

OEM_LOSS_FACTORS = {  # ours: the paper gives none
    "left": 0.05,
    "right": 0.12,
    "rear": 0.20,
    "left_front": 0.08,
    "right_front": 0.10,
    "left_rear": 0.15,
    "right_rear": 0.30,
}


def damped_oem(oem: Problem) -> Problem:
    mounts = tuple(replace(m, loss_factor=OEM_LOSS_FACTORS[m.name]) for m in oem.mounts)
    return replace(oem, mounts=mounts)


@pytest.mark.parametrize("variant", ["6dof", "9dof", "12dof"])
def test_oem_damping_and_responses_match_exudyn(oem, variant):
    check_against_exudyn(damped_oem(oem), variant)


def test_frf_loss_factor_option_damps_every_element_as_exudyn_does(oem):
    """`frf --loss-factor 0.1` on the undamped oem.yaml: every element at 0.1."""
    damped = replace(oem, mounts=tuple(replace(m, loss_factor=0.1) for m in oem.mounts))
    system = build_system(with_excitations(damped), "12dof")
    _, expected = exudyn_responses(system, exudyn_loads(system.problem)[AT_CG])
    response = frf_response(with_excitations(oem), "12dof", loss_factor=0.1)
    close(cg_amplitudes(response, oem), full(system, expected), RESPONSE_RTOL, "frf --loss-factor")


# --- random systems: every element, each with its own loss factor --------------------------


def damped_random(seed: int, n_bodies: int) -> Problem:
    """A random chain with randomly oriented mounts, rotational stiffness on every mount, a
    bracket in series on every other one and a torque rod per body (`with_elements`), each
    element with a loss factor of its own (0.02-0.3; a bracket is lossless)."""
    rng = np.random.default_rng(9000 + 100 * n_bodies + seed)
    problem = with_elements(random_problem(rng, n_bodies=n_bodies), rng)
    mounts = tuple(replace(m, loss_factor=float(rng.uniform(0.02, 0.3))) for m in problem.mounts)
    rods = tuple(replace(r, loss_factor=float(rng.uniform(0.02, 0.3))) for r in problem.rods)
    return replace(problem, mounts=mounts, rods=rods)


PARTLY_FREE = {"engine": DIRECTIONS, "body": ("y", "z", "rx")}


@pytest.mark.parametrize("seed", range(2))
@pytest.mark.parametrize("n_bodies", [1, 2, 3])
def test_random_damped_systems_match_exudyn(seed, n_bodies):
    check_against_exudyn(damped_random(seed, n_bodies))


def test_a_partly_held_body_matches_exudyn():
    """Held coordinates of a moving body: the forces on them are reactions Exudyn still has."""
    problem = damped_random(5, 2)
    check_against_exudyn(replace(problem, variants=(Variant("partly", PARTLY_FREE),)))


# --- a measured table: the frequency-dependent path ----------------------------------------

TABLE_HZ = (5.0, 15.0, 40.0, 80.0)
TABLE_SHAPE = ((1.0, 1.0, 1.0), (1.08, 1.15, 1.04), (1.2, 1.28, 1.1), (1.26, 1.4, 1.13))
TABLE_LOSS = ((0.05, 0.1, 0.15), (0.08, 0.13, 0.2), (0.11, 0.15, 0.24), (0.12, 0.2, 0.25))


def test_table_mounts_match_exudyn_at_each_frequency():
    """Two rotated engine mounts (one with a bracket in series) on tables over 5-80 Hz, per
    axis its own curve and loss factor: Exudyn's springs and dashpots take scipy's PCHIP of
    the table at each point. Their rotational stiffness is left out: a table mount has no
    scalar loss factor, and mountopt leaves its rotational spring undamped."""
    problem = damped_random(3, 2)
    mounts = list(problem.mounts)
    for index in (0, 1):
        mount = mounts[index]
        rows = tuple(tuple(np.multiply(mount.stiffness, shape)) for shape in TABLE_SHAPE)
        table = DynamicTable(TABLE_HZ, rows, TABLE_LOSS)
        mounts[index] = replace(
            mount, dynamic=table, loss_factor=0.0, rotational_stiffness=(0.0, 0.0, 0.0)
        )
    assert mounts[0].attachment_stiffness is not None and mounts[1].attachment_stiffness is None
    check_against_exudyn(replace(problem, mounts=tuple(mounts)))
