"""hojjatkarami/NVH's 150 kg engine (`problems/nvh_150kg.yaml`, converted by hand) against a
numpy port of that repository's own code on its raw numbers (`Run_Me.m` @ dbadbe0: M, K and
the rotation typed out element by element; `TRA_finder.m` @ d75633a: the TRA; their crank
torque of `eng_mount.m` applied statically). Nothing here is mountopt's: the port builds
K = sum [k, k B'; B k, B k B'] with k = A k_local A' and B = skew(r) as they do."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import ROOT

from mountopt.analysis.modal import analyse
from mountopt.analysis.static import analyse_static
from mountopt.analysis.tra import analyse_tra
from mountopt.model import build_system
from mountopt.schema import load_problem

MASS = 150.0
TENSOR = np.array([[5.82, -0.82, 0.19], [-0.82, 3.41, -0.21], [0.19, -0.21, 5.50]])
POSITIONS = np.array([[-93, 417.4, 172.0], [-56, -433.1, 116.5], [262, 36.9, -68]]) * 1e-3
ANGLES = np.radians([[180, 10, 180], [0, 0, 0], [180, 0, 0]])  # their o_i = [alpha beta gamma]
LOCAL = np.array([[94.6, 111.3, 92.4], [72.8, 72.8, 84.4], [203.9, 41.7, 82.0]]) * 1e3  # N/m
TORQUE = 100.0  # N m about +Y, their T_Amp


def _their_rotation(alpha: float, beta: float, gamma: float) -> np.ndarray:
    """Run_Me.m's A, entry by entry as typed there (local -> vehicle)."""
    ca, sa, cb, sb = np.cos(alpha), np.sin(alpha), np.cos(beta), np.sin(beta)
    cg, sg = np.cos(gamma), np.sin(gamma)
    return np.array(
        [
            [ca * cb, ca * sb * sg - cg * sa, sa * sg + ca * cg * sb],
            [cb * sa, ca * cg + sa * sb * sg, cg * sa * sb - ca * sg],
            [-sb, cb * sg, cb * cg],
        ]
    )


def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])


def _their_matrices() -> tuple[np.ndarray, np.ndarray]:
    mass = np.block([[MASS * np.eye(3), np.zeros((3, 3))], [np.zeros((3, 3)), TENSOR]])
    stiffness = np.zeros((6, 6))
    for position, angles, local in zip(POSITIONS, ANGLES, LOCAL, strict=True):
        rotation = _their_rotation(*angles)
        k, b = rotation @ np.diag(local) @ rotation.T, _skew(position)
        stiffness += np.block([[k, k @ b.T], [b @ k, b @ k @ b.T]])
    return mass, stiffness


@pytest.fixture(scope="module")
def system():
    return build_system(load_problem(ROOT / "problems" / "nvh_150kg.yaml"), "6dof")


def test_the_modes_are_the_ports(system):
    mass, stiffness = _their_matrices()
    eigenvalues, vectors = np.linalg.eig(np.linalg.solve(mass, stiffness))  # their eig(inv(M) K)
    order = np.argsort(eigenvalues.real)
    frequencies = np.sqrt(eigenvalues.real[order]) / (2 * np.pi)
    shapes = vectors.real[:, order]
    energy = shapes * (mass @ shapes)
    energy /= energy.sum(axis=0)
    ours = analyse(system)
    np.testing.assert_allclose(ours.frequencies_hz, frequencies, rtol=1e-12)
    np.testing.assert_allclose(ours.energy, energy, atol=1e-10)


def test_the_tra_and_the_static_turn_are_the_ports(system):
    mass, stiffness = _their_matrices()
    tra = np.linalg.solve(TENSOR, [0, 1, 0])  # TRA_finder: I^-1 v, normalized
    tra /= np.linalg.norm(tra)
    result = analyse_tra(system)
    np.testing.assert_allclose(result.tra * np.sign(result.tra[1]), tra, atol=1e-14)
    turn = np.linalg.solve(stiffness, [0, 0, 0, 0, TORQUE, 0])
    axis = turn[3:] / np.linalg.norm(turn[3:])
    np.testing.assert_allclose(
        result.etra.direction * np.sign(result.etra.direction[1]), axis, atol=1e-12
    )
    eigenvalues, shapes = np.linalg.eig(np.linalg.solve(mass, stiffness))
    roll = np.r_[np.zeros(3), tra]
    purity = [
        (v @ mass @ roll) ** 2 / ((v @ mass @ v) * (roll @ mass @ roll)) for v in shapes.real.T
    ]  # the M-weighted MAC of each mode with the rotation about the TRA
    best = int(np.argmax(purity))
    rho = (roll @ stiffness @ roll) / (roll @ mass @ roll)
    force, residual = stiffness @ roll, (stiffness - rho * mass) @ roll
    inverse = np.linalg.inv(mass)  # the M^-1 norm of r = K q - rho M q against f = K q
    ratio = (residual @ inverse @ residual) / (force @ inverse @ force)
    assert result.residual == pytest.approx(np.sqrt(ratio), rel=1e-10)
    assert result.tra_purity == pytest.approx(purity[best], rel=1e-10)
    assert result.roll_frequency_hz == pytest.approx(
        np.sqrt(eigenvalues.real[best]) / (2 * np.pi), rel=1e-12
    )
    (case,) = analyse_static(system).cases
    (engine,) = case.bodies
    np.testing.assert_allclose(np.r_[engine.translation, engine.rotation], turn, rtol=1e-10)
    for element, position, angles, local in zip(
        case.elements, POSITIONS, ANGLES, LOCAL, strict=True
    ):  # each mount's local deflection A' (u + theta x r) and force k_local times it
        deflection = _their_rotation(*angles).T @ (turn[:3] + np.cross(turn[3:], position))
        np.testing.assert_allclose(element.deflection, deflection, rtol=1e-9, atol=1e-15)
        np.testing.assert_allclose(element.force, local * deflection, rtol=1e-9, atol=1e-9)
