"""kinematic.c and the angle -> PWM conversion of pwm.c, vectorised over numpy arrays.

The same integer and float32 steps as :mod:`al5d_fw.firmware.kinematic` (the scalar port,
read side by side with docs/fixed-point.md "Kinematics") and as the C twin
tests/c_twin/al5d_kinematic.c, one array operation per C statement, on many poses at once:

- integers are int32 arrays, as the C's ``int32_t``; every intermediate fits (the bounds
  are in the scalar port's docstrings), so int32 wrap and Python's exact ints agree;
  ``>>`` is numpy's arithmetic shift (GCC's); C's truncating division by a positive
  constant is :func:`tdiv` (``//`` only on magnitudes, never on signed values);
- float32 values are np.float32 arrays, rounded at every operation; (float)i rounds to
  nearest (``astype``), (int32_t)f truncates (:func:`f32_to_int32`);
- the sine and atan2Lookup are the fixmath routines, tabulated over their whole domain
  (al5d_fw.analysis.tables): the sine of every binary angle of one turn, and the octant-0
  table step of atan2Lookup for every t = floor(4096 y / x).

Arrays: poses (n, 6) in the XYZABG order (x, y, z, alpha, beta, grip; int16 mm and degrees,
the wire's values), joint vectors (n, 6) (q0..q4 int32 centidegrees, q5 mm), match values
(n, 6) (MR1..MR6, PWM counts). The inverse kinematics returns a reason code per pose:
0 reachable, else 1 + the index of the failed check in kinematic.REASONS (the C twin's
status): 1 grip, 2 l == 0, 3 too far, 4 too close, 5..9 q0..q4 out of range.

Every :class:`~al5d_fw.firmware.fixed_point.KinematicsConfig` runs here as on the board:
the knobs change one documented step each, bit-identically to the scalar port (tests/analysis
check it on random configurations), and a configuration with C sources calls the user's
routines (al5d_fw.user_c) in batches: the sine and cosine once over one turn, atan2Lookup
and the square root once per block of lanes and call site, twin_kin_inverse once per call
(all poses in one request: :meth:`VectorKinematics.start_inverse` lets this process work
meanwhile), twin_kin_forward once per block of joint vectors, the match conversion once per
joint over every int16. Tabulating the sine and the match values assumes the user's routines
keep no state between calls (the board calls them one at a time, in the firmware's order).
The lanes a routine sees are the ones the firmware would call it on (no atan2Lookup(0, 0)
for q0 on the z axis, no square root of a pose that already failed).
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np
import numpy.typing as npt

from al5d_fw.analysis.tables import atan_lut, sine_lut
from al5d_fw.firmware.common import (
    CD_LIMIT,
    CENTI,
    GRIP_MAX,
    GRIP_MIN,
    JOINT_RANGES_CD,
    L0,
    L1,
    L2,
    L3,
    L4,
)
from al5d_fw.firmware.fixed_point import DEFAULT_CONFIG, KinematicsConfig
from al5d_fw.firmware.kinematic import (
    ARM_Q6,
    F32_ONE,
    F32_SIXTEEN,
    HALF_TURN,
    L3_Q6_F32,
    ONE_Q15,
    REASONS,
    TRIANGLE_DEN_F32,
    TRIANGLE_SUM_Q12,
)
from al5d_fw.firmware.pwm import CALIBRATION
from al5d_fw.fixmath import sqrt_f32
from al5d_fw.fixmath.atan2 import SAFE_LIMIT
from al5d_fw.fixmath.blocks import BLOCK
from al5d_fw.fixmath.c_int import c_div
from al5d_fw.fixmath.sine import QUARTER_TURN, TURN_MASK
from al5d_fw.user_c.child import UserCode
from al5d_fw.user_c.names import (
    ATAN_CODES,
    FK,
    IK,
    PWM,
    SINE_CODES,
    SQRT,
    atan_name,
    sine_names,
)
from al5d_fw.user_c.runtime import UserCodeError

Int8Array = npt.NDArray[np.int8]
Int32Array = npt.NDArray[np.int32]
F32Array = npt.NDArray[np.float32]

REACHABLE = 0
R_GRIP, R_AT_SHOULDER, R_TOO_FAR, R_TOO_CLOSE, R_Q0 = 1, 2, 3, 4, 5
REASON_TEXT: tuple[str, ...] = ("reachable", *REASONS)
"""Reason code -> text: "reachable", then the LOGGER reasons of kinematic.REASONS."""

PARALLEL_MIN = 4 * BLOCK
"""Inputs at least this long are split over the worker threads (numpy releases the GIL)."""

INT32_LIMIT = float(1 << 31)


def tdiv(a: Int32Array, d: int) -> Int32Array:
    """C's ``a / d`` for int32 ``a`` and a constant d > 0: the quotient truncated toward 0.

    |a| // d on the magnitude (s = a >> 31 is 0 or -1: (a ^ s) - s = |a|), sign restored.
    """
    s = a >> 31
    q: Int32Array = (((a ^ s) - s) // d ^ s) - s
    return q


def f32_to_int32(v: F32Array) -> Int32Array:
    """C's ``(int32_t)f`` of float32 values: truncation toward zero.

    NaN or a value outside int32 (undefined in C) raises ValueError, as the scalar helper.
    """
    if v.size and not (float(v.min()) > -INT32_LIMIT - 1 and float(v.max()) < INT32_LIMIT):
        raise ValueError("float to int32 conversion of NaN or out-of-range values")
    return v.astype(np.int32)


def signed_bam(bam: Int32Array) -> Int32Array:
    """0..0x7FFF binary angles as -0x4000..0x3FFF (kinematic.signed_bam)."""
    return bam - ((bam & HALF_TURN) << 1)


def _as_int32(values: npt.ArrayLike, low: int, high: int, what: str) -> Int32Array:
    """A contiguous int32 copy of integer ``values``; ValueError outside low..high."""
    arr = np.asarray(values)
    if arr.size and not np.issubdtype(arr.dtype, np.integer):
        raise TypeError(f"{what}: integer array expected, got dtype {arr.dtype}")
    if arr.size and (int(arr.min()) < low or int(arr.max()) > high):
        raise ValueError(f"{what}: values outside {low}..{high}")
    return np.ascontiguousarray(arr, dtype=np.int32)


def as_rows(values: npt.ArrayLike, low: int, high: int, what: str) -> Int32Array:
    """An (n, 6) int32 array of rows of six integers in low..high (one row may be 1-D)."""
    arr = _as_int32(values, low, high, what)
    if arr.ndim == 1 and arr.size == 6:
        arr = arr.reshape(1, 6)
    if arr.ndim != 2 or arr.shape[1] != 6:
        raise ValueError(f"{what}: expected shape (n, 6), got {arr.shape}")
    return arr


def as_poses(poses: npt.ArrayLike) -> Int32Array:
    """An (n, 6) int32 XYZABG array of int16 wire poses (ValueError outside int16)."""
    return as_rows(poses, -32768, 32767, "poses")


@dataclass(frozen=True, slots=True)
class InverseResult:
    """Inverse kinematics of n poses: ``reason`` (n,) int8 codes (0 = reachable) and ``q``
    (n, 6) int32 joint vectors (centidegrees, q5 mm), all zero where unreachable."""

    reason: Int8Array
    q: Int32Array

    @property
    def reachable(self) -> npt.NDArray[np.bool_]:
        """True where the pose is reachable."""
        ok: npt.NDArray[np.bool_] = self.reason == REACHABLE
        return ok


class VectorKinematics:
    """The kinematics and the angle -> PWM conversion of one configuration, on arrays.

    ``workers``: threads for long inputs (blocks are independent; results do not depend
    on the number of workers). Default 1: on the shared 2-core development machine two
    threads measured slower than one (benchmarks/bench_analysis.py). A configuration with C
    sources calls the user's routines in ``user`` (started here if not given, and then
    ended by :meth:`close`; a context manager).
    """

    def __init__(
        self,
        config: KinematicsConfig = DEFAULT_CONFIG,
        workers: int = 1,
        user: UserCode | None = None,
    ) -> None:
        self.config = config
        self.workers = max(1, workers)
        self._owned = UserCode(config) if config.uses_c and user is None else None
        self.user = user if user is not None else self._owned
        self._c = c = frozenset() if self.user is None else self.user.present
        self._c_atan2 = atan_name(config) if atan_name(config) in c else None
        self._c_sqrt = SQRT in c
        self._c_inverse = IK in c
        self._c_forward = FK in c
        self._c_pwm = PWM in c
        self._atan = atan_lut(config.atan, config.atan_table)
        self._round_angles = config.angles == "round"
        self._round_products = config.products == "round"
        self._atan_scale = np.float32(1 << config.atan_bits)
        self._pwm_nearest = config.pwm == "nearest"
        every_int16 = np.arange(-32768, 32768, dtype=np.int32)
        self._pwm_lut = np.stack([self.match_values(j, every_int16) for j in range(6)])

    def __enter__(self) -> VectorKinematics:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """End the user's child process if this object started it."""
        if self._owned is not None:
            self._owned.close()

    def _call(self, method: str, *args: object, caller: str) -> Any:
        """A batched call into the user's C (al5d_fw.user_c.worker)."""
        assert self.user is not None
        return self.user.call(method, *args, caller=caller)

    def _c_turn(self, name: str) -> Int32Array:
        """The user's sine or cosine ``name`` of every binary angle of one turn (int32)."""
        turn = np.arange(TURN_MASK + 1, dtype=np.int16)
        values = self._call("trig", name, turn, caller=name)
        lut: Int32Array = values.astype(np.int32)
        return lut

    @cached_property
    def _sin(self) -> Int32Array:
        """The Q15 sine of every binary angle of one turn: the user's, else the profile's
        (on the configuration's table). Built when first used."""
        name = sine_names(self.config)[0]
        if name in self._c:
            return self._c_turn(name)
        return sine_lut(self.config.sine, self.config.sine_table)

    @cached_property
    def _cos(self) -> Int32Array:
        """The Q15 cosine of one turn: the user's, else sin((u + 0x2000) & 0x7FFF) of
        :attr:`_sin` (eq. 21, on the user's sine if the C has one)."""
        name = sine_names(self.config)[1]
        if name in self._c:
            return self._c_turn(name)
        turn = np.arange(TURN_MASK + 1, dtype=np.int32)
        cos: Int32Array = np.take(self._sin, (turn + QUARTER_TURN) & TURN_MASK)
        return cos

    # ------------------------------------------------------------ fixmath

    def sin(self, bam: Int32Array) -> Int32Array:
        """Q15 sine (int32) of binary angles of any sign: sin_q15(bam & 0x7FFF)."""
        return np.take(self._sin, bam & TURN_MASK)

    def cos(self, bam: Int32Array) -> Int32Array:
        """Q15 cosine (int32) of binary angles of any sign: the configuration's cosine of
        bam & 0x7FFF (the port's: sin_q15((bam + 0x2000) & 0x7FFF), eq. 21)."""
        return np.take(self._cos, bam & TURN_MASK)

    def atan2(self, x: Int32Array, y: Int32Array) -> Int32Array:
        """atan2Lookup(x, y) (int32 binary angles 0..0x7FFF) of int32 vectors (x, y).

        FIXMATH.md 3: axis, octant reduction (all lanes, selected with np.where), then
        t = floor(4096 y / x) (0..4095; exact in float64: 4096 y < 2^31 and x < 2^20 put
        the quotient at least 2^-32 relative from an integer unless it is one) and the
        tabulated step 6. |x| or |y| >= 2^19 raises ValueError, as the scalar routine.
        The user's atan2Lookup, if the configuration has one, is called on the lanes.
        """
        if x.size and max(int(np.abs(x).max()), int(np.abs(y).max())) >= SAFE_LIMIT:
            raise ValueError("atan2_lookup: |x| and |y| must be below 2**19")
        if self._c_atan2 is not None:
            values = self._call("atan2", self._c_atan2, x, y, caller=self._c_atan2)
            angle: Int32Array = values.astype(np.int32)
            return angle
        axis = np.where(x >= 0, 0, HALF_TURN)
        below = y < 0
        xr, yr = np.where(below, -x, x), np.abs(y)
        left = xr <= 0
        xr, yr = np.where(left, yr, xr), np.where(left, -xr, yr)
        upper = xr <= yr
        xr, yr = np.where(upper, xr + yr, xr), np.where(upper, yr - xr, yr)
        octant = (below.view(np.int8) << 2) | (left.view(np.int8) << 1) | upper.view(np.int8)
        # Only (0, 0) leaves xr == 0, and lanes with y == 0 may reach t = 4096: both are
        # kept in range here and replaced by the axis rule below.
        t = np.floor((yr * 4096.0) / np.maximum(xr, 1)).astype(np.int32) & 4095
        angle = (octant.astype(np.int32) << 12) + np.take(self._atan, t)
        return np.where(y == 0, axis, angle)

    # ------------------------------------------------------------ angle units

    def deg_to_bam(self, deg: Int32Array) -> Int32Array:
        """Whole degrees -> binary angle: (deg 8192 +- 45) / 90 (``truncate``: deg 8192 / 90)."""
        a = deg * 8192
        if self._round_angles:
            s = deg >> 31
            a = a + ((45 ^ s) - s)
        return tdiv(a, 90)

    def cd_to_bam(self, cd: Int32Array) -> Int32Array:
        """Centidegrees -> binary angle: (cd 2048 +- 1125) / 2250 (``truncate``: cd 2048 / 2250).

        |cd| >= 2^20 (the C's int32 product overflows) raises ValueError, as the scalar.
        """
        if cd.size and int(np.abs(cd).max()) >= CD_LIMIT:
            raise ValueError("centidegrees: cd * 2048 overflows int32")
        a = cd * 2048
        if self._round_angles:
            s = cd >> 31
            a = a + ((1125 ^ s) - s)
        return tdiv(a, 2250)

    def bam_to_cd(self, bam: Int32Array) -> Int32Array:
        """Binary angle -> centidegrees: (bam 1125 + 512) >> 10 (``truncate``: no + 512)."""
        return (bam * 1125 + (512 if self._round_angles else 0)) >> 10

    @staticmethod
    def cd_to_deg(cd: Int32Array) -> Int32Array:
        """Centidegrees -> degrees, half away from zero: (cd +- 50) / 100."""
        s = cd >> 31
        return tdiv(cd + ((50 ^ s) - s), CENTI)

    def _rshift(self, value: Int32Array, shift: int) -> Int32Array:
        """``(value + 2^(shift - 1)) >> shift`` (``products=floor``: ``value >> shift``)."""
        if self._round_products:
            return (value + (1 << (shift - 1))) >> shift
        return value >> shift

    # ------------------------------------------------------------ blocks

    def _blocks(self, kernel: Callable[[slice], None], n: int) -> None:
        """Run ``kernel`` over slices of BLOCK lanes, on the worker threads if n is large."""
        slices = [slice(start, min(start + BLOCK, n)) for start in range(0, n, BLOCK)]
        if self.workers == 1 or n < PARALLEL_MIN:
            for part in slices:
                kernel(part)
            return
        with ThreadPoolExecutor(self.workers) as pool:
            for done in pool.map(kernel, slices):
                del done

    # ------------------------------------------------------------ inverse

    def inverse(self, poses: npt.ArrayLike, previous_q0: npt.ArrayLike = 0) -> InverseResult:
        """Inverse kinematics (eq. 10-20) of (n, 6) XYZABG int16 poses.

        ``previous_q0``: centidegrees, one value or one per pose, kept for a target on the
        z axis (x == y == 0).
        """
        return self.start_inverse(poses, previous_q0)()

    def start_inverse(
        self, poses: npt.ArrayLike, previous_q0: npt.ArrayLike = 0
    ) -> Callable[[], InverseResult]:
        """:meth:`inverse`, started: with the user's twin_kin_inverse the poses go to its
        child process now, and the function returned waits for the answer (call it once),
        so that this process can work meanwhile; otherwise the function computes it."""
        p = as_poses(poses)
        n = len(p)
        prev = np.broadcast_to(_as_int32(previous_q0, -(1 << 31), (1 << 31) - 1, "previous_q0"), n)
        prev = np.ascontiguousarray(prev)
        if self._c_inverse:
            return self._c_inverse_call(p, prev)
        cols = [np.ascontiguousarray(p[:, k]) for k in range(6)]

        def compute() -> InverseResult:
            reason = np.zeros(n, dtype=np.int8)
            q = np.zeros((n, 6), dtype=np.int32)

            def kernel(part: slice) -> None:
                reason[part], q[part] = self._inverse_block([c[part] for c in cols], prev[part])

            self._blocks(kernel, n)
            return InverseResult(reason, q)

        return compute

    def _c_inverse_call(self, poses: Int32Array, prev: Int32Array) -> Callable[[], InverseResult]:
        """All poses through the user's twin_kin_inverse in one request: its status codes
        are the reason codes (UserCodeError for one outside 0..9), q where the status is 0."""
        assert self.user is not None
        codes = SINE_CODES[self.config.sine], ATAN_CODES[self.config.atan]
        pending = self.user.submit("inverse", np.ascontiguousarray(poses), prev, *codes, caller=IK)

        def result() -> InverseResult:
            status, q = pending()
            bad = np.flatnonzero((status < 0) | (status > len(REASONS)))
            if bad.size:
                pose = [int(v) for v in poses[bad[0]]]
                code = int(status[bad[0]])
                problem = f"returned status {code} for pose {pose}, not 0..{len(REASONS)}"
                raise UserCodeError(IK, problem)
            q[status != REACHABLE] = 0
            return InverseResult(status.astype(np.int8), q)

        return result

    def _inverse_block(
        self, cols: list[Int32Array], prev: Int32Array
    ) -> tuple[Int8Array, Int32Array]:
        """One block: the scalar port's steps; a failed lane leaves the arrays (compressed)."""
        n = len(prev)
        reason = np.zeros(n, dtype=np.int8)
        q = np.zeros((n, 6), dtype=np.int32)
        x, y, z, alpha, beta, grip = cols
        live = (grip >= GRIP_MIN) & (grip <= GRIP_MAX)
        reason[~live] = R_GRIP
        lanes = np.flatnonzero(live)
        x, y, z, alpha, beta, grip, prev = (a[lanes] for a in (x, y, z, alpha, beta, grip, prev))
        # q0 = atan2Lookup(x, y) as a signed binary angle; on the z axis the previous q0.
        on_z = (x == 0) & (y == 0)
        if on_z.any():
            q0_bam = np.empty_like(x)
            q0_bam[on_z] = self.cd_to_bam(prev[on_z])
            off = ~on_z
            q0_bam[off] = signed_bam(self.atan2(x[off], y[off]))
        else:
            q0_bam = signed_bam(self.atan2(x, y))
        c0, s0 = self.cos(q0_bam), self.sin(q0_bam)
        beta_bam = self.deg_to_bam(beta)
        cb, sb = self.cos(beta_bam), self.sin(beta_bam)
        # Wrist point relative to the shoulder, Q6 mm (eq. 11); reach = l4 cos beta + l1, Q7.
        reach_q7 = self._rshift(L4 * cb + L1 * ONE_Q15, 8)
        x13 = x * 64 - self._rshift(reach_q7 * c0, 16)
        y13 = y * 64 - self._rshift(reach_q7 * s0, 16)
        z13 = z * 64 + self._rshift(L4 * sb, 9) - L0 * 64
        far = (np.abs(x13) > ARM_Q6) | (np.abs(y13) > ARM_Q6) | (np.abs(z13) > ARM_Q6)
        reason[lanes[far]] = R_TOO_FAR
        keep = ~far
        lanes = lanes[keep]
        x13, y13, z13, on_z, q0_bam, alpha, beta, grip, prev = (
            a[keep] for a in (x13, y13, z13, on_z, q0_bam, alpha, beta, grip, prev)
        )
        rho_sq = x13 * x13 + y13 * y13  # Q12 mm^2
        l_sq = rho_sq + z13 * z13
        status, l_f = self._sqrt(l_sq.astype(np.float32))  # eq. 12, Q6 mm
        at_shoulder = status != 0
        reason[lanes[at_shoulder]] = R_AT_SHOULDER
        cos_gamma = (TRIANGLE_SUM_Q12 - l_sq).astype(np.float32) / TRIANGLE_DEN_F32  # eq. 13
        too_far = cos_gamma < -F32_ONE
        too_close = cos_gamma > F32_ONE
        reason[lanes[too_far & ~at_shoulder]] = R_TOO_FAR
        reason[lanes[too_close & ~at_shoulder]] = R_TOO_CLOSE
        keep = ~(at_shoulder | too_far | too_close)
        lanes = lanes[keep]
        rho_sq, l_f, cos_gamma, z13, on_z, q0_bam, alpha, beta, grip, prev = (
            a[keep] for a in (rho_sq, l_f, cos_gamma, z13, on_z, q0_bam, alpha, beta, grip, prev)
        )
        sin_gamma = self._sqrt(F32_ONE - cos_gamma * cos_gamma)[1]
        gamma = self._atan2_f32(cos_gamma, sin_gamma)  # eq. 14, 0..pi
        sin_delta = L3_Q6_F32 * sin_gamma / l_f  # eq. 16
        delta = self._atan2_f32(self._sqrt(F32_ONE - sin_delta * sin_delta)[1], sin_delta)
        rho_q10 = f32_to_int32(self._sqrt(rho_sq.astype(np.float32))[1] * F32_SIXTEEN)
        elevation = signed_bam(self.atan2(rho_q10, z13 * 16))
        joints = np.empty((len(lanes), 6), dtype=np.int32)
        joints[:, 0] = np.where(on_z, prev, self.bam_to_cd(q0_bam))
        joints[:, 1] = self.bam_to_cd(-(elevation + delta))  # eq. 17
        joints[:, 2] = self.bam_to_cd(HALF_TURN - gamma)  # eq. 15
        joints[:, 3] = beta * CENTI - joints[:, 1] - joints[:, 2]  # eq. 18
        joints[:, 4] = alpha * CENTI
        joints[:, 5] = grip
        failed = _joint_range_reasons(joints)
        reason[lanes] = failed
        ok = failed == REACHABLE
        q[lanes[ok]] = joints[ok]
        return reason, q

    def _sqrt(self, v: F32Array) -> tuple[Int32Array, F32Array]:
        """arm_sqrt_f32 of float32 lanes: (status, root); the user's if the C has one."""
        if self._c_sqrt:
            result: tuple[Int32Array, F32Array] = self._call(
                "sqrt", np.ascontiguousarray(v), caller=SQRT
            )
            return result
        return sqrt_f32(v)

    def _atan2_f32(self, cos_f: F32Array, sin_f: F32Array) -> Int32Array:
        """Binary angle of float32 (cos, sin) pairs scaled to Q18 (atan_bits) and truncated."""
        scale = self._atan_scale
        return self.atan2(f32_to_int32(cos_f * scale), f32_to_int32(sin_f * scale))

    # ------------------------------------------------------------ forward

    def forward(self, joints: npt.ArrayLike) -> Int32Array:
        """Forward kinematics (eq. 8-9) of (n, 6) joint vectors: (n, 6) XYZABG poses.

        As the scalar port: x, y through Q7 mm, rounded half up; beta = q1 + q2 + q3 and
        alpha = q4 rounded half away from zero to degrees; grip = q5. Values, or the sums
        q1 + q2 and q1 + q2 + q3, with |cd| >= 2^20 raise ValueError (the C's int32 product
        cd * 2048 would overflow; the scalar port raises there too).
        """
        q = as_rows(joints, 1 - CD_LIMIT, CD_LIMIT - 1, "joints")
        n = len(q)
        cols = [np.ascontiguousarray(q[:, k]) for k in range(6)]
        out = np.empty((n, 6), dtype=np.int32)

        block = self._c_forward_block if self._c_forward else self._forward_block

        def kernel(part: slice) -> None:
            out[part] = block([c[part] for c in cols])

        self._blocks(kernel, n)
        return out

    def _c_forward_block(self, cols: list[Int32Array]) -> Int32Array:
        """One block through the user's twin_kin_forward, the poses stored into int16 as
        the firmware's pose fields are."""
        q = np.ascontiguousarray(np.stack(cols, axis=1))
        code = SINE_CODES[self.config.sine]
        pose = self._call("forward", q, code, caller=FK)
        out: Int32Array = pose.astype(np.int16).astype(np.int32)
        return out

    def _forward_block(self, cols: list[Int32Array]) -> Int32Array:
        q0, q1, q2, q3, q4, q5 = cols
        a0, a1 = self.cd_to_bam(q0), self.cd_to_bam(q1)
        a12 = self.cd_to_bam(q1 + q2)
        beta = q1 + q2 + q3
        a123 = self.cd_to_bam(beta)
        r_q7 = (L1 * ONE_Q15 + L3 * self.cos(a12) + L2 * self.cos(a1) + L4 * self.cos(a123)) >> 8
        z_q15 = L0 * ONE_Q15 - L3 * self.sin(a12) - L2 * self.sin(a1) - L4 * self.sin(a123)
        out = np.empty((len(q0), 6), dtype=np.int32)
        out[:, 0] = self._rshift((r_q7 * self.cos(a0)) >> 15, 7)
        out[:, 1] = self._rshift((r_q7 * self.sin(a0)) >> 15, 7)
        out[:, 2] = self._rshift(z_q15, 15)
        out[:, 3] = self.cd_to_deg(q4)
        out[:, 4] = self.cd_to_deg(beta)
        out[:, 5] = q5
        return out

    # ------------------------------------------------------------ angle -> PWM

    def match_values(self, joint: int, values: npt.ArrayLike) -> Int32Array:
        """PWM match counts of ``joint`` (0..5) at int16 ``values`` (centidegrees; mm for q5).

        Table 5, two segments: m_n + (a - a_n)(m_e - m_n) / (a_e - a_n), C truncation
        (``pwm=nearest``: the quotient rounded half away from zero); the user's
        twin_pwm_match if the configuration's C has one.
        """
        cal = CALIBRATION[joint]
        a = _as_int32(values, -32768, 32767, "joint values")
        if self._c_pwm:
            out: Int32Array = self._call("pwm", joint, a, caller=PWM)
            return out
        high = a >= cal.neutral_value
        end_value = np.where(high, cal.high_value, cal.low_value)
        end_match = np.where(high, cal.high_match, cal.low_match)
        offset = (a - cal.neutral_value) * (end_match - cal.neutral_match)
        den = end_value - cal.neutral_value
        quotient = _rdiv_arrays(offset, den) if self._pwm_nearest else c_div(offset, den)
        return (cal.neutral_match + quotient).astype(np.int32)

    def matches(self, joints: npt.ArrayLike) -> Int32Array:
        """Match counts MR1..MR6 (n, 6) of (n, 6) int16 joint vectors (pwm.joint_matches).

        Looked up in :meth:`match_values` tabulated over every int16 value per joint.
        """
        q = as_rows(joints, -32768, 32767, "joint values")
        out = np.empty_like(q)
        for joint in range(6):
            out[:, joint] = np.take(self._pwm_lut[joint], q[:, joint] + 32768)
        return out


def _joint_range_reasons(joints: Int32Array) -> Int8Array:
    """Per row: 0, or R_Q0 + j for the first of q0..q4 outside its range (check order)."""
    out = np.zeros(len(joints), dtype=np.int8)
    for j in reversed(range(5)):
        low, high = JOINT_RANGES_CD[j]
        outside = (joints[:, j] < low) | (joints[:, j] > high)
        out[outside] = R_Q0 + j
    return out


def _rdiv_arrays(a: Int32Array, b: Int32Array) -> Int32Array:
    """a / b rounded half away from zero, in integers: (2|a| + |b|) // (2|b|), signed."""
    q = (2 * np.abs(a) + np.abs(b)) // (2 * np.abs(b))
    signed: Int32Array = np.where((a < 0) != (b < 0), -q, q)
    return signed
