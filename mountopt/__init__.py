"""mountopt: modal analysis and decoupling optimization of powertrain mounting systems.

The names below load with their modules on first use, so that `import mountopt` (and
`mountopt --version`) costs no numpy, CasADi or pydantic import.
"""

from __future__ import annotations

from .lazy import exports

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
