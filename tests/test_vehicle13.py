"""The 13-DOF vehicle and the clear_of constraint: the file against the hand-converted
NVHteam data and the quarter-car closed form, the other bodies' tracked modes in the NLP,
and a verified solve that keeps every engine mode clear of the wheel hop."""

from __future__ import annotations

import copy
from dataclasses import replace

import numpy as np
import pytest
from builders import implicit_jacobian, solve_nl
from conftest import ROOT

from mountopt import optimize
from mountopt.analysis.modal import analyse, mode_labels
from mountopt.analysis.tracked import analyse_design
from mountopt.criteria import ClearOf
from mountopt.errors import InputError
from mountopt.io.yaml import read_yaml
from mountopt.model import build_system
from mountopt.schema import load_problem, problem_from_document, write_design_values
from mountopt.solvers import Status

VEHICLE = ROOT / "problems" / "vehicle13.yaml"
WHEELS = ("wheel_fl.z", "wheel_rl.z")


@pytest.fixture(scope="module")
def vehicle():
    return load_problem(VEHICLE)


@pytest.fixture(scope="module")
def prepared(vehicle):
    return optimize.prepare(vehicle)


@pytest.fixture(scope="module")
def solution(prepared):
    return optimize.solve(prepared)


@pytest.mark.parametrize("variant", ["13dof", "6dof"])
def test_the_vehicle_is_nvhteams_hand_converted_model(vehicle, variant):
    hand = load_problem(ROOT / "problems" / "nvhteam_140kg_vehicle.yaml")
    np.testing.assert_allclose(
        analyse(build_system(vehicle, variant)).frequencies_hz,
        analyse(build_system(hand, variant)).frequencies_hz,
        rtol=1e-12,
    )


def test_the_wheel_hop_is_near_the_quarter_car_closed_form(vehicle):
    """f_hop = sqrt((ks + kt) / mu) / 2 pi for a wheel between its spring and its tyre."""
    result = analyse(build_system(vehicle, "13dof"))
    labels = mode_labels(result.energy, result.dof_labels, "engine")
    for wheel, (spring, tyre) in {
        "wheel_fl": ("spring_fl", "tyre_fl"),
        "wheel_rl": ("spring_rl", "tyre_rl"),
    }.items():
        mass = vehicle.body(wheel).mass
        stiffness = vehicle.mount(spring).stiffness[2] + vehicle.mount(tyre).stiffness[2]
        closed = np.sqrt(stiffness / mass) / (2 * np.pi)
        mode = list(labels).index(result.dof_labels.index(f"{wheel}.z"))
        assert result.frequencies_hz[mode] == pytest.approx(closed, rel=2e-3)


def test_the_wheel_modes_are_tracked_but_only_the_engines_are_banded(prepared):
    template, nlp = prepared.transcription.template, prepared.transcription.nlp
    names = template.variable_names
    tracking = prepared.tracking
    assert len(tracking) == 6 and tracking.others == WHEELS
    frequencies = template.variables["frequencies"]
    assert names[frequencies] == tuple(f"f[{d}]" for d in (*tracking.directions, *WHEELS))
    lower = nlp.lbx[frequencies]
    assert np.all(lower[:6] == 7.0) and np.all(np.isinf(lower[6:]))
    clear = [n for n in template.constraint_names if n.startswith("clear_of")]
    assert len(clear) == 12  # six engine modes against two wheel modes
    # the sides come from the start: rx (14.86 Hz) and ry (20.73) above the hop, the rest below
    sides = dict(zip(clear, nlp.parameter("clear_of.sides"), strict=True))
    above = {name.split("[")[1].split("|")[0] for name, side in sides.items() if side > 0}
    assert above == {"rx", "ry"} and set(sides.values()) == {-1.0, 1.0}


def test_the_wheel_frequency_derivatives_match_finite_differences(prepared):
    """The other slots' frequencies move with the design as the numeric analysis says."""
    space, system = prepared.space, prepared.system
    design = space.normalized(space.initial)

    def wheel_frequencies(nlp):
        return nlp.x[nlp.template.variables["frequencies"]][6:8]

    sensitivity = implicit_jacobian(prepared, design, wheel_frequencies)
    step = 1e-6
    for k in range(space.size):
        e = np.zeros(space.size)
        e[k] = step
        plus, minus = (
            analyse_design(
                system, space.parameters(d, system.parameters.nominal), prepared.tracking
            )
            for d in (design + e, design - e)
        )
        difference = [
            (plus.other(w).frequency_hz - minus.other(w).frequency_hz) / (2 * step) for w in WHEELS
        ]
        np.testing.assert_allclose(sensitivity[:, k], difference, atol=1e-5)


def test_the_solve_keeps_every_engine_mode_clear_of_the_wheel_hop(vehicle, solution):
    assert solution.status is Status.OPTIMAL, solution.message
    assert solution.optimal.decoupling < solution.initial.decoupling
    initial = {m.direction: m.frequency_hz for m in solution.initial.modes}
    hop = [m.frequency_hz for m in solution.initial.others]
    assert min(abs(initial["rx"] - h) for h in hop) < 2.0  # violated at the start
    # Re-analysis of the written file alone: every engine mode 2 Hz from each wheel's hop.
    text = write_design_values(VEHICLE.read_text(), solution.design, "optimized")
    written = problem_from_document(read_yaml(text, "optimized").values)
    result = analyse(build_system(written, "13dof"))
    labels = list(mode_labels(result.energy, result.dof_labels, "engine"))
    frequency = {result.dof_labels[row]: result.frequencies_hz[j] for j, row in enumerate(labels)}
    for direction in ("x", "y", "z", "rx", "ry", "rz"):
        for wheel in WHEELS:
            assert abs(frequency[f"engine.{direction}"] - frequency[wheel]) >= 2.0 - 1e-6
        assert 7.0 - 1e-6 <= frequency[f"engine.{direction}"] <= 18.0 + 1e-6
    check = next(c for c in solution.optimal.checks if c.key == ClearOf.key)
    assert check.violation == 0.0 and "wheel" in check.detail


def _with_clearance(vehicle_values, entry) -> dict:
    values = copy.deepcopy(vehicle_values)
    values["optimization"]["constraints"]["clear_of"] = [entry]
    return values


@pytest.mark.parametrize(
    ("entry", "message"),
    [
        (
            {"body": "engine", "direction": "z", "margin_hz": 2},
            "clear_of[0].body: 'engine' is the powertrain",
        ),
        (
            {"body": "wheel_fl", "direction": "x", "margin_hz": 2},
            "clear_of[0].direction: wheel_fl.x is not free",
        ),
        ({"body": "axle", "direction": "z", "margin_hz": 2}, "clear_of[0].body: unknown body"),
        ({"body": "wheel_fl", "direction": "z", "margin_hz": -1}, "clear_of[0].margin_hz"),
    ],
)
def test_a_bad_clearance_names_its_field(entry, message):
    values = read_yaml(VEHICLE.read_text(), str(VEHICLE)).values
    with pytest.raises(InputError) as error:
        problem_from_document(_with_clearance(values, entry), str(VEHICLE))
    assert any(message in m for m in error.value.messages), error.value.messages


def test_every_element_and_an_inclination_enter_the_exported_nl(tmp_path):
    """The vehicle with a torque rod, an attachment and a rotational stiffness added: its
    verified solve, and the exported .nl solved by IPOPT through CasADi's reader, agree."""
    from mountopt import export

    values = read_yaml(VEHICLE.read_text(), str(VEHICLE)).values
    mounts = values["mounts"]
    mounts[0]["attachment_stiffness"] = [400, 600, 500]
    mounts[2]["rotational_stiffness"] = [300, 200, 100]
    rod = {"ends": [[-700, 100, 300], [-300, 150, 250]], "stiffness": [300, 500]}
    mounts.append({"name": "rod", "connects": ["engine", "body"], "rod": rod})
    problem = problem_from_document(values, str(VEHICLE))
    solved = optimize.solve(optimize.prepare(problem))
    assert solved.status is Status.OPTIMAL, solved.message
    export.export_problem(problem, ("nl",), tmp_path, "v")
    objective, success = solve_nl(tmp_path / "v.nl")
    assert success and objective == pytest.approx(solved.objective, rel=1e-6)


def test_clear_of_is_checked_on_the_distance_whichever_side_a_mode_lies(prepared, monkeypatch):
    """The check is min |f_j - f_w| - margin over the engine modes j and the hops w (brute
    force on the analysis' frequencies), and a start on the other side changes nothing."""
    from dataclasses import replace as replaced

    from mountopt.criteria import ClearOf

    setup, criterion = prepared.setup, prepared.settings.criterion(ClearOf)
    analysis = setup.initial
    expected = min(
        abs(mode.frequency_hz - analysis.other(c.mode).frequency_hz) - c.margin_hz
        for c in criterion.clearances
        for mode in analysis.modes
    )
    assert criterion.check(analysis, setup).value == pytest.approx(expected, abs=1e-12)
    flipped = tuple(replaced(p, side=-p.side) for p in criterion.pairs(setup))
    monkeypatch.setattr(ClearOf, "pairs", lambda self, setup: flipped)
    assert criterion.check(analysis, setup).value == pytest.approx(expected, abs=1e-12)


def test_a_margin_past_the_band_is_named_with_the_start_frequency_of_the_other_mode(vehicle):
    """Each engine mode keeps its side of the wheel hop within one solve: with a 25 Hz margin
    and the band 7-18 Hz neither side has room, and the failed solve's message says why, from
    the start's wheel-hop frequency (the analysis, not the NLP)."""
    settings = vehicle.optimization
    wide = ClearOf(
        tuple(replace(c, margin_hz=25.0) for c in settings.criterion(ClearOf).clearances)
    )
    problem = replace(vehicle, optimization=settings.with_criterion(wide))
    prepared = optimize.prepare(problem)
    start = prepared.setup.at_start
    hop = start.other("wheel_fl.z").frequency_hz
    above = [m.direction for m in start.modes if m.frequency_hz >= hop]
    assert above and len(above) < len(start.modes)  # both sides have modes
    solution = optimize.solve(prepared)
    assert solution.status is not Status.OPTIMAL
    assert f"clear of wheel_fl.z by 25 Hz: that mode is at {hop:.4g} Hz" in solution.message
    assert f"({', '.join(above)}) would need {hop + 25:.4g} Hz or more" in solution.message


def test_the_files_margins_leave_room_on_each_side(prepared):
    assert prepared.settings.criterion(ClearOf).explain_at_start(prepared.setup) is None


def test_each_active_separation_names_the_pair_it_holds_one_hertz_apart(solution):
    """The active rows read `separation[k]`, the k-th neighbour pair of the start order, which
    nobody can place; each now names its modes, and those modes of the re-analysed optimum
    are the bound apart."""
    frequency = {m.direction: m.frequency_hz for m in solution.optimal.modes}
    rows = [a for a in solution.active if a.name.startswith("separation[")]
    assert len(rows) >= 2
    for row in rows:
        low, high = row.modes.split(" - ")
        assert frequency[high] - frequency[low] == pytest.approx(row.bound, abs=1e-6)
        assert row.label == f"{row.name} ({low} - {high})"
        assert row.to_json()["modes"] == row.modes
