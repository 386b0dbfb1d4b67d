"""M, K and D of any rigid bodies joined by elastic elements, as CasADi expressions.

This module is the one source of truth for the physics. Every numeric parameter of a problem
(masses, CGs, inertias, mount positions, stiffnesses, axes, loss factors and static-to-dynamic
stiffness factors) is an entry of one parameter vector `p`; `System.function` maps `p` to the
mass, stiffness and structural-damping matrices of a variant's free DOFs, the static stiffness
matrix K_s, and each element's local deflection map and static stiffness. The numeric
analysis evaluates it at the nominal `p`; the NLP calls it on symbols.

Each body has six coordinates at its CG: translations x, y, z and small rotations rx, ry, rz
about the vehicle axes. A point r of body B moves by `P(r - cg_B) q_B` with
`P(u) = [I3 | -[u]x]` (Eq. 9). An element at r joining A to B deflects by
`delta = P(r - cg_A) q_A - P(r - cg_B) q_B`; its stiffness in vehicle axes is
`T' diag(ku, kv, kw) T`, so it adds `A' T' diag(k) T A` to K with `A = [P_A, -P_B]`. Ground and
held bodies do not move, so their columns are left out. D is the structural (hysteretic)
damping matrix, the same sum weighted by each element's loss factor: the complex stiffness is
`K + i D`.

Every element is a sum of springs `A_s' (K'_s + i K''_s) A_s` (see `element_springs`):
- a mount: the translational spring above, k (1 + i eta) per local axis (or its table or fluid
  at f, `dynamic.py`), in series with a lossless attachment ka where it has one
  (`k* ka / (k* + ka)`), and a rotational spring on the relative rotation `theta_A - theta_B`
  with `T' diag(k_tu, k_tv, k_tw) T (1 + i eta)`;
- a torque rod from r1 (on A) to r2 (on B): `delta = P(r1 - cg_A) q_A - P(r2 - cg_B) q_B`
  with the axial stiffness `k d d' / (d' d) (1 + i eta)`, `d = r2 - r1`, `k = k1 k2 / (k1 + k2)`.

K_s is the same sum with each element's static stiffness, `f * k` per local axis with f the
mount's `static_stiffness / stiffness` (or 1 / the problem's dynamic-to-static ratio); the same
f scales the rotational stiffness about each axis, a rod's bushings take 1 / the ratio, and an
attachment (a bracket) is as stiff statically as dynamically. The modal analysis uses K, the
static analysis K_s.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from operator import attrgetter

import casadi as ca
import numpy as np

from .cache import StructureCache
from .dynamic import (
    ElementDynamics,
    dynamics_of,
    hydraulic_parameters,
    local_complex_stiffness,
    table_parameters,
)
from .numeric import Buffered, dense
from .problem import (
    AXES,
    DIRECTIONS,
    GROUND,
    INERTIA_KEYS,
    LOCAL_AXES,
    Mount,
    Problem,
    Rod,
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
        values += [
            (f"{prefix}.static_factor.{a}", f)
            for a, f in zip(LOCAL_AXES, static_factors(problem, mount), strict=True)
        ]
        values += _element_values(mount)
    for rod in problem.rods:
        values += _element_values(rod)
        values.append((f"mounts.{rod.name}.static_factor", 1.0 / problem.stiffness_ratio))
    return values


ROD_ENDS = ("end1", "end2")


def _element_values(element: Mount | Rod) -> list[tuple[str, float]]:
    """The parameters of the rotational stiffness, attachments and torque rods."""
    prefix = f"mounts.{element.name}"
    if isinstance(element, Rod):
        values = [
            (f"{prefix}.{end}.{a}", c)
            for end, point in zip(ROD_ENDS, element.ends, strict=True)
            for a, c in zip(AXES, point, strict=True)
        ]
        values += [
            (f"{prefix}.rod_stiffness.{end}", k)
            for end, k in zip(ROD_ENDS, element.stiffness, strict=True)
        ]
        return [*values, (f"{prefix}.loss_factor", element.loss_factor)]
    values = [
        (f"{prefix}.rotational_stiffness.{a}", k)
        for a, k in zip(LOCAL_AXES, element.rotational_stiffness, strict=True)
    ]
    if element.attachment_stiffness is not None:
        values += [
            (f"{prefix}.attachment_stiffness.{a}", k)
            for a, k in zip(LOCAL_AXES, element.attachment_stiffness, strict=True)
        ]
    return values


def static_factors(problem: Problem, mount: Mount) -> tuple[float, ...]:
    """Static over dynamic stiffness along u, v, w: from the mount's `static_stiffness`, else
    1 / the problem's dynamic-to-static ratio. The static stiffness is `factor * stiffness`,
    so a design that changes a mount's stiffness keeps its static-to-dynamic ratio."""
    if mount.static_stiffness is None:
        return (1.0 / problem.stiffness_ratio,) * 3
    return tuple(
        s / k if k > 0 else 1.0 / problem.stiffness_ratio
        for s, k in zip(mount.static_stiffness, mount.stiffness, strict=True)
    )


def problem_parameters(problem: Problem) -> ParameterVector:
    named = _named_values(problem) + _dynamic_values(problem)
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


@dataclass(frozen=True)
class Spring:
    """One spring of an element: the displacement of its point as part of the element's first
    and of its second body (3 x size each, from all body coordinates; zero for ground), and
    its complex stiffness `real + i imag` in vehicle axes (3 x 3). It adds
    `(first - second)' (real + i imag) (first - second)` to K + i D."""

    first: ca.SX
    second: ca.SX
    real: ca.SX
    imag: ca.SX

    @property
    def deflection(self) -> ca.SX:
        return self.first - self.second


def _point_maps(lookup: _Lookup, element: Mount | Rod, points, column, size: int) -> list:
    """`P(r - cg)` of the element's point on its first body and on its second (r may differ)."""
    ends = []
    for body, point in zip(element.connects, points, strict=True):
        end = ca.SX(3, size)  # structural zeros: the body's columns only
        if body != GROUND:
            cg = ca.vertcat(*lookup.vector(f"bodies.{body}.cg", AXES))
            start = column[body]
            end[:, start : start + 6] = point_map(point - cg)
        ends.append(end)
    return ends


def _rotation_maps(element: Mount, column, size: int) -> list:
    """The rotations of the element's two bodies (3 x size each; zero for ground)."""
    ends = []
    for body in element.connects:
        end = ca.SX(3, size)  # structural zeros: the body's columns only
        if body != GROUND:
            start = column[body] + 3
            end[:, start : start + 3] = ca.SX.eye(3)
        ends.append(end)
    return ends


def _rotation(lookup: _Lookup, prefix: str) -> ca.SX:
    return ca.vertcat(
        *[ca.horzcat(*lookup.vector(f"{prefix}.rotation.{local}", AXES)) for local in LOCAL_AXES]
    )


def _in_series(real, imag, attachment) -> tuple:
    """`k* ka / (k* + ka)` of a complex k* = real + i imag and a lossless attachment ka:
    `1/k = 1/k* + 1/ka`, split into its real and imaginary parts."""
    total = real + attachment
    denominator = total**2 + imag**2
    return (
        attachment * (real * total + imag**2) / denominator,
        attachment**2 * imag / denominator,
    )


LocalStiffness = tuple[list, list]  # k' and k'' along u, v, w


def constant_local(lookup: _Lookup, element: Mount) -> LocalStiffness:
    """k' = k and k'' = eta k along u, v, w: a mount's stiffness without frequency dependence."""
    prefix = f"mounts.{element.name}"
    stiffness = lookup.vector(f"{prefix}.stiffness", LOCAL_AXES)
    loss = lookup[f"{prefix}.loss_factor"]
    return list(stiffness), [loss * k for k in stiffness]


def element_springs(
    lookup: _Lookup,
    element: Mount | Rod,
    column: dict[str, int],
    size: int,
    local: LocalStiffness | None = None,
    static: bool = False,
) -> tuple[Spring, ...]:
    """The springs of one element; the first is its translational spring, whose force is the
    force through the element. `local` is a mount's translational k' and k'' along u, v, w
    (default: constant, `constant_local`); the rotational stiffness and a rod's bushings are
    constant, damped by the element's loss factor. `static` gives the static springs instead
    (real only): each stiffness times its static factor, an attachment unchanged."""
    prefix = f"mounts.{element.name}"
    loss = 0.0 if static else lookup[f"{prefix}.loss_factor"]
    if isinstance(element, Rod):
        ends = [ca.vertcat(*lookup.vector(f"{prefix}.{end}", AXES)) for end in ROD_ENDS]
        scale = lookup[f"{prefix}.static_factor"] if static else 1.0
        axial = scale * _rod_stiffness(lookup, prefix) * _axis_projector(ends)
        first, second = _point_maps(lookup, element, ends, column, size)
        return (Spring(first, second, axial, loss * axial),)
    position = ca.vertcat(*lookup.vector(f"{prefix}.position", AXES))
    rotation = _rotation(lookup, prefix)
    factors = _static_factors(lookup, element, static)
    real, imag = _mount_local(lookup, element, local, static)
    first, second = _point_maps(lookup, element, (position, position), column, size)
    torsion_local = lookup.vector(f"{prefix}.rotational_stiffness", LOCAL_AXES)
    torsion_local = [f * k for f, k in zip(factors, torsion_local, strict=True)]
    torsion = rotation.T @ ca.diag(ca.vertcat(*torsion_local)) @ rotation
    turned_first, turned_second = _rotation_maps(element, column, size)
    return (
        Spring(
            first,
            second,
            rotation.T @ ca.diag(ca.vertcat(*real)) @ rotation,
            rotation.T @ ca.diag(ca.vertcat(*imag)) @ rotation,
        ),
        Spring(turned_first, turned_second, torsion, loss * torsion),
    )


def _static_factors(lookup: _Lookup, element: Mount, static: bool) -> list:
    if not static:
        return [1.0] * 3
    return lookup.vector(f"mounts.{element.name}.static_factor", LOCAL_AXES)


def _mount_local(
    lookup: _Lookup, element: Mount, local: LocalStiffness | None, static: bool
) -> LocalStiffness:
    """k' and k'' along u, v, w of a mount's translational spring, with its attachment: the
    static ones (`f k`, real), or `local` (default: constant)."""
    prefix = f"mounts.{element.name}"
    if static:
        stiffness = lookup.vector(f"{prefix}.stiffness", LOCAL_AXES)
        factors = _static_factors(lookup, element, static)
        real, imag = [f * k for f, k in zip(factors, stiffness, strict=True)], [0.0] * 3
    else:
        real, imag = local if local is not None else constant_local(lookup, element)
    if element.attachment_stiffness is None:
        return real, imag
    attachment = lookup.vector(f"{prefix}.attachment_stiffness", LOCAL_AXES)
    parts = [_in_series(*values) for values in zip(real, imag, attachment, strict=True)]
    return [part[0] for part in parts], [part[1] for part in parts]


def _rod_stiffness(lookup: _Lookup, prefix: str):
    k1, k2 = lookup.vector(f"{prefix}.rod_stiffness", ROD_ENDS)
    return k1 * k2 / (k1 + k2)


def _axis_projector(ends: list) -> ca.SX:
    """d d' / (d' d) of the rod from end 1 to end 2."""
    span = ends[1] - ends[0]
    return (span @ span.T) / ca.dot(span, span)


def static_local_parts(
    lookup: _Lookup, element: Mount | Rod, spring: Spring, size: int
) -> tuple[ca.SX, ca.SX]:
    """An element's local deflection map (3 x size: along its u, v, w) and its static stiffness
    along them, whose product is the static force through it: for a mount `T A` and
    `f k` (in series with its attachment); for a rod, its axial deflection d'δ / |d| (positive
    where it shortens) as the w row (u and v rows zero) and its static axial stiffness.
    `spring` is the element's first static one."""
    prefix = f"mounts.{element.name}"
    if isinstance(element, Rod):
        ends = [ca.vertcat(*lookup.vector(f"{prefix}.{end}", AXES)) for end in ROD_ENDS]
        span = ends[1] - ends[0]
        stretch = (span / ca.sqrt(ca.dot(span, span))).T @ spring.deflection
        local_map = ca.vertcat(ca.SX.zeros(2, size), stretch)
        axial = lookup[f"{prefix}.static_factor"] * _rod_stiffness(lookup, prefix)
        return local_map, ca.vertcat(0, 0, axial)
    real, _ = _mount_local(lookup, element, None, static=True)
    return _rotation(lookup, prefix) @ spring.deflection, ca.vertcat(*real)


@dataclass(frozen=True)
class Matrices:
    """Numeric M, K, D (SI) of a variant's free DOFs, and the static stiffness K_s."""

    mass: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray
    static_stiffness: np.ndarray | None = None


@dataclass(frozen=True)
class System:
    """A variant of a problem: its free DOFs and `function(p) -> (M, K, D, K_s, local maps,
    static local stiffnesses)` over them."""

    problem: Problem
    variant: Variant
    topology: Topology
    parameters: ParameterVector
    function: ca.Function
    _reduced: dict = field(default_factory=dict, repr=False, compare=False)

    def reduced(
        self, varying: tuple[int, ...], values: np.ndarray, outputs: tuple[str, ...] = ("M", "K")
    ) -> ca.Function:
        """The `outputs` of `function` (default M and K) as a function of the `varying`
        parameters alone, the others fixed at `values`: CasADi folds the fixed ones into
        constants. Cached."""
        fixed = np.array(values, float)
        fixed[list(varying)] = 0.0  # symbols there: their values do not matter
        key = (varying, fixed.tobytes(), outputs)
        if key not in self._reduced:
            symbols = ca.SX.sym("q", len(varying))
            full = ca.SX(ca.DM(fixed))
            for k, index in enumerate(varying):
                full[index] = symbols[k]
            evaluated = self.function(p=full)
            chosen = [evaluated[name] for name in outputs]
            self._reduced[key] = ca.Function("reduced", [symbols], chosen)
        return self._reduced[key]

    @property
    def dofs(self) -> tuple[tuple[str, str], ...]:
        return self.topology.dofs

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
        with evaluation.lock:  # the matrices are symmetric: column-major reads the same
            outputs = evaluation(values)
            mass, stiffness, damping, static = (o.reshape(n, n).copy() for o in outputs[:4])
        return Matrices(mass, stiffness, damping, static)

    def local_deflections(self, p: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Each element's local deflection map `T A` over the free DOFs (E, 3, n) and its
        static stiffness along u, v, w (E, 3)."""
        values = self.parameters.nominal if p is None else p
        maps, static = self.function(values)[4:]
        count = len(self.problem.elements)
        return np.array(maps).reshape(count, 3, self.size), np.array(static).reshape(count, 3)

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

    # --- frequency-dependent stiffness -------------------------------------------------------

    @property
    def frequency_dependent(self) -> bool:
        """Whether any element's stiffness depends on frequency (a table or a hydraulic
        fluid); without one, `dynamic_function` gives K and D at every frequency."""
        return self.topology.frequency_dependent

    @property
    def dynamic_function(self) -> ca.Function:
        """`(p, f) -> (K', K'')`: the complex stiffness `K'(f) + i K''(f)` of the free DOFs at f
        Hz. For constant elements K' = K and K'' = D at every f."""
        return dynamic_functions(self.problem, self.topology)[0]

    @property
    def element_function(self) -> ca.Function:
        """`(p, f) -> (first_1, second_1, real_1, imag_1, first_2, ...)`: per element, its
        point's displacement as part of its first and of its second body (3 x n, from the free
        DOFs) and its complex stiffness in vehicle axes (3 x 3 each). The force it passes to its
        second body is `(real + i imag) (first - second) q`."""
        return dynamic_functions(self.problem, self.topology)[1]

    @cached_property
    def dynamic_stiffness_jacobian(self) -> ca.Function:
        """(p, f) -> (dK'/dp, dK'/df): the exact (CasADi) derivatives of vec(K'(f)) by every
        parameter (n^2 x P) and by the frequency in Hz (n^2 x 1)."""
        p, frequency = ca.SX.sym("p", len(self.parameters)), ca.SX.sym("f")
        storage = ca.vec(self.dynamic_function(p, frequency)[0])
        derivatives = [ca.jacobian(storage, p), ca.jacobian(storage, frequency)]
        return ca.Function("dK_dp_df", [p, frequency], derivatives)

    def dynamic_stiffness_derivatives(
        self, indices: list[int], frequency_hz: float, p: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """dK'/dp_i at `frequency_hz` for the chosen parameters, a (len(indices), n, n) stack,
        and dK'/df there (n x n, per Hz)."""
        by_parameter, by_frequency = self.dynamic_stiffness_jacobian(self._values(p), frequency_hz)
        n = self.size
        stack = np.array(by_parameter.full())[:, indices].T.reshape(len(indices), n, n)
        return stack.transpose(0, 2, 1), np.array(by_frequency.full()).reshape(n, n).T

    def stiffness_at(
        self, frequencies_hz, p: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """K'(f) and K''(f) at each frequency, as two (F, n, n) stacks."""
        frequencies = np.atleast_1d(np.asarray(frequencies_hz, float))
        real, imag = _mapped(self.dynamic_function, self._values(p), frequencies)
        return real, imag

    def elements_at(self, frequencies_hz, p: np.ndarray | None = None) -> list[ElementMatrices]:
        """Every element's end maps and complex stiffness at each frequency."""
        frequencies = np.atleast_1d(np.asarray(frequencies_hz, float))
        stacks = _mapped(self.element_function, self._values(p), frequencies)
        return [
            ElementMatrices(
                element.name,
                stacks[4 * i][0],
                stacks[4 * i + 1][0],
                stacks[4 * i + 2],
                stacks[4 * i + 3],
            )
            for i, element in enumerate(self.problem.elements)
        ]

    def _values(self, p: np.ndarray | None) -> np.ndarray:
        return self.parameters.nominal if p is None else np.asarray(p, float)


@dataclass(frozen=True)
class ElementMatrices:
    """One element at F frequencies: its ends' maps from the free DOFs and its complex
    stiffness in vehicle axes."""

    name: str
    first: np.ndarray  # (3, n): the displacement of its point as part of its first body
    second: np.ndarray  # (3, n): ... and of its second body (zero for ground or a held body)
    real: np.ndarray  # (F, 3, 3)
    imag: np.ndarray  # (F, 3, 3)

    @property
    def deflection(self) -> np.ndarray:
        return self.first - self.second

    @property
    def complex_stiffness(self) -> np.ndarray:
        return self.real + 1j * self.imag


def _mapped(function: ca.Function, p: np.ndarray, frequencies: np.ndarray) -> list[np.ndarray]:
    """Each output of `function(p, f)` at every frequency, as an (F, rows, columns) stack."""
    count = len(frequencies)
    outputs = function.map(count)(ca.repmat(ca.DM(p), 1, count), ca.DM(frequencies).T)
    if not isinstance(outputs, tuple | list):
        outputs = [outputs]
    stacks = []
    for index, output in enumerate(outputs):
        rows, columns = function.size1_out(index), function.size2_out(index)
        dense = np.array(output.full()).reshape(rows, count, columns)
        stacks.append(dense.transpose(1, 0, 2))
    return stacks


@dataclass(frozen=True)
class Topology:
    """What fixes the symbolic M, K, D: bodies, elements and free DOFs; no numbers."""

    bodies: tuple[str, ...]
    elements: tuple[tuple[str, tuple[str, str], str], ...]  # (name, the bodies it joins, kind)
    dofs: tuple[tuple[str, str], ...]
    dynamics: tuple[ElementDynamics, ...] = ()  # per element: its frequency dependence

    @property
    def frequency_dependent(self) -> bool:
        return any(d.frequency_dependent for d in self.dynamics)


def element_kind(element: Mount | Rod) -> str:
    """What fixes an element's expressions: "mount", "attached mount" or "rod"."""
    if isinstance(element, Rod):
        return "rod"
    return "mount" if element.attachment_stiffness is None else "attached mount"


def topology(problem: Problem, variant: Variant) -> Topology:
    return Topology(
        bodies=problem.body_names,
        elements=tuple((e.name, e.connects, element_kind(e)) for e in problem.elements),
        dofs=variant.free_dofs(problem.body_names),
        dynamics=tuple(dynamics_of(element) for element in problem.elements),
    )


SYSTEM_FUNCTIONS: StructureCache[ca.Function] = StructureCache(size=64)


def system_function(problem: Problem, shape: Topology) -> ca.Function:
    """`p -> (M, K, D)` of a topology, built once per process: every number is in `p`, so any
    problem of the same topology shares it."""
    return SYSTEM_FUNCTIONS.get(shape, lambda: _build_function(problem, shape))


NUMERIC_SYSTEMS: StructureCache[Buffered] = StructureCache(size=64)


def numeric_system(shape: Topology, function: ca.Function) -> Buffered:
    """The system function of a topology, dense, evaluated through buffers (a matrices()
    call then costs microseconds, not the tens a DM conversion takes)."""
    return NUMERIC_SYSTEMS.get(shape, lambda: Buffered(dense(function)))


# --- the system function: element functions mapped over the elements ----------------------
#
# An element's expressions depend on its kind and on which of its ends is ground, not on its
# numbers or its bodies: one small SX function per kind, over the 12 coordinates of the two
# bodies an element joins, holds the physics (`element_springs`, `static_local_parts`). A
# topology's function maps it over the elements of that kind and adds the blocks into the
# free DOFs by constant 0/1 matrices: building it costs a few MX operations whatever the size.
# Called on SX (the full-space NLP) it inlines, numbers folded in as before.

ElementKey = tuple[str, bool, bool]  # the element's kind, whether each end is ground
ENDS = ("a", "b")  # the bodies' roles in an element function


def element_key(element: Mount | Rod) -> ElementKey:
    first, second = element.connects
    return element_kind(element), first == GROUND, second == GROUND


class _Recording(_Lookup):
    """A `_Lookup` that hands out a fresh symbol for each parameter the expressions read and
    records its role: ("element", suffix) for the element's own, ("cg", end, axis) for a CG of
    a body it joins. `symbols` and `roles` are in the order of first reading."""

    def __init__(self, element: Mount | Rod) -> None:
        self._prefix = f"mounts.{element.name}."
        self._ends = {
            f"bodies.{body}.cg.": end
            for body, end in zip(element.connects, ENDS, strict=True)
            if body != GROUND
        }
        self.roles: list[tuple[str, ...]] = []
        self._seen: dict[str, ca.SX] = {}

    @property
    def symbols(self) -> list[ca.SX]:
        return list(self._seen.values())

    def _role(self, name: str) -> tuple[str, ...]:
        if name.startswith(self._prefix):
            return ("element", name[len(self._prefix) :])
        for prefix, end in self._ends.items():
            if name.startswith(prefix):
                return ("cg", end, name[len(prefix) :])
        raise KeyError(name)

    def __getitem__(self, name: str) -> ca.SX:
        if name not in self._seen:
            role = self._role(name)
            self._seen[name] = ca.SX.sym("_".join(role))
            self.roles.append(role)
        return self._seen[name]


@dataclass(frozen=True)
class ElementFunction:
    """`element(parameters) -> (K, D, K_s, local map, static local)` of one kind over the 12
    coordinates of its two bodies (the first's six, then the second's; a ground end's are
    zero), and the role of each input parameter."""

    function: ca.Function
    roles: tuple[tuple[str, ...], ...]

    def indices(self, element: Mount | Rod, parameters: ParameterVector) -> list[int]:
        """Where this element's inputs sit in p."""
        bodies = dict(zip(ENDS, element.connects, strict=True))
        prefix = f"mounts.{element.name}."
        return [
            parameters.index(prefix + role[1])
            if role[0] == "element"
            else parameters.index(f"bodies.{bodies[role[1]]}.cg.{role[2]}")
            for role in self.roles
        ]


ELEMENT_FUNCTIONS: StructureCache[ElementFunction] = StructureCache(size=16)


def element_function(element: Mount | Rod) -> ElementFunction:
    """The element function of `element`'s kind, built once per process from its springs."""
    return ELEMENT_FUNCTIONS.get(element_key(element), lambda: _build_element(element))


REAL, IMAGINARY = attrgetter("real"), attrgetter("imag")  # a spring's K' and K''


def _summed(springs: Sequence[Spring], size: int, part: Callable[[Spring], ca.SX]) -> ca.SX:
    """`sum_s A_s' K_s A_s` over the springs, K_s their real or imaginary `part`."""
    total = ca.SX(size, size)
    for spring in springs:
        deflection = spring.deflection
        total += deflection.T @ part(spring) @ deflection
    return total


def _build_element(element: Mount | Rod) -> ElementFunction:
    lookup = _Recording(element)
    column = {body: 6 * k for k, body in enumerate(element.connects) if body != GROUND}
    size = 12
    springs = element_springs(lookup, element, column, size)
    static_springs = element_springs(lookup, element, column, size, static=True)
    stiffness, damping = _summed(springs, size, REAL), _summed(springs, size, IMAGINARY)
    static = _summed(static_springs, size, REAL)
    local_map, static_local = static_local_parts(lookup, element, static_springs[0], size)
    outputs = [stiffness, damping, static, local_map, static_local]
    function = ca.Function(
        "element", [ca.vertcat(*lookup.symbols)], [ca.densify(o) for o in outputs]
    )
    return ElementFunction(function, tuple(lookup.roles))


BODY_FUNCTIONS: StructureCache[ca.Function] = StructureCache(size=1)
BODY_KEYS = ("mass", *(f"inertia.{k}" for k in INERTIA_KEYS))


def body_function() -> ca.Function:
    """`body(mass, inertia) -> M`: a body's 6 x 6 mass matrix at its CG."""

    def build() -> ca.Function:
        values = ca.SX.sym("body", len(BODY_KEYS))
        matrix = body_mass_matrix(values[0], ca.vertsplit(values[1:]))
        return ca.Function("body", [values], [ca.densify(matrix)])

    return BODY_FUNCTIONS.get("body", build)


def _scatter(coordinates: np.ndarray, rows: np.ndarray, shape: tuple[int, int]) -> ca.DM:
    """The 0/1 matrix that adds blocks, stacked side by side (block e: rows x width, entry
    (i, j) from row `rows[e, i]`, column `coordinates[e, j]` of the target; -1: dropped),
    into vec of a `shape` matrix, from vec of the stack."""
    count, width = coordinates.shape
    height = rows.shape[1]
    block, i, j = np.meshgrid(np.arange(count), np.arange(height), np.arange(width), indexing="ij")
    target_row, target_column = rows[block, i], coordinates[block, j]
    keep = (target_row >= 0) & (target_column >= 0)
    source = (block * width + j) * height + i
    target = target_column * shape[0] + target_row
    sparsity = ca.Sparsity.triplet(
        shape[0] * shape[1], count * width * height, target[keep].tolist(), source[keep].tolist()
    )
    return ca.DM(sparsity, 1.0)


def _added(blocks: ca.MX, scatter: ca.DM, shape: tuple[int, int]) -> ca.MX:
    return ca.reshape(ca.mtimes(scatter, ca.vec(blocks)), *shape)


def _mapped_over(function: ca.Function, p: ca.MX, indices: np.ndarray) -> list[ca.MX]:
    """`function` on each row of `indices` into `p`, its outputs side by side."""
    count, width = indices.shape
    inputs = ca.reshape(p[indices.ravel().tolist()], width, count)
    outputs = function.map(count)(inputs)
    return list(outputs) if isinstance(outputs, tuple | list) else [outputs]


SYSTEM_OUTPUTS = ("M", "K", "D", "Ks", "local_maps", "static_local")


def _build_function(problem: Problem, shape: Topology) -> ca.Function:
    """M, K, D, K_s, the local maps and static stiffnesses of a topology as one MX function of
    p: the body and element functions mapped over the bodies and elements."""
    parameters = problem_parameters(problem)
    free = {dof: k for k, dof in enumerate(shape.dofs)}
    n, count = len(shape.dofs), len(problem.elements)
    square = (n, n)

    def coordinates(body: str) -> list[int]:
        return [-1] * 6 if body == GROUND else [free.get((body, d), -1) for d in DIRECTIONS]

    p = ca.MX.sym("p", len(parameters))
    body_indices = np.array(
        [[parameters.index(f"bodies.{b.name}.{key}") for key in BODY_KEYS] for b in problem.bodies]
    )
    body_coordinates = np.array([coordinates(b.name) for b in problem.bodies])
    [masses] = _mapped_over(body_function(), p, body_indices)
    mass = _added(masses, _scatter(body_coordinates, body_coordinates, square), square)
    stiffness, damping, static = ca.MX(n, n), ca.MX(n, n), ca.MX(n, n)
    local_maps, static_local = ca.MX(3 * count, n), ca.MX(3 * count, 1)
    groups: dict[ElementKey, list[int]] = {}
    for position, element in enumerate(problem.elements):
        groups.setdefault(element_key(element), []).append(position)
    for members in groups.values():
        chosen = [problem.elements[k] for k in members]
        kind = element_function(chosen[0])
        indices = np.array([kind.indices(e, parameters) for e in chosen], int)
        ends = np.array([[c for b in e.connects for c in coordinates(b)] for e in chosen])
        rows = 3 * np.array(members)[:, None] + np.arange(3)
        blocks = _mapped_over(kind.function, p, indices)
        square_scatter = _scatter(ends, ends, square)
        stiffness += _added(blocks[0], square_scatter, square)
        damping += _added(blocks[1], square_scatter, square)
        static += _added(blocks[2], square_scatter, square)
        local_maps += _added(blocks[3], _scatter(ends, rows, (3 * count, n)), (3 * count, n))
        single = np.zeros((len(members), 1), int)
        static_local += _added(blocks[4], _scatter(single, rows, (3 * count, 1)), (3 * count, 1))
    return ca.Function(
        "system",
        [p],
        [mass, stiffness, damping, static, local_maps, static_local],
        ["p"],
        list(SYSTEM_OUTPUTS),
    )


OUTPUT_FUNCTIONS: StructureCache[dict[str, ca.Function]] = StructureCache(size=64)


class SymbolicOutputs:
    """A topology's system outputs on symbolic parameters, each built on first use: a
    transcription whose criteria read only M builds no K (`outputs["M"]`)."""

    def __init__(self, shape: Topology, function: ca.Function, p) -> None:
        self._parts = OUTPUT_FUNCTIONS.get(shape, lambda: _output_functions(function))
        self._p = p
        self._values: dict[str, ca.SX] = {}

    def __getitem__(self, name: str):
        if name not in self._values:
            self._values[name] = self._parts[name](self._p)
        return self._values[name]


def _output_functions(function: ca.Function) -> dict[str, ca.Function]:
    """One Function per output of `function`, each holding only the operations it needs."""
    inputs = function.mx_in()
    outputs = function.call(inputs, True, False)  # inlined: each keeps what it depends on
    return {
        name: ca.Function(name, inputs, [output])
        for name, output in zip(function.name_out(), outputs, strict=True)
    }


# --- frequency-dependent stiffness ---------------------------------------------------------


def _dynamic_values(problem: Problem) -> list[tuple[str, float]]:
    """The parameters of tables and hydraulic fluids, after every other one."""
    values = []
    for mount in problem.mounts:
        values += table_parameters(mount) + hydraulic_parameters(mount)
    return values


DYNAMIC_FUNCTIONS: StructureCache[tuple[ca.Function, ca.Function]] = StructureCache(size=64)


def dynamic_functions(problem: Problem, shape: Topology) -> tuple[ca.Function, ca.Function]:
    """`(p, f) -> (K', K'')` and `(p, f) -> the elements' ends and complex stiffness` of a
    topology, built once per process."""
    return DYNAMIC_FUNCTIONS.get(shape, lambda: _build_dynamic(problem, shape))


def _build_dynamic(problem: Problem, shape: Topology) -> tuple[ca.Function, ca.Function]:
    parameters = problem_parameters(problem)
    free = _free_indices(problem, shape.dofs)
    p, frequency = ca.SX.sym("p", len(parameters)), ca.SX.sym("f")
    lookup = _Lookup(parameters, p)
    column, size = _columns(problem), 6 * len(problem.bodies)
    real, imag = ca.SX(size, size), ca.SX(size, size)
    elements = []
    for element, dynamics in zip(problem.elements, shape.dynamics, strict=True):
        local = None
        if isinstance(element, Mount):
            local = local_complex_stiffness(lookup.__getitem__, element.name, dynamics, frequency)
        springs = element_springs(lookup, element, column, size, local)
        real += _summed(springs, size, REAL)
        imag += _summed(springs, size, IMAGINARY)
        force = springs[0]
        elements += [force.first[:, free], force.second[:, free], force.real, force.imag]
    stiffness = ca.Function(
        "dynamic", [p, frequency], [real[free, free], imag[free, free]], ["p", "f"], ["K", "D"]
    )
    return stiffness, ca.Function("elements", [p, frequency], elements)


def build_system(problem: Problem, variant: str | Variant | None = None) -> System:
    chosen = variant if isinstance(variant, Variant) else problem.variant(variant)
    shape = topology(problem, chosen)
    function = system_function(problem, shape)
    return System(problem, chosen, shape, problem_parameters(problem), function)


# --- a designed mount's translational spring, for the reduced transcription -----------------

MOUNT_FIELDS = 16  # a mount's first parameters: position (3), stiffness (3), rotation (9), loss


@dataclass(frozen=True)
class MountLayout:
    """Where each mount's first `MOUNT_FIELDS` parameters sit in p and where the coordinates of
    the bodies it joins sit among the free DOFs (-1: held, or ground). Fixed by the topology."""

    parameters: np.ndarray  # (mounts, 16) indices into p
    cgs: np.ndarray  # (mounts, 2, 3) the joined bodies' CG entries of p; len(p) for ground
    coordinates: np.ndarray  # (mounts, 12) free-DOF index of A's and B's coordinates

    @classmethod
    def of(cls, problem: Problem, shape: Topology, parameters: ParameterVector) -> MountLayout:
        free = {dof: k for k, dof in enumerate(shape.dofs)}
        ground = len(parameters)  # an extra zero after p: the ground's CG

        def coordinates(body: str) -> list[int]:
            return [free.get((body, d), -1) for d in DIRECTIONS]

        def cg(body: str) -> list[int]:
            if body == GROUND:
                return [ground] * 3
            return [parameters.index(f"bodies.{body}.cg.{a}") for a in AXES]

        mounts = problem.mounts
        first = [parameters.index(f"mounts.{m.name}.position.x") for m in mounts]
        return cls(
            parameters=(np.array(first, int)[:, None] + np.arange(MOUNT_FIELDS)).reshape(
                len(mounts), MOUNT_FIELDS
            ),
            cgs=np.array([[cg(b) for b in m.connects] for m in mounts], int).reshape(
                len(mounts), 2, 3
            ),
            coordinates=np.array(
                [[c for b in m.connects for c in coordinates(b)] for m in mounts], int
            ).reshape(len(mounts), 12),
        )


def _mount_deflection(mount, cg_a, cg_b) -> ca.SX:
    """W = T A (3 x 12): a mount's deflection along its own axes u, v, w from the 12 CG
    coordinates of the two bodies it joins (A's six, then B's), `A = [P(r - cg_A),
    -P(r - cg_B)]`, T the rotation whose rows are the local axes. Its translational spring
    adds `W' diag(k) W` to K (a mount without an attachment)."""
    position = mount[0:3]
    rotation = ca.reshape(mount[6:15], 3, 3).T
    return rotation @ ca.horzcat(point_map(position - cg_a), -point_map(position - cg_b))


MOUNT_FUNCTIONS: StructureCache[ca.Function] = StructureCache(size=2)


def mount_deflection() -> ca.Function:
    """`deflection(mount, cg_a, cg_b) -> (W, dW)`: the W of `_mount_deflection` (3 x 12) and its
    exact derivative by the position, dW/dr_c side by side (3 x 36). With K = W' diag(k) W,
    these give K's derivatives by position and stiffness in closed form."""

    def build() -> ca.Function:
        mount, cg_a, cg_b = ca.SX.sym("mount", MOUNT_FIELDS), ca.SX.sym("a", 3), ca.SX.sym("b", 3)
        deflection = _mount_deflection(mount, cg_a, cg_b)
        slopes = [ca.jacobian(deflection, mount[c]) for c in range(3)]  # vec(W) by r_c
        return ca.Function(
            "deflection",
            [mount, cg_a, cg_b],
            [
                ca.densify(deflection),
                ca.densify(ca.horzcat(*(ca.reshape(s, 3, 12) for s in slopes))),
            ],
        )

    return MOUNT_FUNCTIONS.get("deflection", build)
