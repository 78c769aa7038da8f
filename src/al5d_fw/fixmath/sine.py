"""Q15 sine and cosine of a binary angle, as CMSIS-DSP computes them (FIXMATH.md 1-2).

Input: int16 binary angle, 32768 counts = 2 pi ("q15 turns"; 0..0x7FFF is one turn).
Output: Q15 (int16, 32767 ~ +1.0). Two profiles:

- ``cmsis-cubic`` (default): CMSIS-DSP V1.4.1 and earlier, the thesis's library. A 259-entry
  table (one guard sample before 0, two after) and four-point Lagrange (cubic) interpolation,
  with the index clamp ``max(n, 0)`` of V1.4.1. Cosine is sin((x + 0x2000) & 0x7FFF).
- ``cmsis-linear``: CMSIS-DSP V1.4.2 and later (and PyPI ``cmsisdsp``): a 513-entry table and
  linear interpolation; the input is taken modulo 32768; every output is even.

The scalar path (Python ints) and the vectorised path (numpy, int32 like the C) are two
renderings of the same integer steps and agree bit for bit on every int16 input.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Literal, overload

import numpy as np
import numpy.typing as npt

from al5d_fw.fixmath.blocks import map_blocks
from al5d_fw.fixmath.inputs import int_array, int_scalar
from al5d_fw.fixmath.tables import (
    SINE_CUBIC_LIST,
    SINE_CUBIC_TABLE,
    SINE_LINEAR_LIST,
    SINE_LINEAR_TABLE,
)

SineProfile = Literal["cmsis-cubic", "cmsis-linear"]
SINE_PROFILES: tuple[SineProfile, ...] = ("cmsis-cubic", "cmsis-linear")

Int16Array = npt.NDArray[np.int16]

QUARTER_TURN = 0x2000
"""pi / 2 as a binary angle."""
TURN_MASK = 0x7FFF
"""Reduces a binary angle to one turn (0..2 pi)."""

ONE_THIRD_Q15 = 0x2AAA  # 10922
ONE_SIXTH_Q15 = 0x1555  # 5461
ONE_Q15 = 0x7FFF  # 32767, CMSIS's "1"

_CUBIC_I32 = SINE_CUBIC_TABLE.astype(np.int32)
_LINEAR_I32 = SINE_LINEAR_TABLE.astype(np.int32)


def _check_int16_scalar(x: object, routine: str) -> int:
    """An int or numpy integer angle in the int16 range as an int (TypeError, ValueError)."""
    angle = x if type(x) is int else int_scalar(x, routine, "the angle")
    if not -32768 <= angle <= 32767:
        raise ValueError(f"angle {angle} is outside the int16 range -32768..32767")
    return angle


def _as_int32_angles(x: npt.NDArray[np.generic], routine: str) -> npt.NDArray[np.int32]:
    int_array(x, routine, "the angles")
    if np.can_cast(x.dtype, np.int16):
        return x.astype(np.int32)
    if x.size and (int(x.min()) < -32768 or int(x.max()) > 32767):
        raise ValueError("angles must lie in the int16 range -32768..32767")
    return x.astype(np.int32)


def _cubic_weights(f: int) -> tuple[int, int, int, int]:
    """FIXMATH.md 1 step 5: the Lagrange weights (Q15) of the Q15 fraction ``f``."""
    f2 = (f * f) >> 15
    f3 = (f2 * f) >> 15
    wa = (f2 >> 1) - ((ONE_SIXTH_Q15 * f3 + ONE_THIRD_Q15 * f) >> 15)
    wb = (f3 >> 1) - f2 - (f >> 1) + ONE_Q15
    wc = ((f2 - f3) >> 1) + f
    wd = (ONE_SIXTH_Q15 * (f3 - f)) >> 15
    return wa, wb, wc, wd


_CUBIC_WEIGHTS: tuple[tuple[int, int, int, int], ...] = tuple(
    _cubic_weights(r << 8) for r in range(-127, 128)
)
"""The weights depend on the remainder r = x - 128 tdiv(x, 128) (-127..127) alone, so they
are computed once per remainder (index r + 127), for the scalar and the array path."""
_CUBIC_WEIGHT_ARRAYS = tuple(np.array(w, dtype=np.int32) for w in zip(*_CUBIC_WEIGHTS, strict=True))


def _cubic_kernel(s: Sequence[int]) -> Callable[[int], int]:
    """FIXMATH.md 1 on one int16 angle with the 259-entry table ``s``; intermediates fit
    in int32 as in the C."""
    weights = _CUBIC_WEIGHTS

    def sin_cubic(x: int) -> int:
        n0 = -((-x) >> 7) if x < 0 else x >> 7  # tdiv(x, 128): truncation toward zero
        wa, wb, wc, wd = weights[x - (n0 << 7) + 127]
        n = n0 if n0 > 0 else 0  # V1.4.1 index clamp
        acc = (s[n] * wa + s[n + 1] * wb + s[n + 2] * wc + s[n + 3] * wd) >> 15
        return -32768 if acc < -32768 else 32767 if acc > 32767 else acc

    return sin_cubic


_sin_cubic_scalar = _cubic_kernel(SINE_CUBIC_LIST)


def _sin_cubic_array(
    x: npt.NDArray[np.int32], table: npt.NDArray[np.int32] = _CUBIC_I32
) -> Int16Array:
    """Vectorised FIXMATH.md 1 in int32 arithmetic (numpy ``>>`` is arithmetic)."""
    n0 = (x + ((x >> 31) & 127)) >> 7  # tdiv(x, 128), the compiler's bias-then-shift
    i = x - (n0 << 7) + 127
    n = np.maximum(n0, 0)
    s, (wa, wb, wc, wd) = table, _CUBIC_WEIGHT_ARRAYS
    acc = np.take(s, n) * np.take(wa, i)  # np.take: a much faster gather than indexing
    acc += np.take(s, n + 1) * np.take(wb, i)
    acc += np.take(s, n + 2) * np.take(wc, i)
    acc += np.take(s, n + 3) * np.take(wd, i)
    result: Int16Array = np.clip(acc >> 15, -32768, 32767).astype(np.int16)
    return result


def _linear_kernel(m: Sequence[int]) -> Callable[[int], int]:
    """FIXMATH.md 2 with the 513-entry table ``m``, on an angle already reduced to
    0..0x7FFF."""

    def sin_linear(u: int) -> int:
        i = u >> 6
        f = (u & 63) << 9
        p = ((32768 - f) * m[i]) >> 16
        return ((p * 65536 + f * m[i + 1]) >> 16) * 2

    return sin_linear


_sin_linear_scalar = _linear_kernel(SINE_LINEAR_LIST)


def _sin_linear_array(
    u: npt.NDArray[np.int32], table: npt.NDArray[np.int32] = _LINEAR_I32
) -> Int16Array:
    """Vectorised FIXMATH.md 2 on angles already reduced to 0..0x7FFF."""
    m = table
    i = u >> 6
    f = (u & 63) << 9
    p = ((32768 - f) * np.take(m, i)) >> 16
    result: Int16Array = (((p * 65536 + f * np.take(m, i + 1)) >> 16) * 2).astype(np.int16)
    return result


_SCALAR_KERNELS: dict[str, Callable[[int], int]] = {
    "cmsis-cubic": _sin_cubic_scalar,
    "cmsis-linear": _sin_linear_scalar,
}


SINE_TABLE_LENGTHS: dict[str, int] = {"cmsis-cubic": 259, "cmsis-linear": 513}
"""Entries of each profile's table: S[0..258], M[0..512]."""


def sin_q15_kernel(
    profile: SineProfile = "cmsis-cubic", table: Sequence[int] | None = None
) -> Callable[[int], int]:
    """The scalar sine of one profile, for ported code that resolves its profile once.

    The kernel takes a Python int binary angle already reduced to one turn (0..0x7FFF),
    unchecked, and gives what :func:`sin_q15` gives for it; with ``table`` (the profile's
    259 or 513 int16 entries, e.g. a user's table file) it computes the same steps on that
    table, as :func:`sin_q15_on_table` does for arrays.
    """
    if profile not in _SCALAR_KERNELS:
        raise _unknown_profile(profile)
    if table is None:
        return _SCALAR_KERNELS[profile]
    if len(table) != SINE_TABLE_LENGTHS[profile]:
        raise ValueError(
            f"a {profile} sine table has {SINE_TABLE_LENGTHS[profile]} entries, not {len(table)}"
        )
    factory = _cubic_kernel if profile == "cmsis-cubic" else _linear_kernel
    return factory(tuple(table))


@overload
def sin_q15(x: int, profile: SineProfile = "cmsis-cubic") -> int: ...
@overload
def sin_q15(x: npt.NDArray[np.integer], profile: SineProfile = "cmsis-cubic") -> Int16Array: ...
def sin_q15(
    x: int | npt.NDArray[np.integer], profile: SineProfile = "cmsis-cubic"
) -> int | Int16Array:
    """arm_sin_q15: Q15 sine of an int16 binary angle (32768 = 2 pi): an int or numpy
    integer scalar gives an int, an integer array an int16 array; anything else (bool,
    float, str, list) is a TypeError.

    Under ``cmsis-cubic`` inputs x <= -128 hit V1.4.1's index clamp and give meaningless
    values, reproduced as the C computes them; the firmware never passes them.
    """
    if isinstance(x, np.ndarray):
        angles = _as_int32_angles(x, "sin_q15")
        if profile == "cmsis-cubic":
            return map_blocks(_sin_cubic_array, np.int16, angles)
        if profile == "cmsis-linear":
            reduced = angles & TURN_MASK
            return map_blocks(_sin_linear_array, np.int16, reduced)
        raise _unknown_profile(profile)
    x = _check_int16_scalar(x, "sin_q15")
    if profile == "cmsis-cubic":
        return _sin_cubic_scalar(x)
    if profile == "cmsis-linear":
        return _sin_linear_scalar(x & TURN_MASK)
    raise _unknown_profile(profile)


def sin_q15_on_table(
    x: npt.NDArray[np.int32], table: npt.NDArray[np.int32], profile: SineProfile
) -> Int16Array:
    """The array path of :func:`sin_q15` on int32 angles (unchecked) with ``table`` (int32,
    the profile's 259 or 513 entries) in place of the generated one: for studies of a
    changed table (al5d_fw.analysis.tables)."""
    if profile == "cmsis-cubic":
        return _sin_cubic_array(x, table)
    if profile == "cmsis-linear":
        return _sin_linear_array(x & TURN_MASK, table)
    raise _unknown_profile(profile)


@overload
def cos_q15(x: int, profile: SineProfile = "cmsis-cubic") -> int: ...
@overload
def cos_q15(x: npt.NDArray[np.integer], profile: SineProfile = "cmsis-cubic") -> Int16Array: ...
def cos_q15(
    x: int | npt.NDArray[np.integer], profile: SineProfile = "cmsis-cubic"
) -> int | Int16Array:
    """Q15 cosine of an int16 binary angle: the sine of (x + 0x2000) reduced to one turn.

    For ``cmsis-cubic`` this is the thesis's cos(x) = sin(x + pi/2) with the sum masked to
    15 bits; for ``cmsis-linear`` it is arm_cos_q15 of current CMSIS-DSP (the same rule).
    """
    if profile not in SINE_PROFILES:
        raise _unknown_profile(profile)
    if isinstance(x, np.ndarray):
        return sin_q15((_as_int32_angles(x, "cos_q15") + QUARTER_TURN) & TURN_MASK, profile)
    return sin_q15((_check_int16_scalar(x, "cos_q15") + QUARTER_TURN) & TURN_MASK, profile)


def _unknown_profile(profile: str) -> ValueError:
    return ValueError(f"unknown sine profile {profile!r}; choose one of {', '.join(SINE_PROFILES)}")
