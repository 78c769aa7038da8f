"""C integer semantics for ported firmware code (ARM Cortex-M3, GCC, 32-bit ``int``).

Every helper accepts a Python ``int`` and returns an ``int``, or a numpy integer array and
returns an int64 array. Widths: int16_t/uint16_t/int32_t/uint32_t wrap modulo 2**bits as
the Cortex-M3 stores them; ``>>`` on a signed value is an arithmetic shift (GCC's
implementation-defined choice); ``/`` and ``%`` truncate toward zero (C99 6.5.5).

Python's ``//`` and ``%`` floor instead. They appear here only inside :func:`c_div` and
:func:`c_rem`, corrected to C's truncation; ported code calls these helpers instead.

The one float helper, :func:`f32_to_int32`, takes a float (or float array) and converts it
as C's ``(int32_t)`` cast does.

The scalar forms need no numpy (the firmware's path never imports it); the array forms
import it where they run (it is loaded anyway once an array exists).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, overload

from al5d_fw.fixmath.inputs import is_array

if TYPE_CHECKING:
    import numpy as np
    import numpy.typing as npt

    IntArray = npt.NDArray[np.integer]
    Int64Array = npt.NDArray[np.int64]

INT16_MIN, INT16_MAX = -(1 << 15), (1 << 15) - 1
INT32_MIN, INT32_MAX = -(1 << 31), (1 << 31) - 1
UINT16_MAX = (1 << 16) - 1
UINT32_MAX = (1 << 32) - 1


def _as_int64(value: IntArray) -> Int64Array:
    import numpy as np

    if not np.issubdtype(value.dtype, np.integer):
        raise TypeError(f"expected an integer array, got dtype {value.dtype}")
    return value.astype(np.int64, copy=False)


@overload
def wrap_signed(value: int, bits: int) -> int: ...
@overload
def wrap_signed(value: IntArray, bits: int) -> Int64Array: ...
def wrap_signed(value: int | IntArray, bits: int) -> int | Int64Array:
    """Two's-complement wrap of ``value`` to a signed ``bits``-wide integer (as a C store)."""
    half = 1 << (bits - 1)
    if is_array(value):
        return ((_as_int64(value) + half) & ((1 << bits) - 1)) - half
    return ((value + half) & ((1 << bits) - 1)) - half


@overload
def wrap_unsigned(value: int, bits: int) -> int: ...
@overload
def wrap_unsigned(value: IntArray, bits: int) -> Int64Array: ...
def wrap_unsigned(value: int | IntArray, bits: int) -> int | Int64Array:
    """Wrap ``value`` modulo 2**bits into 0..2**bits-1 (C conversion to an unsigned type)."""
    if is_array(value):
        return _as_int64(value) & ((1 << bits) - 1)
    return value & ((1 << bits) - 1)


@overload
def wrap_int16(value: int) -> int: ...
@overload
def wrap_int16(value: IntArray) -> Int64Array: ...
def wrap_int16(value: int | IntArray) -> int | Int64Array:
    """Conversion to int16_t: -32768..32767, wrapping."""
    return wrap_signed(value, 16)


@overload
def wrap_int32(value: int) -> int: ...
@overload
def wrap_int32(value: IntArray) -> Int64Array: ...
def wrap_int32(value: int | IntArray) -> int | Int64Array:
    """Conversion to int32_t: -2**31..2**31-1, wrapping."""
    return wrap_signed(value, 32)


@overload
def wrap_uint16(value: int) -> int: ...
@overload
def wrap_uint16(value: IntArray) -> Int64Array: ...
def wrap_uint16(value: int | IntArray) -> int | Int64Array:
    """Conversion to uint16_t: 0..65535, wrapping."""
    return wrap_unsigned(value, 16)


@overload
def wrap_uint32(value: int) -> int: ...
@overload
def wrap_uint32(value: IntArray) -> Int64Array: ...
def wrap_uint32(value: int | IntArray) -> int | Int64Array:
    """Conversion to uint32_t: 0..2**32-1, wrapping."""
    return wrap_unsigned(value, 32)


@overload
def c_div(a: int, b: int) -> int: ...
@overload
def c_div(a: IntArray, b: int | IntArray) -> Int64Array: ...
@overload
def c_div(a: int, b: IntArray) -> Int64Array: ...
def c_div(a: int | IntArray, b: int | IntArray) -> int | Int64Array:
    """C integer division ``a / b``: the quotient truncated toward zero.

    Raises ZeroDivisionError for a zero divisor (undefined in C), in the array form too.
    """
    if not (type(a) is int and type(b) is int) and (is_array(a) or is_array(b)):
        import numpy as np

        a64 = _as_int64(np.asarray(a))
        b64 = _as_int64(np.asarray(b))
        if np.any(b64 == 0):
            raise ZeroDivisionError("C division by zero")
        floor_q = a64 // b64
        toward_zero = (floor_q * b64 != a64) & ((a64 < 0) != (b64 < 0))
        quotient: Int64Array = floor_q + toward_zero
        return quotient
    if b == 0:
        raise ZeroDivisionError("C division by zero")
    q = abs(a) // abs(b)
    return q if (a < 0) == (b < 0) else -q


@overload
def c_rem(a: int, b: int) -> int: ...
@overload
def c_rem(a: IntArray, b: int | IntArray) -> Int64Array: ...
@overload
def c_rem(a: int, b: IntArray) -> Int64Array: ...
def c_rem(a: int | IntArray, b: int | IntArray) -> int | Int64Array:
    """C remainder ``a % b``: ``a - b * c_div(a, b)``, with the sign of ``a``."""
    return a - b * c_div(a, b)


@overload
def asr(value: int, shift: int) -> int: ...
@overload
def asr(value: IntArray, shift: int) -> Int64Array: ...
def asr(value: int | IntArray, shift: int) -> int | Int64Array:
    """Arithmetic shift right (GCC's ``>>`` on a signed operand): floor(value / 2**shift)."""
    if not 0 <= shift < 64:
        raise ValueError(f"shift count {shift} is outside 0..63")
    if is_array(value):
        return _as_int64(value) >> shift
    return value >> shift


@overload
def saturate(value: int, bits: int) -> int: ...
@overload
def saturate(value: IntArray, bits: int) -> Int64Array: ...
def saturate(value: int | IntArray, bits: int) -> int | Int64Array:
    """Clamp to the signed ``bits``-wide range, as the CMSIS __SSAT intrinsic."""
    low, high = -(1 << (bits - 1)), (1 << (bits - 1)) - 1
    if is_array(value):
        clipped: Int64Array = _as_int64(value).clip(low, high)
        return clipped
    return low if value < low else high if value > high else value


@overload
def sat16(value: int) -> int: ...
@overload
def sat16(value: IntArray) -> Int64Array: ...
def sat16(value: int | IntArray) -> int | Int64Array:
    """Clamp to int16_t: -32768..32767 (``__SSAT(value, 16)``)."""
    return saturate(value, 16)


@overload
def f32_to_int32(value: float | np.floating) -> int: ...
@overload
def f32_to_int32(value: npt.NDArray[np.floating]) -> Int64Array: ...
def f32_to_int32(value: float | np.floating | npt.NDArray[np.floating]) -> int | Int64Array:
    """C conversion ``(int32_t)f`` of a float: truncation toward zero (C99 6.3.1.4).

    NaN and values whose truncation lies outside int32 are undefined behaviour in C: they
    raise ValueError instead.
    """
    if is_array(value):
        import numpy as np

        if not np.issubdtype(value.dtype, np.floating):
            raise TypeError(f"expected a float array, got dtype {value.dtype}")
        truncated = np.trunc(value.astype(np.float64))
        if value.size and not (np.all(truncated >= INT32_MIN) and np.all(truncated <= INT32_MAX)):
            raise ValueError("float to int32 conversion of NaN or out-of-range values")
        return truncated.astype(np.int64)
    try:
        result = int(value)
    except (OverflowError, ValueError):
        result = INT32_MAX + 1  # infinity or NaN
    if not INT32_MIN <= result <= INT32_MAX:
        raise ValueError(f"(int32_t){value} is undefined in C: NaN or out of range")
    return result
