"""The thirteenth hostile-input hunt: names that YAML lets carry a line break or read as
booleans, reserved names, figures of one run (or exports of two stems) that would share a
file, numbers that a fixed format rounds to 0, mathtext in figure titles, --scheduler at
addresses where no scheduler works. Each defect's test failed before its fix; the last, a
hypothesis property of an excitation load's `at`, checks a rule that held."""

from __future__ import annotations

import json
import re
import socket
import tempfile
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest
import yaml
from builders import OEM_PATH, edited_oem
from hardening import Run, assert_input_error, invoke
from hypothesis import given, settings
from hypothesis import strategies as st

from mountopt import parallel
from mountopt.schema import load_problem
from mountopt.studies.frf import frequency_response


def _mount_named(name: str):
    def change(document):
        document["mounts"][3]["name"] = name  # left_front, which no other block names

    return change


def _renamed(old: str, new: str) -> str:
    """oem.yaml with its body `old` named `new`: the keys under `bodies`, `free` and `loads`,
    and every value that names it."""

    def rename(value, parent=None):
        if isinstance(value, dict):
            keyed = parent in ("bodies", "free", "loads")
            return {new if keyed and k == old else k: rename(v, k) for k, v in value.items()}
        if isinstance(value, list):
            return [rename(v, parent) for v in value]
        return new if value == old else value

    document = yaml.safe_load(OEM_PATH.read_text())
    return yaml.safe_dump(rename(document), sort_keys=False)


def test_a_name_that_ends_in_a_line_break_is_refused(tmp_path):
    """`name: "left\\n"` (a double-quoted YAML string, or a block scalar) passed the name rule,
    whose `$` matches before a final line break: files named `modes_12dof\\n.csv`, and every
    message that named the mount broken over two lines."""
    problem = tmp_path / "p.yaml"
    problem.write_text(edited_oem(_mount_named("left\n")))
    out = tmp_path / "out"
    run = invoke("modes", problem, "--out", out)
    assert_input_error(run, "mounts[3].name: expected a name of letters")
    assert not out.exists()


def test_a_variant_name_that_ends_in_a_line_break_is_refused(tmp_path):
    def change(document):
        document["variants"]["9dof\n"] = document["variants"].pop("9dof")
        del document["reference"]

    problem = tmp_path / "p.yaml"
    problem.write_text(edited_oem(change))
    out = tmp_path / "out"
    run = invoke("modes", problem, "--out", out)
    assert_input_error(run, "variants.'9dof\\n': expected a name of letters")
    assert not out.exists()


def test_a_design_path_that_ends_in_a_line_break_is_refused(tmp_path):
    """`path: "mounts.left.stiffness\\n"` was taken as mounts.left.stiffness: report.md's
    table of the variables broke each of its rows over two lines."""

    def change(document):
        document["optimization"]["variables"][3]["path"] = "mounts.left.stiffness\n"

    problem = tmp_path / "p.yaml"
    problem.write_text(edited_oem(change))
    run = invoke("check", problem)
    assert_input_error(run, "optimization.variables[3].path: unknown path")


def test_frf_of_a_body_named_forces_is_refused_before_its_figure_overwrites_the_forces(tmp_path):
    """The car body named `forces`: its response figure frf_forces.png and the element forces'
    were one file, the last drawn kept, and the output said 'wrote ..., frf_forces.png,
    frf_forces.png'. Refused, naming the body, nothing written."""
    problem = tmp_path / "p.yaml"
    problem.write_text(_renamed("body", "forces"))
    out = tmp_path / "out"
    run = invoke("frf", problem, "--excitation", "idle", "--points", "5", "--out", out)
    assert_input_error(run, "bodies.forces: ", "frf_forces.png")
    assert not out.exists()


@pytest.mark.parametrize("name", ["db", "forces"])
def test_isolation_of_a_powertrain_named_like_one_of_its_figures_is_refused(tmp_path, name):
    """The engine named `db`: isolation_<excitation>_db.png was both its CG response and the
    isolation in dB (one lost); `forces` the same with the element forces."""
    problem = tmp_path / "p.yaml"
    problem.write_text(_renamed("engine", name))
    out = tmp_path / "out"
    run = invoke(
        "isolation", problem, "--excitation", "idle_to_drive", "--points", "3", "--out", out
    )
    assert_input_error(run, f"bodies.{name}: ", f"isolation_idle_to_drive_{name}.png")
    assert not out.exists()


def test_a_body_named_forces_elsewhere_runs_frf_and_isolation(tmp_path):
    """The car body may be named `forces` for isolation (its figures are the powertrain's),
    and the engine `db` for frf."""
    out = tmp_path / "out"
    for name, text, command in (
        ("forces", _renamed("body", "forces"), ("isolation", "--excitation", "idle_to_drive")),
        ("db", _renamed("engine", "db"), ("frf", "--excitation", "idle")),
    ):
        problem = tmp_path / f"{name}.yaml"
        problem.write_text(text)
        run = invoke(command[0], problem, *command[1:], "--points", "3", "--out", out)
        assert run.exit_code == 0, run.stderr


def _cells(table: str, column: str) -> list[str]:
    """The cells of a text table's column, by its header (columns split on two blanks)."""
    lines = table.splitlines()
    start = next(k for k, line in enumerate(lines) if column in re.split(r"\s{2,}", line.strip()))
    index = re.split(r"\s{2,}", lines[start].strip()).index(column)
    rows = [re.split(r"\s{2,}", line.strip()) for line in lines[start + 2 :]]
    return [row[index] for row in rows if len(row) > index]


def test_frf_states_where_a_peak_below_1_hz_lies(tmp_path):
    """`--range 0.001:0.01` (frf takes 1e-3 Hz and up): the table's 'at (Hz)' read 0.00 and
    0.01 for peaks at 0.001 and 0.0055 Hz."""
    problem = tmp_path / "p.yaml"
    problem.write_text(edited_oem(lambda _: None))
    args = ("frf", problem, "--excitation", "idle", "--range", "0.001:0.01", "--points", "3")
    args += ("--variants", "6dof")  # one variant is enough: the rounding is what is tested
    table = invoke(*args, "--out", tmp_path / "a").stdout
    document = json.loads(invoke(*args, "--out", tmp_path / "b", "--json").stdout)
    shown = [float(cell) for cell in _cells(table, "at (Hz)")]
    exact = [p["frequency_hz"] for v in document["variants"] for p in v["peaks"].values()]
    assert len(shown) == len(exact) > 0
    assert set(exact) <= {0.001, 0.0055, 0.01}
    np.testing.assert_allclose(shown, exact, rtol=1e-3)


def test_isolation_states_the_frequency_and_speed_of_a_slow_excitation(tmp_path):
    """A single frequency of 0.001 Hz read '@ 0.00 Hz'; an order over 0.06-0.3 rpm '@ 0 rpm'."""

    def change(document):
        document["excitations"]["slow"] = {
            "frequency_hz": 0.001,
            "loads": {"engine": {"force": [0, 0, 100]}},
        }
        document["excitations"]["idle_to_drive"]["rpm"] = [0.06, 0.3]

    problem = tmp_path / "p.yaml"
    problem.write_text(edited_oem(change))
    out = ("--out", tmp_path / "out")
    single = invoke("isolation", problem, "--excitation", "slow", "--variants", "6dof", *out)
    assert single.exit_code == 0, single.stderr
    assert "@ 0.001 Hz" in single.stdout and "0.00 Hz" not in single.stdout
    order = invoke("isolation", problem, "--excitation", "idle_to_drive", "--points", "2", *out)
    assert order.exit_code == 0, order.stderr
    speeds = {float(s) for s in re.findall(r"@ ([0-9.e+-]+) rpm", order.stdout)}
    assert speeds and speeds <= {0.06, 0.3}, order.stdout


@pytest.mark.parametrize(
    ("old", "new", "shown"),
    [
        ("  curb:        {gravity", "  off:         {gravity", "'off'"),
        ("min_separation_hz: 1.0", "min_separation_hz: 1.0\n    static_limits: yes", "'yes'"),
        ("  solver: {options: {}}", "  solver: {options: {}}\n  frame: No", "'No'"),
    ],
)
def test_a_boolean_only_yaml_1_1_reads_is_refused_as_such(tmp_path, old, new, shown):
    """PyYAML reads `yes`, `no`, `on` and `off` as true and false (YAML 1.1); YAML 1.2 reads
    them as text. A load case named `off` read "load_cases[0]: expected a name ..., got
    False": the file says off. As the numbers only YAML 1.1 reads, they are refused by line."""
    text = OEM_PATH.read_text(encoding="utf-8")
    assert old in text
    problem = tmp_path / "p.yaml"
    problem.write_text(text.replace(old, new, 1), encoding="utf-8")
    run = invoke("check", problem)
    assert_input_error(run, f"{shown} is true/false only in YAML 1.1", "(line ")
    assert "got False" not in run.stderr and "got True" not in run.stderr


def test_true_false_and_quoted_yes_stay_what_they_are(tmp_path):
    text = OEM_PATH.read_text(encoding="utf-8").replace("  curb:   ", "  'off':  ", 1)
    problem = tmp_path / "p.yaml"
    problem.write_text(text, encoding="utf-8")
    run = invoke("static", problem, "--case", "off", "--variant", "6dof", "--out", tmp_path / "o")
    assert run.exit_code == 0, run.stderr
    assert "case off:" in run.stdout


MATHTEXT_NAME = r"OEM $x_$ and $\frac$, at $10 and $20"


@pytest.mark.parametrize(
    "command",
    [
        ("frf", "--excitation", "idle", "--points", "3"),
        ("isolation", "--excitation", "idle_to_drive", "--points", "3"),
        ("tra",),
        ("compare",),
        ("sweep", "--factors", "0.5,2", "--mounts", "left", "--directions", "w"),
        ("sensitivity",),
        ("robustness", "--samples", "4"),
        ("pareto", "--points", "2"),
        ("solve", "--local"),
    ],
    ids=lambda command: command[0],
)
def test_a_problem_name_with_dollar_signs_is_drawn_as_text(tmp_path, command):
    """matplotlib reads `$...$` in a title as mathtext: a name such as 'OEM $x_$' failed to
    parse (ParseSyntaxException, exit 3, nothing written), and '$10 and $20' set '10 and '
    in math italics. The titles are text."""

    def change(document):
        document["name"] = MATHTEXT_NAME

    problem = tmp_path / "p.yaml"
    problem.write_text(edited_oem(change))
    out = tmp_path / "out"
    run = invoke(command[0], problem, *command[1:], "--out", out)
    assert run.exit_code == 0, run.stderr
    assert "Exception" not in run.stderr
    assert all(p.stat().st_size > 0 for p in out.glob("*.png")) and any(out.glob("*.png"))


@pytest.mark.parametrize("order", [("a", "a_data"), ("a_data", "a")])
def test_exports_whose_files_would_overlap_are_refused(tmp_path, order):
    """`a.yaml` writes its data header a_data.h; `a_data.yaml` its header a_data.h: the second
    export into the folder replaced a file of the first (the C of a then compiled against the
    header of a_data, or a_data's against a's data), and a rerun of one deleted the other's.
    The second is refused, naming --out and the other stem, and writes nothing."""
    text = edited_oem(lambda _: None)
    first, second = (tmp_path / f"{stem}.yaml" for stem in order)
    for problem in (first, second):
        problem.write_text(text)
    out = tmp_path / "out"
    assert invoke("export", first, "--format", "c", "--out", out).exit_code == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    run = invoke("export", second, "--format", "c", "--out", out)
    assert_input_error(run, "--out: ", f"{order[0]}.map.json", "a_data.h")
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


def test_exports_of_distinct_stems_share_a_folder(tmp_path):
    out = tmp_path / "out"
    for stem in ("a", "a_v2", "b_data_x"):
        problem = tmp_path / f"{stem}.yaml"
        problem.write_text(edited_oem(lambda _: None))
        assert invoke("export", problem, "--format", "nl", "--out", out).exit_code == 0
    assert len(list(out.glob("*.map.json"))) == 3


HTTP_REPLY = b"HTTP/1.0 400 Bad Request\r\nContent-Type: text/html\r\n\r\n<html>bad</html>\n"


@contextmanager
def _server(reply: bytes | None) -> Iterator[str]:
    """A TCP server on this machine that is no dask scheduler: it answers every connection
    with `reply` (an HTTP server's), or accepts it and never answers (None)."""
    sock = socket.create_server(("127.0.0.1", 0))
    held = []

    def serve():
        while True:
            try:
                connection, _ = sock.accept()
            except OSError:
                return
            if reply is None:
                held.append(connection)
            else:
                connection.sendall(reply)
                connection.close()

    threading.Thread(target=serve, daemon=True).start()
    try:
        yield f"tcp://127.0.0.1:{sock.getsockname()[1]}"
    finally:
        sock.close()
        for connection in held:
            connection.close()


def _sweep_on(scheduler: str, folder: Path) -> Run:
    """`mountopt sweep --scheduler SCHEDULER` of oem, in a thread given 30 s: a hang fails."""
    problem = folder / "p.yaml"
    problem.write_text(edited_oem(lambda _: None))
    sweep = ("sweep", problem, "--factors", "0.5,2", "--mounts", "left", "--directions", "w")
    outcome: dict[str, Run] = {}
    worker = threading.Thread(
        target=lambda: outcome.update(
            run=invoke(*sweep, "--scheduler", scheduler, "--out", folder / "out")
        ),
        daemon=True,
    )
    worker.start()
    worker.join(30)
    assert not worker.is_alive(), "mountopt sweep --scheduler hung"
    assert not (folder / "out").exists()
    return outcome["run"]


@pytest.mark.parametrize("reply", [HTTP_REPLY, None], ids=["http", "silent"])
def test_a_scheduler_address_of_another_server_is_an_error_not_a_hang(tmp_path, monkeypatch, reply):
    """`--scheduler tcp://host:8787` (the dashboard's port, HTTP, beside the scheduler's 8786):
    distributed read the HTTP reply as a frame of 3 EiB (a MemoryError traceback), and waited
    forever on a server that accepts and never answers, past its own 20 s timeout."""
    monkeypatch.setattr(parallel, "CONNECT_SECONDS", 2.0, raising=False)
    with _server(reply) as address:
        run = _sweep_on(address, tmp_path)
    assert_input_error(run, f"--scheduler: {address}", "no dask scheduler")


def test_a_scheduler_without_workers_is_an_error_not_a_hang(tmp_path, monkeypatch):
    """`dask scheduler` started and no `dask worker` yet: every task waited forever, without
    a word."""
    distributed = pytest.importorskip("distributed")
    monkeypatch.setattr(parallel, "CONNECT_SECONDS", 2.0, raising=False)
    with distributed.LocalCluster(n_workers=0, processes=False, dashboard_address=None) as cluster:
        run = _sweep_on(cluster.scheduler_address, tmp_path)
        assert_input_error(run, f"--scheduler: {cluster.scheduler_address} has no worker")


def test_a_rerun_of_compare_that_draws_no_mode_shapes_leaves_none_of_the_old_set(tmp_path):
    """mode_shapes.png is drawn where a variant frees the whole powertrain. After a run on
    oem, a rerun on the same file with its variants cut to the engine's z, rx and ry wrote
    compare.md and compare.csv of the new variants beside the old run's mode_shapes.png."""

    def partial(document):
        document["variants"] = {"bounce": {"free": {"engine": ["z", "rx", "ry"]}}}
        for block in ("reference", "optimization", "tolerances"):
            del document[block]

    problem, out = tmp_path / "p.yaml", tmp_path / "out"
    problem.write_text(edited_oem(lambda _: None))
    assert invoke("compare", problem, "--out", out).exit_code == 0
    assert (out / "mode_shapes.png").exists()
    (out / "other.txt").write_text("not compare's")
    problem.write_text(edited_oem(partial))
    run = invoke("compare", problem, "--out", out)
    assert run.exit_code == 0, run.stderr
    assert sorted(p.name for p in out.iterdir()) == ["compare.csv", "compare.md", "other.txt"]


def test_a_mount_named_default_is_refused(tmp_path):
    """`limits` and `tolerances` read the key `default` as every mount not named: a mount
    named `default` could not be given its own limits there (`deflection_mm: {default: [1, 1,
    1]}` set every mount's), and nothing said so. The name is reserved, as `ground` is."""

    def change(document):
        document["mounts"][3]["name"] = "default"

    problem = tmp_path / "p.yaml"
    problem.write_text(edited_oem(change))
    run = invoke("check", problem)
    assert_input_error(run, "mounts[3].name: 'default' is reserved", "(line ")


def _frf_of_load(folder: Path, load: dict) -> np.ndarray:
    """oem's 12-DOF CG responses (every body, every direction) at 3 frequencies under `idle`
    with `load` on the engine."""

    def change(document):
        document["excitations"]["idle"]["loads"] = {"engine": load}
        del document["optimization"]  # its F2 refuses a load of zeros

    path = folder / "p.yaml"
    path.write_text(edited_oem(change))
    study = frequency_response(load_problem(path), "idle", ["12dof"], (3.0, 30.0), 3, 0.1)
    return np.stack([amplitudes for amplitudes in study.responses[0].bodies.values()])


ENGINE_CG_MM = np.array([1400.0, -20.0, 140.0])
components = st.floats(-1e3, 1e3, allow_nan=False)


@settings(max_examples=12, deadline=None, derandomize=True)
@given(
    force=st.tuples(components, components, components),
    moment=st.tuples(components, components, components),
    along=st.floats(-5.0, 5.0),
    off=st.tuples(components, components, components),
)
def test_an_excitation_load_at_a_point_is_its_force_there(force, moment, along, off):
    """A force acts along its line: moved along it (`at` = CG + t F) it gives the CG's
    response; anywhere else it adds (at - cg) x F, a moment written out by hand (mm to m)."""
    with tempfile.TemporaryDirectory() as folder:
        folder = Path(folder)
        f = np.array(force)
        at_cg = _frf_of_load(folder, {"force": list(force), "moment": list(moment)})
        on_line = ENGINE_CG_MM + along * f / max(np.linalg.norm(f), 1.0)
        moved = _frf_of_load(
            folder, {"force": list(force), "moment": list(moment), "at": on_line.tolist()}
        )
        scale = max(float(np.abs(at_cg).max()), 1e-300)
        np.testing.assert_allclose(moved, at_cg, rtol=0, atol=1e-9 * scale)
        point = ENGINE_CG_MM + np.array(off)
        arm = np.cross((point - ENGINE_CG_MM) * 1e-3, f)
        given_at = _frf_of_load(
            folder, {"force": list(force), "moment": list(moment), "at": point.tolist()}
        )
        by_hand = _frf_of_load(folder, {"force": list(force), "moment": (moment + arm).tolist()})
        scale = max(float(np.abs(by_hand).max()), 1e-300)
        np.testing.assert_allclose(given_at, by_hand, rtol=0, atol=1e-9 * scale)
