"""Minimum decoupling: each chosen tracked mode's rate at least a value.

    E_j >= e_j   for each tracked mode j with a minimum,   E_j = phi_j[r_j] (M phi_j)[r_j]

E_j is the mode's energy fraction in its own direction (its decoupling rate, as the objective
F1 uses it). In the file: `constraints.min_decoupling: {default: 0.80, rz: 0.85}`, fractions
0-1 keyed by tracked direction; `default` applies to every tracked direction not listed.
Without `default`, only the listed modes are held.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated, Any, ClassVar

import numpy as np
from pydantic import BeforeValidator

from ..errors import InputError
from ..schema.fields import finite_number
from .base import (
    BatchCheck,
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

DEFAULT = "default"
NEARLY_WHOLE = 1 - 1e-5  # a minimum rate from here on is 100 % but for its last digits


def fraction(value: Any) -> float:
    number = finite_number(value)
    if not 0 <= number <= 1:
        raise ValueError(f"expected a rate as a fraction 0-1 (0.85 for 85 %), got {number:g}")
    return number


Fraction = Annotated[float, BeforeValidator(fraction)]


@dataclass(frozen=True)
class MinDecoupling(Criterion):
    minimum: tuple[tuple[str, float], ...]  # (direction, least rate 0-1), in tracking order

    key: ClassVar[str] = "min_decoupling"
    section: ClassVar[Section] = Section.CONSTRAINT
    block: ClassVar[Any] = dict[str, Fraction] | None
    default: ClassVar[Any] = None

    @classmethod
    def from_block(
        cls, block: dict[str, float] | None, context: Conversion
    ) -> MinDecoupling | None:
        if not block:
            return None
        errors = context.direction_errors(block, also=(DEFAULT,))
        if errors:
            raise InputError(errors)
        chosen = [(d, block.get(d, block.get(DEFAULT))) for d in context.tracked]
        return cls(tuple((d, value) for d, value in chosen if value is not None))

    def structure(self, setup: Setup) -> tuple[int, ...]:
        """The tracked slots that have a minimum."""
        directions = setup.tracking.directions
        return tuple(directions.index(d) for d, _ in self.minimum)

    @staticmethod
    def symbolic(structure: tuple[int, ...], model: SymbolicModel, data: Data) -> Terms:
        directions = model.tracking.directions
        labels = labelled("min_decoupling", [directions[j] for j in structure])
        block = Block("min_decoupling", model.energy[list(structure)], labels)
        return Terms(inequalities=(block,))

    @property
    def values(self) -> np.ndarray:
        return np.array([value for _, value in self.minimum])

    def numeric(self, setup: Setup) -> Numbers:
        return Numbers(bounds={"min_decoupling": (self.values, np.full(len(self.minimum), np.inf))})

    def label(self, tracked: tuple[str, ...]) -> str:
        """`decoupling rates >= 80 % (rz 85 %)`: the most common minimum, then the others;
        where some tracked modes have none, each that has one."""
        listed = [f"{d} {100 * v:g} %" for d, v in self.minimum]
        if len(self.minimum) < len(tracked):
            return "decoupling rates >= " + ", ".join(listed)
        values = [value for _, value in self.minimum]
        common = max(values, key=values.count)
        others = [text for text, v in zip(listed, values, strict=True) if v != common]
        return f"decoupling rates >= {100 * common:g} %" + (
            f" ({', '.join(others)})" if others else ""
        )

    def caution(self, settings, modes: int) -> str | None:
        whole = [(d, value) for d, value in self.minimum if value >= NEARLY_WHOLE]
        if not whole:
            return None
        listed = ", ".join(f"{d} {100 * value:.10g} %" for d, value in whole)
        return (
            f"a rate of 100 % or within 0.001 % of it ({listed}) means a mode with no motion "
            "in any other direction, which only an exactly symmetric layout gives: the NLP can "
            "meet it at such a design alone, so expect the solve to be infeasible; a minimum "
            "such as 0.95 asks for a nearly pure mode"
        )

    def batch_check(self, batch, setup: Setup) -> BatchCheck:
        rates = batch.rates[:, list(self.structure(setup))]
        return BatchCheck.of_margins(self, rates - self.values)

    def check(self, analysis, setup: Setup) -> Check:
        rates = analysis.rates[list(self.structure(setup))]
        margins = rates - self.values
        worst = int(np.argmin(margins))
        direction, value = self.minimum[worst]
        return Check(
            key=self.key,
            section=self.section,
            label=self.label(analysis.tracking.directions),
            value=float(margins[worst]),
            unit="",
            violation=max(0.0, -float(margins[worst])),
            detail=f"closest: mode {direction} at {100 * rates[worst]:.2f} % "
            f"(at least {100 * value:g} %)",
        )
