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
from typing import TYPE_CHECKING, Literal, overload

from al5d_fw.fixmath.inputs import int_scalar, is_array
from al5d_fw.fixmath.tables import ATAN_LIST

if TYPE_CHECKING:
    import numpy as np
    import numpy.typing as npt

    from al5d_fw.fixmath.atan2_np import ATAN_TABLE_I32 as ATAN_TABLE_I32
    from al5d_fw.fixmath.atan2_np import Uint16Array
    from al5d_fw.fixmath.atan2_np import atan_table_step as atan_table_step

AtanProfile = Literal["lerp", "nolerp"]
ATAN_PROFILES: tuple[AtanProfile, ...] = ("lerp", "nolerp")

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


def domain_error(x: object, y: object) -> ValueError:
    """The error for operands where the firmware's ``y << 12`` would overflow."""
    return ValueError(
        f"atan2_lookup({x}, {y}): |x| and |y| must be below 2**19 = {SAFE_LIMIT}, "
        "where the firmware's 32-bit 'y << 12' would overflow"
    )


ATAN_TABLE_LENGTH = 130
"""Entries of the atan table T[0..129] (T[129] is never read)."""


def _checked_kernel(lerp: bool, table: Sequence[int] = ATAN_LIST) -> Callable[[int, int], int]:
    """Steps 1-6 on two Python ints with the table ``table``; the domain is checked."""

    def atan2_scalar(x: int, y: int) -> int:
        if abs(x) >= SAFE_LIMIT or abs(y) >= SAFE_LIMIT:
            raise domain_error(x, y)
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
    table, as :func:`~al5d_fw.fixmath.atan2_np.atan_table_step` does for arrays.
    """
    lerp = _check_profile(profile)
    if table is None:
        return _SCALAR_KERNELS[profile]
    if len(table) != ATAN_TABLE_LENGTH:
        raise ValueError(f"the atan table has {ATAN_TABLE_LENGTH} entries, not {len(table)}")
    return _checked_kernel(lerp, tuple(table))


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
    if is_array(x) or is_array(y):
        from al5d_fw.fixmath import atan2_np

        return atan2_np.atan2_lookup_array(x, y, lerp)
    xi = x if type(x) is int else int_scalar(x, "atan2_lookup", "x")
    yi = y if type(y) is int else int_scalar(y, "atan2_lookup", "y")
    return _SCALAR_KERNELS[profile](xi, yi)


_MOVED = ("ATAN_TABLE_I32", "atan_table_step")
"""Vectorised names that moved to al5d_fw.fixmath.atan2_np."""


def __getattr__(name: str) -> object:
    """The names of :data:`_MOVED`, from al5d_fw.fixmath.atan2_np (imported when asked for)."""
    if name in _MOVED:
        from al5d_fw.fixmath import atan2_np

        return getattr(atan2_np, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
