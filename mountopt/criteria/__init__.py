"""Design criteria, one module each; the registry below is the only list of them.

Adding a criterion: write its module (see `base.Criterion` and any module here), and add its
class to `REGISTRY`. The schema builds the `optimization.constraints` and
`optimization.objective` blocks from it, and every transcription and report asks it.
"""

from __future__ import annotations

from .band import Band
from .base import Check, Criterion, Section
from .body_response import BodyResponse
from .clear_of import ClearOf
from .decoupling import Decoupling
from .frequency_windows import FrequencyWindows
from .isolation_db import IsolationDb
from .min_decoupling import MinDecoupling
from .separation import Separation
from .static_limits import StaticLimits
from .stiffness_ratios import StiffnessRatios
from .tra import TraAngle, TraOffset
from .tra_residual import TraResidual
from .transmitted_force import TransmittedForce

REGISTRY: tuple[type[Criterion], ...] = (
    Band,
    FrequencyWindows,  # after Band: a window must lie inside the band
    Separation,
    ClearOf,
    MinDecoupling,
    StiffnessRatios,
    Decoupling,
    BodyResponse,
    StaticLimits,
    TraAngle,
    TraOffset,
    TraResidual,
    TransmittedForce,
    IsolationDb,
)

__all__ = [
    "REGISTRY",
    "Band",
    "BodyResponse",
    "Check",
    "ClearOf",
    "Criterion",
    "Decoupling",
    "FrequencyWindows",
    "IsolationDb",
    "MinDecoupling",
    "Section",
    "Separation",
    "StaticLimits",
    "StiffnessRatios",
    "TraAngle",
    "TraOffset",
    "TraResidual",
    "TransmittedForce",
]
