"""Checks of the Python API's arguments: an object of the wrong type, or one made for another
problem, is an error that names the function and the argument, not an AttributeError or a
CasADi message from deep inside."""

from __future__ import annotations

from numbers import Integral

from .errors import InputError

PROBLEM_MADE_BY = "schema.load_problem(path)"
PREPARED_MADE_BY = "optimize.prepare(problem)"


def require_instance(
    function: str, value: object, kind: type, made_by: str, argument: str = ""
) -> None:
    """A TypeError naming `function` (and `argument`, where it is not the first) unless
    `value` is a `kind`; `made_by` says where one comes from."""
    if not isinstance(value, kind):
        named = f"{argument}: " if argument else ""
        raise TypeError(
            f"{function}: {named}expected a {kind.__name__} ({made_by}), got {type(value).__name__}"
        )


def require_integer(name: str, value: object) -> int:
    """An integer argument (not a bool, nor a float of an integral value), else an InputError
    naming it."""
    if isinstance(value, bool) or not isinstance(value, Integral):
        raise InputError([f"{name}: expected an integer, got {type(value).__name__} {value!r}"])
    return int(value)
