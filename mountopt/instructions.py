"""Walks the instructions of a CasADi SX Function, to evaluate it on other kinds of values.

The same expression graph that CasADi evaluates can then run on numpy arrays (a whole batch of
designs at once) or build expressions of another modelling system (Pyomo, for the `.nl`
export), so that no second copy of the physics is ever written.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import casadi as ca
import numpy as np

Unary = Callable[[Any], Any]
Binary = Callable[[Any, Any], Any]

ARITHMETIC: dict[int, Callable] = {
    ca.OP_ASSIGN: lambda a: a,
    ca.OP_ADD: lambda a, b: a + b,
    ca.OP_SUB: lambda a, b: a - b,
    ca.OP_MUL: lambda a, b: a * b,
    ca.OP_DIV: lambda a, b: a / b,
    ca.OP_NEG: lambda a: -a,
    ca.OP_SQ: lambda a: a * a,
    ca.OP_TWICE: lambda a: 2 * a,
    ca.OP_INV: lambda a: 1 / a,
    ca.OP_POW: lambda a, b: a**b,
    ca.OP_CONSTPOW: lambda a, b: a**b,
}
NUMPY: dict[int, Callable] = {
    **ARITHMETIC,
    ca.OP_SQRT: np.sqrt,
    ca.OP_SIN: np.sin,
    ca.OP_COS: np.cos,
    ca.OP_TAN: np.tan,
    ca.OP_EXP: np.exp,
    ca.OP_LOG: np.log,
    ca.OP_FABS: np.abs,
}
OPERATION_NAMES = {
    getattr(ca, name): name.removeprefix("OP_").lower()
    for name in dir(ca)
    if name.startswith("OP_")
}


class UnsupportedOperation(ValueError):
    pass


Instruction = tuple[int, tuple[int, ...], tuple[int, ...], float]


def instructions(function: ca.Function) -> list[Instruction]:
    """(opcode, inputs, outputs, constant) of each instruction, read from CasADi once."""
    return [
        (
            function.instruction_id(k),
            tuple(function.instruction_input(k)),
            tuple(function.instruction_output(k)),
            function.instruction_constant(k) if function.instruction_id(k) == ca.OP_CONST else 0.0,
        )
        for k in range(function.n_instructions())
    ]


def walk(
    function: ca.Function,
    inputs: Sequence[Sequence[Any]],
    operations: Mapping[int, Callable],
    constant: Callable[[float], Any] = float,
    program: list[Instruction] | None = None,
) -> list[list[Any]]:
    """Evaluates `function` on the nonzeros of each input, with `operations` by opcode.

    Returns each output's nonzeros (CasADi's column-major order), as a list. An opcode that
    `operations` lacks raises UnsupportedOperation, which names it. `program` is
    `instructions(function)`, when the caller has it already.
    """
    work: dict[int, Any] = {}
    outputs: list[list[Any]] = [[0.0] * function.nnz_out(i) for i in range(function.n_out())]
    for opcode, arguments, targets, value in program or instructions(function):
        if opcode == ca.OP_INPUT:
            work[targets[0]] = inputs[arguments[0]][arguments[1]]
        elif opcode == ca.OP_OUTPUT:
            outputs[targets[0]][targets[1]] = work[arguments[0]]
        elif opcode == ca.OP_CONST:
            work[targets[0]] = constant(value)
        else:
            operation = operations.get(opcode)
            if operation is None:
                name = OPERATION_NAMES.get(opcode, str(opcode))
                raise UnsupportedOperation(f"CasADi operation '{name}' is not supported here")
            work[targets[0]] = operation(*(work[a] for a in arguments))
    return outputs


CHUNK = 2048  # designs per pass: the working arrays stay in cache


def batch_evaluate(
    function: ca.Function, batch: np.ndarray, program: list[Instruction] | None = None
) -> list[np.ndarray]:
    """A one-input SX Function on N input vectors at once (rows of `batch`).

    Each instruction runs on numpy arrays of up to CHUNK designs. Returns each output as an
    (N, rows, columns) dense array. `program` is `instructions(function)`, for a caller that
    evaluates many batches (reading it from CasADi costs milliseconds).
    """
    batch = np.atleast_2d(np.asarray(batch, float))
    count = batch.shape[0]
    results = []
    positions = []
    for index in range(function.n_out()):
        sparsity = function.sparsity_out(index)
        # CasADi stores nonzeros column by column; place them at row-major positions.
        rows, cols = sparsity.get_triplet()
        positions.append(np.array(rows, int) * sparsity.size2() + np.array(cols, int))
        results.append(np.zeros((count, sparsity.size1() * sparsity.size2())))
    program = program or instructions(function)
    for start in range(0, count, CHUNK):
        stop = min(start + CHUNK, count)
        columns = list(np.ascontiguousarray(batch[start:stop].T))
        evaluated = walk(function, [columns], NUMPY, constant=float, program=program)
        for index, nonzeros in enumerate(evaluated):
            if nonzeros:
                stacked = np.stack(np.broadcast_arrays(*nonzeros, np.empty(stop - start)), axis=1)
                results[index][start:stop, positions[index]] = stacked[:, :-1]
    return [
        dense.reshape(count, function.size1_out(i), function.size2_out(i))
        for i, dense in enumerate(results)
    ]
