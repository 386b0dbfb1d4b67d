"""The reduced-space transcription: its derivatives against independent ones, its mode
tracking, and its errors.

The solver sees f, g and the derivative Functions the template hands it (`solver_options`).
Their gradients and Jacobians are checked against central differences of the numeric modal
analysis (which shares no code with them) or of f and g; the exact Hessian, assembled from the
eigen-residuals' block structure, against central differences of the checked gradient; the
elements' closed-form dK against CasADi's derivative of the element function.
"""

from __future__ import annotations

from dataclasses import replace

import casadi as ca
import numpy as np
import pytest
from builders import with_response_weight
from kkt import numeric_f1_and_frequencies as numeric

from mountopt.errors import InputError
from mountopt.optimize import prepare, solve
from mountopt.problem import DesignVariable
from mountopt.synthetic import decoupling_problem


@pytest.fixture(scope="module")
def reduced(oem):
    return prepare(oem, transcription="reduced")


@pytest.fixture(scope="module")
def rotated():
    """A random 12-DOF system with randomly rotated mounts (no exact zeros in T)."""
    return prepare(decoupling_problem(seed=7), transcription="reduced")


class Derivatives:
    """The functions the solver gets, at (x, p0) of a prepared reduced NLP."""

    def __init__(self, prepared):
        self.nlp = nlp = prepared.transcription.nlp
        functions = nlp.template.options("ipopt", {})
        self.sqp = nlp.template.options("sqpmethod", {})
        self.fg = ca.Function("fg", [nlp.x, nlp.p], [nlp.f, nlp.g])
        self.grad_f, self.jac_g = functions["grad_f"], functions["jac_g"]
        self.upper = functions["hess_lag"]  # IPOPT's: the exact Hessian's upper triangle
        nlp.template.begin(nlp.p0)

    def values(self, x):
        f, g = self.fg(x, self.nlp.p0)
        return float(f), np.array(g).ravel()

    def gradient(self, x):
        return np.array(self.grad_f(x, self.nlp.p0)[1]).ravel()

    def jacobian(self, x):
        return np.array(self.jac_g(x, self.nlp.p0)[1])

    def hessian(self, x, sigma, lam):
        upper = np.array(self.upper(x, self.nlp.p0, sigma, lam))
        return upper + np.triu(upper, 1).T


def _central(function, x, step):
    columns = []
    for k in range(len(x)):
        e = np.zeros_like(x)
        e[k] = step
        columns.append((np.asarray(function(x + e)) - np.asarray(function(x - e))) / (2 * step))
    return np.array(columns).T


def _design(prepared, seed):
    space = prepared.space
    if seed is None:
        return space.normalized(space.initial)
    return np.random.default_rng(seed).uniform(0.2, 0.8, space.size)


@pytest.mark.parametrize("seed", [None, 3])
def test_gradient_and_band_rows_match_differences_of_the_modal_analysis(reduced, seed):
    derivatives = Derivatives(reduced)
    x = _design(reduced, seed)
    initial = reduced.transcription.nlp.parameter("decoupling.initial")[0]
    gradient = derivatives.gradient(x) * initial  # the objective is F1 / F1_0
    rows = reduced.transcription.template.constraints["band"]
    band = derivatives.jacobian(x)[rows]
    step = 1e-6
    numeric_f1 = _central(lambda d: numeric(reduced, d)[0], x, step)
    numeric_f = _central(lambda d: numeric(reduced, d)[1], x, step)
    np.testing.assert_allclose(gradient, numeric_f1, atol=2e-6)
    np.testing.assert_allclose(band, numeric_f, atol=2e-5)


@pytest.mark.parametrize("case", ["reduced", "rotated", "with_response"])
def test_derivatives_match_differences_of_f_and_g(case, request, oem):
    prepared = (
        prepare(with_response_weight(oem, 1.0), transcription="reduced")
        if case == "with_response"
        else request.getfixturevalue(case)
    )
    derivatives = Derivatives(prepared)
    nlp = prepared.transcription.nlp
    x = nlp.x0 + np.random.default_rng(5).uniform(-0.05, 0.05, nlp.size[0])
    x[nlp.template.variables["design"]] = np.clip(x[nlp.template.variables["design"]], 0, 1)
    step = 1e-6 if case != "rotated" else 1e-5  # see test_analytic_peer: a 0.6 Hz mode pair
    gradient, jacobian = derivatives.gradient(x), derivatives.jacobian(x)
    numeric_gradient = _central(lambda v: derivatives.values(v)[0], x, step)
    numeric_jacobian = _central(lambda v: derivatives.values(v)[1], x, step)
    derivatives.gradient(x)  # the point of the check is the reference again
    scale = max(1.0, np.abs(gradient).max())
    assert np.abs(gradient - numeric_gradient).max() <= 1e-6 * scale
    assert np.abs(jacobian - numeric_jacobian).max() <= 1e-6 * max(1.0, np.abs(jacobian).max())
    # The exact Hessian of sigma f + lambda' g against differences of the checked gradients.
    sigma, lam = 0.7, np.random.default_rng(6).normal(size=nlp.size[1])
    hessian = derivatives.hessian(x, sigma, lam)

    def lagrangian_gradient(v):
        return sigma * derivatives.gradient(v) + derivatives.jacobian(v).T @ lam

    numeric_hessian = _central(lagrangian_gradient, x, step)
    derivatives.gradient(x)
    assert np.abs(hessian - numeric_hessian).max() <= 1e-5 * max(1.0, np.abs(hessian).max())
    # SQP's QPs get the same Hessian with its negative eigenvalues reflected: positive
    # semidefinite, the same eigenvectors and eigenvalue magnitudes
    convex = np.array(derivatives.sqp["hess_lag"](x, nlp.p0, sigma, lam))
    exact, reflected = np.linalg.eigvalsh(hessian), np.linalg.eigvalsh(convex)
    np.testing.assert_allclose(np.sort(np.abs(exact)), reflected, atol=1e-9 * abs(exact).max())
    np.testing.assert_allclose(
        convex @ hessian, hessian @ convex, atol=1e-8 * abs(exact).max() ** 2
    )


def test_the_elements_closed_form_derivatives_are_casadis(rotated):
    """dK/dx of W' diag(k) W from W and dW/dr, against CasADi's derivative of the system
    function by its parameters."""
    evaluator = rotated.transcription.evaluator
    nlp = rotated.transcription.nlp
    point = evaluator.point(nlp.x0, nlp.p0)
    closed = evaluator._stiffness_derivatives(point, nlp.p0)  # (nd, n, n)
    system = rotated.system
    p = rotated.space.parameters(nlp.x0[: rotated.space.size], system.parameters.nominal)
    reference = system.stiffness_derivatives([int(i) for i in rotated.space.indices], p)
    span = rotated.space.span
    np.testing.assert_allclose(
        closed, reference * span[:, None, None], atol=1e-9 * abs(reference).max()
    )


def test_the_tracked_modes_are_the_analysis_ones_along_a_path(reduced):
    """Stepping the design in small steps, each slot keeps a mode of the same direction as the
    assignment rule gives at every point (oem's y and z modes couple strongly)."""
    transcription = reduced.transcription
    nlp = transcription.nlp
    nlp.template.begin(nlp.p0)
    start, end = _design(reduced, None), _design(reduced, 11)
    derivatives = Derivatives(reduced)
    for t in np.linspace(0.0, 1.0, 21):
        x = (1 - t) * start + t * end
        derivatives.gradient(x)  # a derivative point: the reference moves on
        _, frequencies, _ = transcription.unpack(x, nlp.p0)
        np.testing.assert_allclose(frequencies, numeric(reduced, x)[1], rtol=1e-9)  # slot by slot


def test_an_explicit_reduced_transcription_with_a_solver_it_cannot_feed_is_named(oem):
    with pytest.raises(InputError, match=r"^transcription: .* optimization.solver.name: uno"):
        prepare(oem, "uno", transcription="reduced")
    assert prepare(oem, "uno").settings.solver.transcription == "full"


def test_a_design_the_reduced_transcription_does_not_take_is_named(oem):
    path = "mounts.left.rotational_stiffness.u"
    variable = DesignVariable(path, (path,), (0.0,), (100.0,), (0.0,), 1.0, True)
    settings = replace(oem.optimization, variables=(*oem.optimization.variables, variable))
    problem = replace(oem, optimization=settings)
    with pytest.raises(InputError, match="positions, stiffnesses and loss factors of mounts"):
        prepare(problem, transcription="reduced")
    assert solve(prepare(problem, transcription="full")).status in ("optimal", "not_converged")


def test_where_sqp_stops_short_ipopt_takes_over_from_the_same_start(oem):
    settings = oem.optimization
    stopped = replace(settings, solver=replace(settings.solver, options={"max_iter": 2}))
    solution = solve(prepare(replace(oem, optimization=stopped)))
    reference = solve(prepare(oem, "ipopt", transcription="full"))
    assert solution.status == reference.status == "optimal"
    assert solution.solver == "ipopt" and "sqp stopped short" in solution.return_status
    assert solution.optimal.decoupling == pytest.approx(reference.optimal.decoupling, abs=1e-6)


def test_a_flat_optimum_converges(oem):
    """With three engine DOFs free and a wide band, F1 is flat at its optimum (not an isolated
    point), where unconvexified Newton steps cycled."""
    from mountopt.criteria import Band, Decoupling, Separation
    from mountopt.problem import Variant

    criteria = (Band(1.0, 40.0), Separation(1.0), Decoupling())
    settings = replace(oem.optimization, variant="partial", criteria=criteria)
    partial = replace(
        oem,
        variants=(Variant("partial", {"engine": ("z", "rx", "ry")}),),
        optimization=settings,
    )
    solution = solve(prepare(partial))
    reference = solve(prepare(partial, "ipopt", transcription="full"))
    assert solution.status == reference.status == "optimal" and solution.solver == "sqp"
    assert solution.optimal.decoupling == pytest.approx(reference.optimal.decoupling, abs=1e-6)
