"""Mount orientations: Euler angles and the rotation T whose rows are a mount's local axes.

The convention, in one place:

- `T` (3 x 3) holds the local u, v, w axes of a mount as its ROWS, in vehicle coordinates: the
  direction cosines of Eq. 3. A local stiffness `diag(k)` is `T' diag(k) T` in vehicle axes.
- `A = T'` maps local to vehicle coordinates; its COLUMNS are the local axes.
- Euler angles `[a, b, c]` are the angles about the x, y and z axes, in that order whatever the
  sequence. A sequence names the factors of A from left to right: `zyx` (the default) is
  `A = Rz(c) Ry(b) Rx(a)`, i.e. turn the mount about the vehicle X axis by a, then about the
  vehicle Y axis by b, then about the vehicle Z axis by c (equivalently: about z, then the new
  y, then the newest x). `Rx(a) = [[1, 0, 0], [0, cos a, -sin a], [0, sin a, cos a]]` and
  alike: right-handed, positive angles turn counter-clockwise looking down the axis.
- Only the six sequences of three different axes (Tait-Bryan) are accepted, so that each angle
  belongs to one axis and `euler_deg.y` names it.

`local_axes` works on numbers, numpy arrays (a batch of angles) and CasADi expressions alike:
the NLP computes a designed mount's rotation from its angles symbolically, so the rotation
stays exactly orthonormal and smooth in the design.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import casadi as ca
import numpy as np

SEQUENCES: tuple[str, ...] = ("xyz", "xzy", "yxz", "yzx", "zxy", "zyx")
DEFAULT_SEQUENCE = "zyx"
AXIS_NAMES = ("x", "y", "z")
ROUNDING_NOISE = 1e-12  # rad


def _trigonometry(angle: Any) -> tuple[Any, Any]:
    if isinstance(angle, ca.SX | ca.MX):
        return ca.cos(angle), ca.sin(angle)
    return np.cos(angle), np.sin(angle)


def elementary(axis: int, angle: Any) -> list[list[Any]]:
    """R_x, R_y or R_z (axis 0, 1, 2) of `angle` (rad), as nested lists."""
    c, s = _trigonometry(angle)
    if axis == 0:
        return [[1, 0, 0], [0, c, -s], [0, s, c]]
    if axis == 1:
        return [[c, 0, s], [0, 1, 0], [-s, 0, c]]
    return [[c, -s, 0], [s, c, 0], [0, 0, 1]]


def _product(left: list[list[Any]], right: list[list[Any]]) -> list[list[Any]]:
    """A 3 x 3 product that skips the exact zeros and ones of the elementary matrices, so a
    CasADi expression holds only the products that matter."""

    def term(a: Any, b: Any) -> Any:
        if _is_number(a, 0) or _is_number(b, 0):
            return 0
        if _is_number(a, 1):
            return b
        if _is_number(b, 1):
            return a
        return a * b

    rows = []
    for i in range(3):
        row = []
        for j in range(3):
            terms = [t for k in range(3) if not _is_number(t := term(left[i][k], right[k][j]), 0)]
            row.append(sum(terms[1:], terms[0]) if terms else 0)
        rows.append(row)
    return rows


def _is_number(value: Any, number: int) -> bool:
    return isinstance(value, int) and value == number


def local_axes(angles: Sequence[Any], sequence: str = DEFAULT_SEQUENCE) -> list[list[Any]]:
    """T: the rows are the local u, v, w axes in vehicle coordinates, of Euler angles (rad)
    about x, y, z under `sequence` (A = R_s1 R_s2 R_s3 from left to right, T = A')."""
    if sequence not in SEQUENCES:
        raise ValueError(f"unknown sequence {sequence!r}")
    factors = [
        elementary(AXIS_NAMES.index(name), angles[AXIS_NAMES.index(name)]) for name in sequence
    ]
    local_to_vehicle = _product(_product(factors[0], factors[1]), factors[2])
    return [[local_to_vehicle[j][i] for j in range(3)] for i in range(3)]


def rotation_matrix(angles: Sequence[float], sequence: str = DEFAULT_SEQUENCE) -> np.ndarray:
    """T of numeric angles (rad), as an array."""
    return np.array(
        [[float(value) for value in row] for row in local_axes(angles, sequence)], dtype=float
    )


def euler_angles(rotation: np.ndarray, sequence: str = DEFAULT_SEQUENCE) -> np.ndarray:
    """The angles (rad) about x, y, z whose `local_axes` is `rotation` (T, rows = local axes).

    At gimbal lock (the middle angle at +-90 deg) the split between the first and last angle is
    not unique; the last factor's angle is then 0."""
    import warnings

    from scipy.spatial.transform import Rotation  # only here: scipy is slow to import

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # "Gimbal lock detected"
        in_order = Rotation.from_matrix(np.asarray(rotation, float).T).as_euler(sequence.upper())
    angles = np.zeros(3)
    for name, angle in zip(sequence, in_order, strict=True):
        angles[AXIS_NAMES.index(name)] = angle
    # Rounding noise made an exact 0, so an axis-aligned mount's angles fold in the NLP.
    return np.where(np.abs(angles) < ROUNDING_NOISE, 0.0, angles)
