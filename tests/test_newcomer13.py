"""The thirteenth newcomer's trial: what a new NVH engineer met following the README from a
wheel installed outside the source tree. Each defect's test failed before its fix."""

from __future__ import annotations

import json

import pytest
from builders import OEM_PATH
from conftest import run_cli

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


@pytest.mark.xfail(
    strict=True,
    reason="not fixed (see the newcomer13 report): the front's bounded solves keep the min-F1 "
    "end's mode order, while the min-F2 end lies in another (z and rz swapped)",
)
def test_every_bound_the_least_f2_design_meets_has_a_feasible_front_point(tmp_path):
    """Both ends are verified optima, and the min-F2 design meets every bound of the front
    (each is at least its F2), so no point of the front is infeasible: yet points 3-9 were
    reported `infeasible` and pareto exited 1."""
    from mountopt.optimize import pareto_front
    from mountopt.solvers import Status

    path = tmp_path / "own.yaml"
    path.write_text(OWN_ENGINE)
    front = pareto_front(load_problem(path), points=9)
    assert not front.ends_only
    assert [point.status for point in front.points] == [Status.OPTIMAL] * 9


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
