"""Every fixed-point configuration on the scalar port (the board's kinematics) equals the
vectorised port (al5d_fw.analysis.kinematic_np), bit for bit: random profiles, tables and
knobs, on random poses and joint vectors; and the board itself commands what the vectorised
port computes for the same configuration."""

from __future__ import annotations

import dataclasses

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from kin_strategies import any_poses, box_poses, reachable_poses

from al5d_fw.analysis.kinematic_np import VectorKinematics
from al5d_fw.board import Board, ms
from al5d_fw.firmware.common import JOINT_RANGES_CD, JointAngles, Pose
from al5d_fw.firmware.common_h import DEFAULT_CONFIG as DEFAULT_FIRMWARE
from al5d_fw.firmware.fixed_point import (
    DEFAULT_CONFIG,
    KinematicsConfig,
    parse_config,
    port_routines,
)
from al5d_fw.firmware.kinematic import (
    REASONS,
    PortKinematics,
    Unreachable,
    forward_kinematics,
    inverse_kinematics,
)
from al5d_fw.fixmath.table_file import Table
from al5d_fw.fixmath.tables import ATAN_LIST, SINE_CUBIC_LIST, SINE_LINEAR_LIST
from al5d_fw.protocol import Command, Coordinate, MessageId

SINE_TABLES = {"cmsis-cubic": SINE_CUBIC_LIST, "cmsis-linear": SINE_LINEAR_LIST}


@st.composite
def changed_table(draw: st.DrawFn, kind: str, values: tuple[int, ...], high: int) -> Table:
    """The firmware's table with a few entries moved by a few LSB (within the C type)."""
    changed = list(values)
    for _ in range(draw(st.integers(1, 6))):
        index = draw(st.integers(0, len(changed) - 1))
        changed[index] = min(
            high, max(-32768 if high < 65535 else 0, changed[index] + draw(st.integers(-40, 40)))
        )
    return Table(kind, tuple(changed), f"drawn-{kind}")  # type: ignore[arg-type]


@st.composite
def configs(draw: st.DrawFn) -> KinematicsConfig:
    """Any configuration of the port: profiles, maybe tables, every knob."""
    sine = draw(st.sampled_from(("cmsis-cubic", "cmsis-linear")))
    sine_table = draw(st.none() | changed_table(sine, tuple(SINE_TABLES[sine]), 32767))
    atan_table = draw(st.none() | changed_table("atan", tuple(ATAN_LIST), 65535))
    return KinematicsConfig(
        sine=sine,  # type: ignore[arg-type]
        atan=draw(st.sampled_from(("lerp", "nolerp"))),
        sine_table=sine_table,
        atan_table=atan_table,
        angles=draw(st.sampled_from(("round", "truncate"))),
        products=draw(st.sampled_from(("round", "floor"))),
        atan_bits=draw(st.integers(4, 18)),
        pwm=draw(st.sampled_from(("truncate", "nearest"))),
    )


joint_vectors = st.builds(
    JointAngles, *(st.integers(low, high) for low, high in JOINT_RANGES_CD), st.integers(7, 37)
)
poses = st.tuples(
    st.lists(reachable_poses(), min_size=40, max_size=80),
    st.lists(st.one_of(box_poses(), any_poses()), max_size=20),
).map(lambda parts: parts[0] + parts[1])
"""Mostly reachable poses (a knob's effect is often below a centidegree), some of any kind."""


def scalar_answer(pose: Pose, previous: int, config: KinematicsConfig) -> tuple[int, list[int]]:
    q = inverse_kinematics(pose, previous, port_routines(config))
    if isinstance(q, Unreachable):
        return 1 + REASONS.index(q.reason), [0] * 6
    return 0, list(q)


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    config=configs(),
    batch=poses,
    previous=st.integers(-9000, 9000),
    joints=st.lists(joint_vectors, min_size=1, max_size=20),
)
def test_every_knob_scalar_equals_vectorised(
    config: KinematicsConfig, batch: list[Pose], previous: int, joints: list[JointAngles]
) -> None:
    vk = VectorKinematics(config)
    result = vk.inverse(np.array(batch, dtype=np.int32), previous)
    scalar = [scalar_answer(pose, previous, config) for pose in batch]
    assert result.reason.tolist() == [r for r, _ in scalar]
    assert result.q.tolist() == [q for _, q in scalar]
    routines = port_routines(config)
    fk = vk.forward(np.array(joints, dtype=np.int32))
    assert fk.tolist() == [list(forward_kinematics(q, routines)) for q in joints]
    kinematics = PortKinematics(config)
    matches = vk.matches(np.array(joints, dtype=np.int32))
    assert matches.tolist() == [list(kinematics.matches(q)) for q in joints]


def test_the_default_configuration_is_the_firmware() -> None:
    assert parse_config("") == parse_config("default") == DEFAULT_CONFIG == DEFAULT_FIRMWARE.math
    assert DEFAULT_CONFIG.describe() == "cmsis-cubic/lerp"


BOARD_CONFIGS = [
    "angles=truncate",
    "products=floor,pwm=nearest",
    "cmsis-linear/nolerp,atan-bits=9",
]


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(spec=st.sampled_from(BOARD_CONFIGS), pose=reachable_poses())
def test_the_board_commands_what_the_vectorised_port_computes(spec: str, pose: Pose) -> None:
    """X, Y, Z, BETA on a board of that configuration: the effective match values are the
    vectorised port's for the pose (alpha and grip stay at the start position's)."""
    config = parse_config(spec)
    board = Board(config=dataclasses.replace(DEFAULT_FIRMWARE, math=config))
    board.send_message(Command(MessageId.PWMON))
    assert board.run_until_idle(ms(5000))
    for message_id, value in (
        (MessageId.X, pose.x),
        (MessageId.Y, pose.y),
        (MessageId.Z, pose.z),
        (MessageId.BETA, pose.beta),
    ):
        board.send_message(Coordinate(message_id, value))
        assert board.run_until_idle(ms(10000))
    target = Pose(pose.x, pose.y, pose.z, 0, pose.beta, 22)
    vk = VectorKinematics(config)
    answer = vk.inverse(np.array([target], dtype=np.int32), board.joints().q0)
    if answer.reachable[0]:
        assert board.match_values() == tuple(vk.matches(answer.q)[0].tolist())
        assert tuple(board.joints()) == tuple(answer.q[0].tolist())
