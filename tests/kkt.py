"""An optimality check independent of the NLP: the KKT conditions by finite differences of
the numeric modal analysis (no NLP variable, no CasADi derivative)."""

from __future__ import annotations

import numpy as np
from scipy.optimize import nnls

from mountopt.analysis.modal import analyse, body_modes
from mountopt.criteria import Band, Separation

STEP = 1e-6


def numeric_f1_and_frequencies(prepared, design):
    """F1 and the tracked frequencies from the numeric modal analysis alone (no clipping to
    the bounds, so that central differences work on a bound)."""
    system, space = prepared.system, prepared.space
    result = analyse(system, space.parameters(design, system.parameters.nominal))
    modes = {m.direction: m for m in body_modes(result, prepared.problem.powertrain)}
    tracked = [modes[d] for d in prepared.tracking.directions]
    return len(tracked) - sum(m.decoupling for m in tracked), np.array(
        [m.frequency_hz for m in tracked]
    )


def active_constraint_gradients(prepared, design, frequencies, step=STEP):
    """Gradients of the active inequalities c(x) >= 0 (bounds, band, separation)."""
    settings = prepared.settings
    size = design.size
    jacobian = np.zeros((len(frequencies), size))
    for k in range(size):
        e = np.zeros(size)
        e[k] = step
        plus = numeric_f1_and_frequencies(prepared, design + e)[1]
        minus = numeric_f1_and_frequencies(prepared, design - e)[1]
        jacobian[:, k] = (plus - minus) / (2 * step)
    columns = []
    for k in range(size):
        if design[k] < 1e-5:
            columns.append(np.eye(size)[k])
        elif design[k] > 1 - 1e-5:
            columns.append(-np.eye(size)[k])
    band, separation = settings.criterion(Band), settings.criterion(Separation)
    low, high = band.lower_hz, band.upper_hz
    for j, f in enumerate(frequencies):
        if f < low + 1e-6:
            columns.append(jacobian[j])
        if f > high - 1e-6:
            columns.append(-jacobian[j])
    for a, b in separation.pairs(prepared.setup):
        if frequencies[b] - frequencies[a] < separation.min_hz + 1e-6:
            columns.append(jacobian[b] - jacobian[a])
    return np.array(columns).T


def kkt_residual(prepared, solution) -> tuple[float, int]:
    """Stationarity at a solution with non-negative multipliers of its active constraints (in
    the order of `prepared`, whose separation pairs it solved): the least-squares residual
    relative to the gradient's norm, and how many constraints are active."""
    design = prepared.space.normalized(solution.design_values)
    frequencies = np.array([m.frequency_hz for m in solution.optimal.modes])
    gradient = np.array(
        [
            (
                numeric_f1_and_frequencies(prepared, design + STEP * e)[0]
                - numeric_f1_and_frequencies(prepared, design - STEP * e)[0]
            )
            / (2 * STEP)
            for e in np.eye(design.size)
        ]
    )
    active = active_constraint_gradients(prepared, design, frequencies)
    _, residual = nnls(active, gradient)  # multipliers >= 0 by construction
    return residual / np.linalg.norm(gradient), active.shape[1]
