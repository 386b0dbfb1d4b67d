"""Input errors that name the offending field, e.g. `mounts[1].stiffness: expected 3 numbers`."""

from __future__ import annotations

from collections.abc import Iterable, Mapping


class InputError(Exception):
    """Bad input: a problem file, a design path or an argument of a study.

    Each message starts with the path of the field it concerns. Studies name their own
    parameters (`points: ...`); the CLI renames those to its flags (`--points: ...`), prints
    every message without a traceback, and exits with code 2.
    """

    def __init__(self, messages: Iterable[str]):
        self.messages = tuple(messages)
        super().__init__("\n".join(self.messages))

    def __reduce__(self):  # survives the pipe from a solver's child process
        return (InputError, (self.messages,))

    def renamed(self, fields: Mapping[str, str]) -> InputError:
        """The same error with each message's leading field renamed, e.g. by a CLI flag."""
        return InputError(_renamed(message, fields) for message in self.messages)


def did_you_mean(word: str, allowed: Iterable[str]) -> str:
    """` (did you mean 'x'?)` for the likely typo of `word` among `allowed`, or ''."""
    import difflib  # only for a message: not on every command's start

    close = difflib.get_close_matches(word[:100], list(allowed), n=1)
    return f" (did you mean '{close[0]}'?)" if close else ""


def unknown_name(kind: str, name: str, known: Iterable[str], none: str = "none defined") -> str:
    """`unknown <kind> '<name>' (did you mean 'x'?) (known: a, b)`: a name that names
    nothing, with the likely typo's correction."""
    names = [str(k) for k in known]
    listed = ", ".join(names) or none
    return f"unknown {kind} '{name}'{did_you_mean(name, names)} (known: {listed})"


class WriteError(Exception):
    """The results could not be written (a full disk, an I/O error); the output folder is
    left as it was. The CLI prints the message and exits with code 3."""


class FigureError(Exception):
    """A figure could not be drawn (not an I/O error: those stay OSError). A result set turns
    it into a WriteError, so the CLI exits with code 3 and the folder keeps its old set."""


def _renamed(message: str, fields: Mapping[str, str]) -> str:
    field, separator, rest = message.partition(": ")
    if separator and field in fields:
        return f"{fields[field]}: {rest}"
    return message


def field_message(path: str, message: str) -> str:
    return f"{path}: {message}" if path else message
