"""NLP solver back-ends by name, their default options, status mapping and crash isolation.

`ipopt` is the default. `sqpmethod` is CasADi's SQP with a quasi-Newton (BFGS) Hessian, the
closest analogue of NLPQL; `sqpmethod-exact` uses the exact Hessian with a regularized
(convexified) QP. Any other CasADi nlpsol plugin works by name (uno, blocksqp,
feasiblesqpmethod, ...), with the problem file's `solver.options` merged over the defaults.
"""

from __future__ import annotations

import contextlib
import copy
import ctypes
import io
import os
import re
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

import casadi as ca
import numpy as np

from .children import die_with_parent
from .errors import InputError


class Status(StrEnum):
    """The outcome of a solve, after verification. Compares equal to its string value."""

    OPTIMAL = "optimal"  # a local optimum: the solver's KKT test met, and re-analysis agrees
    NOT_CONVERGED = "not_converged"  # stopped short, or verification disagreed
    INFEASIBLE = "infeasible"  # the solver found no point that meets the constraints
    FAILED = "failed"  # the solver raised or crashed

    @property
    def rank(self) -> int:
        """Lower is better, for choosing among solves."""
        return list(Status).index(self)

    def describe(self) -> str:
        return {
            Status.OPTIMAL: "local optimum",
            Status.NOT_CONVERGED: "not converged",
            Status.INFEASIBLE: "infeasible",
            Status.FAILED: "failed",
        }[self]


@dataclass(frozen=True)
class Preset:
    """A named solver configuration: a CasADi nlpsol plugin and its default options, and the
    preset that takes over from the same start where this one stops short (not converged,
    failed, or infeasible: an SQP's infeasibility is local, and often has no point)."""

    plugin: str
    options: dict[str, Any]
    description: str
    fallback: str | None = None


_QUIET_SQP = {
    "print_header": False,
    "print_iteration": False,
    "print_status": False,
    "print_time": False,
}
_QPOASES = {"qpsol": "qpoases", "qpsol_options": {"printLevel": "none", "error_on_fail": False}}
PRESETS: dict[str, Preset] = {
    "ipopt": Preset(
        "ipopt",
        {"print_time": False, "ipopt": {"print_level": 0, "sb": "yes"}},
        "interior point, exact Hessian (MUMPS)",
    ),
    "sqpmethod": Preset(
        "sqpmethod",
        {**_QUIET_SQP, **_QPOASES, "hessian_approximation": "limited-memory", "max_iter": 300},
        "CasADi SQP, BFGS (limited-memory) Hessian, qpOASES: the NLPQL analogue",
    ),
    "sqpmethod-exact": Preset(
        "sqpmethod",
        {**_QUIET_SQP, **_QPOASES, "convexify_strategy": "regularize", "max_iter": 300},
        "CasADi SQP, exact Hessian, QP regularized (convexified)",
    ),
    "sqp": Preset(
        "sqpmethod",
        {
            **_QUIET_SQP,
            **_QPOASES,
            "hessian_approximation": "exact",
            "elastic_mode": True,  # an infeasible QP relaxes; no feasible point ends the solve
            "max_iter": 150,
        },
        "CasADi SQP, exact Hessian (its negative curvature reflected in the reduced "
        "transcription), qpOASES, elastic mode; IPOPT takes over where it stops short",
        fallback="ipopt",  # a safety net: no test problem needs it since the reflection
    ),
    "uno": Preset(
        "uno",
        {"print_time": False, "uno": {"logger": "SILENT"}},
        "trust-region filter SQP, exact Hessian",
    ),
    "blocksqp": Preset(
        "blocksqp",
        {
            "schur": False,
            "print_header": False,
            "print_iteration": False,
            "print_maxit_reached": False,
            "print_time": False,
            "qpsol_options": {"printLevel": "none"},
        },
        "block-SQP",
    ),
    "feasiblesqpmethod": Preset("feasiblesqpmethod", {**_QUIET_SQP}, "feasible SQP"),
}


@dataclass(frozen=True)
class SolverRun:
    """What a solver returned, mapped onto a status (before verification)."""

    status: Status
    solver: str
    return_status: str
    iterations: int
    wall_s: float
    x: np.ndarray | None
    objective: float | None
    message: str = ""
    evaluations: int = 0
    function_s: float = 0.0  # of wall_s, the time in the NLP's functions (f, g, derivatives)
    g: np.ndarray | None = None  # the constraints at x
    lam_g: np.ndarray | None = None  # their Lagrange multipliers (casadi's sign: < 0 on a lower
    lam_x: np.ndarray | None = None  # bound, > 0 on an upper), and those of the bounds on x


# The solver of each transcription when none is named: the fastest by measurement
# (results/bench.md): exact-Hessian SQP on the design alone, IPOPT where the eigenpairs are
# variables. No transcription named: the default, reduced.
DEFAULT_BY_TRANSCRIPTION = {"full": "ipopt", "reduced": "sqp"}


def default_solver(transcription: str | None) -> str:
    return DEFAULT_BY_TRANSCRIPTION[transcription or "reduced"]


def fallback(name: str) -> str | None:
    """The preset that takes over where `name` stops short, if any."""
    preset = PRESETS.get(name)
    return None if preset is None else preset.fallback


def _merge(base: dict, override: dict) -> dict:
    merged = copy.deepcopy(base)
    for key, value in override.items():
        if isinstance(value, dict) and isinstance(merged.get(key), dict):
            merged[key] = _merge(merged[key], value)
        else:
            merged[key] = value
    return merged


def resolve(name: str, options: dict | None = None, where: str = "solver") -> tuple[str, dict]:
    """The CasADi plugin and options for a solver name; an unknown name is an InputError."""
    if not isinstance(name, str):
        raise InputError([f"{where}: expected a solver name, got {type(name).__name__} {name!r}"])
    preset = PRESETS.get(name, Preset(name, {}, "a CasADi nlpsol plugin"))
    plugin, defaults = preset.plugin, preset.options
    if not ca.has_nlpsol(plugin):
        known = ", ".join(PRESETS)
        raise InputError(
            [
                f"{where}: unknown solver '{name}' (presets: {known}; or any CasADi nlpsol plugin "
                "installed here)"
            ]
        )
    return plugin, _merge(defaults, options or {})


@dataclass
class _Silence:
    """The state of `_silenced`, shared by the threads of the process: stdout and descriptor
    1 are process-wide, so the first thread in redirects them and the last one out restores
    them (each thread restoring what it saw put back another thread's redirection)."""

    lock: threading.Lock = field(default_factory=threading.Lock)
    depth: int = 0
    saved: int = -1
    devnull: int = -1
    stream: Any = None


_SILENCE = _Silence()


@contextlib.contextmanager
def _silenced():
    """Nothing reaches stdout meanwhile: neither Python's stream (CasADi prints there) nor
    file descriptor 1 (C libraries print there), so that a --json stdout stays one document.
    While a thread is inside, so is what other threads print."""
    with _SILENCE.lock:
        if _SILENCE.depth == 0:
            sys.stdout.flush()
            _SILENCE.saved = os.dup(1)
            _SILENCE.devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(_SILENCE.devnull, 1)
            _SILENCE.stream, sys.stdout = sys.stdout, io.StringIO()
        _SILENCE.depth += 1
    try:
        yield
    finally:
        with _SILENCE.lock:
            _SILENCE.depth -= 1
            if _SILENCE.depth == 0:
                ctypes.CDLL(None).fflush(None)  # C's buffered output to /dev/null, not later to 1
                sys.stdout = _SILENCE.stream
                os.dup2(_SILENCE.saved, 1)
                os.close(_SILENCE.saved)
                os.close(_SILENCE.devnull)


LARGEST_COUNT = 2**31 - 1  # CasADi and IPOPT keep iteration counts in a C int


def _limit_problem(name: str, value: object) -> str | None:
    """What is wrong with a limit option's value, if anything: some plugins take a negative,
    infinite or huge count and stop at once (sqpmethod's max_iter: -3 runs no iteration)."""
    if isinstance(value, bool):
        return f"{str(value).lower()}: a limit is a number"
    if not isinstance(value, int | float):
        return None  # another type is the plugin's to refuse
    if not np.isfinite(value):
        return f"{value}: a limit must be a finite number"
    if value < 0:
        return f"{value:g}: a limit must be 0 or more"
    if "iter" in name and (value != int(value) or value > LARGEST_COUNT):
        return f"{value:g}: an iteration limit is a whole number up to {LARGEST_COUNT}"
    return None


def limit_problems(options: dict | None, path: tuple[str, ...] = ()) -> list[tuple]:
    """(path, message) of each limit option (a name that starts with `max_`, at any depth)
    whose value is surely a slip: negative, not finite, a boolean, or a count no C int holds.
    (Other wrong types are the plugin's to refuse.)"""
    found: list[tuple] = []
    for key, value in (options or {}).items():
        name = str(key).rsplit(".", 1)[-1]
        if isinstance(value, dict):
            found += limit_problems(value, (*path, str(key)))
        elif name.startswith("max_") and (problem := _limit_problem(name, value)):
            found.append(((*path, str(key)), problem))
    return found


def refused_options(name: str, options: dict | None) -> str | None:
    """Why the solver refuses `options` (an unknown name, a wrong type), or None: CasADi checks
    them when it builds a solver, here for a one-variable NLP (about a millisecond)."""
    plugin, merged = resolve(name, options)
    x = ca.SX.sym("x")
    try:
        with _silenced():  # a plugin may print a banner (qpOASES does) when it is built
            solver = ca.nlpsol("mountopt_options", plugin, {"x": x, "f": x**2}, merged)
    except RuntimeError as error:
        return f"{plugin} refused them: {refusal(str(error))}"
    # Some values pass the build and fail the first solve (ipopt's linear_solver: ma57 where
    # HSL is not installed): solve the one-variable NLP too.
    with _silenced(), contextlib.suppress(RuntimeError):
        solver(x0=1.0)
        if str(solver.stats().get("return_status", "")) == "Invalid_Option":
            return (
                f"{plugin} refused them when it solved: an option's value it cannot use (such "
                "as a linear solver that is not installed here)"
            )
    return None


_SOURCE_PREFIX = re.compile(r"^.*?[.]cpp:[0-9]+: ")
_EXPECTED_TYPE = re.compile(r'Assertion "is_([a-z_]+)\(\)" failed')


def refusal(error: str) -> str:
    """The line of CasADi's error that says what is wrong: the unknown option's name, or the
    type an option's value should have, rather than its closing advice."""
    lines = [_SOURCE_PREFIX.sub("", line).strip() for line in error.strip().splitlines()]
    unknown = next((line for line in lines if line.startswith("Unknown option")), None)
    if unknown is not None:
        return unknown
    expected = _EXPECTED_TYPE.search(error)
    if expected is not None and "type mismatch" in error:
        return f"a value of the wrong type (expected: {expected.group(1).replace('_', ' ')})"
    return next((line for line in reversed(lines) if line), error.strip())


def build(
    nlp: dict,
    name: str,
    options: dict | None = None,
    functions: Callable[[str, dict], dict] | None = None,
) -> ca.Function:
    """The nlpsol of `nlp` by solver name. `functions(plugin, options)` gives further options
    that are not the user's to merge: an NLP's own derivative Functions."""
    plugin, merged = resolve(name, options)
    if functions is not None:
        merged = {**merged, **functions(plugin, merged)}
    try:
        with _silenced():  # qpOASES prints a banner for each QP solver it makes
            return ca.nlpsol(f"mountopt_{plugin}", plugin, nlp, merged)
    except RuntimeError as error:
        raise InputError(
            [f"optimization.solver.options: {plugin} refused them: {refusal(str(error))}"]
        ) from None


_INFEASIBLE = ("infeasible", "restoration_failed")
# sqpmethod's elastic mode raises this when no penalty makes its QPs feasible: locally
# infeasible, as IPOPT's restoration failure is.
_ELASTIC_LIMIT = "Gamma became larger than gamma_max"
_EVALUATION_KEYS = (  # ipopt counts f and g apart; sqpmethod counts them together (fg)
    "n_call_nlp_f",
    "n_call_nlp_g",
    "n_call_nlp_fg",
    "n_call_nlp_grad_f",
    "n_call_nlp_jac_g",
    "n_call_nlp_jac_fg",
    "n_call_nlp_hess_l",
)


def _status(stats: dict) -> Status:
    text = str(stats.get("return_status", "")).lower()
    unified = str(stats.get("unified_return_status", "")).upper()
    if stats.get("success"):
        return Status.OPTIMAL
    if any(word in text for word in _INFEASIBLE) or unified.endswith("INFEASIBLE"):
        return Status.INFEASIBLE
    return Status.NOT_CONVERGED


def run(solver: ca.Function, name: str, arguments: dict[str, np.ndarray]) -> SolverRun:
    """Calls an nlpsol Function with `arguments` (x0, p, lbx, ubx, lbg, ubg)."""
    start = time.perf_counter()
    try:
        result = solver(**arguments)
    except RuntimeError as error:
        if _ELASTIC_LIMIT in str(error):
            return SolverRun(
                Status.INFEASIBLE,
                name,
                "Elastic_Mode_Penalty_Exceeded",
                0,
                time.perf_counter() - start,
                None,
                None,
                message="no feasible point found: the QP stays infeasible at any penalty",
            )
        return SolverRun(
            Status.FAILED,
            name,
            "exception",
            0,
            time.perf_counter() - start,
            None,
            None,
            message=str(error).strip().splitlines()[-1],
        )
    wall = time.perf_counter() - start
    try:
        stats = solver.stats()
    except RuntimeError:  # seen with sqpmethod: a null return status
        stats = {"return_status": "unknown (the solver returned no statistics)"}
    evaluations = sum(int(stats.get(k, 0) or 0) for k in _EVALUATION_KEYS)
    function_s = sum(float(v or 0) for k, v in stats.items() if k.startswith("t_wall_nlp_"))
    x, objective = np.array(result["x"]).ravel(), float(result["f"])
    status, message = _status(stats), ""
    if not (np.all(np.isfinite(x)) and np.isfinite(objective)):
        status, message = Status.FAILED, "the solver returned a point that is not finite"
    return SolverRun(
        status=status,
        solver=name,
        return_status=str(stats.get("return_status") or stats.get("unified_return_status", "")),
        iterations=int(stats.get("iter_count", 0) or 0),
        wall_s=wall,
        x=x if status is not Status.FAILED else None,
        objective=objective if status is not Status.FAILED else None,
        message=message,
        evaluations=evaluations,
        function_s=function_s,
        g=np.array(result["g"]).ravel(),
        lam_g=_finite_or_none(result["lam_g"]),  # bonmin gives NaN multipliers
        lam_x=_finite_or_none(result["lam_x"]),
    )


def _finite_or_none(values) -> np.ndarray | None:
    array = np.array(values).ravel()
    return array if np.all(np.isfinite(array)) else None


# --- crash isolation ----------------------------------------------------------------------


class SolverCrash(Exception):
    """The child process that ran a solver died; the parent is fine."""


def _child(connection, function: Callable, args: tuple, stdout_to: int | None, parent: int) -> None:
    die_with_parent(parent)
    if stdout_to is not None:  # solver chatter must not reach a --json stdout
        sys.stdout.flush()
        os.dup2(stdout_to, 1)
    try:
        connection.send(("ok", function(*args)))
    except BaseException as error:  # report every failure to the parent, then exit
        import traceback

        connection.send(("error", error, traceback.format_exc()))
    finally:
        connection.close()


def isolated(
    function: Callable,
    *args: Any,
    stdout_to: int | None = None,
) -> Any:
    """Runs `function(*args)` in a forked child, so that a crashing plugin cannot take the
    caller down. Exceptions from the child are re-raised; a dead child raises SolverCrash.
    `stdout_to` is a file descriptor that takes the child's stdout (solvers print there)."""
    import multiprocessing  # here, not at start-up: `modes` and `check` never fork a solver

    if "fork" not in multiprocessing.get_all_start_methods():
        return function(*args)
    context = multiprocessing.get_context("fork")
    receiver, sender = context.Pipe(duplex=False)
    child = context.Process(
        target=_child, args=(sender, function, args, stdout_to, os.getpid()), daemon=True
    )
    child.start()
    sender.close()
    try:
        message = receiver.recv()
    except EOFError:
        message = None
    child.join()
    if message is None:
        code = child.exitcode or 0
        import signal

        cause = f"signal {signal.Signals(-code).name}" if code < 0 else f"exit code {code}"
        raise SolverCrash(f"the solver process died ({cause}) in pid {child.pid}")
    if message[0] == "error":
        raise message[1]
    return message[1]
