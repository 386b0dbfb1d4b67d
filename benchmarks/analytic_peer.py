"""The strong peer: what a skilled engineer without CasADi would write.

A reduced-space SciPy SLSQP over the normalized design `x in [0, 1]^n` alone, on the same
problem as mountopt's NLP (the tracked directions, rows and separation neighbours of
`prepared.tracking`, the separation pairs of `Separation.pairs`, the band of `Band`):

    minimize F1 = m - sum_j E_j  s.t.  lo <= f_j <= hi,  f_b - f_a >= s  (neighbours a, b).

Everything at solve time is hand-written numpy, with no CasADi:

- M is built by hand once (it does not depend on the design) and factorized once, M = L L';
  every evaluation assembles `K = sum_i A_i' T_i' diag(k_i) T_i A_i` by hand and runs one
  `numpy.linalg.eigh` of `L^-1 K L^-T`, which gives mass-normalized shapes.
- dK/dp by hand: `dK/dk_iu = A_i' t_u t_u' A_i` (t_u the mount's local axis u), and for a
  position, `dK/dr_ic = dA' G A + A' G dA` with `G = T' diag(k) T` and the constant
  `dA = dA_i/dr_ic` (`HandModel` writes both in the element's own axes, `W_i = T_i A_i`).
- Analytic sensitivities (dM/dp = 0): `df_j = phi_j' dK phi_j / (8 pi^2 f_j)`; the modal
  expansion over all modes, exact here, `dphi_j = sum_{i != j} phi_i (phi_i' dK phi_j) /
  (lambda_j - lambda_i)`; and with `E_rj = phi_rj (M phi_j)_r`,
  `dE_rj = dphi_rj (M phi_j)_r + phi_rj (M dphi_j)_r`.
- Modes are followed by the max-MAC assignment to the tracked shapes at the last gradient
  point; at the start, mountopt's labelling rule (`modal.assign`) picks them, as `prepare` does.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from baselines import BaselineRun, baseline_run
from scipy.optimize import Bounds, linear_sum_assignment, minimize

from mountopt.analysis.modal import assign
from mountopt.criteria import Band, BodyResponse, Separation
from mountopt.optimize import Prepared
from mountopt.problem import AXES, GROUND, INERTIA_KEYS, LOCAL_AXES

FTOL = 1e-9
MAX_ITERATIONS = 200
EIGHT_PI2 = 8 * np.pi**2
POSITION, STIFFNESS, NO_STIFFNESS = 0, 1, 2  # what a design variable sets
Gradients = tuple[np.ndarray, np.ndarray, np.ndarray]  # dF1/dx (n,), df/dx, dE/dx (m, n)
Eigen = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]  # lambda, phi, M phi, values


def cross_block(u: np.ndarray) -> np.ndarray:
    """`-[u]x`, the rotation block of `P(u) = [I3 | -[u]x]`, for u of shape (..., 3)."""
    ux, uy, uz = u[..., 0], u[..., 1], u[..., 2]
    zero = np.zeros_like(ux)
    return np.stack(
        [
            np.stack([zero, uz, -uy], axis=-1),
            np.stack([-uz, zero, ux], axis=-1),
            np.stack([uy, -ux, zero], axis=-1),
        ],
        axis=-2,
    )


class HandModel:
    """M, K and dK/dp of a prepared problem, written out in numpy from the problem's numbers.

    An element's deflection along its own axes is `W_i q` with `W_i = T_i A_i`, and A_i is
    affine in the element's position r_i: each moving end adds `sign * P(r_i - cg)` at its
    body's columns, and `P(r - cg) = [I3 | -[r]x + [cg]x]`. So `W_i = W0_i + sum_c r_ic S_ic`
    with constant W0 and S, `K = sum_i W_i' diag(k_i) W_i`, `dK/dk_iu = w_iu' w_iu` (w_iu the
    row u of W_i) and `dK/dr_ic = S_ic' diag(k_i) W_i + W_i' diag(k_i) S_ic`.
    """

    def __init__(self, prepared: Prepared):
        problem, system = prepared.problem, prepared.system
        value = dict(zip(system.parameters.names, system.parameters.nominal, strict=True))
        bodies = problem.body_names
        free = np.asarray(system.free_indices)
        size = 6 * len(bodies)

        mass = np.zeros((size, size))
        for b, name in enumerate(bodies):
            xx, yy, zz, xy, xz, yz = (value[f"bodies.{name}.inertia.{k}"] for k in INERTIA_KEYS)
            mass[6 * b : 6 * b + 3, 6 * b : 6 * b + 3] = value[f"bodies.{name}.mass"] * np.eye(3)
            mass[6 * b + 3 : 6 * b + 6, 6 * b + 3 : 6 * b + 6] = [
                [xx, -xy, -xz],
                [-xy, yy, -yz],
                [-xz, -yz, zz],
            ]
        self.mass = mass[np.ix_(free, free)]

        mounts = [m.name for m in problem.mounts]
        self.positions = np.array(
            [[value[f"mounts.{m}.position.{a}"] for a in AXES] for m in mounts]
        )
        self.stiffness = np.array(
            [[value[f"mounts.{m}.stiffness.{u}"] for u in LOCAL_AXES] for m in mounts]
        )
        rotation = np.array(  # rows: the local axes u, v, w in vehicle coordinates
            [
                [[value[f"mounts.{m}.rotation.{u}.{a}"] for a in AXES] for u in LOCAL_AXES]
                for m in mounts
            ]
        )
        self.rotation = rotation

        constant = np.zeros((len(mounts), 3, size))  # A_i at r_i = 0
        slope = np.zeros((len(mounts), 3, 3, size))  # dA_i/dr_ic: [mount, c, row, column]
        for i, mount in enumerate(problem.mounts):
            for sign, body in zip((1.0, -1.0), mount.connects, strict=True):
                if body == GROUND:
                    continue
                start = 6 * bodies.index(body)
                cg = np.array([value[f"bodies.{body}.cg.{a}"] for a in AXES])
                constant[i, :, start : start + 3] += sign * np.eye(3)
                constant[i, :, start + 3 : start + 6] -= sign * cross_block(cg)
                slope[i, :, :, start + 3 : start + 6] += sign * cross_block(np.eye(3))
        self.local_constant = rotation @ constant[..., free]  # W0: (mounts, 3 axes, n)
        self.local_slope = np.einsum("mua,mcan->mcun", rotation, slope[..., free])  # S

        self.kind, self.mount, self.component = self._variables(prepared.space.names, mounts)

    @staticmethod
    def _variables(
        names: Sequence[str], mounts: list[str]
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Each design parameter's kind, mount and component (the peer designs mounts only)."""
        kinds, owners, components = [], [], []
        for name in names:
            head, mount, field, *rest = name.split(".")
            if head != "mounts" or field not in ("position", "stiffness", "loss_factor"):
                raise ValueError(f"{name}: the peer designs mount positions and stiffnesses only")
            kind = {"position": POSITION, "stiffness": STIFFNESS}.get(field, NO_STIFFNESS)
            axes = AXES if kind == POSITION else LOCAL_AXES
            kinds.append(kind)
            owners.append(mounts.index(mount))
            components.append(axes.index(rest[0]) if kind != NO_STIFFNESS else 0)
        return np.array(kinds), np.array(owners), np.array(components)

    def deflections(self, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """W_i (mounts, 3, n) and k_i (mounts, 3) at the design parameter values (SI)."""
        positions, stiffness = self.positions.copy(), self.stiffness.copy()
        at = self.kind == POSITION
        positions[self.mount[at], self.component[at]] = values[at]
        at = self.kind == STIFFNESS
        stiffness[self.mount[at], self.component[at]] = values[at]
        local = self.local_constant + np.einsum("mc,mcun->mun", positions, self.local_slope)
        return local, stiffness

    def stiffness_matrix(self, values: np.ndarray) -> np.ndarray:
        local, stiffness = self.deflections(values)
        rows = local.reshape(-1, local.shape[-1])
        return rows.T @ (stiffness.reshape(-1, 1) * rows)

    def stiffness_derivatives(self, values: np.ndarray) -> np.ndarray:
        """dK/dp of every design parameter (SI), a (parameters, n, n) stack."""
        local, stiffness = self.deflections(values)
        n = local.shape[-1]
        result = np.zeros((len(self.kind), n, n))
        at = np.flatnonzero(self.kind == STIFFNESS)
        if at.size:
            w = local[self.mount[at], self.component[at]]  # (p, n)
            result[at] = w[:, :, None] * w[:, None, :]
        at = np.flatnonzero(self.kind == POSITION)
        if at.size:
            owner = self.mount[at]
            slope = self.local_slope[owner, self.component[at]]  # (p, 3, n)
            half = (slope * stiffness[owner][:, :, None]).transpose(0, 2, 1) @ local[owner]
            result[at] = half + half.transpose(0, 2, 1)
        return result


@dataclass(frozen=True)
class Analysis:
    """One eigen-analysis: every mode, and which mode each tracked slot follows."""

    eigenvalues: np.ndarray  # (n,)
    shapes: np.ndarray  # (n, n), mass-normalized columns
    momentum: np.ndarray  # M @ shapes
    modes: np.ndarray  # (m,) the mode of each tracked slot
    values: np.ndarray  # the design parameters (SI)

    @property
    def frequencies(self) -> np.ndarray:
        return np.sqrt(np.clip(self.eigenvalues[self.modes], 0.0, None)) / (2 * np.pi)


class AnalyticModel:
    """Normalized design -> F1, the tracked frequencies and rates, with analytic gradients."""

    def __init__(self, prepared: Prepared):
        settings = prepared.settings
        response = settings.criterion(BodyResponse)
        if response is not None and response.in_nlp:
            raise ValueError("the peer minimizes F1 alone; the problem weights F2")
        self.space = prepared.space
        self.hand = HandModel(prepared)
        self.mass = self.hand.mass
        self.back = np.linalg.inv(np.linalg.cholesky(self.mass)).T  # L^-T: y -> phi
        tracking = prepared.tracking
        self.rows = np.array(tracking.rows)
        separation, band = settings.criterion(Separation), settings.criterion(Band)
        self.neighbours = separation.pairs(prepared.setup) if separation else ()
        self._below = [a for a, _ in self.neighbours]  # f_b - f_a >= separation
        self._above = [b for _, b in self.neighbours]
        self.band = (band.lower_hz, band.upper_hz) if band else None
        self.separation = separation.min_hz if separation else None
        self.evaluations = 0  # eigen-analyses
        self.gradient_evaluations = 0
        self._last_gradient: tuple[bytes, Gradients] | None = None
        self.x0 = self.space.normalized(self.space.initial)
        eigen = self._eigen(self.x0)
        self.reference = self._energy_rule(eigen)
        self._last: tuple[bytes, Analysis] = (self.x0.tobytes(), self._follow(eigen))

    def _eigen(self, x: np.ndarray) -> Eigen:
        """One hand-built K and one eigh: every mode, mass-normalized."""
        self.evaluations += 1
        values = self.space.values(np.clip(x, 0.0, 1.0))
        stiffness = self.hand.stiffness_matrix(values)
        eigenvalues, vectors = np.linalg.eigh(self.back.T @ stiffness @ self.back)
        shapes = self.back @ vectors
        return eigenvalues, shapes, self.mass @ shapes, values

    def _energy_rule(self, eigen: Eigen) -> np.ndarray:
        """The tracked shapes at the start, by mountopt's rule (`modal.assign`: each tracked
        DOF row gets one mode, the summed energy fractions as large as possible)."""
        _, shapes, momentum, _ = eigen
        energy = shapes[self.rows] * momentum[self.rows]
        return shapes[:, assign(energy)]

    def analysis(self, x: np.ndarray) -> Analysis:
        x = np.asarray(x, float)
        key = x.tobytes()
        if self._last[0] != key:
            self._last = (key, self._follow(self._eigen(x)))
        return self._last[1]

    def _follow(self, eigen: Eigen) -> Analysis:
        """Each slot takes its mode by the max-MAC assignment to the reference shapes."""
        eigenvalues, shapes, momentum, values = eigen
        mac = (self.reference.T @ momentum) ** 2  # (slots, modes): mass-normalized shapes
        _, modes = linear_sum_assignment(mac, maximize=True)
        return Analysis(eigenvalues, shapes, momentum, modes, values)

    def evaluate(self, x: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        """F1, the tracked frequencies (Hz) and rates E_j, slot by slot."""
        a = self.analysis(x)
        rates = a.shapes[self.rows, a.modes] * a.momentum[self.rows, a.modes]
        return float(len(rates) - rates.sum()), a.frequencies, rates

    def gradients(self, x: np.ndarray) -> Gradients:
        """dF1/dx (n,), df_j/dx (m, n) and dE_j/dx (m, n); the point becomes the reference
        the modes are followed from."""
        x = np.asarray(x, float)
        key = x.tobytes()
        if self._last_gradient is not None and self._last_gradient[0] == key:
            return self._last_gradient[1]
        self.gradient_evaluations += 1
        a = self.analysis(x)
        shapes, momentum, modes, rows = a.shapes, a.momentum, a.modes, self.rows
        derivatives = self.hand.stiffness_derivatives(a.values)  # (p, n, n), SI
        # projected[p, i, j] = phi_i' dK_p phi_(mode j)
        projected = shapes.T @ (derivatives @ shapes[:, modes])
        slots = np.arange(len(modes))
        frequencies = a.frequencies
        d_frequency = projected[:, modes, slots] / (EIGHT_PI2 * frequencies)
        spacing = a.eigenvalues[modes][None, :] - a.eigenvalues[:, None]  # lambda_j - lambda_i
        spacing[modes, slots] = np.inf  # no phi_j component (dM = 0)
        coefficients = projected / spacing  # dphi_j = shapes @ coefficients[p, :, j]
        d_shape_row = np.einsum("jn,pnj->pj", shapes[rows], coefficients)
        d_momentum_row = np.einsum("jn,pnj->pj", momentum[rows], coefficients)
        d_rate = d_shape_row * momentum[rows, modes] + shapes[rows, modes] * d_momentum_row
        span = self.space.span[:, None]
        result: Gradients = (
            -(d_rate * span).sum(axis=1),
            (d_frequency * span).T,
            (d_rate * span).T,
        )
        self.reference = shapes[:, modes]
        self._last_gradient = (key, result)
        return result

    # --- constraints, as SLSQP's `slack >= 0` ------------------------------------------------

    def _slack_rows(self, frequencies: np.ndarray) -> list[np.ndarray]:
        rows = []
        if self.band is not None:
            low, high = self.band
            rows += [frequencies - low, high - frequencies]
        if self.separation is not None and self.neighbours:
            rows.append(frequencies[self._above] - frequencies[self._below] - self.separation)
        return rows

    def slack(self, x: np.ndarray) -> np.ndarray:
        rows = self._slack_rows(self.evaluate(x)[1])
        return np.concatenate(rows) if rows else np.zeros(0)

    def slack_jacobian(self, x: np.ndarray) -> np.ndarray:
        d_frequency = self.gradients(x)[1]
        rows = []
        if self.band is not None:
            rows += [d_frequency, -d_frequency]
        if self.separation is not None and self.neighbours:
            rows.append(d_frequency[self._above] - d_frequency[self._below])
        return np.concatenate(rows) if rows else np.zeros((0, len(x)))


def run_slsqp(
    model: AnalyticModel, ftol: float = FTOL, max_iterations: int = MAX_ITERATIONS
) -> BaselineRun:
    """SciPy SLSQP on the model from the problem's initial design."""
    result = minimize(
        lambda x: model.evaluate(x)[0],
        model.x0,
        jac=lambda x: model.gradients(x)[0],
        method="SLSQP",
        bounds=Bounds(0.0, 1.0),
        constraints=[{"type": "ineq", "fun": model.slack, "jac": model.slack_jacobian}],
        options={"maxiter": max_iterations, "ftol": ftol},
    )
    return baseline_run(result, model)


def analytic_slsqp(
    prepared: Prepared, ftol: float = FTOL, max_iterations: int = MAX_ITERATIONS
) -> BaselineRun:
    """The strong peer, build (the hand model) and solve."""
    return run_slsqp(AnalyticModel(prepared), ftol, max_iterations)
