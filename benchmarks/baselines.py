"""The tools an engineer would otherwise use, on the same problem as mountopt.

- `slsqp_fd`: the Isight/NLPQL workflow, emulated. SciPy SLSQP over the same normalized
  design, with the objective F1 and the constraints (band, separation) computed from a
  numeric eigen-analysis of the same model, and forward finite-difference gradients at
  Isight's documented defaults: 0.1 % relative step, at most 40 iterations, termination
  accuracy 1e-6.
- `evolution`: SciPy's differential evolution with the same constraints as a
  NonlinearConstraint, as the open-source PMS tool we know of does.

Both call `ModalModel`, the "simulation" of the workflow: one numeric modal analysis per
distinct design, from which the objective and every constraint are read (as Isight reads all
of a simulation's outputs from one run). It is made as cheap as we could: M and K from the
CasADi function reduced to the design parameters, then `scipy.linalg.eigh`, the energy
distribution and mountopt's own rule (`batch_body_modes`) to find each direction's mode.
"""

from __future__ import annotations

import time
import warnings
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np
import scipy.linalg
from scipy.optimize import (
    Bounds,
    NonlinearConstraint,
    differential_evolution,
    linear_sum_assignment,
    minimize,
)

from mountopt.analysis.modal import BatchModes, batch_analysis, batch_body_modes
from mountopt.criteria import Band, Separation
from mountopt.optimize import Prepared

RELATIVE_STEP = 1e-3  # Isight: forward differences, 0.1 % relative step
NLPQL_MAX_ITERATIONS = 40
NLPQL_ACCURACY = 1e-6
CACHE_SIZE = 4096


class ModalModel:
    """Normalized design -> (F1, tracked frequencies in Hz), counting the analyses it runs."""

    def __init__(self, prepared: Prepared):
        self.prepared = prepared
        system, space = prepared.system, prepared.space
        self.system, self.space = system, space
        self.nominal = system.parameters.nominal
        indices = tuple(int(i) for i in space.indices)
        self.function = system.reduced(indices, self.nominal)
        tracking = prepared.tracking
        self.body = tracking.body
        labels = system.dof_labels
        self.rows = [k for k, lab in enumerate(labels) if lab.split(".")[0] == self.body]
        body_directions = [labels[k].split(".")[1] for k in self.rows]
        self.columns = [body_directions.index(d) for d in tracking.directions]
        separation = prepared.settings.criterion(Separation)
        self.neighbours = separation.pairs(prepared.setup) if separation else ()
        settings = prepared.settings
        band = settings.criterion(Band)
        self.band = (band.lower_hz, band.upper_hz) if band else None
        self.separation = separation.min_hz if separation else None
        self.evaluations = 0
        self._cache: OrderedDict[bytes, np.ndarray] = OrderedDict()

    # --- the simulation ---------------------------------------------------------------------

    def _analyse_one(self, x: np.ndarray) -> np.ndarray:
        """The same rule as `batch_body_modes`, written out for one design: the k modes with
        most energy in the body, each taking its dominant direction (an assignment if two
        would share one)."""
        mass, stiffness = (m.full() for m in self.function(self.space.values(x)))
        eigenvalues, shapes = scipy.linalg.eigh(stiffness, mass, check_finite=False)
        energy = shapes[self.rows] * (mass @ shapes)[self.rows]  # eigh's shapes: phi' M phi = 1
        k = len(self.rows)
        candidates = np.sort(np.argsort(-energy.sum(axis=0), kind="stable")[:k])
        chosen = energy[:, candidates]  # (directions, modes)
        direction_of = np.argmax(chosen, axis=0)
        if len(set(direction_of.tolist())) < k:
            assigned_rows, assigned_cols = linear_sum_assignment(chosen, maximize=True)
            direction_of[assigned_cols] = assigned_rows
        frequencies, rates = np.empty(k), np.empty(k)
        frequencies[direction_of] = np.sqrt(np.clip(eigenvalues[candidates], 0.0, None))
        rates[direction_of] = chosen[direction_of, np.arange(k)]
        frequencies, rates = frequencies[self.columns] / (2 * np.pi), rates[self.columns]
        return np.r_[len(self.columns) - rates.sum(), frequencies]

    def _analyse_many(self, designs: np.ndarray) -> np.ndarray:
        parameters = np.tile(self.nominal, (len(designs), 1))
        parameters[:, self.space.indices] = self.space.lower + designs * self.space.span
        return self._responses(batch_analysis(self.system, parameters))

    def _responses(self, batch: BatchModes) -> np.ndarray:
        _, frequencies, rates = batch_body_modes(batch, self.body)
        frequencies, rates = frequencies[:, self.columns], rates[:, self.columns]
        f1 = len(self.columns) - rates.sum(axis=1)
        return np.column_stack([f1, frequencies])

    def _remember(self, key: bytes, value: np.ndarray) -> None:
        self._cache[key] = value
        if len(self._cache) > CACHE_SIZE:
            self._cache.popitem(last=False)

    def evaluate(self, x: np.ndarray) -> np.ndarray:
        """[F1, f_1 .. f_m] of one design, inside the bounds (as a workflow never leaves them)."""
        x = np.clip(np.asarray(x, float), 0.0, 1.0)
        key = x.tobytes()
        if key not in self._cache:
            self.evaluations += 1
            self._remember(key, self._analyse_one(x))
        return self._cache[key]

    def evaluate_many(self, designs: np.ndarray) -> np.ndarray:
        """Rows of `evaluate` for the rows of `designs`, the new ones in one batched analysis."""
        designs = np.clip(np.atleast_2d(np.asarray(designs, float)), 0.0, 1.0)
        if not len(designs):  # SciPy asks for the energies of no member when none is feasible
            return np.empty((0, 1 + len(self.columns)))
        keys = [row.tobytes() for row in designs]
        missing = [k for k, key in enumerate(keys) if key not in self._cache]
        if missing:
            self.evaluations += len(missing)
            for k, value in zip(missing, self._analyse_many(designs[missing]), strict=True):
                self._remember(keys[k], value)
        return np.array([self._cache[key] for key in keys])

    # --- objective and constraints ----------------------------------------------------------

    def constraint_values(self, responses: np.ndarray) -> np.ndarray:
        """The tracked frequencies, then f_b - f_a for each neighbour pair (columns)."""
        frequencies = responses[..., 1:]
        gaps = [frequencies[..., b] - frequencies[..., a] for a, b in self.neighbours]
        return np.concatenate([frequencies, np.stack(gaps, axis=-1)], axis=-1)

    def constraint_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        m, pairs = len(self.columns), len(self.neighbours)
        low, high = self.band if self.band else (-np.inf, np.inf)
        separation = -np.inf if self.separation is None else self.separation
        lower = np.r_[np.full(m, low), np.full(pairs, separation)]
        upper = np.r_[np.full(m, high), np.full(pairs, np.inf)]
        return lower, upper

    def slack(self, responses: np.ndarray) -> np.ndarray:
        """Every finite constraint as `slack >= 0` (SLSQP's form)."""
        values = self.constraint_values(responses)
        lower, upper = self.constraint_bounds()
        low, high = np.isfinite(lower), np.isfinite(upper)
        return np.concatenate([values[..., low] - lower[low], upper[high] - values[..., high]])


def forward_differences(model: ModalModel, x: np.ndarray) -> np.ndarray:
    """d[F1, slacks]/dx by forward differences, h = 0.1 % of max(1, |x|) (backward at the
    upper bound, so that no evaluation leaves the box)."""
    base = model.evaluate(x)
    rows = np.r_[base[:1], model.slack(base)]
    jacobian = np.empty((len(rows), len(x)))
    for i in range(len(x)):
        step = RELATIVE_STEP * max(1.0, abs(x[i]))
        if x[i] + step > 1.0:
            step = -step
        shifted = x.copy()
        shifted[i] += step
        value = model.evaluate(shifted)
        jacobian[:, i] = (np.r_[value[:1], model.slack(value)] - rows) / step
    return jacobian


@dataclass(frozen=True)
class BaselineRun:
    design: np.ndarray  # normalized
    evaluations: int  # model evaluations (numeric modal analyses)
    iterations: int
    message: str
    success: bool


def slsqp_fd(
    prepared: Prepared,
    max_iterations: int = NLPQL_MAX_ITERATIONS,
    accuracy: float = NLPQL_ACCURACY,
) -> BaselineRun:
    """The emulated Isight/NLPQL workflow from the problem's initial design."""
    model = ModalModel(prepared)
    x0 = prepared.space.normalized(prepared.space.initial)
    gradients: dict[bytes, np.ndarray] = {}

    def jacobian(x: np.ndarray) -> np.ndarray:
        key = x.tobytes()
        if key not in gradients:
            gradients.clear()
            gradients[key] = forward_differences(model, x)
        return gradients[key]

    result = minimize(
        lambda x: float(model.evaluate(x)[0]),
        x0,
        jac=lambda x: jacobian(x)[0],
        method="SLSQP",
        bounds=Bounds(0.0, 1.0),
        constraints=[
            {
                "type": "ineq",
                "fun": lambda x: model.slack(model.evaluate(x)),
                "jac": lambda x: jacobian(x)[1:],
            }
        ],
        options={"maxiter": max_iterations, "ftol": accuracy},
    )
    return baseline_run(result, model)


def baseline_run(result, model) -> BaselineRun:
    """A SciPy result as a BaselineRun; `model` counts its evaluations."""
    return BaselineRun(
        np.asarray(result.x),
        model.evaluations,
        int(result.nit),
        str(result.message),
        result.success,
    )


def evolution(
    prepared: Prepared,
    max_generations: int,
    population: int,
    seed: int = 0,
    vectorized: bool = False,
    time_limit: float | None = None,
) -> BaselineRun:
    """SciPy differential evolution over the normalized box with the constraints as a
    NonlinearConstraint; no polishing (the heuristic alone) and no convergence test, so the
    budget is fixed: `max_generations` generations of `population` * variables members.

    `vectorized` evaluates each generation in one batched modal analysis
    (`modal.batch_analysis`); it needs SciPy's deferred updating, where the scalar run uses
    the default immediate one. `time_limit` (s) stops it after the generation that passes
    it (to compare methods at an equal time)."""
    model = ModalModel(prepared)
    start = time.perf_counter()

    def out_of_time(intermediate_result) -> bool:
        return time_limit is not None and time.perf_counter() - start > time_limit

    lower, upper = model.constraint_bounds()
    if vectorized:

        def objective(x: np.ndarray) -> np.ndarray:
            return model.evaluate_many(x.T)[:, 0]

        def constraints(x: np.ndarray) -> np.ndarray:
            return model.constraint_values(model.evaluate_many(x.T)).T

    else:

        def objective(x: np.ndarray) -> np.ndarray:
            return float(model.evaluate(x)[0])

        def constraints(x: np.ndarray) -> np.ndarray:
            return model.constraint_values(model.evaluate(x))

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        result = differential_evolution(
            objective,
            bounds=[(0.0, 1.0)] * prepared.space.size,
            constraints=NonlinearConstraint(constraints, lower, upper),
            maxiter=max_generations,
            popsize=population,
            rng=seed,
            polish=False,
            tol=0.0,  # no early stop: a fixed budget of (generations + 1) * members
            vectorized=vectorized,
            updating="deferred" if vectorized else "immediate",
            callback=out_of_time,
        )
    return baseline_run(result, model)
