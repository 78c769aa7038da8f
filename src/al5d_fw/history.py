"""Bounded histories of output streams that may run for hours (the board's replies and TX
bytes, its resets, a client's log).

A :class:`History` keeps the last ``keep`` items (``keep=None``: every one) and counts every
item ever appended. Positions are absolute: item ``n`` is the ``n``-th appended since the
start (0-based) and keeps that position when older items are dropped, so ``len()`` is the
count ever appended and ``history[before:]`` is what came since ``len()`` was ``before``.
Reading a position already dropped raises :class:`DroppedError`, never a silently shorter
answer. Storage is at most ``keep`` items and an eighth (older ones are dropped in blocks
of ``keep // 8``, so an append stays O(1) amortised).

Example::

    replies = History[str](keep=2, what="replies")
    for name in ("XYZABG", "ANGLES", "FREEHEAP"):
        replies.append(name)
    len(replies)        # 3: every one counted
    replies[-1]         # "FREEHEAP"
    replies[1:]         # ["ANGLES", "FREEHEAP"]
    replies[0]          # DroppedError: replies 0 was dropped (the last 2 are kept)
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any, Generic, TypeVar, overload

from al5d_fw.errors import Al5dError

T = TypeVar("T")


class DroppedError(Al5dError, IndexError):
    """A position of a history that was dropped (older than the last ``keep``)."""


def check_keep(keep: int | None, what: str) -> int | None:
    """``keep`` if it is None or a count >= 1, else ValueError naming ``what``."""
    if keep is not None and (isinstance(keep, bool) or not isinstance(keep, int) or keep < 1):
        raise ValueError(f"{what}: keep must be None (everything) or a count >= 1, not {keep!r}")
    return keep


class _Window:
    """The arithmetic both histories share: ``first`` (the oldest kept position) and the
    count ever appended; positions and slices turned into offsets in the kept items."""

    def __init__(self, keep: int | None, what: str, store: list[Any] | bytearray) -> None:
        self.keep = check_keep(keep, what)
        self.what = what
        self.first = 0
        """Absolute position of the oldest item kept."""
        self._store = store

    def __len__(self) -> int:
        """Items appended since the start (kept or dropped)."""
        return self.first + len(self._store)

    @property
    def dropped(self) -> int:
        """Items dropped so far (the oldest ones)."""
        return self.first

    def _offset(self, index: int) -> int:
        """Offset in the kept items of absolute position ``index`` (negative: from the end)."""
        total = len(self)
        position = index + total if index < 0 else index
        if not 0 <= position < total:
            raise IndexError(f"{self.what} {index} out of range ({total} so far)")
        if position < self.first:
            raise self._dropped(position)
        return position - self.first

    def _range(self, window: slice) -> slice:
        """The slice of the kept items that is the absolute slice ``window``."""
        span = range(len(self))[window]
        if not span:
            return slice(0, 0)
        if min(span[0], span[-1]) < self.first:
            raise self._dropped(min(span[0], span[-1]))
        stop = span[-1] - self.first + (1 if span.step > 0 else -1)
        return slice(span[0] - self.first, None if stop < 0 else stop, span.step)

    def _dropped(self, position: int) -> DroppedError:
        return DroppedError(
            f"{self.what} {position} was dropped (the last {self.keep} are kept; "
            "keep=None keeps everything)"
        )

    def _trim(self) -> None:
        """Drop the oldest items kept down to ``keep``, once an eighth more are kept."""
        store = self._store
        if self.keep is not None and len(store) > self.keep + self.keep // 8:
            excess = len(store) - self.keep
            del store[:excess]
            self.first += excess


class History(_Window, Generic[T]):
    """The last ``keep`` items of a stream (None: all), at absolute positions."""

    def __init__(self, keep: int | None, what: str = "item") -> None:
        self._items: list[T] = []
        super().__init__(keep, what, self._items)

    def append(self, item: T) -> None:
        """Add the next item; the oldest are dropped beyond ``keep``."""
        self._items.append(item)
        self._trim()

    @overload
    def __getitem__(self, index: int) -> T: ...

    @overload
    def __getitem__(self, index: slice) -> list[T]: ...

    def __getitem__(self, index: int | slice) -> T | list[T]:
        """The item at an absolute position, or a list of those in an absolute slice."""
        if isinstance(index, slice):
            return self._items[self._range(index)]
        return self._items[self._offset(index)]

    def __iter__(self) -> Iterator[T]:
        """The items kept, oldest first."""
        return iter(self._items)

    def __reversed__(self) -> Iterator[T]:
        return reversed(self._items)

    def kept(self) -> list[T]:
        """A copy of the items kept, oldest first (positions ``first`` to ``len() - 1``)."""
        return list(self._items)

    def __eq__(self, other: object) -> bool:
        """Equal to a list holding every item since the start, or to another History with
        the same positions kept and the same items."""
        if isinstance(other, History):
            return self.first == other.first and self._items == other._items
        if isinstance(other, list):
            return not self.first and self._items == other
        return NotImplemented

    __hash__ = None  # type: ignore[assignment]  # mutable, as list

    def __repr__(self) -> str:
        return f"History({self.what}: {len(self)} appended, {len(self._items)} kept)"


class ByteHistory(_Window):
    """The last ``keep`` bytes of a byte stream (None: all), at absolute positions."""

    def __init__(self, keep: int | None, what: str = "byte") -> None:
        self._bytes = bytearray()
        super().__init__(keep, what, self._bytes)

    def append(self, byte: int) -> None:
        """Add the next byte (0..255); the oldest are dropped beyond ``keep``."""
        self._bytes.append(byte)
        self._trim()

    @overload
    def __getitem__(self, index: int) -> int: ...

    @overload
    def __getitem__(self, index: slice) -> bytes: ...

    def __getitem__(self, index: int | slice) -> int | bytes:
        """The byte at an absolute position, or the bytes of an absolute slice."""
        if isinstance(index, slice):
            return bytes(self._bytes[self._range(index)])
        return self._bytes[self._offset(index)]

    def __bytes__(self) -> bytes:
        """Every byte since the start; DroppedError once any was dropped (then slice the
        kept ones: ``history[history.first:]``)."""
        if self.first:
            raise self._dropped(0)
        return bytes(self._bytes)

    def __eq__(self, other: object) -> bool:
        """Equal to bytes-like data holding every byte since the start, or to another
        ByteHistory with the same positions kept and the same bytes."""
        if isinstance(other, ByteHistory):
            return self.first == other.first and self._bytes == other._bytes
        if isinstance(other, bytes | bytearray | memoryview):
            return not self.first and self._bytes == other
        return NotImplemented

    __hash__ = None  # type: ignore[assignment]  # mutable, as bytearray

    def __repr__(self) -> str:
        return f"ByteHistory({self.what}: {len(self)} appended, {len(self._bytes)} kept)"
