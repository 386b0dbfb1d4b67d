"""Built CasADi objects kept per process, keyed by structure.

Every number of a problem is a parameter of the symbolic model and of the NLP, so the
expensive objects (the system function, the NLP template, the solver with its symbolic
Hessian) depend only on the structure: bodies, elements, free DOFs, design variables and
tracked modes. A second problem of the same structure, or a re-solve, reuses them.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable, Hashable
from typing import Generic, TypeVar

V = TypeVar("V")


class StructureCache(Generic[V]):
    """A least-recently-used map of at most `size` entries, counting its hits."""

    def __init__(self, size: int) -> None:
        self.size = size
        self.hits = 0
        self._entries: OrderedDict[Hashable, V] = OrderedDict()
        _CACHES.append(self)

    def get(self, key: Hashable, build: Callable[[], V]) -> V:
        if key in self._entries:
            self.hits += 1
            self._entries.move_to_end(key)
            return self._entries[key]
        value = build()
        self._entries[key] = value
        if len(self._entries) > self.size:
            self._entries.popitem(last=False)
        return value

    def clear(self) -> None:
        self._entries.clear()


_CACHES: list[StructureCache] = []


def clear_all() -> None:
    """Forget every built object (for cold timings, or to free memory)."""
    for cache in _CACHES:
        cache.clear()
