"""kinematic.c: forward and inverse kinematics in fixed point (REFERENCE.md 7, 8).

Every step is the C the firmware would run on a Cortex-M3 without FPU: int32 integer
arithmetic (``>>`` is GCC's arithmetic shift, division truncates), the Q15 sine and cosine
and atan2Lookup of :mod:`al5d_fw.fixmath`, and IEEE float32 (float32 values in Python floats,
every operation rounded by :func:`~al5d_fw.fixmath.c_float.f32`) only for the square roots
and the two divisions of the triangle (cos gamma and sin delta). The formats of every
intermediate are in docs/fixed-point.md ("Kinematics").

Lengths inside the inverse kinematics are int32 Q6 mm (1/64 mm), squares Q12 mm^2; products
of Q15 values are shifted back (rounding) before they could leave int32. Angles are binary
angles (32768 = 2 pi) inside, centidegrees in :class:`JointAngles`, degrees on the wire.
Each step maps to one array operation: the only branches are the failure exits and the
z-axis rule.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache, partial
from typing import Protocol

from al5d_fw.firmware.common import (
    CENTI,
    GRIP_MAX,
    GRIP_MIN,
    JOINT_RANGES_CD,
    L0,
    L1,
    L2,
    L3,
    L4,
    JointAngles,
    Pose,
    cd_to_deg,
)
from al5d_fw.firmware.fixed_point import (
    DEFAULT_CONFIG,
    DEFAULT_ROUTINES,
    KinematicsConfig,
    Routines,
    port_routines,
)
from al5d_fw.firmware.pwm import joint_matches
from al5d_fw.fixmath.c_float import f32
from al5d_fw.fixmath.c_int import f32_to_int32
from al5d_fw.fixmath.sine import TURN_MASK

HALF_TURN = 0x4000
"""pi as a binary angle."""
ONE_Q15 = 1 << 15
"""1.0 in Q15 for the link-length sums (32768; the sines give at most 32767)."""

ARM_Q6 = (L2 + L3) * 64
"""l2 + l3 in Q6 mm: a wrist point with a larger coordinate is out of reach, and below it
the Q12 square sum stays in int32 (at most 3 * 21184^2 = 1.35e9)."""
TRIANGLE_SUM_Q12 = (L2 * L2 + L3 * L3) * 4096
"""(l2^2 + l3^2) in Q12 mm^2, the numerator constant of the law of cosines."""
TRIANGLE_DEN_F32 = f32(2 * L2 * L3 * 4096)
"""2 l2 l3 in Q12 mm^2 as float32 (exact: 13485 * 2**14)."""
L3_Q6_F32 = f32(L3 * 64)
"""l3 in Q6 mm as float32, for sin(delta) = l3 sin(gamma) / l."""
F32_ONE = 1.0
F32_MINUS_ONE = -1.0
F32_SIXTEEN = 16.0
"""Q6 -> Q10 for the atan2Lookup arguments of the elevation (exact: a power of 2; the
largest, sqrt(2) 331 mm, is 479 349 < 2**19)."""

REASON_GRIP = "grip outside 7..37 mm"
REASON_AT_SHOULDER = "out of reach: wrist point at the shoulder (l = 0)"
REASON_TOO_FAR = "out of reach: too far (cos gamma < -1)"
REASON_TOO_CLOSE = "out of reach: too close (cos gamma > 1)"
REASON_JOINT = (
    "q0 outside -90..90 deg",
    "q1 outside -180..0 deg",
    "q2 outside 0..180 deg",
    "q3 outside -90..90 deg",
    "q4 outside -90..90 deg",
)
REASONS: tuple[str, ...] = (
    REASON_GRIP,
    REASON_AT_SHOULDER,
    REASON_TOO_FAR,
    REASON_TOO_CLOSE,
    *REASON_JOINT,
)
"""Every LOGGER reason, in the order the inverse kinematics checks them (ASCII, <= 50 chars)."""


@dataclass(frozen=True, slots=True)
class Unreachable:
    """An inverse kinematics failure; ``reason`` is the LOGGER text (one of REASONS)."""

    reason: str


def signed_bam(bam: int) -> int:
    """A 0..0x7FFF binary angle as -0x4000..0x3FFF (pi and above become negative)."""
    return bam - ((bam & HALF_TURN) << 1)


def _atan2_f32(cos_f: float, sin_f: float, atan2: Callable[[int, int], int], scale: float) -> int:
    """Binary angle of a float32 (cos, sin) pair, both scaled (Q18 in the firmware) and
    truncated."""
    return atan2(f32_to_int32(f32(cos_f * scale)), f32_to_int32(f32(sin_f * scale)))


_RANGE_CHECKS = tuple(
    (joint, low, high, reason)
    for joint, ((low, high), reason) in enumerate(zip(JOINT_RANGES_CD, REASON_JOINT, strict=True))
)


def check_joint_ranges(q: JointAngles) -> str | None:
    """The LOGGER reason of the first of q0..q4 outside its range (centidegrees), or None."""
    for joint, low, high, reason in _RANGE_CHECKS:
        if not low <= q[joint] <= high:
            return reason
    return None


def inverse_kinematics(
    pose: Pose, previous_q0: int, routines: Routines = DEFAULT_ROUTINES
) -> JointAngles | Unreachable:
    """Joint angles (centidegrees; q5 in mm) of a wire pose (int16 mm and degrees).

    ``previous_q0`` (centidegrees) is kept for a target on the z axis (x == y == 0).
    Returns :class:`Unreachable` with the LOGGER reason when the target cannot be reached.
    ``routines``: the configuration's (al5d_fw.firmware.fixed_point; default the firmware's).
    """
    x, y, z = pose.x, pose.y, pose.z
    if not GRIP_MIN <= pose.grip <= GRIP_MAX:
        return Unreachable(REASON_GRIP)
    r = routines
    sin, cos, atan, sqrt, half = r.sin, r.cos, r.atan2, r.sqrt, r.rounding
    on_z_axis = x == 0 and y == 0
    q0_bam = r.cd_to_bam(previous_q0) if on_z_axis else signed_bam(atan(x, y))
    u0 = q0_bam & TURN_MASK
    c0, s0 = cos(u0), sin(u0)
    ub = r.deg_to_bam(pose.beta) & TURN_MASK
    cb, sb = cos(ub), sin(ub)
    # Wrist point (joint 3) relative to the shoulder (joint 1), Q6 mm, eq. 11.
    reach_q7 = (L4 * cb + L1 * ONE_Q15 + (half << 7)) >> 8  # l4 cos(beta) + l1, Q7 mm
    x13 = x * 64 - ((reach_q7 * c0 + (half << 15)) >> 16)
    y13 = y * 64 - ((reach_q7 * s0 + (half << 15)) >> 16)
    z13 = z * 64 + ((L4 * sb + (half << 8)) >> 9) - L0 * 64
    if abs(x13) > ARM_Q6 or abs(y13) > ARM_Q6 or abs(z13) > ARM_Q6:
        return Unreachable(REASON_TOO_FAR)  # and the squares below stay in int32
    rho_sq = x13 * x13 + y13 * y13  # Q12 mm^2
    l_sq = rho_sq + z13 * z13
    status, l_f = sqrt(f32(l_sq))  # eq. 12, l in Q6 mm
    if status != 0:
        return Unreachable(REASON_AT_SHOULDER)
    cos_gamma = f32(f32(TRIANGLE_SUM_Q12 - l_sq) / TRIANGLE_DEN_F32)  # eq. 13
    if cos_gamma < F32_MINUS_ONE:
        return Unreachable(REASON_TOO_FAR)
    if cos_gamma > F32_ONE:
        return Unreachable(REASON_TOO_CLOSE)
    # A zero argument of the square roots below is the exact limit (gamma = 0 or pi,
    # delta = pi/2, wrist above the shoulder): arm_sqrt_f32's 0.0 output is then right.
    scale = r.atan_scale
    sin_gamma = sqrt(f32(F32_ONE - f32(cos_gamma * cos_gamma)))[1]
    gamma = _atan2_f32(cos_gamma, sin_gamma, atan, scale)  # eq. 14, 0..pi
    sin_delta = f32(f32(L3_Q6_F32 * sin_gamma) / l_f)  # eq. 16
    cos_delta = sqrt(f32(F32_ONE - f32(sin_delta * sin_delta)))[1]
    delta = _atan2_f32(cos_delta, sin_delta, atan, scale)
    rho_q10 = f32_to_int32(f32(sqrt(f32(rho_sq))[1] * F32_SIXTEEN))
    elevation = signed_bam(atan(rho_q10, z13 * 16))
    bam_to_cd = r.bam_to_cd
    q0 = previous_q0 if on_z_axis else bam_to_cd(q0_bam)
    q1 = bam_to_cd(-(elevation + delta))  # eq. 17, with the sign the OCR lost
    q2 = bam_to_cd(HALF_TURN - gamma)  # eq. 15
    q3 = pose.beta * CENTI - q1 - q2  # eq. 18
    joints = JointAngles(q0, q1, q2, q3, pose.alpha * CENTI, pose.grip)
    reason = check_joint_ranges(joints)
    return joints if reason is None else Unreachable(reason)


def forward_kinematics(q: JointAngles, routines: Routines = DEFAULT_ROUTINES) -> Pose:
    """The XYZABG pose (int16 mm and degrees) of joint angles in centidegrees (q5 in mm).

    Eq. 8-9: sums of Q15 products in Q15 mm, x and y through Q7 mm, rounded half up to mm;
    beta = q1 + q2 + q3 and alpha = q4 rounded half away from zero to degrees.
    """
    r = routines
    sin, cos, cd_to_bam, half = r.sin, r.cos, r.cd_to_bam, r.rounding
    u0 = cd_to_bam(q.q0) & TURN_MASK
    u1 = cd_to_bam(q.q1) & TURN_MASK
    u12 = cd_to_bam(q.q1 + q.q2) & TURN_MASK
    beta = q.q1 + q.q2 + q.q3
    u123 = cd_to_bam(beta) & TURN_MASK
    r_q7 = (L1 * ONE_Q15 + L3 * cos(u12) + L2 * cos(u1) + L4 * cos(u123)) >> 8
    z_q15 = L0 * ONE_Q15 - L3 * sin(u12) - L2 * sin(u1) - L4 * sin(u123)
    return Pose(
        x=(((r_q7 * cos(u0)) >> 15) + (half << 6)) >> 7,
        y=(((r_q7 * sin(u0)) >> 15) + (half << 6)) >> 7,
        z=(z_q15 + (half << 14)) >> 15,
        alpha=cd_to_deg(q.q4),
        beta=cd_to_deg(beta),
        grip=q.q5,
    )


class Kinematics(Protocol):
    """kinematic.c and the angle -> match conversion of pwm.c as the firmware is linked with
    them (``config``): the port (:class:`PortKinematics`) or a user's C (al5d_fw.user_c)."""

    @property
    def config(self) -> KinematicsConfig:
        """The fixed-point configuration linked."""

    def inverse(self, pose: Pose, previous_q0: int) -> JointAngles | Unreachable:
        """Inverse kinematics (:func:`inverse_kinematics`)."""

    def forward(self, q: JointAngles) -> Pose:
        """Forward kinematics (:func:`forward_kinematics`)."""

    def matches(self, q: JointAngles) -> tuple[int, ...]:
        """Match counts MR1..MR6 of joint angles (pwm.joint_matches)."""

    def reset(self) -> None:
        """A system reset: code with static state starts again."""

    def close(self) -> None:
        """Release what the implementation holds (a child process)."""


MEMO_SIZE = 256
"""Results the port keeps per function (inverse, forward, matches), the least recently used
dropped first: more than a program of the largest profile (100 commands) needs, so a cyclic
or repeated program computes each of its commands once."""


class PortKinematics:
    """The port's kinematics on one configuration (its C sources aside): no state, nothing
    to close.

    The three functions are pure and their results immutable (NamedTuples of ints, a frozen
    :class:`Unreachable`, a tuple of ints), so each keeps its last :data:`MEMO_SIZE` results
    (functools.lru_cache): a repeated call returns the object computed the first time. The
    firmware's CPU time for them is modelled apart (kernel.compute), whatever they cost here.
    """

    def __init__(self, config: KinematicsConfig = DEFAULT_CONFIG) -> None:
        self._config = config
        self.routines = routines = port_routines(config)
        memo = lru_cache(maxsize=MEMO_SIZE, typed=True)
        self._inverse = memo(partial(inverse_kinematics, routines=routines))
        self._forward = memo(partial(forward_kinematics, routines=routines))
        self._matches = memo(partial(joint_matches, match=routines.match_value))

    @property
    def config(self) -> KinematicsConfig:
        """The fixed-point configuration linked."""
        return self._config

    def inverse(self, pose: Pose, previous_q0: int) -> JointAngles | Unreachable:
        """Inverse kinematics (:func:`inverse_kinematics`)."""
        return self._inverse(pose, previous_q0)

    def forward(self, q: JointAngles) -> Pose:
        """Forward kinematics (:func:`forward_kinematics`)."""
        return self._forward(q)

    def matches(self, q: JointAngles) -> tuple[int, ...]:
        """Match counts MR1..MR6 of joint angles (pwm.joint_matches)."""
        return self._matches(q)

    def reset(self) -> None:
        """Nothing to do: the port keeps no state."""

    def close(self) -> None:
        """Nothing to do."""
