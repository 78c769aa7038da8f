"""Whole-domain lookup arrays of the fixed-point routines, for the vectorised kinematics.

A table, the firmware's or a user's (:class:`~al5d_fw.fixmath.table_file.Table`, read from a
table file), becomes the two lookup arrays the vectorised kinematics use:

- :func:`sine_lut`: the Q15 sine of every binary angle of one turn, u = 0..0x7FFF (the
  kinematics only ever pass ``angle & 0x7FFF``), int32, computed with the steps of
  FIXMATH.md 1 (``cmsis-cubic``) or 2 (``cmsis-linear``) on the given table.
- :func:`atan_lut`: the octant-0 result ``v >> 3`` of atan2Lookup for every t = 0..4095
  (FIXMATH.md 3 steps 5-6), int32, with or without the interpolation.

For the firmware's own tables (``table=None``) both arrays are taken from al5d_fw.fixmath's
vectorised routines themselves, so they are bit-identical to the scalar port by construction;
for a user's table the same array kernels run on that table (fixmath's sin_q15_on_table and
atan_table_step).
"""

from __future__ import annotations

from functools import cache

import numpy as np
import numpy.typing as npt

from al5d_fw.fixmath import AtanProfile, SineProfile, atan2_lookup, sin_q15
from al5d_fw.fixmath.atan2_np import atan_table_step
from al5d_fw.fixmath.sine_np import sin_q15_on_table
from al5d_fw.fixmath.table_file import Table

Int32Array = npt.NDArray[np.int32]

TURN = 1 << 15
"""Binary angles of one turn (the sine LUT's length)."""
ATAN_STEPS = 4096
"""t = floor(4096 y / x) takes 0..4095 (the atan LUT's length)."""


def sine_on_table(table: Table, x: Int32Array) -> Int32Array:
    """The Q15 sine (int32) of int32 binary angles ``x`` computed on a user's ``table``."""
    if table.kind == "atan":
        raise ValueError(f"a {table.kind} table is not a sine table")
    values = np.array(table.values, dtype=np.int32)
    return sin_q15_on_table(x, values, table.kind).astype(np.int32)


@cache
def sine_lut(profile: SineProfile, table: Table | None = None) -> Int32Array:
    """Q15 sine (int32) of u = 0..0x7FFF under ``profile``, on ``table`` if given.

    A table of another profile's kind is refused (ValueError). Read-only; cached.
    """
    turn = np.arange(TURN, dtype=np.int32)
    if table is None:
        lut = sin_q15(turn, profile).astype(np.int32)
    elif table.kind != profile:
        raise ValueError(f"a {table.kind} table does not fit the {profile} sine")
    else:
        lut = sine_on_table(table, turn)
    lut.setflags(write=False)
    return lut


@cache
def atan_lut(profile: AtanProfile, table: Table | None = None) -> Int32Array:
    """atan2Lookup's octant-0 result v >> 3 (int32) for t = 0..4095. Read-only; cached.

    Without a table it is atan2_lookup(4096, t) of al5d_fw.fixmath (octant 0, t = y exactly).
    """
    t = np.arange(ATAN_STEPS, dtype=np.int32)
    if table is None:
        x = np.full(ATAN_STEPS, ATAN_STEPS, dtype=np.int32)
        lut = atan2_lookup(x, t, profile).astype(np.int32)
    elif table.kind != "atan":
        raise ValueError(f"a {table.kind} table is not an atan table")
    else:
        lut = atan_table_step(t, np.array(table.values, dtype=np.int32), profile == "lerp")
    lut.setflags(write=False)
    return lut
