"""The thirteenth newcomer's trial: what a new NVH engineer met following the README from a
wheel installed outside the source tree. Each defect's test failed before its fix."""

from __future__ import annotations

import pytest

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
