"""Per-mode targets: minimum decoupling, frequency windows, the weighted F1, stiffness ratios.

Every NLP quantity is checked against the numeric modal analysis (finite differences of its
derivatives; the criterion's numeric check at a solved design), the windows' bounds against
the band's, and the weighted F1 with equal weights against today's F1, bit for bit.
"""

from __future__ import annotations

from dataclasses import replace

import casadi as ca
import numpy as np
import pytest
import scipy.linalg
from builders import implicit_jacobian
from per_mode import MINIMUM, RATIO, WEIGHTS, WINDOW, numeric, oem_with

from mountopt import export
from mountopt.criteria import FrequencyWindows, MinDecoupling
from mountopt.errors import InputError
from mountopt.optimize import assess, create_solver, prepare, solve


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    return tmp_path_factory.mktemp("per_mode")


@pytest.fixture(scope="module")
def everything(folder):
    """Every new criterion at once (feasibility does not matter for derivatives)."""
    return prepare(oem_with(folder, MINIMUM + WINDOW + RATIO, WEIGHTS))


# --- the weighted F1 -----------------------------------------------------------------------


def _todays_objective(prepared) -> ca.Function:
    """Today's objective, w (m - sum_j E_j) / F1_0, built from the template's E output."""
    template = prepared.transcription.template
    energy = template.outputs(template.x, template.p)[template.outputs.index_out("E")]
    nlp = prepared.transcription.nlp
    weight, initial = nlp.parameter("decoupling.weight"), nlp.parameter("decoupling.initial")
    f = float(weight[0]) * (energy.numel() - ca.sum1(energy)) / float(initial[0])
    return ca.Function("today", [template.x, template.p], [f])


def test_equal_weights_give_todays_f1_to_the_last_bit(oem, folder):
    """In the full space, whose NLP is pure SX (IPOPT differentiates it)."""
    default = prepare(oem, transcription="full")
    ones = oem_with(folder, decoupling="{weight: 1.0, weights: {x: 1, y: 1, z: 1, rx: 1, rz: 1}}")
    explicit = prepare(ones, transcription="full")
    nlp = explicit.transcription.nlp
    assert nlp.parameter("decoupling.mode_weights").tolist() == [1.0] * 6
    today = _todays_objective(explicit)(nlp.x, nlp.p)

    def derivatives(f):  # the objective, its gradient and its Hessian, as IPOPT sees them
        hessian, gradient = ca.hessian(f, nlp.x)
        return ca.Function("d", [nlp.x, nlp.p], [f, gradient, hessian])

    weighted, todays = derivatives(nlp.f), derivatives(today)
    points = [nlp.x0, *np.random.default_rng(0).uniform(-1, 1, (5, nlp.size[0]))]
    for x in points:
        for ours, theirs in zip(weighted(x, nlp.p0), todays(x, nlp.p0), strict=True):
            assert np.array_equal(np.array(ours), np.array(theirs))
    first, second = solve(default), solve(explicit)
    assert first.iterations == second.iterations
    assert np.array_equal(first.x, second.x)
    assert first.optimal.check("decoupling").value == second.optimal.check("decoupling").value
    assert first.optimal.check("decoupling").value == first.optimal.decoupling  # 6 - sum
    # A regression guard: the analytic peer (test_analytic_peer.py) reaches it independently.
    assert first.optimal.decoupling == pytest.approx(0.996211, abs=5e-7)
    doubled = prepare(
        oem_with(
            folder,
            decoupling="{weight: 1.0, weights: "
            + "{"
            + ", ".join(f"{d}: 2" for d in ("x", "y", "z", "rx", "ry", "rz"))
            + "}}",
        ),
        transcription="full",
    )
    assert solve(doubled).objective == pytest.approx(first.objective, rel=1e-12)


def _energy_by_scipy(analysis) -> np.ndarray:
    """Each tracked mode's energy fraction in its own DOF, from scipy's generalized eigh of
    (K, M) alone; the modes are picked by the analysis' indices."""
    matrices = analysis.matrices
    _, shapes = scipy.linalg.eigh(matrices.stiffness, matrices.mass)
    rows, columns = list(analysis.tracking.rows), analysis.indices
    phi = shapes[:, columns]
    momentum = matrices.mass @ phi
    return np.array([phi[r, k] * momentum[r, k] for k, r in enumerate(rows)])


def test_the_weighted_f1_is_its_formula_from_an_independent_eigensolve(folder):
    prepared = prepare(oem_with(folder, decoupling=WEIGHTS))
    solution = solve(prepared)
    assert solution.status == "optimal"
    weights = np.array([{"z": 2.0, "rz": 2.0}.get(d, 1.0) for d in prepared.tracking.directions])
    _, optimum = assess(prepared, prepared.space.normalized(solution.design_values))
    for report, analysis in (
        (solution.initial, prepared.setup.initial),
        (solution.optimal, optimum),
    ):
        expected = float(np.sum(weights * (1 - _energy_by_scipy(analysis))))
        assert report.check("decoupling").value == pytest.approx(expected, abs=1e-12)
    nlp_f1 = prepared.transcription.nlp.outputs(solution.x)["decoupling_F1"][0]
    assert solution.optimal.check("decoupling").value == pytest.approx(nlp_f1, abs=1e-6)
    assert "w: rz 2, z 2" in solution.optimal.check("decoupling").label
    # the weights move the optimum towards z and rz
    unweighted = solve(prepare(oem_with(folder)))
    rates = {m.direction: m.decoupling for m in solution.optimal.modes}
    before = {m.direction: m.decoupling for m in unweighted.optimal.modes}
    assert rates["z"] + rates["rz"] > before["z"] + before["rz"]


# --- derivatives against finite differences of the numeric analysis ------------------------


def _rows(nlp, name: str):
    return nlp.g[nlp.template.constraints[name]]


def _variables(nlp, name: str):
    return nlp.x[nlp.template.variables[name]]


def _ratios(prepared, p: np.ndarray) -> np.ndarray:
    names = prepared.system.parameters.names
    k = dict(zip(names, p, strict=True))
    return np.array(
        [
            k["mounts.left.stiffness.u"] / k["mounts.left.stiffness.w"],
            (k["mounts.rear.stiffness.u"] + k["mounts.rear.stiffness.w"])
            / k["mounts.rear.stiffness.v"],
        ]
    )


@pytest.mark.parametrize("seed", [None, 5])
def test_every_new_constraint_has_the_derivatives_of_the_numeric_analysis(everything, seed):
    prepared = everything
    space = prepared.space
    design = (
        space.normalized(space.initial)
        if seed is None
        else np.random.default_rng(seed).uniform(0.2, 0.8, space.size)
    )
    directions = prepared.tracking.directions
    rz = directions.index("rz")
    weights = np.array([{"z": 2.0, "rz": 2.0}.get(d, 1.0) for d in directions])
    pieces = {  # the NLP's quantity, and the same from a numeric analysis
        "min_decoupling": (lambda nlp: _rows(nlp, "min_decoupling"), lambda n: n["rates"]),
        "windows": (
            lambda nlp: _variables(nlp, "frequencies")[rz],
            lambda n: n["frequencies"][[rz]],
        ),
        "ratios": (lambda nlp: _variables(nlp, "ratios"), lambda n: _ratios(prepared, n["p"])),
        "weighted F1": (
            lambda nlp: nlp.template.outputs(nlp.x, ca.SX(0, 1))[
                nlp.template.outputs.index_out("decoupling_F1")
            ],
            lambda n: np.array([np.sum(weights * (1 - n["rates"]))]),
        ),
    }
    step = 1e-6
    for name, (symbolic, numbers) in pieces.items():
        jacobian = implicit_jacobian(prepared, design, symbolic)
        for k in range(space.size):
            e = np.zeros(space.size)
            e[k] = step
            plus, minus = (
                numbers(numeric(prepared, design + e)),
                numbers(numeric(prepared, design - e)),
            )
            scale = max(1.0, float(np.abs(plus).max()))
            np.testing.assert_allclose(
                jacobian[:, k], (plus - minus) / (2 * step), atol=3e-6 * scale, err_msg=name
            )


# --- the transcription: windows and ratios become bounds -----------------------------------


def test_a_window_becomes_the_frequency_bounds_with_the_band_and_adds_no_row(oem):
    plain = prepare(oem, transcription="full").transcription  # the frequencies are variables
    # x's window sticks out below the band, which the file refuses; the transcription still
    # takes the tighter of the two bounds on each frequency
    windows = FrequencyWindows((("x", 4.0, 7.0), ("rz", 8.0, 11.8)))
    windowed = prepare(
        replace(oem, optimization=oem.optimization.with_criterion(windows)), transcription="full"
    )
    nlp, template = windowed.transcription.nlp, windowed.transcription.template
    assert nlp.size[1] == plain.nlp.size[1]  # no constraint row: bounds only
    assert set(template.bounded) == {"band", "windows"}
    frequencies = template.variables["frequencies"]
    directions = windowed.tracking.directions
    lower = dict(zip(directions, nlp.lbx[frequencies], strict=True))
    upper = dict(zip(directions, nlp.ubx[frequencies], strict=True))
    # the tighter of band [5, 15] and each window holds: x [max(5, 4), min(15, 7)]
    assert (lower["rz"], upper["rz"]) == (8.0, 11.8)
    assert (lower["x"], upper["x"]) == (5.0, 7.0)
    assert (lower["y"], upper["y"]) == (5.0, 15.0)


def test_a_stiffness_ratio_is_a_variable_held_by_its_definition_and_bounded(folder):
    prepared = prepare(oem_with(folder, RATIO))
    nlp, template = prepared.transcription.nlp, prepared.transcription.template
    ratios = template.variables["ratios"]
    assert template.bounded["stiffness_ratios"].tolist() == list(range(ratios.start, ratios.stop))
    assert nlp.lbx[ratios].tolist() == [0.2, -np.inf] and nlp.ubx[ratios].tolist() == [0.3, 1.0]
    rows = template.constraints["ratio_definitions"]
    assert (nlp.lbg[rows] == 0).all() and (nlp.ubg[rows] == 0).all()
    # the start: the nominal ratios, which define them exactly
    np.testing.assert_allclose(nlp.x0[ratios], [40 / 156, (39 + 168) / 176], rtol=1e-15)
    g = ca.Function("g", [nlp.x, nlp.p], [nlp.g])(nlp.x0, nlp.p0)
    np.testing.assert_allclose(np.array(g)[rows], 0.0, atol=1e-15)


# --- solves in which each new constraint is active -----------------------------------------

ACTIVE_CASES = {
    "min_decoupling": (MINIMUM, "min_decoupling[z]"),
    "frequency_windows_hz": (WINDOW, "window[rz]"),
    "stiffness_ratios": (RATIO, "stiffness_ratio[left.u/w]"),
}


@pytest.mark.parametrize("key", ACTIVE_CASES)
def test_each_new_constraint_is_active_at_a_verified_optimum(folder, key):
    lines, name = ACTIVE_CASES[key]
    solution = solve(prepare(oem_with(folder, lines)))
    assert solution.status == "optimal", solution.message
    check = solution.optimal.check(key)
    assert abs(check.value) < 1e-6 and check.violation < 1e-6  # on its bound, from the analysis
    modes = {m.direction: m for m in solution.optimal.modes}
    left, rear = solution.design["mounts.left.stiffness"], solution.design["mounts.rear.stiffness"]
    on_bound = {  # each computed again from the verified modes or the design's file values
        "min_decoupling": modes["z"].decoupling - 0.66,
        "frequency_windows_hz": modes["rz"].frequency_hz - 11.8,
        "stiffness_ratios": left[0] / left[2] - 0.2,
    }[key]
    assert abs(on_bound) < 1e-6
    assert (rear[0] + rear[2]) / rear[1] <= 1.0 + 1e-9
    assert name in [a.name for a in solution.active]


def test_a_window_on_the_band_edge_is_one_bound_reported_under_both_names(folder):
    problem = oem_with(folder, "    frequency_windows_hz: {x: [5, 7]}\n")
    solution = solve(prepare(problem, transcription="full"))  # the frequencies' bounds
    assert solution.status == "optimal"
    shared = [a for a in solution.active if "band[x]" in a.name]
    assert len(shared) == 1 and shared[0].name == "band[x], window[x]"
    assert shared[0].criterion == "frequency_band_hz, frequency_windows_hz"
    # In the reduced space both are rows of g: each is reported, and their multipliers add up
    # to the shared bound's.
    reduced = solve(prepare(problem))
    rows = {a.name: a.multiplier for a in reduced.active if a.name in ("band[x]", "window[x]")}
    assert reduced.transcription == "reduced" and set(rows) == {"band[x]", "window[x]"}
    assert sum(rows.values()) == pytest.approx(shared[0].multiplier, rel=1e-3)


# --- bad input: errors that name the field -------------------------------------------------

FIVE_DOF = (
    "  6dof:  {free: {engine: all}}",
    "  6dof:  {free: {engine: all}}\n  5dof:  {free: {engine: [x, y, z, rx, ry]}}",
)
BAD = {
    "unknown direction": (
        "    min_decoupling: {default: 0.8, zz: 0.9}\n",
        None,
        (),
        "optimization.constraints.min_decoupling.zz: unknown direction 'zz' (allowed: x, y, z, "
        "rx, ry, rz, default)",
    ),
    "a percentage for a fraction": (
        "    min_decoupling: {rz: 85}\n",
        None,
        (),
        "optimization.constraints.min_decoupling.rz: expected a rate as a fraction 0-1 (0.85 for "
        "85 %), got 85",
    ),
    "an untracked direction": (
        "    frequency_windows_hz: {rz: [8, 12]}\n",
        None,
        (
            FIVE_DOF,
            ("  variant: 12dof", "  variant: 5dof"),
            ("{weight: 0.0, excitation: idle, body: body}", "{weight: 0.0}"),
        ),
        "optimization.constraints.frequency_windows_hz.rz: 'engine' is not free in 'rz' in "
        "variant '5dof', so no mode of that direction is tracked (allowed: x, y, z, rx, ry)",
    ),
    "a window outside the band": (
        "    frequency_windows_hz: {rz: [8, 16]}\n",
        None,
        (),
        "optimization.constraints.frequency_windows_hz.rz: the window 8-16 Hz of mode rz must "
        "lie inside the frequency band 5-15 Hz (optimization.constraints.frequency_band_hz)",
    ),
    "a window upside down": (
        "    frequency_windows_hz: {rz: [12, 8]}\n",
        None,
        (),
        "optimization.constraints.frequency_windows_hz.rz: the lower edge 12 Hz must lie below "
        "the upper 8 Hz",
    ),
    "a window of one number": (
        "    frequency_windows_hz: {rz: [12]}\n",
        None,
        (),
        "optimization.constraints.frequency_windows_hz.rz: expected 2 numbers, got 1",
    ),
    "a weight for no mode": (
        "",
        "{weight: 1.0, weights: {rz: 2, q: 2}}",
        (),
        "optimization.objective.decoupling.weights.q: unknown direction 'q'",
    ),
    "a negative weight": (
        "",
        "{weight: 1.0, weights: {rz: -2}}",
        (),
        "optimization.objective.decoupling.weights.rz: must be at least 0, got -2",
    ),
    "an unknown mount": (
        "    stiffness_ratios: [{mount: lefty, ratio: u/w, lower: 0.5}]\n",
        None,
        (),
        "optimization.constraints.stiffness_ratios[0].mount: unknown mount 'lefty' (did you mean "
        "'left'?) (known: left, right, rear,",
    ),
    "a ratio of one axis": (
        "    stiffness_ratios: [{mount: left, ratio: u/u, lower: 0.5}]\n",
        None,
        (),
        "optimization.constraints.stiffness_ratios[0].ratio: expected two different local axes "
        "as 'a/b' (u/v, u/w, v/w, v/u, w/u, w/v) or sums in brackets such as '(u+w)/v', got 'u/u'",
    ),
    "a ratio of vehicle axes": (
        "    stiffness_ratios: [{mount: left, ratio: x/z, lower: 0.5}]\n",
        None,
        (),
        "stiffness_ratios[0].ratio: expected two different local axes",
    ),
    "no limit": (
        "    stiffness_ratios: [{mount: left, ratio: u/w}]\n",
        None,
        (),
        "optimization.constraints.stiffness_ratios[0]: give a lower or an upper limit (or both)",
    ),
    "limits upside down": (
        "    stiffness_ratios: [{mount: left, ratio: u/w, lower: 0.6, upper: 0.5}]\n",
        None,
        (),
        "optimization.constraints.stiffness_ratios[0]: lower 0.6 exceeds upper 0.5",
    ),
    "a zero denominator": (
        "    stiffness_ratios: [{mount: left_front, ratio: u/w, lower: 0.5}]\n",
        None,
        (("stiffness: [21.2, 21.2, 21.2]}", "stiffness: [21.2, 21.2, 0]}"),),
        "optimization.constraints.stiffness_ratios[0].ratio: the denominator w of mount "
        "'left_front' is 0 N/mm at the initial design: the ratio is undefined",
    ),
}


@pytest.mark.parametrize("case", BAD)
def test_bad_per_mode_input_names_the_field_and_its_line(tmp_path, case):
    constraints, decoupling, edits, expected = BAD[case]
    with pytest.raises(InputError) as raised:
        oem_with(tmp_path, constraints, decoupling, edits)
    messages = raised.value.messages
    assert len(messages) == 1 and expected in messages[0], messages
    assert "(line " in messages[0]


def test_a_window_needs_no_band_when_there_is_none(tmp_path):
    problem = oem_with(
        tmp_path,
        "    frequency_windows_hz: {rz: [1, 40]}\n",
        edits=(("frequency_band_hz: [5, 15]", "frequency_band_hz: null"),),
    )
    assert problem.optimization.criterion(FrequencyWindows).windows == (("rz", 1.0, 40.0),)


def test_default_applies_to_the_unlisted_modes(tmp_path):
    problem = oem_with(tmp_path, "    min_decoupling: {default: 0.8, rz: 0.85}\n")
    minimum = dict(problem.optimization.criterion(MinDecoupling).minimum)
    assert minimum == {"x": 0.8, "y": 0.8, "z": 0.8, "rx": 0.8, "ry": 0.8, "rz": 0.85}
    listed = oem_with(tmp_path, "    min_decoupling: {rz: 0.85}\n")
    assert listed.optimization.criterion(MinDecoupling).minimum == (("rz", 0.85),)


def test_the_exported_nl_with_every_new_criterion_solves_to_the_same_optimum(folder):
    problem = oem_with(folder, MINIMUM + RATIO, WEIGHTS)
    solution = solve(prepare(problem))
    assert solution.status == "optimal"
    export.export_problem(problem, ("nl",), folder, "per_mode")
    for names in ("per_mode.col", "per_mode.row"):  # one name a line, none with a space
        lines = (folder / names).read_text().splitlines()
        assert all(line and len(line.split()) == 1 for line in lines)
    assert "ratio[left.u/w]" in (folder / "per_mode.col").read_text().splitlines()
    builder = ca.NlpBuilder()
    builder.import_nl(str(folder / "per_mode.nl"), {"verbose": False})
    x = ca.vertcat(*builder.x)
    functions = ca.Function("nl", [x], [builder.f, ca.vertcat(*builder.g)]).expand()
    symbols = ca.SX.sym("x", functions.size1_in(0))
    f, g = functions(symbols)
    options = {"print_time": False, "ipopt": {"print_level": 0, "sb": "yes"}}
    solver = ca.nlpsol("nl", "ipopt", {"x": symbols, "f": f, "g": g}, options)
    bounds = {"lbx": builder.x_lb, "ubx": builder.x_ub, "lbg": builder.g_lb, "ubg": builder.g_ub}
    result = solver(x0=builder.x_init, **bounds)
    assert solver.stats()["success"]
    assert float(result["f"]) == pytest.approx(solution.objective, rel=1e-6)


def test_a_solution_whose_slots_hold_swapped_modes_is_not_verified(oem):
    """The per-mode targets speak of the modes as the labelling rule names them: an NLP point
    with the y and z eigenpairs swapped is a true eigenpair point, but not those modes."""
    from mountopt import solvers
    from mountopt.optimize import verify
    from mountopt.solvers import Status

    prepared = prepare(oem, transcription="full")  # the eigenpairs are NLP variables
    solution = solve(prepared)
    template = prepared.transcription.template
    directions = prepared.tracking.directions
    y, z = directions.index("y"), directions.index("z")
    x = solution.x.copy()
    frequencies = x[template.variables["frequencies"]]
    frequencies[[y, z]] = frequencies[[z, y]]
    shapes = x[template.variables["shapes"]].reshape(len(directions), -1)
    shapes[[y, z]] = shapes[[z, y]]
    x[template.variables["frequencies"]] = frequencies
    x[template.variables["shapes"]] = shapes.ravel()
    run = solvers.SolverRun(Status.OPTIMAL, "ipopt", "Solve_Succeeded", 1, 0.0, x, 0.0)
    verified = verify(prepared, run, 0.0)
    assert verified.status == "not_converged"
    assert "the NLP's mode y (9.4561 Hz) is the mode the labelling rule calls z" in (
        verified.message
    )


def test_other_weights_and_limits_share_the_nlp_and_its_solver(folder):
    """The weights are NLP parameters and the limits bounds: one structure, one solver."""
    first = prepare(oem_with(folder, MINIMUM + WINDOW + RATIO, WEIGHTS))
    other = prepare(
        oem_with(
            folder,
            MINIMUM.replace("0.66", "0.6")
            + WINDOW.replace("11.8", "11.5")
            + RATIO.replace("0.2", "0.1"),
            "{weight: 2.0, weights: {rz: 3, z: 1.5}}",
        )
    )
    assert first.transcription.structure == other.transcription.structure
    assert create_solver(first) is create_solver(other)
    weights = other.transcription.nlp.parameter("decoupling.mode_weights")
    assert dict(zip(other.tracking.directions, weights, strict=True)) == {
        "x": 1.0, "y": 1.0, "z": 1.5, "rx": 1.0, "ry": 1.0, "rz": 3.0
    }  # fmt: skip


@pytest.mark.parametrize(
    "objective, warned",
    [
        ("{weight: 0.0}", True),
        ("{weight: 1.0, weights: {x: 0, y: 0, z: 0, rx: 0, ry: 0, rz: 0}}", True),
        ("{weight: 1.0, weights: {x: 0, y: 0, z: 0, rx: 0, ry: 0}}", False),  # rz keeps 1
        ("{weight: 1.0}", False),
    ],
)
def test_an_objective_of_zero_weights_is_warned_of_and_still_runs(tmp_path, objective, warned):
    from hardening import invoke, oem_text, write

    text = oem_text().replace("decoupling: {weight: 1.0}", f"decoupling: {objective}", 1)
    run = invoke("check", write(tmp_path, "weights.yaml", text))
    assert run.exit_code == 0, run.stderr
    assert ("optimization.objective: every weight is 0" in run.stderr) is warned


def test_a_whole_rate_minimum_warns_at_load_and_explains_the_failed_solve(tmp_path):
    """A 100 % rate is met only by a mode with no motion in any other DOF: legal, warned, and
    the reason repeated where the solve ends infeasible. 0.99 is only demanding: no warning."""
    whole = oem_with(tmp_path, "    min_decoupling: {default: 0.8, rz: 1.0}\n")
    warned = [w for w in whole.warnings if w.startswith("optimization.constraints.min_decoupling")]
    assert len(warned) == 1 and "within 0.001 % of it (rz 100 %)" in warned[0], whole.warnings
    almost = oem_with(tmp_path, "    min_decoupling: {default: 0.8, rz: 0.99999999}\n")
    assert any("(rz 99.999999 %)" in w for w in almost.warnings), almost.warnings
    nearly = oem_with(tmp_path, "    min_decoupling: {default: 0.8, rz: 0.999}\n")  # can hold
    assert not [w for w in nearly.warnings if "min_decoupling" in w]
    solution = solve(prepare(whole))
    assert solution.status != "optimal"
    assert "within 0.001 % of it (rz 100 %)" in solution.message


def test_with_weights_every_f1_is_the_weighted_one(tmp_path):
    """F1 = sum w_j (1 - rate_j), from the rates of an independent re-analysis: the objective
    row, the solution's F1 and the search's spread are that one number, not 6 - sum rates."""
    from mountopt.optimize import search
    from mountopt.problem import SearchSettings

    problem = oem_with(tmp_path, decoupling=WEIGHTS)
    solution = search(problem, SearchSettings(screen=64, starts=2, hits=0, seed=0))
    assert solution.status == "optimal"
    prepared = prepare(problem)
    design = prepared.space.normalized(np.asarray(solution.design_values))
    rates = numeric(prepared, design)["rates"]
    directions = [m.direction for m in solution.optimal.modes]
    weights = np.array([2.0 if d in ("rz", "z") else 1.0 for d in directions])
    weighted = float((weights * (1 - rates)).sum())
    assert abs(weighted - (6 - rates.sum())) > 0.01  # the two differ here
    assert solution.optimal.decoupling == pytest.approx(weighted, rel=1e-9)
    assert solution.optimal.check("decoupling").value == pytest.approx(weighted, rel=1e-9)
    assert min(r for r in solution.search.results if r is not None) == pytest.approx(
        weighted, rel=1e-6
    )


def test_an_infeasible_sqp_start_hands_over_to_ipopt_and_reports_its_least_violation(tmp_path):
    """sqp's elastic mode gives up at its first QP (no point); IPOPT from the same start
    returns a design that violates less than the start, as the numeric re-analysis says, and
    the report calls it returned, not optimal. A search where no start is feasible says so."""
    from mountopt.optimize import search
    from mountopt.output.optimization import criteria_table, search_lines
    from mountopt.problem import SearchSettings

    problem = oem_with(tmp_path, "    min_decoupling: {default: 0.99}\n")
    solution = solve(prepare(problem))
    assert solution.status == "infeasible" and solution.solver == "ipopt"
    assert "sqp stopped short" in solution.return_status
    assert solution.optimal.violation < solution.initial.violation
    header, _ = criteria_table(solution)
    assert header[2] == "returned" and header[4] == "at the returned design"
    found = search(problem, SearchSettings(screen=64, starts=2, hits=0, seed=0))
    assert found.status != "optimal"
    assert search_lines(found.search)[0].startswith(
        "search: none of its 2 starts reached a verified local optimum"
    )


def test_the_pareto_front_keeps_the_files_per_mode_weights(tmp_path):
    """The front minimizes F1 as the file defines it: its points' F1 is sum w_j (1 - rate_j)
    of their own re-analysed rates (it took 6 - sum of rates, dropping the weights)."""
    from mountopt.optimize import pareto_front

    problem = oem_with(tmp_path, decoupling=WEIGHTS)
    front = pareto_front(problem, points=2)
    for point in front.points:
        rates = {m.direction: m.decoupling for m in point.optimal.modes}
        weighted = sum((2.0 if d in ("rz", "z") else 1.0) * (1 - r) for d, r in rates.items())
        assert point.optimal.decoupling == pytest.approx(weighted, rel=1e-12)
        assert point.optimal.check("decoupling").label.startswith("F1 = sum of w_j")
