"""The modes of many designs of a frequency-dependent system at once (Monte Carlo, Sobol
samples, the search's screening): the fixed-point iteration of `dynamic_modes`, batched.

Every (design, mode) pair iterates as `own_frequency_modes` iterates one design's modes:
from the quasi-static modes, each step evaluates K'(p_s, f_sj) for every pair still
running (the system's own expression graph, run instruction by instruction on arrays, as
`batch_matrices` runs M and K), solves the stacked eigenproblems, and takes for each pair the
eigenpair of the highest MAC with its last shape; plain steps, secant steps where they
contract by less than half, the same tolerance and step limit. With `modal_frequency_hz`,
K'(X) for every mode, one stacked eigen-solve.

A design where a mode has not converged, or fell onto another mode's fixed point, is analysed
again alone (`own_frequency_modes`: the scan for further solutions of `f = f(K'(f))`, which
gives a lost mode the solution no mode took). A mode still not found gets NaN for its
frequency and energy: a check there fails, and the caller can count it.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ..instructions import batch_evaluate, instructions
from ..model import System
from .dynamic_modes import MAX_ITERATIONS, SLOW, TOLERANCE, own_frequency_modes

TWO_PI = 2 * np.pi
SAME_SHAPE_MAC = 0.99  # as `_taken_twice`


def storage_function(system: System, values: np.ndarray, varying: tuple[int, ...]) -> ca.Function:
    """`[q; f] -> K'(f)` with q the `varying` parameters, the others fixed at `values`."""
    fixed = np.array(values, float)
    fixed[list(varying)] = 0.0
    symbols, frequency = ca.SX.sym("q", len(varying)), ca.SX.sym("f")
    full = ca.SX(ca.DM(fixed))
    for k, index in enumerate(varying):
        full[index] = symbols[k]
    storage = system.dynamic_function(full, frequency)[0]
    return ca.Function("storage", [ca.vertcat(symbols, frequency)], [storage])


def _frequencies(eigenvalues: np.ndarray) -> np.ndarray:
    return np.sqrt(np.clip(eigenvalues, 0.0, None)) / TWO_PI


def batch_dynamic_modes(
    system: System, parameters: np.ndarray, varying: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Frequencies (N, n), ascending, and mass-normalized shapes (N, n, n) as columns, of the
    designs in the rows of `parameters` (`varying`: the columns that differ between them)."""
    count, n = len(parameters), system.size
    chosen = tuple(int(i) for i in varying)
    quasi = system.reduced(chosen, parameters[0], ("M", "K"))
    mass, stiffness = batch_evaluate(quasi, parameters[:, varying])
    inverse = np.linalg.inv(np.linalg.cholesky(mass))
    eigenvalues, vectors = np.linalg.eigh(inverse @ stiffness @ inverse.transpose(0, 2, 1))
    shapes = inverse.transpose(0, 2, 1) @ vectors
    storage = storage_function(system, parameters[0], chosen)
    program = instructions(storage)
    fixed = system.problem.modal_frequency_hz
    if fixed is not None:
        inputs = np.column_stack([parameters[:, varying], np.full(count, float(fixed))])
        (real,) = batch_evaluate(storage, inputs, program)
        eigenvalues, vectors = np.linalg.eigh(inverse @ real @ inverse.transpose(0, 2, 1))
        return _frequencies(eigenvalues), inverse.transpose(0, 2, 1) @ vectors
    state = _iterate(storage, program, parameters[:, varying], mass, inverse, eigenvalues, shapes)
    frequencies, shapes, done = state
    frequencies, shapes = frequencies.reshape(count, n), shapes.reshape(count, n, n)
    done = done.reshape(count, n) & ~_taken_twice(mass, frequencies, shapes)
    order = np.argsort(frequencies, axis=1, kind="stable")
    frequencies = np.take_along_axis(frequencies, order, axis=1)
    shapes = np.take_along_axis(shapes, order[:, :, None], axis=1).transpose(0, 2, 1)
    done = np.take_along_axis(done, order, axis=1)
    for s in np.flatnonzero(~done.all(axis=1)):  # rare: the scan and recovery of one design
        alone = own_frequency_modes(system, parameters[s])
        frequencies[s], shapes[s] = _frequencies(alone.eigenvalues), alone.shapes
        done[s] = True
        done[s, list(alone.evaluation.unconverged)] = False
    frequencies[~done] = np.nan
    shapes[np.broadcast_to(~done[:, None, :], shapes.shape)] = np.nan
    return frequencies, shapes


def _iterate(storage, program, inputs, mass, inverse, eigenvalues, shapes):
    """The fixed-point iteration of every (design, mode) pair; returns the images, the shapes
    as rows (pair, n) and which pairs converged."""
    count, n = eigenvalues.shape
    design = np.repeat(np.arange(count), n)  # pair -> its design
    f = _frequencies(eigenvalues).ravel()
    last_shape = shapes.transpose(0, 2, 1).reshape(count * n, n)  # the pair's shape, a row
    image, residual = f.copy(), np.full(f.size, np.inf)
    done, secant = np.zeros(f.size, bool), np.zeros(f.size, bool)
    last_f, last_r = np.full(f.size, np.nan), np.full(f.size, np.nan)
    for _ in range(MAX_ITERATIONS):
        active = np.flatnonzero(~done)
        owners = design[active]
        (real,) = batch_evaluate(storage, np.column_stack([inputs[owners], f[active]]), program)
        back = inverse[owners]
        values, vectors = np.linalg.eigh(back @ real @ back.transpose(0, 2, 1))
        stack = back.transpose(0, 2, 1) @ vectors  # (A, n, columns)
        momentum = np.einsum("ak,akl->al", last_shape[active], mass[owners])
        picked = np.argmax(np.einsum("al,alc->ac", momentum, stack) ** 2, axis=1)
        rows = np.arange(len(active))
        image[active] = _frequencies(values[rows, picked])
        last_shape[active] = stack[rows, :, picked]
        r = image - f
        residual[active] = np.abs(r[active])
        done |= residual <= TOLERANCE * np.maximum(1.0, f)
        if done.all():
            break
        secant |= ~done & (residual > SLOW * np.abs(last_r))
        following = image.copy()
        with np.errstate(divide="ignore", invalid="ignore"):
            jump = f - r * (f - last_f) / (r - last_r)
        usable = secant & np.isfinite(jump) & (f > 0)
        following[usable] = np.clip(jump[usable], 0.5 * f[usable], 2 * f[usable])
        last_f, last_r = f.copy(), r
        f = np.where(done, f, following)
    return image, last_shape, done


def _taken_twice(mass: np.ndarray, frequencies: np.ndarray, shapes: np.ndarray) -> np.ndarray:
    """(N, n): the modes whose fixed point an earlier mode of their design reached (the same
    frequency and shape), as `dynamic_modes._taken_twice` marks them."""
    columns = shapes.transpose(0, 2, 1)  # (N, n, modes): the rows were the pairs' shapes
    mac = np.einsum("skj,skl,sli->sji", columns, mass, columns) ** 2
    close = np.abs(frequencies[:, :, None] - frequencies[:, None, :]) <= TOLERANCE * np.maximum(
        1.0, frequencies[:, :, None]
    )
    same = np.triu((mac > SAME_SHAPE_MAC) & close, k=1)
    return same.any(axis=1)
