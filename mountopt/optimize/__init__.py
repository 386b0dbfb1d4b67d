"""Optimization: one verified local solve (`local`), the search for the best of many local
optima (`search`), and the F1-F2 front (`pareto`).

`solve(prepare(problem))` is one local solve from the file's initial design; `search(problem)`
is what `mountopt solve` runs by default.
"""

from __future__ import annotations

from .local import (
    AGREEMENT_TOLERANCE,
    EPSILON,
    SOLVERS,
    VIOLATION_TOLERANCE,
    DesignReport,
    Prepared,
    Solution,
    assess,
    clear_caches,
    create_solver,
    failed_solution,
    prepare,
    report,
    settings_of,
    solve,
    verify,
)
from .multistart import (
    Found,
    LocalOptimum,
    SearchSummary,
    Stop,
    explore,
    local_settings,
    search,
)
from .pareto import FrontEnd, ParetoFront, crashed_front, left_out_of_front, pareto_front
from .robust import RobustnessCheck, nominal_problem, robust_search

__all__ = [
    "AGREEMENT_TOLERANCE",
    "EPSILON",
    "SOLVERS",
    "VIOLATION_TOLERANCE",
    "DesignReport",
    "Found",
    "FrontEnd",
    "LocalOptimum",
    "ParetoFront",
    "Prepared",
    "RobustnessCheck",
    "SearchSummary",
    "Solution",
    "Stop",
    "assess",
    "clear_caches",
    "crashed_front",
    "create_solver",
    "explore",
    "failed_solution",
    "left_out_of_front",
    "local_settings",
    "nominal_problem",
    "pareto_front",
    "prepare",
    "report",
    "robust_search",
    "search",
    "settings_of",
    "solve",
    "verify",
]
