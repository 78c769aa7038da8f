"""The file the parent and the user's C child process both map.

- Bytes 0..3: the number of the routine running in the child (1 + its index in
  :data:`~al5d_fw.user_c.names.NAMES`, 0 between calls), written before and after every call
  into the user's library, so that the parent can name the routine that crashed or hangs.
- From :data:`DATA_OFFSET`: the arrays of a batched call. The parent copies a request's
  arrays in and sends :class:`ArrayRef` in their place; the child answers the same way
  (its arrays after the request's). A large batch then crosses in two memory copies and
  one short message each way, not through the socket (slow where process switches are).

The parent owns the file (:meth:`Shared.create`, :meth:`Shared.grow`, :meth:`Shared.close`
removes it); the child maps it (:meth:`Shared.follow` when a request says it grew).
"""

from __future__ import annotations

import contextlib
import ctypes
import mmap
import os
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

DATA_OFFSET = 64
"""Where the arrays start (the routine's number is at 0)."""
ALIGN = 64
"""Arrays start on multiples of this many bytes."""
INITIAL_SIZE = 1 << 20


def _aligned(n: int) -> int:
    return (n + ALIGN - 1) // ALIGN * ALIGN


@dataclass(frozen=True)
class ArrayRef:
    """An array in the shared file: byte offset, numpy dtype string, shape."""

    offset: int
    dtype: str
    shape: tuple[int, ...]

    @property
    def nbytes(self) -> int:
        """The array's size in bytes."""
        return int(np.dtype(self.dtype).itemsize * np.prod(self.shape, dtype=np.int64))


class Shared:
    """A mapping of the shared file (module docstring)."""

    def __init__(self, path: Path, owner: bool = False) -> None:
        self.path = path
        self._owner = owner
        self._map = self._open(os.path.getsize(path))
        self._cell = ctypes.c_int32.from_buffer(self._map)

    @classmethod
    def create(cls, size: int = INITIAL_SIZE) -> Shared:
        """A new shared file of ``size`` bytes (zero), owned by this process."""
        fd, name = tempfile.mkstemp(prefix="al5d-user-c-")
        with os.fdopen(fd, "r+b") as file:
            file.truncate(size)
        return cls(Path(name), owner=True)

    def _open(self, size: int) -> mmap.mmap:
        with self.path.open("r+b") as file:
            return mmap.mmap(file.fileno(), size)

    @property
    def size(self) -> int:
        """The mapped size, bytes."""
        return len(self._map)

    @property
    def value(self) -> int:
        """The number of the routine running now."""
        return int(self._cell.value)

    @value.setter
    def value(self, code: int) -> None:
        self._cell.value = code

    def _remap(self, size: int) -> None:
        """Map ``size`` bytes anew; the old mapping lives on while arrays still view it."""
        self._map = self._open(size)
        self._cell = ctypes.c_int32.from_buffer(self._map)

    def grow(self, size: int) -> None:
        """(Owner) make the file at least ``size`` bytes."""
        if size > self.size:
            with self.path.open("r+b") as file:
                file.truncate(size)
            self._remap(size)

    def follow(self, size: int) -> None:
        """(Child) map the file as far as the owner grew it."""
        if size > self.size:
            self._remap(size)

    def put(self, arrays: Sequence[npt.NDArray[Any]], start: int) -> tuple[list[ArrayRef], int]:
        """Copy ``arrays`` in from byte ``start`` (aligned): their refs and the end offset."""
        refs, offset = [], _aligned(start)
        for array in arrays:
            data = np.ascontiguousarray(array)
            ref = ArrayRef(offset, data.dtype.str, data.shape)
            self.view(ref)[...] = data
            refs.append(ref)
            offset = _aligned(offset + data.nbytes)
        return refs, offset

    def fits(self, arrays: Sequence[npt.NDArray[Any]], start: int) -> bool:
        """Whether ``arrays`` fit from byte ``start``."""
        end = _aligned(start) + sum(_aligned(a.nbytes) for a in arrays)
        return end <= self.size

    def view(self, ref: ArrayRef) -> npt.NDArray[Any]:
        """The array ``ref`` in the mapping (no copy)."""
        count = int(np.prod(ref.shape, dtype=np.int64))
        flat = np.frombuffer(self._map, dtype=ref.dtype, count=count, offset=ref.offset)
        return flat.reshape(ref.shape)

    def take(self, ref: ArrayRef) -> npt.NDArray[Any]:
        """A copy of the array ``ref``."""
        return self.view(ref).copy()

    def close(self) -> None:
        """Forget the mapping (and, for the owner, remove the file)."""
        if self._owner:
            with contextlib.suppress(OSError):
                self.path.unlink()


def request_size(arrays: Sequence[npt.NDArray[Any]]) -> int:
    """Bytes the shared file needs for a request's arrays and an answer of up to twice
    their size (the batched calls' answers are at most that)."""
    return DATA_OFFSET + 3 * sum(_aligned(a.nbytes) for a in arrays) + 4 * ALIGN
