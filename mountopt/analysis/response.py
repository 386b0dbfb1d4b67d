"""Harmonic response with structural damping: (K + i D - w^2 M) q = f, and with
frequency-dependent elements (K'(f) + i K''(f) - w^2 M) q = f."""

from __future__ import annotations

import numpy as np

from ..model import ElementMatrices, Matrices, System
from ..problem import AXES, DIRECTIONS, Excitation


def load_vector(system: System, excitation: Excitation) -> np.ndarray:
    """Generalized force amplitudes on the free DOFs: forces and moments act at each CG."""
    forces = np.zeros(system.size)
    for load in excitation.loads:
        for direction, value in zip(DIRECTIONS, (*load.force, *load.moment), strict=True):
            if (load.body, direction) in system.dofs:
                forces[system.dof_index(load.body, direction)] += value
    return forces


def harmonic_responses(
    matrices: Matrices, frequencies_hz: np.ndarray, forces: np.ndarray
) -> np.ndarray:
    """Complex amplitudes q (F, n) at each frequency, for the same load amplitudes f."""
    omega2 = (2 * np.pi * np.atleast_1d(frequencies_hz)) ** 2
    dynamic = (matrices.stiffness + 1j * matrices.damping)[None] - omega2[:, None, None] * (
        matrices.mass[None]
    )
    loads = np.broadcast_to(forces.astype(complex), (len(omega2), len(forces)))
    return np.linalg.solve(dynamic, loads[..., None])[..., 0]


def harmonic_response(matrices: Matrices, frequency_hz: float, forces: np.ndarray) -> np.ndarray:
    return harmonic_responses(matrices, np.array([frequency_hz]), forces)[0]


def translation_rows(system: System, body: str) -> list[int]:
    return [system.dof_index(body, a) for a in AXES if (body, a) in system.dofs]


def cg_displacement(system: System, response: np.ndarray, body: str) -> float:
    """Euclidean norm (m) of a body's complex CG translation amplitudes, sqrt(sum |q_k|^2)."""
    rows = translation_rows(system, body)
    return float(np.sqrt(np.sum(np.abs(response[rows]) ** 2)))


def complex_stiffness(system: System, frequencies_hz, p: np.ndarray | None = None) -> np.ndarray:
    """K'(f) + i K''(f) at each frequency, (F, n, n); K + i D for constant elements."""
    frequencies = np.atleast_1d(np.asarray(frequencies_hz, float))
    if not system.frequency_dependent:
        matrices = system.matrices(p)
        stiffness = matrices.stiffness + 1j * matrices.damping
        return np.broadcast_to(stiffness, (len(frequencies), *stiffness.shape))
    real, imag = system.stiffness_at(frequencies, p)
    return real + 1j * imag


def frequency_responses(
    system: System, frequencies_hz, forces: np.ndarray, p: np.ndarray | None = None
) -> np.ndarray:
    """Complex amplitudes q (F, n) of `(K'(f) + i K''(f) - w^2 M) q = f` at each frequency;
    `forces` is one load vector (n,) for all, or one per frequency (F, n), complex or real."""
    frequencies = np.atleast_1d(np.asarray(frequencies_hz, float))
    omega2 = (2 * np.pi * frequencies) ** 2
    mass = system.matrices(p).mass
    dynamic = complex_stiffness(system, frequencies, p) - omega2[:, None, None] * mass[None]
    loads = np.broadcast_to(np.asarray(forces, complex), (len(frequencies), system.size))
    return np.linalg.solve(dynamic, loads[..., None])[..., 0]


def element_forces(element: ElementMatrices, q: np.ndarray) -> np.ndarray:
    """(F, 3) complex force, in vehicle axes, that an element passes to its second body:
    `(K'_i + i K''_i) (first - second) q` at each frequency."""
    return np.einsum("fij,jn,fn->fi", element.complex_stiffness, element.deflection, q)
