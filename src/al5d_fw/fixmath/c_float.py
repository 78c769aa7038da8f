"""C ``float`` semantics for the scalar port: IEEE single precision in Python floats.

The board has no FPU; its soft-float library rounds every float operation to IEEE single
precision (round to nearest, ties to even). The scalar port holds float32 values in Python
floats and writes each operation as ``f32(a * b)``, ``f32(a / b)``, ``f32(a - b)``: the
operation in double, then :func:`f32`. For +, -, * and / of two float32 values (and for
sqrt) that is exactly the float32 operation: a double's 53 bits are more than twice the
single's 24 plus 2, so the second rounding never changes the result. The vectorised code
uses numpy.float32 arrays; the two agree bit for bit (tests/fixmath/test_c_float.py).
"""

from __future__ import annotations

import math
import struct

_SINGLE = struct.Struct("f")


def f32(value: float) -> float:
    """``(float)value``: ``value`` rounded to the nearest float32 (an int first to double,
    exactly below 2**53); beyond the float32 range +-inf, NaN stays NaN."""
    try:
        single: float = _SINGLE.unpack(_SINGLE.pack(value))[0]
    except OverflowError:  # rounds beyond FLT_MAX: C gives +-inf
        return math.copysign(math.inf, value)
    return single
