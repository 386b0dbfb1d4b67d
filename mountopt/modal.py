"""Numeric modal analysis: frequencies, mass-normalized shapes and the energy distribution.

The kinetic-energy distribution (the paper's energy method) of mode j over DOF k is
`E[k, j] = phi[k, j] (M phi_j)[k] / (phi_j' M phi_j)`. Each column sums to 1; with products of
inertia an entry can be slightly negative. A mode is labelled by its dominant DOF, and its
decoupling rate is its energy fraction in that DOF.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg
from scipy.optimize import linear_sum_assignment

from .model import System

ZERO_MODE_TOLERANCE = 1e-9  # of the largest eigenvalue: below it a mode counts as rigid


@dataclass(frozen=True)
class Mode:
    index: int  # 0-based, in frequency order
    frequency_hz: float
    body: str
    direction: str
    decoupling: float
    energy: dict[str, float]  # fraction of kinetic energy per free DOF label


@dataclass(frozen=True)
class ModalResult:
    dof_labels: tuple[str, ...]
    eigenvalues: np.ndarray  # omega^2, (rad/s)^2
    shapes: np.ndarray  # columns are mass-normalized mode shapes
    energy: np.ndarray  # E[k, j]

    @property
    def frequencies_hz(self) -> np.ndarray:
        return np.sqrt(np.clip(self.eigenvalues, 0.0, None)) / (2 * np.pi)

    @property
    def dominant(self) -> np.ndarray:
        return np.argmax(self.energy, axis=0)

    def mode(self, j: int) -> Mode:
        k = int(self.dominant[j])
        body, direction = self.dof_labels[k].split(".")
        return Mode(
            index=j,
            frequency_hz=float(self.frequencies_hz[j]),
            body=body,
            direction=direction,
            decoupling=float(self.energy[k, j]),
            energy=dict(zip(self.dof_labels, map(float, self.energy[:, j]), strict=True)),
        )

    @property
    def modes(self) -> list[Mode]:
        return [self.mode(j) for j in range(len(self.eigenvalues))]


def energy_distribution(mass: np.ndarray, shapes: np.ndarray) -> np.ndarray:
    momentum = mass @ shapes
    return shapes * momentum / np.einsum("kj,kj->j", shapes, momentum)


def _fix_signs(shapes: np.ndarray) -> np.ndarray:
    """Makes each shape's largest entry positive, so output is deterministic."""
    largest = shapes[np.argmax(np.abs(shapes), axis=0), np.arange(shapes.shape[1])]
    return shapes * np.where(largest < 0, -1.0, 1.0)


def modal_analysis(
    mass: np.ndarray, stiffness: np.ndarray, dof_labels: tuple[str, ...]
) -> ModalResult:
    eigenvalues, shapes = scipy.linalg.eigh(stiffness, mass)
    shapes = _fix_signs(shapes)
    return ModalResult(tuple(dof_labels), eigenvalues, shapes, energy_distribution(mass, shapes))


def analyse(system: System, p: np.ndarray | None = None) -> ModalResult:
    matrices = system.matrices(p)
    return modal_analysis(matrices.mass, matrices.stiffness, system.dof_labels)


@dataclass(frozen=True)
class TrackedMode:
    """A mode of one body (the powertrain), assigned to one of that body's directions."""

    direction: str
    mode_index: int
    frequency_hz: float
    decoupling: float  # energy fraction in this body's `direction` DOF, over all free DOFs


def body_modes(result: ModalResult, body: str) -> list[TrackedMode]:
    """The modes that carry most of `body`'s energy, one per free direction of the body.

    The candidates are the n modes with the largest total energy in the body's n free DOFs;
    each is assigned a direction by maximizing the summed energy fractions (which is the
    dominant direction whenever those are distinct). Sorted by the body's DOF order.
    """
    rows = [k for k, label in enumerate(result.dof_labels) if label.split(".")[0] == body]
    if not rows:
        return []
    body_energy = result.energy[rows].sum(axis=0)
    candidates = np.sort(np.argsort(-body_energy, kind="stable")[: len(rows)])
    assigned_rows, assigned_cols = linear_sum_assignment(
        result.energy[np.ix_(rows, candidates)], maximize=True
    )
    tracked = []
    for r, c in zip(assigned_rows, assigned_cols, strict=True):
        j = int(candidates[c])
        tracked.append(
            TrackedMode(
                direction=result.dof_labels[rows[r]].split(".")[1],
                mode_index=j,
                frequency_hz=float(result.frequencies_hz[j]),
                decoupling=float(result.energy[rows[r], j]),
            )
        )
    return tracked


def unheld_directions(system: System, p: np.ndarray | None = None) -> list[str]:
    """Free DOFs along which K is singular: no element holds them (zero-frequency modes)."""
    matrices = system.matrices(p)
    eigenvalues, vectors = np.linalg.eigh(matrices.stiffness)
    scale = max(float(np.abs(eigenvalues).max()), 1.0)
    null = vectors[:, eigenvalues < ZERO_MODE_TOLERANCE * scale]
    return [system.dof_labels[int(np.argmax(np.abs(v)))] for v in null.T]
