"""Helpers of the hardening tests: the CLI run in-process, and the promises every run keeps."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

from click.testing import CliRunner
from conftest import OEM

from mountopt.cli import main

EXIT_CODES = {0, 1, 2, 3}  # success, not optimal, bad input, results not written


@dataclass(frozen=True)
class Run:
    exit_code: int
    stdout: str
    stderr: str
    exception: BaseException | None


def invoke(*args: str | Path) -> Run:
    """`mountopt ARGS` in this process (a subprocess costs about a second of start-up)."""
    result = CliRunner().invoke(main, [str(a) for a in args])
    exception = None if isinstance(result.exception, SystemExit) else result.exception
    return Run(result.exit_code, result.stdout, result.stderr, exception)


def _finite(value) -> bool:
    if isinstance(value, float):
        return math.isfinite(value)
    if isinstance(value, dict):
        return all(_finite(v) for v in value.values())
    if isinstance(value, list):
        return all(_finite(v) for v in value)
    return True


def assert_clean(run: Run, json_output: bool) -> None:
    """The promises of every run: a known exit code, no traceback, and with `--json` one valid
    JSON document (without NaN or infinity) exactly when the command did not fail on input."""
    assert run.exception is None, f"uncaught {run.exception!r}: {run.stderr}"
    assert run.exit_code in EXIT_CODES, (run.exit_code, run.stderr)
    assert "Traceback" not in run.stderr + run.stdout
    if run.exit_code in (2, 3):
        assert run.stdout == "", run.stdout
        assert "error: " in run.stderr
    elif json_output:
        document = json.loads(run.stdout, parse_constant=_refuse)
        assert _finite(document)


def _refuse(constant: str):
    raise AssertionError(f"{constant} in the JSON")


def assert_input_error(run: Run, *expected: str) -> None:
    """Exit 2, each expected text in the message, nothing on stdout, no traceback."""
    assert_clean(run, json_output=True)
    assert run.exit_code == 2, (run.exit_code, run.stderr)
    for text in expected:
        assert text in run.stderr, run.stderr


def oem_text() -> str:
    return OEM.read_text(encoding="utf-8")


def write(folder: Path, name: str, text: str) -> Path:
    path = folder / name
    path.write_text(text, encoding="utf-8")
    return path


def line_of(start: str) -> int:
    """The 1-based line of oem.yaml that starts with `start`."""
    lines = oem_text().splitlines()
    return next(k for k, line in enumerate(lines, 1) if line.startswith(start))
