"""One bounded memo for the whole project: a dict that forgets everything when full.

Callers ask about one pose, one motion or one contact set many times in a row and then move
on, so dropping the whole memo when it is full costs a few re-computations and keeps memory
bounded; an LRU's bookkeeping on every hit would cost more than it saves here.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable
from typing import Generic, TypeVar

V = TypeVar("V")

#: A sentinel for "not cached" (None and False are values some callers keep).
MISSING = object()


class BoundedCache(Generic[V]):
    """A memo of at most ``size`` entries, emptied when a new entry would exceed it."""

    __slots__ = ("size", "_data")

    def __init__(self, size: int):
        self.size = size
        self._data: dict[Hashable, V] = {}

    def get(self, key: Hashable, default=None):
        """The value kept for ``key``, or ``default``."""
        return self._data.get(key, default)

    def put(self, key: Hashable, value: V) -> V:
        """Keep ``value`` for ``key`` (emptying the memo first when full); returns ``value``."""
        data = self._data
        if len(data) >= self.size and key not in data:
            data.clear()
        data[key] = value
        return value

    def get_or(self, key: Hashable, make: Callable[[], V]) -> V:
        """The value kept for ``key``; if none, ``make()`` (``make`` takes no argument), kept and returned."""
        hit = self._data.get(key, MISSING)
        return self.put(key, make()) if hit is MISSING else hit

    def discard(self, key: Hashable) -> None:
        """Forget ``key`` if kept."""
        self._data.pop(key, None)

    def clear(self) -> None:
        """Forget everything."""
        self._data.clear()

    def __contains__(self, key: Hashable) -> bool:
        return key in self._data

    def __len__(self) -> int:
        return len(self._data)
