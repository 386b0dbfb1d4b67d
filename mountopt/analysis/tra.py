"""The torque roll axis (TRA), the elastic torque axis (eTRA) and how far apart they are.

- **TRA**: the axis about which a free rigid body starts to turn under a torque about the
  crank axis c: `tra = I^-1 c / |I^-1 c|`, through the CG, with I the inertia tensor at the
  CG (`Body.inertia_tensor`, products of inertia with a minus sign).
- **eTRA**: the static response to a unit crank torque with the powertrain free and every
  other body held, `[u; theta] = K_s^-1 [0; c]`. Its direction is `theta / |theta|`, and the
  point of that screw axis nearest the CG is `CG + theta x u / |theta|^2`.
- The misalignment `arccos |tra . etra|` (deg) and the offset `|theta x u| / |theta|^2` of
  the eTRA line from the CG.
- The TRA rotation `q_T = [0; tra]` is a mode of the powertrain on a held base exactly when
  `K q_T = rho M q_T`. As `M q_T` is parallel to `[0; c]`, that is `K^-1 [0; c]` parallel to
  `q_T`: the static response to a crank torque is a rotation about the TRA with no
  translation of the CG (angle 0, offset 0 and no screw pitch). `residual` measures how far
  it is from a mode: `sqrt(r' M^-1 r / f' M^-1 f)` with `f = K q_T`, `r = f - rho M q_T` and
  `rho` the Rayleigh quotient. The `M^-1` norm gives force and moment rows one unit and, unlike
  a diagonal weight, does not depend on the axes: a rotated layout has the same residual.
- A mode's *TRA purity*: the mass-weighted MAC between it and the rigid rotation about the
  TRA; the *roll mode* is the mode of the highest purity.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from ..model import System
from ..problem import DIRECTIONS, Problem
from .dynamic_modes import StiffnessAt, StiffnessEvaluation
from .modal import analyse, mac, require_held

CRANK_AXIS_FIELD = "powertrain.crank_axis"


def crank_axis(problem: Problem, needed_by: str) -> np.ndarray:
    """The problem's unit crank axis; an error naming the key where the file has none."""
    if problem.crank_axis is None:
        raise InputError(
            [
                f"{CRANK_AXIS_FIELD}: {needed_by} needs the powertrain's crank axis; write "
                f"`powertrain: {{body: {problem.powertrain}, crank_axis: [x, y, z]}}`, the "
                "crankshaft's direction in vehicle axes ([0, 1, 0] for a transverse engine "
                "along Y, [1, 0, 0] for a longitudinal one)"
            ]
        )
    return np.asarray(problem.crank_axis, float)


def torque_roll_axis(inertia: np.ndarray, crank: np.ndarray) -> np.ndarray:
    """`I^-1 c / |I^-1 c|`."""
    direction = np.linalg.solve(inertia, crank)
    return direction / np.linalg.norm(direction)


def misalignment_deg(a: np.ndarray, b: np.ndarray) -> float:
    """The angle between two lines (undirected), in degrees."""
    cosine = abs(float(a @ b)) / (np.linalg.norm(a) * np.linalg.norm(b))
    return float(np.degrees(np.arccos(min(cosine, 1.0))))


@dataclass(frozen=True)
class ElasticAxis:
    """The static response `[u; theta]` of a body on its mounts to a unit crank torque."""

    translation: np.ndarray  # u, m per N m
    rotation: np.ndarray  # theta, rad per N m

    @property
    def direction(self) -> np.ndarray:
        return self.rotation / np.linalg.norm(self.rotation)

    @property
    def offset(self) -> np.ndarray:
        """From the CG to the nearest point of the axis (m): `theta x u / |theta|^2`."""
        return np.cross(self.rotation, self.translation) / (self.rotation @ self.rotation)

    @property
    def pitch(self) -> float:
        """Translation along the axis per radian (m): 0 for a pure rotation."""
        return float(self.rotation @ self.translation / (self.rotation @ self.rotation))


def elastic_axis(static_stiffness: np.ndarray, crank: np.ndarray) -> ElasticAxis:
    """From the 6x6 static stiffness of one body at its CG (the others held)."""
    response = np.linalg.solve(static_stiffness, np.r_[np.zeros(3), crank])
    return ElasticAxis(response[:3], response[3:])


def tra_shape(tra: np.ndarray) -> np.ndarray:
    """The rigid rotation about the TRA through the CG, in a body's six CG coordinates."""
    return np.r_[np.zeros(3), tra]


def tra_residual(stiffness: np.ndarray, mass: np.ndarray, tra: np.ndarray) -> float:
    """`sqrt(r' M^-1 r / f' M^-1 f)`, `f = K q_T`, `r = f - rho M q_T`, `rho = q_T' K q_T /
    q_T' M q_T`, over one body's six CG coordinates: 0 exactly when the TRA rotation is a mode."""
    shape = tra_shape(tra)
    force, momentum = stiffness @ shape, mass @ shape
    rho = (shape @ force) / (shape @ momentum)
    residual = force - rho * momentum
    squared = residual @ np.linalg.solve(mass, residual) / (force @ np.linalg.solve(mass, force))
    return float(np.sqrt(squared))


def required_rows(
    system: System, directions: tuple[str, ...], needed_by: str, field: str = "variant"
) -> list[int]:
    """The system rows of the powertrain's `directions`, which must all be free; else an
    error naming `field`."""
    body = system.problem.powertrain
    missing = [d for d in directions if (body, d) not in system.dofs]
    if missing:
        every = "DOF" if len(directions) == len(DIRECTIONS) else "rotation"
        raise InputError(
            [
                f"{field}: {needed_by} needs every {every} of '{body}' free; variant "
                f"'{system.variant.name}' holds {', '.join(missing)}"
            ]
        )
    return [system.dof_index(body, d) for d in directions]


def powertrain_rows(system: System, needed_by: str) -> list[int]:
    """The system rows of the powertrain's six DOFs, which must all be free."""
    return required_rows(system, DIRECTIONS, needed_by)


@dataclass(frozen=True)
class TraResult:
    """The TRA, the eTRA and the roll mode of one design."""

    problem: str
    variant: str
    body: str
    cg: np.ndarray  # m
    crank_axis: np.ndarray
    tra: np.ndarray
    etra: ElasticAxis
    residual: float  # the TRA-eigenvector residual (dynamic stiffness)
    roll_mode: int  # 0-based, in the variant's frequency order
    roll_frequency_hz: float
    tra_purity: float
    stiffness: StiffnessEvaluation = field(default_factory=StiffnessEvaluation)  # the modes'

    @property
    def frequency_dependent(self) -> bool:
        """The modes take K'(f) (the residual's K is the quasi-static one)."""
        return self.stiffness.method is not StiffnessAt.CONSTANT

    @property
    def angle_deg(self) -> float:
        return misalignment_deg(self.tra, self.etra.direction)

    @property
    def offset_m(self) -> float:
        return float(np.linalg.norm(self.etra.offset))

    @property
    def etra_point(self) -> np.ndarray:
        return self.cg + self.etra.offset


def analyse_tra(system: System, p: np.ndarray | None = None) -> TraResult:
    """The TRA analysis of the powertrain at parameters `p` (default: nominal)."""
    problem = system.problem
    crank = crank_axis(problem, "the TRA")
    rows = powertrain_rows(system, "the TRA")
    body = problem.body(problem.powertrain)
    matrices = system.matrices(p)
    block = np.ix_(rows, rows)
    require_held(
        matrices.static_stiffness[block],
        tuple(system.dof_labels[r] for r in rows),
        f"the eTRA (the static turn of '{body.name}' under a crank torque)",
        system.variant.name,
    )
    tra = torque_roll_axis(body.inertia_tensor(), crank)
    shape = np.zeros(system.size)
    shape[rows] = tra_shape(tra)
    modal = analyse(system, p)  # with frequency-dependent elements, each mode at its own f
    purities = mac(matrices.mass, shape, modal.shapes)
    roll = int(np.argmax(purities))
    return TraResult(
        problem=problem.name,
        variant=system.variant.name,
        body=body.name,
        cg=np.asarray(body.cg, float),
        crank_axis=crank,
        tra=tra,
        etra=elastic_axis(matrices.static_stiffness[block], crank),
        residual=tra_residual(matrices.stiffness[block], matrices.mass[block], tra),
        roll_mode=roll,
        roll_frequency_hz=float(modal.frequencies_hz[roll]),
        tra_purity=float(purities[roll]),
        stiffness=modal.stiffness,
    )
