"""Lookup-table files: a user's sine or atan table as data (docs/fixed-point.md, "Table files").

A firmware developer who changes the sine or the atan table wants the kinematics run on the
new table, on the board and in the sweeps alike. This module reads such a table from a file
(:func:`load_table`) into a :class:`Table`; the scalar kernels
(:func:`~al5d_fw.fixmath.sine.sin_q15_kernel`, :func:`~al5d_fw.fixmath.atan2.atan2_lookup_kernel`)
and the vectorised lookup arrays (al5d_fw.analysis.tables) both run on it.

Format: UTF-8 text holding the integers of the table in index order, decimal (``-804``) or
hexadecimal (``0x8000``), separated by whitespace and/or commas; ``#`` or ``//`` starts a
comment to the end of the line. If the text holds a ``{``, only what lies between the first
``{`` and the last ``}`` counts, so a C array definition (``static const int16_t S[259] = {
... };``) can be used as it is. The count must be the table's length (259 for
``cmsis-cubic``, 513 for ``cmsis-linear``, 130 for the atan table) and every value must fit
the C type (int16 for sines, uint16 for atan).
"""

from __future__ import annotations

import hashlib
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from al5d_fw.errors import Al5dError
from al5d_fw.fixmath.atan2 import ATAN_TABLE_LENGTH
from al5d_fw.fixmath.sine import SINE_TABLE_LENGTHS
from al5d_fw.input_file import read_capped

TableKind = Literal["cmsis-cubic", "cmsis-linear", "atan"]
TABLE_LENGTHS: dict[str, int] = {**SINE_TABLE_LENGTHS, "atan": ATAN_TABLE_LENGTH}
"""Entries per table: S[0..258], M[0..512], T[0..129] (T[129] is never read)."""
TABLE_RANGES: dict[str, tuple[int, int]] = {
    "cmsis-cubic": (-32768, 32767),
    "cmsis-linear": (-32768, 32767),
    "atan": (0, 65535),
}
"""Inclusive value range of each table's C element type (int16_t, uint16_t)."""

MAX_TABLE_BYTES = 1 << 20
"""The largest table file read (bytes): a 4096-entry table in hex is some 40 KB."""
_TOKEN = re.compile(r"[-+]?(?:0[xX][0-9a-fA-F]+|[0-9]+)")
_COMMENT = re.compile(r"(#|//).*$")
_IGNORED = str.maketrans({"{": " ", "}": " ", ";": " ", ",": " "})


class TableFileError(Al5dError, ValueError):
    """A table file that cannot be used; the message names the file and, if any, the line."""


@dataclass(frozen=True, slots=True)
class Table:
    """A user-supplied lookup table: ``values`` in index order, ``source`` where it came
    from (the path as given: not part of a table's identity), ``sha256`` the hex digest of
    the file's bytes (empty for a table given as text)."""

    kind: TableKind
    values: tuple[int, ...]
    source: str = field(compare=False)
    sha256: str = ""


def parse_table(text: str, kind: TableKind, source: str = "<text>") -> Table:
    """The table of ``kind`` in ``text`` (the table file format); TableFileError if invalid."""
    low, high = TABLE_RANGES[kind]
    values: list[int] = []
    for number, raw in enumerate(_inside_braces(text).splitlines(), start=1):
        for token in raw.translate(_IGNORED).split():
            if not _TOKEN.fullmatch(token):
                raise TableFileError(f"{source}, line {number}: {token!r} is not an integer")
            value = int(token, 0)
            if not low <= value <= high:
                raise TableFileError(
                    f"{source}, line {number}: {value} is outside {low}..{high} "
                    f"(the {kind} table's element type)"
                )
            values.append(value)
    want = TABLE_LENGTHS[kind]
    if len(values) != want:
        raise TableFileError(f"{source}: {len(values)} values, the {kind} table has {want}")
    return Table(kind, tuple(values), source)


def _inside_braces(text: str) -> str:
    """``text`` without comments and, if it has a ``{``, without everything outside the
    first ``{`` and the last ``}`` (a C declaration around the initializer); line breaks
    are kept, so line numbers stay right."""
    code = "\n".join(_COMMENT.sub("", line) for line in text.splitlines())
    first, last = code.find("{"), code.rfind("}")
    if first < 0:
        return code
    stop = last if last > first else len(code)
    outside = re.compile(r"[^\n]")
    return outside.sub(" ", code[:first]) + code[first:stop] + outside.sub(" ", code[stop:])


def load_table(path: Path | str, kind: TableKind) -> Table:
    """Read a table file (see the module docstring); TableFileError with a clear message."""
    try:
        data = read_capped(path, MAX_TABLE_BYTES)
        if data is None:
            raise TableFileError(f"{path}: larger than {MAX_TABLE_BYTES} bytes, not a table file")
        text = data.decode("utf-8")
    except OSError as error:
        reason = error.strerror or error
        raise TableFileError(f"{path}: cannot read the table file: {reason}") from None
    except UnicodeDecodeError as error:
        raise TableFileError(f"{path}: cannot read the table file: {error}") from None
    table = parse_table(text, kind, str(path))
    return Table(table.kind, table.values, table.source, hashlib.sha256(data).hexdigest())
