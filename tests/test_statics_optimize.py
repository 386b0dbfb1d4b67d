"""The static and TRA criteria in the NLP: exact derivatives against finite differences of the
numeric analysis, solves in which each is active and verified, frames, and the structure
cache."""

from __future__ import annotations

from dataclasses import replace

import casadi as ca
import numpy as np
import pytest
from builders import implicit_jacobian
from conftest import ROOT

from mountopt.analysis.static import analyse_static
from mountopt.analysis.tra import analyse_tra
from mountopt.criteria import Decoupling, StaticLimits, TraAngle, TraOffset, TraResidual
from mountopt.model import build_system
from mountopt.optimize import prepare, solve
from mountopt.output.optimization import design_parameters
from mountopt.problem import Limits
from mountopt.schema import load_problem
from mountopt.solvers import Status
from mountopt.units import MM, to_mm


@pytest.fixture(scope="module")
def nominal_f1(oem) -> float:
    """oem's optimum without the new criteria, solved here (the limits' cost is against it)."""
    solution = solve(prepare(oem, transcription="full"))
    assert solution.status is Status.OPTIMAL
    return solution.optimal.decoupling


def _with(problem, *criteria, **changes):
    settings = problem.optimization
    for criterion in criteria:
        settings = settings.with_criterion(criterion)
    return replace(problem, optimization=settings, **changes)


def _central_differences(function, design, step=1e-6):
    columns = []
    for k in range(len(design)):
        e = np.zeros(len(design))
        e[k] = step
        columns.append((function(design + e) - function(design - e)) / (2 * step))
    return np.column_stack(columns)


@pytest.fixture(scope="module")
def everything(oem):
    """oem with every new criterion at once: the static limits of its load cases, the eTRA
    angle and offset, and the TRA residual in the objective."""
    problem = _with(oem, StaticLimits(), TraAngle(5.0), TraOffset(50 * MM), TraResidual(1.0))
    return prepare(problem)


def _parameters(prepared, design):
    return prepared.space.parameters(design, prepared.system.parameters.nominal)


def _numeric_static(prepared, design, force: bool):
    """The limited deflections (mm) or forces (kN) of every case, as the NLP orders them."""
    problem = prepared.problem
    limits = problem.limits.force if force else problem.limits.deflection
    result = analyse_static(prepared.system, _parameters(prepared, design))
    values = []
    for case in result.cases:
        by_name = {e.name: e for e in case.elements}
        for mount, limit in zip(problem.mounts, limits, strict=True):
            if limit is not None:
                element = by_name[mount.name]
                values += list(element.force / 1e3 if force else to_mm(element.deflection))
    return np.array(values)


def _numeric_tra(prepared, design):
    result = analyse_tra(prepared.system, _parameters(prepared, design))
    nlp = prepared.transcription.nlp

    def data(name):
        return nlp.parameter(name)[0]

    return np.array(
        [
            data("tra_angle_deg.scale") * np.sin(np.radians(result.angle_deg)) ** 2
            + data("tra_angle_deg.shift"),
            data("tra_offset_mm.scale") * to_mm(result.offset_m) ** 2 + data("tra_offset_mm.shift"),
            result.residual,
        ]
    )


def _nlp_rows(name):
    def expression(nlp):
        return nlp.g[nlp.template.constraints[name]]

    return expression


def _nlp_tra(nlp):
    rows = [nlp.g[nlp.template.constraints[name]] for name in ("tra_angle", "tra_offset")]
    outputs = nlp.template.outputs(nlp.x, ca.SX(0, 1))
    residual = outputs[nlp.template.outputs.index_out("tra_residual")]
    return ca.vertcat(*rows, residual)


@pytest.mark.parametrize("seed", [None, 5])
def test_static_and_tra_derivatives_match_finite_differences_of_the_numeric_analysis(
    everything, seed
):
    size = everything.space.size
    design = (
        everything.space.normalized(everything.space.initial)
        if seed is None
        else np.random.default_rng(seed).uniform(0.2, 0.8, size)
    )
    checks = [
        (_nlp_rows("static_deflection"), lambda d: _numeric_static(everything, d, force=False)),
        (_nlp_rows("static_force"), lambda d: _numeric_static(everything, d, force=True)),
        (_nlp_tra, lambda d: _numeric_tra(everything, d)),
    ]
    for expression, numeric in checks:
        exact = implicit_jacobian(everything, design, expression)
        differences = _central_differences(numeric, design)
        scale = np.abs(differences).max()
        assert scale > 0
        np.testing.assert_allclose(exact, differences, atol=1e-6 * scale, rtol=1e-5)


def test_the_nlp_values_of_the_new_criteria_are_the_numeric_ones_at_the_start(everything):
    design = everything.space.normalized(everything.space.initial)
    nlp = everything.transcription.nlp
    values = ca.Function("g", [nlp.x, nlp.p], [nlp.g])(nlp.x0, nlp.p0).full().ravel()
    slices = nlp.template.constraints
    np.testing.assert_allclose(
        values[slices["static_deflection"]],
        _numeric_static(everything, design, force=False),
        rtol=1e-10,
    )
    np.testing.assert_allclose(
        [values[slices["tra_angle"]][0], values[slices["tra_offset"]][0]],
        _numeric_tra(everything, design)[:2],
        rtol=1e-10,
    )


def _solved(problem):
    solution = solve(prepare(problem))
    assert solution.status is Status.OPTIMAL, solution.message
    assert solution.max_violation < 1e-6
    return solution


def _active(solution, key):
    check = solution.optimal.check(key)
    assert abs(check.value) < 1e-6, check  # on its limit, and verified there
    return check


def test_static_limits_active_on_the_curb_load_verified_by_the_static_analysis(oem, nominal_f1):
    engine_mounts = 3
    limits = Limits(deflection=((8 * MM, 8 * MM, 5 * MM),) * engine_mounts + (None,) * 4)
    problem = _with(oem, StaticLimits(), load_cases=oem.load_cases[:1], limits=limits)
    solution = _solved(problem)
    check = _active(solution, "static_limits")
    assert "deflection w -5 mm" in check.detail
    assert solution.initial.check("static_limits").value < 0  # the start sags 5.3 mm
    assert solution.optimal.decoupling > nominal_f1  # the limit costs decoupling


def test_static_limits_hold_forces_too_and_read_each_problems_own_loads(oem):
    """Two problems of one structure (the same criteria and load-case names, other torques)
    share one NLP; each solve is verified against its own loads."""
    cases = (oem.load_cases[1],)  # wot_first: 2528 N m about the crank axis
    limits = Limits(force=((2900.0,) * 3,) * 3 + (None,) * 4)
    first = prepare(_with(oem, StaticLimits(), load_cases=cases, limits=limits))
    lighter = tuple(
        replace(
            c,
            loads=tuple(
                replace(load, moment=tuple(0.97 * np.array(load.moment))) for load in c.loads
            ),
        )
        for c in cases
    )
    second = prepare(_with(oem, StaticLimits(), load_cases=lighter, limits=limits))
    assert second.transcription.template is first.transcription.template
    solutions = [solve(prepared) for prepared in (first, second)]
    for solution in solutions:
        assert solution.status is Status.OPTIMAL, solution.message
        assert "force w -2.9e+03 N" in _active(solution, "static_limits").detail
    assert solutions[1].optimal.decoupling < solutions[0].optimal.decoupling  # a lighter load
    assert (
        first.transcription.nlp.parameter("static_limits.loads").max()
        > second.transcription.nlp.parameter("static_limits.loads").max()
    )


@pytest.mark.parametrize(
    ("criterion", "key"),
    [(TraAngle(3.0), "tra_angle_deg"), (TraOffset(30 * MM), "tra_offset_mm")],
)
def test_tra_constraints_active_on_oem_verified_by_the_tra_analysis(
    oem, criterion, key, nominal_f1
):
    solution = _solved(_with(oem, criterion))
    _active(solution, key)
    assert solution.optimal.decoupling > nominal_f1


@pytest.mark.parametrize(
    ("name", "criterion", "key"),
    [
        ("nvhcalc_110kg", TraAngle(10.0), "tra_angle_deg"),  # their target: 1 deg
        ("nvhcalc_110kg", TraOffset(60 * MM), "tra_offset_mm"),
    ],
)
def test_tra_constraints_active_on_real_powertrains(name, criterion, key):
    problem = load_problem(ROOT / "problems" / f"{name}.yaml")
    solution = _solved(_with(problem, criterion))
    _active(solution, key)
    assert solution.initial.check(key).value < 0  # the nominal design misses it


def test_the_tra_objective_turns_the_tra_toward_a_mode(oem):
    decoupled = _solved(_with(oem, TraResidual(0.0)))  # reported, not optimized
    both = _solved(_with(oem, TraResidual(1.0)))
    only = _solved(_with(oem, TraResidual(1.0), Decoupling(0.0)))
    residuals = [s.optimal.check("tra").value for s in (decoupled, both, only)]
    assert residuals[0] > residuals[1] > residuals[2]
    start = decoupled.initial.check("tra").value
    assert residuals[2] < 0.85 * start
    # On a held base, the roll mode's TRA purity grows as the residual falls.
    rigid_base = build_system(oem, "6dof")
    purities = [
        analyse_tra(rigid_base, design_parameters(oem, s, initial=False)).tra_purity
        for s in (decoupled, only)
    ]
    assert purities[1] > purities[0]


@pytest.mark.parametrize("frame", ["tra", "principal"])
def test_decoupling_in_a_frame_is_verified_by_the_numeric_analysis_in_that_frame(
    oem, frame, nominal_f1
):
    problem = replace(oem, optimization=replace(oem.optimization, frame=frame))
    prepared = prepare(problem)
    assert prepared.settings.solver.transcription == "full"  # the reduced one has no frames
    assert (
        prepared.transcription.nlp.size == prepare(oem, transcription="full").transcription.nlp.size
    )
    solution = solve(prepared)
    assert solution.status is Status.OPTIMAL, solution.message  # NLP rates = numeric ones
    assert abs(solution.optimal.decoupling - nominal_f1) > 1e-4  # another objective


def test_load_cases_enter_the_nlp_only_through_static_limits(oem):
    bare = prepare(replace(oem, load_cases=(), limits=Limits()))
    assert bare.transcription.template is prepare(oem).transcription.template


def _objective(problem) -> float:
    solution = solve(prepare(problem))
    assert solution.status is Status.OPTIMAL, solution.message
    return solution.objective


@pytest.mark.parametrize(
    ("name", "make", "limit", "step"),
    [
        ("tra_angle_deg", TraAngle, 3.0, 0.0025),  # deg
        ("tra_offset_mm", lambda mm: TraOffset(mm * MM), 30.0, 0.02),  # mm
        ("static_limits", None, 5.0, 0.0005),  # mm: the curb sag of every engine mount
    ],
)
def test_the_multipliers_of_the_new_constraints_are_the_sensitivity_per_degree_and_mm(
    oem, name, make, limit, step
):
    """The reported d objective / d bound, against central differences of re-solves with the
    limit moved: the angle and offset rows have the angle's and the offset's slope at the
    limit, so their multipliers are per degree and per mm. A limit that several rows share
    (the sag of two mounts, held at -5 mm from below) moves all of them."""

    def problem(value):
        if make is not None:
            return _with(oem, make(value))
        limits = Limits(deflection=((8 * MM, 8 * MM, value * MM),) * 3 + (None,) * 4)
        return _with(oem, StaticLimits(), load_cases=oem.load_cases[:1], limits=limits)

    solution = solve(prepare(problem(limit)))
    active = [a for a in solution.active if a.criterion == name]
    assert active and all(abs(a.bound) == pytest.approx(limit) for a in active)
    claimed = sum(a.sensitivity * np.sign(a.bound) for a in active)  # d objective / d limit
    central = (_objective(problem(limit + step)) - _objective(problem(limit - step))) / (2 * step)
    assert claimed == pytest.approx(central, rel=5e-3)


def _case_limited(curb: dict, top: dict, more=None):
    """oem.yaml with `static_limits`, the curb and WOT-forward cases, the top-level limits
    `top` and the curb case's own `curb` (and `more` changes to the document)."""
    import yaml
    from builders import edited_oem

    from mountopt.schema import problem_from_document

    def change(document):
        document["load_cases"] = {
            "curb": {**document["load_cases"]["curb"], "limits": curb},
            "wot_first": document["load_cases"]["wot_first"],
        }
        document["limits"] = top
        document["optimization"]["constraints"]["static_limits"] = True
        if more is not None:
            more(document)

    return problem_from_document(
        yaml.safe_load(edited_oem(change)), str(ROOT / "problems" / "oem.yaml")
    )


def test_a_load_cases_own_limits_replace_the_top_level_ones_mount_by_mount(oem):
    """curb: its own deflection limits on the engine mounts and the top-level force ones;
    wot_first: the top level's alone (no deflection limit). A non-binding second case leaves
    the optimum of the curb limit alone where it was (the same F1 as the one-case problem)."""
    engine = {m: [8, 8, 5] for m in ("left", "right", "rear")}
    problem = _case_limited({"deflection_mm": engine}, {"force_n": {"default": [1e5] * 3}})
    curb, wot = problem.load_cases
    assert curb.limits.deflection[0] == pytest.approx((8 * MM, 8 * MM, 5 * MM))
    assert curb.limits.deflection[3] is None and curb.limits.force[3] == (1e5,) * 3
    assert problem.limits_of(wot) is problem.limits and not problem.limits.deflection[0]
    result = analyse_static(build_system(problem, "12dof"))
    (curb_left, *_), (wot_left, *_) = (case.elements for case in result.cases)
    deflection_limit = np.array([8, 8, 5]) * MM
    assert curb_left.margin == pytest.approx(
        min(1 - np.max(np.abs(curb_left.deflection) / deflection_limit),
            1 - np.max(np.abs(curb_left.force)) / 1e5)
    )  # fmt: skip
    assert wot_left.margin == pytest.approx(1 - np.max(np.abs(wot_left.force)) / 1e5)
    solution = _solved(problem)
    assert "in 'curb', deflection w -5 mm" in _active(solution, "static_limits").detail
    bounds = prepare(problem).transcription.nlp
    upper = bounds.ubg[bounds.template.constraints["static_deflection"]]
    assert np.isfinite(upper[:9]).all() and np.isinf(upper[9:]).all()  # curb's 9, then wot's
    alone = _with(
        oem,
        StaticLimits(),
        load_cases=oem.load_cases[:1],
        limits=Limits(deflection=((8 * MM, 8 * MM, 5 * MM),) * 3 + (None,) * 4),
    )
    assert solution.optimal.decoupling == pytest.approx(_solved(alone).optimal.decoupling, 1e-6)


def test_an_unknown_mount_in_a_cases_limits_names_its_path():
    from mountopt.errors import InputError

    with pytest.raises(InputError) as raised:
        _case_limited({"deflection_mm": {"lft": [8, 8, 5]}}, {})
    assert "load_cases.curb.limits.deflection_mm.lft: unknown mount 'lft'" in str(raised.value)


def test_robust_per_case_limits_of_one_kind_reach_a_checked_optimum():
    """Deflection limits alone, each case its own mount (left in curb, rear in WOT: +-inf
    rows in the other case), robust worst case against +-2 % stiffness: verified, and its
    Monte Carlo ran with the first-order prediction (whose empty force block crashed it)."""
    from mountopt.optimize import robust
    from mountopt.problem import SearchSettings

    def more(document):
        document["load_cases"]["wot_first"]["limits"] = {"deflection_mm": {"rear": [20] * 3}}
        document["tolerances"] = {"stiffness_percent": 2}
        document["optimization"]["robust"] = {"method": "worst_case", "samples": 200}

    problem = _case_limited({"deflection_mm": {"left": [8, 8, 8]}}, {}, more)
    solution = robust.robust_search(problem, SearchSettings(screen=1, starts=1))
    assert solution.status is Status.OPTIMAL, solution.message
    rates = solution.robustness.robust
    assert rates is not None and rates.predicted is not None


def test_a_case_keeps_the_top_level_limit_of_each_mount_it_does_not_name():
    """The top level limits right and rear; curb names left and removes rear (null); WOT
    gives a default: every mount it does not name takes that. check lists the mounts some
    case limits."""
    from mountopt.output.modes import _limited_mounts

    def more(document):
        document["load_cases"]["wot_first"]["limits"] = {"deflection_mm": {"default": [20] * 3}}

    top = {"deflection_mm": {"right": [10] * 3, "rear": [12] * 3}}
    problem = _case_limited({"deflection_mm": {"left": [8] * 3, "rear": None}}, top, more)
    curb, wot = (problem.limits_of(case).deflection for case in problem.load_cases)
    mm = [(None if v is None else tuple(round(x / MM, 9) for x in v)) for v in curb[:3]]
    assert mm == [(8.0,) * 3, (10.0,) * 3, None]  # left its own, right kept, rear removed
    assert all(v == (20 * MM,) * 3 for v in wot)  # the case's default for every mount
    assert _limited_mounts(problem) == [m.name for m in problem.mounts]  # wot limits all


def test_check_verbose_shows_each_cases_limits(tmp_path):
    """curb's own 8 mm on left, the top level's 10 mm on right kept, WOT the top level's."""
    from mountopt.output.elements import resolved_lines

    problem = _case_limited(
        {"deflection_mm": {"left": [8] * 3}}, {"deflection_mm": {"right": [10] * 3}}
    )
    lines = resolved_lines(problem)
    curb = lines.index("    limits in load case curb (its own):")
    assert lines[curb + 1 : curb + 3] == [
        "      left: deflection [8, 8, 8] mm (u, v, w)",
        "      right: deflection [10, 10, 10] mm (u, v, w)",
    ]
    wot = lines.index("    limits in load case wot_first:")
    assert lines[wot + 1 :] == ["      right: deflection [10, 10, 10] mm (u, v, w)"]
