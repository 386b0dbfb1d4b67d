"""Each criterion's vectorized `batch_check` against its scalar `check`, design by design."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from mountopt.analysis.tracked import analyse_batch, analyse_design
from mountopt.criteria import Band, BodyResponse, Decoupling, Separation
from mountopt.optimize import prepare
from mountopt.synthetic import decoupling_problem

DESIGNS = 40


def _random_designs(prepared, seed: int) -> np.ndarray:
    return np.random.default_rng(seed).uniform(0.0, 1.0, (DESIGNS, prepared.space.size))


def _parameters(prepared, designs: np.ndarray) -> np.ndarray:
    nominal = prepared.system.parameters.nominal
    return np.array([prepared.space.parameters(x, nominal) for x in designs])


@pytest.fixture(scope="module", params=["oem", "random 18 DOF"])
def batch_and_scalars(request, oem):
    problem = oem if request.param == "oem" else decoupling_problem(5, n_bodies=3, wide=True)
    prepared = prepare(problem)
    parameters = _parameters(prepared, _random_designs(prepared, seed=11))
    batch = analyse_batch(prepared.system, parameters, prepared.tracking)
    scalars = [analyse_design(prepared.system, p, prepared.tracking) for p in parameters]
    return prepared, batch, scalars


def test_the_batch_tracks_the_same_modes_as_the_scalar_analysis(batch_and_scalars):
    _, batch, scalars = batch_and_scalars
    np.testing.assert_allclose(
        batch.frequencies_hz, [a.frequencies_hz for a in scalars], rtol=1e-10
    )
    np.testing.assert_allclose(batch.rates, [a.rates for a in scalars], atol=1e-10)


def _orders(prepared, batch):
    """The setup's own start order, and two others: the first design's and a reversed one."""
    start = prepared.setup.start_order
    return [start, tuple(int(j) for j in batch.orders[0]), tuple(reversed(start))]


@pytest.mark.parametrize("kind", [Band, Separation, Decoupling])
def test_batch_check_equals_check_at_every_design(batch_and_scalars, kind):
    prepared, batch, scalars = batch_and_scalars
    criterion = prepared.settings.criterion(kind)
    assert criterion is not None
    for order in _orders(prepared, batch):
        setup = replace(prepared.setup, start_order=order)
        checked = criterion.batch_check(batch, setup)
        expected = [criterion.check(a, setup) for a in scalars]
        assert checked.key == criterion.key and checked.section is criterion.section
        np.testing.assert_allclose(checked.value, [c.value for c in expected], atol=1e-9)
        np.testing.assert_allclose(checked.violation, [c.violation for c in expected], atol=1e-9)
        assert np.array_equal(checked.holds(1e-6), [c.violation <= 1e-6 for c in expected])


def test_random_wide_designs_both_meet_and_violate_the_constraints(batch_and_scalars):
    """The comparison above means something only if both outcomes occur: for the file's
    band and separation, or else for a separation raised to the designs' median gap."""
    prepared, batch, scalars = batch_and_scalars
    setup = prepared.setup
    criterion = prepared.settings.criterion(Separation)
    separation = criterion.batch_check(batch, setup)
    band = prepared.settings.criterion(Band).batch_check(batch, setup)
    holds = separation.holds() & band.holds()
    if 0 < holds.sum() < len(batch):
        return
    stricter = replace(criterion, min_hz=criterion.min_hz + float(np.median(separation.value)))
    checked = stricter.batch_check(batch, setup)
    assert 0 < checked.holds().sum() < len(batch)
    expected = [stricter.check(a, setup).violation <= 1e-6 for a in scalars]
    assert np.array_equal(checked.holds(1e-6), expected)


def test_the_body_response_has_no_batch_form(oem):
    prepared = prepare(oem)
    response = prepared.settings.criterion(BodyResponse)
    batch = analyse_batch(
        prepared.system, _parameters(prepared, _random_designs(prepared, 1)), prepared.tracking
    )
    assert response.batch_check(batch, prepared.setup) is None


def test_a_separation_without_pairs_holds_everywhere(oem):
    prepared = prepare(oem)
    setup = replace(prepared.setup, start_order=(0,))
    batch = analyse_batch(
        prepared.system, _parameters(prepared, _random_designs(prepared, 2)), prepared.tracking
    )
    checked = Separation(1.0).batch_check(batch, setup)
    assert np.all(np.isnan(checked.value)) and not np.any(checked.violation)
