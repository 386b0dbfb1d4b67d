"""Frames for the powertrain's rotational DOFs, in which decoupling rates can be measured.

The energy distribution depends on the coordinates: the rate of a roll mode about an axis
that no vehicle axis follows is split over rx, ry and rz. A frame turns the powertrain's three
rotations (its translations and every other body stay in vehicle axes):

- `vehicle`: the vehicle axes X, Y, Z;
- `principal`: the principal axes of the powertrain's inertia tensor, each named after the
  vehicle axis it lies closest to (signs so that it points the same way);
- `tra`: the vehicle axes turned by the smallest rotation that takes the vehicle axis nearest
  the crank axis onto the TRA. That axis (ry for a crank along Y) is then the TRA.

`rotation` gives the frame's axes as the rows of R (vehicle coordinates), so that a rotation
vector's frame coordinates are `R theta`; `dof_transform` puts R into the system's DOFs.
"""

from __future__ import annotations

from enum import StrEnum

import numpy as np

from ..model import System
from ..problem import Problem
from .tra import crank_axis, required_rows, torque_roll_axis

ROTATIONS = ("rx", "ry", "rz")


class Frame(StrEnum):
    VEHICLE = "vehicle"
    TRA = "tra"
    PRINCIPAL = "principal"


def _smallest_rotation(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The rotation matrix Q of least angle with `Q a = b` (unit vectors, a != -b)."""
    axis, cosine = np.cross(a, b), float(a @ b)
    skew = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + skew + skew @ skew / (1.0 + cosine)


def _principal_axes(inertia: np.ndarray) -> np.ndarray:
    """Rows: the principal axes, row k the one closest to vehicle axis k, pointing its way."""
    from scipy.optimize import linear_sum_assignment  # only here: scipy is slow to import

    _, vectors = np.linalg.eigh(inertia)
    rows, columns = linear_sum_assignment(np.abs(vectors), maximize=True)
    axes = vectors[:, columns[np.argsort(rows)]].T
    axes *= np.where(np.diag(axes) < 0, -1.0, 1.0)[:, None]
    if np.linalg.det(axes) < 0:  # keep it right-handed: turn the axis that fits least
        axes[int(np.argmin(np.abs(np.diag(axes))))] *= -1.0
    return axes


def rotation(problem: Problem, frame: Frame | str) -> np.ndarray:
    """The frame's axes as rows, in vehicle coordinates."""
    frame = Frame(frame)
    if frame is Frame.VEHICLE:
        return np.eye(3)
    inertia = problem.body(problem.powertrain).inertia_tensor()
    if frame is Frame.PRINCIPAL:
        return _principal_axes(inertia)
    crank = crank_axis(problem, "the TRA frame")
    nearest = int(np.argmax(np.abs(crank)))
    axis = np.zeros(3)
    axis[nearest] = np.sign(crank[nearest])
    turn = _smallest_rotation(axis, torque_roll_axis(inertia, crank))
    return turn.T


def dof_transform(system: System, frame: Frame | str) -> np.ndarray | None:
    """The orthogonal T with the frame's coordinates `T q` of the system's DOFs: R on the
    powertrain's rotations, the identity elsewhere. None for the vehicle frame."""
    frame = Frame(frame)
    if frame is Frame.VEHICLE:
        return None
    rows = required_rows(system, ROTATIONS, f"the {frame} frame", field="frame")
    transform = np.eye(system.size)
    transform[np.ix_(rows, rows)] = rotation(system.problem, frame)
    return transform
