"""The fifth hostile-input hunt: per-case limits, export, frequency-dependent mounts and the
CLI's flags, as a user meets them. Each test failed before its fix, but the last, which
checks a rule that held."""

from __future__ import annotations

import pytest
import yaml
from builders import OEM_PATH, solve_nl, written
from conftest import run_cli
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mountopt import export, optimize, schema
from mountopt.errors import InputError


def _oem(tmp_path, change, name="p.yaml"):
    document = yaml.safe_load(OEM_PATH.read_text())
    change(document)
    return written(tmp_path / name, document)


def _case_limit_only(document):
    """static_limits with one load case's own force limit on one mount, none at the top level:
    the NLP's rows of that mount in the other cases are bounded on neither side."""
    document["limits"] = None
    document["load_cases"]["curb"]["limits"] = {"force_n": {"left": [600, 600, 600]}}
    document["optimization"]["constraints"]["static_limits"] = True


def test_nl_export_leaves_out_the_rows_a_case_does_not_limit(tmp_path):
    """The .nl export raised ValueError (a traceback, exit 1) on a row with no finite bound;
    the rows that constrain nothing are left out, and the .nl solves to `solve`'s optimum
    (where the curb case's force limit is active)."""
    problem = schema.load_problem(_oem(tmp_path, _case_limit_only))
    prepared = optimize.prepare(problem, transcription="full")
    solution = optimize.solve(prepared)
    assert solution.status == "optimal", solution.message
    nlp = export.prepared_nlp(prepared)
    free = [
        n
        for n, lo, up in zip(nlp.constraint_names, nlp.lbg, nlp.ubg, strict=True)
        if lo == -float("inf") and up == float("inf")
    ]
    assert "force_kn[wot_first][left.u]" in free
    export.export_problem(problem, ("nl",), tmp_path, "p")
    rows = (tmp_path / "p.row").read_text().splitlines()[:-1]
    assert sorted(rows) == sorted(set(nlp.constraint_names) - set(free))
    objective, success = solve_nl(tmp_path / "p.nl")
    assert success
    assert objective == pytest.approx(solution.objective, rel=1e-6)


def test_export_cli_with_a_case_limit_only_exits_0(tmp_path):
    path = _oem(tmp_path, _case_limit_only)
    result = run_cli("export", path, "--format", "nl", "--out", tmp_path / "out")
    assert result.returncode == 0, result.stderr
    assert "Traceback" not in result.stderr


@pytest.fixture(scope="module")
def oem():
    return schema.load_problem(OEM_PATH)


def test_sweep_takes_each_factor_once_in_order(oem):
    """Factors given out of order were swept and drawn in that order (the figure's line went
    back and forth), and a repeated mount, axis or factor repeated its rows."""
    from mountopt.studies import sweep

    result = sweep.stiffness_sweep(
        oem, "6dof", factors=[10, 0.1, 1, 1], mounts=["left", "left"], directions=["u", "u"]
    )
    assert result.factors == (0.1, 1.0, 10.0)
    assert [(c.mount, c.component) for c in result.cases] == [("left", "u")]


def test_frf_variants_named_twice_are_studied_once(oem):
    from mountopt.studies import frf

    study = frf.frequency_response(oem, "idle", ["6dof", "6dof"], (1.0, 5.0), 3, 0.1)
    assert [r.variant for r in study.responses] == ["6dof"]


def test_an_error_in_the_design_file_says_it_is_the_design_files(tmp_path):
    """`robustness P --design D`: D's field errors read as P's (nothing named D)."""

    def out_of_bounds(document):
        document["mounts"][0]["stiffness"] = [1000, 1000, 1000]

    design = _oem(tmp_path, out_of_bounds, "design.yaml")
    result = run_cli(
        "robustness", OEM_PATH, "--design", design, "--samples", "10", "--out", tmp_path / "o"
    )
    assert result.returncode == 2
    errors = [line for line in result.stderr.splitlines() if line.startswith("error:")]
    assert errors and all(line.startswith("error: --design: ") for line in errors), errors
    assert "optimization.variables[3].upper" in errors[0]
    assert not (tmp_path / "o").exists()


STRUT = {
    "name": "strut",
    "connects": ["engine", "body"],
    "rod": {"ends": [[1400, 300, 100], [1400, 500, 100]], "stiffness": [500, 1000]},
}


@pytest.mark.parametrize(
    ("block", "field", "what"),
    [
        (
            lambda d: d["limits"]["force_n"].update(strut=[100, 100, 100]),
            "limits.force_n",
            "limits",
        ),
        (
            lambda d: d["load_cases"]["curb"].update(
                limits={"deflection_mm": {"strut": [5, 5, 5]}}
            ),
            "load_cases.curb.limits.deflection_mm",
            "limits",
        ),
        (
            lambda d: d.update(tolerances={"stiffness_percent": {"strut": 10}}),
            "tolerances.stiffness_percent",
            "tolerances",
        ),
    ],
    ids=["limits", "case_limits", "tolerances"],
)
def test_a_torque_rod_in_a_per_mount_block_is_named_as_a_rod(tmp_path, block, field, what):
    """A rod named in `limits` or `tolerances` was an 'unknown mount', though the file
    defines it; these blocks apply to mounts only (README: "limits apply to mounts")."""

    def change(document):
        document["mounts"].append(STRUT)
        block(document)

    with pytest.raises(InputError) as raised:
        schema.load_problem(_oem(tmp_path, change))
    assert f"{field}.strut: 'strut' is a torque rod; {what} apply to mounts only" in str(
        raised.value
    )


def test_a_mistyped_mount_in_limits_gets_a_suggestion(tmp_path):
    def change(document):
        document["limits"]["force_n"]["lefft"] = [1, 1, 1]

    with pytest.raises(InputError, match=r"unknown mount 'lefft' \(did you mean 'left'\?\)"):
        schema.load_problem(_oem(tmp_path, change))


def test_a_binary_number_of_yaml_1_1_is_refused():
    """PyYAML reads 0b10010110 as 150; YAML 1.2 reads it as text. It slipped past the check
    of YAML 1.1-only numbers (a 150 kg engine from `mass: 0b10010110`)."""
    from mountopt.io import yaml as problem_yaml

    with pytest.raises(InputError, match=r"'0b10010110' is a number only in YAML 1\.1"):
        problem_yaml.read_yaml("mass: 0b10010110\n", "x.yaml")
    assert problem_yaml.read_yaml("mass: 0x96\n", "x.yaml").values["mass"] == 150  # 1.2 too


def _still_order(document):
    document["excitations"]["idle_to_drive"]["torque"]["amplitude"] = 0
    document["excitations"]["idle_to_drive"]["force"] = {"amplitude": 0}


@pytest.mark.parametrize(
    ("change", "field"),
    [
        (
            lambda d: (
                _still_order(d),
                d["optimization"]["constraints"].update(
                    isolation_db={"excitation": "idle_to_drive", "min": 10, "points": 5}
                ),
            ),
            "optimization.constraints.isolation_db.excitation",
        ),
        (
            lambda d: (
                _still_order(d),
                d["optimization"]["objective"].update(
                    transmitted_force={"excitation": "idle_to_drive", "weight": 1, "points": 5}
                ),
            ),
            "optimization.objective.transmitted_force.excitation",
        ),
        (
            lambda d: d["excitations"]["idle"]["loads"].update(
                engine={"force": [0, 0, 0], "moment": [0, 0, 0]}
            ),
            "optimization.objective.body_response.excitation",
        ),
    ],
    ids=["isolation_db", "transmitted_force", "body_response"],
)
def test_a_criterion_on_an_excitation_that_moves_nothing_is_refused(tmp_path, change, field):
    """Zero loads: isolation_db wrote NaN into solution.json (a traceback), pareto divided by
    F2 = 0 (a traceback), and weighted F2 or transmitted force stopped the solver at
    Invalid_Number_Detected (sqrt at 0), all exit 1."""
    path = _oem(tmp_path, change)
    with pytest.raises(InputError, match=rf"{field}: '\w+' moves nothing in variant '12dof'"):
        schema.load_problem(path)
    command = "pareto" if field.endswith("body_response.excitation") else "solve"
    result = run_cli(command, path, "--out", tmp_path / "out")
    assert result.returncode == 2 and "Traceback" not in result.stderr, result.stderr
    assert not (tmp_path / "out").exists()


def test_an_excitation_on_a_held_body_moves_nothing(tmp_path):
    def change(document):
        document["excitations"]["idle_to_drive"]["body"] = "body"
        document["optimization"]["variant"] = "6dof"
        document["optimization"]["objective"] = {
            "transmitted_force": {"excitation": "idle_to_drive", "weight": 1, "points": 5}
        }

    with pytest.raises(InputError, match=r"acts on 'body', which is held"):
        schema.load_problem(_oem(tmp_path, change))


def test_frf_and_isolation_warn_of_an_excitation_of_zero_loads(tmp_path):
    """Odd but legal: the study runs, but said nothing of its all-zero (or empty) tables."""

    def change(document):
        document["excitations"]["idle"]["loads"]["engine"] = {"force": [0, 0, 0]}
        document["excitations"]["idle_to_drive"]["torque"]["amplitude"] = 0
        document["excitations"]["idle_to_drive"]["force"] = {"amplitude": 0}
        document["optimization"]["objective"]["body_response"] = {"weight": 0}

    path = _oem(tmp_path, change)
    frf = run_cli("frf", path, "--excitation", "idle", "--points", "3", "--out", tmp_path / "f")
    assert frf.returncode == 0, frf.stderr
    assert "warning: excitations.idle.loads.engine: every force and moment is 0" in frf.stderr
    isolation = run_cli(
        "isolation", path, "--excitation", "idle_to_drive", "--points", "3", "--out", tmp_path / "i"
    )
    assert isolation.returncode == 0, isolation.stderr
    assert "warning: excitations.idle_to_drive: its torque and force amplitudes are 0" in (
        isolation.stderr
    )


def test_an_inertia_too_small_for_any_body_of_its_mass_warns(tmp_path):
    """The engine's moments typed in t m^2 (1e-3 of kg m^2) gave rotational modes at 200-500
    Hz without a word: a radius of gyration of 7.75 mm, where a solid osmium sphere of 168.8 kg
    (radius 121 mm) has sqrt(2/5) 121 = 76.7 mm."""

    def change(document):
        inertia = document["bodies"]["engine"]["inertia"]
        document["bodies"]["engine"]["inertia"] = {k: v * 1e-3 for k, v in inertia.items()}

    problem = schema.load_problem(_oem(tmp_path, change))
    (warning,) = [w for w in problem.warnings if w.startswith("bodies.engine.inertia")]
    assert "radius of gyration" in warning and "7.75 mm" in warning and "76.7 mm" in warning
    plain = schema.load_problem(OEM_PATH)
    assert not any("osmium" in w for w in plain.warnings)


def test_a_matrix_just_beyond_the_orthonormal_tolerance_says_by_how_much(tmp_path):
    """|T T' - I| = 0.0201 read '0.020 > 0.02'."""

    def change(document):
        document["mounts"][0]["orientation"] = {"matrix": [[1.01, 0, 0], [0, 1, 0], [0, 0, 1]]}

    with pytest.raises(InputError, match=r"\|T T' - I\| = 0\.0201 > 0\.02"):
        schema.load_problem(_oem(tmp_path, change))


# --- per-case limits: the documented rule, over random blocks -------------------------------

MOUNTS = ["left", "right", "rear", "left_front", "right_front", "left_rear", "right_rear"]
LIMIT = st.one_of(st.none(), st.integers(1, 50).map(lambda v: [v, v + 1, v + 2]))
BLOCK = st.dictionaries(st.sampled_from([*MOUNTS, "default"]), LIMIT, max_size=4)


def _expected(top: dict | None, case: dict | None, mount: str):
    """README: a mount the case names takes the case's value; with a `default` in the case,
    every mount it does not name takes that default; else the top-level rule (the mount's
    own, else `default`, else none)."""
    if case is not None and (mount in case or "default" in case):
        return case.get(mount, case.get("default"))
    top = top or {}
    return top.get(mount, top.get("default"))


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(top=st.one_of(st.none(), BLOCK), case=st.one_of(st.none(), BLOCK), kind=st.booleans())
def test_case_limits_follow_the_documented_rule(top, case, kind):
    key, attribute, scale = (
        ("deflection_mm", "deflection", 1e-3) if kind else ("force_n", "force", 1)
    )
    document = yaml.safe_load(OEM_PATH.read_text())
    document["limits"] = None if top is None else {key: top}
    if case is not None:
        document["load_cases"]["curb"]["limits"] = {key: case}
    problem = schema.problem_from_document(document, "random.yaml")
    curb = next(c for c in problem.load_cases if c.name == "curb")
    other = next(c for c in problem.load_cases if c.name == "wot_first")
    for index, mount in enumerate(m.name for m in problem.mounts):
        for chosen, block in ((curb, case), (other, None)):
            limits = chosen.limits if chosen.limits is not None else problem.limits
            value = limits.of(attribute, index)
            expected = _expected(top, block, mount)
            assert value == (
                None if expected is None else pytest.approx([v * scale for v in expected])
            )
