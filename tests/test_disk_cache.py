"""The disk cache of built solvers: reused by a later process, cleared by clear_caches, safe
with a corrupt entry and with processes that build the same entry at once."""

from __future__ import annotations

import multiprocessing

import pytest

from mountopt import optimize, solvers
from mountopt.cache import DISK


@pytest.fixture
def folder(tmp_path, monkeypatch):
    monkeypatch.setenv("MOUNTOPT_CACHE_DIR", str(tmp_path))
    return tmp_path


def _entries(folder):
    return sorted(folder.rglob("*.casadi"))


def _full(oem):
    return optimize.prepare(oem, "ipopt", transcription="full")


def test_a_full_space_solver_is_saved_and_loaded_as_the_same_solver(oem, folder, monkeypatch):
    optimize.clear_caches()
    built = optimize.solve(_full(oem))
    assert len(_entries(folder)) == 1
    optimize.clear_caches(memory_only=True)  # a later process: memory empty, disk kept

    def no_build(*arguments, **options):
        raise AssertionError("built again instead of loaded")

    with monkeypatch.context() as patched:
        patched.setattr(solvers, "build", no_build)
        loaded = optimize.solve(_full(oem))
    assert loaded.status == built.status == "optimal"
    assert loaded.iterations == built.iterations
    assert loaded.optimal.decoupling == pytest.approx(built.optimal.decoupling, abs=1e-12)
    optimize.clear_caches()
    assert _entries(folder) == []


def test_the_reduced_transcription_builds_in_memory(oem, folder):
    optimize.clear_caches()
    assert optimize.solve(optimize.prepare(oem)).status == "optimal"
    assert _entries(folder) == []  # its Functions build faster than they load


def test_a_corrupt_entry_is_rebuilt(oem, folder):
    optimize.clear_caches()
    optimize.create_solver(_full(oem))
    (entry,) = _entries(folder)
    entry.write_bytes(b"not a casadi function")
    optimize.clear_caches(memory_only=True)
    assert optimize.solve(_full(oem)).status == "optimal"
    assert entry.read_bytes() != b"not a casadi function"


def _build_in_a_process(oem, queue):
    optimize.clear_caches(memory_only=True)
    queue.put(optimize.solve(_full(oem)).status)


def test_processes_that_build_the_same_entry_at_once_all_succeed(oem, folder):
    optimize.clear_caches()
    context = multiprocessing.get_context("fork")
    queue = context.Queue()
    workers = [context.Process(target=_build_in_a_process, args=(oem, queue)) for _ in range(3)]
    for worker in workers:
        worker.start()
    for worker in workers:
        worker.join(timeout=120)
    assert [queue.get(timeout=5) for _ in workers] == ["optimal"] * 3
    assert len(_entries(folder)) == 1 and not list(folder.rglob("*.part"))
    optimize.clear_caches(memory_only=True)
    assert optimize.solve(_full(oem)).status == "optimal"


def test_an_empty_folder_setting_turns_the_cache_off(oem, monkeypatch):
    monkeypatch.setenv("MOUNTOPT_CACHE_DIR", "")
    assert DISK.folder() is None
    optimize.clear_caches()
    assert optimize.solve(_full(oem)).status == "optimal"
