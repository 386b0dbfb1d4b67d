"""The fourteenth hostile-input hunt: the Python API of the README's "From Python" beyond
prepare and solve (search, pareto_front, scaled_body), objects of one problem handed to
another's functions, normalized designs outside [0, 1], load cases that load nothing, the
negative-stiffness share of a normal tolerance, and statics checked by hand. Each defect's
test failed before its fix; the gravity along the crank axis and the rod's `w` (whose README
wording was wrong, not its number) check rules that held."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from builders import OEM_PATH
from hardening import invoke

from mountopt import optimize
from mountopt.errors import InputError
from mountopt.schema import load_problem
from mountopt.synthetic import scaled_body

VEHICLE13 = OEM_PATH.parent / "vehicle13.yaml"


@pytest.fixture(scope="module")
def vehicle13():
    return load_problem(VEHICLE13)


@pytest.mark.parametrize(
    ("call", "function"),
    [
        (lambda: optimize.search(str(OEM_PATH)), "search"),
        (lambda: optimize.pareto_front(str(OEM_PATH)), "pareto_front"),
        (lambda: scaled_body(str(OEM_PATH), "engine", 1.1), "scaled_body"),
    ],
)
def test_the_api_beyond_prepare_names_a_problem_it_cannot_use(call, function):
    """A path for a Problem: AttributeError "'str' object has no attribute 'optimization'"
    (or 'bodies') from deep inside, where prepare and solve said what they expected."""
    with pytest.raises(TypeError, match=rf"^{function}: expected a Problem"):
        call()


def test_search_names_settings_of_the_wrong_type(oem):
    """`search(problem, 8)` (the starts, for SearchSettings(starts=8)): AttributeError "'int'
    object has no attribute 'screen'" after the first solve."""
    with pytest.raises(TypeError, match=r"^search: settings: expected a SearchSettings"):
        optimize.search(oem, 8)


def test_a_solver_name_that_is_no_string_is_named(oem):
    """`prepare(problem, solver=3)`: CasADi's NotImplementedError "Wrong number or type of
    arguments for function 'has_nlpsol'"."""
    with pytest.raises(InputError) as raised:
        optimize.prepare(oem, solver=3)
    assert raised.value.messages[0].startswith("solver: expected a solver name"), raised.value


@pytest.mark.parametrize("points", [0, -2, 2.5, "3", True])
def test_the_fronts_points_are_checked_as_the_cli_checks_them(oem, points):
    """`points` 0 and -2 ran a front of 2 points without a word (`--points` refuses them);
    2.5 and "3" gave numpy's and Python's TypeErrors after both ends had been searched."""
    with pytest.raises(InputError) as raised:
        optimize.pareto_front(oem, points=points)
    assert raised.value.messages[0].startswith("points: "), raised.value


def test_a_prepared_problem_of_another_file_is_refused_by_its_argument(oem, vehicle13):
    """pareto_front(oem, front=prepare(vehicle13)) said "design: expected 18 numbers, got shape
    (19,)", an argument the caller never gave; search(oem, prepared=...) searched vehicle13's
    NLP and called it oem's."""
    other = optimize.prepare(vehicle13)
    for call, argument in (
        (lambda: optimize.pareto_front(oem, front=other), "front"),
        (lambda: optimize.search(oem, prepared=other), "prepared"),
    ):
        with pytest.raises(InputError) as raised:
            call()
        assert raised.value.messages[0].startswith(f"{argument}: prepared for another problem")


def test_a_solver_function_of_another_nlp_is_refused(oem, vehicle13):
    """solve(prepared, solver=create_solver(another problem's)) ran the other NLP's solver on
    this one's arguments: status failed from CasADi's size mismatch, or the solver was quietly
    replaced; a solver name gave "'str' object is not callable"."""
    full = optimize.prepare(oem, transcription="full")
    reduced = optimize.prepare(oem)
    other = optimize.create_solver(optimize.prepare(vehicle13))
    for prepared in (full, reduced):
        with pytest.raises(InputError) as raised:
            optimize.solve(prepared, solver=other)
        assert raised.value.messages[0].startswith("solver: built for another NLP"), raised.value
    with pytest.raises(TypeError, match=r"^solve: solver: expected a Function"):
        optimize.solve(full, solver="ipopt")


@pytest.mark.parametrize("value", [5.0, -1.0])
def test_a_normalized_design_outside_0_1_is_refused(oem, value):
    """A normalized design of 5 (or -1) in every variable: prepare took it and solve started
    there, outside the bounds, and reported not_converged (or infeasible, of a problem whose
    optimum it finds from the file's start)."""
    prepared = optimize.prepare(oem)
    design = np.full(prepared.space.size, value)
    for call in (
        lambda: optimize.prepare(oem, design=design),
        lambda: optimize.solve(prepared, design=design),
    ):
        with pytest.raises(InputError) as raised:
            call()
        message = raised.value.messages[0]
        assert message.startswith("design: normalized values lie in [0, 1]"), message
        assert message.endswith(f"got {value:g} to {value:g}"), message


def test_a_normalized_design_on_its_bounds_runs(oem):
    """The ends of the box themselves (and rounding beyond them) are designs."""
    prepared = optimize.prepare(oem)
    design = np.r_[0.0, 1.0 + 1e-13, np.full(prepared.space.size - 2, 0.5)]
    assert optimize.solve(prepared, design=design).status.value == "optimal"


def _with_load_case(tmp_path: Path, case: str) -> Path:
    text = OEM_PATH.read_text()
    start = text.index("load_cases:\n")
    end = text.index("\n\n", start)
    path = tmp_path / "case.yaml"
    path.write_text(text[:start] + f"load_cases:\n  none: {case}" + text[end:])
    return path


@pytest.mark.parametrize(
    "case",
    [
        "{gravity: [0, 0, 0]}",
        "{torque: {body: engine, moment: 0}}",
        "{loads: {engine: {force: [0, 0, 0], moment: [0, 0, 0]}}}",
    ],
)
def test_a_load_case_that_loads_nothing_warns(tmp_path, case):
    """A case of gravity 0, a torque of 0 or point loads of 0: `check` called it valid and
    `static` printed zeros within every limit, without a word."""
    path = _with_load_case(tmp_path, case)
    for command in ("check", "static"):
        run = invoke(command, path, "--out", tmp_path / "out") if command == "static" else None
        run = run or invoke(command, path)
        assert run.exit_code == 0, run.stderr
        assert "warning: load_cases.none: every load of the case is 0" in run.stderr, run.stderr


def test_a_load_case_of_gravity_along_the_crank_axis_balances_the_weight(tmp_path):
    """A rule that held: a gravity of 1 g along the crank axis (y) on the rigid-base variant;
    the mounts' forces, turned into vehicle axes, sum to m g (the powertrain's equilibrium)."""
    import json

    path = _with_load_case(tmp_path, "{gravity: [0, 1, 0]}")
    run = invoke("static", path, "--variant", "6dof", "--json", "--out", tmp_path / "out")
    assert run.exit_code == 0, run.stderr
    document = json.loads(run.stdout)
    problem = load_problem(path)
    mounts = {m.name: m for m in problem.mounts if m.connects[0] == "engine"}
    case = document["cases"][0]
    total = np.zeros(3)
    for element in case["mounts"]:
        if element["name"] in mounts:
            rotation = np.asarray(mounts[element["name"]].rotation)
            total += rotation.T @ np.asarray(element["force_n"])
    weight = problem.body("engine").mass * 9.80665 * np.array([0.0, 1.0, 0.0])
    assert len(mounts) == 3  # the force each exerts on the car body: the weight it carries
    np.testing.assert_allclose(total, weight, rtol=1e-3, atol=1e-6 * np.linalg.norm(weight))


@pytest.mark.parametrize(
    ("settings", "message"),
    [
        ({"starts": 0}, "settings.starts: must be at least 1, got 0"),
        ({"starts": -3}, "settings.starts: must be at least 1, got -3"),
        ({"starts": 2.5}, "settings.starts: expected a whole number, got float 2.5"),
        ({"seed": -1}, "settings.seed: must be at least 0, got -1"),
    ],
)
def test_search_settings_of_a_script_take_the_files_rules(oem, settings, message):
    """`search(problem, SearchSettings(starts=0))` (the README's SearchSettings): ValueError
    "min() arg is an empty sequence"; 2.5 starts gave "'float' object cannot be interpreted as
    an integer", a seed of -1 numpy's "expected non-negative integer"."""
    from mountopt.problem import SearchSettings

    with pytest.raises(InputError) as raised:
        optimize.search(oem, SearchSettings(**settings))
    assert list(raised.value.messages) == [message]


@pytest.mark.parametrize("path", [3, None])
def test_load_problem_names_a_path_it_cannot_use(path):
    """pathlib's "expected str, bytes or os.PathLike object, not int", which named neither
    the function nor its argument (None was read as a file named 'None' first)."""
    with pytest.raises(TypeError, match=r"^load_problem: expected a path"):
        load_problem(path)


def test_the_share_of_samples_with_a_negative_stiffness_counts_every_axis_drawn(tmp_path):
    """A normal +-90 % on every axis of oem's 7 mounts said "a negative stiffness in about
    0.043 % of the samples": that is one axis's share (Phi(-3 / 0.9)), and each sample draws
    21 axes. Here `default` covers 6 mounts (18 axes) and `left` one axis at 90 %; the shares
    are checked against draws of u ~ N(0, 1/3) by the mount."""
    from scipy.stats import norm

    text = OEM_PATH.read_text().replace(
        "  stiffness_percent: 10\n  distribution: uniform",
        "  stiffness_percent: {default: 90, left: [90, 1, 1]}\n  distribution: normal",
        1,
    )
    path = tmp_path / "wide.yaml"
    path.write_text(text)
    run = invoke("check", path)
    assert run.exit_code == 0, run.stderr
    one_axis = norm.cdf(-3 / 0.9)
    draws = np.random.default_rng(1).normal(0.0, 1 / 3, (400_000, 21))
    negative = 1 + 0.9 * draws <= 0
    for field, axes, covered, shown in (("default", 18, 18, "0.77"), ("left", 1, 3, "0.043")):
        assert 1 - (1 - one_axis) ** axes == pytest.approx(float(shown) / 100, rel=0.01)
        assert np.mean(np.any(negative[:, :axes], axis=1)) == pytest.approx(
            float(shown) / 100, rel=0.15
        )
        assert (
            f"tolerances.stiffness_percent.{field}: a normal +-90 % (3 sigma) draws a negative "
            f"stiffness in about {shown} % of the samples, on any of the {covered} axes it covers"
        ) in run.stderr, run.stderr


def test_a_rods_static_w_is_its_shortening_as_the_readme_says(tmp_path):
    """The README called a rod's `w` deflection in `static` its stretch; it is d'δ / |d| with
    δ = u_A(end 1) - u_B(end 2), positive where the rod shortens. Checked here against the
    ends' displacements by hand (u + θ x (r - cg) of each body) and f = k_s w with the
    bushings in series, k_s = k1 k2 / (k1 + k2) / 1.3."""
    import json

    import yaml

    document = yaml.safe_load(OEM_PATH.read_text())
    ends = np.array([[1400.0, 300.0, 100.0], [1400.0, 500.0, 100.0]])
    rod = {"ends": ends.tolist(), "stiffness": [500, 1000]}
    document["mounts"].append({"name": "strut", "connects": ["engine", "body"], "rod": rod})
    path = tmp_path / "strut.yaml"
    path.write_text(yaml.safe_dump(document))
    run = invoke("static", path, "--case", "wot_first", "--json", "--out", tmp_path / "out")
    assert run.exit_code == 0, run.stderr
    case = json.loads(run.stdout)["cases"][0]
    problem = load_problem(path)

    def moved(body: str, point: np.ndarray) -> np.ndarray:
        shown = case["bodies"][body]
        rotation = np.radians(shown["rotation_deg"])
        arm = point - 1e3 * np.asarray(problem.body(body).cg)
        return np.asarray(shown["translation_mm"]) + np.cross(rotation, arm)

    axis = (ends[1] - ends[0]) / np.linalg.norm(ends[1] - ends[0])
    lengthening = (moved("body", ends[1]) - moved("engine", ends[0])) @ axis
    strut = next(m for m in case["mounts"] if m["name"] == "strut")
    assert abs(lengthening) > 0.01  # the case moves the rod: the sign is seen
    np.testing.assert_allclose(strut["deflection_mm"], [0, 0, -lengthening], atol=1e-9)
    stiffness = 500 * 1000 / 1500 / 1.3  # N/mm
    np.testing.assert_allclose(strut["force_n"][2], stiffness * -lengthening, rtol=1e-9)
