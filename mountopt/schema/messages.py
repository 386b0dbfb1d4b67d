"""Validation errors as messages that name the field and its line:
`mounts[1].stiffness: expected 3 numbers, got 2 (line 45)`."""

from __future__ import annotations

from collections.abc import Iterable

from pydantic import ValidationError

from ..errors import field_message
from ..io.yaml import Document, shown, type_name
from .fields import UNKNOWN_KEY


def format_path(location: tuple) -> str:
    text = ""
    for part in location:
        if isinstance(part, int):
            text += f"[{part}]"
        else:
            shown = str(part) if str(part).isprintable() else repr(part)  # a key's line break
            text += f".{shown}" if text else shown
    return text


def located(
    document: Document | None, location: tuple, message: str, line_at: tuple | None = None
) -> str:
    """`path: message (line N)`, with the line of the field (or of `line_at`, an unknown key's
    own path) or of its nearest parent."""
    line = None if document is None else document.line(location if line_at is None else line_at)
    if line is not None:
        message = f"{message} (line {line})"
    return field_message(format_path(location), message)


_PYDANTIC_STEPS = ("function-", "literal[", "list[", "tuple[", "nullable[")
_TYPE_STEPS = {"str", "float", "int", "dict", "list", "tuple", "bool", "none", "[key]"}


def _field_location(location: tuple, model_names: set[str]) -> tuple:
    """The field path in a pydantic location: without its internal steps (union branches,
    validator names, the names of our models)."""
    return tuple(
        part
        for part in location
        if not (
            isinstance(part, str)
            and (part.startswith(_PYDANTIC_STEPS) or part in _TYPE_STEPS or part in model_names)
        )
    )


def _message(error: dict) -> str:
    kind, message = error["type"], error["msg"]
    value = error.get("input")
    if kind == "missing":
        return "required field is missing"
    if kind in ("dict_type", "model_type", "model_attributes_type"):
        return f"expected a mapping of fields, got {type_name(value)}"
    if kind in ("list_type", "tuple_type"):
        return f"expected a list, got {type_name(value)}"
    if kind == "string_type":
        return f"expected text, got {type_name(value)}"
    if kind == "literal_error":
        return f"expected {error['ctx']['expected']}, got {shown(value)}"
    if kind == "too_short":
        least = error["ctx"]["min_length"]
        if least <= 1:
            return "must not be empty"
        return f"needs at least {least} values, got {error['ctx']['actual_length']}"
    if kind == "less_than_equal" and isinstance(error["ctx"]["le"], int):  # a size limit
        return f"at most {error['ctx']['le']:,} (see the README, Limits), got {shown(value)}"
    if kind in _BOUND_WORDS:
        key, words = _BOUND_WORDS[kind]
        return f"must be {words} {error['ctx'][key]:g}, got {shown(value)}"
    return message.removeprefix("Value error, ")


_BOUND_WORDS = {
    "greater_than": ("gt", "greater than"),
    "greater_than_equal": ("ge", "at least"),
    "less_than": ("lt", "less than"),
    "less_than_equal": ("le", "at most"),
}


def _not_the_literal(item: dict) -> bool:
    """A literal's error for a list or a mapping, which meant another branch of the union."""
    return item["type"] == "literal_error" and isinstance(item.get("input"), list | dict)


def _others_under(location: tuple, errors: list[tuple[tuple, dict]]) -> bool:
    """Another error of the field, or of a part of it, that is reported."""
    return any(
        found[: len(location)] == location and not _not_the_literal(other)
        for found, other in errors
    )


def validation_messages(
    error: ValidationError, document: Document | None, model_names: Iterable[str]
) -> list[str]:
    names = set(model_names)
    messages: list[str] = []
    seen: set[tuple] = set()
    errors = [(_field_location(tuple(item["loc"]), names), item) for item in error.errors()]
    for location, item in errors:
        # A field that failed several branches of a union (`"all" | [directions]`) reports once,
        # and a value that is not text by its other branch's errors, not by "expected 'all'".
        if location in seen or (_not_the_literal(item) and _others_under(location, errors)):
            continue
        seen.add(location)
        line_at = (*location, item["ctx"]["key"]) if item["type"] == UNKNOWN_KEY else location
        messages.append(located(document, location, _message(item), line_at))
    return messages
