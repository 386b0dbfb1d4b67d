"""The vectorized checks of the per-mode, static and TRA criteria against their scalar ones,
design by design, on random designs of oem.yaml with those criteria in force (and designs
that both meet and break each, so that the comparison means something)."""

from __future__ import annotations

import numpy as np
import pytest
from builders import edited_oem

from mountopt.analysis.tracked import analyse_batch, analyse_design
from mountopt.criteria import (
    FrequencyWindows,
    MinDecoupling,
    StaticLimits,
    TraAngle,
    TraOffset,
)
from mountopt.optimize import prepare
from mountopt.schema import problem_from_document

DESIGNS = 30


def _with_constraints(document: dict) -> None:
    document["optimization"]["constraints"].update(
        {
            "frequency_windows_hz": {"rz": [11, 14], "x": [5, 6.5]},
            "min_decoupling": {"default": 0.6, "rz": 0.9},
            "static_limits": True,
            "tra_angle_deg": 4,
            "tra_offset_mm": 70,
        }
    )
    # The engine mounts limited loosely enough that some designs pass (the bushings carry
    # the car body's weight, as the suspension does, and are not limited).
    mounts = ("left", "right", "rear")
    document["limits"] = {
        "deflection_mm": {mount: [40, 40, 40] for mount in mounts},
        "force_n": {mount: [3500, 3500, 3500] for mount in mounts},
    }
    # and one case with its own deflection limits (looser, the rear mount's unlimited), its
    # force limits the top level's: the batch must read each case's own
    document["load_cases"]["wot_first"]["limits"] = {
        "deflection_mm": {"left": [50, 50, 50], "right": [50, 50, 50]}
    }


@pytest.fixture(scope="module")
def checked():
    import yaml

    problem = problem_from_document(yaml.safe_load(edited_oem(_with_constraints)))
    prepared = prepare(problem)
    rng = np.random.default_rng(5)
    nominal = prepared.system.parameters.nominal
    designs = rng.uniform(0.0, 1.0, (DESIGNS, prepared.space.size))
    parameters = np.array([prepared.space.parameters(x, nominal) for x in designs])
    batch = analyse_batch(prepared.system, parameters, prepared.tracking)
    scalars = [analyse_design(prepared.system, p, prepared.tracking) for p in parameters]
    return prepared, batch, scalars


@pytest.mark.parametrize(
    "kind", [FrequencyWindows, MinDecoupling, StaticLimits, TraAngle, TraOffset]
)
def test_batch_check_equals_check_at_every_design(checked, kind):
    prepared, batch, scalars = checked
    criterion = prepared.settings.criterion(kind)
    result = criterion.batch_check(batch, prepared.setup)
    expected = [criterion.check(a, prepared.setup) for a in scalars]
    assert result.key == criterion.key and result.section is criterion.section
    np.testing.assert_allclose(result.value, [c.value for c in expected], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(result.violation, [c.violation for c in expected], atol=1e-9)
    holds = result.holds(1e-6)
    assert 0 < holds.sum() < len(batch), f"{kind.__name__}: every design alike"


def test_a_batch_with_positions_toleranced_gives_the_scalar_statics(checked):
    """Rows that differ in the mount positions too (the local maps change): the static
    quantities of the batch are those of each design."""
    prepared, _, _ = checked
    system = prepared.system
    rng = np.random.default_rng(9)
    parameters = np.tile(system.parameters.nominal, (5, 1))
    index = system.parameters.index("mounts.left.position.z")
    parameters[:, index] += rng.uniform(-0.01, 0.01, 5)
    batch = analyse_batch(system, parameters, prepared.tracking)
    for s, p in enumerate(parameters):
        maps, local = system.local_deflections(p)
        np.testing.assert_allclose(batch.statics.local_maps[s], maps, atol=1e-12)
        np.testing.assert_allclose(batch.statics.static_local[s], local)
        np.testing.assert_allclose(
            batch.statics.static_stiffness[s], system.matrices(p).static_stiffness, rtol=1e-12
        )


def test_separation_is_judged_by_the_frequencies_whichever_mode_is_which(checked):
    """Without `mode_order` the separation of a design is its two closest tracked modes'
    gap less the minimum (brute force over every pair), whatever the labels, so a design
    whose frequency order differs from the start's is not charged for the relabelling."""
    from mountopt.criteria import Separation

    prepared, batch, scalars = checked
    criterion = prepared.settings.criterion(Separation)
    result = criterion.batch_check(batch, prepared.setup)
    frequencies = batch.frequencies_hz
    gaps = np.abs(frequencies[:, :, None] - frequencies[:, None, :])
    gaps[:, np.arange(gaps.shape[1]), np.arange(gaps.shape[1])] = np.inf
    closest = gaps.reshape(len(batch), -1).min(axis=1)
    np.testing.assert_allclose(result.value, closest - criterion.min_hz, atol=1e-12)
    np.testing.assert_allclose(
        [criterion.check(a, prepared.setup).value for a in scalars], result.value, atol=1e-12
    )
    start = np.array(prepared.setup.start_order)
    reordered = [not np.array_equal(np.argsort(f, kind="stable"), start) for f in frequencies]
    assert any(reordered), "no design in another order: the test would prove nothing"


def test_a_batch_of_a_problem_with_rods_gives_the_scalar_statics(oem):
    """The maps hold three rows per element, mounts and then rods: a problem with rods (one
    per body, `builders.with_elements`) batches like its one-by-one statics."""
    from builders import with_elements

    from mountopt.analysis.static import batch_statics
    from mountopt.model import build_system

    system = build_system(with_elements(oem, np.random.default_rng(3)), "12dof")
    assert system.problem.rods, "no rods: the test would prove nothing"
    rng = np.random.default_rng(4)
    parameters = system.parameters.nominal * rng.uniform(0.9, 1.1, (4, len(system.parameters)))
    batch = batch_statics(system, parameters)
    for s, p in enumerate(parameters):
        maps, local = system.local_deflections(p)
        np.testing.assert_allclose(batch.local_maps[s], maps, atol=1e-12)
        np.testing.assert_allclose(batch.static_local[s], local, rtol=1e-12)
