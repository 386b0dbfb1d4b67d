"""mountopt: modal analysis and decoupling optimization of powertrain mounting systems.

The names below load with their modules on first use, so that `import mountopt` (and
`mountopt --version`) costs no numpy, CasADi or pydantic import.
"""

from __future__ import annotations

import os

from .lazy import exports

# A model has at most 60 DOF (limits.MAX_BODIES): its matrices gain nothing from BLAS threads,
# and on a busy machine the threads fight for the cores (a 120 x 120 eigh took 0.2 s, not 5 ms;
# `compare` of the largest model 1.7x faster with one thread). Set before numpy loads its BLAS;
# a caller that sets it, or has loaded numpy already, keeps its own.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

__version__ = "0.1.0"  # the one place; pyproject.toml reads it

_EXPORTS = {
    "ModalResult": "analysis.modal",
    "analyse": "analysis.modal",
    "body_modes": "analysis.modal",
    "modal_analysis": "analysis.modal",
    "System": "model",
    "build_system": "model",
    "Problem": "problem",
    "load_problem": "schema",
}

__all__ = sorted(_EXPORTS)


__getattr__ = exports(__name__, _EXPORTS, globals())
