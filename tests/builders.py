"""Test systems: random problems, rigid transforms of a problem, and the oracle's input format.

The random systems come from `mountopt.synthetic`, which the benchmarks use too.
"""

from __future__ import annotations

import re
from dataclasses import replace
from pathlib import Path

import casadi as ca
import numpy as np
import yaml

from mountopt.criteria import BodyResponse
from mountopt.problem import GROUND, Excitation, OrderExcitation, Problem, Rod, Variant
from mountopt.synthetic import random_problem, random_rotation, tensor_to_inertia

OEM_PATH = Path(__file__).resolve().parents[1] / "problems" / "oem.yaml"

__all__ = [
    "edited_oem",
    "implicit_jacobian",
    "oracle_input",
    "random_problem",
    "random_rotation",
    "setting",
    "tensor_to_inertia",
    "transformed",
    "with_elements",
    "with_response_weight",
    "with_variant",
]


def with_response_weight(problem: Problem, weight: float) -> Problem:
    """The problem with F2 weighted by `weight` in the objective."""
    settings = problem.optimization
    response = replace(settings.criterion(BodyResponse), weight=weight)
    return replace(problem, optimization=settings.with_criterion(response))


def with_variant(problem: Problem, free: dict[str, tuple[str, ...]]) -> Problem:
    return replace(problem, variants=(Variant("chosen", free),))


def transformed(problem: Problem, rotation: np.ndarray, shift: np.ndarray) -> Problem:
    """The same physical system, moved rigidly: x -> R x + shift, with every axis, inertia,
    load (gravity, point loads, excitations), the crank axis and, for a translation alone, the
    design bounds of positions (a box of bounds rotates into no box: a rotation drops them)."""

    def point(p):
        return tuple(rotation @ np.asarray(p) + shift)

    def turned(v):
        return tuple(rotation @ np.asarray(v, float))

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
    rods = tuple(replace(r, ends=tuple(map(point, r.ends))) for r in problem.rods)
    cases = tuple(
        replace(
            case,
            gravity=turned(case.gravity),
            loads=tuple(
                replace(
                    load, force=turned(load.force), moment=turned(load.moment), at=point(load.at)
                )
                for load in case.loads
            ),
        )
        for case in problem.load_cases
    )

    def excitation(e):
        return _moved_excitation(e, turned, point)

    return replace(
        problem,
        bodies=bodies,
        mounts=mounts,
        rods=rods,
        load_cases=cases,
        excitations={name: excitation(e) for name, e in problem.excitations.items()},
        crank_axis=None if problem.crank_axis is None else turned(problem.crank_axis),
        optimization=_moved_optimization(problem.optimization, shift, excitation)
        if np.array_equal(rotation, np.eye(3))
        else None,
    )


def _moved_excitation(excitation, turned, point):
    if isinstance(excitation, OrderExcitation):
        at = excitation.force_at
        return replace(
            excitation,
            torque_axis=turned(excitation.torque_axis),
            force_axis=turned(excitation.force_axis),
            force_at=None if at is None else point(at),
        )
    loads = tuple(
        replace(load, force=turned(load.force), moment=turned(load.moment))
        for load in excitation.loads
    )
    return replace(excitation, loads=loads)


POINT_PARAMETER = re.compile(r"\.(position|cg|end1|end2)\.([xyz])$")


def _moved_optimization(settings, shift: np.ndarray, excitation):
    """The design variables of positions shifted with the system, and the excitations that
    criteria hold moved with it."""
    if settings is None:
        return None

    def moved(variable, values):
        offsets = []
        for name in variable.parameters:
            match = POINT_PARAMETER.search(name)
            offsets.append(shift["xyz".index(match.group(2))] if match else 0.0)
        return tuple(np.add(values, offsets))

    variables = tuple(
        replace(v, lower=moved(v, v.lower), upper=moved(v, v.upper), initial=moved(v, v.initial))
        for v in settings.variables
    )
    criteria = tuple(
        replace(c, excitation=excitation(c.excitation))
        if isinstance(getattr(c, "excitation", None), Excitation | OrderExcitation)
        else c
        for c in settings.criteria
    )
    return replace(settings, variables=variables, criteria=criteria)


def with_elements(problem: Problem, rng: np.random.Generator) -> Problem:
    """The problem with random rotational stiffness on every mount (N m/rad), an attachment
    in series on every other mount, and a torque rod from each body to the next one (or to
    ground) between random points within 0.5 m of the body's CG. An attached mount is
    undamped: the loss factor changes the real part of a complex series (an undamped oracle
    could not compare it; `test_elements.py` checks that series by its complex closed form)."""
    mounts = tuple(
        replace(
            m,
            rotational_stiffness=tuple(rng.uniform(0.0, 3e3, 3)),
            attachment_stiffness=tuple(rng.uniform(1e5, 1e6, 3)) if k % 2 == 0 else None,
            loss_factor=m.loss_factor if k % 2 else 0.0,
        )
        for k, m in enumerate(problem.mounts)
    )
    names = [*problem.body_names, GROUND]
    rods = []
    for k, body in enumerate(problem.bodies):
        centre = np.asarray(body.cg)
        ends = tuple(tuple(centre + rng.uniform(-0.5, 0.5, 3)) for _ in range(2))
        stiffness = tuple(rng.uniform(1e5, 5e5, 2))
        rods.append(Rod(f"rod_{k}", (body.name, names[k + 1]), ends, stiffness))
    return replace(problem, mounts=mounts, rods=tuple(rods))


def oracle_input(problem: Problem, variant: Variant) -> tuple[dict, list, dict]:
    """The arguments of `exudyn_frequencies` (and the first three of `exudyn_linearized`) for a
    problem and variant."""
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
            "rotational_stiffness": list(m.rotational_stiffness),
            "attachment_stiffness": m.attachment_stiffness,
            "loss_factor": m.loss_factor,
        }
        for m in problem.mounts
    ]
    elements += [
        {
            "connects": r.connects,
            "ends": r.ends,
            "stiffness": r.stiffness,
            "loss_factor": r.loss_factor,
        }
        for r in problem.rods
    ]
    return bodies, elements, {k: list(v) for k, v in variant.free.items()}


def setting(path, value):
    """A change to a parsed problem file: the field at `path` (keys and indices) set."""

    def change(document):
        target = document
        for key in path[:-1]:
            target = target[key]
        target[path[-1]] = value

    return change


def written(path, document: dict):
    """`document` written to `path` as a YAML problem file (keys in their order)."""
    path.write_text(yaml.safe_dump(document, sort_keys=False))
    return path


def edited_oem(change) -> str:
    """The text of problems/oem.yaml with `change` applied to its parsed values."""
    document = yaml.safe_load(OEM_PATH.read_text())
    change(document)
    return yaml.safe_dump(document, sort_keys=False)


def implicit_jacobian(prepared, design: np.ndarray, expressions) -> np.ndarray:
    """d h / d(design) along the NLP's equalities (eigen-residuals, normalizations and any
    criterion's), from CasADi's Jacobians at the warm start of `design`: `expressions(nlp)`
    gives h in terms of the folded NLP's x."""
    nlp = prepared.transcription.nlp.folded()
    x, size = nlp.x, prepared.space.size
    held = nlp.g[np.flatnonzero(nlp.lbg == nlp.ubg)]
    design_part, rest = x[:size], x[size:]
    h = expressions(nlp)
    parts = [ca.jacobian(e, v) for e in (held, h) for v in (design_part, rest)]
    g_x, g_y, h_x, h_y = (
        np.array(v) for v in ca.Function("j", [x], parts)(prepared.transcription.warm_start(design))
    )
    return h_x - h_y @ np.linalg.solve(g_y, g_x)


def solve_nl(path) -> tuple[float, bool]:
    """The objective and success of IPOPT on an exported `.nl`, read by CasADi's reader (its
    MX graph expanded to SX: the Hessian and the solve are many times faster)."""
    builder = ca.NlpBuilder()
    builder.import_nl(str(path), {"verbose": False})
    x = ca.vertcat(*builder.x)
    functions = ca.Function("nl", [x], [builder.f, ca.vertcat(*builder.g)]).expand()
    symbols = ca.SX.sym("x", x.numel())
    f, g = functions(symbols)
    options = {"print_time": False, "ipopt": {"print_level": 0, "sb": "yes"}}
    solver = ca.nlpsol("nl", "ipopt", {"x": symbols, "f": f, "g": g}, options)
    result = solver(
        x0=builder.x_init, lbx=builder.x_lb, ubx=builder.x_ub, lbg=builder.g_lb, ubg=builder.g_ub
    )
    return float(result["f"]), bool(solver.stats()["success"])
