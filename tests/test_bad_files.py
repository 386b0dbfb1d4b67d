"""Regression tests of issue 13, input files: each case of the fuzz run, as a file like the one
described. Every one exits 2 with the field (or the file) and the line named, and no traceback."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
import yaml
from conftest import OEM
from hardening import assert_clean, assert_input_error, invoke, line_of, oem_text, write

from mountopt import limits
from mountopt.analysis.modal import analyse
from mountopt.io import yaml as problem_yaml
from mountopt.model import build_system
from mountopt.output.files import to_json
from mountopt.output.modes import modes_document
from mountopt.schema import load_problem

COMMANDS = ("check", "modes", "solve")
PROBLEMS = OEM.parent

ALIAS_BOMB = "\n".join(
    ['a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]']
    + [
        f"{key}: &{key} [{', '.join([f'*{previous}'] * 9)}]"
        for previous, key in zip("abcdefgh", "bcdefghi", strict=True)
    ]
    + ["name: bomb", ""]
)


@pytest.mark.parametrize("command", COMMANDS)
def test_an_alias_bomb_is_refused_at_once(tmp_path, command):
    path = write(tmp_path, "bomb.yaml", ALIAS_BOMB)
    run = invoke(command, path, "--json")
    assert_input_error(run, "anchors and aliases (&name, *name) are not allowed", "(line ")


def test_an_alias_inside_a_real_problem_is_refused_with_its_line(tmp_path):
    text = oem_text().replace("  - name: right\n", "  - &right\n    name: right\n", 1)
    text = text.replace("  - name: rear\n", "  - *right\n  - name: rear\n", 1)
    run = invoke("check", write(tmp_path, "alias.yaml", text))
    assert_input_error(run, "anchors and aliases", "(line ")


def test_a_misspelt_key_is_placed_on_its_own_line_not_its_mappings(tmp_path):
    typo = "    stifness: [85, 166, 105]"
    text = oem_text().replace("    stiffness: [85, 166, 105]", typo, 1)
    line = text.splitlines().index(typo) + 1
    assert line > line_of("  - name: right")  # the mapping starts lines above the key
    run = invoke("check", write(tmp_path, "typo.yaml", text))
    assert_input_error(run, "mounts[1]: unknown key 'stifness'", f"(line {line})")


@pytest.mark.parametrize(
    "text", ["? [a, b]\n: 1\n", "? {a: 1}\n: 1\n", "name: x\nbodies: {? [1, 2]: 3}\n"]
)
@pytest.mark.parametrize("command", COMMANDS)
def test_a_list_or_mapping_as_key_is_refused(tmp_path, command, text):
    run = invoke(command, write(tmp_path, "complex.yaml", text))
    assert_input_error(run, "a key must be a plain name, not a list or a mapping", "(line ")


@pytest.mark.parametrize(
    "tag", ["!!binary aGVsbG8=", "!!str 123", "!!python/object/apply:os.system ['touch x']"]
)
def test_an_explicit_tag_on_the_name_is_refused(tmp_path, tag):
    text = oem_text().replace("name: OEM four-cylinder", f"name: {tag} #", 1)
    run = invoke("solve", write(tmp_path, "tagged.yaml", text), "--out", tmp_path / "out")
    assert_input_error(run, "explicit tags such as", f"(line {line_of('name: OEM')})")
    assert not (tmp_path / "out").exists() and not (tmp_path / "x").exists()


@pytest.mark.parametrize("loader", [yaml.SafeLoader, getattr(yaml, "CSafeLoader", yaml.SafeLoader)])
@pytest.mark.parametrize(
    "text",
    [
        "a: " + "[" * 100_000 + "]" * 100_000 + "\n",
        "a:\n" + "".join("  " * i + "k:\n" for i in range(1, 3000)),
        "a: " + "{b: " * 80 + "1" + "}" * 80 + "\n",
    ],
    ids=["flow-100000", "block-3000", "flow-80"],
)
def test_deep_nesting_is_refused_by_either_loader(tmp_path, monkeypatch, loader, text):
    """libyaml stops at 1,000 levels; PyYAML's own composer recurses and would raise
    RecursionError; mountopt stops at MAX_DEPTH levels either way."""
    monkeypatch.setattr(problem_yaml, "_LOADER", loader)
    run = invoke("check", write(tmp_path, "deep.yaml", text))
    assert_input_error(run, "deep.yaml: ")
    assert "nest" in run.stderr


def test_a_file_beyond_the_size_limit_and_a_device_are_refused(tmp_path):
    name = "x" * 10_000_000  # the fuzz run's 10 MB name
    text = oem_text().replace("name: OEM four-cylinder engine on three mounts", f"name: {name}")
    run = invoke("solve", write(tmp_path, "big.yaml", text), "--out", tmp_path / "out")
    assert_input_error(run, "big.yaml: the file has 10,0", " kB; mountopt reads", "at most 256 kB")
    assert not (tmp_path / "out").exists()
    assert_input_error(invoke("check", "/dev/zero"), "/dev/zero: not a regular file")


def test_a_fifo_is_refused_at_once_not_waited_on(tmp_path):
    """Opening a FIFO for reading blocks until something writes to it: the file is opened
    without blocking, and refused."""
    fifo = tmp_path / "problem.yaml"
    os.mkfifo(fifo)
    assert_input_error(invoke("check", fifo), f"{fifo}: not a regular file")


def test_a_long_problem_name_and_a_long_mount_name_are_refused(tmp_path):
    text = oem_text().replace("name: OEM", "name: " + "O" * limits.MAX_TITLE_CHARACTERS, 1)
    run = invoke("modes", write(tmp_path, "title.yaml", text))
    assert_input_error(
        run, "name: the name has at most 200 characters", f"(line {line_of('name: OEM')})"
    )
    long = "m" * (limits.MAX_NAME_CHARACTERS + 1)
    text = (
        oem_text().replace("name: rear", f"name: {long}").replace("mounts.rear.", f"mounts.{long}.")
    )
    run = invoke("modes", write(tmp_path, "mount.yaml", text))
    assert_input_error(run, "mounts[2].name: a name has at most 64 characters, got 65")


def _with_bushings(count: int) -> str:
    bushings = "".join(
        f"  - {{name: b{i}, connects: [body, ground], position: [{i % 100}, {i % 37}, 3], "
        "stiffness: [1, 1, 1]}\n"
        for i in range(count)
    )
    marker = "  # The paper gives no loss factors"
    return oem_text().replace(marker, bushings + marker)


def chain(bodies: int, per_body: int = 3) -> str:
    """A chain of `bodies` bodies, each held by `per_body` elements to the one before."""
    lines = ["name: a chain of bodies", "bodies:"]
    lines += [
        f"  e{i}: {{mass: {10 + i % 7}, cg: [{100 * i}, 0, 0], inertia: {{xx: 1, yy: 2, zz: 3}}}}"
        for i in range(bodies)
    ]
    lines.append("mounts:")
    for i in range(bodies):
        other = "ground" if i == 0 else f"e{i - 1}"
        lines += [
            f"  - {{name: m{i}_{j}, connects: [e{i}, {other}], position: "
            f"[{100 * i - 50 + 7 * j}, {(-1) ** j * 50}, {10 * j}], "
            f"stiffness: [100, {120 + j}, 140]}}"
            for j in range(per_body)
        ]
    return "\n".join(lines) + "\n"


def test_ten_thousand_bushings_are_refused_with_the_limit(tmp_path):
    text = _with_bushings(10_000)
    run = invoke("check", write(tmp_path, "bushings.yaml", text))
    size = f"{len(text.encode()) / 1e3:,.0f} kB"
    assert_input_error(run, f"bushings.yaml: the file has {size}; mountopt reads problem files")
    run = invoke("check", write(tmp_path, "bushings.yaml", _with_bushings(limits.MAX_ELEMENTS)))
    assert_input_error(
        run, "mounts: 107 elements: mountopt analyses at most 100", f"(line {line_of('mounts:')})"
    )


def test_two_hundred_bodies_are_refused_with_the_limit(tmp_path):
    for command in ("check", "modes"):
        run = invoke(command, write(tmp_path, "chain.yaml", chain(200)))
        assert_input_error(run, "bodies: 200 bodies: mountopt analyses at most 10", "(line 2)")


def test_a_hundred_thousand_variants_are_refused(tmp_path):
    variants = "".join(f"  v{i}: {{free: {{engine: all}}}}\n" for i in range(100_000))
    text = oem_text().replace("\nvariants:", "\nvariants:\n" + variants, 1)
    run = invoke("check", write(tmp_path, "variants.yaml", text))
    size_kb = len(text.encode()) / 1e3  # about 3.2 MB, whatever oem.yaml's comments add
    assert_input_error(run, f"variants.yaml: the file has {size_kb:,.0f} kB", "at most 256 kB")
    variants = "".join(f"  v{i}: {{free: {{engine: all}}}}\n" for i in range(limits.MAX_VARIANTS))
    text = oem_text().replace("\nvariants:", "\nvariants:\n" + variants, 1)
    run = invoke("check", write(tmp_path, "variants.yaml", text))
    assert_input_error(run, "variants: 13 variants: mountopt analyses at most 10", "(line ")


def test_the_largest_models_within_the_limits_are_analysed(tmp_path):
    run = invoke("modes", write(tmp_path, "chain.yaml", chain(limits.MAX_BODIES, 2)), "--json")
    assert_clean(run, json_output=True)
    assert run.exit_code == 0 and len(json.loads(run.stdout)["modes"]) == 6 * limits.MAX_BODIES
    run = invoke("check", write(tmp_path, "bushings.yaml", _with_bushings(limits.MAX_ELEMENTS - 7)))
    assert run.exit_code == 0, run.stderr


# --- extreme numbers -----------------------------------------------------------------------


EXTREME = {
    "cg at 1e308": (
        ("cg: [1400, -20, 140]", "cg: [1.0e308, -20, 140]"),
        "bodies.engine.cg: expected each to be a coordinate from -100000 to 100000 mm",
    ),
    "cg at 1e308 without a dot": (
        ("cg: [1400, -20, 140]", "cg: [1e308, -20, 140]"),
        "bodies.engine.cg: expected each to be a coordinate",
    ),
    "a tiny mass": (
        ("mass: 168.8", "mass: 1e-308"),
        "bodies.engine.mass: expected a mass from 0.001 to 1e+06 kg, got 1e-308",
    ),
    "a 400-digit mass": (
        ("mass: 168.8", "mass: 1" + "0" * 400),
        "bodies.engine.mass: the number is too large for a float",
    ),
    "a 5000-digit mass": (("mass: 168.8", "mass: 1" + "0" * 5000), "has too many digits (line "),
    "a huge stiffness": (
        ("stiffness: [85, 166, 105]", "stiffness: [85, 166, 1.0e300]"),
        "mounts[1].stiffness: expected each to be a stiffness from 0 to 1e+07 N/mm",
    ),
    "a huge loss factor": (
        ("stiffness: [85, 166, 105]", "stiffness: [85, 166, 105]\n    loss_factor: 1e300"),
        "mounts[1].loss_factor: expected a loss factor from 0 to 10",
    ),
    "a tiny moment of inertia": (
        ("xx: 14.036", "xx: 1e-300"),
        "bodies.engine.inertia.xx: expected a moment of inertia",
    ),
    "a nearly singular inertia tensor": (
        (
            "{xx: 14.036, yy: 5.8191, zz: 10.579, xy: 0.394, xz: 0.428, yz: 0.155}",
            "{xx: 1, yy: 1, zz: 10.579, xy: 0.9999999999}",
        ),
        "bodies.engine.inertia: the tensor is nearly singular (condition",
    ),
    "an angle of 1e6 degrees": (
        ("orientation: {u: [0, 90, -90]", "orientation: {u: [1.0e6, 90, -90]"),
        "mounts[0].orientation.u: expected each to be an angle from -360 to 360 deg",
    ),
    "an excitation of 1e9 Hz": (
        ("idle: {frequency_hz: 25", "idle: {frequency_hz: 1.0e9"),
        "excitations.idle.frequency_hz: expected a frequency from 0.001 to 10000 Hz",
    ),
    "a force of 1e300 N": (
        ("force: [0, 0, 100]", "force: [0, 0, 1.0e300]"),
        "excitations.idle.loads.engine.force: expected each to be a force or moment",
    ),
    "a weight of 1e300": (
        ("decoupling: {weight: 1.0}", "decoupling: {weight: 1.0e300}"),
        "optimization.objective.decoupling.weight: expected a number from -1e+12 to 1e+12",
    ),
}


@pytest.mark.parametrize("case", sorted(EXTREME))
@pytest.mark.parametrize("command", COMMANDS)
def test_an_extreme_number_is_refused_with_its_field(tmp_path, case, command):
    (old, new), expected = EXTREME[case]
    text = oem_text()
    assert old in text
    path = write(tmp_path, "extreme.yaml", text.replace(old, new, 1))
    run = invoke(
        command, path, "--json", *(("--out", tmp_path / "out") if command == "solve" else ())
    )
    assert_input_error(run, expected)
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("number", ["2:30", "1_50", "0226", "-1_000.5"])
def test_a_number_that_only_yaml_1_1_reads_is_refused_with_its_line(tmp_path, number):
    """YAML 1.1 reads 2:30 (base 60), 1_50 and 0226 (octal) all as 150; YAML 1.2 reads the
    first two as text and the third as 226. A silent 150 kg engine would be worse than an
    error."""
    text = oem_text().replace("    mass: 168.8", f"    mass: {number}", 1)
    run = invoke("check", write(tmp_path, "sexagesimal.yaml", text))
    assert_input_error(
        run, f"'{number}' is a number only in YAML 1.1", f"(line {line_of('    mass: 168.8')})"
    )
    assert problem_yaml.read_yaml(f"a: '{number}'\n", "x").values["a"] == number  # quoted: text


def test_a_number_written_1e5_is_a_number():
    text = oem_text().replace("stiffness: [85, 166, 105]", "stiffness: [85e0, 1.66e2, 105]")
    values = problem_yaml.read_yaml(text, "x").values
    assert values["mounts"][1]["stiffness"] == [85.0, 166.0, 105]
    assert problem_yaml.read_yaml("a: '1e5'\n", "x").values["a"] == "1e5"  # quoted: text


EDGES = {  # each field at both ends of its domain
    "mass": [limits.MASS.lower, limits.MASS.upper],
    "moment": [limits.MOMENT_OF_INERTIA.lower, limits.MOMENT_OF_INERTIA.upper],
    "coordinate": [limits.COORDINATE.lower, limits.COORDINATE.upper, 0.0],
    "stiffness": [limits.STIFFNESS.lower, limits.STIFFNESS.upper, 1e-300],
}


def test_numbers_at_the_ends_of_their_domains_give_finite_results(oem):
    """The domains' promise: inside them every result is finite, so the JSON never holds NaN
    or infinity. Every combination of edge values on the engine and one mount."""
    from dataclasses import replace

    rng = np.random.default_rng(13)
    for _ in range(60):
        mass, moment, coordinate, stiffness = (rng.choice(EDGES[k]) for k in EDGES)
        engine = replace(
            oem.body("engine"),
            mass=float(mass),
            cg=(float(coordinate) * 1e-3, 0.0, 0.0),
            inertia=(float(moment), float(moment), float(moment), 0.0, 0.0, 0.0),
        )
        left = replace(
            oem.mount("left"),
            position=(-float(coordinate) * 1e-3, 0.1, 0.0),
            stiffness=(float(stiffness) * 1e3,) * 3,
        )
        problem = replace(
            oem,
            bodies=(engine, *oem.bodies[1:]),
            mounts=(left, *oem.mounts[1:]),
        )
        system = build_system(problem, "12dof")
        document = modes_document(system, analyse(system))
        to_json(document)  # raises on NaN or infinity


# --- design bounds, the solver -------------------------------------------------------------


LEFT_STIFFNESS = (
    "    - {path: mounts.left.stiffness,  lower: [28, 112, 109.2],        upper: [52, 208, 202.8]}"
)


def _with_variable(variable: str) -> tuple[str, int]:
    """oem.yaml with `variable` in place of the left mount's stiffness (variables[3]), and
    its line."""
    text = oem_text()
    assert LEFT_STIFFNESS in text
    line = text[: text.index(LEFT_STIFFNESS)].count("\n") + 1
    return text.replace(LEFT_STIFFNESS, f"    - {variable}"), line


@pytest.mark.parametrize(
    "variable, expected",
    [
        (
            "{path: mounts.left.stiffness.u, lower: -500, upper: -1}",
            "optimization.variables[3].lower: expected a stiffness from 0 to 1e+07 N/mm, "
            "got [-500.0]",
        ),
        (
            "{path: mounts.left.loss_factor, lower: -1, upper: 0.3, initial: 0.1}",
            "optimization.variables[3].lower: expected a loss factor from 0 to 10, got [-1.0]",
        ),
        (
            "{path: mounts.left.loss_factor, lower: 0, upper: 30}",
            "optimization.variables[3].upper: expected a loss factor from 0 to 10, got [30.0]",
        ),
        (
            "{path: mounts.rear_left.position.z, lower: -1.0e6, upper: 400}",
            "optimization.variables[3].lower: expected a coordinate from -100000 to 100000 mm",
        ),
    ],
)
def test_design_bounds_lie_in_the_fields_own_domain(tmp_path, variable, expected):
    text, line = _with_variable(variable.replace("rear_left", "left_rear"))
    path = write(tmp_path, "bounds.yaml", text)
    for arguments in (("check",), ("solve", "--out", tmp_path / "out")):
        run = invoke(*arguments[:1], path, *arguments[1:])
        assert_input_error(run, expected, f"(line {line})")
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(
    "solver, expected",
    [
        ("{name: fmincon, options: {}}", "optimization.solver.name: unknown solver 'fmincon'"),
        (
            "{name: ipopt, options: {ipopt: {foo: 1}}}",
            "optimization.solver.options: ipopt refused them: No such IPOPT option: foo",
        ),
        (
            "{name: ipopt, options: {foo: 1}}",
            "optimization.solver.options: ipopt refused them: Unknown option: foo",
        ),
        (
            "{name: sqpmethod, options: {max_iter: many}}",
            "optimization.solver.options: sqpmethod refused them: Illegal type for max_iter",
        ),
        (
            "{name: ipopt, options: {ipopt.max_iter: many}}",
            "optimization.solver.options: ipopt refused them: a value of the wrong type "
            "(expected: int)",
        ),
        (  # sqpmethod takes it and runs no iteration
            "{options: {max_iter: -3}}",
            "optimization.solver.options.max_iter: -3: a limit must be 0 or more",
        ),
        (
            "{name: ipopt, options: {ipopt: {max_cpu_time: -1.5}}}",
            "optimization.solver.options.ipopt.max_cpu_time: -1.5: a limit must be 0 or more",
        ),
        (  # sqpmethod and IPOPT take these too, and run no iteration
            "{name: ipopt, options: {ipopt: {max_iter: .inf}}}",
            "optimization.solver.options.ipopt.max_iter: inf: a limit must be a finite number",
        ),
        (
            "{options: {max_iter: 1e300}}",
            "optimization.solver.options.max_iter: 1e+300: an iteration limit is a whole number",
        ),
        ("{options: {max_iter: true}}", "optimization.solver.options.max_iter: true: a limit"),
    ],
)
def test_check_validates_the_solver_with_its_line(tmp_path, solver, expected):
    text = oem_text().replace("solver: {options: {}}", f"solver: {solver}")
    run = invoke("check", write(tmp_path, "solver.yaml", text))
    assert_input_error(run, expected, f"(line {line_of('  solver: {')})")


def test_a_valid_solver_option_passes_check(tmp_path):
    text = oem_text().replace(
        "solver: {options: {}}", "solver: {name: ipopt, options: {ipopt: {max_iter: 50}}}"
    )
    assert invoke("check", write(tmp_path, "solver.yaml", text)).exit_code == 0
    load_problem(tmp_path / "solver.yaml")


def test_check_json_stays_one_document_with_a_solver_that_prints(tmp_path):
    """check builds the solver to validate its options; qpOASES prints a banner then."""
    text = oem_text().replace("solver: {options: {}}", "solver: {name: sqpmethod, options: {}}")
    assert "sqpmethod" in text
    run = invoke("check", write(tmp_path, "sqp.yaml", text), "--json")
    assert_clean(run, json_output=True)
    assert run.exit_code == 0 and run.stdout.startswith("{")


def _powertrain_held(variant_line: str) -> str:
    text = oem_text().replace(
        "  6dof:  {free: {engine: all}}",
        "  6dof:  {free: {engine: all}}\n  only: {free: {body: all}}",
    )
    return text.replace("  variant: 12dof", variant_line)


def test_an_optimization_of_a_variant_that_holds_the_powertrain_is_refused(tmp_path):
    path = write(tmp_path, "held.yaml", _powertrain_held("  variant: only"))
    for command in ("check", "solve"):
        run = (
            invoke(command, path, "--out", tmp_path / "out")
            if command == "solve"
            else invoke(command, path)
        )
        assert_input_error(
            run, "optimization.variant: the powertrain 'engine' has no free DOF in variant 'only'"
        )


@pytest.mark.parametrize(
    "arguments",
    [("sweep",), ("sensitivity",), ("sensitivity", "--method", "sobol", "--samples", "64")],
)
def test_a_study_of_a_variant_that_holds_the_powertrain_is_refused(tmp_path, arguments):
    path = write(tmp_path, "held.yaml", _powertrain_held("  variant: 12dof"))
    run = invoke(arguments[0], path, "--variant", "only", *arguments[1:], "--out", tmp_path / "o")
    assert_input_error(run, "--variant: the powertrain 'engine' has no free DOF in variant 'only'")
    assert not (tmp_path / "o").exists()
    run = invoke("compare", path, "--out", tmp_path / "o", "--json")  # compares the others
    assert_clean(run, json_output=True)
    assert [v["variant"] for v in json.loads(run.stdout)["variants"]] == ["12dof", "9dof", "6dof"]


@pytest.mark.parametrize(
    "old, new, expected",
    [
        (
            "rod_length_mm: 145",
            "rod_length_mm: 1.0e-300",
            "excitations.idle_to_drive.force.unbalance.rod_length_mm: the rod (1e-300 mm) must be "
            "longer than the crank radius (43 mm)",
        ),
        (
            "mass_kg: 0.6",
            "mass_kg: 1.0e+12",
            "excitations.idle_to_drive.force.unbalance.mass_kg: expected a mass from 0.001",
        ),
    ],
)
def test_an_engine_order_excitation_is_checked_too(tmp_path, old, new, expected):
    text = oem_text()
    assert old in text
    path = write(tmp_path, "order.yaml", text.replace(old, new))
    run = invoke("isolation", path, "--excitation", "idle_to_drive", "--out", tmp_path / "o")
    assert_input_error(run, expected, "(line ")
    assert not (tmp_path / "o").exists()


def test_an_unknown_body_to_keep_clear_of_names_it_and_the_known_ones(tmp_path):
    text = (PROBLEMS / "vehicle13.yaml").read_text(encoding="utf-8")
    text = text.replace("{body: wheel_fl,", "{body: wheel_xx,", 1)
    run = invoke("check", write(tmp_path, "clear.yaml", text))
    assert_input_error(
        run, "unknown body 'wheel_xx' (the bodies besides the powertrain: ", "wheel_fl"
    )


def test_the_frf_and_robustness_flags_are_named_in_their_errors(tmp_path):
    oem = write(tmp_path, "oem.yaml", oem_text())
    run = invoke("frf", oem, "--excitation", "idle", "--variants", "nope", "--out", tmp_path / "f")
    assert_input_error(run, "--variants: unknown variant 'nope'")
    other = PROBLEMS / "nvhteam_123kg.yaml"
    run = invoke("robustness", oem, "--design", other, "--out", tmp_path / "r")
    assert_input_error(run, "--design: the design file has no mount")


@pytest.mark.parametrize("character", ["\\x1b", "\\x00", "\\x07"])
def test_a_name_with_a_control_character_is_refused(tmp_path, character):
    """An escape sequence in the problem's name would be printed to the user's terminal."""
    text = oem_text().replace(
        "name: OEM four-cylinder", f'name: "OEM {character}[31mfour-cylinder', 1
    )
    text = text.replace("elastic car body\n", 'elastic car body"\n', 1)
    run = invoke("check", write(tmp_path, "control.yaml", text))
    assert_input_error(run, "name: the name holds a control character")


@pytest.mark.parametrize("character", ["\\u202e", "\\u2067"])
def test_a_name_with_a_bidirectional_control_is_refused(tmp_path, character):
    """A right-to-left override (U+202E) or isolate in the problem's name would reorder the
    text printed after it in every report (the name heads them all)."""
    text = oem_text().replace("name: OEM four-cylinder", f'name: "OEM {character}four-cylinder', 1)
    text = text.replace("elastic car body\n", 'elastic car body"\n', 1)
    assert character.encode().decode("unicode_escape") not in oem_text()
    run = invoke("check", write(tmp_path, "bidi.yaml", text))
    assert_input_error(run, "name: the name holds a bidirectional control character (U+")


@pytest.mark.parametrize("command", ["modes", "compare", "export"])
def test_an_empty_out_is_an_error_not_the_default_folder(tmp_path, command, monkeypatch):
    monkeypatch.chdir(tmp_path)
    oem = write(tmp_path, "oem.yaml", oem_text())
    assert_input_error(invoke(command, oem, "--out", ""), "--out: an empty path")
    assert not (tmp_path / "results").exists()


def test_check_refuses_what_solve_would_refuse_after_the_transcription_falls_back(tmp_path):
    """Options for the reduced transcription's sqp, on a problem that takes the full one
    (stiffness ratios bring NLP variables of their own): the full one runs ipopt, which does
    not know them. check says so, as solve does, and names the change of solver."""
    text = (
        oem_text()
        .replace("solver: {options: {}}", "solver: {options: {max_iter: 50}}", 1)
        .replace(
            "  objective:\n",
            "    stiffness_ratios: [{mount: left, ratio: u/w, lower: 0.1, upper: 0.9}]\n"
            "  objective:\n",
            1,
        )
    )
    path = write(tmp_path, "carried.yaml", text)
    for command in ("check", "solve"):
        run = (
            invoke(command, path, "--out", tmp_path / "out")
            if command == "solve"
            else invoke(command, path)
        )
        assert_input_error(run, "optimization.solver.options: the full transcription", "runs ipopt")
    assert not (tmp_path / "out").exists()
    empty = write(
        tmp_path,
        "empty.yaml",
        oem_text().replace("solver: {options: {}}", "solver: {name: '', options: {}}", 1),
    )
    assert_input_error(invoke("check", empty), "optimization.solver.name: unknown solver ''")


def test_a_designed_inclinations_nominal_outside_its_bounds_reads_as_plain_numbers(tmp_path):
    """The angle's nominal value comes from numpy: the message must not print np.float64."""
    text = oem_text().replace(
        "  variables:\n",
        "  variables:\n    - {path: mounts.rear.orientation.euler_deg.y, lower: 10, upper: 15}\n",
        1,
    )
    run = invoke("check", write(tmp_path, "angle.yaml", text))
    assert_input_error(
        run,
        "optimization.variables[0].lower: the lower bound 10 is above the file's value 0 (the "
        "start: the bounds must hold it)",
    )
    assert "np." not in run.stderr
