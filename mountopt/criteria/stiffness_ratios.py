"""Stiffness ratios: manufacturability limits on a mount's stiffness ratios.

    lower <= r <= upper,   r = (sum of k over the numerator axes) / (sum over the denominator)

A rubber bushing cannot be made with any three stiffnesses: its void and solid directions and
its axis are tied together. nvh-calculation (Jayashree1131/nvh-calculation,
`python/optimizer_calc.py`) holds every bushing within `0.50 <= k_void / k_solid <= 0.60` and
`6.0 <= (k_void + k_solid) / k_axial <= 6.8`; for its bushings with their axis along Y, void,
solid and axial are the local u, w and v: `u/w` and `(u+w)/v` here.

In the NLP each ratio is a variable r held by the smooth, bilinear residual
`(k_num - r k_den) / k_den0 = 0` over the model's parameters (so it holds whether or not the
stiffnesses are design variables), and the limits are bounds on r: their multipliers are
d objective / d limit in ratio units. A ratio whose stiffnesses cannot reach the limits within
the design bounds (a fixed mount outside them, say) makes the problem infeasible, and the solve
says which. In the file:

    constraints:
      stiffness_ratios:
        - {mount: left, ratio: u/w, lower: 0.5, upper: 0.6}
        - {mount: left, ratio: (u+w)/v, lower: 6.0, upper: 6.8}

`ratio` is `a/b` for two different local axes (u/v, u/w, v/w, v/u, w/u, w/v), or sums of them
in brackets, `(a+b)/c`; `lower` or `upper` may be left out.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import casadi as ca
import numpy as np

from ..errors import InputError, unknown_name
from ..problem import LOCAL_AXES
from ..schema.fields import Name, NonNegativeNumber, StrictModel
from ..units import to_n_per_mm
from .base import (
    Block,
    Check,
    Conversion,
    Criterion,
    Data,
    Numbers,
    Section,
    Setup,
    SymbolicModel,
    Terms,
    labelled,
)


class StiffnessRatioIn(StrictModel):
    mount: Name
    ratio: str
    lower: NonNegativeNumber | None = None
    upper: NonNegativeNumber | None = None


def _axes(part: str) -> tuple[str, ...] | None:
    """`u` -> (u,); `(u+w)` -> (u, w); anything else -> None."""
    if part.startswith("(") and part.endswith(")"):
        axes = tuple(part[1:-1].split("+"))
        return axes if len(axes) > 1 and all(a in LOCAL_AXES for a in axes) else None
    return (part,) if part in LOCAL_AXES else None


def parse_ratio(text: str) -> tuple[tuple[str, ...], tuple[str, ...]] | None:
    """The numerator and denominator axes of `u/w` or `(u+w)/v`, or None if it is neither."""
    parts = text.replace(" ", "").split("/")
    if len(parts) != 2:
        return None
    numerator, denominator = _axes(parts[0]), _axes(parts[1])
    if numerator is None or denominator is None:
        return None
    every = numerator + denominator
    return (numerator, denominator) if len(set(every)) == len(every) else None


def _text(axes: tuple[str, ...]) -> str:
    return axes[0] if len(axes) == 1 else "(" + "+".join(axes) + ")"


def stiffness_parameter(mount: str, axis: str) -> str:
    return f"mounts.{mount}.stiffness.{axis}"


@dataclass(frozen=True)
class Ratio:
    """One limited ratio of a mount's stiffnesses (SI)."""

    mount: str
    numerator: tuple[str, ...]  # local axes
    denominator: tuple[str, ...]
    lower: float  # -inf: none
    upper: float  # inf: none
    nominal: tuple[float, float, float]  # the mount's stiffness in the file (N/m)

    @property
    def name(self) -> str:
        """`left.u/w`: no spaces, as the names of the exported .nl's columns may have none."""
        return f"{self.mount}.{_text(self.numerator)}/{_text(self.denominator)}"

    @property
    def limits(self) -> str:
        if np.isfinite(self.lower) and np.isfinite(self.upper):
            return f"{self.lower:g}-{self.upper:g}"
        return f">= {self.lower:g}" if np.isfinite(self.lower) else f"<= {self.upper:g}"

    def parameters(self, axes: tuple[str, ...]) -> tuple[str, ...]:
        return tuple(stiffness_parameter(self.mount, a) for a in axes)

    def value(self, stiffness: dict[str, float]) -> float:
        """The ratio of the stiffnesses by parameter name (N/m or any one unit)."""
        numerator = sum(stiffness[p] for p in self.parameters(self.numerator))
        denominator = sum(stiffness[p] for p in self.parameters(self.denominator))
        return numerator / denominator if denominator > 0 else np.inf

    def reachable(self, bounds: dict[str, tuple[float, float]]) -> tuple[float, float]:
        """The least and largest ratio that the design bounds allow (a fixed stiffness keeps its
        value): `bounds` holds the designed stiffnesses' (lower, upper) by parameter name."""
        fixed = dict(zip(LOCAL_AXES, self.nominal, strict=True))
        low, high = {}, {}
        for axis in LOCAL_AXES:
            name = stiffness_parameter(self.mount, axis)
            low[name], high[name] = bounds.get(name, (fixed[axis], fixed[axis]))
        least = sum(low[p] for p in self.parameters(self.numerator))
        most = sum(high[p] for p in self.parameters(self.numerator))
        below = sum(low[p] for p in self.parameters(self.denominator))
        above = sum(high[p] for p in self.parameters(self.denominator))
        return least / above if above > 0 else np.inf, most / below if below > 0 else np.inf


def _ratio(index: int, spec: StiffnessRatioIn, context: Conversion) -> tuple[Ratio | None, list]:
    def error(field: str, message: str) -> list[str]:
        return [context.error((index, field), message)]

    mount = context.mounts.get(spec.mount)
    if mount is None:
        return None, error("mount", unknown_name("mount", spec.mount, context.mounts))
    axes = parse_ratio(spec.ratio)
    if axes is None:
        return None, error(
            "ratio",
            f"expected two different local axes as 'a/b' (u/v, u/w, v/w, v/u, w/u, w/v) or sums "
            f"in brackets such as '(u+w)/v', got '{spec.ratio}'",
        )
    if spec.lower is None and spec.upper is None:
        return None, [context.error((index,), "give a lower or an upper limit (or both)")]
    if spec.lower is not None and spec.upper is not None and spec.lower > spec.upper:
        return None, [context.error((index,), f"lower {spec.lower:g} exceeds upper {spec.upper:g}")]
    ratio = Ratio(
        spec.mount,
        *axes,
        -np.inf if spec.lower is None else spec.lower,
        np.inf if spec.upper is None else spec.upper,
        mount.stiffness,
    )
    initial = dict(zip(ratio.parameters(LOCAL_AXES), mount.stiffness, strict=True))
    for variable in context.variables:
        initial.update(zip(variable.parameters, variable.initial, strict=True))
    denominator = sum(initial[p] for p in ratio.parameters(ratio.denominator))
    if denominator <= 0:
        message = (
            f"the denominator {_text(ratio.denominator)} of mount '{spec.mount}' is "
            f"{to_n_per_mm(denominator):g} N/mm at the initial design: the ratio is undefined"
        )
        return None, error("ratio", message)
    return ratio, []


@dataclass(frozen=True)
class Structure:
    """Per ratio: the parameter indices of its numerator and denominator stiffnesses."""

    numerators: tuple[tuple[int, ...], ...]
    denominators: tuple[tuple[int, ...], ...]
    names: tuple[str, ...]


@dataclass(frozen=True)
class StiffnessRatios(Criterion):
    ratios: tuple[Ratio, ...]

    nominal_only: ClassVar[str] = (
        "a rule on the part's nominal stiffnesses (what can be made), not a property of "
        "the part as built"
    )
    key: ClassVar[str] = "stiffness_ratios"
    section: ClassVar[Section] = Section.CONSTRAINT
    block: ClassVar[Any] = list[StiffnessRatioIn] | None
    default: ClassVar[Any] = None

    @classmethod
    def from_block(
        cls, block: list[StiffnessRatioIn] | None, context: Conversion
    ) -> StiffnessRatios | None:
        if not block:
            return None
        ratios, errors = [], []
        for index, spec in enumerate(block):
            ratio, problems = _ratio(index, spec, context)
            errors += problems
            ratios.append(ratio)
        if errors:
            raise InputError(errors)
        return cls(tuple(ratios))

    def structure(self, setup: Setup) -> Structure:
        index = setup.system.parameters.index
        return Structure(
            numerators=tuple(tuple(map(index, r.parameters(r.numerator))) for r in self.ratios),
            denominators=tuple(tuple(map(index, r.parameters(r.denominator))) for r in self.ratios),
            names=tuple(r.name for r in self.ratios),
        )

    @staticmethod
    def symbolic(structure: Structure, model: SymbolicModel, data: Data) -> Terms:
        count = len(structure.names)
        ratio, scale = model.variable("ratios", count, 1), data("scale", count)
        residuals = [
            (ca.sum1(model.p[list(top)]) - ratio[j] * ca.sum1(model.p[list(bottom)])) / scale[j]
            for j, (top, bottom) in enumerate(
                zip(structure.numerators, structure.denominators, strict=True)
            )
        ]
        return Terms(
            variables=(Block("ratios", ratio, labelled("ratio", structure.names)),),
            equalities=(
                Block(
                    "ratio_definitions",
                    ca.vertcat(*residuals),
                    labelled("ratio_definition", structure.names),
                ),
            ),
            inequalities=(
                Block("stiffness_ratios", ratio, labelled("stiffness_ratio", structure.names)),
            ),
        )

    def _values(self, p: np.ndarray, setup: Setup) -> np.ndarray:
        names = setup.system.parameters.names
        stiffness = dict(zip(names, p, strict=True))
        return np.array([r.value(stiffness) for r in self.ratios])

    def numeric(self, setup: Setup) -> Numbers:
        structure = self.structure(setup)
        p = setup.initial.p
        scale = np.array([p[list(bottom)].sum() for bottom in structure.denominators])
        return Numbers(data={"scale": scale}, bounds={"stiffness_ratios": self.bounds})

    def initial(self, analysis, setup: Setup) -> dict[str, np.ndarray]:
        return {"ratios": self._values(analysis.p, setup)}

    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """The ratios' lower and upper limits (-inf, inf where there is none)."""
        return np.array([r.lower for r in self.ratios]), np.array([r.upper for r in self.ratios])

    @property
    def label(self) -> str:
        if len(self.ratios) > 2:
            return f"{len(self.ratios)} stiffness ratios within their limits"
        return "stiffness ratio " + ", ".join(f"{r.name} {r.limits}" for r in self.ratios)

    def check(self, analysis, setup: Setup) -> Check:
        values = self._values(analysis.p, setup)
        lower, upper = self.bounds
        margins = np.minimum(values - lower, upper - values)
        worst = int(np.argmin(margins))
        ratio = self.ratios[worst]
        return Check(
            key=self.key,
            section=self.section,
            label=self.label,
            value=float(margins[worst]),
            unit="",
            violation=max(0.0, -float(margins[worst])),
            detail=f"closest to a limit: {ratio.name} = {values[worst]:.4f} ({ratio.limits})",
        )

    def explain_infeasible(self, settings, modes: int) -> str | None:
        bounds = {
            name: (lo, hi)
            for variable in settings.variables
            for name, lo, hi in zip(
                variable.parameters, variable.lower, variable.upper, strict=True
            )
        }
        reasons = []
        for ratio in self.ratios:
            least, most = ratio.reachable(bounds)
            if least <= ratio.upper and most >= ratio.lower:
                continue
            designed = any(
                p in bounds for p in ratio.parameters(ratio.numerator + ratio.denominator)
            )
            reach = (
                f"can only take {least:.4g}-{most:.4g} within the design bounds"
                if designed
                else f"is fixed at {least:.4g} (none of its stiffnesses is a design variable)"
            )
            reasons.append(f"the stiffness ratio {ratio.name} {reach}, outside {ratio.limits}")
        return "; ".join(reasons) or None
