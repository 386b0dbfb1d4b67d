"""A seeded fuzz run of issue 13: 200 mutations of problems/oem.yaml through `check`, `modes`
and `solve`, in this process. On every run: the exit code is 0, 1, 2 or 3; there is no
traceback; with --json, stdout holds one valid JSON document (no NaN, no infinity) unless the
command failed, and then nothing; a run that exits 2 writes nothing.

The mutations are text edits (lines deleted, duplicated, swapped or re-indented, the file cut
short, a YAML character or construct inserted, a number replaced by an extreme or a wrong
value) and edits of the parsed document (a key deleted, a leaf or a block replaced by a value
of another type). `solve` runs on every mutation that `check` refuses, and on half of those it
accepts (each of those costs a solve and a figure: the whole run stays under a minute).
"""

from __future__ import annotations

import copy
import random
import re
from collections import Counter
from pathlib import Path

import pytest
import yaml
from hardening import assert_clean, invoke, oem_text

from mountopt.output.resultset import STAGE_MARK

SEED = 13
MUTATIONS = 200

STRANGE_VALUES = [
    "0", "-1", "-0.0", "1.0e+308", "1e308", "-1e308", "1e-308", "5e-324", ".nan", ".inf",
    "-.inf", "1" + "0" * 400, "null", "~", "true", "'text'", "[]", "{}", "[1, 2]", "[1, 2, 3, 4]",
    "0x10", "1_000", "12:30", "2001-12-14", "!!binary aGVsbG8=", "!!python/name:os.system",
    "*alias", "&anchor 1", "{a: 1}", "[[1, 2, 3]]", "1e6", "-1e6", "123456789012345678901234567",
]  # fmt: skip
SYNTAX = list(":[]{},-#&*!|>'\"%@`\t?")
CONSTRUCTS = [
    "? [a, b]\n: 1\n",
    "? {a: 1}\n: 1\n",
    "x: &a [1, 2]\ny: *a\n",
    "<<: {name: merged}\n",
    "name: !!binary aGVsbG8=\n",
    "mounts: !!python/object/apply:os.system ['true']\n",
    "unknown_key: 1\n",
    "--- \nname: second document\n",
    "%YAML 1.1\n---\n",
]
NUMBER = re.compile(r"(?<![\w.])-?\d+(?:\.\d+)?(?![\w.])")


def _text_mutation(text: str, rng: random.Random) -> str:
    lines = text.splitlines(keepends=True)
    kind = rng.randrange(8)
    k = rng.randrange(len(lines))
    if kind == 0:
        del lines[k]
    elif kind == 1:
        lines.insert(k, lines[k])
    elif kind == 2 and k + 1 < len(lines):
        lines[k], lines[k + 1] = lines[k + 1], lines[k]
    elif kind == 3:
        return text[: rng.randrange(len(text))]
    elif kind == 4:
        at = rng.randrange(len(text))
        return text[:at] + rng.choice(SYNTAX) + text[at:]
    elif kind == 5:
        numbers = list(NUMBER.finditer(text))
        match = rng.choice(numbers)
        return text[: match.start()] + rng.choice(STRANGE_VALUES) + text[match.end() :]
    elif kind == 6:
        lines.insert(k, rng.choice(CONSTRUCTS))
    else:
        lines[k] = ("  " + lines[k]) if rng.random() < 0.5 else lines[k].removeprefix("  ")
    return "".join(lines)


def _paths(node, prefix=()):
    yield prefix
    if isinstance(node, dict):
        for key, value in node.items():
            yield from _paths(value, (*prefix, key))
    elif isinstance(node, list):
        for index, value in enumerate(node):
            yield from _paths(value, (*prefix, index))


def _document_mutation(text: str, rng: random.Random) -> str:
    document = copy.deepcopy(yaml.safe_load(text))
    path = rng.choice([p for p in _paths(document) if p])
    parent = document
    for key in path[:-1]:
        parent = parent[key]
    replacement = rng.choice(
        [
            None, 0, -1.0, 1e308, 1e-308, float("nan"), "text", [], {}, [1, 2], [0, 0, 0],
            {"unknown": 1}, True, 10**400, "engine", "ground", "all", [1e9, 1e9, 1e9],
            "sqpmethod", "body", [], ["engine"],
        ]
    )  # fmt: skip
    if rng.random() < 0.3 and isinstance(parent, dict):
        del parent[path[-1]]
    elif rng.random() < 0.2 and isinstance(parent, list):
        parent.append(copy.deepcopy(parent[path[-1]]))  # a duplicate item: a mount named twice
    else:
        parent[path[-1]] = replacement
    return yaml.safe_dump(document, sort_keys=False)


def mutations(count: int, seed: int) -> list[str]:
    rng = random.Random(seed)
    text = oem_text()
    result = []
    for _ in range(count):
        mutated = text
        for _ in range(rng.choice([1, 1, 2, 3])):
            mutate = _text_mutation if rng.random() < 0.6 else _document_mutation
            try:
                mutated = mutate(mutated, rng)
            except (yaml.YAMLError, TypeError, ValueError, IndexError, KeyError, AttributeError):
                continue  # the text no longer parses as a tree to edit: keep the text edit
        result.append(mutated)
    return result


def _nothing_written(folder: Path, scratch: Path) -> bool:
    return not folder.exists() and not any(STAGE_MARK in p.name for p in scratch.rglob("*"))


@pytest.mark.parametrize("count", [MUTATIONS // 4, pytest.param(MUTATIONS, marks=pytest.mark.slow)])
def test_every_mutation_of_oem_is_handled_cleanly(tmp_path, count):
    codes: dict[str, Counter] = {command: Counter() for command in ("check", "modes", "solve")}
    for index, text in enumerate(mutations(count, SEED)):
        scratch = tmp_path / str(index)
        scratch.mkdir()
        path = scratch / "mutated.yaml"
        path.write_text(text, encoding="utf-8")
        check = invoke("check", path, "--json")
        assert_clean(check, json_output=True)
        codes["check"][check.exit_code] += 1
        runs = [("modes", "--out", scratch / "modes")]
        if check.exit_code != 0 or index % 2 == 0:  # a valid file costs a solve and a figure
            runs.append(("solve", "--out", scratch / "solve"))
        for command, flag, out in runs:
            run = invoke(command, path, "--json", flag, out)
            assert_clean(run, json_output=True)
            codes[command][run.exit_code] += 1
            if run.exit_code == 2:
                assert _nothing_written(out, scratch), (command, index, run.stderr)
            if command == "modes":
                assert run.exit_code != 0 or check.exit_code == 0 or "--variant" in run.stderr
    assert sum(codes["check"].values()) == count
    share = count / MUTATIONS  # the thresholds below are for the full run
    for command in ("check", "modes"):  # the mutations reach both sides of validation
        assert codes[command][0] >= 20 * share and codes[command][2] >= 100 * share, codes
    assert codes["solve"][0] >= 15 * share and codes["solve"][2] >= 100 * share, codes
    print({command: dict(counter) for command, counter in codes.items()})
