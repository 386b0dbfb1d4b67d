"""The problem file: YAML in engineering units, validated into an SI `Problem`.

- `mountopt.io.yaml` reads the text strictly, with the line of every field;
- `models` holds the pydantic models of its blocks (the criteria bring their own);
- `convert` checks what spans fields and converts to SI.

Every error names the field it concerns (`mounts[1].stiffness: expected 3 numbers, got 2`) and,
where the file has it, the line.
"""

from __future__ import annotations

from ..lazy import exports

# Loaded on first use: the criteria import `schema.fields`, and `convert` imports the
# criteria, so this package's own import must not pull `convert` in.
_EXPORTS = {
    "DESIGN_PATH": "convert",
    "DESIGN_COMPONENTS": "convert",
    "load_problem": "load",
    "problem_from_document": "load",
    "write_design_values": "load",
}

__all__ = ["DESIGN_PATH", "load_problem", "problem_from_document", "write_design_values"]


__getattr__ = exports(__name__, _EXPORTS, globals())
