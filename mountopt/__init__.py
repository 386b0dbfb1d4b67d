"""mountopt: modal analysis and decoupling optimization of powertrain mounting systems."""

import os

# A model has at most 60 DOF (limits.MAX_BODIES): its matrices gain nothing from BLAS threads,
# and on a busy machine the threads fight for the cores (a 120 x 120 eigh took 0.2 s, not 5 ms;
# `compare` of the largest model 1.7x faster with one thread). Set before numpy loads its BLAS;
# a caller that sets it, or has loaded numpy already, keeps its own.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from .analysis.modal import ModalResult, analyse, body_modes, modal_analysis
from .model import System, build_system
from .problem import Problem
from .schema import load_problem

__all__ = [
    "ModalResult",
    "Problem",
    "System",
    "analyse",
    "body_modes",
    "build_system",
    "load_problem",
    "modal_analysis",
]
