"""The console script: `mountopt --version` answers from here, before click and the CLI load
(a whole process of it is then little more than Python's own start-up).

A command ends without the interpreter's teardown: once every exit handler has run and the
output is flushed, the process exits at once instead of freeing every object of casadi, numpy
and pydantic one by one (about 0.1 s of a `solve`, measured). mypy ends the same way
(`mypy.util.hard_exit`). Every file is written and closed by then: result sets are renamed
into place before a command returns. Where something registered an exit handler before the
command started (coverage, a profiler), the process ends the normal way, so that it runs.

The cyclic garbage collector runs less often (its first generation at 200,000 new objects
instead of 700, as mypy sets it): a command's start-up creates the many objects of its
imports and the pydantic models, and the collector's passes over them cost about a tenth of
a `modes` process (measured). Reference counting still frees everything else at once.
"""

from __future__ import annotations

import atexit
import contextlib
import gc
import os
import sys

from . import __version__

_STATUS: list[int] = [0]  # the exit status the process ends with


def main() -> int | None:
    sys.stdout, sys.stderr = _ReaderMayLeave(sys.stdout), _ReaderMayLeave(sys.stderr)
    if sys.argv[1:] == ["--version"]:
        print(f"mountopt, version {__version__}")
        return 0
    gc.set_threshold(200_000, 30, 30)
    if _first_exit_handler():
        atexit.register(_exit_now)  # the first registered runs last: after every other one
    from .cli import main as cli

    try:
        return cli()
    except SystemExit as exit_:
        _STATUS[0] = _status(exit_.code)
        raise
    except BaseException:
        _STATUS[0] = 1  # the interpreter prints the traceback before the handlers run
        raise


class _ReaderMayLeave:
    """A standard stream whose reader may go away (`mountopt solve ... | head`): from then on
    what is written is discarded, and the command still finishes its work (its result set
    written) and ends with its own exit status, where click would end it with 1, the status
    of a failed solve. Python's own advice for a closed pipe: point the descriptor at
    /dev/null."""

    def __init__(self, stream) -> None:
        self._stream = stream

    def write(self, text: str) -> int:
        try:
            return self._stream.write(text)
        except BrokenPipeError:
            self._discard()
            return len(text)

    def flush(self) -> None:
        try:
            self._stream.flush()
        except BrokenPipeError:
            self._discard()

    def _discard(self) -> None:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, self._stream.fileno())
        os.close(devnull)

    def __getattr__(self, name: str):
        return getattr(self._stream, name)


def _first_exit_handler() -> bool:
    """Whether no exit handler is registered yet. Where one is (coverage, a profiler, an
    embedding program), the process ends the normal way, so that it still runs."""
    count = getattr(atexit, "_ncallbacks", None)  # CPython's; elsewhere, end normally
    return count is not None and count() == 0


def _status(code: object) -> int:
    """The status `sys.exit(code)` ends a process with (a message's is 1)."""
    if code is None:
        return 0
    return code if isinstance(code, int) else 1


def _exit_now() -> None:
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(OSError, ValueError):  # a closed pipe (`| head`) or stream
            stream.flush()
    os._exit(_STATUS[0])
