"""The paper's studies, each on the numeric modal analysis of `model.System`:

- `compare`: the powertrain modes of every variant beside the reference (Table 7, Fig. 3);
- `sweep`: one stiffness component scaled at a time, modes tracked by MAC (Figs. 4-6);
- `sensitivity`: exact local derivatives and Sobol indices (Fig. 7);
- `frf`: harmonic responses and transmitted forces over frequency (Fig. 8).
"""

from .compare import ComparedMode, VariantModes, compare_variants

__all__ = ["ComparedMode", "VariantModes", "compare_variants"]
