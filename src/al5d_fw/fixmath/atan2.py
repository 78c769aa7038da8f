"""atan2Lookup of aux_math_lib.c: binary-angle arctangent by octant and table (FIXMATH.md 3).

``atan2_lookup(x, y)`` is the angle of the vector (x, y), counter-clockwise from +x, as a
binary angle 0..0x7FFF (32768 = 2 pi, pi/4 = 0x1000). The octant reduction leaves
0 <= y < x; then t = floor(4096 y / x) indexes a 128-step table of atan over 0..1 (in 1/8
LSB) with linear interpolation (profile ``lerp``) or none (profile ``nolerp``).

The C computes ``y << 12`` in a 32-bit int, which overflows once max(|x|, |y|) >= 2**19:
such inputs raise ValueError instead of guessing what the overflow would give.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Literal, overload

import numpy as np
import numpy.typing as npt

from al5d_fw.fixmath.blocks import map_blocks
from al5d_fw.fixmath.inputs import int_array, int_scalar
from al5d_fw.fixmath.tables import ATAN_LIST, ATAN_TABLE

ATAN_TABLE_I32 = ATAN_TABLE.astype(np.int32)

AtanProfile = Literal["lerp", "nolerp"]
ATAN_PROFILES: tuple[AtanProfile, ...] = ("lerp", "nolerp")

Uint16Array = npt.NDArray[np.uint16]
Int32Array = npt.NDArray[np.int32]

SAFE_LIMIT = 1 << 19
"""Inputs must satisfy |x|, |y| < SAFE_LIMIT so that 4096 y fits in a 32-bit int."""
OCTANT = 0x1000
"""pi / 4 as a binary angle."""
HALF_TURN = 0x4000
"""pi as a binary angle."""


def _check_profile(profile: str) -> bool:
    """True for the interpolating profile; ValueError for an unknown one."""
    if profile not in ATAN_PROFILES:
        raise ValueError(f"unknown atan2 profile {profile!r}; choose one of lerp, nolerp")
    return profile == "lerp"


def _domain_error(x: object, y: object) -> ValueError:
    return ValueError(
        f"atan2_lookup({x}, {y}): |x| and |y| must be below 2**19 = {SAFE_LIMIT}, "
        "where the firmware's 32-bit 'y << 12' would overflow"
    )


def _check_array_domain(x: npt.NDArray[np.integer], y: npt.NDArray[np.integer]) -> None:
    if not x.size:
        return
    low, high = -SAFE_LIMIT, SAFE_LIMIT
    if min(int(x.min()), int(y.min())) <= low or max(int(x.max()), int(y.max())) >= high:
        bad = np.flatnonzero((np.abs(x) >= SAFE_LIMIT) | (np.abs(y) >= SAFE_LIMIT))[0]
        raise _domain_error(int(x.flat[bad]), int(y.flat[bad]))


ATAN_TABLE_LENGTH = 130
"""Entries of the atan table T[0..129] (T[129] is never read)."""


def _checked_kernel(lerp: bool, table: Sequence[int] = ATAN_LIST) -> Callable[[int, int], int]:
    """Steps 1-6 on two Python ints with the table ``table``; the domain is checked."""

    def atan2_scalar(x: int, y: int) -> int:
        if abs(x) >= SAFE_LIMIT or abs(y) >= SAFE_LIMIT:
            raise _domain_error(x, y)
        if y == 0:
            return 0 if x >= 0 else HALF_TURN
        octant = 0
        if y < 0:
            x, y = -x, -y
            octant += 4
        if x <= 0:
            x, y = y, -x
            octant += 2
        if x <= y:
            x, y = x + y, y - x
            octant += 1
        t = (y << 12) // x  # both operands are non-negative: floor equals C's truncation
        i, h = t >> 5, t & 31
        v = table[i]
        if lerp:
            v += ((table[i + 1] - v) * h) >> 5
        return OCTANT * octant + (v >> 3)

    return atan2_scalar


_SCALAR_KERNELS: dict[str, Callable[[int, int], int]] = {
    "lerp": _checked_kernel(True),
    "nolerp": _checked_kernel(False),
}


def atan2_lookup_kernel(
    profile: AtanProfile = "lerp", table: Sequence[int] | None = None
) -> Callable[[int, int], int]:
    """The scalar atan2Lookup of one profile, for ported code that resolves it once.

    The kernel takes two Python ints (the domain is still checked) and skips the type and
    profile dispatch of :func:`atan2_lookup`, whose scalar path calls the same kernel. With
    ``table`` (130 uint16 entries, e.g. a user's table file) it runs the same steps on that
    table, as :func:`atan_table_step` does for arrays.
    """
    lerp = _check_profile(profile)
    if table is None:
        return _SCALAR_KERNELS[profile]
    if len(table) != ATAN_TABLE_LENGTH:
        raise ValueError(f"the atan table has {ATAN_TABLE_LENGTH} entries, not {len(table)}")
    return _checked_kernel(lerp, tuple(table))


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


@overload
def atan2_lookup(x: int, y: int, profile: AtanProfile = "lerp") -> int: ...
@overload
def atan2_lookup(
    x: npt.NDArray[np.integer], y: npt.NDArray[np.integer], profile: AtanProfile = "lerp"
) -> Uint16Array: ...
def atan2_lookup(
    x: int | npt.NDArray[np.integer],
    y: int | npt.NDArray[np.integer],
    profile: AtanProfile = "lerp",
) -> int | Uint16Array:
    """uint16_t atan2Lookup(int x, int y): binary angle 0..0x7FFF of the vector (x, y).

    Two int or numpy integer scalars give an int; an integer array on either side (the other
    an array or a scalar, broadcast) gives a uint16 array. Anything else (bool, float, str,
    list) is a TypeError.
    """
    lerp = _check_profile(profile)
    if isinstance(x, np.ndarray) or isinstance(y, np.ndarray):
        xa, ya = np.broadcast_arrays(_operand_array(x, "x"), _operand_array(y, "y"))
        _check_array_domain(xa, ya)
        kernel = _atan2_lerp if lerp else _atan2_nolerp
        x32, y32 = xa.astype(np.int32), ya.astype(np.int32)
        return map_blocks(kernel, np.uint16, x32, y32)
    xi = x if type(x) is int else int_scalar(x, "atan2_lookup", "x")
    yi = y if type(y) is int else int_scalar(y, "atan2_lookup", "y")
    return _SCALAR_KERNELS[profile](xi, yi)


def _operand_array(value: object, name: str) -> npt.NDArray[np.generic]:
    """An array operand as it is, a scalar one as a 0-d int64 array (TypeError if neither)."""
    if isinstance(value, np.ndarray):
        int_array(value, "atan2_lookup", name)
        return value
    return np.asarray(int_scalar(value, "atan2_lookup", name), dtype=np.int64)
