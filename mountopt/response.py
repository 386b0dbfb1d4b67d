"""Harmonic response with structural damping: (K + i D - w^2 M) q = f."""

from __future__ import annotations

import numpy as np

from .model import Matrices, System
from .problem import AXES, DIRECTIONS, Excitation


def load_vector(system: System, excitation: Excitation) -> np.ndarray:
    """Generalized force amplitudes on the free DOFs: forces and moments act at each CG."""
    forces = np.zeros(system.size)
    for load in excitation.loads:
        for direction, value in zip(DIRECTIONS, (*load.force, *load.moment), strict=True):
            if (load.body, direction) in system.dofs:
                forces[system.dof_index(load.body, direction)] += value
    return forces


def harmonic_response(matrices: Matrices, frequency_hz: float, forces: np.ndarray) -> np.ndarray:
    omega2 = (2 * np.pi * frequency_hz) ** 2
    dynamic = matrices.stiffness + 1j * matrices.damping - omega2 * matrices.mass
    return np.linalg.solve(dynamic, forces.astype(complex))


def translation_rows(system: System, body: str) -> list[int]:
    return [system.dof_index(body, a) for a in AXES if (body, a) in system.dofs]


def cg_displacement(system: System, response: np.ndarray, body: str) -> float:
    """Euclidean norm (m) of a body's complex CG translation amplitudes, sqrt(sum |q_k|^2)."""
    rows = translation_rows(system, body)
    return float(np.sqrt(np.sum(np.abs(response[rows]) ** 2)))
