"""The problem file's units and SI, in one place.

A problem file gives lengths in mm, stiffness in N/mm, mass in kg, inertia in kg m^2 and angles
in degrees; everything below the schema works in SI (m, N/m, rad). Reports show lengths and
displacements in mm, rotations in mrad, stiffness in N/mm.
"""

from __future__ import annotations

import math

MM = 1e-3  # m in one mm
N_PER_MM = 1e3  # N/m in one N/mm
DEGREE = math.pi / 180  # rad in one degree
MRAD = 1e-3  # rad in one mrad
STANDARD_GRAVITY = 9.80665  # m/s^2 in one g

# SI per file unit, by the field a design path names.
FILE_UNITS: dict[str, float] = {"position": MM, "stiffness": N_PER_MM, "loss_factor": 1.0}
FILE_UNITS |= {
    "rotational_stiffness": 1.0,  # N m/rad in the file too
    "attachment_stiffness": N_PER_MM,
    "orientation.euler_deg": DEGREE,
}
FILE_UNIT_NAMES: dict[str, str] = {"position": "mm", "stiffness": "N/mm", "loss_factor": ""}
FILE_UNIT_NAMES |= {
    "rotational_stiffness": "N m/rad",
    "attachment_stiffness": "N/mm",
    "orientation": "deg",  # mounts.<name>.orientation.euler_deg
}


def to_mm(metres):
    """Metres (a number or an array) in mm."""
    return metres * (1 / MM)  # 1000.0 exactly: the product rounds as `1000 * x` does


def to_n_per_mm(newtons_per_metre):
    return newtons_per_metre * (1 / N_PER_MM)


def to_mrad(radians):
    return radians * (1 / MRAD)
