"""One design analysed numerically, with the tracked body's modes picked out.

This is what verification, the criteria's numeric checks and the reports read: the system's
matrices at one parameter vector, its modal analysis, and for each tracked direction of the
powertrain the mode that fills it, found by the assignment rule or, when the NLP's own shapes
are given, by MAC against them.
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
)
from .static import BatchStatics, batch_statics


@dataclass(frozen=True)
class Tracking:
    """The modes an optimization follows: one per free direction of `body`, in DOF order,
    with the energies measured in `frame` (the powertrain's rotations turned, see `frames`)."""

    body: str
    directions: tuple[str, ...]
    rows: tuple[int, ...]  # each direction's DOF row in the system
    frame: Frame = Frame.VEHICLE

    @classmethod
    def of(cls, system: System, body: str, frame: Frame | str = Frame.VEHICLE) -> Tracking:
        dofs = [(k, d) for k, (b, d) in enumerate(system.dofs) if b == body]
        return cls(body, tuple(d for _, d in dofs), tuple(k for k, _ in dofs), Frame(frame))

    def __len__(self) -> int:
        return len(self.directions)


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

    @property
    def frequencies_hz(self) -> np.ndarray:
        return np.array([m.frequency_hz for m in self.modes])

    @property
    def rates(self) -> np.ndarray:
        return np.array([m.decoupling for m in self.modes])

    @property
    def indices(self) -> list[int]:
        return [m.index for m in self.modes]


def analyse_design(
    system: System,
    p: np.ndarray,
    tracking: Tracking,
    shapes: np.ndarray | None = None,
    frequencies: np.ndarray | None = None,
) -> DesignAnalysis:
    """The analysis at parameters `p`. Without `shapes` each tracked direction takes the mode
    the assignment rule gives it; with them (columns, one per direction), the numeric mode of
    the highest MAC with each. With frequency-dependent elements, `frequencies` and `shapes`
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
        by_direction = {t.direction: t.mode_index for t in body_modes(result, tracking.body)}
        indices = [by_direction[d] for d in tracking.directions]
    else:
        indices = [
            int(np.argmax(mac(matrices.mass, shapes[:, j], result.shapes)))
            for j in range(shapes.shape[1])
        ]
    dominant = result.dominant
    modes = tuple(
        ModeReport(
            direction=direction,
            index=j,
            frequency_hz=float(result.frequencies_hz[j]),
            decoupling=float(result.energy[row, j]),
            dominant=result.dof_labels[int(dominant[j])],
            energy=dict(zip(result.dof_labels, map(float, result.energy[:, j]), strict=True)),
        )
        for direction, row, j in zip(tracking.directions, tracking.rows, indices, strict=True)
    )
    return DesignAnalysis(system, p, matrices, result, tracking, modes)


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
