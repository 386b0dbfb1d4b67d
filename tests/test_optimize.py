"""The decoupling NLP: derivatives, optimality, solver agreement and verification, in the
full-space transcription (the eigenpairs as NLP variables) and, where both apply, in the
reduced one (tests/test_reduced.py checks the reduced one's own derivatives)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from derivatives import assert_derivatives_match, design_point
from kkt import kkt_residual

from mountopt.criteria import Band
from mountopt.optimize import prepare, search, solve
from mountopt.problem import SearchSettings
from mountopt.solvers import Status


@pytest.fixture(scope="module")
def prepared(oem):
    return prepare(oem, "ipopt", transcription="full")


@pytest.fixture(scope="module")
def ipopt_solution(prepared):
    return solve(prepared)


@pytest.fixture(scope="module")
def reduced_solution(oem):
    """The default: the reduced transcription with its exact-Hessian SQP."""
    prepared = prepare(oem)
    assert prepared.settings.solver.transcription == "reduced"
    return solve(prepared)


@pytest.mark.parametrize("seed", [None, 3])
def test_casadi_derivatives_match_finite_differences_of_the_modal_analysis(prepared, seed):
    design = design_point(prepared, seed)
    assert_derivatives_match(prepared, design, range(prepared.space.size))


@pytest.mark.parametrize(
    ("solver", "transcription"),
    [("sqpmethod", "full"), (None, "reduced"), ("ipopt", "reduced"), ("sqpmethod", "reduced")],
)
def test_solvers_and_transcriptions_reach_the_same_verified_optimum(
    oem, ipopt_solution, solver, transcription
):
    other = solve(prepare(oem, solver, transcription=transcription))
    assert ipopt_solution.status == "optimal" and other.status == "optimal"
    assert other.optimal.decoupling == pytest.approx(ipopt_solution.optimal.decoupling, abs=1e-6)
    assert other.objective == pytest.approx(ipopt_solution.objective, abs=1e-6)
    np.testing.assert_allclose(
        other.design_values, ipopt_solution.design_values, rtol=1e-4, atol=1e-6
    )
    # the verified rates improve on the initial ones, as the objective says
    assert ipopt_solution.optimal.decoupling < ipopt_solution.initial.decoupling


@pytest.mark.parametrize("which", ["ipopt_solution", "reduced_solution"])
def test_the_optimum_satisfies_kkt_checked_by_finite_differences(prepared, which, request):
    """Stationarity with non-negative multipliers, from the numeric analysis alone."""
    residual, active = kkt_residual(prepared, request.getfixturevalue(which))
    assert residual < 1e-4 and active >= 1


@pytest.mark.parametrize("transcription", ["full", "reduced"])
def test_a_search_finds_no_better_verified_point(oem, ipopt_solution, transcription):
    settings = SearchSettings(screen=1024, starts=7, hits=0, seed=1)
    best = search(oem, settings, transcription=transcription)
    assert best.starts == 7 and best.search.screened == 1024
    assert best.optimal.decoupling >= ipopt_solution.optimal.decoupling - 1e-6
    assert sum(f is not None for f in best.search.results) >= 2


def test_the_band_and_separation_hold_at_the_verified_optimum(ipopt_solution, prepared):
    frequencies = sorted(m.frequency_hz for m in ipopt_solution.optimal.modes)
    assert frequencies[0] >= 5 - 1e-6 and frequencies[-1] <= 15 + 1e-6
    assert min(np.diff(frequencies)) >= 1 - 1e-6
    assert ipopt_solution.max_violation < 1e-6


@pytest.mark.parametrize("transcription", ["full", "reduced"])
def test_an_impossible_band_is_infeasible(oem, transcription):
    narrow = replace(oem, optimization=oem.optimization.with_criterion(Band(5.0, 6.0)))
    solution = solve(prepare(narrow, transcription=transcription))
    assert solution.status in ("infeasible", "not_converged")
    assert "cannot hold 6 modes" in solution.message


def test_verification_rejects_a_point_that_is_not_an_eigenpair(prepared, ipopt_solution):
    from mountopt import solvers
    from mountopt.optimize import verify

    x = ipopt_solution.x.copy()
    x[prepared.transcription.template.variables["frequencies"]] += 0.01  # 10 mHz off the modes
    run = solvers.SolverRun(Status.OPTIMAL, "ipopt", "Solve_Succeeded", 1, 0.0, x, 0.0)
    verified = verify(prepared, run, 0.0)
    assert verified.status == "not_converged" and "is not the analysis'" in verified.message
