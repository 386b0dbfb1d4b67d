"""Design variables: file paths to a vector, bounds, normalization, and values back by path."""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from .model import ParameterVector
from .problem import DesignVariable


@dataclass(frozen=True)
class DesignSpace:
    """The scalar design variables of an optimization, in SI, and their place in `p`.

    The NLP works on the normalized design `x in [0, 1]`, with `value = lower + x (upper - lower)`.
    """

    variables: tuple[DesignVariable, ...]
    names: tuple[str, ...]  # one per scalar: the model parameter it sets
    indices: np.ndarray  # into the parameter vector
    lower: np.ndarray
    upper: np.ndarray
    initial: np.ndarray

    @property
    def size(self) -> int:
        return len(self.names)

    @property
    def span(self) -> np.ndarray:
        return self.upper - self.lower

    def values(self, x):
        """SI values of a normalized design (numbers or CasADi expressions)."""
        return (
            self.lower + x * self.span
            if isinstance(x, np.ndarray)
            else (ca.DM(self.lower) + x * ca.DM(self.span))
        )

    def normalized(self, values: np.ndarray) -> np.ndarray:
        span = np.where(self.span > 0, self.span, 1.0)
        return (np.asarray(values, float) - self.lower) / span

    def parameters(self, x, nominal: np.ndarray):
        """The full parameter vector with the design written in (numeric or symbolic)."""
        if isinstance(x, np.ndarray):
            p = nominal.copy()
            p[self.indices] = self.values(x)
            return p
        p = ca.SX(ca.DM(nominal))
        values = self.values(x)
        for k, index in enumerate(self.indices):
            p[int(index)] = values[k]
        return p

    def by_path(self, values: np.ndarray) -> dict[str, float | list[float]]:
        """Values in the file's units, keyed by each variable's path as written in the file."""
        result: dict[str, float | list[float]] = {}
        start = 0
        for variable in self.variables:
            count = len(variable.parameters)
            chunk = [float(v * variable.to_file) for v in values[start : start + count]]
            result[variable.path] = chunk[0] if variable.scalar else chunk
            start += count
        return result


def design_space(variables: tuple[DesignVariable, ...], parameters: ParameterVector) -> DesignSpace:
    names = tuple(name for v in variables for name in v.parameters)
    return DesignSpace(
        variables=variables,
        names=names,
        indices=np.array([parameters.index(name) for name in names], dtype=int),
        lower=np.array([x for v in variables for x in v.lower], float),
        upper=np.array([x for v in variables for x in v.upper], float),
        initial=np.array([x for v in variables for x in v.initial], float),
    )
