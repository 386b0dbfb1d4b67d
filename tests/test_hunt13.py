"""The thirteenth hostile-input hunt: names that YAML lets carry a line break, figures of one
run that share a file, ... Each defect's test failed before its fix."""

from __future__ import annotations

from builders import edited_oem
from hardening import assert_input_error, invoke


def _mount_named(name: str):
    def change(document):
        document["mounts"][3]["name"] = name  # left_front, which no other block names

    return change


def test_a_name_that_ends_in_a_line_break_is_refused(tmp_path):
    """`name: "left\\n"` (a double-quoted YAML string, or a block scalar) passed the name rule,
    whose `$` matches before a final line break: files named `modes_12dof\\n.csv`, and every
    message that named the mount broken over two lines."""
    problem = tmp_path / "p.yaml"
    problem.write_text(edited_oem(_mount_named("left\n")))
    out = tmp_path / "out"
    run = invoke("modes", problem, "--out", out)
    assert_input_error(run, "mounts[3].name: expected a name of letters")
    assert not out.exists()


def test_a_variant_name_that_ends_in_a_line_break_is_refused(tmp_path):
    def change(document):
        document["variants"]["9dof\n"] = document["variants"].pop("9dof")
        del document["reference"]

    problem = tmp_path / "p.yaml"
    problem.write_text(edited_oem(change))
    out = tmp_path / "out"
    run = invoke("modes", problem, "--out", out)
    assert_input_error(run, "variants.'9dof\\n': expected a name of letters")
    assert not out.exists()


def test_a_design_path_that_ends_in_a_line_break_is_refused(tmp_path):
    """`path: "mounts.left.stiffness\\n"` was taken as mounts.left.stiffness: report.md's
    table of the variables broke each of its rows over two lines."""

    def change(document):
        document["optimization"]["variables"][3]["path"] = "mounts.left.stiffness\n"

    problem = tmp_path / "p.yaml"
    problem.write_text(edited_oem(change))
    run = invoke("check", problem)
    assert_input_error(run, "optimization.variables[3].path: unknown path")
