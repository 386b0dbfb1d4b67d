"""`mountopt export`: each format holds exactly the NLP that `mountopt solve` solves.

Every round trip is an independent reader or solver: SCIP's AMPL reader and its NLP heuristic,
CasADi's own `.nl` reader with IPOPT, a fresh Python process with nothing but CasADi (and
numpy, which CasADi imports), gcc on the generated C, and the real `mountopt modes` on a
design recovered through the sidecar.
"""

from __future__ import annotations

import ctypes
import glob
import json
import os
import shutil
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
from conftest import OEM, run_cli

from mountopt import export, instructions, optimize, schema
from mountopt.criteria import BodyResponse

STEM = "oem"
FILES = {
    "oem.nl",
    "oem.col",
    "oem.row",
    "oem_nlp.casadi",
    "oem_solver.casadi",
    "oem_casadi.json",
    "oem.c",
    "oem.h",
    "oem_data.h",
    "oem.map.json",
}
OBJECTIVE_TOLERANCE = 1e-6


@pytest.fixture(scope="module")
def prepared(oem):
    return optimize.prepare(oem, transcription="full")


@pytest.fixture(scope="module")
def solved(prepared):
    solution = optimize.solve(prepared)
    assert solution.status == "optimal", solution.message
    return solution


@pytest.fixture(scope="module")
def nlp(prepared):
    return export.prepared_nlp(prepared)


@pytest.fixture(scope="module")
def folder(oem, tmp_path_factory):
    out = tmp_path_factory.mktemp("export")
    export.export_problem(oem, export.FORMATS, out, STEM)
    return out


@pytest.fixture(scope="module")
def sidecar(folder):
    return json.loads((folder / f"{STEM}.map.json").read_text())


def _names(path: Path) -> list[str]:
    return path.read_text().splitlines()


def _nl_initial_point(path: Path) -> dict[int, float]:
    """The `x` segment of a text `.nl` file: the initial guess, by column."""
    lines = path.read_text().splitlines()
    start = next(k for k, line in enumerate(lines) if line.startswith("x"))
    count = int(lines[start][1:].split()[0])
    pairs = (lines[start + 1 + k].split() for k in range(count))
    return {int(column): float(value) for column, value in pairs}


def _design_gap(sidecar: dict, found: dict, expected: dict) -> float:
    """The largest difference between two designs, as a fraction of each variable's range."""
    assert set(found) == set(expected)
    entries = sidecar["design"]["variables"]
    gaps = []
    for group in sidecar["design"]["paths"]:
        a, b = np.atleast_1d(found[group["path"]]), np.atleast_1d(expected[group["path"]])
        spans = [entries[k]["upper"] - entries[k]["lower"] for k in group["indices"]]
        gaps += list(np.abs(a - b) / np.array(spans))
    return float(max(gaps))


def _in_memory(nlp: export.Nlp) -> ca.Function:
    return ca.Function("reference", [nlp.x, nlp.p], [nlp.f, nlp.g])


# --- the files ------------------------------------------------------------------------------


def test_cli_writes_every_file_named_after_the_stem_deterministically(folder, tmp_path):
    result = run_cli("export", OEM, "--format", "all", "--out", tmp_path, "--json")
    assert result.returncode == 0, result.stderr
    document = json.loads(result.stdout)
    assert {Path(f).name for f in document["files"]} == FILES
    assert {p.name for p in tmp_path.iterdir()} == FILES  # no temporary files left behind
    for name in FILES:  # the CLI's files and the fixture's, written in separate processes
        assert (tmp_path / name).read_bytes() == (folder / name).read_bytes(), name


def test_one_format_writes_its_files_and_the_sidecar(oem, tmp_path):
    written = export.export_problem(oem, ("nl",), tmp_path, "car-v2")
    assert [p.name for p in written] == ["car-v2.nl", "car-v2.col", "car-v2.row", "car-v2.map.json"]
    with pytest.raises(ValueError, match="unknown export format"):
        export.export_problem(oem, ("ampl",), tmp_path, "x")
    assert export.c_identifier("car-v2") == "car_v2"
    assert export.c_identifier("2door") == "nlp_2door"


def test_sidecar_maps_every_design_variable_to_its_path(sidecar, prepared, nlp):
    space = prepared.space
    assert sidecar["nlp"]["variables"] == 96 and sidecar["nlp"]["constraints"] == 83
    assert sidecar["variables"] == list(nlp.variable_names)
    entries = sidecar["design"]["variables"]
    assert [e["name"] for e in entries] == list(space.names)
    left_u = entries[space.names.index("mounts.left.stiffness.u")]
    assert left_u["path"] == "mounts.left.stiffness" and left_u["component"] == "u"
    assert left_u["lower"] == pytest.approx(28) and left_u["upper"] == pytest.approx(52)
    assert left_u["to_file"] == pytest.approx(1e-3)  # N/m -> N/mm
    design = export.design_from_solution(sidecar, nlp.x0)
    assert _design_gap(sidecar, design, space.by_path(space.initial)) < 1e-12


def test_design_from_solution_takes_values_by_name_and_clips(sidecar, solved, folder):
    by_name = dict(zip(sidecar["variables"], solved.x, strict=True))
    design = export.design_from_solution(folder / f"{STEM}.map.json", by_name)
    assert _design_gap(sidecar, design, solved.design) < 1e-12
    pushed = export.design_from_solution(sidecar, by_name | {"mounts.left.stiffness.u": 1.5})
    assert pushed["mounts.left.stiffness"][0] == pytest.approx(52)  # clipped to the upper bound
    with pytest.raises(ValueError, match=r"mounts\.left\.position\.x"):
        export.design_from_solution(sidecar, {"f[x]": 5.0})
    with pytest.raises(ValueError, match="expected 96 values"):
        export.design_from_solution(sidecar, np.zeros(3))


# --- AMPL .nl -------------------------------------------------------------------------------


def _import_nl(path: Path) -> ca.NlpBuilder:
    builder = ca.NlpBuilder()
    builder.import_nl(str(path), {"verbose": False})
    return builder


def _nl_functions(builder: ca.NlpBuilder) -> ca.Function:
    x = ca.vertcat(*builder.x)
    # CasADi's reader builds MX; as SX the Hessian and the solve are many times faster.
    return ca.Function("nl", [x], [builder.f, ca.vertcat(*builder.g)]).expand()


@pytest.mark.parametrize("weight", [0.0, 1.0], ids=["decoupling", "with_body_response"])
def test_nl_columns_and_rows_are_the_named_variables_and_constraints(oem, tmp_path, weight):
    """The .col/.row order is Pyomo's; by name, every bound, initial value, constraint side
    and constraint value at the initial point must be the NLP's. With F2 weighted the NLP
    has sqrt and the response residuals."""
    response = replace(oem.optimization.criterion(BodyResponse), weight=weight)
    problem = replace(oem, optimization=oem.optimization.with_criterion(response))
    nlp = export.prepared_nlp(optimize.prepare(problem, transcription="full"))
    export.export_problem(problem, ("nl",), tmp_path, STEM)
    columns, rows = _names(tmp_path / "oem.col"), _names(tmp_path / "oem.row")
    assert sorted(columns) == sorted(nlp.variable_names) and rows[-1] == export.OBJECTIVE_NAME
    assert sorted(rows[:-1]) == sorted(nlp.constraint_names)
    assert "\n#" not in (tmp_path / "oem.nl").read_text()  # no symbolic-label comments
    builder = _import_nl(tmp_path / "oem.nl")
    column = [nlp.variable_names.index(name) for name in columns]
    row = [nlp.constraint_names.index(name) for name in rows[:-1]]
    np.testing.assert_array_equal(builder.x_lb, nlp.lbx[column])
    np.testing.assert_array_equal(builder.x_ub, nlp.ubx[column])
    np.testing.assert_array_equal(builder.x_init, nlp.x0[column])
    initial = _nl_initial_point(tmp_path / "oem.nl")
    np.testing.assert_array_equal([initial[k] for k in range(len(columns))], nlp.x0[column])
    # Pyomo moves a constraint's constant term into its bounds (psi' M psi = 1 rather than
    # psi' M psi - 1 = 0): the same shift must turn each .nl row into the NLP's, bounds and all.
    lower, upper = np.array(builder.g_lb), np.array(builder.g_ub)
    has_lower, has_upper = np.isfinite(lower), np.isfinite(upper)
    np.testing.assert_array_equal(has_lower, np.isfinite(nlp.lbg[row]))
    np.testing.assert_array_equal(has_upper, np.isfinite(nlp.ubg[row]))
    shift = np.zeros(len(row))
    shift[has_lower] = nlp.lbg[row][has_lower] - lower[has_lower]
    only_upper = has_upper & ~has_lower
    shift[only_upper] = nlp.ubg[row][only_upper] - upper[only_upper]
    np.testing.assert_allclose(upper[has_upper] + shift[has_upper], nlp.ubg[row][has_upper])
    functions, reference = _nl_functions(builder), _in_memory(nlp)
    rng = np.random.default_rng(3)
    for x in (nlp.x0, nlp.x0 + rng.normal(scale=0.1, size=len(nlp.x0))):
        f_nl, g_nl = functions(x[column])
        f, g = reference(x, nlp.p0)
        assert float(f_nl) == pytest.approx(float(f), rel=1e-12)
        np.testing.assert_allclose(
            np.array(g_nl).ravel() + shift, np.array(g).ravel()[row], rtol=1e-10, atol=1e-12
        )


def test_nl_read_by_casadi_and_solved_by_ipopt_gives_the_optimum(folder, sidecar, solved):
    builder = _import_nl(folder / "oem.nl")
    functions = _nl_functions(builder)
    x = ca.SX.sym("x", functions.size1_in(0))
    f, g = functions(x)
    solver = ca.nlpsol(
        "nl",
        "ipopt",
        {"x": x, "f": f, "g": g},
        {"print_time": False, "ipopt": {"print_level": 0, "sb": "yes"}},
    )
    result = solver(
        x0=builder.x_init, lbx=builder.x_lb, ubx=builder.x_ub, lbg=builder.g_lb, ubg=builder.g_ub
    )
    assert solver.stats()["success"]
    assert float(result["f"]) == pytest.approx(solved.objective, rel=OBJECTIVE_TOLERANCE)
    values = dict(zip(_names(folder / "oem.col"), np.array(result["x"]).ravel(), strict=True))
    assert _design_gap(sidecar, export.design_from_solution(sidecar, values), solved.design) < 1e-5


# SCIP through PySCIPOpt. Its global search does not finish the root node of this nonconvex NLP
# in 30 s. Its NLP heuristic (subnlp) would take a start point from a checked solution only
# once it has set up its sub-SCIP, which it does on its first call, from the LP solution, and
# here it is not called again. So a heuristic of ours calls SCIPapplyHeurSubNlp, SCIP's C entry
# point of that heuristic, with the .nl's initial guess: SCIP presolves, builds its NLP from its
# own reading of the .nl and solves it with its Ipopt.


def _scip_library(pyscipopt) -> ctypes.CDLL:
    libraries = glob.glob(os.path.join(os.path.dirname(pyscipopt.__file__) + ".libs", "libscip*"))
    if not libraries:
        pytest.skip("this PySCIPOpt wheel does not bundle libscip")
    library = ctypes.CDLL(libraries[0])
    pointer = ctypes.c_void_p
    library.SCIPfindHeur.restype = pointer
    library.SCIPfindHeur.argtypes = [pointer, ctypes.c_char_p]
    library.SCIPfindVar.restype = pointer
    library.SCIPfindVar.argtypes = [pointer, ctypes.c_char_p]
    library.SCIPcreateSol.argtypes = [pointer, ctypes.POINTER(pointer), pointer]
    library.SCIPsetSolVal.argtypes = [pointer, pointer, pointer, ctypes.c_double]
    library.SCIPfreeSol.argtypes = [pointer, ctypes.POINTER(pointer)]
    library.SCIPapplyHeurSubNlp.argtypes = [
        pointer, pointer, ctypes.POINTER(ctypes.c_int), pointer, pointer
    ]  # fmt: skip
    return library


def _scip_solve(path: Path, start: dict[str, float], time_limit: float = 60.0):
    pyscipopt = pytest.importorskip("pyscipopt")
    library = _scip_library(pyscipopt)
    capsule = ctypes.pythonapi.PyCapsule_GetPointer
    capsule.restype, capsule.argtypes = ctypes.c_void_p, [ctypes.py_object, ctypes.c_char_p]

    class FromStart(pyscipopt.Heur):
        calls = 0

        def heurexec(self, heurtiming, nodeinfeasible):
            self.calls += 1
            if self.calls > 1:
                return {"result": pyscipopt.SCIP_RESULT.DIDNOTRUN}
            scip = capsule(self.model.to_ptr(False), b"scip")
            solution = ctypes.c_void_p()
            assert library.SCIPcreateSol(scip, ctypes.byref(solution), None) == 1
            for name, value in start.items():  # transformed variables are named t_<name>
                variable = library.SCIPfindVar(scip, f"t_{name}".encode())
                assert variable, name
                assert library.SCIPsetSolVal(scip, solution, variable, value) == 1
            result = ctypes.c_int(0)
            heuristic = library.SCIPfindHeur(scip, b"subnlp")
            code = library.SCIPapplyHeurSubNlp(
                scip, heuristic, ctypes.byref(result), solution, None
            )
            library.SCIPfreeSol(scip, ctypes.byref(solution))
            assert code == 1  # SCIP_OKAY
            return {"result": result.value}

    model = pyscipopt.Model()
    model.hideOutput()
    model.readProblem(str(path))  # SCIP's AMPL reader; it also reads the .col and .row names
    model.setParam("limits/time", time_limit)
    model.setParam("limits/solutions", 1)  # stop at the local optimum of the NLP heuristic
    model.includeHeur(
        FromStart(), "fromstart", "the .nl initial point", "S", priority=10**7, freq=0,
        timingmask=pyscipopt.SCIP_HEURTIMING.BEFORENODE,
    )  # fmt: skip
    model.optimize()
    assert model.getNSols() > 0, model.getStatus()
    best = model.getBestSol()
    return model, {v.name: model.getSolVal(best, v) for v in model.getVars()}


@pytest.fixture(scope="module")
def scip_solution(folder):
    columns = _names(folder / "oem.col")
    initial = _nl_initial_point(folder / "oem.nl")
    start = {columns[k]: value for k, value in initial.items()}
    return _scip_solve(folder / "oem.nl", start)


def test_nl_read_by_scip_gives_the_optimum(scip_solution, sidecar, solved, nlp):
    model, values = scip_solution
    assert {v.name for v in model.getVars()} >= set(nlp.variable_names)
    assert model.getObjVal() == pytest.approx(solved.objective, rel=OBJECTIVE_TOLERANCE)
    x = np.array([values[name] for name in nlp.variable_names])
    assert float(_in_memory(nlp)(x, nlp.p0)[0]) == pytest.approx(solved.objective, rel=1e-6)
    # mountopt's IPOPT stops 1e-6 of a range inside the bounds where SCIP's lands on them.
    assert _design_gap(sidecar, export.design_from_solution(sidecar, values), solved.design) < 1e-5


def test_design_recovered_from_scip_is_accepted_by_modes(scip_solution, sidecar, solved, tmp_path):
    _, values = scip_solution
    design = export.design_from_solution(sidecar, values)
    text = schema.write_design_values(OEM.read_text(), design, "the SCIP solution of oem.nl")
    problem_file = tmp_path / "from_scip.yaml"
    problem_file.write_text(text)
    result = run_cli("modes", problem_file, "--variant", sidecar["variant"], "--json")
    assert result.returncode == 0, result.stderr
    modes = {m["index"]: m for m in json.loads(result.stdout)["modes"]}
    for report in solved.optimal.modes:
        mode = modes[report.index + 1]
        rate = mode["energy"][f"{sidecar['powertrain']}.{report.direction}"]
        assert rate == pytest.approx(report.decoupling, abs=1e-6), report.direction
        assert mode["frequency_hz"] == pytest.approx(report.frequency_hz, rel=1e-6)


# --- CasADi files in a fresh process --------------------------------------------------------

FRESH_SCRIPT = """
import json, sys
import casadi as ca
assert "mountopt" not in sys.modules and "pyomo" not in sys.modules
folder = sys.argv[1]
data = json.load(open(folder + "/oem_casadi.json"))
def bound(values, infinity):
    return [infinity if v is None else v for v in values]
bounds = dict(lbx=bound(data["lbx"], -ca.inf), ubx=bound(data["ubx"], ca.inf),
              lbg=bound(data["lbg"], -ca.inf), ubg=bound(data["ubg"], ca.inf))
solver = ca.Function.load(folder + "/" + data["functions"]["solver"])
saved = solver(x0=data["x0"], p=data["p"], **bounds)
nlp = ca.Function.load(folder + "/" + data["functions"]["nlp"])
x, p = ca.SX.sym("x", data["n_x"]), ca.SX.sym("p", data["n_p"])
f, g = nlp(x, p)
rebuilt = ca.nlpsol("rebuilt", "ipopt", {"x": x, "p": p, "f": f, "g": g},
                    {"print_time": False, "ipopt": {"print_level": 0, "sb": "yes"}})
again = rebuilt(x0=data["x0"], p=data["p"], **bounds)
print(json.dumps({"saved": {"f": float(saved["f"]), "x": saved["x"].elements(),
                            "success": solver.stats()["success"]},
                  "rebuilt": {"f": float(again["f"]), "x": again["x"].elements(),
                              "success": rebuilt.stats()["success"]},
                  "modules": sorted(m for m in sys.modules if "." not in m)}))
"""


def test_casadi_files_solve_in_a_process_with_only_casadi(folder, sidecar, solved, tmp_path):
    """`python -I -S` with a path that holds casadi and numpy alone: no site-packages."""
    packages = Path(ca.__file__).resolve().parents[1]
    isolated = tmp_path / "path"
    isolated.mkdir()
    for name in ("casadi", "numpy", "numpy.libs"):
        if (packages / name).exists():
            (isolated / name).symlink_to(packages / name)
    script = f"import sys; sys.path.insert(0, {str(isolated)!r})\n" + FRESH_SCRIPT
    result = subprocess.run(
        [sys.executable, "-I", "-S", "-c", script, str(folder)],
        capture_output=True, text=True, timeout=120, cwd=tmp_path,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    document = json.loads(result.stdout.strip().splitlines()[-1])
    assert not {"mountopt", "pyomo", "scipy", "yaml"} & set(document["modules"])
    for run in ("saved", "rebuilt"):
        assert document[run]["success"], run
        assert document[run]["f"] == pytest.approx(solved.objective, rel=1e-9), run
        design = export.design_from_solution(sidecar, document[run]["x"])
        assert _design_gap(sidecar, design, solved.design) < 1e-9, run


# --- C code ---------------------------------------------------------------------------------

DATA_PROGRAM = r"""
#include <stdio.h>
#include "oem_data.h"
static void dump(const char *name, const double *values, int count) {
  printf("%s", name);
  for (int k = 0; k < count; ++k) printf(" %.17g", values[k]);
  printf("\n");
}
int main(void) {
  dump("lbx", oem_lbx, OEM_N_X); dump("ubx", oem_ubx, OEM_N_X); dump("x0", oem_x0, OEM_N_X);
  dump("lbg", oem_lbg, OEM_N_G); dump("ubg", oem_ubg, OEM_N_G);
  printf("names %s %s\n", oem_x_names[OEM_N_X - 1], oem_g_names[0]);
  return 0;
}
"""


@pytest.fixture(scope="module")
def compiled(folder, tmp_path_factory):
    """The generated source built as a shared object with -O2, and a program printing the data
    header; both with -Wall -Werror (CasADi's code has unused parameters, only -Wextra says)."""
    gcc = shutil.which("gcc")
    if gcc is None:
        pytest.skip("gcc is not installed")
    out = tmp_path_factory.mktemp("c")
    library, program = out / "liboem.so", out / "data"
    (out / "data.c").write_text(DATA_PROGRAM)
    flags = ["-O2", "-Wall", "-Werror"]
    builds = [
        [gcc, "-shared", "-fPIC", *flags, str(folder / "oem.c"), "-o", str(library)],
        [gcc, *flags, "-I", str(folder), str(out / "data.c"), "-o", str(program)],
    ]
    for command in builds:
        result = subprocess.run(command, capture_output=True, text=True, timeout=300)
        assert result.returncode == 0, result.stderr
    return library, program


@pytest.mark.slow
def test_compiled_functions_match_the_in_memory_ones(compiled, nlp):
    library, _ = compiled
    references = {f.name(): f for f in export.derivative_functions(nlp, STEM)}
    assert set(references) == {"oem_f", "oem_g", "oem_grad_f", "oem_jac_g", "oem_hess_l"}
    rng = np.random.default_rng(5)
    n_x, n_g = nlp.size
    for name, reference in references.items():
        external = ca.external(name, str(library))
        for k in range(reference.n_out()):
            assert external.sparsity_out(k) == reference.sparsity_out(k), name
        for _ in range(3):
            x = nlp.x0 + rng.normal(scale=0.1, size=n_x)
            arguments = [x, nlp.p0, rng.normal(), rng.normal(size=n_g)][: reference.n_in()]
            expected = reference.call(arguments)[0].nonzeros()
            found = external.call(arguments)[0].nonzeros()
            scale = max(1.0, np.max(np.abs(expected)))
            np.testing.assert_allclose(
                found, expected, rtol=1e-10, atol=1e-10 * scale, err_msg=name
            )


@pytest.mark.slow
def test_data_header_holds_the_bounds_and_the_initial_point(compiled, nlp):
    _, program = compiled
    result = subprocess.run([str(program)], capture_output=True, text=True, timeout=30, check=True)
    arrays = {}
    for line in result.stdout.splitlines():
        name, *values = line.split()
        arrays[name] = values
    for name in ("lbx", "ubx", "x0", "lbg", "ubg"):
        np.testing.assert_array_equal(np.array(arrays[name], float), getattr(nlp, name), name)
    assert arrays["names"] == [nlp.variable_names[-1], nlp.constraint_names[0]]


# --- operations -----------------------------------------------------------------------------


def test_every_pyomo_operation_evaluates_like_casadi():
    pyo = pytest.importorskip("pyomo.environ")
    x = ca.SX.sym("x", 2)
    a, b = x[0], x[1]
    expressions = {
        ca.OP_ADD: a + b, ca.OP_SUB: a - b, ca.OP_MUL: a * b, ca.OP_DIV: a / b, ca.OP_NEG: -a,
        ca.OP_SQ: a**2, ca.OP_TWICE: 2 * a, ca.OP_INV: 1 / a, ca.OP_POW: a**b,
        ca.OP_CONSTPOW: a**1.5, ca.OP_SQRT: ca.sqrt(a), ca.OP_EXP: ca.exp(a),
        ca.OP_LOG: ca.log(a), ca.OP_SIN: ca.sin(a), ca.OP_COS: ca.cos(a), ca.OP_TAN: ca.tan(a),
        ca.OP_ASIN: ca.asin(a), ca.OP_ACOS: ca.acos(a), ca.OP_ATAN: ca.atan(a),
        ca.OP_SINH: ca.sinh(a), ca.OP_COSH: ca.cosh(a), ca.OP_TANH: ca.tanh(a),
        ca.OP_FABS: ca.fabs(-a),
    }  # fmt: skip
    operations = export.pyomo_operations()
    assert set(operations) - {ca.OP_ASSIGN} == set(expressions)
    model = pyo.ConcreteModel()
    model.x = pyo.Var([0, 1])
    model.x[0].set_value(0.3)
    model.x[1].set_value(1.7)
    for opcode, expression in expressions.items():
        function = ca.Function("f", [x], [expression], {"live_variables": False})
        assert opcode in {op for op, *_ in instructions.instructions(function)}
        [[value]] = instructions.walk(function, [[model.x[0], model.x[1]]], operations)
        expected = float(function([0.3, 1.7]))
        name = instructions.OPERATION_NAMES[opcode]
        assert pyo.value(value) == pytest.approx(expected, rel=1e-14), name


def test_an_unsupported_operation_is_named(nlp):
    erf = replace(nlp, template=replace(nlp.template, f=nlp.f + ca.erf(nlp.x[0])))
    with pytest.raises(instructions.UnsupportedOperation, match=r"'erf'.*the \.nl export"):
        export.pyomo_model(erf)
