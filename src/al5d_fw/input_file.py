"""Input files opened for reading: regular files only, checked before anything is read.

A FIFO would block the open (or the first read) until a writer comes; a character device
such as ``/dev/zero`` never ends. :func:`open_regular` refuses both, and every other file
that is not a regular file, with an OSError naming the file: ``not a regular file (a FIFO)``.
A directory keeps the usual ``Is a directory`` error. :func:`read_capped` adds a size cap.
"""

from __future__ import annotations

import errno
import os
import stat
from pathlib import Path
from typing import BinaryIO

NOT_REGULAR = "not a regular file"
"""The start of the OSError's ``strerror`` for a file that is not a regular file."""

_KINDS = (
    (stat.S_ISFIFO, "a FIFO"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISSOCK, "a socket"),
)
_NONBLOCK = getattr(os, "O_NONBLOCK", 0)
"""Opening a FIFO that slipped in after the check must not wait for a writer (POSIX)."""


def _check_mode(mode: int, path: str) -> None:
    """OSError naming ``path`` unless ``mode`` is a regular file's."""
    if stat.S_ISREG(mode):
        return
    if stat.S_ISDIR(mode):
        raise IsADirectoryError(errno.EISDIR, os.strerror(errno.EISDIR), path)
    kind = next((name for test, name in _KINDS if test(mode)), "a special file")
    raise OSError(errno.EINVAL, f"{NOT_REGULAR} ({kind})", path)


def open_regular(path: Path | str) -> BinaryIO:
    """``path`` opened for reading in binary, checked to be a regular file first (by
    ``os.stat``, so nothing blocks) and again on the open descriptor; OSError naming it."""
    name = str(path)
    _check_mode(os.stat(name).st_mode, name)
    fd = os.open(name, os.O_RDONLY | getattr(os, "O_BINARY", 0) | _NONBLOCK)
    try:
        _check_mode(os.fstat(fd).st_mode, name)
        if _NONBLOCK:
            os.set_blocking(fd, True)
        return os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise


def read_capped(path: Path | str, limit: int) -> bytes | None:
    """The bytes of the regular file ``path``, or None when it has more than ``limit``
    (bytes; at most ``limit + 1`` are read); OSError naming it."""
    with open_regular(path) as file:
        data = file.read(limit + 1)
    return None if len(data) > limit else data
