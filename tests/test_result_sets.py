"""Regression tests of issue 13, results and faults: a result set is replaced at once, for
readers, for a killed run and for two runs at a time; a full disk leaves the old set and exits
3; the solver child dies with its parent."""

from __future__ import annotations

import contextlib
import errno
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import MOUNTOPT, OEM
from hardening import invoke, oem_text, write

from mountopt.output import plots
from mountopt.output.resultset import STAGE_MARK, ResultSet, result_set

SET = ("a.json", "b.md", "c.csv", "sub/d.txt")


def _write_set(folder: Path, version: int, pause_s: float = 0.0) -> None:
    with result_set(folder) as results:
        for name in SET:
            path = results.stage / name
            path.parent.mkdir(exist_ok=True)
            path.write_text(f"{version}\n")
            time.sleep(pause_s)


def _versions(folder: Path) -> set[str]:
    """The versions of the set's files, read through one handle on the folder (a reader
    that opens the folder once); empty if the folder went away meanwhile."""
    try:
        handle = os.open(folder, os.O_RDONLY | os.O_DIRECTORY)
    except FileNotFoundError:
        return set()
    try:
        found = set()
        for name in SET:
            with (
                contextlib.suppress(FileNotFoundError, NotADirectoryError),
                open(name, opener=lambda path, flags: os.open(path, flags, dir_fd=handle)) as f,
            ):
                found.add(f.read())
        return found
    finally:
        os.close(handle)


def _stages(parent: Path) -> list[Path]:
    return [p for p in parent.rglob("*") if STAGE_MARK in p.name]


def test_a_set_replaces_the_old_one_and_keeps_other_files(tmp_path):
    folder = tmp_path / "results"
    _write_set(folder, 1)
    (folder / "other.csv").write_text("kept\n")
    (folder / "nested").mkdir()
    (folder / "nested" / "deep.txt").write_text("kept too\n")
    _write_set(folder, 2)
    assert _versions(folder) == {"2\n"}
    assert (folder / "other.csv").read_text() == "kept\n"
    assert (folder / "nested" / "deep.txt").read_text() == "kept too\n"
    assert not _stages(tmp_path)


def test_a_failing_command_leaves_nothing(tmp_path):
    folder = tmp_path / "new" / "results"
    with pytest.raises(RuntimeError), result_set(folder) as results:
        (results.stage / "a.json").write_text("half")
        raise RuntimeError("the work failed")
    assert not (tmp_path / "new").exists()


def _slow_file_operations() -> None:
    """Each link and rename takes 2 ms: a commit that moves files one at a time then has
    windows that a kill finds (this test fails for it), where one swap has none."""
    for name in ("link", "replace", "rename"):
        fast = getattr(os, name)

        def slow(*args, fast=fast, **kwargs):
            time.sleep(0.002)
            return fast(*args, **kwargs)

        setattr(os, name, slow)


def test_a_killed_writer_leaves_the_old_set_or_the_new(tmp_path):
    """kill -9 at 30 moments during the writing and the commit: the folder holds one whole set
    every time, and the next commit removes the killed run's stage."""
    folder = tmp_path / "results"
    _write_set(folder, 0)
    outcomes = set()
    for trial in range(30):
        pid = os.fork()
        if pid == 0:  # pragma: no cover - the child
            try:
                _slow_file_operations()
                _write_set(folder, trial + 1, pause_s=0.002)
            finally:
                os._exit(0)
        time.sleep(0.001 * trial)
        os.kill(pid, signal.SIGKILL)
        os.waitpid(pid, 0)
        versions = _versions(folder)
        assert len(versions) == 1, versions
        outcomes.add("new" if versions == {f"{trial + 1}\n"} else "old")
        _write_set(folder, 0)  # the old set again, and the stale stage removed
        assert not _stages(tmp_path)
    assert outcomes == {"old", "new"}  # both moments were hit


def test_readers_never_see_a_mix_while_two_writers_alternate(tmp_path):
    folder = tmp_path / "results"
    _write_set(folder, 0)
    writers = []
    for first in (1, 1001):
        pid = os.fork()
        if pid == 0:  # pragma: no cover - the child
            try:
                for version in range(first, first + 40):
                    _write_set(folder, version)
            finally:
                os._exit(0)
        writers.append(pid)
    snapshots, running = 0, set(writers)
    while running:
        versions = _versions(folder)
        assert len(versions) <= 1, versions  # empty only while an old folder is removed
        snapshots += 1
        running = {pid for pid in running if os.waitpid(pid, os.WNOHANG) == (0, 0)}
    assert snapshots > 10
    assert _versions(folder) in ({"40\n"}, {"1040\n"})
    assert not _stages(tmp_path)


def _renamed_oem(tmp_path: Path, name: str) -> Path:
    text = oem_text().replace("name: OEM four-cylinder", f"name: {name} OEM four-cylinder", 1)
    return write(tmp_path, f"{name}.yaml", text)


def _solve_set(folder: Path) -> tuple[str, str]:
    """The problem names in solution.json and in optimized.yaml: one set has one name."""
    solution = json.loads((folder / "solution.json").read_text())["problem"]
    optimized = next(
        line
        for line in (folder / "optimized.yaml").read_text().splitlines()
        if line.startswith("name: ")
    )
    return solution, optimized.removeprefix("name: ")


def test_two_concurrent_solves_into_one_folder_do_not_mix(tmp_path):
    folder = tmp_path / "out"
    problems = [_renamed_oem(tmp_path, name) for name in ("first", "second")]
    runs = [
        subprocess.Popen(
            [str(MOUNTOPT), "solve", p, "--out", folder],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        for p in problems
    ]
    assert [run.wait(timeout=120) for run in runs] == [0, 0]
    solution, optimized = _solve_set(folder)
    assert solution == optimized and solution.split()[0] in ("first", "second")
    report = (folder / "report.md").read_text()
    assert solution in report
    assert not _stages(tmp_path)


def test_a_solve_killed_while_it_writes_leaves_the_old_set(tmp_path):
    """The fuzz run's case: kill -9 while the figures and files are written. Here the kill
    comes as soon as the stage appears, and again later, in two runs."""
    folder = tmp_path / "out"
    folder.mkdir()
    old = {name: f"old {name}\n" for name in ("solution.json", "report.md", "optimized.yaml")}
    for name, text in old.items():
        (folder / name).write_text(text)
    for delay in (0.0, 0.15):
        run = subprocess.Popen(
            [str(MOUNTOPT), "solve", OEM, "--out", folder],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        deadline = time.monotonic() + 60
        while not any(STAGE_MARK in p.name for p in tmp_path.iterdir()):
            assert run.poll() is None and time.monotonic() < deadline
            time.sleep(0.002)
        time.sleep(delay)
        run.kill()
        run.wait()
        texts = {name: (folder / name).read_text() for name in old}
        assert texts == old or not set(texts.values()) & set(old.values()), texts


def _fill(folder: Path) -> None:
    with contextlib.suppress(OSError), open(folder / "filler", "wb") as filler:
        while True:
            filler.write(b"\0" * 65536)


def test_a_full_disk_exits_3_and_leaves_the_old_set(tmp_path):
    disk = tmp_path / "disk"
    disk.mkdir()
    if (
        subprocess.run(
            ["mount", "-t", "tmpfs", "-o", "size=512k", "tmpfs", disk], capture_output=True
        ).returncode
        != 0
    ):
        pytest.skip("cannot mount a small file system here")
    try:
        folder = disk / "results"
        assert invoke("modes", OEM, "--out", folder).exit_code == 0
        before = {p.name: p.read_bytes() for p in folder.iterdir()}
        _fill(disk)
        (disk / "filler").write_bytes((disk / "filler").read_bytes()[:-20_000])  # room for a bit
        run = invoke("solve", OEM, "--out", folder, "--json")
        assert run.exit_code == 3, run.stderr
        assert (
            f"error: cannot write the results to {folder} (No space left on device)" in run.stderr
        )
        assert run.stdout == ""
        assert {p.name: p.read_bytes() for p in folder.iterdir()} == before
        assert not _stages(disk)
    finally:
        subprocess.run(["umount", disk], check=True)


def test_a_failed_write_exits_3_wherever_the_disk_is(tmp_path, monkeypatch):
    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    folder = tmp_path / "results"
    assert invoke("compare", OEM, "--out", folder).exit_code == 0
    before = {p.name: p.read_bytes() for p in folder.iterdir()}
    monkeypatch.setattr(plots, "write_atomic", full)
    run = invoke("compare", OEM, "--out", folder, "--json")
    assert run.exit_code == 3 and "(No space left on device); nothing was changed" in run.stderr
    assert {p.name: p.read_bytes() for p in folder.iterdir()} == before
    assert not _stages(tmp_path)


CHILD = """
import os, sys, time
from mountopt import solvers
from mountopt.output import plots

def work(path):
    open(path, "w").write(str(os.getpid()))
    while True:
        pass

def draw(path):
    return work(path)

if sys.argv[1] == "solver":
    solvers.isolated(work, sys.argv[2])
else:
    plots.draw_all([(draw, (sys.argv[2],)), (draw, (sys.argv[2] + "2",))])
"""


def _gone(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0]
    except FileNotFoundError:
        return True
    return state in ("Z", "X")  # dead; only its exit status is left for its new parent


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
@pytest.mark.parametrize("kind", ["solver", "figures"])
def test_a_forked_child_dies_with_its_killed_parent(tmp_path, kind):
    marker = tmp_path / "child.pid"
    parent = subprocess.Popen([sys.executable, "-c", CHILD, kind, str(marker)])
    deadline = time.monotonic() + 30
    while not marker.exists() or not marker.read_text():
        assert time.monotonic() < deadline
        time.sleep(0.01)
    child = int(marker.read_text())
    assert not _gone(child)
    parent.kill()
    parent.wait()
    deadline = time.monotonic() + 10
    while not _gone(child):
        assert time.monotonic() < deadline, "the child outlived its parent"
        time.sleep(0.01)


def test_a_killed_runs_stage_is_removed_by_the_next_run(tmp_path):
    folder = tmp_path / "results"
    stale = tmp_path / f".results{STAGE_MARK}999999999-dead"  # no such process
    stale.mkdir()
    (stale / "a.json").write_text("half")
    _write_set(folder, 1)
    assert not stale.exists()
    alive = ResultSet.open(folder)  # a stage of this (live) process is kept
    _write_set(folder, 2)
    assert alive.stage.exists()
    alive.discard()


def test_without_a_swap_the_folder_is_renamed_aside_and_a_kill_between_is_repaired(
    tmp_path, monkeypatch
):
    from mountopt.output import resultset

    monkeypatch.setattr(resultset, "_exchange", lambda first, second: False)  # not Linux
    folder = tmp_path / "results"
    _write_set(folder, 1)
    (folder / "other.csv").write_text("kept\n")
    _write_set(folder, 2)
    assert _versions(folder) == {"2\n"} and (folder / "other.csv").read_text() == "kept\n"
    aside = tmp_path / f".results{STAGE_MARK}999999999-dead-old"  # killed between the renames
    folder.rename(aside)
    _write_set(folder, 3)
    assert _versions(folder) == {"3\n"} and (folder / "other.csv").read_text() == "kept\n"
    assert not _stages(tmp_path)


def test_where_the_stage_cannot_lie_beside_the_folder_files_are_replaced_in_it(
    tmp_path, monkeypatch
):
    from mountopt.output import resultset

    monkeypatch.setattr(resultset, "_swappable", lambda folder: False)  # e.g. a mount point
    folder = tmp_path / "results"
    _write_set(folder, 1)
    (folder / "other.csv").write_text("kept\n")
    _write_set(folder, 2)
    assert _versions(folder) == {"2\n"} and (folder / "other.csv").read_text() == "kept\n"
    assert not _stages(tmp_path)


def test_a_symbolic_link_as_the_folder_is_followed_and_stays_a_link(tmp_path):
    target = tmp_path / "real"
    target.mkdir()
    (target / "other.csv").write_text("kept\n")
    link = tmp_path / "link"
    link.symlink_to(target)
    _write_set(link, 1)
    assert link.is_symlink() and os.readlink(link) == str(target)
    assert _versions(target) == {"1\n"} and (target / "other.csv").read_text() == "kept\n"
    _write_set(link, 2)
    assert _versions(target) == {"2\n"}
    assert not _stages(tmp_path)


def test_the_working_directory_as_the_folder_stays_the_same_directory(tmp_path, monkeypatch):
    """`--out .`: swapping the folder would leave the caller in a removed directory."""
    here = tmp_path / "here"
    here.mkdir()
    (here / "other.csv").write_text("kept\n")
    monkeypatch.chdir(here)
    before = os.stat(".").st_ino
    _write_set(Path("."), 1)
    assert os.stat(".").st_ino == before and os.stat(here).st_ino == before
    assert _versions(here) == {"1\n"} and (here / "other.csv").read_text() == "kept\n"
    assert not _stages(tmp_path)
