"""One design analysed numerically, with the tracked body's modes picked out.

This is what verification, the criteria's numeric checks and the reports read: the system's
matrices at one parameter vector, its modal analysis, and for each tracked direction of the
powertrain the mode that fills it, found by the assignment rule or, when the NLP's own shapes
are given, by MAC against them.

Criteria may track modes of other bodies too (`Criterion.tracked_modes`, e.g. a wheel's hop
for `clear_of`): those are `Tracking.others`, labelled by the same assignment rule (the
powertrain's directions first, then every other DOF), and reported apart from the
powertrain's, so that band, separation and decoupling see the powertrain's modes alone.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..model import Matrices, System
from .frames import Frame, dof_transform
from .modal import (
    BatchModes,
    ModalResult,
    analyse,
    analyse_matrices,
    batch_analysis,
    batch_body_modes,
    body_modes,
    mac,
    mode_labels,
)
from .static import BatchStatics, batch_statics


@dataclass(frozen=True)
class Tracking:
    """The modes an optimization follows: one per free direction of `body`, in DOF order,
    with the energies measured in `frame` (the powertrain's rotations turned, see `frames`);
    then the `others` (DOF labels "body.direction" of other bodies) that criteria ask for.

    `len()` counts the powertrain's slots alone; `slots` counts all."""

    body: str
    directions: tuple[str, ...]
    rows: tuple[int, ...]  # each direction's DOF row in the system
    frame: Frame = Frame.VEHICLE
    others: tuple[str, ...] = ()
    other_rows: tuple[int, ...] = ()

    @classmethod
    def of(
        cls,
        system: System,
        body: str,
        frame: Frame | str = Frame.VEHICLE,
        others: tuple[str, ...] = (),
    ) -> Tracking:
        dofs = [(k, d) for k, (b, d) in enumerate(system.dofs) if b == body]
        others = tuple(dict.fromkeys(others))
        rows = tuple(system.dof_labels.index(label) for label in others)
        directions, own_rows = tuple(d for _, d in dofs), tuple(k for k, _ in dofs)
        return cls(body, directions, own_rows, Frame(frame), others, rows)

    def __len__(self) -> int:
        return len(self.directions)

    @property
    def slots(self) -> int:
        return len(self.directions) + len(self.others)

    @property
    def slot_labels(self) -> tuple[str, ...]:
        """One label per slot: the powertrain's directions, then the others' DOF labels."""
        return self.directions + self.others

    def other_slot(self, label: str) -> int:
        """The slot of another body's tracked mode, among all slots."""
        return len(self.directions) + self.others.index(label)


@dataclass(frozen=True)
class ModeReport:
    """A tracked mode as the numeric modal analysis gives it."""

    direction: str
    index: int  # 0-based, in the variant's frequency order
    frequency_hz: float
    decoupling: float  # energy fraction in the tracked direction
    dominant: str  # the DOF with the largest energy fraction
    energy: dict[str, float]


@dataclass(frozen=True)
class DesignAnalysis:
    """The numeric analysis of one design, with the tracked modes in the tracking's order."""

    system: System
    p: np.ndarray
    matrices: Matrices
    modal: ModalResult
    tracking: Tracking
    modes: tuple[ModeReport, ...]
    others: tuple[ModeReport, ...] = ()  # the other bodies' tracked modes; direction = label

    @property
    def frequencies_hz(self) -> np.ndarray:
        return np.array([m.frequency_hz for m in self.modes])

    @property
    def rates(self) -> np.ndarray:
        return np.array([m.decoupling for m in self.modes])

    @property
    def indices(self) -> list[int]:
        return [m.index for m in self.modes]

    @property
    def slot_indices(self) -> list[int]:
        """The mode index of every slot: the powertrain's, then the others'."""
        return [m.index for m in (*self.modes, *self.others)]

    def other(self, label: str) -> ModeReport:
        return self.others[self.tracking.others.index(label)]


def _slot_modes(result: ModalResult, tracking: Tracking) -> list[int]:
    """The mode of each slot by the assignment rule."""
    by_direction = {t.direction: t.mode_index for t in body_modes(result, tracking.body)}
    indices = [by_direction[d] for d in tracking.directions]
    if tracking.others:
        labels = mode_labels(result.energy, result.dof_labels, tracking.body).tolist()
        indices += [labels.index(row) for row in tracking.other_rows]
    return indices


def _report(result: ModalResult, label: str, row: int, j: int) -> ModeReport:
    return ModeReport(
        direction=label,
        index=j,
        frequency_hz=float(result.frequencies_hz[j]),
        decoupling=float(result.energy[row, j]),
        dominant=result.dof_labels[int(result.dominant[j])],
        energy=dict(zip(result.dof_labels, map(float, result.energy[:, j]), strict=True)),
    )


def analyse_design(
    system: System,
    p: np.ndarray,
    tracking: Tracking,
    shapes: np.ndarray | None = None,
    frequencies: np.ndarray | None = None,
) -> DesignAnalysis:
    """The analysis at parameters `p`. Without `shapes` each slot takes the mode the
    assignment rule gives it; with them (columns, one per slot), the numeric mode of the
    highest MAC with each. With frequency-dependent elements, `frequencies` and `shapes`
    (an NLP's eigenpairs) seed the fixed-point iteration of those modes, so that the solution
    of f = f(K'(f)) near each is the one checked."""
    matrices = system.matrices(p)
    transform = dof_transform(system, tracking.frame)
    if system.frequency_dependent:
        start = None if shapes is None or frequencies is None else (frequencies, shapes)
        result = analyse(system, p, start, transform)
    else:
        result = analyse_matrices(matrices, system.dof_labels, transform)
    if shapes is None:
        indices = _slot_modes(result, tracking)
    else:
        indices = [
            int(np.argmax(mac(matrices.mass, shapes[:, j], result.shapes)))
            for j in range(shapes.shape[1])
        ]
    reports = [
        _report(result, label, row, j)
        for label, row, j in zip(
            tracking.slot_labels, tracking.rows + tracking.other_rows, indices, strict=True
        )
    ]
    m = len(tracking)
    return DesignAnalysis(
        system, p, matrices, result, tracking, tuple(reports[:m]), tuple(reports[m:])
    )


@dataclass(frozen=True)
class TrackedBatch:
    """Many designs analysed at once (the batch form of `DesignAnalysis`): each design's
    tracked modes by the same assignment rule, as arrays with the design first."""

    parameters: np.ndarray  # (N, P) the parameter vectors
    modes: BatchModes  # every mode of every design
    tracking: Tracking
    frequencies_hz: np.ndarray  # (N, m) of the tracked modes, in the tracking's order
    rates: np.ndarray  # (N, m) their decoupling rates
    system: System | None = None  # for the static quantities, evaluated when first asked
    varying: tuple[int, ...] | None = None  # the parameters that differ between the rows

    def __len__(self) -> int:
        return len(self.parameters)

    @cached_property
    def statics(self) -> BatchStatics:
        """K_s, the local deflection maps and static stiffnesses of every design."""
        if self.system is None:
            raise ValueError("this batch was analysed without its system")
        return batch_statics(self.system, self.parameters, self.varying)

    @property
    def orders(self) -> np.ndarray:
        """(N, m): each design's tracked slots in ascending frequency (a stable sort, as
        `prepare` takes a start's order)."""
        return np.argsort(self.frequencies_hz, axis=1, kind="stable")

    def subset(self, rows: np.ndarray) -> TrackedBatch:
        """The designs `rows` (indices or a mask) alone."""
        modes = BatchModes(
            self.modes.dof_labels, self.modes.frequencies_hz[rows], self.modes.energy[rows]
        )
        return TrackedBatch(
            self.parameters[rows],
            modes,
            self.tracking,
            self.frequencies_hz[rows],
            self.rates[rows],
            self.system,
            self.varying,
        )


def analyse_batch(
    system: System,
    parameters: np.ndarray,
    tracking: Tracking,
    varying: tuple[int, ...] | None = None,
) -> TrackedBatch:
    """The modal analyses of the rows of `parameters` (`batch_analysis`; `varying` the
    parameters that differ between them, where the caller knows), with each design's
    tracked modes picked out by the assignment rule (`batch_body_modes`)."""
    parameters = np.atleast_2d(np.asarray(parameters, float))
    modes = batch_analysis(system, parameters, varying=varying)
    directions, frequencies, rates = batch_body_modes(modes, tracking.body)
    columns = [directions.index(d) for d in tracking.directions]
    return TrackedBatch(
        parameters, modes, tracking, frequencies[:, columns], rates[:, columns], system, varying
    )
