"""fixmath.c_float.f32: float32 arithmetic in Python floats, bit for bit numpy.float32's."""

from __future__ import annotations

import math
import operator
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from al5d_fw.fixmath.c_float import f32
from al5d_fw.fixmath.sqrt import sqrt_f32_kernel

OPERATIONS: dict[str, Callable[[Any, Any], Any]] = {
    "+": operator.add,
    "-": operator.sub,
    "*": operator.mul,
    "/": operator.truediv,
}
singles = st.floats(width=32, allow_nan=True, allow_infinity=True)


def bits(value: float) -> int:
    """The float32 bit pattern of a float32 value (NaNs all alike: their payloads vary)."""
    return -1 if math.isnan(value) else int(np.float32(value).view(np.uint32))


def random_singles(n: int, seed: int) -> np.ndarray:
    """``n`` float32 values from uniformly drawn bit patterns (subnormals, inf, NaN too)."""
    patterns = np.random.default_rng(seed).integers(0, 1 << 32, n, dtype=np.uint64)
    return patterns.astype(np.uint32).view(np.float32)


def numpy_result(symbol: str, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    with np.errstate(all="ignore"):
        result: np.ndarray = OPERATIONS[symbol](a, b).astype(np.float32)
    return result


def python_result(symbol: str, a: float, b: float) -> float:
    """The scalar port's way: the operation in double, then f32."""
    return f32(OPERATIONS[symbol](a, b))


@pytest.mark.parametrize("symbol", OPERATIONS)
def test_operations_match_numpy_float32_on_random_bit_patterns(symbol: str) -> None:
    a, b = random_singles(20_000, 1), random_singles(20_000, 2)
    b[b == 0] = 1.0  # Python raises for x / 0 (C gives inf); the port never divides by 0
    want = numpy_result(symbol, a, b)
    got = [python_result(symbol, x, y) for x, y in zip(a.tolist(), b.tolist(), strict=True)]
    assert [bits(v) for v in got] == [bits(v) for v in want.tolist()]


@given(singles, singles.filter(lambda v: v != 0))
def test_operations_match_numpy_float32(a: float, b: float) -> None:
    for symbol in OPERATIONS:
        want = numpy_result(symbol, np.array([a], np.float32), np.array([b], np.float32))
        assert bits(python_result(symbol, a, b)) == bits(float(want[0]))


@given(st.floats() | st.integers(min_value=-(2**31), max_value=2**31))
def test_conversion_rounds_as_numpy(value: float) -> None:
    with np.errstate(over="ignore"):
        want = float(np.float32(value))
    assert bits(f32(value)) == bits(want)


def test_rounding_beyond_the_range_gives_infinity() -> None:
    largest = float(np.finfo(np.float32).max)
    assert f32(largest * (1 + 2**-25)) == largest  # below half an ulp above: rounds down
    assert f32(largest * (1 + 2**-23)) == math.inf
    assert f32(-1e300) == -math.inf
    assert f32(math.inf) == math.inf and math.isnan(f32(math.nan))
    assert f32(2**-150) == 0.0 and f32(2**-149) == 2**-149  # subnormals as numpy's


def test_sqrt_kernel_matches_numpy_on_random_bit_patterns() -> None:
    values = random_singles(50_000, 3)
    with np.errstate(invalid="ignore"):
        want = np.where(values > 0, np.sqrt(values), np.float32(0.0)).astype(np.float32)
    got = [sqrt_f32_kernel(v) for v in values.tolist()]
    assert [s for s, _ in got] == [0 if v > 0 else -1 for v in values.tolist()]
    assert [bits(r) for _, r in got] == [bits(v) for v in want.tolist()]
