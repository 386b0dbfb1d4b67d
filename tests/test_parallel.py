"""The batch studies on a dask.distributed cluster give the numbers of a run in this process:
the Monte Carlo and corners, the search's screening and starts, Sobol indices, sweeps."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
import yaml
from conftest import ROOT, run_cli
from test_robustness import single_dof

from mountopt import optimize
from mountopt.errors import InputError
from mountopt.optimize.multistart import screen
from mountopt.parallel import DaskExecutor, InProcess, checked_address, executor, local_workers
from mountopt.problem import Tolerances
from mountopt.schema import load_problem, problem_from_document
from mountopt.studies.robustness import robustness
from mountopt.studies.sensitivity import sobol_sensitivity
from mountopt.studies.sweep import stiffness_sweep

distributed = pytest.importorskip("distributed")


@pytest.fixture(scope="module")
def cluster():
    """Two workers as threads of this process: a real scheduler, client and task graph,
    without the start-up of worker processes (the CLI test below starts those)."""
    with (
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None
        ) as local,
        distributed.Client(local) as client,
    ):
        yield DaskExecutor(client, "test cluster")


@pytest.fixture(scope="module")
def oem():
    return load_problem(ROOT / "problems" / "oem.yaml")


def test_the_monte_carlo_and_corners_are_the_same_on_the_cluster(cluster, oem):
    """Two chunks of samples, and every corner of the engine mounts' nine stiffnesses with
    positions too (2^12), on the nominal optimum."""
    optimum = load_problem(ROOT / "results" / "oem" / "optimized.yaml")
    mounts = ("left", "right", "rear")
    tolerances = Tolerances(
        tuple((0.1, 0.1, 0.1) if m.name in mounts else (0.0,) * 3 for m in oem.mounts),
        tuple((0.001, 0.0, 0.0) if m.name in mounts else (0.0,) * 3 for m in oem.mounts),
    )
    problem = replace(oem, tolerances=tolerances)
    here = robustness(problem, optimum, samples=20_000, seed=5, with_corners=True)
    there = robustness(
        problem, optimum, samples=20_000, seed=5, with_corners=True, executor=cluster
    )
    assert here.corners.samples == 2**12
    assert np.array_equal(here.frequencies_hz, there.frequencies_hz)
    assert np.array_equal(here.rates, there.rates)
    for a, b in ((here.monte_carlo, there.monte_carlo), (here.corners, there.corners)):
        assert a.pass_rate == b.pass_rate
        for x, y in zip(a.criteria, b.criteria, strict=True):
            assert x.pass_rate == y.pass_rate and x.worst.margin == y.worst.margin
            assert np.array_equal(x.worst.deviations, y.worst.deviations)
    assert here.modes == there.modes


def test_the_screening_is_the_same_on_the_cluster(cluster, oem):
    prepared = optimize.prepare(oem)
    here, there = screen(prepared, 3000, 1), screen(prepared, 3000, 1, cluster)
    for name in ("designs", "orders", "objective", "violation"):
        assert np.array_equal(getattr(here, name), getattr(there, name)), name


def test_the_search_is_the_same_on_the_cluster(cluster, oem):
    from mountopt.problem import SearchSettings

    settings = SearchSettings(screen=2048, starts=3, hits=2)
    here = optimize.search(oem, settings)
    there = optimize.search(oem, settings, executor=cluster)
    assert here.search.to_json() == there.search.to_json()
    assert np.array_equal(here.design_values, there.design_values)


def test_the_starts_run_on_the_cluster_and_the_search_is_unchanged(cluster, oem, monkeypatch):
    """Starts solved ahead on the workers, refinements between them, no early stop: every
    start's result as in this process, and each start solved on the cluster exactly once."""
    from mountopt.optimize import multistart
    from mountopt.problem import SearchSettings

    settings = SearchSettings(screen=1024, starts=7, hits=0)
    here = optimize.search(oem, settings)
    batches = []
    solve_ahead = multistart._solve_ahead

    def recorded(executor, start, k, design, queue):
        ahead = solve_ahead(executor, start, k, design, queue)
        batches.append(sorted(ahead))
        return ahead

    monkeypatch.setattr(multistart, "_solve_ahead", recorded)
    there = optimize.search(oem, settings, executor=cluster)
    assert here.search.to_json() == there.search.to_json()
    assert np.array_equal(here.design_values, there.design_values)
    refinements = {k for k in range(7) if k % multistart.REFINE_EVERY == 3}
    solved = [k for batch in batches for k in batch]
    assert len(solved) == len(set(solved)) and not refinements & set(solved)
    assert max(len(b) for b in batches) == 2  # both workers busy


def test_sobol_and_the_sweep_are_the_same_on_the_cluster(cluster, oem):
    here = sobol_sensitivity(oem, "6dof", samples=256, seed=2)
    there = sobol_sensitivity(oem, "6dof", samples=256, seed=2, executor=cluster)
    for key in here.total:
        assert np.array_equal(here.total[key], there.total[key])
        assert np.array_equal(here.first_order[key], there.first_order[key])
    swept = stiffness_sweep(oem, "6dof", (0.5, 2.0))
    again = stiffness_sweep(oem, "6dof", (0.5, 2.0), executor=cluster)
    for a, b in zip(swept.cases, again.cases, strict=True):
        assert np.array_equal(a.frequencies_hz, b.frequencies_hz) and np.array_equal(a.mac, b.mac)


def test_in_process_is_the_default_and_names_are_checked():
    with executor(None) as runner:
        assert isinstance(runner, InProcess) and runner.map(abs, [-1, 2]) == [1, 2]
    assert local_workers("local:3") == 3 and local_workers("tcp://host:8786") is None
    for bad in ("local:0", "local:x"):
        with pytest.raises(InputError, match="scheduler: expected local:N"):
            local_workers(bad)
    for bad in ("garbage", "tcp://host", "host:port"):  # before any cluster starts
        with pytest.raises(InputError, match="scheduler: expected local:N or a scheduler's"):
            checked_address(bad)
    assert checked_address("tcp://host:8786") == "tcp://host:8786"


def test_a_bad_address_exits_2_naming_the_flag(tmp_path):
    path = tmp_path / "one.yaml"
    path.write_text(yaml.safe_dump(single_dof((4.9, 5.2))))
    for command in ("robustness", "solve"):
        done = run_cli(command, path, "--scheduler", "garbage", "--out", tmp_path / command)
        assert done.returncode == 2 and "Traceback" not in done.stderr, done.stderr
        assert "--scheduler: expected local:N" in done.stderr
        assert not (tmp_path / command).exists()


def test_the_command_on_local_worker_processes_prints_the_same_json(tmp_path):
    path = tmp_path / "one.yaml"
    path.write_text(yaml.safe_dump(single_dof((4.9, 5.2))))
    problem_from_document(single_dof((4.9, 5.2)))  # the file is valid
    arguments = ("robustness", path, "--samples", "40000", "--json")
    here = run_cli(*arguments, "--out", tmp_path / "here")
    there = run_cli(*arguments, "--scheduler", "local:2", "--out", tmp_path / "there")
    assert here.returncode == 0 and there.returncode == 0, there.stderr
    assert json.loads(here.stdout) == json.loads(there.stdout)
    bad = run_cli(*arguments, "--scheduler", "local:0", "--out", tmp_path)
    assert bad.returncode == 2 and "--scheduler: expected local:N" in bad.stderr
