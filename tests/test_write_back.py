"""Writing design values back into a problem file (`optimized.yaml`), proved on generated
layouts: block and flow style, comments, key order, nested blocks such as a block `orientation:`
as a mount's last key, block and flow lists, several mounts. For every layout and every choice
of values, the written file parses, each value lands on its own mount and field, and the
parsed document is the original one with exactly those values set; every comment stays."""

from __future__ import annotations

import copy
import re

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mountopt.io.yaml import format_number, read_yaml
from mountopt.schema import write_design_values

COMPONENTS = {"position": ("x", "y", "z"), "stiffness": ("u", "v", "w")}
KEYS = ("name", "connects", "position", "stiffness", "orientation", "loss_factor")


def _number(draw) -> str:
    value = draw(st.integers(-2000, 2000)) / draw(st.sampled_from([1, 4, 10]))
    style = draw(st.sampled_from(["plain", "int", "exponent", "signed exponent"]))
    if style == "int" and value == int(value):
        return str(int(value))
    if style == "exponent":
        return f"{value:.4e}".replace("e+", "e")
    if style == "signed exponent":
        return f"{value:.4e}"
    return repr(float(value))


def _comment(draw, text: str) -> str:
    return f"  # {text}" if draw(st.booleans()) else ""


def _flow_list(items: list[str]) -> str:
    return "[" + ", ".join(items) + "]"


@st.composite
def mounts(draw) -> list[dict]:
    """Each mount: its keys in some order, each value as text, and a style."""
    count = draw(st.integers(1, 4))
    result = []
    for index in range(count):
        keys = ["name", "connects", "position", "stiffness"]
        if draw(st.booleans()):
            keys.append("orientation")
        if draw(st.booleans()):
            keys.append("loss_factor")
        keys = draw(st.permutations(keys))
        values = {
            "name": f"m{index}",
            "connects": ["engine", "ground"],
            "position": [_number(draw) for _ in range(3)],
            "stiffness": [_number(draw) for _ in range(3)],
            "orientation": {axis: ["0", "90", "90"] for axis in "uvw"},
            "loss_factor": _number(draw),
        }
        result.append(
            {
                "keys": keys,
                "values": values,
                "style": draw(st.sampled_from(["block", "block, key below dash", "flow"])),
                "lists": {k: draw(st.sampled_from(["flow", "block"])) for k in COMPONENTS},
                "nested": draw(st.sampled_from(["flow", "block"])),  # the orientation
                "comments": [draw(st.booleans()) for _ in keys],
                "trailing comma": draw(st.booleans()),
                "multiline": draw(st.booleans()),
            }
        )
    return result


def _block_value(key: str, value, mount: dict, indent: str, comment: str) -> list[str]:
    if key == "orientation":
        if mount["nested"] == "flow":
            rows = ", ".join(f"{a}: {_flow_list(v)}" for a, v in value.items())
            return [f"{key}: {{{rows}}}{comment}"]
        return [f"{key}:{comment}"] + [f"{indent}  {a}: {_flow_list(v)}" for a, v in value.items()]
    if key in COMPONENTS and mount["lists"][key] == "block":
        return [f"{key}:{comment}"] + [f"{indent}  - {item}" for item in value]
    if isinstance(value, list):
        return [f"{key}: {_flow_list(value)}{comment}"]
    return [f"{key}: {value}{comment}"]


def _flow_value(key: str, value) -> str:
    if isinstance(value, dict):
        return "{" + ", ".join(f"{a}: {_flow_list(v)}" for a, v in value.items()) + "}"
    return _flow_list(value) if isinstance(value, list) else value


def render_mount(mount: dict) -> list[str]:
    keys, values = mount["keys"], mount["values"]
    if mount["style"] == "flow":
        items = [f"{k}: {_flow_value(k, values[k])}" for k in keys]
        comma = "," if mount["trailing comma"] else ""
        if mount["multiline"]:  # one key a line, a comment on the last, the brace below
            lines = [f"  - {{{items[0]},"] + [f"     {item}," for item in items[1:-1]]
            return [*lines, f"     {items[-1]}{comma}  # the last key", "    }"]
        return [f"  - {{{', '.join(items)}{comma}}}"]
    indent = "    "
    lines = []
    for key, commented in zip(keys, mount["comments"], strict=True):
        comment = f"  # about {key}" if commented else ""
        lines += [indent + line for line in _block_value(key, values[key], mount, indent, comment)]
    lines[0] = lines[0].strip()
    if mount["style"] == "block, key below dash":
        return ["  -  # a mount", indent + lines[0], *lines[1:]]
    return [f"  - {lines[0]}", *lines[1:]]


def render(layout: list[dict], flow_list: bool) -> str:
    head = [
        "# a generated problem file",
        "name: generated",
        "bodies: {engine: {mass: 10, cg: [0, 0, 0], inertia: {xx: 1, yy: 1, zz: 1}}}",
        "",
    ]
    if flow_list and all(m["style"] == "flow" and not m["multiline"] for m in layout):
        body = [
            "mounts: [" + ", ".join(render_mount(m)[0].removeprefix("  - ") for m in layout) + "]"
        ]
    else:
        body = ["mounts:  # every element"]
        for mount in layout:
            body += render_mount(mount)
            body.append("  # between mounts")
    tail = [
        "",
        "variants:",
        "  all: {free: {engine: all}}  # after the mounts",
        "optimization:",
        "  variables:",
        "    - {path: mounts.m0.loss_factor, lower: 0, upper: 1}",
        "",
    ]
    return "\n".join(head + body + tail)


@st.composite
def design_values(draw, layout: list[dict]) -> dict:
    """Design paths of some mounts and fields (whole or one component), with values that
    `format_number` writes exactly."""
    chosen = {}
    for index, _ in enumerate(layout):
        for field in ("position", "stiffness", "loss_factor"):
            if not draw(st.booleans()):
                continue
            exact = st.integers(-(10**6), 10**6).map(lambda n: n / 64)
            if field == "loss_factor":
                chosen[f"mounts.m{index}.loss_factor"] = abs(draw(exact))
            elif draw(st.booleans()):
                part = draw(st.sampled_from(COMPONENTS[field]))
                chosen[f"mounts.m{index}.{field}.{part}"] = draw(exact)
            else:
                chosen[f"mounts.m{index}.{field}"] = [draw(exact) for _ in range(3)]
    return chosen


def expected_document(text: str, values: dict) -> dict:
    document = copy.deepcopy(read_yaml(text, "original").values)
    by_name = {m["name"]: m for m in document["mounts"]}
    for path, value in values.items():
        _, name, field, *part = path.split(".")
        if part:
            by_name[name][field][COMPONENTS[field].index(part[0])] = value
        else:
            by_name[name][field] = value
    return document


def _comments(text: str) -> list[str]:
    return re.findall(r"#[^\n]*", text)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_written_values_land_on_their_own_field_and_nothing_else_changes(data):
    layout = data.draw(mounts())
    text = render(layout, data.draw(st.booleans()))
    values = data.draw(design_values(layout))
    written = write_design_values(text, values, "header line one\nheader line two")
    assert read_yaml(written, "written").values == expected_document(text, values), written
    assert _comments(written) == ["# header line one", "# header line two", *_comments(text)]


def test_the_fuzz_runs_case_lands_on_the_left_mount():
    """Issue 13's worst defect: the left mount has a block `orientation:` as its last key, and
    its loss factor (not in the file) is designed; it used to land under the right mount."""
    text = (
        "mounts:\n"
        "  - name: left\n"
        "    connects: [engine, body]\n"
        "    stiffness: [40, 160, 156]\n"
        "    orientation:\n"
        "      u: [0, 90, -90]\n"
        "      v: [-90, 0, 90]\n"
        "      w: [90, -90, 0]\n"
        "  - name: right\n"
        "    connects: [engine, body]\n"
        "    stiffness: [85, 166, 105]\n"
    )
    written = read_yaml(write_design_values(text, {"mounts.left.loss_factor": 0.15}, ""), "w")
    left, right = written.values["mounts"]
    assert left["loss_factor"] == 0.15 and "loss_factor" not in right
    assert format_number(0.15) == "0.15"
