"""Test systems: random problems, rigid transforms of a problem, and the oracle's input format."""

from __future__ import annotations

from dataclasses import replace
from itertools import pairwise

import numpy as np
from scipy.spatial.transform import Rotation

from mountopt.problem import DIRECTIONS, GROUND, Body, Mount, Problem, Variant


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    return Rotation.random(random_state=rng).as_matrix()


def random_inertia(rng: np.random.Generator, scale: float) -> tuple[float, ...]:
    """xx, yy, zz, xy, xz, yz of a physically possible body (a rotated box)."""
    principal = scale * rng.uniform(0.5, 1.5, 3)
    principal[2] = min(principal[2], principal[0] + principal[1])
    rotation = random_rotation(rng)
    tensor = rotation @ np.diag(principal) @ rotation.T
    return tensor_to_inertia(tensor)


def tensor_to_inertia(tensor: np.ndarray) -> tuple[float, ...]:
    return (tensor[0, 0], tensor[1, 1], tensor[2, 2], -tensor[0, 1], -tensor[0, 2], -tensor[1, 2])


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

    n_bodies is 1 (engine on ground), 2 (engine, body) or 3 (engine, subframe, body).
    """
    names = {1: ["engine"], 2: ["engine", "body"], 3: ["engine", "subframe", "body"]}[n_bodies]
    masses = {"engine": 170.0, "subframe": 40.0, "body": 900.0}
    inertia_scale = {"engine": 10.0, "subframe": 3.0, "body": 1000.0}
    bodies = tuple(
        Body(
            name,
            masses[name] * rng.uniform(0.7, 1.3),
            tuple(rng.uniform(-1.0, 1.0, 3)),
            random_inertia(rng, inertia_scale[name]),
        )
        for name in names
    )
    chain = [*names, GROUND]
    mounts = []
    for upper, lower in pairwise(chain):
        count = n_bushings if lower == GROUND else n_mounts
        centre = np.array(next(b.cg for b in bodies if b.name == upper))
        stiffness = 2e4 if lower == GROUND else 1.5e5
        mounts += [
            random_mount(rng, f"{upper}_{i}", (upper, lower), centre, 0.6, stiffness)
            for i in range(count)
        ]
    variants = (Variant("all", {name: DIRECTIONS for name in names}),)
    return Problem("random", bodies, tuple(mounts), variants, powertrain="engine")


def with_variant(problem: Problem, free: dict[str, tuple[str, ...]]) -> Problem:
    return replace(problem, variants=(Variant("chosen", free),))


def transformed(problem: Problem, rotation: np.ndarray, shift: np.ndarray) -> Problem:
    """The same physical system, moved rigidly: x -> R x + shift, with axes and inertia."""

    def point(p):
        return tuple(rotation @ np.asarray(p) + shift)

    bodies = tuple(
        replace(
            b, cg=point(b.cg), inertia=tensor_to_inertia(rotation @ b.inertia_tensor() @ rotation.T)
        )
        for b in problem.bodies
    )
    mounts = tuple(
        replace(
            m,
            position=point(m.position),
            rotation=tuple(map(tuple, np.asarray(m.rotation) @ rotation.T)),
        )
        for m in problem.mounts
    )
    return replace(problem, bodies=bodies, mounts=mounts)


def oracle_input(problem: Problem, variant: Variant) -> tuple[dict, list, dict]:
    """The arguments of `exudyn_frequencies` for a problem and variant."""
    bodies = {
        b.name: {"mass": b.mass, "cg": list(b.cg), "inertia": b.inertia_tensor()}
        for b in problem.bodies
    }
    elements = [
        {
            "connects": m.connects,
            "position": list(m.position),
            "stiffness": list(m.stiffness),
            "rotation": np.asarray(m.rotation),
        }
        for m in problem.mounts
    ]
    return bodies, elements, {k: list(v) for k, v in variant.free.items()}
