"""Output files written whole or not at all, for every command that writes one.

:class:`OutputFile` writes to a temporary file beside the target (``.NAME.XXXXXXXX`` in the
same directory, so the rename stays on one file system) and renames it over the target on
success; on any failure (an exception, Ctrl-C, SIGTERM or SIGHUP, see
:mod:`al5d_fw.interrupt`) it removes the temporary file and leaves the target as it was. Its
OSErrors name the target the caller asked for, never the temporary file.
"""

from __future__ import annotations

import contextlib
import errno
import os
import tempfile
from pathlib import Path
from types import TracebackType
from typing import IO, Any, BinaryIO, Literal, Self, TextIO, overload

MODE = 0o644
"""Permissions of a finished output (``tempfile.mkstemp`` makes 0600)."""

_PREFIX_BYTES = 64
"""At most this much of the target's name goes into the temporary name, which must stay
within the file system's limit (255 bytes) for any target name that does."""


def naming(error: OSError, target: Path | str) -> OSError:
    """``error`` (same errno, same text) naming ``target`` instead of its own file(s)."""
    text = error.strerror or str(error)
    renamed = OSError(error.errno, text, str(target)) if error.errno else OSError(text)
    if not error.errno:
        renamed.filename = str(target)
        renamed.strerror = text
    return renamed


def _prefix(name: str) -> str:
    encoded = os.fsencode(name)
    if len(encoded) > _PREFIX_BYTES:
        name = os.fsdecode(encoded[:_PREFIX_BYTES])
    return f".{name}."


class OutputFile:
    """``target`` written through a temporary file beside it; a context manager that
    :meth:`commit`\\ s on a normal exit and :meth:`discard`\\ s on an exception.

    The temporary file (:attr:`temp`, empty) exists from construction on: write it through
    :meth:`open`, or hand its path to a writer. OSError naming ``target`` if it is a
    directory or no file can be made beside it."""

    def __init__(self, target: Path | str) -> None:
        self.target = Path(target)
        if self.target.is_dir():
            raise IsADirectoryError(errno.EISDIR, os.strerror(errno.EISDIR), str(self.target))
        try:
            fd, name = tempfile.mkstemp(prefix=_prefix(self.target.name), dir=self.target.parent)
        except OSError as error:
            raise naming(error, self.target) from None
        self.temp = Path(name)
        self._stream: IO[Any] | None = None
        self._done = False
        try:
            os.close(fd)
            os.chmod(name, MODE)
        except BaseException:
            self.discard()
            raise

    @overload
    def open(self, mode: Literal["wb"] = "wb") -> BinaryIO: ...

    @overload
    def open(self, mode: Literal["w"], *, encoding: str, newline: str | None = None) -> TextIO: ...

    def open(
        self,
        mode: Literal["w", "wb"] = "wb",
        *,
        encoding: str | None = None,
        newline: str | None = None,
    ) -> IO[Any]:
        """The temporary file opened for writing (text: with ``encoding``, ``newline`` as
        ``open`` takes them); :meth:`commit` and :meth:`discard` close it."""
        try:
            self._stream = open(self.temp, mode, encoding=encoding, newline=newline)  # noqa: SIM115
        except OSError as error:
            raise naming(error, self.target) from None
        return self._stream

    def commit(self) -> None:
        """Close the stream and rename the temporary file over the target. On failure the
        temporary file is removed (the target left as it was) and the OSError names the
        target."""
        if self._done:
            return
        try:
            if self._stream is not None:
                self._stream.close()
            os.replace(self.temp, self.target)
        except OSError as error:
            self.discard()
            raise naming(error, self.target) from None
        except BaseException:
            self.discard()
            raise
        self._done = True

    def discard(self) -> None:
        """Close the stream and remove the temporary file; the target is left as it was."""
        if self._done:
            return
        self._done = True
        if self._stream is not None:
            with contextlib.suppress(OSError, ValueError):
                self._stream.close()
        with contextlib.suppress(OSError):
            self.temp.unlink(missing_ok=True)

    def __enter__(self) -> Self:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if exc is None:
            self.commit()
            return
        self.discard()
        if isinstance(exc, OSError) and str(self.temp) in (exc.filename, exc.filename2):
            raise naming(exc, self.target) from None


def write_output(target: Path | str, data: str | bytes, encoding: str = "utf-8") -> None:
    """Write ``data`` (text in ``encoding``, or bytes) to ``target`` whole or not at all."""
    payload = data.encode(encoding) if isinstance(data, str) else data
    with OutputFile(target) as output:
        output.open("wb").write(payload)
