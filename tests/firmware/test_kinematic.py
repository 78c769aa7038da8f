"""Fixed-point kinematics (al5d_fw.firmware.kinematic): spot values, every LOGGER reason,
the z-axis rule, the angle units and total behaviour on any int16 pose."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from kin_strategies import any_poses

from al5d_fw.analysis.reference import inverse
from al5d_fw.firmware.common import (
    CD_LIMIT,
    JOINT_RANGES_CD,
    START_JOINTS,
    START_POSE,
    JointAngles,
    Pose,
    bam_to_cd,
    cd_to_bam,
    cd_to_deg,
    deg_to_bam,
)
from al5d_fw.firmware.fixed_point import KinematicsConfig, Routines, port_routines
from al5d_fw.firmware.kinematic import (
    REASON_AT_SHOULDER,
    REASON_GRIP,
    REASON_JOINT,
    REASON_TOO_CLOSE,
    REASON_TOO_FAR,
    REASONS,
    Unreachable,
    check_joint_ranges,
    forward_kinematics,
    inverse_kinematics,
    signed_bam,
)

CONFIGS = [
    KinematicsConfig(sine, atan)
    for sine in ("cmsis-cubic", "cmsis-linear")
    for atan in ("lerp", "nolerp")
]
PROFILES = [port_routines(config) for config in CONFIGS]
PROFILE_IDS = [config.profile for config in CONFIGS]


def test_start_position_round_trip() -> None:
    q = inverse_kinematics(START_POSE, 0)
    assert isinstance(q, JointAngles)
    assert q.to_wire() == (0, -90, 90, 0, 0, 22)
    assert q == JointAngles(0, -8998, 9000, -2, 0, 22)  # fixed point: 0.02 deg off neutral
    assert forward_kinematics(q) == START_POSE
    assert forward_kinematics(START_JOINTS) == START_POSE


@pytest.mark.parametrize(
    ("pose", "reason"),
    [
        (Pose(304, 0, 215, 0, 0, 6), REASON_GRIP),
        (Pose(304, 0, 215, 0, 0, 38), REASON_GRIP),
        (Pose(18, 0, -30, 0, 90, 5), REASON_GRIP),  # grip is checked first
        (Pose(18, 0, -30, 0, 90, 22), REASON_AT_SHOULDER),  # wrist point exactly at joint 1
        (Pose(200, 0, -300, 0, 0, 22), REASON_TOO_FAR),
        (Pose(32767, -32768, 32767, 0, 0, 22), REASON_TOO_FAR),  # early exit, no overflow
        (Pose(38, 0, -30, 0, 90, 22), REASON_TOO_CLOSE),
        (Pose(-200, 10, 100, 0, 0, 22), REASON_JOINT[0]),  # behind the base
        (Pose(300, 0, -150, 0, 0, 22), REASON_JOINT[1]),  # upper arm below horizontal
        (Pose(150, 0, 100, 0, 0, 22), REASON_JOINT[3]),
        (Pose(304, 0, 215, 91, 0, 22), REASON_JOINT[4]),
    ],
)
def test_every_reason(pose: Pose, reason: str) -> None:
    assert inverse_kinematics(pose, 0) == Unreachable(reason)


def test_reasons_are_short_distinct_ascii() -> None:
    assert len(set(REASONS)) == len(REASONS) == 9
    for reason in REASONS:
        assert reason.isascii() and 1 <= len(reason) <= 50


@pytest.mark.parametrize("previous", [-9000, -4500, 0, 1234, 9000])
def test_z_axis_keeps_previous_q0(previous: int) -> None:
    """On the z axis q0 is the previous one and the rest solves the closed form for it.

    Such a target puts the wrist point l4 cos(beta) + l1 behind the shoulder, which the
    closed form's sqrt(x13^2 + y13^2) cannot express: the answer is the mirrored arm (as the
    float64 closed form's), at (x, y) = (236 cos q0, 236 sin q0) instead of (0, 0).
    """
    pose = Pose(0, 0, 200, 0, 0, 20)
    q = inverse_kinematics(pose, previous)
    assert isinstance(q, JointAngles)
    assert q.q0 == previous
    ref = inverse(0, 0, 200, 0, 0, 20, previous / 100)
    assert ref.behind_shoulder and ref.joints is not None
    assert all(abs(q[j] / 100 - ref.joints[j]) < 0.1 for j in range(4))
    fk = forward_kinematics(q)
    assert abs(math.hypot(fk.x, fk.y) - 236) <= 1 and abs(fk.z - 200) <= 1


def test_off_axis_ignores_previous_q0() -> None:
    pose = Pose(1, 0, 200, 0, 0, 20)
    assert inverse_kinematics(pose, 4500) == inverse_kinematics(pose, -4500)


@pytest.mark.parametrize("profile", PROFILES, ids=PROFILE_IDS)
def test_profiles_reach_the_start_position(profile: Routines) -> None:
    """Every profile reaches the start position; nolerp's atan errors (up to 0.45 deg) show."""
    q = inverse_kinematics(START_POSE, 0, profile)
    assert isinstance(q, JointAngles)
    assert all(abs(a - b) <= 60 for a, b in zip(q, START_JOINTS, strict=True))
    fk = forward_kinematics(q, profile)
    assert all(abs(a - b) <= 2 for a, b in zip(fk, START_POSE, strict=True))


def test_profiles_differ() -> None:
    pose = Pose(250, 50, 100, 0, 0, 20)
    answers = {inverse_kinematics(pose, 0, p) for p in PROFILES}
    assert len(answers) > 1


@settings(max_examples=400, deadline=None)
@given(any_poses(), st.integers(-9000, 9000))
def test_total_on_any_int16_pose(pose: Pose, previous: int) -> None:
    q = inverse_kinematics(pose, previous)
    if isinstance(q, Unreachable):
        # q2 = pi - gamma with gamma = atan2Lookup(cos, sin >= 0) in 0..pi: never out of range.
        assert q.reason in REASONS and q.reason != REASON_JOINT[2]
        return
    assert check_joint_ranges(q) is None
    assert q.q4 == 100 * pose.alpha and q.q5 == pose.grip
    assert q.q1 + q.q2 + q.q3 == 100 * pose.beta
    assert all(-32768 <= v <= 32767 for v in q.to_wire())


def test_check_joint_ranges_bounds_inclusive() -> None:
    for joint, (low, high) in enumerate(JOINT_RANGES_CD):
        for value, ok in ((low, True), (high, True), (low - 1, False), (high + 1, False)):
            q = list(START_JOINTS)
            q[joint] = value
            want = None if ok else REASON_JOINT[joint]
            assert check_joint_ranges(JointAngles(*q)) == want


def test_forward_beta_alpha_grip_are_exact() -> None:
    pose = forward_kinematics(JointAngles(1000, -4550, 6000, -1449, -8950, 9))
    assert (pose.beta, pose.alpha, pose.grip) == (0, -90, 9)


# ---- angle units ----------------------------------------------------------


def test_cd_to_deg_rounds_half_away_from_zero() -> None:
    cases = {0: 0, 49: 0, 50: 1, 149: 1, 150: 2, -49: 0, -50: -1, -150: -2, -8998: -90}
    assert {cd: cd_to_deg(cd) for cd in cases} == cases


def test_deg_to_bam_equals_cd_to_bam() -> None:
    for deg in range(-10485, 10486):
        assert deg_to_bam(deg) == cd_to_bam(100 * deg)
    assert (deg_to_bam(90), deg_to_bam(-180), deg_to_bam(1), deg_to_bam(-1)) == (
        8192,
        -16384,
        91,
        -91,
    )


def test_bam_round_trips_within_rounding() -> None:
    for cd in range(-36000, 36001, 7):
        bam = cd_to_bam(cd)
        assert abs(bam * 36000 - cd * 32768) <= 36000 // 2  # rounded to the nearest count
        assert abs(bam_to_cd(bam) - cd) <= 1
    assert bam_to_cd(8192) == 9000 and bam_to_cd(-16384) == -18000


def test_cd_to_bam_rejects_int32_overflow() -> None:
    cd_to_bam(CD_LIMIT - 1)
    with pytest.raises(ValueError, match="overflows"):
        cd_to_bam(CD_LIMIT)
    with pytest.raises(ValueError, match="overflows"):
        cd_to_bam(-CD_LIMIT)


def test_signed_bam() -> None:
    assert [signed_bam(a) for a in (0, 0x3FFF, 0x4000, 0x7FFF)] == [0, 0x3FFF, -0x4000, -1]
