"""The vectorised atan2Lookup (FIXMATH.md 3): al5d_fw.fixmath.atan2's steps on numpy arrays.

The array path of :func:`~al5d_fw.fixmath.atan2.atan2_lookup` (which calls
:func:`atan2_lookup_array` when either operand is an array): the same octant reduction and
table step as the scalar kernel, in int32 like the C, bit for bit the same.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from al5d_fw.fixmath.atan2 import HALF_TURN, SAFE_LIMIT, domain_error
from al5d_fw.fixmath.blocks import map_blocks
from al5d_fw.fixmath.inputs import int_array, int_scalar, is_array
from al5d_fw.fixmath.tables_np import ATAN_TABLE

Uint16Array = npt.NDArray[np.uint16]
Int32Array = npt.NDArray[np.int32]

ATAN_TABLE_I32 = ATAN_TABLE.astype(np.int32)
"""T[0..129] as int32, the table of :func:`atan_table_step`."""


def _check_array_domain(x: npt.NDArray[np.integer], y: npt.NDArray[np.integer]) -> None:
    if not x.size:
        return
    low, high = -SAFE_LIMIT, SAFE_LIMIT
    if min(int(x.min()), int(y.min())) <= low or max(int(x.max()), int(y.max())) >= high:
        bad = np.flatnonzero((np.abs(x) >= SAFE_LIMIT) | (np.abs(y) >= SAFE_LIMIT))[0]
        raise domain_error(int(x.flat[bad]), int(y.flat[bad]))


def _atan2_array(x: Int32Array, y: Int32Array, lerp: bool) -> Uint16Array:
    """Vectorised steps 1-6 in int32, as the C; every lane takes the same path."""
    on_axis = y == 0
    axis_angle = np.where(x >= 0, 0, HALF_TURN)
    below = y < 0
    x, y = np.where(below, -x, x), np.abs(y)
    left = x <= 0
    x, y = np.where(left, y, x), np.where(left, -x, y)
    upper = x <= y
    x, y = np.where(upper, x + y, x), np.where(upper, y - x, y)
    octant = (below.astype(np.int32) << 2) | (left.astype(np.int32) << 1) | upper
    # Here x > 0 and 0 <= y <= x in every lane except (0, 0), whose result is replaced below:
    # both operands are non-negative, so floor division equals C's truncating division.
    t = (y << 12) // np.maximum(x, 1)
    angle = (octant << 12) + atan_table_step(t, ATAN_TABLE_I32, lerp)
    return np.where(on_axis, axis_angle, angle).astype(np.uint16)


def atan_table_step(t: Int32Array, table: Int32Array, lerp: bool) -> Int32Array:
    """Steps 5-6 on int32 t = floor(4096 y / x) (0..4095): the octant-0 binary angle v >> 3
    from the 130-entry int32 ``table`` (the generated one, or a changed one for studies:
    al5d_fw.analysis.tables), interpolated if ``lerp``."""
    i, h = t >> 5, t & 31
    v = np.take(table, i)  # np.take: a much faster gather than fancy indexing
    if lerp:
        v += ((np.take(table, i + 1) - v) * h) >> 5
    step: Int32Array = v >> 3
    return step


def _atan2_lerp(x: Int32Array, y: Int32Array) -> Uint16Array:
    return _atan2_array(x, y, lerp=True)


def _atan2_nolerp(x: Int32Array, y: Int32Array) -> Uint16Array:
    return _atan2_array(x, y, lerp=False)


def atan2_lookup_array(x: object, y: object, lerp: bool) -> Uint16Array:
    """:func:`~al5d_fw.fixmath.atan2.atan2_lookup` with an integer array on either side
    (the other an array or a scalar, broadcast; checked)."""
    xa, ya = np.broadcast_arrays(_operand_array(x, "x"), _operand_array(y, "y"))
    _check_array_domain(xa, ya)
    kernel = _atan2_lerp if lerp else _atan2_nolerp
    x32, y32 = xa.astype(np.int32), ya.astype(np.int32)
    return map_blocks(kernel, np.uint16, x32, y32)


def _operand_array(value: object, name: str) -> npt.NDArray[np.generic]:
    """An array operand as it is, a scalar one as a 0-d int64 array (TypeError if neither)."""
    if is_array(value):
        int_array(value, "atan2_lookup", name)
        return value
    return np.asarray(int_scalar(value, "atan2_lookup", name), dtype=np.int64)
