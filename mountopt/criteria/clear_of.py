"""Clear of another body's mode: every tracked powertrain mode at least a margin away from a
named mode of another body (a wheel's hop, say), which is tracked like the powertrain's own.

    s_jw (f_j - f_w) >= margin_w   for every tracked powertrain mode j and entry w

with s_jw = +1 where mode j lies above mode w at the start of the solve and -1 where it lies
below. `|f_j - f_w| >= margin` itself is a disjunction: not convex and, as written, not
smooth. Fixing each pair's side from the start order, as `separation` fixes its neighbours,
makes every constraint linear in the NLP's frequency variables; a mode then does not cross the
other mode within one solve. The other side is another local problem, which the search reaches:
each start takes the sides of its own frequencies. The sides are NLP data (as separation's
order is), so one NLP, and one solver, serve starts on either side. (The smooth
`(f_j - f_w)^2 >= margin^2` was not taken: it is as non-convex, and its gradient vanishes
where the modes coincide.)

In the file: `constraints.clear_of: [{body: wheel_fl, direction: z, margin_hz: 2}]`. The mode
`wheel_fl.z` is the one the assignment rule labels so (the powertrain's directions first, then
every other DOF), and must be free in the optimized variant.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import casadi as ca
import numpy as np

from ..errors import InputError
from ..schema.fields import Direction, Name, NonNegativeNumber, StrictModel
from .band import Band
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
)


class ClearanceIn(StrictModel):
    body: Name
    direction: Direction
    margin_hz: NonNegativeNumber


@dataclass(frozen=True)
class Clearance:
    mode: str  # the other body's DOF label, "wheel_fl.z"
    margin_hz: float


@dataclass(frozen=True)
class Pair:
    slot: int  # the powertrain's tracked slot j
    other: int  # the other mode's slot w (among all slots)
    side: int  # +1: f_j above f_w; -1: below
    clearance: int  # which entry of the block


@dataclass(frozen=True)
class ClearOf(Criterion):
    clearances: tuple[Clearance, ...]

    key: ClassVar[str] = "clear_of"
    section: ClassVar[Section] = Section.CONSTRAINT
    block: ClassVar[Any] = list[ClearanceIn] | None
    default: ClassVar[Any] = None

    @classmethod
    def from_block(cls, block: list[ClearanceIn] | None, context: Conversion) -> ClearOf | None:
        if not block:
            return None
        errors, clearances = [], []
        for index, entry in enumerate(block):
            mode = f"{entry.body}.{entry.direction}"
            if entry.body == context.powertrain:
                message = (
                    f"'{entry.body}' is the powertrain: min_separation_hz keeps its own modes apart"
                )
                errors.append(context.error((index, "body"), message))
            elif entry.body not in context.bodies:
                others = [b for b in context.bodies if b != context.powertrain]
                known = (
                    f"the bodies besides the powertrain: {', '.join(others)}"
                    if others
                    else ("the problem has no body besides the powertrain")
                )
                message = f"unknown body '{entry.body}' ({known})"
                errors.append(context.error((index, "body"), message))
            elif entry.direction not in context.free.get(entry.body, ()):
                free = ", ".join(context.free.get(entry.body, ())) or "none"
                message = (
                    f"{mode} is not free in variant '{context.variant}' (free: {free}), so it "
                    "has no mode to keep clear of"
                )
                errors.append(context.error((index, "direction"), message))
            elif mode in [c.mode for c in clearances]:
                errors.append(context.error((index,), f"{mode} is listed twice"))
            clearances.append(Clearance(mode, entry.margin_hz))
        if errors:
            raise InputError(errors)
        return cls(tuple(clearances))

    def tracked_modes(self) -> tuple[str, ...]:
        return tuple(c.mode for c in self.clearances)

    def pairs(self, setup: Setup) -> tuple[Pair, ...]:
        """Each (powertrain slot, other slot) pair with its side at the start design."""
        start = setup.at_start
        tracking = setup.tracking
        pairs = []
        for k, clearance in enumerate(self.clearances):
            other = start.other(clearance.mode).frequency_hz
            for slot, mode in enumerate(start.modes):
                side = 1 if mode.frequency_hz >= other else -1
                pairs.append(Pair(slot, tracking.other_slot(clearance.mode), side, k))
        return tuple(pairs)

    def structure(self, setup: Setup) -> tuple[tuple[int, int], ...]:
        """The pairs' slots. Their sides are data (`numeric`), as separation's order is: one
        NLP, and one solver, serve starts on either side."""
        return tuple((p.slot, p.other) for p in self.pairs(setup))

    @staticmethod
    def symbolic(structure: tuple[tuple[int, int], ...], model: SymbolicModel, data: Data) -> Terms:
        f, others = model.frequencies, model.other_frequencies
        m, labels = f.numel(), model.tracking.slot_labels
        sides = data("sides", len(structure))
        gaps = ca.vertcat(
            *[sides[k] * (f[slot] - others[other - m]) for k, (slot, other) in enumerate(structure)]
        )
        names = tuple(f"clear_of[{labels[slot]}|{labels[other]}]" for slot, other in structure)
        return Terms(inequalities=(Block("clear_of", gaps, names, unit="Hz"),))

    def numeric(self, setup: Setup) -> Numbers:
        pairs = self.pairs(setup)
        margins = np.array([self.clearances[p.clearance].margin_hz for p in pairs])
        return Numbers(
            data={"sides": np.array([float(p.side) for p in pairs])},
            bounds={"clear_of": (margins, np.full(len(margins), np.inf))},
        )

    def explain_at_start(self, setup: Setup) -> str | None:
        """A margin that leaves a start side no room: every mode keeps its side of the other
        mode within one solve, so one whose side reaches past the band (or below 0 Hz) cannot
        be placed while the other mode stays near its start frequency."""
        band = setup.settings.criterion(Band)
        lower, upper = (band.lower_hz, band.upper_hz) if band else (0.0, np.inf)
        start = setup.at_start
        reasons = []
        for clearance in self.clearances:
            other, margin = start.other(clearance.mode).frequency_hz, clearance.margin_hz
            above = [m.direction for m in start.modes if m.frequency_hz >= other]
            below = [m.direction for m in start.modes if m.frequency_hz < other]
            sides = []
            if above and other + margin > upper:
                sides.append(
                    f"the modes above it ({', '.join(above)}) would need {other + margin:.4g} Hz"
                    f" or more, above the band's {upper:g} Hz"
                )
            if below and other - margin < max(lower, 0.0):
                edge = f"the band's {lower:g} Hz" if band else "0 Hz"
                sides.append(
                    f"the modes below it ({', '.join(below)}) would need {other - margin:.4g} Hz"
                    f" or less, below {edge}"
                )
            if sides:
                reasons.append(
                    f"clear of {clearance.mode} by {margin:g} Hz: that mode is at {other:.4g} Hz "
                    f"at the start, so, while it stays near there, "
                    + ", and ".join(sides)
                    + " (each mode keeps its side within one solve)"
                )
        return "; ".join(reasons) or None

    def check(self, analysis, setup: Setup) -> Check:
        pairs = self.pairs(setup)
        margins = []
        for pair in pairs:
            clearance = self.clearances[pair.clearance]
            other = analysis.other(clearance.mode).frequency_hz
            # |f_j - f_w|: the requirement whichever side a mode lies (a part as built may
            # cross over); at a feasible point of the NLP it is the start side's gap.
            gap = abs(analysis.modes[pair.slot].frequency_hz - other)
            margins.append(gap - clearance.margin_hz)
        worst = int(np.argmin(margins))
        pair = pairs[worst]
        mode = self.clearances[pair.clearance].mode
        return Check(
            key=self.key,
            section=self.section,
            label="clear of "
            + ", ".join(f"{c.mode} by {c.margin_hz:g} Hz" for c in self.clearances),
            value=float(margins[worst]),
            unit="Hz",
            violation=max(0.0, -float(margins[worst])),
            detail=f"closest: {analysis.modes[pair.slot].direction} at "
            f"{analysis.modes[pair.slot].frequency_hz:.4f} Hz, {mode} at "
            f"{analysis.other(mode).frequency_hz:.4f} Hz",
        )
