"""The transmitted-force objective and the isolation constraint in the NLP: their derivatives
against finite differences of the numeric analysis, and solves verified by re-analysis."""

from __future__ import annotations

from dataclasses import replace

import casadi as ca
import numpy as np
import pytest
from conftest import ROOT

from mountopt.analysis.modal import analyse, body_modes
from mountopt.criteria import IsolationDb, TransmittedForce
from mountopt.criteria.transmitted_force import Measure
from mountopt.optimize import prepare, solve
from mountopt.schema import load_problem

HYDROMOUNT = ROOT / "problems" / "nvhteam_140kg_hydromount.yaml"


def _implicit(prepared, design: np.ndarray, outputs: list[str]) -> dict[str, np.ndarray]:
    """d(output)/d(design) along the NLP's equalities (eigen and response residuals), at the
    warm start of `design`: -g_y^-1 g_x by the implicit function theorem."""
    transcription = prepared.transcription
    nlp = transcription.nlp.folded()
    x, n_design = nlp.x, prepared.space.size
    g = nlp.g[np.flatnonzero(nlp.lbg == nlp.ubg)]
    function = nlp.template.outputs
    values = function.call([x, ca.SX(0, 1)])
    named = {function.name_out(k): v for k, v in enumerate(values)}
    named["frequencies"] = x[prepared.transcription.template.variables["frequencies"]]
    chosen = [named[name] for name in outputs]
    jacobians = ca.Function(
        "j",
        [x],
        [ca.jacobian(g, x[:n_design]), ca.jacobian(g, x[n_design:])]
        + [ca.jacobian(c, x[:n_design]) for c in chosen]
        + [ca.jacobian(c, x[n_design:]) for c in chosen],
    )
    parts = [np.array(v) for v in jacobians(transcription.warm_start(design))]
    g_x, g_y = parts[0], parts[1]
    sensitivity = -np.linalg.solve(g_y, g_x)
    count = len(outputs)
    return {
        name: parts[2 + k] + parts[2 + count + k] @ sensitivity for k, name in enumerate(outputs)
    }


def _central(function, design: np.ndarray, step: float = 1e-6) -> np.ndarray:
    columns = []
    for k in range(len(design)):
        e = np.zeros(len(design))
        e[k] = step
        columns.append((function(design + e) - function(design - e)) / (2 * step))
    return np.array(columns).T


def _with(problem, *criteria):
    settings = problem.optimization
    for criterion in criteria:
        settings = settings.with_criterion(criterion)
    return replace(problem, optimization=settings)


@pytest.fixture(scope="module")
def oem_isolation(oem):
    """oem (12 DOF) with the rms transmitted force and the isolation constraint, 4 points."""
    excitation = oem.excitations["idle_to_drive"]
    force = TransmittedForce(excitation, ("left", "right", "rear"), Measure.RMS, 1.0, 4)
    isolation = IsolationDb(excitation, ("left", "right", "rear"), 20.0, 4)
    return prepare(_with(oem, force, isolation))


def _numeric_outputs(prepared, design):
    setup = prepared.setup
    p = setup.space.parameters(design, setup.system.parameters.nominal)
    analysis = replace(setup.initial, p=p)
    force = setup.settings.criterion(TransmittedForce)
    isolation = setup.settings.criterion(IsolationDb)
    scale = float(prepared.transcription.nlp.parameter("transmitted_force.scale")[0])
    squares = force._magnitudes(force.response(analysis)) ** 2 / scale**2
    return squares, isolation.levels(isolation.response(analysis)).ravel()


@pytest.mark.parametrize("seed", [None, 5])
def test_force_and_isolation_derivatives_match_finite_differences(oem_isolation, seed):
    prepared = oem_isolation
    space = prepared.space
    design = (
        space.normalized(space.initial)
        if seed is None
        else np.random.default_rng(seed).uniform(0.2, 0.8, space.size)
    )
    exact = _implicit(prepared, design, ["transmitted_force_squares", "isolation_db_db"])
    squares = _central(lambda d: _numeric_outputs(prepared, d)[0], design)
    levels = _central(lambda d: _numeric_outputs(prepared, d)[1], design)
    scale = np.abs(squares).max()
    np.testing.assert_allclose(exact["transmitted_force_squares"], squares, atol=1e-6 * scale)
    np.testing.assert_allclose(exact["isolation_db_db"], levels, atol=1e-5 * np.abs(levels).max())


def _numeric_frequencies(prepared, design):
    system, space = prepared.system, prepared.space
    result = analyse(system, space.parameters(design, system.parameters.nominal))
    modes = {m.direction: m for m in body_modes(result, prepared.problem.powertrain)}
    return np.array([modes[d].frequency_hz for d in prepared.tracking.directions])


def test_with_a_hydraulic_mount_the_derivatives_are_those_of_the_fixed_points():
    """The NLP's eigen-residuals take K'(f_j) at each mode's own frequency variable: along
    them df_j/dx is the derivative of the fixed point f_j = f_j(K'(f_j)) of the numeric
    analysis, and the transmitted force's is that of the numeric response."""
    problem = load_problem(HYDROMOUNT)
    settings = problem.optimization
    force = replace(settings.criterion(TransmittedForce), measure=Measure.RMS, points=5)
    prepared = prepare(replace(problem, optimization=settings.with_criterion(force)))
    design = prepared.space.normalized(prepared.space.initial)
    exact = _implicit(prepared, design, ["transmitted_force_squares", "frequencies"])
    numeric = _central(lambda d: _numeric_frequencies(prepared, d), design)
    np.testing.assert_allclose(exact["frequencies"], numeric, atol=1e-6 * np.abs(numeric).max())
    analysis = prepared.setup.initial
    scale = float(prepared.transcription.nlp.parameter("transmitted_force.scale")[0])

    def numeric_squares(d):
        p = prepared.space.parameters(d, prepared.system.parameters.nominal)
        return force._magnitudes(force.response(replace(analysis, p=p))) ** 2 / scale**2

    squares = _central(numeric_squares, design)
    np.testing.assert_allclose(
        exact["transmitted_force_squares"], squares, atol=1e-6 * np.abs(squares).max()
    )


def test_a_transmitted_force_solve_is_verified_by_the_numeric_check():
    problem = load_problem(HYDROMOUNT)
    prepared = prepare(problem)
    solution = solve(prepared)
    assert solution.status == "optimal"
    check = solution.optimal.check("transmitted_force")
    initial = solution.initial.check("transmitted_force")
    assert check.value < 0.6 * initial.value  # the peak force falls
    outputs = prepared.transcription.nlp.outputs(solution.x)
    scale = float(prepared.transcription.nlp.parameter("transmitted_force.scale")[0])
    # The NLP's epigraph sqrt(t) is the numeric peak of the re-analysed design.
    assert outputs["transmitted_force_relative"][0] * scale == pytest.approx(check.value, rel=1e-6)
    assert np.sqrt(outputs["transmitted_force_squares"].max()) * scale == pytest.approx(
        check.value, rel=1e-6
    )
    decoupling_only = solve(
        prepare(
            _with(problem, replace(problem.optimization.criterion(TransmittedForce), weight=0.0))
        )
    )
    assert decoupling_only.status == "optimal"
    assert check.value < decoupling_only.optimal.check("transmitted_force").value


def test_an_active_isolation_constraint_holds_in_the_re_analysis(oem):
    excitation = oem.excitations["idle_to_drive"]
    isolation = IsolationDb(excitation, ("left", "right", "rear"), 34.0, 7)
    solution = solve(prepare(_with(oem, isolation)))
    assert solution.status == "optimal"
    check = solution.optimal.check("isolation_db")
    assert solution.initial.check("isolation_db").value < 0  # violated at the start
    assert check.violation <= 1e-6
    assert check.value == pytest.approx(0.0, abs=1e-5)  # active: the least level is the minimum
