"""M, K and D of any rigid bodies joined by elastic elements, as CasADi expressions.

This module is the one source of truth for the physics. Every numeric parameter of a problem
(masses, CGs, inertias, mount positions, stiffnesses, axes and loss factors) is an entry of one
parameter vector `p`; `System.function` maps `p` to the mass, stiffness and structural-damping
matrices of a variant's free DOFs. The numeric analysis evaluates it at the nominal `p`; the NLP
calls it on symbols.

Each body has six coordinates at its CG: translations x, y, z and small rotations rx, ry, rz
about the vehicle axes. A point r of body B moves by `P(r - cg_B) q_B` with
`P(u) = [I3 | -[u]x]` (Eq. 9). An element at r joining A to B deflects by
`delta = P(r - cg_A) q_A - P(r - cg_B) q_B`; its stiffness in vehicle axes is
`T' diag(ku, kv, kw) T`, so it adds `A' T' diag(k) T A` to K with `A = [P_A, -P_B]`. Ground and
held bodies do not move, so their columns are left out. D is the structural (hysteretic)
damping matrix, the same sum weighted by each element's loss factor: the complex stiffness is
`K + i D`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import casadi as ca
import numpy as np

from .cache import StructureCache
from .numeric import Buffered, dense
from .problem import (
    AXES,
    DIRECTIONS,
    GROUND,
    INERTIA_KEYS,
    LOCAL_AXES,
    Problem,
    Variant,
    inertia_tensor,
)


@dataclass(frozen=True)
class ParameterVector:
    """Names and nominal SI values of every numeric parameter of a problem."""

    names: tuple[str, ...]
    nominal: np.ndarray

    def index(self, name: str) -> int:
        return self._positions[name]

    @cached_property
    def _positions(self) -> dict[str, int]:
        return {name: i for i, name in enumerate(self.names)}

    def __len__(self) -> int:
        return len(self.names)


ROUNDING_NOISE = 1e-12  # a direction cosine below this is rounding noise, cos(90 deg) = 6e-17


def _cosine(value: float) -> float:
    """A direction cosine, with rounding noise made an exact 0. Axis-aligned mounts then give
    CasADi exact zeros to fold, which makes K's expressions, and the NLP built on them, about a
    third smaller (solver set-up and solve time alike)."""
    return 0.0 if abs(value) < ROUNDING_NOISE else value


def _named_values(problem: Problem) -> list[tuple[str, float]]:
    values: list[tuple[str, float]] = []
    for body in problem.bodies:
        prefix = f"bodies.{body.name}"
        values.append((f"{prefix}.mass", body.mass))
        values += [(f"{prefix}.cg.{a}", c) for a, c in zip(AXES, body.cg, strict=True)]
        values += [
            (f"{prefix}.inertia.{k}", v) for k, v in zip(INERTIA_KEYS, body.inertia, strict=True)
        ]
    for mount in problem.mounts:
        prefix = f"mounts.{mount.name}"
        values += [(f"{prefix}.position.{a}", c) for a, c in zip(AXES, mount.position, strict=True)]
        values += [
            (f"{prefix}.stiffness.{a}", k) for a, k in zip(LOCAL_AXES, mount.stiffness, strict=True)
        ]
        values += [
            (f"{prefix}.rotation.{local}.{axis}", _cosine(mount.rotation[i][j]))
            for i, local in enumerate(LOCAL_AXES)
            for j, axis in enumerate(AXES)
        ]
        values.append((f"{prefix}.loss_factor", mount.loss_factor))
    return values


def problem_parameters(problem: Problem) -> ParameterVector:
    named = _named_values(problem)
    return ParameterVector(tuple(n for n, _ in named), np.array([v for _, v in named], float))


def point_map(offset) -> ca.SX:
    """P(u) = [I3 | -[u]x]: CG coordinates to the displacement of a point at offset u."""
    return ca.horzcat(ca.SX.eye(3), -ca.skew(offset))


def body_mass_matrix(mass, inertia) -> ca.SX:
    """The 6x6 mass matrix at the CG (Eq. 13)."""
    matrix = ca.SX.zeros(6, 6)
    for i in range(3):
        matrix[i, i] = mass
    tensor = inertia_tensor(*inertia)
    for i in range(3):
        for j in range(3):
            matrix[3 + i, 3 + j] = tensor[i][j]
    return matrix


class _Lookup:
    """`p["mounts.left.stiffness.u"]` on a symbolic or numeric parameter vector."""

    def __init__(self, parameters: ParameterVector, p):
        self._parameters, self._p = parameters, p

    def __getitem__(self, name: str):
        return self._p[self._parameters.index(name)]

    def vector(self, prefix: str, components: tuple[str, ...]) -> list:
        return [self[f"{prefix}.{c}"] for c in components]


def _columns(problem: Problem) -> dict[str, int]:
    return {body.name: 6 * i for i, body in enumerate(problem.bodies)}


def _free_indices(problem: Problem, dofs: tuple[tuple[str, str], ...]) -> list[int]:
    order = _columns(problem)
    return [order[body] + DIRECTIONS.index(direction) for body, direction in dofs]


def element_parts(
    problem: Problem, lookup: _Lookup, name: str, column: dict[str, int], size: int
) -> tuple[ca.SX, ca.SX]:
    """A (deflection from all body coordinates) and T' diag(k) T (vehicle axes) of one element."""
    prefix = f"mounts.{name}"
    mount = problem.mount(name)
    position = ca.vertcat(*lookup.vector(f"{prefix}.position", AXES))
    rotation = ca.vertcat(
        *[ca.horzcat(*lookup.vector(f"{prefix}.rotation.{local}", AXES)) for local in LOCAL_AXES]
    )
    local_stiffness = ca.diag(ca.vertcat(*lookup.vector(f"{prefix}.stiffness", LOCAL_AXES)))
    deflection = ca.SX.zeros(3, size)
    for sign, body in zip((1, -1), mount.connects, strict=True):
        if body == GROUND:
            continue
        cg = ca.vertcat(*lookup.vector(f"bodies.{body}.cg", AXES))
        start = column[body]
        deflection[:, start : start + 6] = sign * point_map(position - cg)
    return deflection, rotation.T @ local_stiffness @ rotation


@dataclass(frozen=True)
class Matrices:
    """Numeric M, K, D (SI) of a variant's free DOFs."""

    mass: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray


@dataclass(frozen=True)
class System:
    """A variant of a problem: its free DOFs and `function(p) -> (M, K, D)` over them."""

    problem: Problem
    variant: Variant
    topology: Topology
    parameters: ParameterVector
    function: ca.Function
    _reduced: dict = field(default_factory=dict, repr=False, compare=False)

    def reduced(self, varying: tuple[int, ...], values: np.ndarray) -> ca.Function:
        """M and K as a function of the `varying` parameters alone, the others fixed at
        `values`: CasADi folds the fixed ones into constants. Cached."""
        key = (varying, np.asarray(values, float).tobytes())
        if key not in self._reduced:
            symbols = ca.SX.sym("q", len(varying))
            full = ca.SX(ca.DM(np.asarray(values, float)))
            for k, index in enumerate(varying):
                full[index] = symbols[k]
            mass, stiffness, _ = self.function(full)
            self._reduced[key] = ca.Function("reduced_mk", [symbols], [mass, stiffness])
        return self._reduced[key]

    @property
    def dofs(self) -> tuple[tuple[str, str], ...]:
        return self.topology.dofs

    @property
    def layout(self) -> Layout:
        """Where each body's and element's parameters and coordinates sit."""
        return layout_of(self.problem, self.topology, self.parameters.names)

    @property
    def dof_labels(self) -> tuple[str, ...]:
        return tuple(f"{body}.{direction}" for body, direction in self.dofs)

    @property
    def size(self) -> int:
        return len(self.dofs)

    def matrices(self, p: np.ndarray | None = None) -> Matrices:
        values = self.parameters.nominal if p is None else p
        evaluation = numeric_system(self.topology, self.function)
        n = self.size
        with evaluation.lock:  # M and K are symmetric: column-major reads the same
            mass, stiffness, damping = (o.reshape(n, n).copy() for o in evaluation(values))
        return Matrices(mass, stiffness, damping)

    def symbolic(self, p) -> tuple:
        """M, K, D as expressions of a symbolic parameter vector."""
        return self.function(p)

    def dof_index(self, body: str, direction: str) -> int:
        return self.dofs.index((body, direction))

    @property
    def free_indices(self) -> list[int]:
        """Positions of the free DOFs among all six coordinates of every body."""
        return _free_indices(self.problem, self.dofs)

    @cached_property
    def stiffness_jacobian(self) -> ca.Function:
        """p -> dK/dp, the exact (CasADi) derivative of vec(K) by every parameter (n^2 x P)."""
        p = ca.SX.sym("p", len(self.parameters))
        stiffness = self.function(p)[1]
        return ca.Function("dK_dp", [p], [ca.jacobian(ca.vec(stiffness), p)])

    def stiffness_derivatives(self, indices: list[int], p: np.ndarray | None = None) -> np.ndarray:
        """dK/dp_i for the chosen parameters, as a (len(indices), n, n) stack."""
        values = self.parameters.nominal if p is None else p
        jacobian = np.array(self.stiffness_jacobian(values).full())[:, indices]
        return jacobian.T.reshape(len(indices), self.size, self.size).transpose(0, 2, 1)

    @cached_property
    def element_function(self) -> ca.Function:
        """p -> (A_i, K_i) per element: its deflection from the free DOFs (3 x n) and its
        stiffness in vehicle axes (3 x 3); the force it carries is `K_i (1 + i eta_i) A_i q`."""
        p = ca.SX.sym("p", len(self.parameters))
        lookup = _Lookup(self.parameters, p)
        size = 6 * len(self.problem.bodies)
        outputs = []
        for mount in self.problem.mounts:
            deflection, stiffness = element_parts(
                self.problem, lookup, mount.name, _columns(self.problem), size
            )
            outputs += [deflection[:, self.free_indices], stiffness]
        return ca.Function("elements", [p], outputs)

    def elements(self, p: np.ndarray | None = None) -> list[tuple[np.ndarray, np.ndarray]]:
        evaluated = self.element_function(self.parameters.nominal if p is None else p)
        return [
            (np.array(evaluated[2 * i]), np.array(evaluated[2 * i + 1]))
            for i in range(len(self.problem.mounts))
        ]


@dataclass(frozen=True)
class Topology:
    """What fixes the symbolic M, K, D: bodies, elements and free DOFs; no numbers."""

    bodies: tuple[str, ...]
    elements: tuple[tuple[str, tuple[str, str]], ...]  # (mount name, the bodies it joins)
    dofs: tuple[tuple[str, str], ...]


def topology(problem: Problem, variant: Variant) -> Topology:
    return Topology(
        bodies=problem.body_names,
        elements=tuple((mount.name, mount.connects) for mount in problem.mounts),
        dofs=variant.free_dofs(problem.body_names),
    )


SYSTEM_FUNCTIONS: StructureCache[ca.Function] = StructureCache(size=64)


LAYOUTS: StructureCache[Layout] = StructureCache(size=64)


def system_function(problem: Problem, shape: Topology, names: tuple[str, ...]) -> ca.Function:
    """`p -> (M, K, D)` of a topology, built once per process: every number is in `p`, so any
    problem of the same topology shares it. `names` are p's entries."""
    return SYSTEM_FUNCTIONS.get(
        shape, lambda: _build_function(problem, layout_of(problem, shape, names))
    )


NUMERIC_SYSTEMS: StructureCache[Buffered] = StructureCache(size=64)


def numeric_system(shape: Topology, function: ca.Function) -> Buffered:
    """The system function of a topology, dense, evaluated through buffers (a matrices()
    call then costs microseconds, not the tens a DM conversion takes)."""
    return NUMERIC_SYSTEMS.get(shape, lambda: Buffered(dense(function)))


def layout_of(problem: Problem, shape: Topology, names: tuple[str, ...]) -> Layout:
    return LAYOUTS.get(shape, lambda: Layout.of(problem, shape, names))


MOUNT_FIELDS = 16  # a mount's parameters: position (3), stiffness (3), rotation (9), loss factor
BODY_FIELDS = 10  # a body's parameters: mass, cg (3), inertia (6)


def _element_deflection(mount, cg_a, cg_b) -> ca.SX:
    """W = T A (3 x 12): an element's deflection along its own axes u, v, w from the 12 CG
    coordinates of the two bodies it joins (A's six, then B's), `A = [P(r - cg_A),
    -P(r - cg_B)]`, T the rotation whose rows are the local axes."""
    position = mount[0:3]
    rotation = ca.reshape(mount[6:15], 3, 3).T
    return rotation @ ca.horzcat(point_map(position - cg_a), -point_map(position - cg_b))


def _element_expressions(mount, cg_a, cg_b) -> tuple[ca.SX, ca.SX]:
    """K = W' diag(k) W and D = eta K of one element over the 12 CG coordinates."""
    deflection = _element_deflection(mount, cg_a, cg_b)
    matrix = deflection.T @ ca.diag(mount[3:6]) @ deflection
    return matrix, mount[15] * matrix


ELEMENT_FUNCTIONS: StructureCache[ca.Function] = StructureCache(size=8)


def _element_symbols() -> tuple[ca.SX, ca.SX, ca.SX]:
    return ca.SX.sym("mount", MOUNT_FIELDS), ca.SX.sym("cg_a", 3), ca.SX.sym("cg_b", 3)


def element_matrices() -> ca.Function:
    """`element(mount, cg_a, cg_b) -> (K, D)`: one elastic element from its 16 parameters (in
    the parameter vector's order) and the CGs of the bodies it joins, over their 12
    coordinates. Every system function sums these; for an element to ground, B's columns drop.
    """

    def build() -> ca.Function:
        mount, cg_a, cg_b = _element_symbols()
        return ca.Function(
            "element", [mount, cg_a, cg_b], [*_element_expressions(mount, cg_a, cg_b)]
        )

    return ELEMENT_FUNCTIONS.get("element", build)


def element_deflection() -> ca.Function:
    """`deflection(mount, cg_a, cg_b) -> (W, dW)`: the W of `_element_deflection` (3 x 12)
    and its exact derivative by the position, dW/dr_c side by side (3 x 36). With
    K = W' diag(k) W, these give K's derivatives by position and stiffness in closed form."""

    def build() -> ca.Function:
        mount, cg_a, cg_b = _element_symbols()
        deflection = _element_deflection(mount, cg_a, cg_b)
        slopes = [ca.jacobian(deflection, mount[c]) for c in range(3)]  # vec(W) by r_c
        return ca.Function(
            "deflection",
            [mount, cg_a, cg_b],
            [
                ca.densify(deflection),
                ca.densify(ca.horzcat(*(ca.reshape(s, 3, 12) for s in slopes))),
            ],
        )

    return ELEMENT_FUNCTIONS.get("deflection", build)


def body_function() -> ca.Function:
    """`body(parameters) -> M`: the 6x6 mass matrix of one body from its 10 parameters."""

    def build() -> ca.Function:
        body = ca.SX.sym("body", BODY_FIELDS)
        return ca.Function("body", [body], [body_mass_matrix(body[0], ca.vertsplit(body[4:10]))])

    return ELEMENT_FUNCTIONS.get("body", build)


@dataclass(frozen=True)
class Layout:
    """Where each body's and element's parameters sit in p, and where their coordinates sit
    among the free DOFs (-1: held, or ground). Fixed by the topology."""

    body_parameters: np.ndarray  # (bodies, 10) indices into p
    body_coordinates: np.ndarray  # (bodies, 6) free-DOF index of each CG coordinate
    mount_parameters: np.ndarray  # (mounts, 16) indices into p
    mount_cgs: np.ndarray  # (mounts, 2, 3) the joined bodies' CG entries of p; len(p) for ground
    mount_coordinates: np.ndarray  # (mounts, 12) free-DOF index of A's and B's coordinates
    size: int  # free DOFs
    parameter_count: int

    @classmethod
    def of(cls, problem: Problem, shape: Topology, names: tuple[str, ...]) -> Layout:
        position = {name: i for i, name in enumerate(names)}
        free = {dof: k for k, dof in enumerate(shape.dofs)}
        ground = len(names)  # an extra zero after p: the ground's CG

        def coordinates(body: str) -> list[int]:
            return [free.get((body, d), -1) for d in DIRECTIONS]

        def cg(body: str) -> list[int]:
            return (
                [ground] * 3
                if body == GROUND
                else [position[f"bodies.{body}.cg.{a}"] for a in AXES]
            )

        bodies = problem.body_names
        mounts = problem.mounts
        return cls(
            body_parameters=np.array(
                [position[f"bodies.{b}.mass"] + np.arange(BODY_FIELDS) for b in bodies], int
            ),
            body_coordinates=np.array([coordinates(b) for b in bodies], int),
            mount_parameters=np.array(
                [position[f"mounts.{m.name}.position.x"] + np.arange(MOUNT_FIELDS) for m in mounts],
                int,
            ).reshape(len(mounts), MOUNT_FIELDS),
            mount_cgs=np.array([[cg(b) for b in m.connects] for m in mounts], int).reshape(
                len(mounts), 2, 3
            ),
            mount_coordinates=np.array(
                [
                    [c for b in m.connects for c in (coordinates(b) if b != GROUND else [-1] * 6)]
                    for m in mounts
                ],
                int,
            ).reshape(len(mounts), 12),
            size=len(shape.dofs),
            parameter_count=len(names),
        )

    def scatter(self, coordinates: np.ndarray) -> ca.DM:
        """The 0/1 matrix that adds blocks (columns of 6 or 12 coordinates, one block after the
        other, each a square block in column-major order) into vec of the free-DOF matrix."""
        count, width = coordinates.shape
        n = self.size
        block, i, j = np.meshgrid(
            np.arange(count), np.arange(width), np.arange(width), indexing="ij"
        )
        rows, columns = coordinates[block, i], coordinates[block, j]
        keep = (rows >= 0) & (columns >= 0)
        source = (block * width + j) * width + i  # vec index within the horizontal stack
        target = columns * n + rows
        sparsity = ca.Sparsity.triplet(
            n * n, count * width * width, target[keep].tolist(), source[keep].tolist()
        )
        return ca.DM(sparsity, 1.0)


def _stacked(padded: ca.MX, indices: np.ndarray) -> ca.MX:
    """The entries of `padded` at `indices` (rows: blocks), as columns, one per block."""
    count, width = indices.shape
    return ca.reshape(padded[indices.ravel().tolist()], width, count)


def _build_function(problem: Problem, layout: Layout) -> ca.Function:
    """M, K and D as one MX function of p: the body and element functions, mapped over the
    bodies and elements, their blocks added into the free DOFs by constant 0/1 matrices.
    Building it takes a few MX operations whatever the size; called on SX it inlines."""
    n = layout.size
    p = ca.MX.sym("p", layout.parameter_count)
    padded = ca.vertcat(p, 0)
    masses = body_function().map(len(problem.bodies))(_stacked(padded, layout.body_parameters))
    mass = ca.reshape(layout.scatter(layout.body_coordinates) @ ca.vec(masses), n, n)
    count = len(problem.mounts)
    stiffness, damping = element_matrices().map(count)(
        _stacked(padded, layout.mount_parameters),
        _stacked(padded, layout.mount_cgs[:, 0]),
        _stacked(padded, layout.mount_cgs[:, 1]),
    )
    scatter = layout.scatter(layout.mount_coordinates)
    return ca.Function(
        "system",
        [p],
        [
            mass,
            ca.reshape(scatter @ ca.vec(stiffness), n, n),
            ca.reshape(scatter @ ca.vec(damping), n, n),
        ],
        ["p"],
        ["M", "K", "D"],
    )


def build_system(problem: Problem, variant: str | Variant | None = None) -> System:
    chosen = variant if isinstance(variant, Variant) else problem.variant(variant)
    shape = topology(problem, chosen)
    parameters = problem_parameters(problem)
    function = system_function(problem, shape, parameters.names)
    return System(problem, chosen, shape, parameters, function)
