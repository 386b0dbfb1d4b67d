"""Derivatives of the NLP along its eigen-residual manifold, and the numeric quantities they
should be the derivatives of: what the finite-difference tests compare."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from builders import implicit_jacobian
from kkt import numeric_f1_and_frequencies as numeric


def implicit_derivatives(prepared, design):
    """dF1/dx and df/dx of the powertrain's modes along the eigen-residual manifold, from
    CasADi's Jacobians."""
    m = len(prepared.tracking)

    def f1_and_frequencies(nlp):
        outputs = nlp.template.outputs
        f1 = outputs(nlp.x, ca.SX(0, 1))[outputs.index_out("decoupling_F1")]
        return ca.vertcat(f1, nlp.x[nlp.template.variables["frequencies"]])

    jacobian = implicit_jacobian(prepared, design, f1_and_frequencies)
    return jacobian[0], jacobian[1 : 1 + m]


def design_point(prepared, seed: int | None) -> np.ndarray:
    """The initial design (seed None) or a seeded random one inside the bounds."""
    space = prepared.space
    if seed is None:
        return space.normalized(space.initial)
    return np.random.default_rng(seed).uniform(0.2, 0.8, space.size)


def assert_derivatives_match(prepared, design, variables, step: float = 1e-6) -> np.ndarray:
    """dF1/dx and df/dx of the chosen design variables against central differences of the
    numeric analysis; returns the gradient."""
    gradient, frequency_jacobian = implicit_derivatives(prepared, design)
    for k in variables:
        e = np.zeros(design.size)
        e[k] = step
        (f1_plus, freq_plus), (f1_minus, freq_minus) = (
            numeric(prepared, design + e),
            numeric(prepared, design - e),
        )
        assert gradient[k] == pytest.approx((f1_plus - f1_minus) / (2 * step), abs=2e-6)
        np.testing.assert_allclose(
            frequency_jacobian[:, k], (freq_plus - freq_minus) / (2 * step), atol=2e-5
        )
    return gradient
