"""Speed of the fixed-point kinematics and the angle -> PWM conversion (issue: board).

Board figures (thesis Table 4, 100 MHz Cortex-M3): inverse kinematics 105 us, forward
kinematics 36 us, angles -> PWM 28 us. Target: scalar inverse kinematics under 30 us per call.
Run: ``python -m pytest benchmarks/bench_kinematics.py``.
"""

from __future__ import annotations

import pytest
from pytest_benchmark.fixture import BenchmarkFixture

from al5d_fw.firmware.common import START_JOINTS, JointAngles, Pose
from al5d_fw.firmware.fixed_point import KinematicsConfig, Routines, port_routines
from al5d_fw.firmware.kinematic import forward_kinematics, inverse_kinematics
from al5d_fw.firmware.pwm import joint_matches

POSE = Pose(250, 50, 100, 0, 0, 20)
JOINTS = JointAngles(1130, -9372, 13182, -3810, 0, 20)
PROFILES = [port_routines(), port_routines(KinematicsConfig(sine="cmsis-linear", atan="nolerp"))]


@pytest.mark.parametrize("profile", PROFILES, ids=["cubic-lerp", "linear-nolerp"])
def test_inverse_kinematics_scalar(benchmark: BenchmarkFixture, profile: Routines) -> None:
    assert benchmark(inverse_kinematics, POSE, 0, profile) == inverse_kinematics(POSE, 0, profile)


def test_inverse_kinematics_unreachable(benchmark: BenchmarkFixture) -> None:
    far = Pose(300, 300, 300, 0, 0, 22)
    benchmark(inverse_kinematics, far, 0)


@pytest.mark.parametrize("profile", PROFILES, ids=["cubic-lerp", "linear-nolerp"])
def test_forward_kinematics_scalar(benchmark: BenchmarkFixture, profile: Routines) -> None:
    assert benchmark(forward_kinematics, JOINTS, profile).x == 250


def test_angles_to_pwm(benchmark: BenchmarkFixture) -> None:
    assert benchmark(joint_matches, START_JOINTS)[0] == 36500
