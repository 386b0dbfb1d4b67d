"""Seeded random mounting systems, with or without a decoupling optimization block.

Used by the tests (random systems checked against oracles and invariances) and by the
benchmarks (cost against problem size). A system is a chain engine -> (subframe ->) body ->
ground: the engine sits on `n_mounts` engine mounts, a subframe (if any) on `n_mounts` more,
and the last body on `n_bushings` bushings to ground. Every element has a random position
near the upper body's CG, random stiffness and a random orientation; every inertia tensor is
physically possible.
"""

from __future__ import annotations

from dataclasses import replace
from itertools import pairwise
from numbers import Real

import numpy as np
from scipy.spatial.transform import Rotation

from .analysis.modal import analyse, body_modes
from .arguments import PROBLEM_MADE_BY, require_instance
from .criteria import Band, Decoupling, Separation
from .errors import InputError, unknown_name
from .limits import MASS, MOMENT_OF_INERTIA
from .model import build_system
from .problem import (
    AXES,
    DIRECTIONS,
    GROUND,
    LOCAL_AXES,
    Body,
    DesignVariable,
    Mount,
    Optimization,
    Problem,
    Variant,
)
from .units import FILE_UNITS

CHAINS = {1: ("engine",), 2: ("engine", "body"), 3: ("engine", "subframe", "body")}
MASSES = {"engine": 170.0, "subframe": 40.0, "body": 900.0}  # kg, each scaled by U(0.7, 1.3)
INERTIA_SCALES = {"engine": 10.0, "subframe": 3.0, "body": 1000.0}  # kg m^2
MOUNT_STIFFNESS = 1.5e5  # N/m, each axis scaled by U(0.3, 3)
BUSHING_STIFFNESS = 2e4  # N/m
SPREAD = 0.6  # m: elements lie within this of the upper body's CG, per axis
WIDE_STIFFNESS = (0.5, 2.0)  # factors of the nominal stiffness: the bounds of real studies


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    return Rotation.random(random_state=rng).as_matrix()


def tensor_to_inertia(tensor: np.ndarray) -> tuple[float, ...]:
    """xx, yy, zz and the products of inertia xy, xz, yz of a 3x3 tensor (Eq. 13 signs)."""
    return (tensor[0, 0], tensor[1, 1], tensor[2, 2], -tensor[0, 1], -tensor[0, 2], -tensor[1, 2])


def random_inertia(rng: np.random.Generator, scale: float) -> tuple[float, ...]:
    """xx, yy, zz, xy, xz, yz of a physically possible body (a rotated box)."""
    principal = scale * rng.uniform(0.5, 1.5, 3)
    principal[2] = min(principal[2], principal[0] + principal[1])
    rotation = random_rotation(rng)
    return tensor_to_inertia(rotation @ np.diag(principal) @ rotation.T)


def random_mount(
    rng: np.random.Generator,
    name: str,
    connects: tuple[str, str],
    centre: np.ndarray,
    spread: float,
    stiffness: float,
) -> Mount:
    return Mount(
        name=name,
        connects=connects,
        position=tuple(centre + rng.uniform(-spread, spread, 3)),
        stiffness=tuple(stiffness * rng.uniform(0.3, 3.0, 3)),
        rotation=tuple(map(tuple, random_rotation(rng))),
        loss_factor=float(rng.uniform(0.0, 0.2)),
    )


def random_problem(
    rng: np.random.Generator, n_bodies: int = 2, n_mounts: int = 3, n_bushings: int = 4
) -> Problem:
    """A chain engine -> (subframe ->) body -> ground with randomly oriented elements.

    n_bodies is 1 (engine on ground: 6 DOF), 2 (engine, body: 12) or 3 (engine, subframe,
    body: 18). The engine and the subframe sit on `n_mounts` mounts each, the car body on
    `n_bushings` bushings; an engine on ground sits on its mounts.
    """
    names = CHAINS[n_bodies]
    bodies = tuple(
        Body(
            name,
            MASSES[name] * rng.uniform(0.7, 1.3),
            tuple(rng.uniform(-1.0, 1.0, 3)),
            random_inertia(rng, INERTIA_SCALES[name]),
        )
        for name in names
    )
    mounts: list[Mount] = []
    for upper, lower in pairwise([*names, GROUND]):
        bushings = lower == GROUND and upper != "engine"
        count, stiffness = (
            (n_bushings, BUSHING_STIFFNESS) if bushings else (n_mounts, MOUNT_STIFFNESS)
        )
        centre = np.array(next(b.cg for b in bodies if b.name == upper))
        mounts += [
            random_mount(rng, f"{upper}_{i}", (upper, lower), centre, SPREAD, stiffness)
            for i in range(count)
        ]
    variants = (Variant("all", {name: DIRECTIONS for name in names}),)
    return Problem("random", bodies, tuple(mounts), variants, powertrain="engine")


def _variable(mount: Mount, field: str, lower: np.ndarray, upper: np.ndarray) -> DesignVariable:
    """A mount's position or stiffness between `lower` and `upper` (SI), nominal at the start."""
    components, nominal = (
        (LOCAL_AXES, mount.stiffness) if field == "stiffness" else (AXES, mount.position)
    )
    return DesignVariable(
        path=f"mounts.{mount.name}.{field}",
        parameters=tuple(f"mounts.{mount.name}.{field}.{c}" for c in components),
        lower=tuple(map(float, lower)),
        upper=tuple(map(float, upper)),
        initial=tuple(nominal),
        to_file=1 / FILE_UNITS[field],
        scalar=False,
    )


def with_optimization(
    problem: Problem,
    position_range: float = 0.01,
    stiffness_range: float = 0.3,
    max_separation_hz: float = 1.0,
    stiffness_factors: tuple[float, float] | None = None,
) -> Problem:
    """The problem with a decoupling optimization of every engine mount's stiffness (+-30 %)
    and position (+-10 mm), whose start is feasible.

    `position_range` (m) and `stiffness_range` (relative) set other half-ranges; with
    `stiffness_factors` (low, high) the stiffness bounds are those factors of the nominal
    instead (the wide bounds of real studies: (0.5, 2.0)). The band is [0.5 f_min, 2 f_max]
    of the tracked powertrain modes at the start; the separation is `max_separation_hz`, or
    half the start's smallest gap between neighbours if that is less.
    """
    low, high = stiffness_factors or (1.0 - stiffness_range, 1.0 + stiffness_range)
    engine_mounts = [m for m in problem.mounts if problem.powertrain in m.connects]
    variables = tuple(
        variable
        for mount in engine_mounts
        for variable in (
            _variable(
                mount,
                "position",
                np.subtract(mount.position, position_range),
                np.add(mount.position, position_range),
            ),
            _variable(
                mount,
                "stiffness",
                low * np.asarray(mount.stiffness),
                high * np.asarray(mount.stiffness),
            ),
        )
    )
    tracked = body_modes(analyse(build_system(problem)), problem.powertrain)
    frequencies = np.sort([t.frequency_hz for t in tracked])
    gap = float(np.min(np.diff(frequencies))) if len(frequencies) > 1 else max_separation_hz
    optimization = Optimization(
        variant=problem.variants[0].name,
        variables=variables,
        criteria=(
            Band(0.5 * float(frequencies[0]), 2.0 * float(frequencies[-1])),
            Separation(min(max_separation_hz, 0.5 * gap)),
            Decoupling(),
        ),
    )
    return replace(problem, optimization=optimization)


def decoupling_problem(
    seed: int, n_bodies: int = 2, n_mounts: int = 3, n_bushings: int = 4, wide: bool = False
) -> Problem:
    """A seeded random system with its decoupling optimization (see `with_optimization`).

    `wide`: the bounds of real studies, stiffness 0.5x-2x and positions +-20 mm, instead of
    +-30 % and +-10 mm; such problems have many local optima."""
    rng = np.random.default_rng(seed)
    problem = random_problem(rng, n_bodies=n_bodies, n_mounts=n_mounts, n_bushings=n_bushings)
    name = f"random {6 * n_bodies} DOF, {n_mounts} mounts" + (", wide bounds" if wide else "")
    bounds = {"position_range": 0.02, "stiffness_factors": WIDE_STIFFNESS} if wide else {}
    return with_optimization(replace(problem, name=name), **bounds)


def scaled_body(problem: Problem, name: str, factor: float) -> Problem:
    """The problem with one body's mass and inertia scaled: the same structure, other data.

    An unknown body, or a factor that is not a positive number or takes the mass or the
    moments of inertia out of what a problem file may hold, is an InputError."""
    require_instance("scaled_body", problem, Problem, PROBLEM_MADE_BY)
    body = next((b for b in problem.bodies if b.name == name), None)
    if body is None:
        raise InputError([f"name: {unknown_name('body', name, problem.body_names)}"])
    if isinstance(factor, bool) or not isinstance(factor, Real):
        raise InputError([f"factor: expected a number, got {type(factor).__name__}"])
    if not factor > 0:
        raise InputError([f"factor: expected a number above 0, got {factor:g}"])
    scaled = replace(body, mass=body.mass * factor, inertia=tuple(i * factor for i in body.inertia))
    checks = [(MASS, scaled.mass)] + [(MOMENT_OF_INERTIA, i) for i in scaled.inertia[:3]]
    for domain, value in checks:
        if value not in domain:
            raise InputError(
                [
                    f"factor: {factor:g} makes {name}'s {domain.what[2:]} {value:g}: "
                    f"expected {domain.describe()}"
                ]
            )
    return replace(problem, bodies=tuple(scaled if b is body else b for b in problem.bodies))
