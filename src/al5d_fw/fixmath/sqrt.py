"""arm_sqrt_f32 of CMSIS-DSP on a Cortex-M3 without FPU (FIXMATH.md 4).

``arm_status arm_sqrt_f32(float32_t in, float32_t *pOut)``: for in > 0 the output is the C
library's sqrtf(in), IEEE single precision correctly rounded, with status ARM_MATH_SUCCESS (0);
for every other input (negative, -0.0, +0.0, NaN) the output is 0.0 with status
ARM_MATH_ARGUMENT_ERROR (-1). All values are float32; a Python float argument is first
converted to float as a C call would (round to nearest).

:func:`sqrt_f32_kernel` is the scalar port's form (float32 values in Python floats, no
numpy, al5d_fw.fixmath.c_float); :func:`sqrt_f32` the public routine on numpy float32
scalars and arrays, which imports numpy when first called.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, overload

from al5d_fw.fixmath.c_float import f32
from al5d_fw.fixmath.inputs import float32_scalar, is_array

if TYPE_CHECKING:
    import numpy as np
    import numpy.typing as npt

    Float32Array = npt.NDArray[np.float32]
    Int32Array = npt.NDArray[np.int32]

ARM_MATH_SUCCESS = 0
ARM_MATH_ARGUMENT_ERROR = -1


def sqrt_f32_kernel(value: float) -> tuple[int, float]:
    """arm_sqrt_f32 of a float32 value held in a Python float (unchecked), for ported code:
    (status, root), the root a float32 value too. sqrt in double rounded to float32 is
    sqrtf's correctly rounded result (al5d_fw.fixmath.c_float)."""
    if value > 0:
        return ARM_MATH_SUCCESS, f32(math.sqrt(value))
    return ARM_MATH_ARGUMENT_ERROR, 0.0


@overload
def sqrt_f32(value: float | np.floating | np.integer) -> tuple[int, np.float32]: ...
@overload
def sqrt_f32(value: npt.NDArray[np.floating]) -> tuple[Int32Array, Float32Array]: ...
def sqrt_f32(
    value: float | np.floating | np.integer | npt.NDArray[np.floating],
) -> tuple[int, np.float32] | tuple[Int32Array, Float32Array]:
    """Return (status, sqrt) in float32; (-1, 0.0) unless the input is > 0.

    A scalar (int, float, numpy integer or floating; not bool) gives (int, np.float32); a
    floating numpy array gives (int32 array, float32 array). Lists and every other type
    are a TypeError: pass ``np.asarray(values, dtype=np.float32)`` for many values.
    """
    import numpy as np

    if is_array(value):
        return _sqrt_array(value)
    v32 = value if type(value) is np.float32 else float32_scalar(value, "sqrt_f32")
    status, root = sqrt_f32_kernel(float(v32))
    return status, np.float32(root)


def _sqrt_array(value: npt.NDArray[np.generic]) -> tuple[Int32Array, Float32Array]:
    import numpy as np

    if not np.issubdtype(value.dtype, np.floating):
        raise TypeError(f"sqrt_f32: the input must be a floating array, not dtype {value.dtype}")
    v = value.astype(np.float32, copy=False)
    positive = v > 0
    zero = np.float32(0.0)
    with np.errstate(invalid="ignore"):
        roots = np.where(positive, np.sqrt(v), zero).astype(np.float32)
    status = np.where(positive, ARM_MATH_SUCCESS, ARM_MATH_ARGUMENT_ERROR).astype(np.int32)
    return status, roots
