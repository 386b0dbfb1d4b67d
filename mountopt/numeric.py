"""CasADi Functions evaluated from numpy through CasADi's zero-copy buffers.

Calling a Function from Python converts every argument to a DM and every result back (tens of
microseconds each); a buffer writes numpy arrays in and out directly (about a microsecond).
"""

from __future__ import annotations

import threading

import casadi as ca
import numpy as np


def dense(function: ca.Function) -> ca.Function:
    """The same Function with dense outputs, so that a buffer holds whole matrices."""
    inputs = function.mx_in()
    return ca.Function(function.name(), inputs, [ca.densify(o) for o in function.call(inputs)])


class Buffered:
    """A Function evaluated into preallocated arrays: the nonzeros of each output, in
    column-major order. Calls return those arrays, which the next call overwrites."""

    def __init__(self, function: ca.Function) -> None:
        self.function = function
        self._buffer, self._run = function.buffer()
        self.outputs = [np.zeros(function.nnz_out(i)) for i in range(function.n_out())]
        for i, out in enumerate(self.outputs):
            self._buffer.set_res(i, memoryview(out))
        self._inputs = [np.zeros(function.nnz_in(i)) for i in range(function.n_in())]
        for i, held in enumerate(self._inputs):
            self._buffer.set_arg(i, memoryview(held))
        self.lock = threading.Lock()  # for callers that share one across threads

    def __call__(self, *inputs: np.ndarray) -> list[np.ndarray]:
        for held, value in zip(self._inputs, inputs, strict=True):
            held[:] = np.ravel(value)
        self._run()
        return self.outputs
