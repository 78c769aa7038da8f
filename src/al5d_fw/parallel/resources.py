"""What tasks keep open between tasks in one worker: kinematics tables, the user's C.

A task asks for an object by key (:func:`cached`); the first task of a worker thread that
asks opens it, later ones get the same object. At most :data:`MAX_OPEN` stay open per
thread (the oldest is closed first). A worker process closes its objects when it stops;
:class:`~al5d_fw.parallel.inprocess.InProcess` closes the calling thread's after its run
(:func:`close_all`), so that nothing the run opened (a user's C child process) outlives it.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Hashable
from typing import Protocol, TypeVar


class Closable(Protocol):
    def close(self) -> None: ...


T = TypeVar("T", bound=Closable)

MAX_OPEN = 4
"""Objects kept open per thread (a compare task needs two configurations)."""

_local = threading.local()


def _open() -> dict[Hashable, Closable]:
    table: dict[Hashable, Closable] | None = getattr(_local, "open", None)
    if table is None:
        table = _local.open = {}
    return table


def cached(key: Hashable, opener: Callable[[], T]) -> T:
    """This thread's object for ``key``, opened with ``opener()`` if it has none."""
    table = _open()
    if key in table:
        found: T = table.pop(key)  # type: ignore[assignment]
        table[key] = found  # now the newest
        return found
    value = opener()
    table[key] = value
    while len(table) > MAX_OPEN:
        table.pop(next(iter(table))).close()
    return value


def close_all() -> None:
    """Close every object this thread holds."""
    table = _open()
    while table:
        table.pop(next(iter(table))).close()
