"""Bit-exact fixed-point maths of the firmware (FIXMATH.md) and C integer semantics.

Binary angles: 32768 counts = 2 pi ("q15 turns"). Q15: int16 fraction, 32767 ~ +1.0.
Each routine takes a scalar and returns a scalar, or takes a numpy array and returns an
array; the two paths agree bit for bit. The integer routines (sin_q15, cos_q15,
atan2_lookup) take ints or numpy integers and integer arrays, sqrt_f32 ints or floats and
floating arrays; any other type (bool, a float for an integer, str, list) is a TypeError
naming the routine (al5d_fw.fixmath.inputs), never coerced.

Ported code calls the scalar kernels (sin_q15_kernel, atan2_lookup_kernel, sqrt_f32_kernel),
which need no numpy; the array paths live in the ``*_np`` modules (sine_np, atan2_np,
tables_np) and numpy is imported only when an array is first passed (or sqrt_f32 called).
"""

from al5d_fw.fixmath.atan2 import ATAN_PROFILES, AtanProfile, atan2_lookup, atan2_lookup_kernel
from al5d_fw.fixmath.sine import SINE_PROFILES, SineProfile, cos_q15, sin_q15, sin_q15_kernel
from al5d_fw.fixmath.sqrt import sqrt_f32, sqrt_f32_kernel

__all__ = [
    "ATAN_PROFILES",
    "SINE_PROFILES",
    "AtanProfile",
    "SineProfile",
    "atan2_lookup",
    "atan2_lookup_kernel",
    "cos_q15",
    "sin_q15",
    "sin_q15_kernel",
    "sqrt_f32",
    "sqrt_f32_kernel",
]
