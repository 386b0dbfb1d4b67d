"""The robust form of the constraints: its derivatives against finite differences of the
rows along the model (states from the numeric analysis of perturbed parts), the first-order
bounds against a Monte Carlo on a single-DOF system (f = f0 sqrt(1 + t u)), and robust
solves checked by Monte Carlo."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest
import yaml
from builders import edited_oem
from conftest import ROOT
from test_robustness import F0, single_dof

from mountopt import optimize
from mountopt.analysis.tracked import analyse_design
from mountopt.model import problem_parameters
from mountopt.problem import RobustMethod
from mountopt.schema import load_problem, problem_from_document
from mountopt.studies.robustness import robustness
from mountopt.tolerances import UNIFORM_SIGMA
from mountopt.transcription.full_space import setup_tolerances


def _every_constraint(document: dict) -> None:
    document["optimization"]["constraints"].update(
        {
            "frequency_windows_hz": {"rz": [11, 14.9]},
            "min_decoupling": {"default": 0.5, "rz": 0.7},
            "static_limits": True,
            "tra_angle_deg": 10,
            "tra_offset_mm": 90,
        }
    )
    mounts = ("left", "right", "rear")
    document["limits"] = {
        "deflection_mm": {m: [40, 40, 40] for m in mounts},
        "force_n": {m: [3500, 3500, 3500] for m in mounts},
    }
    document["tolerances"] = {
        "stiffness_percent": {m: [10, 12, 15] for m in mounts},
        "position_mm": {"left": 2, "rear": 1},
    }
    document["optimization"]["robust"] = {"method": "worst_case"}


def _frequencies_only(document: dict) -> None:
    """Band, a window and separation: the explicit eigenvalue derivatives, no shapes'."""
    document["optimization"]["constraints"]["frequency_windows_hz"] = {"rz": [11, 14.9]}
    document["tolerances"] = {"stiffness_percent": 10, "position_mm": {"right": 1.5}}
    document["optimization"]["robust"] = {"method": "worst_case"}


BLOCKS = {
    "every constraint": {
        "band",
        "windows",
        "separation",
        "min_decoupling",
        "static_deflection",
        "static_force",
        "tra_angle",
        "tra_offset",
    },
    "frequencies only": {"band", "windows", "separation"},
}


@pytest.fixture(scope="module", params=list(BLOCKS))
def robust_oem(request):
    change = _every_constraint if request.param == "every constraint" else _frequencies_only
    problem = problem_from_document(yaml.safe_load(edited_oem(change)))
    return request.param, optimize.prepare(problem)


def _rows_at(prepared, deviation: np.ndarray) -> dict[str, np.ndarray]:
    """Every robust block's nominal rows g with the parts deviated by `deviation`: the state
    (eigenpairs, static responses) from the numeric analysis of the deviated model, then
    the NLP's own rows evaluated there."""
    full, setup = prepared.transcription, prepared.setup
    tolerances = setup_tolerances(setup)
    p = tolerances.parameters_at(setup.initial.p, deviation[None])[0]
    analysis = analyse_design(setup.system, p, setup.tracking)
    design = setup.space.normalized(p[setup.space.indices])
    nominal = p[list(full.structure.fixed)]
    nlp = full.nlp.with_parameters({"nominal": nominal})
    x = full.warm_start(design, analysis)
    outputs = nlp.outputs(x)
    return {name: outputs[f"robust_{name}_value"] for name in full.template.robust.replaced}


def test_the_robust_rows_derivatives_equal_central_differences(robust_oem):
    """D = dg/du of every robust row (band, windows, separation, rates, static deflections
    and forces, the TRA angle and offset) by every toleranced stiffness and position."""
    case, prepared = robust_oem
    full = prepared.transcription
    layout = full.template.robust
    assert set(layout.replaced) == BLOCKS[case]
    explicit = not any(name.startswith("sensitivity_") for name in full.template.variables)
    assert explicit == (case == "frequencies only")
    derivatives = layout.derivative_values(full.nlp.x0, full.nlp.p0)
    count = len(full.structure.robust)
    assert count == (9 + 6 if case == "every constraint" else 21 + 3)
    step = 1e-5
    for i in range(count):
        unit = np.zeros(count)
        unit[i] = step
        plus, minus = _rows_at(prepared, unit), _rows_at(prepared, -unit)
        for name, derivative in derivatives.items():
            central = (plus[name] - minus[name]) / (2 * step)
            scale = max(1.0, float(np.abs(derivative).max()))
            np.testing.assert_allclose(
                derivative[:, i], central, rtol=1e-5, atol=1e-6 * scale, err_msg=f"{name} u{i}"
            )


def test_the_warm_start_meets_the_sensitivity_equalities_and_slacks(robust_oem):
    full = robust_oem[1].transcription
    template, nlp = full.template, full.nlp
    _, g = (np.array(v).ravel() for v in nlp.function()(nlp.x0, nlp.p0))
    for name, rows in template.constraints.items():
        if name.startswith("sensitivity_") and name.endswith("_residual"):
            assert np.abs(g[rows]).max() < 1e-9, name
    for name in template.robust.hidden:  # T = |D|: one of T - D, T + D is 0, both >= 0
        values = g[template.constraints[name]]
        half = len(values) // 2
        assert values.min() > -1e-12
        np.testing.assert_allclose(np.minimum(values[:half], values[half:]), 0.0, atol=1e-12)


def test_frequency_rows_need_no_sensitivity_variables():
    """Band and separation take the explicit eigenvalue derivative: no new variables but
    the slacks."""
    problem = load_problem(ROOT / "problems" / "oem.yaml")
    problem = replace(problem, optimization=replace(problem.optimization, robust=_settings()))
    template = optimize.prepare(problem).transcription.template
    assert not any(name.startswith("sensitivity_") for name in template.variables)
    assert set(template.robust.replaced) == {"band", "separation"}


def _settings(method=RobustMethod.WORST_CASE, k=3.0):
    from mountopt.problem import RobustSettings

    return RobustSettings(method, k, samples=0)


# --- the first-order bounds against Monte Carlo, single DOF ---------------------------------


@pytest.fixture(scope="module")
def single():
    document = single_dof((1, 20))
    document["optimization"]["robust"] = {"method": "worst_case"}
    return problem_from_document(document)


def test_single_dof_bounds_against_monte_carlo(single):
    """df/du = f0 t / 2 (f = f0 sqrt(1 + t u)); the worst-case rows f (1 +- t/2) against the
    sampled extremes f0 sqrt(1 +- t): conservative above, below by the second-order t^2 / 8
    (the caveat of any first-order bound); sigma = f0 t / (2 sqrt 3) against the sample's."""
    prepared = optimize.prepare(single)
    full = prepared.transcription
    t = 0.1
    (derivative,) = full.template.robust.derivative_values(full.nlp.x0, full.nlp.p0).values()
    w = [p.label for p in setup_tolerances(prepared.setup).parameters].index("spring.w")
    assert derivative[0, w] == pytest.approx(F0 * t / 2, rel=1e-9)
    assert np.abs(np.delete(derivative[0], w)).max() < 1e-12  # u and v hold nothing of z
    _, g = (np.array(v).ravel() for v in full.nlp.function()(full.nlp.x0, full.nlp.p0))
    upper, lower = g[full.template.constraints["band_robust"]]
    assert (upper, lower) == pytest.approx((F0 * (1 + t / 2), F0 * (1 - t / 2)), rel=1e-9)
    study = robustness(single, samples=50_000, seed=2)
    sampled = study.frequencies_hz[:, 0]
    assert sampled.max() <= upper and sampled.max() == pytest.approx(
        F0 * math.sqrt(1 + t), rel=1e-4
    )
    assert sampled.min() == pytest.approx(F0 * math.sqrt(1 - t), rel=1e-4)
    assert (lower - sampled.min()) / F0 == pytest.approx(t**2 / 8, rel=0.15)
    sigma = F0 * t / 2 * UNIFORM_SIGMA
    assert sampled.std() == pytest.approx(sigma, rel=0.01)


def test_single_dof_sigma_rows_are_k_sigma(single):
    problem = replace(
        single, optimization=replace(single.optimization, robust=_settings(RobustMethod.SIGMA, 2.0))
    )
    full = optimize.prepare(problem).transcription
    _, g = (np.array(v).ravel() for v in full.nlp.function()(full.nlp.x0, full.nlp.p0))
    upper, lower = g[full.template.constraints["band_robust"]]
    spread = 2.0 * F0 * 0.1 / 2 * UNIFORM_SIGMA
    assert (upper, lower) == pytest.approx((F0 + spread, F0 - spread), rel=1e-9)


# --- robust solves ---------------------------------------------------------------------------


def _oem_robust(method: str):
    def change(document):
        document["tolerances"] = {"stiffness_percent": {m: 10 for m in ("left", "right", "rear")}}
        document["optimization"]["robust"] = {"method": method}

    return problem_from_document(
        yaml.safe_load(edited_oem(change)), str(ROOT / "problems" / "oem.yaml")
    )


@pytest.mark.parametrize("method", ["worst_case", "sigma"])
def test_a_robust_oem_optimum_passes_the_monte_carlo(method):
    """From the nominal optimum, a local robust solve: verified, its robust rows active
    (the band's edges pulled in by about 5 %, f ~ sqrt(k)), and at least 99 % of 4000
    samples pass where the nominal optimum passes about 16 %."""
    problem = _oem_robust(method)
    prepared = optimize.prepare(problem)
    nominal = problem_parameters(load_problem(ROOT / "results" / "oem" / "optimized.yaml"))
    start = np.array([nominal.nominal[nominal.index(n)] for n in prepared.space.names])
    solution = optimize.solve(prepared, design=prepared.space.normalized(start))
    assert solution.status == "optimal", solution.message
    active = {a.name for a in solution.active}
    assert {"band[ry] + tolerance", "band[x] - tolerance"} <= active
    frequencies = {m.direction: m.frequency_hz for m in solution.optimal.modes}
    assert 5.2 < frequencies["x"] < 5.35 and 14.1 < frequencies["ry"] < 14.35
    assert solution.optimal.decoupling > 0.996211  # robustness costs decoupling
    p = prepared.space.parameters(
        prepared.space.normalized(solution.design_values), prepared.system.parameters.nominal
    )
    linear = optimize.robust.linear_model(prepared, solution.x)
    study = robustness(problem, samples=4000, seed=1, parameters=p, linear=linear)
    assert study.monte_carlo.pass_rate >= 0.99
    assert study.monte_carlo.predicted >= 0.99
    if method == "worst_case":
        assert study.monte_carlo.predicted == 1.0  # the linearized rows never leave the box


def test_a_robust_solve_without_a_monte_carlo_still_says_what_it_was_robust_against(tmp_path):
    """`samples: 0` skips the Monte Carlo check of the optimum, not the robust NLP: the
    report names the tolerances its constraints were made robust against."""
    from builders import edited_oem
    from conftest import run_cli

    def robust(document):
        document["tolerances"] = {"position_mm": 5}
        document["optimization"]["robust"] = {"method": "worst_case", "samples": 0}

    problem = tmp_path / "robust.yaml"
    problem.write_text(edited_oem(robust))
    result = run_cli("solve", problem, "--local", "--json", "--out", tmp_path / "out")
    assert result.returncode in (0, 1), result.stderr
    block = json.loads(result.stdout)["robustness"]
    assert block["samples"] == 0 and block["robust"] is None
    assert block["parameters"] == 21 and block["tolerances"].startswith("+-5 mm position")


def test_a_robust_problem_with_no_robust_design_still_checks_the_returned_one():
    """Band 5.0-5.3 Hz against +-10 % stiffness: the worst-case rows need hi / lo >= (1 + t/2)
    / (1 - t/2) = 1.105, the band gives 1.06, so no design is robust. The solve says so, and
    the Monte Carlo of the design it returned matches the closed form: f = f_r sqrt(1 + t u),
    u uniform in [-1, 1], passes where lo <= f <= hi."""
    from mountopt.output.optimization import robustness_lines
    from mountopt.problem import SearchSettings

    document = single_dof((5.0, 5.3))
    document["optimization"]["robust"] = {"method": "worst_case", "samples": 20_000, "seed": 3}
    problem = problem_from_document(document)
    solution = optimize.robust.robust_search(problem, SearchSettings(screen=16, starts=1))
    assert solution.status != "optimal"
    (returned,) = (m.frequency_hz for m in solution.optimal.modes)
    t = 0.1
    low, high = (((edge / returned) ** 2 - 1) / t for edge in (5.0, 5.3))
    expected = (min(high, 1.0) - max(low, -1.0)) / 2
    rates = solution.robustness.robust
    assert rates.predicted is None  # no first-order model off a verified optimum
    assert rates.pass_rate == pytest.approx(expected, abs=4 * math.sqrt(0.25 / 20_000))
    lines = robustness_lines(solution)
    assert any("the returned design (not a verified robust optimum) passes" in x for x in lines)
    assert any("price of robustness: not known (the robust search" in x for x in lines)
