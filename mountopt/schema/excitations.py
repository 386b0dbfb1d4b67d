"""Excitations in the file: one frequency (loads at CGs), or one engine order over a speed
range (a torque about an axis and a force along one), checked and converted to SI."""

from __future__ import annotations

import numpy as np

from .. import limits
from ..errors import unknown_name
from ..problem import Amplitude, Excitation, Load, OrderExcitation, Unbalance, transfer_moment
from ..units import DEGREE, MM
from .models import (
    ForceIn,
    LoadIn,
    OrderExcitationIn,
    ProblemIn,
    SingleExcitationIn,
    TorqueIn,
)

Problems = list[tuple[tuple, str]]


def crank_axis(parsed: ProblemIn) -> tuple[float, float, float] | None:
    """The powertrain's crank axis, where the file gives one (`powertrain: {body, crank_axis}`);
    None where `powertrain` is a plain name."""
    axis = getattr(parsed.powertrain, "crank_axis", None)
    return None if axis is None else tuple(float(a) for a in axis)


def _unit(where: tuple, vector) -> tuple[tuple[float, float, float] | None, Problems]:
    norm = float(np.linalg.norm(vector))
    if norm == 0:
        return None, [(where, "the axis must not be the zero vector")]
    return tuple(float(v) / norm for v in vector), []


def _amplitude(where: tuple, value, key: str, rpm: tuple[float, float]) -> tuple:
    """A number, or a table {rpm: [...], <key>: [...]} that covers the speed range."""
    if isinstance(value, float | int):
        return Amplitude((rpm[0],), (float(value),)), []
    speeds, values = list(value.rpm), list(getattr(value, key))
    errors: Problems = []
    if len(values) != len(speeds):
        errors.append(
            ((*where, key), f"expected {len(speeds)} values, one per rpm, got {len(values)}")
        )
    if np.any(np.diff(speeds) <= 0):
        errors.append(((*where, "rpm"), "the speeds must increase strictly"))
    elif speeds[0] > rpm[0] or speeds[-1] < rpm[1]:
        message = (
            f"the table ({speeds[0]:g}-{speeds[-1]:g} rpm) must cover the range "
            f"{rpm[0]:g}-{rpm[1]:g} rpm"
        )
        errors.append(((*where, "rpm"), message))
    return Amplitude(tuple(speeds), tuple(values)), errors


def _torque(where: tuple, torque: TorqueIn, spec: OrderExcitationIn, parsed: ProblemIn):
    amplitude, errors = _amplitude((*where, "amplitude"), torque.amplitude, "n_m", spec.rpm)
    if torque.about == "crank":
        axis = crank_axis(parsed)
        if axis is None:
            message = (
                "'crank' needs the powertrain's crank axis (powertrain: {body: NAME, "
                "crank_axis: [x, y, z]}); or give the axis itself, e.g. about: [0, 1, 0]"
            )
            return amplitude, None, [*errors, ((*where, "about"), message)]
    else:
        axis = torque.about
    unit, problems = _unit((*where, "about"), axis)
    return amplitude, unit, errors + problems


def _force(where: tuple, force: ForceIn, spec: OrderExcitationIn):
    errors: Problems = []
    if (force.unbalance is None) == (force.amplitude is None):
        return None, None, [(where, "give exactly one of `unbalance` and `amplitude`")]
    if force.unbalance is not None:
        if spec.order != 2:
            message = (
                "the free force 4 m r w^2 (r/l) is of order 2; this excitation's order is "
                f"{spec.order:g}"
            )
            errors.append(((*where, "unbalance"), message))
        u = force.unbalance
        if u.rod_length_mm <= u.crank_radius_mm:  # no slider-crank has it; r / l would blow up
            message = (
                f"the rod ({u.rod_length_mm:g} mm) must be longer than the crank radius "
                f"({u.crank_radius_mm:g} mm)"
            )
            errors.append(((*where, "unbalance", "rod_length_mm"), message))
        amplitude = Unbalance(u.mass_kg, u.crank_radius_mm * MM, u.rod_length_mm * MM, u.cylinders)
    else:
        amplitude, errors = _amplitude((*where, "amplitude"), force.amplitude, "n", spec.rpm)
    unit, problems = _unit((*where, "along"), force.along)
    return amplitude, unit, errors + problems


def _lowest_speed(spec: OrderExcitationIn) -> str | None:
    """Why the range's lowest speed excites a frequency below any frequency response's (frf
    refuses it too), or None."""
    lowest = spec.order * spec.rpm[0] / 60.0
    if lowest >= limits.LOWEST_RESPONSE_HZ:
        return None
    return (
        f"order {spec.order:g} at {spec.rpm[0]:g} rpm excites {lowest:.4g} Hz, below the "
        f"{limits.LOWEST_RESPONSE_HZ:g} Hz a frequency response takes (below, a load is "
        f"static): the range must start at {60.0 * limits.LOWEST_RESPONSE_HZ / spec.order:.4g} "
        "rpm or above"
    )


def order_excitation(
    name: str, spec: OrderExcitationIn, parsed: ProblemIn, powertrain: str
) -> tuple[OrderExcitation | None, Problems]:
    where = ("excitations", name)
    errors: Problems = []
    if spec.rpm[0] >= spec.rpm[1] or spec.rpm[0] <= 0:
        errors.append(((*where, "rpm"), f"needs 0 < low < high, got {list(spec.rpm)}"))
    elif too_slow := _lowest_speed(spec):
        errors.append(((*where, "rpm"), too_slow))
    body = spec.body or powertrain
    if body not in parsed.bodies:
        errors.append(((*where, "body"), unknown_name("body", body, parsed.bodies)))
    if spec.torque is None and spec.force is None:
        errors.append((where, "give a `torque`, a `force` or both"))
    if errors:
        return None, errors
    torque = axis = force = along = None
    if spec.torque is not None:
        torque, axis, problems = _torque((*where, "torque"), spec.torque, spec, parsed)
        errors += problems
    if spec.force is not None:
        force, along, problems = _force((*where, "force"), spec.force, spec)
        errors += problems
    if errors:
        return None, errors
    at = spec.force.at if spec.force is not None else None
    excitation = OrderExcitation(
        name=name,
        rpm=(float(spec.rpm[0]), float(spec.rpm[1])),
        order=spec.order,
        body=body,
        torque=torque,
        torque_axis=axis or (0.0, 1.0, 0.0),
        torque_phase=spec.torque.phase_deg * DEGREE if spec.torque is not None else 0.0,
        force=force,
        force_axis=along or (0.0, 0.0, 1.0),
        force_at=None if at is None else tuple(c * MM for c in at),
    )
    return excitation, []


def _at_the_cg(body: str, load: LoadIn, parsed: ProblemIn) -> Load:
    """A load whose force acts at `at` (mm), as the same force at the body's CG and the
    moment (at - cg) x force added to its own (an unknown body keeps its load as given: the
    caller names it)."""
    known = parsed.bodies.get(body)
    if load.at is None or known is None:
        return Load(body, load.force, load.moment)
    at, cg = (np.asarray(point, float) * MM for point in (load.at, known.cg))
    moment = np.asarray(load.moment, float) + transfer_moment(np.asarray(load.force, float), at, cg)
    return Load(body, load.force, tuple(float(c) for c in moment))


def excitations(parsed: ProblemIn, powertrain: str) -> tuple[dict, Problems]:
    """Every excitation of the file, by name."""
    found, errors = {}, []
    for name, spec in parsed.excitations.items():
        if isinstance(spec, SingleExcitationIn):
            for body in spec.loads:
                if body not in parsed.bodies:
                    message = unknown_name("body", body, parsed.bodies)
                    errors.append((("excitations", name, "loads", body), message))
            loads = tuple(_at_the_cg(body, load, parsed) for body, load in spec.loads.items())
            found[name] = Excitation(name, spec.frequency_hz, loads)
            continue
        excitation, problems = order_excitation(name, spec, parsed, powertrain)
        errors += problems
        if excitation is not None:
            found[name] = excitation
    return found, errors
