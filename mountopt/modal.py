"""Numeric modal analysis: frequencies, mass-normalized shapes and the energy distribution.

The kinetic-energy distribution (the paper's energy method) of mode j over DOF k is
`E[k, j] = phi[k, j] (M phi_j)[k] / (phi_j' M phi_j)`. Each column sums to 1; with products of
inertia an entry can be slightly negative. A mode is labelled by its dominant DOF, and its
decoupling rate is its energy fraction in that DOF.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import casadi as ca
import numpy as np

from .instructions import batch_evaluate, instructions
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
    # numpy, as LAPACK's sygvd does it (Cholesky of M, then the standard problem): scipy.linalg
    # would cost every CLI start-up about 0.2 s of imports.
    standard, back = _standard_form(mass[None], stiffness[None])
    eigenvalues, vectors = np.linalg.eigh(standard[0])
    shapes = _fix_signs(back[0] @ vectors)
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


def assign_directions(chosen: np.ndarray) -> np.ndarray:
    """The direction (row) of each candidate mode (column) of a square block of energy
    fractions: its dominant one, or where two would share one, the assignment that maximizes
    the summed fractions (which equals the dominant ones whenever those are distinct)."""
    direction_of = np.argmax(chosen, axis=0)
    if len(set(direction_of.tolist())) == len(direction_of):
        return direction_of
    # Imported only here: scipy.optimize takes about 0.2 s to import, on every CLI start-up.
    from scipy.optimize import linear_sum_assignment

    assigned_rows, assigned_cols = linear_sum_assignment(chosen, maximize=True)
    direction_of[assigned_cols] = assigned_rows
    return direction_of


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
    direction_of = assign_directions(result.energy[np.ix_(rows, candidates)])
    tracked = []
    for r, c in enumerate(np.argsort(direction_of)):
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


def mac(mass: np.ndarray, shape: np.ndarray, shapes: np.ndarray) -> np.ndarray:
    """Mass-weighted modal assurance criterion of one shape against the columns of others."""
    cross = shape @ mass @ shapes
    return cross**2 / ((shape @ mass @ shape) * np.einsum("ij,ik,kj->j", shapes, mass, shapes))


def unheld_directions(system: System, p: np.ndarray | None = None) -> list[str]:
    """Free DOFs along which K is singular: no element holds them (zero-frequency modes)."""
    matrices = system.matrices(p)
    eigenvalues, vectors = np.linalg.eigh(matrices.stiffness)
    scale = max(float(np.abs(eigenvalues).max()), 1.0)
    null = vectors[:, eigenvalues < ZERO_MODE_TOLERANCE * scale]
    return [system.dof_labels[int(np.argmax(np.abs(v)))] for v in null.T]


@dataclass(frozen=True)
class BatchModes:
    """Modal analyses of many designs at once: arrays with the design first."""

    dof_labels: tuple[str, ...]
    frequencies_hz: np.ndarray  # (N, n)
    energy: np.ndarray  # (N, n, n): energy[s, k, j] = E[k, j] of design s


def batch_matrices(system: System, parameters: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """M and K of N parameter vectors (rows) as (N, n, n) stacks: CasADi's own expression
    graph of the system, evaluated once per instruction on arrays of length N.

    Only the parameters that vary across the batch stay symbolic; CasADi folds the rest into
    constants, which about halves the work for a typical design study.
    """
    varying, function = _reduced(system, parameters)
    mass, stiffness = batch_evaluate(function, parameters[:, varying])
    return mass, stiffness


def _reduced(system: System, parameters: np.ndarray) -> tuple[np.ndarray, ca.Function]:
    """The parameters that vary across the batch, and M, K as a function of them alone."""
    varying = np.flatnonzero(np.any(parameters != parameters[:1], axis=0))
    return varying, system.reduced(tuple(int(i) for i in varying), parameters[0])


def _standard_form(mass: np.ndarray, stiffness: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """L^-1 K L^-T and L^-T with M = L L'; one factorization when M is the same for all."""
    if np.all(mass == mass[:1]):
        inverse = np.linalg.inv(np.linalg.cholesky(mass[0]))
        return inverse @ stiffness @ inverse.T, np.broadcast_to(inverse.T, mass.shape)
    inverse = np.linalg.inv(np.linalg.cholesky(mass))
    return inverse @ stiffness @ inverse.transpose(0, 2, 1), inverse.transpose(0, 2, 1)


def _batch_chunk(mass: np.ndarray, stiffness: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    standard, back = _standard_form(mass, stiffness)
    eigenvalues, vectors = np.linalg.eigh(standard)
    shapes = back @ vectors  # mass-normalized
    energy = shapes * (mass @ shapes)  # columns sum to phi' M phi = 1
    return np.sqrt(np.clip(eigenvalues, 0.0, None)) / (2 * np.pi), energy


BATCH_CHUNK = 4096  # designs per task


def batch_analysis(system: System, parameters: np.ndarray, threads: int = 2) -> BatchModes:
    """Modal analyses of N parameter vectors with stacked `numpy.linalg.eigh`.

    `K phi = w^2 M phi` becomes the standard `(L^-1 K L^-T) y = w^2 y` with `M = L L'`. Each
    chunk of designs goes through the whole pipeline (its M and K, eigh, energy) while its
    arrays are still in cache, and numpy releases the GIL in its linear algebra, so chunks
    run on `threads` threads: about twice the throughput of whole-batch stages.
    """
    parameters = np.atleast_2d(np.asarray(parameters, float))
    varying, function = _reduced(system, parameters)
    program = instructions(function)
    count, n = len(parameters), system.size
    frequencies, energy = np.empty((count, n)), np.empty((count, n, n))

    def analyse_chunk(start: int) -> None:
        chunk = slice(start, min(start + BATCH_CHUNK, count))
        mass, stiffness = batch_evaluate(function, parameters[chunk][:, varying], program)
        frequencies[chunk], energy[chunk] = _batch_chunk(mass, stiffness)

    starts = range(0, count, BATCH_CHUNK)
    if threads <= 1 or len(starts) == 1:
        for start in starts:
            analyse_chunk(start)
    else:
        with ThreadPoolExecutor(min(threads, len(starts))) as pool:
            list(pool.map(analyse_chunk, starts))
    return BatchModes(system.dof_labels, frequencies, energy)


def batch_body_modes(
    batch: BatchModes, body: str
) -> tuple[tuple[str, ...], np.ndarray, np.ndarray]:
    """Per design, the frequency and decoupling rate of `body`'s mode in each direction.

    The same rule as `body_modes`, vectorized: the modes with most energy in the body, each
    taking its dominant direction; where two would share one, the assignment is solved.
    Returns the directions and two (N, k) arrays.
    """
    rows = [k for k, label in enumerate(batch.dof_labels) if label.split(".")[0] == body]
    directions = tuple(batch.dof_labels[k].split(".")[1] for k in rows)
    energy = batch.energy[:, rows, :]  # (N, k, n)
    count, size = energy.shape[0], len(rows)
    candidates = np.sort(np.argsort(-energy.sum(axis=1), axis=1, kind="stable")[:, :size], axis=1)
    chosen = np.take_along_axis(energy, candidates[:, None, :], axis=2)  # (N, k dirs, k modes)
    direction_of = np.argmax(chosen, axis=1)  # (N, k modes)
    clash = np.array([len(set(d)) < size for d in direction_of])
    for s in np.flatnonzero(clash):
        direction_of[s] = assign_directions(chosen[s])
    frequencies = np.empty((count, size))
    decoupling = np.empty((count, size))
    design = np.arange(count)[:, None]
    mode_frequency = np.take_along_axis(batch.frequencies_hz, candidates, axis=1)
    mode_energy = chosen[design, direction_of, np.arange(size)[None, :]]
    frequencies[design, direction_of] = mode_frequency
    decoupling[design, direction_of] = mode_energy
    return directions, frequencies, decoupling
