"""Q15 sine and cosine of a binary angle, as CMSIS-DSP computes them (FIXMATH.md 1-2).

Input: int16 binary angle, 32768 counts = 2 pi ("q15 turns"; 0..0x7FFF is one turn).
Output: Q15 (int16, 32767 ~ +1.0). Two profiles:

- ``cmsis-cubic`` (default): CMSIS-DSP V1.4.1 and earlier, the thesis's library. A 259-entry
  table (one guard sample before 0, two after) and four-point Lagrange (cubic) interpolation,
  with the index clamp ``max(n, 0)`` of V1.4.1. Cosine is sin((x + 0x2000) & 0x7FFF).
- ``cmsis-linear``: CMSIS-DSP V1.4.2 and later (and PyPI ``cmsisdsp``): a 513-entry table and
  linear interpolation; the input is taken modulo 32768; every output is even.

The scalar path (Python ints, no numpy: the firmware's) and the vectorised path (numpy, int32
like the C; al5d_fw.fixmath.sine_np, imported when an array is first passed) are two
renderings of the same integer steps and agree bit for bit on every int16 input.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Literal, overload

from al5d_fw.fixmath.inputs import int_scalar, is_array
from al5d_fw.fixmath.tables import SINE_CUBIC_LIST, SINE_LINEAR_LIST

if TYPE_CHECKING:
    import numpy as np
    import numpy.typing as npt

    from al5d_fw.fixmath.sine_np import Int16Array
    from al5d_fw.fixmath.sine_np import sin_q15_on_table as sin_q15_on_table

SineProfile = Literal["cmsis-cubic", "cmsis-linear"]
SINE_PROFILES: tuple[SineProfile, ...] = ("cmsis-cubic", "cmsis-linear")

QUARTER_TURN = 0x2000
"""pi / 2 as a binary angle."""
TURN_MASK = 0x7FFF
"""Reduces a binary angle to one turn (0..2 pi)."""

ONE_THIRD_Q15 = 0x2AAA  # 10922
ONE_SIXTH_Q15 = 0x1555  # 5461
ONE_Q15 = 0x7FFF  # 32767, CMSIS's "1"


def _check_int16_scalar(x: object, routine: str) -> int:
    """An int or numpy integer angle in the int16 range as an int (TypeError, ValueError)."""
    angle = x if type(x) is int else int_scalar(x, routine, "the angle")
    if not -32768 <= angle <= 32767:
        raise ValueError(f"angle {angle} is outside the int16 range -32768..32767")
    return angle


def _cubic_weights(f: int) -> tuple[int, int, int, int]:
    """FIXMATH.md 1 step 5: the Lagrange weights (Q15) of the Q15 fraction ``f``."""
    f2 = (f * f) >> 15
    f3 = (f2 * f) >> 15
    wa = (f2 >> 1) - ((ONE_SIXTH_Q15 * f3 + ONE_THIRD_Q15 * f) >> 15)
    wb = (f3 >> 1) - f2 - (f >> 1) + ONE_Q15
    wc = ((f2 - f3) >> 1) + f
    wd = (ONE_SIXTH_Q15 * (f3 - f)) >> 15
    return wa, wb, wc, wd


CUBIC_WEIGHTS: tuple[tuple[int, int, int, int], ...] = tuple(
    _cubic_weights(r << 8) for r in range(-127, 128)
)
"""The weights depend on the remainder r = x - 128 tdiv(x, 128) (-127..127) alone, so they
are computed once per remainder (index r + 127), for the scalar and the array path."""


def _cubic_kernel(s: Sequence[int]) -> Callable[[int], int]:
    """FIXMATH.md 1 on one int16 angle with the 259-entry table ``s``; intermediates fit
    in int32 as in the C."""
    weights = CUBIC_WEIGHTS

    def sin_cubic(x: int) -> int:
        n0 = -((-x) >> 7) if x < 0 else x >> 7  # tdiv(x, 128): truncation toward zero
        wa, wb, wc, wd = weights[x - (n0 << 7) + 127]
        n = n0 if n0 > 0 else 0  # V1.4.1 index clamp
        acc = (s[n] * wa + s[n + 1] * wb + s[n + 2] * wc + s[n + 3] * wd) >> 15
        return -32768 if acc < -32768 else 32767 if acc > 32767 else acc

    return sin_cubic


_sin_cubic_scalar = _cubic_kernel(SINE_CUBIC_LIST)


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
    table, as :func:`~al5d_fw.fixmath.sine_np.sin_q15_on_table` does for arrays.
    """
    if profile not in _SCALAR_KERNELS:
        raise unknown_profile(profile)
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
    if is_array(x):
        from al5d_fw.fixmath import sine_np

        return sine_np.sin_q15_array(x, profile, "sin_q15")
    x = _check_int16_scalar(x, "sin_q15")
    if profile == "cmsis-cubic":
        return _sin_cubic_scalar(x)
    if profile == "cmsis-linear":
        return _sin_linear_scalar(x & TURN_MASK)
    raise unknown_profile(profile)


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
        raise unknown_profile(profile)
    if is_array(x):
        from al5d_fw.fixmath import sine_np

        return sine_np.cos_q15_array(x, profile)
    return sin_q15((_check_int16_scalar(x, "cos_q15") + QUARTER_TURN) & TURN_MASK, profile)


def unknown_profile(profile: str) -> ValueError:
    """The error for a sine profile that is not one of SINE_PROFILES."""
    return ValueError(f"unknown sine profile {profile!r}; choose one of {', '.join(SINE_PROFILES)}")


def __getattr__(name: str) -> object:
    """sin_q15_on_table, which moved to al5d_fw.fixmath.sine_np (imported when asked for)."""
    if name == "sin_q15_on_table":
        from al5d_fw.fixmath import sine_np

        return sine_np.sin_q15_on_table
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
