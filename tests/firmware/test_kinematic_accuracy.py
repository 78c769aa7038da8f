"""Fixed-point kinematics against the float64 reference (al5d_fw.analysis).

Bounds (issue "board"): over the reachable workspace, at least 2 mm from the reach limits and
0.2 deg from the joint limits, the inverse kinematics is within 0.1 deg per joint of the
float64 one and the commanded match values within the equivalent counts; the forward
kinematics is within 1 mm; inverse then forward returns the target within 1 mm, except where
the closed form itself misses (obtuse delta, wrist behind the shoulder), which is counted.
"""

from __future__ import annotations

import itertools

import pytest
from hypothesis import given, settings
from kin_strategies import box_poses, reachable_poses

from al5d_fw.analysis.accuracy import (
    CLOSED_FORM_LIMIT,
    COMPARABLE,
    NEAR_REACH_LIMIT,
    UNREACHABLE,
    Comparison,
    compare,
    max_slope,
)
from al5d_fw.analysis.reference import forward
from al5d_fw.firmware.common import JointAngles, Pose
from al5d_fw.firmware.fixed_point import KinematicsConfig
from al5d_fw.firmware.kinematic import PortKinematics, forward_kinematics

JOINT_TOLERANCE_DEG = 0.1
LIMIT_TOLERANCE_DEG = 0.25
"""Sanity bound on the closed-form-limit poses, outside the issue's accuracy bound."""
FORWARD_TOLERANCE_MM = 1.0


def _grid() -> list[Pose]:
    return [
        Pose(x, y, z, 0, beta, 22)
        for x, y, z, beta in itertools.product(
            range(-440, 441, 55), range(-440, 441, 55), range(-350, 500, 50), range(-90, 91, 45)
        )
    ]


GRID = _grid()


def assert_within_bounds(result: Comparison) -> None:
    assert not result.mismatches, result.mismatches[:5]
    for joint, err in enumerate(result.joint_error):
        assert err <= JOINT_TOLERANCE_DEG, (joint, err)
    for joint, err in enumerate(result.match_error):
        assert err <= JOINT_TOLERANCE_DEG * max_slope(joint) + 1, (joint, err)
    for joint, err in enumerate(result.limit_joint_error):
        assert err <= LIMIT_TOLERANCE_DEG, (joint, err)
    assert result.forward_error <= FORWARD_TOLERANCE_MM
    assert result.round_trip_error <= FORWARD_TOLERANCE_MM
    assert result.round_trip_ref_error <= FORWARD_TOLERANCE_MM


@pytest.mark.parametrize(
    "config",
    [KinematicsConfig(), KinematicsConfig(sine="cmsis-linear")],
    ids=["cubic-lerp", "linear-lerp"],
)
def test_grid_within_bounds(config: KinematicsConfig) -> None:
    profile = config.profile
    result = compare(GRID, PortKinematics(config))
    print(f"\ngrid of {len(GRID)} poses, {profile}: {dict(result.classes)}")
    print(f"joint error {result.joint_error}, match error {result.match_error}")
    print(f"closed-form-limit joint error {result.limit_joint_error}")
    print(f"forward {result.forward_error}, round trip {result.round_trip_ref_error}")
    assert_within_bounds(result)
    # The grid must exercise every class, or the bounds above prove little.
    for kind in (COMPARABLE, CLOSED_FORM_LIMIT, UNREACHABLE, NEAR_REACH_LIMIT):
        assert result.classes[kind] > 0, kind
    assert result.classes[COMPARABLE] > 1000


@settings(max_examples=300, deadline=None)
@given(reachable_poses())
def test_reachable_draws_within_bounds(pose: Pose) -> None:
    assert_within_bounds(compare([pose]))


@settings(max_examples=300, deadline=None)
@given(box_poses())
def test_box_draws_within_bounds(pose: Pose) -> None:
    assert_within_bounds(compare([pose]))


def test_closed_form_limit_misses_target() -> None:
    """Inside the obtuse-delta region the firmware's answer is not the target (but agrees
    with the float64 closed form): the exclusion from the bounds is needed."""
    pose = Pose(30, -50, 0, 0, 90, 22)
    result = compare([pose])
    assert result.classes[CLOSED_FORM_LIMIT] == 1
    assert_within_bounds(result)
    from al5d_fw.firmware.kinematic import inverse_kinematics

    q = inverse_kinematics(pose, 0)
    assert isinstance(q, JointAngles)
    fk = forward_kinematics(q)
    assert max(abs(fk.x - pose.x), abs(fk.y - pose.y), abs(fk.z - pose.z)) > 10


@settings(max_examples=300, deadline=None)
@given(reachable_poses())
def test_forward_within_1mm_on_wire_angles(pose: Pose) -> None:
    """Forward kinematics of whole-degree joint angles (the ANGLES mode) within 1 mm."""
    from al5d_fw.analysis.reference import inverse

    ref = inverse(pose.x, pose.y, pose.z, 0, pose.beta, 22, 0.0)
    if ref.joints is None or ref.reason is not None:
        return
    deg = [round(a) for a in ref.joints[:4]]
    q = JointAngles.from_degrees(*deg, 0, 22)
    fk = forward_kinematics(q)
    want = forward(*deg, 0, 22)
    assert max(abs(fk[i] - want[i]) for i in range(3)) <= FORWARD_TOLERANCE_MM
    assert fk.beta == sum(deg[1:4])
