"""The decoupling NLP: derivatives, optimality, solver agreement and verification."""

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
    return prepare(oem)


@pytest.fixture(scope="module")
def ipopt_solution(prepared):
    return solve(prepared)


@pytest.mark.parametrize("seed", [None, 3])
def test_casadi_derivatives_match_finite_differences_of_the_modal_analysis(prepared, seed):
    design = design_point(prepared, seed)
    assert_derivatives_match(prepared, design, range(prepared.space.size))


def test_ipopt_and_sqp_reach_the_same_verified_optimum(oem, ipopt_solution):
    sqp = solve(prepare(oem, "sqpmethod"))
    assert ipopt_solution.status == "optimal" and sqp.status == "optimal"
    assert sqp.optimal.decoupling == pytest.approx(ipopt_solution.optimal.decoupling, abs=1e-6)
    assert sqp.objective == pytest.approx(ipopt_solution.objective, abs=1e-6)
    np.testing.assert_allclose(
        sqp.design_values, ipopt_solution.design_values, rtol=1e-4, atol=1e-6
    )
    # the verified rates improve on the initial ones, as the objective says
    assert ipopt_solution.optimal.decoupling < ipopt_solution.initial.decoupling


def test_the_optimum_satisfies_kkt_checked_by_finite_differences(prepared, ipopt_solution):
    """Stationarity with non-negative multipliers, from the numeric analysis alone."""
    residual, active = kkt_residual(prepared, ipopt_solution)
    assert residual < 1e-4 and active >= 1


def test_a_search_finds_no_better_verified_point(oem, ipopt_solution):
    best = search(oem, SearchSettings(screen=1024, starts=7, hits=0, seed=1))
    assert best.starts == 7 and best.search.screened == 1024
    assert best.optimal.decoupling >= ipopt_solution.optimal.decoupling - 1e-6
    assert sum(f is not None for f in best.search.results) >= 2


def test_the_band_and_separation_hold_at_the_verified_optimum(ipopt_solution, prepared):
    frequencies = sorted(m.frequency_hz for m in ipopt_solution.optimal.modes)
    assert frequencies[0] >= 5 - 1e-6 and frequencies[-1] <= 15 + 1e-6
    assert min(np.diff(frequencies)) >= 1 - 1e-6
    assert ipopt_solution.max_violation < 1e-6


def test_an_impossible_band_is_infeasible(oem):
    narrow = replace(oem, optimization=oem.optimization.with_criterion(Band(5.0, 6.0)))
    solution = solve(prepare(narrow))
    assert solution.status == "infeasible"
    assert "cannot hold 6 modes" in solution.message


def test_verification_rejects_a_point_that_is_not_an_eigenpair(prepared, ipopt_solution):
    from mountopt import solvers
    from mountopt.optimize import verify

    x = ipopt_solution.x.copy()
    x[prepared.transcription.template.variables["frequencies"]] += 0.01  # 10 mHz off the modes
    run = solvers.SolverRun(Status.OPTIMAL, "ipopt", "Solve_Succeeded", 1, 0.0, x, 0.0)
    verified = verify(prepared, run, 0.0)
    assert verified.status == "not_converged" and "is not the analysis'" in verified.message
