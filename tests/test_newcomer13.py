"""The thirteenth newcomer's trial: what a new NVH engineer met following the README from a
wheel installed outside the source tree. Each defect's test failed before its fix."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
import yaml
from builders import OEM_PATH, edited_oem, oracle_input
from conftest import run_cli
from exudyn_oracle import exudyn_frequencies
from hardening import invoke

from mountopt.errors import InputError
from mountopt.schema import load_problem

# The README's torque-rod example ("Elements"), with its `rod` key misspelt `rods`.
RODS_TYPO = """\
name: A 150 kg engine on two mounts and a torque rod
bodies:
  engine: {mass: 150, cg: [0, 0, 0], inertia: {tensor: [[6, 0.2, 0], [0.2, 4, 0], [0, 0, 5]]}}
mounts:
  - {name: left, connects: [engine, ground], position: [0, -350, 150], stiffness: [100, 150, 200]}
  - {name: right, connects: [engine, ground], position: [0, 350, 150], stiffness: [100, 150, 200]}
  - name: rod
    connects: [engine, ground]
    rods: {ends: [[300, 0, -100], [550, 0, -100]], stiffness: [800, 2000]}
"""


def test_a_misspelt_rod_key_suggests_rod_and_names_the_rod_form(tmp_path):
    """A mount entry without `rod` is read as a point mount, whose allowed keys left out
    `rod`: `rods:` got no "did you mean", and the message never said that torque rods exist."""
    path = tmp_path / "rods.yaml"
    path.write_text(RODS_TYPO)
    with pytest.raises(InputError) as error:
        load_problem(path)
    (message,) = [m for m in error.value.messages if m.startswith("mounts[2]")]
    assert "unknown key 'rods' (did you mean 'rod'?)" in message
    assert "or rod (a torque rod: name, connects, rod, loss_factor)" in message
    assert message.endswith("(line 9)")


# The README's schema, a newcomer's own problem: a 120 kg engine on three damped mounts on a
# rigid base, its stiffnesses designed, F2 the engine's own CG response.
OWN_ENGINE = """\
name: My 120 kg engine on three mounts
powertrain: {body: engine, crank_axis: [0, 1, 0]}
bodies:
  engine:
    mass: 120
    cg: [0, 0, 0]
    inertia: {xx: 5.0, yy: 3.0, zz: 4.5, xy: 0.1, xz: 0.2, yz: 0.05}
mounts:
  - {name: left, connects: [engine, ground], position: [-100, -300, 150],
     stiffness: [100, 150, 200], loss_factor: 0.1}
  - {name: right, connects: [engine, ground], position: [-100, 300, 150],
     stiffness: [100, 150, 200], loss_factor: 0.1}
  - {name: rear, connects: [engine, ground], position: [250, 0, -50],
     stiffness: [150, 80, 120], loss_factor: 0.1}
optimization:
  variables:
    - {path: mounts.left.stiffness, lower: [70, 100, 140], upper: [130, 200, 260]}
    - {path: mounts.right.stiffness, lower: [70, 100, 140], upper: [130, 200, 260]}
    - {path: mounts.rear.stiffness, lower: [100, 50, 80], upper: [200, 110, 160]}
  objective:
    decoupling: {weight: 1.0}
    body_response: {weight: 0, excitation: idle, body: engine}
excitations:
  idle: {frequency_hz: 25, loads: {engine: {force: [0, 0, 100], moment: [0, 50, 0]}}}
"""


def _with_design(document: dict, design: dict) -> dict:
    """The problem document with a front point's stiffnesses (file units, by path)."""
    mounts = {m["name"]: m for m in document["mounts"]}
    for path, value in design.items():
        _, name, field = path.split(".")
        mounts[name][field] = list(value)
    return document


def test_every_bound_the_least_f2_design_meets_has_a_feasible_front_point(tmp_path):
    """Both ends are verified optima, and the min-F2 design meets every bound of the front
    (each is at least its F2), so no point of the front is infeasible: yet points 3-9 were
    reported `infeasible` and pareto exited 1. The min-F2 end has z and rz in the other order,
    which the sweep from min F1 cannot cross into; the bounds are now swept from that end too.
    Each point is checked by Exudyn: its F2 within its bound, its modes in the 5-15 Hz band
    and at least 1 Hz apart."""
    from test_f2_reporting import exudyn_f2_mm

    from mountopt.optimize import FrontEnd, pareto_front
    from mountopt.solvers import Status

    path = tmp_path / "own.yaml"
    path.write_text(OWN_ENGINE)
    front = pareto_front(load_problem(path), points=9)
    assert not front.ends_only
    assert [point.status for point in front.points] == [Status.OPTIMAL] * 9
    assert front.reached_from[0] is FrontEnd.MIN_F1 and front.reached_from[-1] is FrontEnd.MIN_F2
    scale_mm = exudyn_f2_mm(path)
    assert front.response_scale_mm == pytest.approx(scale_mm, rel=1e-9)
    problem = load_problem(path)
    for k, (epsilon, point) in enumerate(zip(front.epsilons, front.points, strict=True)):
        designed = tmp_path / f"point{k}.yaml"
        designed.write_text(yaml.safe_dump(_with_design(yaml.safe_load(OWN_ENGINE), point.design)))
        assert exudyn_f2_mm(designed) <= epsilon * scale_mm * (1 + 1e-7)
        hz = exudyn_frequencies(*oracle_input(load_problem(designed), problem.variants[0]))
        assert hz.min() >= 5 - 1e-6 and hz.max() <= 15 + 1e-6, hz
        assert np.diff(hz).min() >= 1 - 1e-6, hz


def test_a_front_whose_ends_share_an_order_is_swept_once_from_min_f1(oem):
    """oem's two ends lie in one mode order and its first sweep succeeds: no second sweep."""
    from mountopt.optimize import FrontEnd, pareto_front

    front = pareto_front(oem, points=3)
    assert front.reached_from == (FrontEnd.MIN_F1,) * 3


def test_a_re_solve_of_an_optimum_counts_one_iteration_in_the_singular(tmp_path):
    """The README's re-solve of an optimized.yaml takes one SQP iteration (its start is the
    optimum): the summary said `1 iterations`, and report.md `1 iterations (the best
    start's)` of a run that had one start."""
    first, again = tmp_path / "first", tmp_path / "again"
    assert run_cli("solve", OEM_PATH, "--local", "--out", first).returncode == 0
    run = run_cli("solve", first / "optimized.yaml", "--local", "--out", again)
    assert run.returncode == 0, run.stderr
    assert json.loads((again / "solution.json").read_text())["iterations"] == 1
    assert "), 1 iteration, solve " in run.stdout
    assert "(reduced transcription), 1 iteration.\n" in (again / "report.md").read_text()


def _suggested_block(message: str) -> dict:
    """The `body_response: {...}` block that the message asks for, as YAML reads it."""
    return yaml.safe_load(re.search(r"write `(body_response: \{.*?\})`", message).group(1))


@pytest.mark.parametrize(
    ("text", "moving_body"),
    [
        (
            OWN_ENGINE.replace(
                "    body_response: {weight: 0, excitation: idle, body: engine}\n", ""
            ),
            False,
        ),
        (
            edited_oem(lambda d: d["optimization"]["objective"].pop("body_response")),
            True,
        ),
    ],
    ids=["rigid base", "elastic body"],
)
def test_the_fronts_missing_response_message_gives_a_block_that_runs(tmp_path, text, moving_body):
    """On a rigid base the suggested `{weight: 0, excitation: ...}` led straight to a second
    error (no body but the powertrain moves, so F2 has no default body): the block it gives
    now names the powertrain where it must, and the file's one excitation by name."""
    from mountopt.optimize import prepare

    path = tmp_path / "front.yaml"
    path.write_text(text)
    with pytest.raises(InputError) as error:
        prepare(load_problem(path), bound_response=True)
    (message,) = error.value.messages
    block = _suggested_block(message)
    assert ("body" in block["body_response"]) is not moving_body
    document = yaml.safe_load(text)
    if block["body_response"]["excitation"] == "<one of the file's excitations>":  # the user's pick
        block["body_response"]["excitation"] = next(iter(document["excitations"]))
    document["optimization"]["objective"].update(block)
    path.write_text(yaml.safe_dump(document, sort_keys=False))
    prepare(load_problem(path), bound_response=True)  # no error: the front can be traced


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (
            ("isolation", OEM_PATH, "--excitation", "idel"),
            "--excitation: unknown excitation 'idel' (did you mean 'idle'?) "
            "(known: idle, idle_to_drive)",
        ),
        (
            ("modes", OEM_PATH, "--variant", "12dfo"),
            "--variant: unknown variant '12dfo' (did you mean '12dof'?)",
        ),
        (
            ("sweep", OEM_PATH, "--mounts", "left,rigth"),
            "--mounts: unknown mount 'rigth' (did you mean 'right'?)",
        ),
        (
            ("frf", OEM_PATH, "--excitation", "idl"),
            "--excitation: unknown excitation 'idl' (did you mean 'idle'?)",
        ),
        (
            ("static", OEM_PATH, "--case", "curbb"),
            "--case: unknown load case 'curbb' (did you mean 'curb'?)",
        ),
    ],
    ids=["isolation excitation", "variant", "sweep mounts", "frf excitation", "load case"],
)
def test_a_misspelt_name_on_the_command_line_gets_a_did_you_mean(args, expected):
    """File fields suggested the likely name; the flags that take the file's names listed
    the known ones and suggested none."""
    run = invoke(*args)
    assert run.exit_code == 2 and run.exception is None
    assert expected in run.stderr, run.stderr


def test_the_modes_table_of_a_one_dof_variant_has_no_blank_title_line(tmp_path):
    """A body with one free DOF has no group title (its column reads `engine.z`): the line of
    titles above the header was printed blank, a second empty line before the table."""
    document = yaml.safe_load(OWN_ENGINE)
    document["variants"] = {"bounce": {"free": {"engine": ["z"]}}}
    path = tmp_path / "bounce.yaml"
    path.write_text(yaml.safe_dump(document, sort_keys=False))
    run = invoke("modes", path)
    assert run.exit_code == 0, run.stderr
    lines = run.stdout.splitlines()
    header = next(k for k, line in enumerate(lines) if line.startswith("mode "))
    assert lines[header - 1] == "" and lines[header - 2].startswith("variant bounce: 1 DOF")
    assert lines[header].split()[-1] == "engine.z"


@pytest.mark.parametrize(
    ("response_weight", "tail"),
    [(0, "so nothing is optimized"), (1, "only the other objective terms")],
)
def test_a_single_dof_variant_warns_that_f1_cannot_move(tmp_path, response_weight, tail):
    """With one free DOF the one mode is all of the motion: every design decouples it fully,
    so F1 was 0 -> 0 and a solve took 0 iterations, without a word. The closed form: the
    energy fraction of a one-DOF mode in that DOF is 1, checked on a design off the start."""
    document = yaml.safe_load(OWN_ENGINE)
    document["variants"] = {"bounce": {"free": {"engine": ["z"]}}}
    document["optimization"]["variant"] = "bounce"
    document["optimization"]["objective"]["body_response"]["weight"] = response_weight
    path = tmp_path / "bounce.yaml"
    path.write_text(yaml.safe_dump(document, sort_keys=False))
    problem = load_problem(path)
    (warning,) = [w for w in problem.warnings if w.startswith("optimization.variant")]
    assert "'bounce' frees a single DOF" in warning and tail in warning
    document["mounts"][0]["stiffness"] = [130, 200, 260]
    path.write_text(yaml.safe_dump(document, sort_keys=False))
    run = invoke("modes", path, "--variant", "bounce", "--json")
    (mode,) = json.loads(run.stdout)["modes"]
    assert mode["decoupling"] == 1.0


def test_check_warns_of_a_body_name_that_frf_refuses(tmp_path):
    """frf refuses a body named `forces` (its response figure would be the forces' file), but
    check called the file valid without a word: it now warns, with frf's own message."""
    path = tmp_path / "forces.yaml"
    path.write_text(OWN_ENGINE.replace("engine", "forces"))
    checked = invoke("check", path)
    assert checked.exit_code == 0, checked.stderr
    refused = invoke("frf", path, "--excitation", "idle", "--out", tmp_path / "frf")
    assert refused.exit_code == 2 and not (tmp_path / "frf").exists()
    (message,) = [line for line in refused.stderr.splitlines() if "bodies.forces" in line]
    assert message.replace("error: ", "warning: ") in checked.stderr.splitlines()


def test_counts_of_one_and_a_held_component_read_as_written(tmp_path):
    """`Monte Carlo: 1 samples`, and a held scalar component shown as a list, `([120])`."""
    document = yaml.safe_load(OWN_ENGINE)
    document["optimization"]["variables"].append(
        {"path": "mounts.rear.stiffness.w", "lower": 120, "upper": 120}
    )
    document["optimization"]["variables"][2] = {
        "path": "mounts.rear.stiffness.u",
        "lower": 100,
        "upper": 200,
    }
    document["tolerances"] = {"stiffness_percent": 10}
    path = tmp_path / "held.yaml"
    path.write_text(yaml.safe_dump(document, sort_keys=False))
    (warning,) = [w for w in load_problem(path).warnings if "is held" in w]
    assert "lower equals upper (120), so mounts.rear.stiffness.w is held at that value" in warning
    run = invoke("robustness", path, "--samples", "1", "--out", tmp_path / "out")
    assert run.exit_code == 0, run.stderr
    assert "Monte Carlo: 1 sample (seed 0)" in run.stdout


def test_a_sweep_of_one_factor_prints_its_columns_once(tmp_path):
    """With one factor the smallest and the largest are the same: each column was printed
    twice, under the same name. The values are the two-factor run's at that factor."""
    args = ("sweep", OEM_PATH, "--mounts", "left", "--directions", "w")
    one = invoke(*args, "--factors", "2", "--out", tmp_path / "one")
    two = invoke(*args, "--factors", "1,2", "--out", tmp_path / "two")
    assert one.exit_code == 0 and two.exit_code == 0, one.stderr
    assert "at the one factor" in one.stdout
    header_one, row_one = _table(one.stdout)
    header_two, row_two = _table(two.stdout)
    assert len(set(header_one)) == len(header_one) == 1 + len(MODE_DIRECTIONS)
    assert header_one[1:] == header_two[-len(MODE_DIRECTIONS) :]
    assert row_one[1:] == row_two[-len(MODE_DIRECTIONS) :]


MODE_DIRECTIONS = ("x", "y", "z", "rx", "ry", "rz")


def _table(stdout: str) -> tuple[list[str], list[str]]:
    """The sweep table's header (each 'direction xfactor' one name) and its one row."""
    lines = stdout.splitlines()
    rule = next(k for k, line in enumerate(lines) if line.startswith("-----"))
    header = lines[rule - 1].split()
    header = [header[0]] + [" ".join(header[k : k + 2]) for k in range(1, len(header), 2)]
    return header, lines[rule + 1].split()


def test_a_least_f2_end_a_relaxation_beyond_its_bounds_still_starts_the_second_sweep(
    tmp_path, monkeypatch
):
    """An interior-point solver's optimum may sit up to its bound relaxation (IPOPT's 1e-8)
    beyond a bound; `prepare` refuses a start design outside [0, 1], so the second sweep
    must start from the end clipped to its bounds, not fail."""
    from dataclasses import replace

    from mountopt.optimize import FrontEnd, pareto
    from mountopt.solvers import Status

    real = pareto.explore
    calls = []

    def nudged(problem, **kwargs):
        found = real(problem, **kwargs)
        calls.append(problem)
        if len(calls) > 1:  # the min-F1 end: as found
            return found
        space = pareto.prepare(problem).space
        values = found.solution.design_values
        beyond = values + 1e-8 * space.span * np.isclose(values, space.upper)
        assert np.any(beyond > space.upper)  # the min-F2 end has variables on an upper bound
        return replace(found, solution=replace(found.solution, design_values=beyond))

    monkeypatch.setattr(pareto, "explore", nudged)
    path = tmp_path / "own.yaml"
    path.write_text(OWN_ENGINE)
    front = pareto.pareto_front(load_problem(path), points=9)
    assert [point.status for point in front.points] == [Status.OPTIMAL] * 9
    assert front.reached_from[-1] is FrontEnd.MIN_F2
