"""The port's kinematics keep their last results (PortKinematics, issue 15 item 3e): a kept
result is what the functions compute, on every configuration, however the calls repeat."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from kin_strategies import any_poses, reachable_poses

from al5d_fw.firmware.common import JointAngles, Pose
from al5d_fw.firmware.fixed_point import parse_config
from al5d_fw.firmware.kinematic import (
    MEMO_SIZE,
    PortKinematics,
    forward_kinematics,
    inverse_kinematics,
)
from al5d_fw.firmware.pwm import joint_matches

CONFIGS = ["", "cmsis-linear/nolerp,angles=truncate,products=floor,atan-bits=12,pwm=nearest"]


@settings(max_examples=30, deadline=None)
@given(
    spec=st.sampled_from(CONFIGS),
    poses=st.lists(st.one_of(reachable_poses(), any_poses()), min_size=1, max_size=8),
    previous=st.integers(-9000, 9000),
    repeats=st.integers(1, 3),
)
def test_kept_results_are_the_computed_ones(
    spec: str, poses: list[Pose], previous: int, repeats: int
) -> None:
    config = parse_config(spec)
    kinematics = PortKinematics(config)
    routines = kinematics.routines
    for _ in range(repeats):
        for pose in poses:
            result = kinematics.inverse(pose, previous)
            assert result == inverse_kinematics(pose, previous, routines)
            assert kinematics.inverse(pose, previous) is result
            if isinstance(result, JointAngles):
                assert kinematics.forward(result) == forward_kinematics(result, routines)
                matches = joint_matches(result, routines.match_value)
                assert kinematics.matches(result) == matches


def test_more_distinct_calls_than_kept_still_compute() -> None:
    kinematics = PortKinematics()
    poses = [Pose(200 + index % 50, index // 50, 150, 0, 0, 22) for index in range(MEMO_SIZE + 9)]
    for _ in range(2):
        for pose in poses:
            assert kinematics.inverse(pose, 0) == inverse_kinematics(pose, 0)


def test_a_float_previous_q0_is_not_the_int_kept() -> None:
    kinematics = PortKinematics()
    pose = Pose(0, 0, 300, 0, 0, 22)  # on the z axis: the previous q0 is converted
    kinematics.inverse(pose, 100)
    with pytest.raises(TypeError):  # as inverse_kinematics(pose, 100.0) does
        kinematics.inverse(pose, 100.0)  # type: ignore[arg-type]
