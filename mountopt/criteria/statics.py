"""Static responses as NLP variables held by their residuals, shared by the static criteria.

A response `q` of `K_s q = F` enters the NLP as scaled variables `z`, `q = a S z`, with S
the transcription's DOF scaling and `a` an amplitude (an NLP parameter: the largest
`|S^-1 q|` at the initial design), so that `z` is of order 1. The residual
`S (K_s S z - F / a) / w_ref^2 = 0` is of order 1 too, as the dynamic residuals are. No
linear solve is differentiated: the solver keeps `z` on the residual's zero set.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .base import Block, Symbolic, SymbolicModel, labelled


@dataclass(frozen=True)
class HeldResponse:
    variables: Block
    residuals: Block
    response: Symbolic  # q, in SI


def held_response(
    model: SymbolicModel,
    name: str,
    stiffness: Symbolic,
    scale: Symbolic,
    loads: Symbolic,
    amplitude: Symbolic,
    labels: tuple[str, ...],
) -> HeldResponse:
    """`q` with `stiffness q = loads`, as variables `name` and residuals `name_residual`."""
    z = model.variable(name, len(labels), 1)
    residual = scale * (stiffness @ (scale * z) - loads / amplitude) / model.residual_scale
    return HeldResponse(
        Block(name, z, labelled(name, labels)),
        Block(f"{name}_residual", residual, labelled(f"{name}_residual", labels)),
        amplitude * scale * z,
    )


def amplitude(response: np.ndarray, scale: np.ndarray) -> float:
    """The largest `|S^-1 q|`: the amplitude that makes the scaled variables of order 1."""
    largest = float(np.abs(response / scale).max()) if response.size else 0.0
    return largest if largest > 0 else 1.0


def scaled(response: np.ndarray, scale: np.ndarray, size: float) -> np.ndarray:
    """The variables `z = S^-1 q / a` of a response."""
    return response / (scale * size)
