"""The problem description in SI units: what the rest of mountopt works on.

`schema` reads a YAML file into these frozen dataclasses; nothing below this layer knows
about the file format or its units (mm, N/mm, deg).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from enum import StrEnum
from typing import TypeVar

import numpy as np

from .errors import InputError, unknown_name

GROUND = "ground"
DIRECTIONS: tuple[str, ...] = ("x", "y", "z", "rx", "ry", "rz")
AXES: tuple[str, ...] = ("x", "y", "z")
LOCAL_AXES: tuple[str, ...] = ("u", "v", "w")
INERTIA_KEYS: tuple[str, ...] = ("xx", "yy", "zz", "xy", "xz", "yz")


@dataclass(frozen=True)
class Body:
    """A rigid body: mass (kg), CG (m, vehicle axes) and inertia about the CG (kg m^2).

    `inertia` holds xx, yy, zz, xy, xz, yz. The last three are products of inertia, which enter
    the tensor with a minus sign (Eq. 13 of the paper).
    """

    name: str
    mass: float
    cg: tuple[float, float, float]
    inertia: tuple[float, float, float, float, float, float]

    def inertia_tensor(self) -> np.ndarray:
        return np.array(inertia_tensor(*self.inertia), dtype=float)


def mode_order_problem(order, tracked: tuple[str, ...], powertrain: str) -> str | None:
    """What is wrong with a `mode_order` for the tracked directions, if anything."""
    if sorted(map(str, order)) == sorted(tracked):
        return None
    return f"must list each tracked direction of '{powertrain}' once: {', '.join(tracked)}"


def inertia_tensor(xx, yy, zz, xy, xz, yz):
    """The 3x3 tensor of Eq. 13; works on numbers or CasADi expressions alike."""
    return [[xx, -xy, -xz], [-xy, yy, -yz], [-xz, -yz, zz]]


@dataclass(frozen=True)
class Mount:
    """An elastic element joining two bodies (or a body and ground) at one point.

    `stiffness` (N/m) acts along the local axes u, v, w; `rotation` holds those axes as rows,
    in vehicle coordinates (the direction cosines of Eq. 3; see `mountopt.rotations`).
    `rotational_stiffness` (N m/rad) acts on the relative rotation of the two bodies about the
    same local axes (a 6 x 6 bushing). `attachment_stiffness` (N/m, along u, v, w) is a lossless
    bracket in series with the mount's complex stiffness on each local axis,
    `1/k* = 1/k*_mount + 1/k_attachment`; None is a rigid attachment.
    """

    name: str
    connects: tuple[str, str]
    position: tuple[float, float, float]
    stiffness: tuple[float, float, float]
    rotation: tuple[tuple[float, float, float], ...] = (
        (1.0, 0.0, 0.0),
        (0.0, 1.0, 0.0),
        (0.0, 0.0, 1.0),
    )
    loss_factor: float = 0.0
    rotational_stiffness: tuple[float, float, float] = (0.0, 0.0, 0.0)
    attachment_stiffness: tuple[float, float, float] | None = None
    # Frequency dependence (both optional, both may be given): a measured table, and a
    # hydraulic fluid term along one axis. Without them the stiffness is constant.
    dynamic: DynamicTable | None = None
    hydraulic: Hydraulic | None = None
    static_stiffness: tuple[float, float, float] | None = None  # N/m; None: stiffness / ratio

    @property
    def frequency_dependent(self) -> bool:
        return self.dynamic is not None or self.hydraulic is not None

    @property
    def series_stiffness(self) -> tuple[float, ...]:
        """The stiffness along u, v, w with the attachment in series, `k ka / (k + ka)` (N/m;
        the mount's own where it has none)."""
        if self.attachment_stiffness is None:
            return self.stiffness
        return tuple(
            k * a / (k + a) if k + a > 0 else 0.0
            for k, a in zip(self.stiffness, self.attachment_stiffness, strict=True)
        )


@dataclass(frozen=True)
class Rod:
    """A torque rod: a rigid link between two points with a bushing at each end, stiff only
    along its axis. End 1 sits on `connects[0]`, end 2 on `connects[1]`; `stiffness` holds the
    two bushings' axial stiffness (N/m), in series: `1/k = 1/k1 + 1/k2`."""

    name: str
    connects: tuple[str, str]
    ends: tuple[tuple[float, float, float], tuple[float, float, float]]
    stiffness: tuple[float, float]
    loss_factor: float = 0.0
    # Rods have constant stiffness: no table, no fluid.
    dynamic = None
    hydraulic = None
    frequency_dependent = False

    @property
    def axial_stiffness(self) -> float:
        first, second = self.stiffness
        return first * second / (first + second)

    @property
    def axis(self) -> np.ndarray:
        """The unit vector from end 1 to end 2."""
        span = np.subtract(self.ends[1], self.ends[0])
        return span / np.linalg.norm(span)


@dataclass(frozen=True)
class DynamicTable:
    """Measured dynamic stiffness k'(f) and loss factor eta(f) of an element, per local axis.

    `stiffness` (N/m) and `loss_factor` hold one row (u, v, w) per frequency. The element's own
    `stiffness` scales the curve: k'(f) = k * table(f) / table(f_1), with f_1 the first
    frequency, so a design variable on the stiffness keeps the curve's shape.
    """

    frequencies_hz: tuple[float, ...]
    stiffness: tuple[tuple[float, float, float], ...]
    loss_factor: tuple[tuple[float, float, float], ...]


@dataclass(frozen=True)
class Hydraulic:
    """The fluid of a hydraulic mount, along one local axis, in the lumped effective form:

        K*(w) = k_r (1 + i eta_r) + i w b_r + k_f (-w^2 m_e + i w c_e) / (k_f - w^2 m_e + i w c_e)

    k_r and eta_r are the element's own stiffness along `axis` and its loss factor (or its
    table); k_f = A_p^2 / C_1 (N/m), m_e = A_p^2 I_i (kg), c_e = A_p^2 R_i (N s/m)."""

    axis: int  # 0, 1, 2 for u, v, w
    fluid_stiffness: float  # k_f, N/m
    fluid_mass: float  # m_e, kg
    track_damping: float  # c_e, N s/m
    rubber_damping: float = 0.0  # b_r, N s/m: viscous damping of the main rubber


@dataclass(frozen=True)
class Variant:
    """Which DOFs of which bodies are free. A body that is not listed is held fixed."""

    name: str
    free: dict[str, tuple[str, ...]]

    def free_dofs(self, body_order: tuple[str, ...]) -> tuple[tuple[str, str], ...]:
        return tuple(
            (body, direction)
            for body in body_order
            for direction in DIRECTIONS
            if direction in self.free.get(body, ())
        )


@dataclass(frozen=True)
class Reference:
    """Published values for a variant, keyed by the powertrain's mode direction."""

    frequencies_hz: dict[str, float] = field(default_factory=dict)
    decoupling: dict[str, float] = field(default_factory=dict)  # fractions 0-1
    optimized_decoupling: dict[str, float] = field(default_factory=dict)  # after optimization


@dataclass(frozen=True)
class Problem:
    name: str
    bodies: tuple[Body, ...]
    mounts: tuple[Mount, ...]
    variants: tuple[Variant, ...]
    powertrain: str
    reference: dict[str, Reference] = field(default_factory=dict)
    optimization: Optimization | None = None
    excitations: dict[str, Excitation] = field(default_factory=dict)
    source: str = ""  # the file it came from, for messages
    warnings: tuple[str, ...] = ()  # physically odd but legal input, found when loading
    # Frequency-dependent elements: the frequency (Hz) at which modes evaluate their stiffness;
    # None evaluates it at each mode's own frequency (a fixed-point iteration).
    modal_frequency_hz: float | None = None
    crank_axis: tuple[float, float, float] | None = None  # unit vector, vehicle axes
    stiffness_ratio: float = 1.0  # dynamic / static, for mounts without static_stiffness
    load_cases: tuple[LoadCase, ...] = ()
    limits: Limits = field(default_factory=lambda: Limits())
    rods: tuple[Rod, ...] = ()
    tolerances: Tolerances | None = None  # of the parts as built (see `tolerances`)
    # The names of the file's `mounts` entries in its order (mounts and rods as written);
    # empty for a problem built in code, whose entries are its elements.
    entries: tuple[str, ...] = ()

    @property
    def elements(self) -> tuple[Mount | Rod, ...]:
        """Every elastic element: the mounts, then the rods (the model's order)."""
        return (*self.mounts, *self.rods)

    def entry(self, name: str) -> int:
        """The index of element `name` in the file's `mounts` list, for messages
        (`mounts[i]`)."""
        names = self.entries or tuple(e.name for e in self.elements)
        return names.index(name)

    @property
    def body_names(self) -> tuple[str, ...]:
        return tuple(body.name for body in self.bodies)

    def body(self, name: str) -> Body:
        return next(b for b in self.bodies if b.name == name)

    def mount(self, name: str) -> Mount:
        return next(m for m in self.mounts if m.name == name)

    def limits_of(self, case: LoadCase) -> Limits:
        """The limits a load case is checked against: its own, else the problem's."""
        return self.limits if case.limits is None else case.limits

    @property
    def any_limits(self) -> bool:
        return bool(self.limits) or any(c.limits for c in self.load_cases)

    def variant(self, name: str | None = None) -> Variant:
        """The named variant, or the default (first) one."""
        if name is None:
            return self.variants[0]
        for variant in self.variants:
            if variant.name == name:
                return variant
        known = [v.name for v in self.variants]
        raise InputError([f"variant: {unknown_name('variant', name, known)}"])


@dataclass(frozen=True)
class PointLoad:
    """A static force (N) and moment (N m) on a body, the force acting at `at` (m)."""

    body: str
    force: tuple[float, float, float]
    moment: tuple[float, float, float]
    at: tuple[float, float, float]


def transfer_moment(force: np.ndarray, at, cg) -> np.ndarray:
    """The moment about a body's CG of a force (N, or a stack (..., 3)) acting at `at`, both
    points in m: (at - cg) x force."""
    return np.cross(np.asarray(at, float) - np.asarray(cg, float), force)


@dataclass(frozen=True)
class LoadCase:
    """A static load case: gravity (m/s^2) on every free body at its CG, and point loads.

    A torque about the crank axis is a point load with a moment only, at the body's CG."""

    name: str
    gravity: tuple[float, float, float] = (0.0, 0.0, 0.0)
    loads: tuple[PointLoad, ...] = ()
    limits: Limits | None = None  # the case's own limits (None: the problem's `limits`)


Limit = tuple[float, float, float] | None  # the largest |value| along u, v, w; None: none


@dataclass(frozen=True)
class Limits:
    """Static limits per element, in the order of `Problem.mounts`: local deflection (m) and
    force (N)."""

    deflection: tuple[Limit, ...] = ()
    force: tuple[Limit, ...] = ()

    def __bool__(self) -> bool:
        return any(v is not None for v in (*self.deflection, *self.force))

    def of(self, kind: str, element: int) -> Limit:
        """The limit of one kind ("deflection" or "force") of an element, or None (a file
        with no limits of that kind holds an empty tuple)."""
        values = getattr(self, kind)
        return values[element] if values else None


@dataclass(frozen=True)
class Load:
    """Harmonic force (N) and moment (N m) amplitudes at a body's CG, all in phase."""

    body: str
    force: tuple[float, float, float]
    moment: tuple[float, float, float]

    @property
    def zero(self) -> bool:
        return not any((*self.force, *self.moment))


@dataclass(frozen=True)
class Excitation:
    name: str
    frequency_hz: float
    loads: tuple[Load, ...]


@dataclass(frozen=True)
class Amplitude:
    """An amplitude against engine speed: linear between the points (rpm, value); one point is
    a constant."""

    rpm: tuple[float, ...]
    values: tuple[float, ...]

    def at(self, rpm: np.ndarray) -> np.ndarray:
        return np.interp(rpm, self.rpm, self.values)


@dataclass(frozen=True)
class Unbalance:
    """The second-order free force of an inline four, `4 m r w^2 (r/l)` along the cylinder
    axis (the leading term of the slider-crank series; w the crank speed)."""

    mass: float  # kg, reciprocating mass per cylinder (piston, rings, pin, rod small end)
    crank_radius: float  # m
    rod_length: float  # m
    cylinders: int = 4

    def at(self, rpm: np.ndarray) -> np.ndarray:
        omega = 2 * np.pi * np.asarray(rpm, float) / 60
        r = self.crank_radius
        return self.cylinders * self.mass * r * omega**2 * (r / self.rod_length)


@dataclass(frozen=True)
class OrderExcitation:
    """One engine order over a speed range: a torque about an axis and a force along one, on
    one body, harmonic at `order * rpm / 60` Hz.

    The torque acts on the body (a couple); the force acts at `at` (default the CG). The
    torque's phase is relative to the force's.
    """

    name: str
    rpm: tuple[float, float]
    order: float
    body: str
    torque: Amplitude | None = None  # N m
    torque_axis: tuple[float, float, float] = (0.0, 1.0, 0.0)  # unit vector
    torque_phase: float = 0.0  # rad
    force: Amplitude | Unbalance | None = None  # N
    force_axis: tuple[float, float, float] = (0.0, 0.0, 1.0)  # unit vector
    force_at: tuple[float, float, float] | None = None  # m; None: the CG

    @property
    def silent(self) -> bool:
        """Its torque and force amplitudes are 0 at every speed (an unbalance never is)."""
        given = [a for a in (self.torque, self.force) if a is not None]
        return all(isinstance(a, Amplitude) and not any(a.values) for a in given)

    def silent_at(self, rpm: np.ndarray) -> np.ndarray:
        """At each speed, whether its torque and force amplitudes are both 0 there (a table
        that starts at 0, say)."""
        given = [a for a in (self.torque, self.force) if a is not None]
        return np.all([a.at(rpm) == 0 for a in given], axis=0)

    def speeds(self, points: int) -> np.ndarray:
        return np.linspace(self.rpm[0], self.rpm[1], points)

    def frequencies_hz(self, rpm: np.ndarray) -> np.ndarray:
        return self.order * np.asarray(rpm, float) / 60


@dataclass(frozen=True)
class DesignVariable:
    """One design path of the file (`mounts.left.position`), with bounds, in SI units.

    `parameters` names the scalar model parameters it sets, one per component; `to_file` turns
    an SI value back into the file's units (e.g. 1000 for m -> mm).
    """

    path: str
    parameters: tuple[str, ...]
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    initial: tuple[float, ...]
    to_file: float
    scalar: bool  # the path names one component, so the file value is a number, not a list
    rotation: RotationDesign | None = None  # for `orientation.euler_deg`: angles, not parameters


@dataclass(frozen=True)
class RotationDesign:
    """A designed mount inclination: its Euler angles set its rotation entries, which the model
    holds as parameters (`mounts.<name>.rotation.<u|v|w>.<x|y|z>`)."""

    mount: str
    sequence: str
    nominal: tuple[float, float, float]  # rad, about x, y, z: the angles the design does not set
    components: tuple[int, ...]  # the angles (0 x, 1 y, 2 z) this variable sets, in its order


@dataclass(frozen=True)
class SolverSettings:
    """Which NLP solver runs, and the options passed through to CasADi's nlpsol. A name or
    transcription of None takes mountopt's default (`optimize.prepare` resolves both)."""

    name: str | None = None
    options: dict = field(default_factory=dict)
    transcription: str | None = None  # "full" or "reduced"


@dataclass(frozen=True)
class SearchSettings:
    """The `optimization.search` block: how `solve` looks for the best of many local optima.

    A space-filling sample of the design box is screened with the batched modal analysis;
    local solves start from the initial design, then from the best screened designs of each
    mode order in turn and from refinements of the best optimum, until `hits` independent
    starts have reached the best verified optimum, `starts` solves have run, or `time_s` has
    passed. The defaults were chosen by measurement (README, "The search for the best
    design"); `time_s` is only a safety cap, far above what they need, because a stop by the
    clock is the one stop that a rerun may not repeat.
    """

    screen: int = 4096  # designs screened; 0: none (starts from the initial design alone)
    starts: int = 32  # local solves at most, the initial design's included
    hits: int = 3  # stop when this many independent starts reached the best; 0: never
    tolerance: float = 1e-4  # relative: two local optima this close are the same one
    seed: int = 0  # of the screening sample
    time_s: float = 60.0  # safety cap on the whole search (s)


# --- tolerances of the parts, and robust design against them -------------------------------


class Distribution(StrEnum):
    """How a toleranced value scatters within its tolerance +-t."""

    UNIFORM = "uniform"  # uniform on [-t, t]
    NORMAL = "normal"  # normal with 3 sigma = t


Tolerance3 = tuple[float, float, float]


@dataclass(frozen=True)
class Tolerances:
    """The `tolerances` block in SI: per element (in the order of `Problem.mounts`), the
    relative stiffness tolerance along u, v, w (0.1 for +-10 %) and the position tolerance
    along x, y, z (m)."""

    stiffness: tuple[Tolerance3, ...]
    position: tuple[Tolerance3, ...]
    distribution: Distribution = Distribution.UNIFORM


class RobustMethod(StrEnum):
    """The first-order robust form of each constraint `lo <= g <= hi` (delta the tolerances,
    each normalized to its half-width, so |delta_i| <= 1)."""

    WORST_CASE = "worst_case"  # lo <= g -+ sum_i |dg/ddelta_i| <= hi: the linearized box
    SIGMA = "sigma"  # lo <= g -+ k sigma_g <= hi, sigma_g^2 = sum_i (dg/ddelta_i sigma_i)^2


@dataclass(frozen=True)
class RobustSettings:
    """The `optimization.robust` block: every constraint in force in its robust form against
    the problem's `tolerances`, and the Monte Carlo check of the optimum."""

    method: RobustMethod = RobustMethod.WORST_CASE
    k: float = 3.0  # sigma: the number of standard deviations
    samples: int = 10_000  # the Monte Carlo check of the optimum (0: none)
    seed: int = 0


C = TypeVar("C")


@dataclass(frozen=True)
class Optimization:
    """The `optimization` block: variables, the criteria in force, and the solver.

    `criteria` holds one frozen criterion (see `mountopt.criteria`) per constraint or
    objective block in force, in the registry's order.
    """

    variant: str
    variables: tuple[DesignVariable, ...]
    criteria: tuple = ()
    frame: str = "vehicle"  # of the decoupling rates: vehicle, tra or principal (`frames`)
    mode_order: tuple[str, ...] | None = None  # tracked directions, ascending in frequency
    solver: SolverSettings = SolverSettings()
    search: SearchSettings = SearchSettings()
    robust: RobustSettings | None = None  # None: the nominal problem

    def criterion(self, kind: type[C]) -> C | None:
        """The criterion of class `kind` in force, or None."""
        return next((c for c in self.criteria if isinstance(c, kind)), None)

    def with_criterion(self, criterion) -> Optimization:
        """The same optimization with `criterion` in force in place of one of its class."""
        kept = tuple(c for c in self.criteria if type(c) is not type(criterion))
        return replace(self, criteria=(*kept, criterion))

    def without(self, kind: type) -> Optimization:
        return replace(self, criteria=tuple(c for c in self.criteria if not isinstance(c, kind)))

    def with_solver(self, name: str | None) -> Optimization:
        return self if name is None else replace(self, solver=replace(self.solver, name=name))
