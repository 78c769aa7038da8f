"""The lookup tables of al5d_fw.fixmath.tables as read-only numpy arrays, for the
vectorised routines: the same values, from the same tuples."""

from __future__ import annotations

from typing import TypeVar

import numpy as np
import numpy.typing as npt

from al5d_fw.fixmath.tables import ATAN_LIST, SINE_CUBIC_LIST, SINE_LINEAR_LIST

Int16Table = npt.NDArray[np.int16]
Uint16Table = npt.NDArray[np.uint16]

Entry = TypeVar("Entry", bound=np.generic)


def _frozen(values: tuple[int, ...], dtype: type[Entry]) -> npt.NDArray[Entry]:
    table: npt.NDArray[Entry] = np.array(values, dtype=dtype)
    table.setflags(write=False)
    return table


SINE_CUBIC_TABLE: Int16Table = _frozen(SINE_CUBIC_LIST, np.int16)
"""S[0..258] (tables.SINE_CUBIC_LIST), int16."""
SINE_LINEAR_TABLE: Int16Table = _frozen(SINE_LINEAR_LIST, np.int16)
"""M[0..512] (tables.SINE_LINEAR_LIST), int16."""
ATAN_TABLE: Uint16Table = _frozen(ATAN_LIST, np.uint16)
"""T[0..129] (tables.ATAN_LIST), uint16."""
