"""Type checks of the public fixmath routines' arguments (the scalar kernels skip them).

Integer routines (sin_q15, cos_q15, atan2_lookup) take a Python ``int`` or a numpy integer
scalar, or an integer numpy array; sqrt_f32 takes a Python or numpy int or float scalar, or
a floating numpy array. Everything else (bools, floats where an integer is due, strings,
lists) is a TypeError naming the routine: nothing is coerced silently.

None of this imports numpy: a numpy value (array or scalar) exists only once something has
imported numpy, so :func:`is_array` and the scalar checks look it up in ``sys.modules``. The
firmware's scalar path then runs without numpy.
"""

from __future__ import annotations

import sys
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import numpy as np
    import numpy.typing as npt
    from typing_extensions import TypeIs


def is_array(value: object) -> TypeIs[np.ndarray[Any, Any]]:
    """True for a numpy array (numpy is not imported for the answer)."""
    numpy = sys.modules.get("numpy")
    return numpy is not None and isinstance(value, numpy.ndarray)


def _is_numpy_integer(value: object) -> TypeIs[np.integer[Any]]:
    """True for a numpy integer scalar (numpy is not imported for the answer)."""
    numpy = sys.modules.get("numpy")
    return numpy is not None and isinstance(value, numpy.integer)


def _kind(value: object) -> str:
    if is_array(value):
        return f"an array of dtype {value.dtype}"
    return type(value).__name__


def int_scalar(value: object, routine: str, what: str) -> int:
    """``value`` as a Python int: an int or numpy integer scalar (not a bool), else TypeError."""
    if isinstance(value, int) and not isinstance(value, bool):
        return int(value)
    if _is_numpy_integer(value):
        return int(value)
    raise TypeError(
        f"{routine}: {what} must be an int, a numpy integer or an integer numpy array, "
        f"not {_kind(value)}"
    )


def int_array(value: npt.NDArray[np.generic], routine: str, what: str) -> None:
    """TypeError naming ``routine`` unless ``value`` has an integer dtype (bool is not one)."""
    import numpy as np

    if not np.issubdtype(value.dtype, np.integer):
        raise TypeError(f"{routine}: {what} must be an integer array, not {_kind(value)}")


def float32_scalar(value: object, routine: str) -> np.float32:
    """``value`` converted to float32 as a C call converts its argument (round to nearest;
    beyond the range inf, with numpy's overflow RuntimeWarning): an int, float, numpy
    integer or numpy floating scalar (not a bool, not complex), else TypeError naming
    ``routine``. The result is a numpy value: numpy is imported here."""
    import numpy as np

    if isinstance(value, int | float | np.integer | np.floating) and not isinstance(value, bool):
        return np.float32(value)
    raise TypeError(
        f"{routine}: the input must be an int or float scalar or a floating numpy array, "
        f"not {_kind(value)}"
    )
