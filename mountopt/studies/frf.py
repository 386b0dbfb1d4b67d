"""Frequency response (section 4.2, Fig. 8): `(K + i D - w^2 M) q = f` over a frequency range.

D is the structural damping of the elements' loss factors. Without any, the system is
undamped and its response is unbounded at each natural frequency; `loss_factor` then assumes
one for every element that has none, and the result says which was used.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, replace

import numpy as np

from .. import limits
from ..analysis.modal import analyse, body_modes
from ..analysis.response import element_forces, frequency_responses, load_vector
from ..errors import InputError, unknown_name
from ..model import System, build_system
from ..problem import DIRECTIONS, Excitation, Mount, Problem
from ..units import to_mm


@dataclass(frozen=True)
class FrequencyResponse:
    variant: str
    frequencies_hz: np.ndarray  # (F,)
    bodies: dict[str, np.ndarray]  # body -> (F, 6) complex CG amplitudes (m, rad); 0 if held
    forces: dict[str, np.ndarray]  # element -> (F, 3) complex force it exerts on its 2nd body (N)
    resonances: tuple[str, ...] = ()  # grid points on an undamped mode (`on_resonance`)
    outside: tuple[str, ...] = ()  # the powertrain's modes the range leaves out (`modes_outside`)


@dataclass(frozen=True)
class FrfStudy:
    problem: str
    excitation: str
    damping: str  # how the system is damped, in words
    responses: tuple[FrequencyResponse, ...]

    @property
    def warnings(self) -> tuple[str, ...]:
        return tuple(
            w for response in self.responses for w in (*response.resonances, *response.outside)
        )


def named_excitation(problem: Problem, name: str):
    """The problem's excitation `name`, or an error naming the known ones."""
    if name not in problem.excitations:
        message = unknown_name("excitation", name, problem.excitations, "none in the file")
        raise InputError([f"excitation: {message}"])
    return problem.excitations[name]


def named_variants(problem: Problem, variants: Sequence[str] | None) -> list[str]:
    """The variants a study runs (default: every one), each known; errors name `variants`."""
    names = (
        [v.name for v in problem.variants] if variants is None else list(dict.fromkeys(variants))
    )
    if not names:
        raise InputError(["variants: choose at least one variant"])
    for name in names:
        try:
            problem.variant(name)
        except InputError as error:
            raise error.renamed({"variant": "variants"}) from None
    return names


def parse_range(text: str) -> tuple[float, float]:
    try:
        low, high = (float(part) for part in text.split(":"))
    except ValueError:
        raise InputError([f"frequency_range: expected LOW:HIGH in Hz, got {text!r}"]) from None
    if not (np.isfinite(low) and np.isfinite(high)) or low <= 0 or high <= low:
        raise InputError([f"frequency_range: needs 0 < LOW < HIGH, got {text!r}"])
    if high not in limits.FREQUENCY:
        raise InputError([f"frequency_range: HIGH must be {limits.FREQUENCY.describe()}"])
    if low < limits.LOWEST_RESPONSE_HZ:
        lowest = limits.LOWEST_RESPONSE_HZ
        raise InputError(
            [f"frequency_range: LOW must be at least {lowest:g} Hz (below, a load is static)"]
        )
    return low, high


def _is_damped(mount: Mount) -> bool:
    if mount.dynamic is not None:
        damped = any(eta > 0 for row in mount.dynamic.loss_factor for eta in row)
    else:
        damped = mount.loss_factor > 0
    fluid = mount.hydraulic
    return damped or (fluid is not None and (fluid.track_damping > 0 or fluid.rubber_damping > 0))


def damping_note(problem: Problem, flag: str = "--loss-factor") -> str:
    """How the problem's elements are damped, in words."""
    given = [m for m in problem.elements if _is_damped(m)]
    if given:
        sources = "loss factors and fluids" if any(m.hydraulic for m in given) else "loss factors"
        return f"structural damping from the {sources} of {', '.join(m.name for m in given)}"
    hint = f" (use {flag})" if flag else ""
    return (
        "undamped: the problem gives no loss factor, so the response is unbounded at each "
        f"natural frequency{hint}"
    )


def singular_response(field: str, variant: str, where: str) -> InputError:
    """The error for a dynamic stiffness that is singular at a point of the grid."""
    return InputError(
        [
            f"{field}: the response of variant '{variant}' is unbounded at {where}, where its "
            "dynamic stiffness is singular (an undamped mode exactly on a point of the grid, "
            "or a DOF that no element holds)"
        ]
    )


RESONANCE_TOLERANCE = 1e-6  # relative: an undamped response there is amplified over 1e5 times


def on_resonance(system: System, frequencies_hz: np.ndarray) -> list[str]:
    """Warnings for the points of a constant-stiffness system's grid that lie on one of its
    undamped natural frequencies (within 1e-6): the response computed there is numerically
    singular, its size set by rounding. A mode is undamped where its effective loss factor
    phi' D phi / omega^2 is below 1e-6: a mode that strains no damped element stays so in a
    damped system. Modes of one repeated frequency are judged together: their shapes are any
    basis of one eigenspace, so it is undamped where some combination is (the least
    eigenvalue of Phi' D Phi there). (An element with frequency-dependent stiffness moves the
    natural frequencies with the point: not checked.)"""
    if system.frequency_dependent:
        return []
    modal = analyse(system)
    natural = modal.frequencies_hz
    warnings = []
    for cluster in undamped_modes(modal.eigenvalues, modal.shapes, system.matrices().damping):
        value = natural[cluster[0]]
        hits = frequencies_hz[np.abs(frequencies_hz - value) <= RESONANCE_TOLERANCE * value]
        if len(hits):
            which = " and ".join(str(index + 1) for index in cluster)
            warnings.append(
                f"variant '{system.variant.name}': {hits[0]:.6g} Hz lies on its undamped "
                f"mode{'s' if len(cluster) > 1 else ''} {which} ({value:.6g} Hz, within "
                f"{RESONANCE_TOLERANCE:g} relative), where the response is numerically "
                "singular: the numbers computed there are rounding alone, read them as "
                "'unbounded'"
            )
    return warnings


def modes_outside(system: System, frequencies_hz: np.ndarray) -> list[str]:
    """A warning naming the powertrain's modes (the labelling rule's) whose frequencies lie
    outside the grid: the response's peaks over the range then miss those resonances. (An
    element with frequency-dependent stiffness moves the modes: not checked.)"""
    if system.frequency_dependent:
        return []
    low, high = frequencies_hz[0], frequencies_hz[-1]
    powertrain = system.problem.powertrain
    # a mode on an end of the range, within the resonance tolerance, is on the grid
    inside = (low * (1 - RESONANCE_TOLERANCE), high * (1 + RESONANCE_TOLERANCE))
    left = [
        m
        for m in body_modes(analyse(system), powertrain)
        if not inside[0] <= m.frequency_hz <= inside[1]
    ]
    if not left:
        return []
    listed = ", ".join(f"{m.direction} at {m.frequency_hz:.4f} Hz" for m in left)
    return [
        f"variant '{system.variant.name}': the frequency range {low:g}-{high:g} Hz leaves out "
        f"the '{powertrain}' mode{'s' if len(left) > 1 else ''} {listed}, so the peaks over "
        "the range miss its resonance (widen the range to see it)"
    ]


def undamped_modes(
    eigenvalues: np.ndarray, shapes: np.ndarray, damping: np.ndarray
) -> list[tuple[int, ...]]:
    """The modes (ascending eigenvalues, mass-normalized shapes) that some combination of
    leaves undamped, grouped by repeated frequency: each group's least eigenvalue of
    Phi' D Phi is at most 1e-6 omega^2."""
    groups: list[list[int]] = []
    for index, value in enumerate(eigenvalues):
        frequency, last = np.sqrt(max(value, 0.0)), groups[-1][-1] if groups else None
        if last is not None and frequency - np.sqrt(max(eigenvalues[last], 0.0)) <= (
            RESONANCE_TOLERANCE * frequency
        ):
            groups[-1].append(index)
        else:
            groups.append([index])
    undamped = []
    for group in groups:
        basis = shapes[:, group]
        least = np.linalg.eigvalsh(basis.T @ damping @ basis)[0]
        if least <= RESONANCE_TOLERANCE * abs(eigenvalues[group[0]]):
            undamped.append(tuple(group))
    return undamped


def loss_factor_warnings(loss_factor: float | None) -> list[str]:
    """A loss factor above 1 but within its domain, as the file's is warned of."""
    if loss_factor is None or not 1 < loss_factor <= limits.LOSS_FACTOR.upper:
        return []
    return [f"--loss-factor: {loss_factor:g} is unusually high for rubber (0.05-0.3)"]


def _damped(problem: Problem, loss_factor: float | None) -> tuple[Problem, str]:
    if loss_factor is None:
        return problem, damping_note(problem)
    refused = limits.LOSS_FACTOR.problem(loss_factor)  # NaN lies in no domain
    if refused:
        raise InputError([f"loss_factor: {refused}"])
    if loss_factor == 0:
        return problem, damping_note(problem, "--loss-factor above 0") + (
            "; --loss-factor 0 damps nothing"
        )

    # An element damped by its table or fluid keeps that damping, and a table's own loss
    # curve is the only damping of its axes (the element's loss factor would damp nothing).
    def takes(element) -> bool:
        return not _is_damped(element) and element.dynamic is None

    def damped(element):
        return replace(element, loss_factor=loss_factor) if takes(element) else element

    taking = [e.name for e in problem.elements if takes(e)]
    tables = [e.name for e in problem.elements if not _is_damped(e) and e.dynamic is not None]
    left = f"; {', '.join(tables)} stay undamped (a table's loss curve is its damping)"
    left = left if tables else ""
    if not taking:
        return problem, damping_note(problem) + (
            f"; --loss-factor {loss_factor:g} changes nothing (no element without damping "
            f"takes it){left}"
        )
    mounts, rods = tuple(map(damped, problem.mounts)), tuple(map(damped, problem.rods))
    which = ", ".join(taking) if len(taking) < len(problem.elements) else "every element"
    note = f"structural damping, loss factor {loss_factor:g} assumed for {which}"
    given = len(problem.elements) - len(taking) - len(tables)
    if given:
        note += f" (the other {given} keep their own)"
    return replace(problem, mounts=mounts, rods=rods), note + left


def frequency_response(
    problem: Problem,
    excitation: str,
    variants: Iterable[str] | None = None,
    frequency_range: tuple[float, float] = (1.0, 50.0),
    points: int = 491,
    loss_factor: float | None = None,
    progress: Callable[[list], Iterable] | None = None,
) -> FrfStudy:
    chosen = named_excitation(problem, excitation)
    if not isinstance(chosen, Excitation):
        message = (
            f"excitation: '{excitation}' is a speed range; `mountopt isolation` takes it "
            "(frf applies the loads of a single-frequency excitation over a frequency range)"
        )
        raise InputError([message])
    limits.check_count("points", points, 2, limits.MAX_FRF_POINTS)
    names = named_variants(problem, variants)
    damped, note = _damped(problem, loss_factor)
    frequencies = np.linspace(*frequency_range, points)
    responses = [
        _variant_response(damped, name, problem.excitations[excitation], frequencies)
        for name in (progress or (lambda items: items))(names)
    ]
    return FrfStudy(problem.name, excitation, note, tuple(responses))


def _variant_response(problem: Problem, variant: str, excitation, frequencies: np.ndarray):
    system = build_system(problem, variant)
    try:
        q = frequency_responses(system, frequencies, load_vector(system, excitation))
    except np.linalg.LinAlgError:
        raise singular_response("frequency_range", variant, "a frequency of the range") from None
    bodies = {}
    for body in problem.body_names:
        amplitudes = np.zeros((len(frequencies), 6), complex)
        for k, direction in enumerate(DIRECTIONS):
            if (body, direction) in system.dofs:
                amplitudes[:, k] = q[:, system.dof_index(body, direction)]
        bodies[body] = amplitudes
    transmitted = {
        element.name: element_forces(element, q) for element in system.elements_at(frequencies)
    }
    resonances = tuple(on_resonance(system, frequencies))
    outside = tuple(modes_outside(system, frequencies))
    return FrequencyResponse(
        system.variant.name, frequencies, bodies, transmitted, resonances, outside
    )


def frf_rows(study: FrfStudy) -> tuple[list[str], list[list]]:
    """Amplitudes: CG translations in mm, rotations in mrad, forces in N."""
    first = study.responses[0]
    bodies = list(first.bodies)
    mounts = list(first.forces)
    header = ["variant", "frequency_hz"]
    header += [f"{b}.{d}_{'mm' if d in 'xyz' else 'mrad'}" for b in bodies for d in DIRECTIONS]
    header += [f"force.{m}_n" for m in mounts]
    rows = []
    for response in study.responses:
        for k, frequency in enumerate(response.frequencies_hz):
            row = [response.variant, frequency]
            for body in bodies:
                row += list(to_mm(np.abs(response.bodies[body][k])))  # mm and mrad alike
            row += [float(np.linalg.norm(response.forces[m][k])) for m in mounts]
            rows.append(row)
    return header, rows
