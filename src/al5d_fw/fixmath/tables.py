"""Lookup tables of the fixed-point routines, generated from their formulas (FIXMATH.md).

Each table is computed once at import in float64 (Python's ``math``, which reproduces every
entry: no value is near a rounding tie) and rounded as FIXMATH.md states; no table is pasted
from elsewhere. The tables are tuples of ints, for the scalar kernels; their read-only
numpy arrays (``SINE_CUBIC_TABLE``, ...) are in :mod:`al5d_fw.fixmath.tables_np`, and
still importable from here. :func:`table_checks` lists the documented spot values and sums.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, NamedTuple

if TYPE_CHECKING:
    from al5d_fw.fixmath.tables_np import ATAN_TABLE as ATAN_TABLE
    from al5d_fw.fixmath.tables_np import SINE_CUBIC_TABLE as SINE_CUBIC_TABLE
    from al5d_fw.fixmath.tables_np import SINE_LINEAR_TABLE as SINE_LINEAR_TABLE


def _sat16_rha(value: float) -> int:
    """sat16(rha(value)): rounded half away from zero, clamped to int16."""
    magnitude = math.floor(abs(value) + 0.5)
    rounded = -magnitude if value < 0 else magnitude
    return -32768 if rounded < -32768 else 32767 if rounded > 32767 else rounded


SINE_CUBIC_LIST: tuple[int, ...] = tuple(
    _sat16_rha(32768.0 * math.sin(2.0 * math.pi * (k - 1.0) / 256.0)) for k in range(259)
)
"""S[k] = sat16(rha(32768 sin(2 pi (k - 1) / 256))), k = 0..258 (Q15, guard samples)."""
SINE_LINEAR_LIST: tuple[int, ...] = tuple(
    _sat16_rha(32768.0 * math.sin(2.0 * math.pi * n / 512.0)) for n in range(513)
)
"""M[n] = sat16(rha(32768 sin(2 pi n / 512))), n = 0..512 (Q15)."""
ATAN_LIST: tuple[int, ...] = tuple(
    math.floor(math.atan(i / 128.0) * 131072.0 / math.pi + 0.5) for i in range(130)
)
"""T[i] = floor(atan(i / 128) 131072 / pi + 0.5), i = 0..129 (binary angle, 1/8 LSB)."""

_NUMPY_TABLES = ("SINE_CUBIC_TABLE", "SINE_LINEAR_TABLE", "ATAN_TABLE")


def __getattr__(name: str) -> object:
    """The numpy arrays of the tables (al5d_fw.fixmath.tables_np), imported when asked for."""
    if name in _NUMPY_TABLES:
        from al5d_fw.fixmath import tables_np

        return getattr(tables_np, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


class TableCheck(NamedTuple):
    """One documented fact about a table: what, the value found, the value expected."""

    what: str
    found: int
    expected: int


def table_checks() -> list[TableCheck]:
    """The spot values and sums that FIXMATH.md gives for each table."""
    s, t = SINE_CUBIC_LIST, ATAN_LIST
    return [
        TableCheck("S[0]", s[0], -804),
        TableCheck("S[65]", s[65], 32767),
        TableCheck("S entries at 32767", s.count(32767), 1),
        TableCheck("S[193]", s[193], -32768),
        TableCheck("S[257]", s[257], 0),
        TableCheck("S[258]", s[258], 804),
        TableCheck("T[1]", t[1], 0x0146),
        TableCheck("T[64]", t[64], 0x4B90),
        TableCheck("T[128]", t[128], 0x8000),
        TableCheck("sum(T)", sum(t), 2_392_775),
    ]
