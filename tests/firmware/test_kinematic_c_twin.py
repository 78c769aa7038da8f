"""The kinematics C twin (tests/c_twin/al5d_kinematic.c) against the Python port: bit-identical
inverse kinematics (status and every joint), forward kinematics and angle -> PWM match values,
on hypothesis draws and on a grid, for every sine and atan2 profile."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from kin_strategies import any_poses, box_poses, reachable_poses
from twin_build import KinematicTwin

from al5d_fw.firmware.common import JOINT_RANGES_CD, JointAngles, Pose
from al5d_fw.firmware.fixed_point import KinematicsConfig, port_routines
from al5d_fw.firmware.kinematic import (
    REASONS,
    Unreachable,
    forward_kinematics,
    inverse_kinematics,
)
from al5d_fw.firmware.pwm import match_value

PROFILES = [
    KinematicsConfig(sine, atan)
    for sine in ("cmsis-cubic", "cmsis-linear")
    for atan in ("lerp", "nolerp")
]
PROFILE_IDS = [f"{p.sine}-{p.atan}" for p in PROFILES]


def port_inverse(
    pose: Pose, previous: int, profile: KinematicsConfig
) -> tuple[int, tuple[int, ...]]:
    """The port's answer in the twin's encoding: (0, q) or (1 + reason index, zeros)."""
    q = inverse_kinematics(pose, previous, port_routines(profile))
    if isinstance(q, Unreachable):
        return 1 + REASONS.index(q.reason), (0,) * 6
    return 0, tuple(q)


def assert_inverse_identical(
    kin_twin: KinematicTwin, pose: Pose, previous: int, profile: KinematicsConfig
) -> None:
    want = kin_twin.inverse(tuple(pose), previous, profile.sine, profile.atan)
    assert port_inverse(pose, previous, profile) == want, pose
    if want[0] == 0:
        q = JointAngles(*want[1])
        assert tuple(forward_kinematics(q, port_routines(profile))) == kin_twin.forward(
            want[1], profile.sine
        )


@pytest.mark.parametrize("profile", PROFILES, ids=PROFILE_IDS)
@settings(max_examples=150, deadline=None)
@given(
    pose=st.one_of(reachable_poses(), box_poses(), any_poses()), previous=st.integers(-9000, 9000)
)
def test_inverse_identical_on_draws(
    kin_twin: KinematicTwin, profile: KinematicsConfig, pose: Pose, previous: int
) -> None:
    assert_inverse_identical(kin_twin, pose, previous, profile)


@pytest.mark.parametrize("profile", PROFILES, ids=PROFILE_IDS)
def test_inverse_identical_on_grid(kin_twin: KinematicTwin, profile: KinematicsConfig) -> None:
    poses = [
        Pose(x, y, z, 0, beta, 22)
        for x, y, z, beta in itertools.product(
            range(-450, 451, 90), range(-450, 451, 90), range(-350, 500, 75), range(-90, 91, 30)
        )
    ]
    poses += [Pose(0, 0, z, 0, beta, 22) for z in range(-350, 500, 25) for beta in (0, 90, 120)]
    status, q = kin_twin.inverse_n(poses, 1234, profile.sine, profile.atan)
    port = [port_inverse(p, 1234, profile) for p in poses]
    assert [s for s, _ in port] == status.tolist()
    assert [list(v) for _, v in port] == q.tolist()
    assert np.count_nonzero(status == 0) > 300  # the grid reaches the arithmetic's end


joint_angles = st.builds(
    JointAngles,
    *(st.integers(low, high) for low, high in JOINT_RANGES_CD),
    st.integers(7, 37),
)


@pytest.mark.parametrize("sine", ["cmsis-cubic", "cmsis-linear"])
@settings(max_examples=300, deadline=None)
@given(q=joint_angles)
def test_forward_identical(kin_twin: KinematicTwin, sine: str, q: JointAngles) -> None:
    profile = KinematicsConfig(sine=sine)  # type: ignore[arg-type]
    assert tuple(forward_kinematics(q, port_routines(profile))) == kin_twin.forward(tuple(q), sine)


@pytest.mark.parametrize("joint", range(6))
def test_pwm_identical_exhaustive_int16(kin_twin: KinematicTwin, joint: int) -> None:
    values = np.arange(-32768, 32768, dtype=np.int32)
    want = kin_twin.pwm_match_n(joint, values)
    got = np.array([match_value(joint, int(v)) for v in values], dtype=np.int32)
    assert np.array_equal(got, want)
