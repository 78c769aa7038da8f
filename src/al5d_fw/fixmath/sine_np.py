"""The vectorised Q15 sine (FIXMATH.md 1-2): al5d_fw.fixmath.sine's steps on numpy arrays.

The array path of :func:`~al5d_fw.fixmath.sine.sin_q15` and :func:`~al5d_fw.fixmath.sine.cos_q15`
(which call :func:`sin_q15_array` for an array argument): the same integer steps as the
scalar kernels of al5d_fw.fixmath.sine, in int32 like the C, bit for bit the same on every
int16 input.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from al5d_fw.fixmath.blocks import map_blocks
from al5d_fw.fixmath.inputs import int_array
from al5d_fw.fixmath.sine import (
    CUBIC_WEIGHTS,
    QUARTER_TURN,
    TURN_MASK,
    SineProfile,
    unknown_profile,
)
from al5d_fw.fixmath.tables_np import SINE_CUBIC_TABLE, SINE_LINEAR_TABLE

Int16Array = npt.NDArray[np.int16]

_CUBIC_I32 = SINE_CUBIC_TABLE.astype(np.int32)
_LINEAR_I32 = SINE_LINEAR_TABLE.astype(np.int32)
_CUBIC_WEIGHT_ARRAYS = tuple(np.array(w, dtype=np.int32) for w in zip(*CUBIC_WEIGHTS, strict=True))
"""wa, wb, wc, wd of sine.CUBIC_WEIGHTS as four int32 arrays indexed by r + 127."""


def as_int32_angles(x: npt.NDArray[np.generic], routine: str) -> npt.NDArray[np.int32]:
    """Integer angles in the int16 range as int32 (TypeError, ValueError naming ``routine``)."""
    int_array(x, routine, "the angles")
    if np.can_cast(x.dtype, np.int16):
        return x.astype(np.int32)
    if x.size and (int(x.min()) < -32768 or int(x.max()) > 32767):
        raise ValueError("angles must lie in the int16 range -32768..32767")
    return x.astype(np.int32)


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


def sin_q15_array(x: npt.NDArray[np.integer], profile: SineProfile, routine: str) -> Int16Array:
    """:func:`~al5d_fw.fixmath.sine.sin_q15` of an integer array (checked; errors name
    ``routine``)."""
    angles = as_int32_angles(x, routine)
    if profile == "cmsis-cubic":
        return map_blocks(_sin_cubic_array, np.int16, angles)
    if profile == "cmsis-linear":
        return map_blocks(_sin_linear_array, np.int16, angles & TURN_MASK)
    raise unknown_profile(profile)


def cos_q15_array(x: npt.NDArray[np.integer], profile: SineProfile) -> Int16Array:
    """:func:`~al5d_fw.fixmath.sine.cos_q15` of an integer array: the sine of
    (x + 0x2000) reduced to one turn."""
    return sin_q15_array(
        (as_int32_angles(x, "cos_q15") + QUARTER_TURN) & TURN_MASK, profile, "cos_q15"
    )


def sin_q15_on_table(
    x: npt.NDArray[np.int32], table: npt.NDArray[np.int32], profile: SineProfile
) -> Int16Array:
    """The array path of :func:`~al5d_fw.fixmath.sine.sin_q15` on int32 angles (unchecked)
    with ``table`` (int32, the profile's 259 or 513 entries) in place of the generated one:
    for studies of a changed table (al5d_fw.analysis.tables)."""
    if profile == "cmsis-cubic":
        return _sin_cubic_array(x, table)
    if profile == "cmsis-linear":
        return _sin_linear_array(x & TURN_MASK, table)
    raise unknown_profile(profile)
