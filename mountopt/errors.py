"""Input errors that name the offending field, e.g. `mounts[1].stiffness: expected 3 numbers`."""

from __future__ import annotations

from collections.abc import Iterable


class InputError(Exception):
    """Bad input: a problem file, a design path or a command-line argument.

    Each message starts with the path of the field it concerns. The CLI prints them all,
    without a traceback, and exits with code 2.
    """

    def __init__(self, messages: Iterable[str]):
        self.messages = tuple(messages)
        super().__init__("\n".join(self.messages))

    def __reduce__(self):  # survives the pipe from a solver's child process
        return (InputError, (self.messages,))


def field_message(path: str, message: str) -> str:
    return f"{path}: {message}" if path else message
