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
import multiprocessing
import os
import re
import signal
import sys
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass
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
    """A named solver configuration: a CasADi nlpsol plugin and its default options."""

    plugin: str
    options: dict[str, Any]
    description: str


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
    g: np.ndarray | None = None  # the constraints at x
    lam_g: np.ndarray | None = None  # their Lagrange multipliers (casadi's sign: < 0 on a lower
    lam_x: np.ndarray | None = None  # bound, > 0 on an upper), and those of the bounds on x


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


@contextlib.contextmanager
def _silenced():
    """Nothing reaches stdout meanwhile: neither Python's stream (CasADi prints there) nor
    file descriptor 1 (C libraries print there), so that a --json stdout stays one document."""
    sys.stdout.flush()
    saved = os.dup(1)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        with contextlib.redirect_stdout(io.StringIO()):
            yield
    finally:
        ctypes.CDLL(None).fflush(None)  # C's buffered output goes to /dev/null, not later to 1
        os.dup2(saved, 1)
        os.close(saved)
        os.close(devnull)


def refused_options(name: str, options: dict | None) -> str | None:
    """Why the solver refuses `options` (an unknown name, a wrong type), or None: CasADi checks
    them when it builds a solver, here for a one-variable NLP (about a millisecond)."""
    plugin, merged = resolve(name, options)
    x = ca.SX.sym("x")
    try:
        with _silenced():  # a plugin may print a banner (qpOASES does) when it is built
            ca.nlpsol("mountopt_options", plugin, {"x": x, "f": x**2}, merged)
    except RuntimeError as error:
        reason = str(error).strip().splitlines()[-1]
        return f"{plugin} refused them: {re.sub(r'^.*?[.]cpp:[0-9]+: ', '', reason)}"
    return None


def build(nlp: dict, name: str, options: dict | None = None) -> ca.Function:
    plugin, merged = resolve(name, options)
    try:
        return ca.nlpsol(f"mountopt_{plugin}", plugin, nlp, merged)
    except RuntimeError as error:
        raise InputError([f"solver.options: {plugin} refused them: {error}"]) from None


_INFEASIBLE = ("infeasible", "restoration_failed")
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
    return SolverRun(
        status=_status(stats),
        solver=name,
        return_status=str(stats.get("return_status") or stats.get("unified_return_status", "")),
        iterations=int(stats.get("iter_count", 0) or 0),
        wall_s=wall,
        x=np.array(result["x"]).ravel(),
        objective=float(result["f"]),
        evaluations=evaluations,
        g=np.array(result["g"]).ravel(),
        lam_g=np.array(result["lam_g"]).ravel(),
        lam_x=np.array(result["lam_x"]).ravel(),
    )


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
        connection.send(("error", error, traceback.format_exc()))
    finally:
        connection.close()


def isolated(
    function: Callable,
    *args: Any,
    stdout_to: int | None = None,
    meanwhile: Callable[[], Any] | None = None,
) -> Any:
    """Runs `function(*args)` in a forked child, so that a crashing plugin cannot take the
    caller down. Exceptions from the child are re-raised; a dead child raises SolverCrash.
    `stdout_to` is a file descriptor that takes the child's stdout (solvers print there).
    `meanwhile` runs in the parent while the child works (on the other core)."""
    if "fork" not in multiprocessing.get_all_start_methods():
        if meanwhile is not None:
            meanwhile()
        return function(*args)
    context = multiprocessing.get_context("fork")
    receiver, sender = context.Pipe(duplex=False)
    child = context.Process(
        target=_child, args=(sender, function, args, stdout_to, os.getpid()), daemon=True
    )
    child.start()
    sender.close()
    try:
        if meanwhile is not None:
            meanwhile()
        message = receiver.recv()
    except EOFError:
        message = None
    child.join()
    if message is None:
        code = child.exitcode or 0
        cause = f"signal {signal.Signals(-code).name}" if code < 0 else f"exit code {code}"
        raise SolverCrash(f"the solver process died ({cause}) in pid {child.pid}")
    if message[0] == "error":
        raise message[1]
    return message[1]
