"""`benchmarks/bench.py --quick` runs and writes both result files.

Only that it works: no timing is asserted anywhere (the machine is shared and noisy).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "benchmarks" / "bench.py"
METHODS = {
    "mountopt",
    "mountopt_cached",
    "mountopt_reduced_ipopt",
    "mountopt_reduced_ipopt_cached",
    "mountopt_full_ipopt",
    "mountopt_full_ipopt_disk",
    "mountopt_full_ipopt_cached",
    "mountopt_full_sqpmethod",
    "mountopt_full_sqpmethod_cached",
    "analytic_peer",
    "slsqp_fd",
    "differential_evolution",
    "differential_evolution_vectorized",
}
TARGETS = {
    f"{reference}_vs_{baseline}"
    for reference in ("mountopt", "mountopt_cached")
    for baseline in ("slsqp_fd", "differential_evolution")
} | {
    "batch_throughput",
    "cold_vs_peer",
    "cached_vs_peer",
    "large_cold_vs_peer",
    "solve_process_vs_imports",
    "modes_process_vs_imports",
    "version_process",
}
SECTIONS = (
    "## Targets",
    "## 1. The same problem",
    "### Scaled against unscaled formulation",
    "## 2. Cost against problem size",
    "## Batch evaluation",
    "## Build-cost alternatives",
    "## Monte Carlo of the tolerances",
    "## 3. The global search",
    "## Start-up",
)


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("bench")
    done = subprocess.run(
        [sys.executable, str(BENCH), "--quick", "--out", str(out)],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    return out


@pytest.mark.slow
def test_the_quick_benchmark_writes_json_with_every_section(quick_run):
    document = json.loads((quick_run / "bench.json").read_text())
    assert document["mode"] == "quick"
    for key in (
        "machine",
        "same_problem",
        "scaled_vs_unscaled",
        "scaling",
        "batch",
        "build_alternatives",
        "search",
    ):
        assert key in document
    assert {"cpu", "cores", "python", "casadi", "numpy", "scipy", "ipopt"} <= set(
        document["machine"]
    )
    methods = document["same_problem"]["methods"]
    assert set(methods) == METHODS
    for result in methods.values():
        assert {"F1", "max_violation", "time", "evaluations", "ratios"} <= set(result)
        assert {"median", "minimum", "maximum", "runs"} <= set(result["time"])
    for name in ("mountopt", "mountopt_full_ipopt", "analytic_peer"):
        assert methods[name]["status"] in ("optimal", "success"), name
    assert methods["mountopt"]["transcription"] == "reduced"
    assert methods["mountopt_full_ipopt"]["transcription"] == "full"
    # Cold runs build their solver; cached ones reuse the one built for the other problem.
    for cold in ("mountopt", "mountopt_full_ipopt", "mountopt_full_ipopt_disk"):
        assert not methods[cold]["solver_reused"]
    assert methods["mountopt_cached"]["solver_reused"]
    assert methods["mountopt_full_ipopt_cached"]["solver_reused"]
    assert methods["mountopt_cached"]["status"] == "optimal"
    row = document["scaling"][0]
    assert {"dof", "mounts", "mountopt", "mountopt_cached", "analytic_peer", "slsqp_fd"} <= set(row)
    assert {"version", "solve_vs_imports", "modes_vs_imports", "libraries_vs_imports"} <= set(
        document["startup"]
    )
    modes = next(t for t in document["targets"] if t["name"] == "modes_process_vs_imports")
    assert "The floor:" in modes["note"]
    search = document["search"]
    assert {"problems", "rows", "summary", "oem"} <= set(search)
    assert {"default@all", "single@all", "starts_16@all", "evolution@all"} <= set(search["summary"])
    assert search["oem"]["status"] == "optimal"
    names = {t["name"] for t in document["targets"]}
    assert TARGETS | {"solve_process", "frf_process", "search_hit_rate", "monte_carlo"} == names
    carlo = document["monte_carlo"]
    assert carlo["in_process"]["samples"] == 20_000
    assert [run["workers"] for run in carlo["dask"]["runs"]] == [1, 2]
    assert all(run["same_as_in_process"] for run in carlo["dask"]["runs"])
    assert "growth" in document
    assert all(isinstance(t["met"], bool) for t in document["targets"])


@pytest.mark.slow
def test_the_quick_benchmark_writes_a_readable_table(quick_run):
    text = (quick_run / "bench.md").read_text()
    for heading in SECTIONS:
        assert heading in text
    assert "casadi" in text and "cores" in text
    document = json.loads((quick_run / "bench.json").read_text())
    targets = text.split("## Targets")[1].split("\n## ")[0]
    rows = [line for line in targets.splitlines() if line.startswith("| ") and "---" not in line]
    assert len(rows) == len(document["targets"]) + 1  # the header, then one row per target
    for row, target in zip(rows[1:], document["targets"], strict=True):
        status = row.split(" | ")[2].strip()
        assert status == ("met" if target["met"] else "**missed**"), row
