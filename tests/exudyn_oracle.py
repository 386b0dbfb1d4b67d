"""Independent Exudyn oracle for the natural frequencies of a mounting system.

Models rigid bodies on linear three-axis elastic elements, linearized at the reference
configuration, entirely with Exudyn's own items and eigen-solver:

- Each body is an ``ObjectRigidBody`` on a ``NodeRigidBodyRxyz`` placed at its CG with zero
  reference rotation, so at the reference the six node coordinates are the global translations of
  the CG and small rotations about the global X, Y, Z axes. Mass and inertia tensor about the CG
  go in through ``RigidBodyInertia`` (COM at the node).
- Each mount is a spring on the relative translation of the two material points that coincide
  at its position. Axis-aligned mounts (``T`` exactly the identity) without rotational stiffness
  are ``ObjectConnectorCartesianSpringDamper`` between ``MarkerBodyPosition`` markers; the others
  are ``ObjectConnectorRigidBodySpringDamper`` between ``MarkerBodyRigid`` markers whose frames
  carry the local u, v, w axes as columns (``T.T``), with a 6x6 stiffness: the translational
  block ``diag(k)`` and the rotational block ``diag(k_t)`` (Exudyn's own relative rotation of
  the two frames). ``"ground"`` is an ``ObjectGround``.
- A mount with an attachment stiffness is two such springs in series through an intermediate
  rigid node at its position, whose rotations are held: the mount's ``diag(k)`` from the first
  body to the node and the attachment's ``diag(ka)`` from the node to the second body, both in
  the local axes; the rotational stiffness joins the bodies directly. The node is massless: its
  translations are condensed out of Exudyn's linearized stiffness matrix.
- A torque rod is an ``ObjectConnectorSpringDamper`` (a spring along the line between its two
  markers, of its reference length) between ``MarkerBodyPosition`` markers at its two ends,
  with the two bushings' series stiffness.
- No gravity and unloaded springs, so Exudyn's Jacobian at the reference is the linear stiffness.
  Held coordinates are removed with ``constrainedCoordinates`` of ``mbs.ComputeODE2Eigenvalues``.

``exudyn_linearized`` adds damping and loads: beside each damped spring (a mount's translational
and rotational springs, a rod; an attachment is lossless) a dashpot ``c = eta k / omega`` in the
same connector (``damping`` of the spring-dampers), so that at ``omega`` the dynamic stiffness
``K + i omega C`` is the loss factor's ``K (1 + i eta)``; loads are ``LoadForceVector`` and
``LoadTorqueVector`` on markers at their points. It returns ``mbs.ComputeLinearizedSystem``'s M,
K and C without the held coordinates, and Exudyn's ODE2 right-hand side of the loads.
"""

from __future__ import annotations

import contextlib
import io
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import exudyn as exu
import numpy as np
from exudyn.itemInterface import (
    LoadForceVector,
    LoadTorqueVector,
    MarkerBodyPosition,
    MarkerBodyRigid,
    NodeRigidBodyRxyz,
    ObjectConnectorCartesianSpringDamper,
    ObjectConnectorRigidBodySpringDamper,
    ObjectConnectorSpringDamper,
    ObjectGround,
    ObjectRigidBody,
)
from exudyn.rigidBodyUtilities import RigidBodyInertia
from scipy.linalg import eigh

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
    "rotation" (rows = local u, v, w axes in global), optionally "rotational_stiffness" (about
    u, v, w) and "attachment_stiffness" (along u, v, w, in series)}, or a torque rod
    {"connects": (a, b), "ends": (end on a, end on b), "stiffness": (k1, k2)}; ``a``/``b`` are
    body names or "ground".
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
    model = _assemble(bodies, elements, free, omega=None)
    mbs, constrained, intermediate = model.mbs, model.constrained, model.intermediate
    if len(constrained) == mbs.systemData.ODE2Size():
        return np.zeros(0)
    if intermediate.count:
        return _condensed_frequencies(mbs, constrained, intermediate)
    eigenvalues, _ = mbs.ComputeODE2Eigenvalues(
        constrainedCoordinates=constrained, useAbsoluteValues=True
    )
    return np.sort(np.sqrt(np.abs(np.asarray(eigenvalues, dtype=float))) / (2.0 * np.pi))


@dataclass(frozen=True)
class _Model:
    """An assembled Exudyn system: the held ODE2 coordinates, each body's node and the
    intermediate nodes of the attachments."""

    mbs: Any
    constrained: list[int]
    nodes: dict[str, Any]  # body -> its NodeRigidBodyRxyz
    intermediate: _Intermediate


def _assemble(
    bodies: Mapping[str, Mapping[str, Any]],
    elements: Sequence[Mapping[str, Any]],
    free: Mapping[str, Sequence[str]],
    omega: float | None,
    loads: Sequence[Mapping[str, Any]] = (),
) -> _Model:
    """The bodies, elements (with dashpots tuned to `omega` where it is given) and loads as one
    assembled Exudyn system."""
    mbs = exu.SystemContainer().AddSystem()
    objects: dict[str, Any] = {GROUND: mbs.AddObject(ObjectGround())}
    cgs: dict[str, np.ndarray] = {GROUND: np.zeros(3)}
    nodes: dict[str, Any] = {}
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
        cgs[name], nodes[name] = cg, node
        held += [(node, i) for i, dof in enumerate(DOF_NAMES) if dof not in free_dofs]

    intermediate = _Intermediate(mbs, objects, cgs, held)
    for element in elements:
        if "ends" in element:
            _add_rod(mbs, objects, cgs, element, omega)
        else:
            _add_mount(mbs, objects, cgs, element, intermediate, omega)
    for load in loads:
        _add_load(mbs, objects, cgs, load)

    mbs.Assemble()  # ODE2 indices of the nodes exist only after Assemble
    constrained = [mbs.GetNodeODE2Index(node) + i for node, i in held]
    return _Model(mbs, constrained, nodes, intermediate)


def _condensed_frequencies(mbs, constrained: list[int], intermediate: _Intermediate) -> np.ndarray:
    """With attachments: Exudyn's linearized M and K, the held coordinates removed and the
    intermediate nodes' translations condensed out statically (massless nodes), then the
    generalized eigenproblem. A direct eigen-solution with tiny node masses is too
    ill-conditioned to agree to better than 1e-5."""
    mass, stiffness, _ = mbs.ComputeLinearizedSystem()
    keep = np.setdiff1d(np.arange(len(mass)), constrained)
    nodes = [mbs.GetNodeODE2Index(node) + i for node in intermediate.nodes for i in range(3)]
    bodies = np.setdiff1d(keep, nodes)
    k_bb, k_bn = stiffness[np.ix_(bodies, bodies)], stiffness[np.ix_(bodies, nodes)]
    k_nn = stiffness[np.ix_(nodes, nodes)]
    condensed = k_bb - k_bn @ np.linalg.solve(k_nn, k_bn.T)
    condensed = (condensed + condensed.T) / 2
    eigenvalues = eigh(condensed, mass[np.ix_(bodies, bodies)], eigvals_only=True)
    return np.sort(np.sqrt(np.abs(eigenvalues)) / (2.0 * np.pi))


TINY_MASS = 1e-6  # kg: Exudyn needs one; the node is condensed out, so it never enters
TINY_INERTIA = 1e-9  # kg m^2


class _Intermediate:
    """Intermediate rigid nodes of negligible mass, their rotations held."""

    def __init__(self, mbs, objects: dict, cgs: dict, held: list) -> None:
        self.mbs, self.objects, self.cgs, self.held = mbs, objects, cgs, held
        self.count = 0
        self.nodes: list = []

    def add(self, position: np.ndarray) -> str:
        name = f"_attachment_{self.count}"
        self.count += 1
        node = self.mbs.AddNode(NodeRigidBodyRxyz(referenceCoordinates=[*position, 0.0, 0.0, 0.0]))
        self.objects[name] = self.mbs.AddObject(
            ObjectRigidBody(
                mass=TINY_MASS,
                inertia=[TINY_INERTIA] * 3 + [0.0] * 3,
                centerOfMass=[0.0, 0.0, 0.0],
                nodeNumber=node,
            )
        )
        self.cgs[name] = position
        self.held += [(node, i) for i in (3, 4, 5)]
        self.nodes.append(node)
        return name


def _rigid_markers(mbs, objects, cgs, ends, position, rotation) -> list:
    """Markers whose frame columns are the local axes, so a connector measures T @ (p1 - p0)."""
    return [
        mbs.AddMarker(
            MarkerBodyRigid(
                bodyNumber=objects[n],
                localHT=exu.HT(rotation=rotation.T, translation=position - cgs[n]),
            )
        )
        for n in ends
    ]


def _dashpot(stiffness: np.ndarray, loss_factor, omega: float | None) -> np.ndarray:
    """Viscous coefficients `c = eta k / omega`: at omega a dashpot beside each spring gives the
    complex stiffness `k + i omega c = k (1 + i eta)` of the loss factor. None: no dashpot."""
    if omega is None:
        return np.zeros_like(stiffness)
    return loss_factor * stiffness / omega


def _spring6(mbs, markers, translation, torsion, loss_factor=0.0, omega=None) -> None:
    """A RigidBodySpringDamper of stiffness diag(translation, torsion) and dashpots tuned to
    omega on both."""
    k6, c6 = np.zeros((6, 6)), np.zeros((6, 6))
    k6[:3, :3], k6[3:, 3:] = np.diag(translation), np.diag(torsion)
    c6[:3, :3] = np.diag(_dashpot(np.asarray(translation, float), loss_factor, omega))
    c6[3:, 3:] = np.diag(_dashpot(np.asarray(torsion, float), loss_factor, omega))
    mbs.AddObject(
        ObjectConnectorRigidBodySpringDamper(markerNumbers=markers, stiffness=k6, damping=c6)
    )


def _add_mount(mbs, objects, cgs, element, intermediate: _Intermediate, omega=None) -> None:
    """A mount; with `omega`, its translational and rotational springs get dashpots of its
    `loss_factor` (one, or one per local axis; an attachment is lossless: its spring has
    none)."""
    ends = tuple(element["connects"])
    position = np.asarray(element["position"], dtype=float).reshape(3)
    stiffness = np.asarray(element["stiffness"], dtype=float).reshape(3)
    rotation = np.asarray(element["rotation"], dtype=float).reshape(3, 3)
    torsion = np.asarray(element.get("rotational_stiffness", np.zeros(3)), float).reshape(3)
    attachment = element.get("attachment_stiffness")
    eta = np.asarray(element.get("loss_factor", 0.0), float)  # one, or one per local axis
    if attachment is not None:
        node = intermediate.add(position)
        markers = _rigid_markers(mbs, objects, cgs, (ends[0], node), position, rotation)
        _spring6(mbs, markers, stiffness, np.zeros(3), eta, omega)
        markers = _rigid_markers(mbs, objects, cgs, (node, ends[1]), position, rotation)
        _spring6(mbs, markers, np.asarray(attachment, float), np.zeros(3))
        if np.any(torsion):
            markers = _rigid_markers(mbs, objects, cgs, ends, position, rotation)
            _spring6(mbs, markers, np.zeros(3), torsion, eta, omega)
    elif np.array_equal(rotation, np.eye(3)) and not np.any(torsion):
        markers = [
            mbs.AddMarker(
                MarkerBodyPosition(bodyNumber=objects[n], localPosition=list(position - cgs[n]))
            )
            for n in ends
        ]
        mbs.AddObject(
            ObjectConnectorCartesianSpringDamper(
                markerNumbers=markers,
                stiffness=[*stiffness],
                damping=[*_dashpot(stiffness, eta, omega)],
            )
        )
    else:
        markers = _rigid_markers(mbs, objects, cgs, ends, position, rotation)
        _spring6(mbs, markers, stiffness, torsion, eta, omega)


def _add_rod(mbs, objects, cgs, element, omega=None) -> None:
    """A torque rod: one spring of the bushings' series stiffness along the line between its
    ends. Both bushings share the rod's loss factor, and `k1 (1 + i eta)` in series with
    `k2 (1 + i eta)` is `k (1 + i eta)`: one dashpot of `eta k / omega` is their series too."""
    first, second = (np.asarray(end, dtype=float).reshape(3) for end in element["ends"])
    markers = [
        mbs.AddMarker(MarkerBodyPosition(bodyNumber=objects[n], localPosition=list(p - cgs[n])))
        for n, p in zip(element["connects"], (first, second), strict=True)
    ]
    k1, k2 = element["stiffness"]
    series = k1 * k2 / (k1 + k2)
    eta = float(element.get("loss_factor", 0.0))
    mbs.AddObject(
        ObjectConnectorSpringDamper(
            markerNumbers=markers,
            referenceLength=float(np.linalg.norm(second - first)),
            stiffness=series,
            damping=float(_dashpot(np.array(series), eta, omega)),
        )
    )


def _add_load(mbs, objects, cgs, load) -> None:
    """A force at a point of a body (`at`, global; default its CG) and a moment on it."""
    body = load["body"]
    offset = np.asarray(load.get("at", cgs[body]), float) - cgs[body]
    force = mbs.AddMarker(MarkerBodyPosition(bodyNumber=objects[body], localPosition=list(offset)))
    mbs.AddLoad(LoadForceVector(markerNumber=force, loadVector=list(map(float, load["force"]))))
    turning = mbs.AddMarker(MarkerBodyRigid(bodyNumber=objects[body], localPosition=list(offset)))
    moment = list(map(float, load.get("moment", (0.0, 0.0, 0.0))))
    mbs.AddLoad(LoadTorqueVector(markerNumber=turning, loadVector=moment))


# --- the damped linearized system ----------------------------------------------------------


@dataclass(frozen=True)
class Linearized:
    """Exudyn's linearized system at the reference, held coordinates removed.

    `labels` names the free body coordinates (body, DOF), in the order of the bodies given and
    of x, y, z, rx, ry, rz; `mass` is theirs. `stiffness` and `damping` (viscous, N s/m) cover
    them and then the translations of the attachments' intermediate nodes (massless: condensed
    out by `complex_stiffness`). `load` is the generalized force of the loads on the free body
    coordinates: Exudyn's ODE2 right-hand side at the reference of the bodies and loads."""

    labels: tuple[tuple[str, str], ...]
    mass: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray
    load: np.ndarray

    def complex_stiffness(self, omega: float) -> np.ndarray:
        """`K + i omega C` of the free body coordinates, the intermediate nodes condensed out
        (they carry no mass, so this is exact at every frequency)."""
        n = len(self.labels)
        full = self.stiffness + 1j * omega * self.damping
        if len(full) == n:
            return full
        return full[:n, :n] - full[:n, n:] @ np.linalg.solve(full[n:, n:], full[n:, :n])


def exudyn_linearized(
    bodies: Mapping[str, Mapping[str, Any]],
    elements: Sequence[Mapping[str, Any]],
    free: Mapping[str, Sequence[str]],
    omega: float,
    loads: Sequence[Mapping[str, Any]] = (),
) -> Linearized:
    """The system of `exudyn_frequencies` with a dashpot `c = eta k / omega` beside each of its
    springs (`"loss_factor"` of each element, default 0; an attachment is lossless), so that at
    `omega` (rad/s) its dynamic stiffness `K + i omega C - omega^2 M` is that of the loss
    factors, `K (1 + i eta)` per spring: M, K and C from `mbs.ComputeLinearizedSystem`.
    `loads`: {"body", "force", optionally "moment" and "at" (global point; default the CG)}."""
    unknown = set(free) - set(bodies)
    if unknown:
        raise ValueError(f"free DOFs given for unknown bodies: {sorted(unknown)}")
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        model = _assemble(bodies, elements, free, omega)
        mass, stiffness, damping = model.mbs.ComputeLinearizedSystem(
            simulationSettings=_velocity_differentiation()
        )
        # The loads on the bodies alone: at the reference a spring's two points differ by the
        # rounding of their offsets from the CGs, so its force there is 1e-16 m times k.
        load = _load_vector(_assemble(bodies, (), free, None, loads).mbs)
    labels, rows = [], []
    for name, node in model.nodes.items():
        for i, dof in enumerate(DOF_NAMES):
            index = model.mbs.GetNodeODE2Index(node) + i
            if index not in model.constrained:
                labels.append((name, dof))
                rows.append(index)
    intermediate = [
        model.mbs.GetNodeODE2Index(node) + i for node in model.intermediate.nodes for i in range(3)
    ]
    kept = rows + intermediate
    return Linearized(
        labels=tuple(labels),
        mass=mass[np.ix_(rows, rows)],
        stiffness=stiffness[np.ix_(kept, kept)],
        damping=damping[np.ix_(kept, kept)],
        load=load[rows],
    )


VELOCITY_EPSILON = 1e-12  # relative step of Exudyn's velocity Jacobian (default 1e-7)


def _velocity_differentiation():
    """Settings for `ComputeLinearizedSystem`: Exudyn differentiates the ODE2 right-hand side
    by the velocities numerically (forward, step `epsilon * max(|q_t|, 0.01)`), and the
    rigid bodies' quadratic velocity terms (omega x I omega) make that O(step): with the
    default 1e-7, C is off by 2e-10 of its largest entry (a body of 1000 kg m^2). At 1e-12 the
    step error is 2e-15 and the rounding no larger (every term is linear in the step at
    zero velocity). The stiffness comes from the connectors' analytic Jacobians."""
    settings = exu.SimulationSettings()
    settings.staticSolver.newton.numericalDifferentiation.relativeEpsilon = VELOCITY_EPSILON
    return settings


def _load_vector(mbs) -> np.ndarray:
    """Exudyn's ODE2 right-hand side at the initial (reference) state, loads at full size."""
    settings = exu.SimulationSettings()
    settings.staticSolver.useLoadFactor = False
    settings.staticSolver.verboseMode = 0
    settings.solution.file.write = False  # else a solution/ folder in the working directory
    settings.solution.sensors.active = False
    solver = exu.MainSolverStatic()
    solver.InitializeSolver(mbs, settings)
    solver.ComputeODE2RHS(mbs)
    residual = np.array(solver.GetSystemResidual(), float)[: solver.GetODE2size()]
    solver.FinalizeSolver(mbs, settings)
    return residual
