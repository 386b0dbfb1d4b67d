"""Independent Exudyn oracle for the natural frequencies of a mounting system.

Models rigid bodies on linear three-axis elastic elements, linearized at the reference
configuration, entirely with Exudyn's own items and eigen-solver:

- Each body is an ``ObjectRigidBody`` on a ``NodeRigidBodyRxyz`` placed at its CG with zero
  reference rotation, so at the reference the six node coordinates are the global translations of
  the CG and small rotations about the global X, Y, Z axes. Mass and inertia tensor about the CG
  go in through ``RigidBodyInertia`` (COM at the node).
- Each element is a spring on the relative translation of the two material points that coincide
  at its position; no rotational stiffness. Axis-aligned elements (``T`` exactly the identity) are
  ``ObjectConnectorCartesianSpringDamper`` between ``MarkerBodyPosition`` markers; rotated ones
  are ``ObjectConnectorRigidBodySpringDamper`` between ``MarkerBodyRigid`` markers whose frames
  carry the local u, v, w axes as columns (``T.T``), with a 6x6 stiffness whose rotational block is
  zero. ``"ground"`` is an ``ObjectGround``.
- No gravity and unloaded springs, so Exudyn's Jacobian at the reference is the linear stiffness.
  Held coordinates are removed with ``constrainedCoordinates`` of ``mbs.ComputeODE2Eigenvalues``.
"""

from __future__ import annotations

import contextlib
import io
from collections.abc import Mapping, Sequence
from typing import Any

import exudyn as exu
import numpy as np
from exudyn.itemInterface import (
    MarkerBodyPosition,
    MarkerBodyRigid,
    NodeRigidBodyRxyz,
    ObjectConnectorCartesianSpringDamper,
    ObjectConnectorRigidBodySpringDamper,
    ObjectGround,
    ObjectRigidBody,
)
from exudyn.rigidBodyUtilities import RigidBodyInertia

DOF_NAMES: tuple[str, ...] = ("x", "y", "z", "rx", "ry", "rz")
GROUND = "ground"


def exudyn_frequencies(
    bodies: Mapping[str, Mapping[str, Any]],
    elements: Sequence[Mapping[str, Any]],
    free: Mapping[str, Sequence[str]],
) -> np.ndarray:
    """Natural frequencies (Hz, sorted ascending) of the linearized system computed with Exudyn.

    ``bodies``: name -> {"mass", "cg" (global, m), "inertia" (3x3 about the CG, global axes)}.
    ``elements``: {"connects": (a, b), "position", "stiffness" (along local u, v, w),
    "rotation" (rows = local u, v, w axes in global)}; ``a``/``b`` are body names or "ground".
    ``free``: body -> free DOFs among x, y, z, rx, ry, rz; other DOFs (and absent bodies) are held.
    """
    unknown = set(free) - set(bodies)
    if unknown:
        raise ValueError(f"free DOFs given for unknown bodies: {sorted(unknown)}")
    # Exudyn reports warnings (e.g. the inertia triangle inequality) through exu.Print -> stdout.
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        return _frequencies(bodies, elements, free)


def _frequencies(
    bodies: Mapping[str, Mapping[str, Any]],
    elements: Sequence[Mapping[str, Any]],
    free: Mapping[str, Sequence[str]],
) -> np.ndarray:
    mbs = exu.SystemContainer().AddSystem()
    objects: dict[str, Any] = {GROUND: mbs.AddObject(ObjectGround())}
    cgs: dict[str, np.ndarray] = {GROUND: np.zeros(3)}
    held: list[tuple[Any, int]] = []  # (node, local coordinate index) fixed at zero
    for name, data in bodies.items():
        if name == GROUND:
            raise ValueError("'ground' is reserved for the fixed frame")
        free_dofs = set(free.get(name, ()))
        bad = free_dofs - set(DOF_NAMES)
        if bad:
            raise ValueError(f"unknown DOF names for {name!r}: {sorted(bad)}")
        cg = np.asarray(data["cg"], dtype=float).reshape(3)
        inertia = RigidBodyInertia(
            mass=float(data["mass"]),
            inertiaTensor=np.asarray(data["inertia"], dtype=float).reshape(3, 3),
            com=np.zeros(3),
            inertiaTensorAtCOM=True,
        )
        node = mbs.AddNode(NodeRigidBodyRxyz(referenceCoordinates=[*cg, 0.0, 0.0, 0.0]))
        objects[name] = mbs.AddObject(
            ObjectRigidBody(
                mass=inertia.mass,
                inertia=inertia.GetInertia6D(),
                centerOfMass=inertia.com,
                nodeNumber=node,
            )
        )
        cgs[name] = cg
        held += [(node, i) for i, dof in enumerate(DOF_NAMES) if dof not in free_dofs]

    for element in elements:
        ends = tuple(element["connects"])
        position = np.asarray(element["position"], dtype=float).reshape(3)
        stiffness = np.asarray(element["stiffness"], dtype=float).reshape(3)
        rotation = np.asarray(element["rotation"], dtype=float).reshape(3, 3)
        k = [*stiffness]
        if np.array_equal(rotation, np.eye(3)):
            markers = [
                mbs.AddMarker(
                    MarkerBodyPosition(bodyNumber=objects[n], localPosition=list(position - cgs[n]))
                )
                for n in ends
            ]
            mbs.AddObject(ObjectConnectorCartesianSpringDamper(markerNumbers=markers, stiffness=k))
        else:
            # Marker frame columns = local axes, so the connector measures T @ (p1 - p0).
            markers = [
                mbs.AddMarker(
                    MarkerBodyRigid(
                        bodyNumber=objects[n],
                        localHT=exu.HT(rotation=rotation.T, translation=position - cgs[n]),
                    )
                )
                for n in ends
            ]
            k6 = np.zeros((6, 6))
            k6[:3, :3] = np.diag(stiffness)
            mbs.AddObject(ObjectConnectorRigidBodySpringDamper(markerNumbers=markers, stiffness=k6))

    mbs.Assemble()  # ODE2 indices of the nodes exist only after Assemble
    constrained = [mbs.GetNodeODE2Index(node) + i for node, i in held]
    if len(constrained) == mbs.systemData.ODE2Size():
        return np.zeros(0)
    eigenvalues, _ = mbs.ComputeODE2Eigenvalues(
        constrainedCoordinates=constrained, useAbsoluteValues=True
    )
    return np.sort(np.sqrt(np.abs(np.asarray(eigenvalues, dtype=float))) / (2.0 * np.pi))
