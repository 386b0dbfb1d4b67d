"""Package names that load with their modules on first use (PEP 562)."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from importlib import import_module
from typing import Any


def exports(package: str, names: Mapping[str, str], into: dict[str, Any]) -> Callable[[str], Any]:
    """The `__getattr__` of `package`: `names` maps each name to its module (relative); a
    loaded name is kept in the package's namespace `into`."""

    def attribute(name: str) -> Any:
        if name not in names:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(import_module(f".{names[name]}", package), name)
        into[name] = value
        return value

    return attribute
