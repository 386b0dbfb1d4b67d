"""The decoupling NLP for other solvers: AMPL `.nl`, CasADi `Function.save` files and C code.

Every format holds exactly the NLP that `mountopt solve` solves: the same variables, bounds,
constraints, objective and initial point (`optimize.prepare`), with the problem's numbers
written in as constants.

- `nl`: the SX graph is walked instruction by instruction into a Pyomo model
  (`instructions.walk` with Pyomo operations), and Pyomo's NL writer writes `<stem>.nl`. It is
  written without symbolic labels, because CasADi's `.nl` reader rejects the comments Pyomo then
  adds; `<stem>.col` and `<stem>.row` are written here, in the order the writer reports (it puts
  nonlinear variables and constraints first, so its order is not the NLP's). Their names have
  no spaces, so that each line splits as one word: the reports' `band[x] + tolerance` is
  `band[x]+tolerance` there.
- `casadi`: `<stem>_nlp.casadi`, the Function `nlp(x, p) -> (f, g)`; `<stem>_solver.casadi`,
  the nlpsol Function of `mountopt solve` with its options; `<stem>_casadi.json`, bounds,
  initial point and names.
- `c`: `<stem>.c` and `<stem>.h` from CasADi's code generator (objective, constraints, their
  derivatives and the Lagrangian Hessian, with sparsity), and `<stem>_data.h` with the bounds
  and the initial point as static arrays.

Every export also writes `<stem>.map.json`, which maps the NLP variables back to the design
paths of the problem file; `design_from_solution` applies it.
"""

from __future__ import annotations

import io
import json
import math
import re
import tempfile
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from . import instructions, optimize, solvers
from .criteria import Section
from .output.files import to_json, write_atomic
from .problem import Problem, SolverSettings
from .schema import DESIGN_PATH
from .transcription.nlp import Nlp

FORMATS = ("nl", "casadi", "c")
OBJECTIVE_NAME = "objective"
MAP_FORMAT = "mountopt-export-map"


def prepared_nlp(prepared: optimize.Prepared) -> Nlp:
    """The NLP of a prepared optimization, with its numbers written in as constants and the
    initial point `mountopt solve` uses."""
    return prepared.transcription.nlp.folded()


# --- the map from NLP variables to design paths -------------------------------------------------


def design_map(prepared: optimize.Prepared, nlp: Nlp) -> dict[str, Any]:
    """The sidecar document: how NLP variables map to the problem file's design paths."""
    space = prepared.space
    entries, paths, index = [], [], 0
    for variable in space.variables:
        indices = []
        for k, parameter in enumerate(variable.parameters):
            match = DESIGN_PATH.match(parameter)
            entries.append(
                {
                    "index": index,
                    "name": nlp.variable_names[index],
                    "path": variable.path,
                    "component": match["part"] if match else None,
                    "lower": variable.lower[k] * variable.to_file,
                    "upper": variable.upper[k] * variable.to_file,
                    "initial": variable.initial[k] * variable.to_file,
                    "to_file": variable.to_file,
                }
            )
            indices.append(index)
            index += 1
        paths.append({"path": variable.path, "indices": indices, "scalar": variable.scalar})
    criteria = prepared.settings.criteria
    weights = {c.key: c.weight for c in criteria if c.section is Section.OBJECTIVE}
    return {
        "format": MAP_FORMAT,
        "version": 1,
        "problem": prepared.problem.name,
        "source": Path(prepared.problem.source).name if prepared.problem.source else "",
        "variant": prepared.system.variant.name,
        "powertrain": prepared.problem.powertrain,
        "nlp": {
            "variables": nlp.size[0],
            "constraints": nlp.size[1],
            "equalities": int(np.sum(nlp.lbg == nlp.ubg)),
            "parameters": nlp.p.numel(),
            "objective": "the sum of each objective criterion's w * value / value at the initial "
            "design (minimized)",
            "weights": weights,
            "tracked_directions": list(prepared.tracking.directions),
        },
        "design": {
            "formula": "value = lower + x[index] * (upper - lower), in the problem file's units",
            "clip": "x[index] is clipped to [0, 1] first, as mountopt solve does",
            "si": "SI value = value / to_file",
            "nl_columns": "a .nl solution lists the variables in the order of <stem>.col, not "
            "in the NLP order: pair its values with those names (match on 'name')",
            "variables": entries,
            "paths": paths,
        },
        "variables": list(nlp.variable_names),
        "constraints": list(nlp.constraint_names),
        "to_problem_file": "mountopt.export.design_from_solution(map, x) gives {path: value}; "
        "mountopt.schema.write_design_values(text, values, header) writes it into the problem "
        "file, which mountopt modes and mountopt solve then accept",
    }


def _load_map(sidecar: Mapping[str, Any] | str | Path) -> Mapping[str, Any]:
    if isinstance(sidecar, Mapping):
        document = sidecar
    else:
        document = json.loads(Path(sidecar).read_text(encoding="utf-8"))
    if document.get("format") != MAP_FORMAT:
        raise ValueError(f"not a {MAP_FORMAT} document")
    return document


def _nlp_vector(document: Mapping[str, Any], x: Sequence[float] | Mapping[str, float]) -> list:
    names = document["variables"]
    if isinstance(x, Mapping):
        missing = [e["name"] for e in document["design"]["variables"] if e["name"] not in x]
        if missing:
            raise ValueError(f"the solution has no value for {', '.join(missing)}")
        return [x.get(name, math.nan) for name in names]
    values = [float(v) for v in np.asarray(x, float).ravel()]
    if len(values) != len(names):
        raise ValueError(f"expected {len(names)} values (the NLP's variables), got {len(values)}")
    return values


def design_from_solution(
    sidecar: Mapping[str, Any] | str | Path, x: Sequence[float] | Mapping[str, float]
) -> dict[str, float | list[float]]:
    """The design of an NLP solution, in the problem file's units, by path.

    `sidecar` is the `<stem>.map.json` document or its path. `x` is the whole NLP vector in the
    NLP's order (CasADi's, `<stem>_casadi.json`'s), or values by variable name, e.g. a `.nl`
    solution paired with the names of `<stem>.col`. Each normalized design value is clipped to
    [0, 1], as `mountopt solve` does. The result goes to `schema.write_design_values`.
    """
    document = _load_map(sidecar)
    vector = _nlp_vector(document, x)
    entries = document["design"]["variables"]
    result: dict[str, float | list[float]] = {}
    for group in document["design"]["paths"]:
        chunk = []
        for index in group["indices"]:
            entry = entries[index]
            normalized = min(max(vector[entry["index"]], 0.0), 1.0)
            chunk.append(entry["lower"] + normalized * (entry["upper"] - entry["lower"]))
        result[group["path"]] = chunk[0] if group["scalar"] else chunk
    return result


# --- AMPL .nl through Pyomo ---------------------------------------------------------------------


def pyomo_operations() -> dict[int, Any]:
    """CasADi opcode -> Pyomo operation, for every operation the `.nl` export supports."""
    import pyomo.environ as pyo

    return {
        **instructions.ARITHMETIC,
        ca.OP_SQ: lambda a: a**2,  # one pow node instead of a duplicated subtree
        ca.OP_SQRT: pyo.sqrt,
        ca.OP_EXP: pyo.exp,
        ca.OP_LOG: pyo.log,
        ca.OP_SIN: pyo.sin,
        ca.OP_COS: pyo.cos,
        ca.OP_TAN: pyo.tan,
        ca.OP_ASIN: pyo.asin,
        ca.OP_ACOS: pyo.acos,
        ca.OP_ATAN: pyo.atan,
        ca.OP_SINH: pyo.sinh,
        ca.OP_COSH: pyo.cosh,
        ca.OP_TANH: pyo.tanh,
        ca.OP_FABS: abs,
    }


def _bound(value: float) -> float | None:
    return float(value) if np.isfinite(value) else None


def pyomo_model(nlp: Nlp):
    """A Pyomo ConcreteModel of the NLP: `x[k]`, `g[i]` in the NLP's order, `objective`.

    The parameter `p` takes its value `p0` as a constant.
    """
    import pyomo.environ as pyo

    n_x, n_g = nlp.size
    model = pyo.ConcreteModel(name="mountopt")
    model.x = pyo.Var(range(n_x), dense=True)
    for k in range(n_x):
        model.x[k].setlb(_bound(nlp.lbx[k]))
        model.x[k].setub(_bound(nlp.ubx[k]))
        # The warm start may lie outside the band (IPOPT pushes it in): keep it exactly.
        model.x[k].set_value(float(nlp.x0[k]), skip_validation=True)
    try:
        f, g = instructions.walk(
            nlp.function(walkable=True),
            [list(model.x.values()), [float(v) for v in nlp.p0]],
            pyomo_operations(),
        )
    except instructions.UnsupportedOperation as error:
        supported = ", ".join(sorted(instructions.OPERATION_NAMES[k] for k in pyomo_operations()))
        raise instructions.UnsupportedOperation(
            f"{error}: the .nl export supports {supported}"
        ) from None
    model.objective = pyo.Objective(expr=f[0], sense=pyo.minimize)
    model.g = pyo.Constraint(range(n_g), rule=lambda _, i: _relation(nlp, g[i], i))
    return model


def _relation(nlp: Nlp, body: Any, i: int):
    import pyomo.environ as pyo

    lower, upper = _bound(nlp.lbg[i]), _bound(nlp.ubg[i])
    if lower is None and upper is None:
        # A row bounded on neither side constrains nothing (static_limits gives one where a
        # load case leaves a mount unlimited that another limits); Pyomo has no such row.
        return pyo.Constraint.Skip
    if lower is not None and lower == upper:
        return body == lower
    return (lower, body, upper)


@dataclass(frozen=True)
class NlFiles:
    nl: str
    columns: tuple[int, ...]  # the NLP index of each .nl variable
    rows: tuple[int, ...]  # the NLP index of each .nl constraint


def nl_files(nlp: Nlp) -> NlFiles:
    """The `.nl` text and its variable and constraint order, from Pyomo's NL writer.

    No presolve (it would eliminate variables) and no scaling, so that the file holds the NLP's
    own variables and constraints; the writer still reorders them, and reports how.
    """
    from pyomo.repn.plugins.nl_writer import NLWriter

    model = pyomo_model(nlp)
    stream = io.StringIO()
    variables = list(model.x.values())
    info = NLWriter().write(
        model,
        stream,
        symbolic_solver_labels=False,
        linear_presolve=False,
        scale_model=False,
        skip_trivial_constraints=False,
        export_nonlinear_variables=variables,
        column_order=variables,
        row_order=list(model.g.values()),
    )
    columns = tuple(v.index() for v in info.variables)
    rows = tuple(c.index() for c in info.constraints)
    n_x = nlp.size[0]
    bounded = sorted(model.g.keys())
    if sorted(columns) != list(range(n_x)) or sorted(rows) != bounded:
        raise RuntimeError(
            f"Pyomo's NL writer wrote {len(columns)} of {n_x} variables and {len(rows)} of "
            f"{len(bounded)} constraints"
        )
    return NlFiles(stream.getvalue(), columns, rows)


def _lines(names: Sequence[str]) -> str:
    return "".join(f"{name.replace(' ', '')}\n" for name in names)


def write_nl(nlp: Nlp, settings: SolverSettings, folder: Path, stem: str) -> list[Path]:
    """`<stem>.nl`, `<stem>.col` (variable names) and `<stem>.row` (the names of the constraints
    bounded on some side, then the objective's), in the order of the `.nl` file."""
    files = nl_files(nlp)
    columns = [nlp.variable_names[k] for k in files.columns]
    rows = [nlp.constraint_names[i] for i in files.rows] + [OBJECTIVE_NAME]
    return [
        write_atomic(folder / f"{stem}.nl", files.nl),
        write_atomic(folder / f"{stem}.col", _lines(columns)),
        write_atomic(folder / f"{stem}.row", _lines(rows)),
    ]


# --- CasADi Function files ----------------------------------------------------------------------


def _json_numbers(values: np.ndarray) -> list[float | None]:
    """Finite numbers as they are; an infinite bound as null (JSON has no infinity)."""
    return [float(v) if np.isfinite(v) else None for v in values]


def casadi_document(
    nlp: Nlp, settings: SolverSettings, stem: str, solver_saved: bool, solver_note: str
) -> dict:
    plugin, options = solvers.resolve(settings.name, settings.options)
    n_x, n_g = nlp.size
    return {
        "format": "mountopt-export-casadi",
        "version": 1,
        "casadi": ca.__version__,
        "functions": {
            "nlp": f"{stem}_nlp.casadi",
            "solver": f"{stem}_solver.casadi" if solver_saved else None,
        },
        "solver": {
            "name": settings.name,
            "plugin": plugin,
            "options": options,
            "note": solver_note,
        },
        "usage": "nlp = casadi.Function.load(functions.nlp): nlp(x, p) -> (f, g); "
        "solver = casadi.Function.load(functions.solver): solver(x0=x0, p=p, lbx=lbx, ubx=ubx, "
        "lbg=lbg, ubg=ubg). null in a bound means none (-inf or +inf).",
        "n_x": n_x,
        "n_g": n_g,
        "n_p": nlp.p.numel(),
        "x0": _json_numbers(nlp.x0),
        "p": _json_numbers(nlp.p0),
        "lbx": _json_numbers(nlp.lbx),
        "ubx": _json_numbers(nlp.ubx),
        "lbg": _json_numbers(nlp.lbg),
        "ubg": _json_numbers(nlp.ubg),
        "variable_names": list(nlp.variable_names),
        "constraint_names": list(nlp.constraint_names),
    }


def _saved(function: ca.Function) -> bytes:
    """`Function.save` into memory, so that the caller can write the file atomically."""
    with tempfile.TemporaryDirectory() as scratch:
        path = Path(scratch) / "function.casadi"
        function.save(str(path))
        return path.read_bytes()


def write_casadi(nlp: Nlp, settings: SolverSettings, folder: Path, stem: str) -> list[Path]:
    """`<stem>_nlp.casadi`, `<stem>_solver.casadi` (if the plugin serializes) and
    `<stem>_casadi.json`."""
    written = [write_atomic(folder / f"{stem}_nlp.casadi", _saved(nlp.function()))]
    try:
        solver = _saved(solvers.build(nlp.template.problem(), settings.name, settings.options))
        note = "the nlpsol Function of mountopt solve, with its options"
    except RuntimeError as error:  # a plugin without serialization support
        solver, note = None, f"not saved: {str(error).strip().splitlines()[-1]}"
    if solver is not None:
        written.append(write_atomic(folder / f"{stem}_solver.casadi", solver))
    document = casadi_document(nlp, settings, stem, solver is not None, note)
    written.append(write_atomic(folder / f"{stem}_casadi.json", to_json(document)))
    return written


# --- C code ---------------------------------------------------------------------------------


def c_identifier(stem: str) -> str:
    """A C identifier from a file stem: `my-car.v2` -> `my_car_v2`. It is also the prefix of
    CasADi Function names, which must start with a letter and hold no '__': each run of other
    characters (and underscores) becomes one '_', none at the ends."""
    name = re.sub(r"[\W_]+", "_", stem, flags=re.ASCII).strip("_")
    if not name:
        return "nlp"
    return name if name[0].isalpha() else f"nlp_{name}"


def derivative_functions(nlp: Nlp, prefix: str) -> list[ca.Function]:
    """Objective, constraints, gradient, constraint Jacobian and Lagrangian Hessian.

    The Hessian `lam_f * d2f/dx2 + sum_i lam_g[i] * d2g_i/dx2` is given with both triangles.
    """
    x, p, f, g = nlp.x, nlp.p, nlp.f, nlp.g
    lam_f, lam_g = ca.SX.sym("lam_f"), ca.SX.sym("lam_g", g.numel())
    hessian, _ = ca.hessian(lam_f * f + ca.dot(lam_g, g), x)
    return [
        ca.Function(f"{prefix}_f", [x, p], [f], ["x", "p"], ["f"]),
        ca.Function(f"{prefix}_g", [x, p], [g], ["x", "p"], ["g"]),
        ca.Function(f"{prefix}_grad_f", [x, p], [ca.gradient(f, x)], ["x", "p"], ["grad_f"]),
        ca.Function(f"{prefix}_jac_g", [x, p], [ca.jacobian(g, x)], ["x", "p"], ["jac_g"]),
        ca.Function(
            f"{prefix}_hess_l",
            [x, p, lam_f, lam_g],
            [hessian],
            ["x", "p", "lam_f", "lam_g"],
            ["hess_l"],
        ),
    ]


def _c_number(value: float) -> str:
    if np.isnan(value):
        return "NAN"
    if np.isinf(value):
        return "INFINITY" if value > 0 else "-INFINITY"
    return repr(float(value))


def _c_array(kind: str, name: str, size: str, items: Sequence[str]) -> str:
    body = ",\n".join(f"  {item}" for item in items)
    return f"static const {kind} {name}[{size}] = {{\n{body}\n}};\n"


def _c_string(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def data_header(nlp: Nlp, stem: str) -> str:
    """`<stem>_data.h`: sizes, bounds (+-INFINITY for none), the initial point and names."""
    prefix = c_identifier(stem)
    upper = prefix.upper()
    n_x, n_g = nlp.size
    parts = [
        f"/* The mountopt NLP {prefix}: min f(x, p) s.t. lbg <= g(x, p) <= ubg, "
        "lbx <= x <= ubx,\n   started from x0. The functions are in the generated "
        f"{stem}.h. */\n",
        f"#ifndef {upper}_DATA_H\n#define {upper}_DATA_H\n\n#include <math.h>\n",
        f"#define {upper}_N_X {n_x}\n#define {upper}_N_G {n_g}\n#define {upper}_N_P "
        f"{nlp.p.numel()}\n",
    ]
    for name, values, size in [
        ("lbx", nlp.lbx, "N_X"),
        ("ubx", nlp.ubx, "N_X"),
        ("x0", nlp.x0, "N_X"),
        ("lbg", nlp.lbg, "N_G"),
        ("ubg", nlp.ubg, "N_G"),
        ("p0", nlp.p0, "N_P"),
    ]:
        if len(values):  # C has no arrays of size 0
            parts.append(
                _c_array(
                    "double", f"{prefix}_{name}", f"{upper}_{size}", list(map(_c_number, values))
                )
            )
    parts.append(
        _c_array(
            "char *const",
            f"{prefix}_x_names",
            f"{upper}_N_X",
            list(map(_c_string, nlp.variable_names)),
        )
    )
    parts.append(
        _c_array(
            "char *const",
            f"{prefix}_g_names",
            f"{upper}_N_G",
            list(map(_c_string, nlp.constraint_names)),
        )
    )
    parts.append(f"#endif /* {upper}_DATA_H */\n")
    return "\n".join(parts)


def c_sources(nlp: Nlp, stem: str) -> dict[str, str]:
    """The generated C source and header, and the data header, by file name."""
    prefix = c_identifier(stem)
    # Work values in the caller's `w` rather than in local variables: small stack frames, and
    # GCC -O2 compiles the 40 000-statement Hessian in seconds instead of minutes (its PRE pass
    # is slow on that many locals).
    # The generator's name prefixes every symbol, so it must be a C identifier (`my-car` is
    # not); the files keep the stem.
    generator = ca.CodeGenerator(f"{prefix}.c", {"with_header": True, "avoid_stack": True})
    for function in derivative_functions(nlp, prefix):
        generator.add(function)
    with tempfile.TemporaryDirectory() as scratch:
        generator.generate(f"{scratch}/")
        sources = {
            f"{stem}{suffix}": (Path(scratch) / f"{prefix}{suffix}").read_text(encoding="utf-8")
            for suffix in (".c", ".h")
        }
    sources[f"{stem}_data.h"] = data_header(nlp, stem)
    return sources


def write_c(nlp: Nlp, settings: SolverSettings, folder: Path, stem: str) -> list[Path]:
    return [write_atomic(folder / name, text) for name, text in c_sources(nlp, stem).items()]


# --- all of it ------------------------------------------------------------------------------

WRITERS = {"nl": write_nl, "casadi": write_casadi, "c": write_c}
# What each format writes after the stem, and the sidecar that maps every format's variables.
SUFFIXES = {
    "nl": (".nl", ".col", ".row"),
    "casadi": ("_nlp.casadi", "_solver.casadi", "_casadi.json"),
    "c": (".c", ".h", "_data.h"),
    "map": (".map.json",),
}
MAP_SUFFIX = SUFFIXES["map"][0]


def file_names(stem: str) -> tuple[str, ...]:
    """Every file an export of `stem` may write, in any format."""
    return tuple(f"{stem}{suffix}" for suffixes in SUFFIXES.values() for suffix in suffixes)


def overlapping_exports(stem: str, names: Iterable[str]) -> dict[str, list[str]]:
    """The other exports among a folder's file `names` (each by its map, `<stem>.map.json`)
    that an export of `stem` would share files with, and those files: `a`'s data header
    a_data.h is the header of `a_data`."""
    ours = set(file_names(stem))
    others = {n.removesuffix(MAP_SUFFIX) for n in names if n.endswith(MAP_SUFFIX)} - {stem}
    shared = {other: sorted(ours & set(file_names(other))) for other in sorted(others)}
    return {other: files for other, files in shared.items() if files}


def export_problem(
    problem: Problem, formats: tuple[str, ...], folder: Path, stem: str
) -> list[Path]:
    """Writes the NLP of `mountopt solve` in each format, plus `<stem>.map.json`.

    Returns the paths written, in order. Unknown formats are a ValueError.
    """
    unknown = [f for f in formats if f not in WRITERS]
    if unknown:
        raise ValueError(f"unknown export format(s) {unknown}; known: {', '.join(FORMATS)}")
    # .nl needs explicit algebra: the full-space transcription, eigenpairs as variables
    prepared = optimize.prepare(problem, transcription="full")
    nlp = prepared_nlp(prepared)
    folder = Path(folder)
    written = []
    for name in dict.fromkeys(formats):
        written += WRITERS[name](nlp, prepared.settings.solver, folder, stem)
    sidecar = to_json(design_map(prepared, nlp))
    written.append(write_atomic(folder / f"{stem}{MAP_SUFFIX}", sidecar))
    return written
