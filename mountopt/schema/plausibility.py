"""Warnings for numbers that look like a unit slip: positions typed in metres, stiffnesses in
N/m. Both files are legal and run; the slip shows only as modes at absurd frequencies.

Two closed-form checks on the powertrain, no modal analysis:
- the spread of its mounts (the largest distance between two of them) against its radius of
  gyration sqrt(mean principal moment / m): real layouts spread their mounts over several radii
  of gyration; positions typed in metres put them within a few millimetres;
- its translational frequency estimate sqrt(k / m) / 2 pi, with k the mean translational
  stiffness of the elements on it, sum of (k_u + k_v + k_w) / 3 (the trace of each element's
  stiffness, which no rotation changes; an attachment in series taken on each axis):
  mounting systems lie at about 5-30 Hz.
"""

from __future__ import annotations

import numpy as np

from ..problem import Body, Mount, Rod

DENSEST = 22_590.0  # kg/m^3: osmium, the densest element
LEAST_SPREAD = 0.25  # radii of gyration: real layouts spread their mounts over 2-5
PLAUSIBLE_HZ = (1.0, 60.0)  # the translational estimate's plausible range


def _spread(positions: list[tuple[float, float, float]]) -> float:
    points = np.array(positions)
    return float(np.max(np.linalg.norm(points[:, None] - points[None], axis=2)))


def compactness_warning(body: Body) -> str | None:
    """No body is more compact than a solid sphere of the densest material: its mean principal
    moment, sum of r^2 dm over 3 x 2, is least for that sphere, 2/5 m R^2. A radius of gyration
    below the sphere's is a slip of the inertia's (or the mass's) unit."""
    principal = np.linalg.eigvalsh(body.inertia_tensor())
    if principal[0] <= 0:
        return None  # not a body's tensor: an error of its own
    radius = float(np.sqrt(np.mean(principal) / body.mass))
    sphere = float((3 * body.mass / (4 * np.pi * DENSEST)) ** (1 / 3))
    least = np.sqrt(2 / 5) * sphere
    if radius >= least:
        return None
    return (
        f"the radius of gyration sqrt(mean principal moment / mass) is {1e3 * radius:.3g} mm, "
        f"less than the {1e3 * least:.3g} mm of a solid osmium sphere of {body.mass:g} kg, the "
        "most compact body there is: were the moments typed in another unit than kg m^2 (or "
        "the mass in another than kg)? Its rotational modes come out too high"
    )


def unit_slip_warnings(powertrain: Body, mounts: list[Mount], rods: list[Rod]) -> list[str]:
    on = [m for m in mounts if powertrain.name in m.connects]
    rods_on = [r for r in rods if powertrain.name in r.connects]
    warnings = []
    radius = float(
        np.sqrt(np.mean(np.linalg.eigvalsh(powertrain.inertia_tensor())) / powertrain.mass)
    )
    if len(on) >= 3 and radius > 0:
        spread = _spread([m.position for m in on])
        if spread < LEAST_SPREAD * radius:
            warnings.append(
                f"mounts: the {len(on)} mounts on '{powertrain.name}' lie within "
                f"{1e3 * spread:.3g} mm of one another, against its radius of gyration of "
                f"{1e3 * radius:.3g} mm: were the positions typed in metres (they are read in "
                "mm), or the mass and inertia in other units than kg and kg m^2? Mounts that "
                "close cannot hold its rotations"
            )
    trace = sum(sum(m.series_stiffness) for m in on) + sum(r.axial_stiffness for r in rods_on)
    if trace > 0:
        estimate = float(np.sqrt(trace / 3 / powertrain.mass) / (2 * np.pi))
        low, high = PLAUSIBLE_HZ
        if not low <= estimate <= high:
            warnings.append(
                f"mounts: the elements on '{powertrain.name}' give it a translational frequency "
                f"of about {estimate:.3g} Hz (sqrt(k / m) / 2 pi with k the sum of (k_u + k_v "
                f"+ k_w) / 3), where mounting systems lie at about 5-30 Hz: were the stiffnesses "
                "typed in another unit than N/mm, or the mass in another than kg?"
            )
    return warnings
