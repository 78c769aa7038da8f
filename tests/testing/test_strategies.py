"""al5d_fw.testing.strategies: every strategy generates only values of its documented class,
checked by the protocol's own decoder and the firmware's own kinematics, and shrinks toward
the documented minimal example."""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable
from typing import Any, TypeVar

import pytest
from hypothesis import Phase, find, given, settings
from hypothesis import strategies as st
from hypothesis.errors import InvalidArgument
from hypothesis.strategies import SearchStrategy

from al5d_fw.firmware.common import (
    CENTI,
    GRIP_MAX,
    GRIP_MIN,
    START_JOINTS,
    START_POSE,
    JointAngles,
)
from al5d_fw.firmware.fixed_point import (
    DEFAULT_CONFIG,
    KinematicsConfig,
    parse_config,
    port_routines,
)
from al5d_fw.firmware.kinematic import Unreachable, check_joint_ranges, inverse_kinematics
from al5d_fw.firmware.robot_control import CommandPose
from al5d_fw.protocol import (
    CRC16_CCITT_FALSE,
    DEFAULT_PROFILE,
    END,
    ESC,
    ESC_END,
    ESC_ESC,
    MESSAGE_SPECS,
    Coordinate,
    Direction,
    FieldScales,
    Message,
    MessageId,
    MessageSpec,
    PacketReceiver,
    Program,
    ProgramCommand,
    Rejection,
    RejectReason,
    WireProfile,
    decode_packet,
    encode_packet,
    frame,
)
from al5d_fw.testing.strategies import (
    joint_vectors,
    malformed_frames,
    malformed_packets,
    messages,
    programs,
    slip_streams,
    workspace_poses,
)

T = TypeVar("T")

SCALED = WireProfile(
    byteorder="big",
    crc=CRC16_CCITT_FALSE,
    crc_byteorder="big",
    max_commands=20,
    speed_min=5,
    speed_max=50,
    scales=FieldScales(length=10, angle=100),
)
"""Every profile field away from its default; its buffer holds more than 20 commands."""
PROFILES = [pytest.param(DEFAULT_PROFILE, id="default"), pytest.param(SCALED, id="scaled")]
CONFIGS = [
    pytest.param(DEFAULT_CONFIG, id="firmware"),
    pytest.param(parse_config("cmsis-linear/nolerp"), id="cmsis-linear/nolerp"),
]
SOME = settings(max_examples=40, deadline=None)
FIND = settings(max_examples=2000, database=None, phases=[Phase.generate, Phase.shrink])
SEEK = settings(max_examples=2000, database=None, phases=[Phase.generate])
START_COMMAND = ProgramCommand(*START_POSE, 100, 0)
SPECIAL_BYTES = frozenset((END, ESC, ESC_END, ESC_ESC))


def minimal(strategy: SearchStrategy[T], condition: Callable[[T], bool] = lambda _: True) -> T:
    """The shrunk example of ``strategy`` meeting ``condition`` (find's 2000 examples). No
    database, no explain phase: with a condition that every example meets, find would return
    the explain phase's last variation instead of the shrunk example."""
    return find(strategy, condition, settings=FIND)


def example(strategy: SearchStrategy[T], condition: Callable[[T], bool]) -> T:
    """Some example of ``strategy`` meeting ``condition`` (within 2000 examples), unshrunk."""
    return find(strategy, condition, settings=SEEK)


def reached(pose: Any, config: KinematicsConfig = DEFAULT_CONFIG) -> bool:
    """The firmware's inverse kinematics (previous q0 = 0) gives joint angles for ``pose``."""
    return isinstance(inverse_kinematics(pose, 0, port_routines(config)), JointAngles)


# --- messages ------------------------------------------------------------------------------


@pytest.mark.parametrize("profile", PROFILES)
@settings(max_examples=200, deadline=None)
@given(data=st.data())
def test_messages_round_trip_through_the_decoder_and_the_receiver(
    profile: WireProfile, data: st.DataObject
) -> None:
    message = data.draw(messages(profile=profile))
    assert decode_packet(encode_packet(message, profile), profile) == message
    assert list(PacketReceiver(profile).feed_bytes(frame(message, profile))) == [message]


@pytest.mark.parametrize("direction", [Direction.PC_TO_MCU, Direction.MCU_TO_PC])
@SOME
@given(data=st.data())
def test_messages_of_a_direction_are_sent_that_way(
    direction: Direction, data: st.DataObject
) -> None:
    message = data.draw(messages(direction))
    assert MESSAGE_SPECS[message.id].direction in (direction, Direction.BOTH)


def sent_in(direction: Direction | None, spec: MessageSpec) -> bool:
    if direction is Direction.PC_TO_MCU:
        return spec.direction is not Direction.MCU_TO_PC
    if direction is Direction.MCU_TO_PC:
        return spec.direction is not Direction.PC_TO_MCU
    return True


@pytest.mark.parametrize(
    ("direction", "message_id"),
    [
        (direction, spec.id)
        for direction in (None, Direction.BOTH, Direction.PC_TO_MCU, Direction.MCU_TO_PC)
        for spec in MESSAGE_SPECS.values()
        if sent_in(direction, spec)
    ],
)
def test_messages_of_a_direction_include_each_of_its_ids(
    direction: Direction | None, message_id: MessageId
) -> None:
    def has_the_id(message: Message) -> bool:
        return message.id is message_id

    example(messages(direction), has_the_id)


def test_program_messages_reach_the_profiles_command_limit() -> None:
    two = WireProfile(max_commands=2)
    program = example(
        messages(profile=two), lambda m: isinstance(m, Program) and len(m.commands) >= 2
    )
    assert isinstance(program, Program) and len(program.commands) == two.max_commands
    assert decode_packet(encode_packet(program, two), two) == program


# --- malformed packets and frames ------------------------------------------------------------

MALFORMED_CASES = [
    pytest.param(reason, profile, id=f"{reason.name}-{name}")
    for reason in RejectReason
    for profile, name in ((DEFAULT_PROFILE, "default"), (SCALED, "scaled"))
    if not (reason is RejectReason.TOO_MANY_COMMANDS and profile is DEFAULT_PROFILE)
]


def rejections(frame_bytes: bytes, profile: WireProfile) -> list[RejectReason]:
    results = list(PacketReceiver(profile).feed_bytes(frame_bytes))
    assert all(isinstance(result, Rejection) for result in results), results
    return [result.reason for result in results if isinstance(result, Rejection)]


@pytest.mark.parametrize(("reason", "profile"), MALFORMED_CASES)
@SOME
@given(data=st.data())
def test_malformed_packets_are_rejected_for_their_reason(
    reason: RejectReason, profile: WireProfile, data: st.DataObject
) -> None:
    result = decode_packet(data.draw(malformed_packets(reason, profile)), profile)
    assert isinstance(result, Rejection) and result.reason is reason, result


@pytest.mark.parametrize(("reason", "profile"), MALFORMED_CASES)
@SOME
@given(data=st.data())
def test_malformed_frames_give_one_rejection_of_their_reason(
    reason: RejectReason, profile: WireProfile, data: st.DataObject
) -> None:
    assert rejections(data.draw(malformed_frames(reason, profile)), profile) == [reason]


@pytest.mark.parametrize("strategy", [malformed_packets, malformed_frames])
def test_too_many_commands_needs_a_buffer_holding_more_than_max_commands(
    strategy: Callable[..., SearchStrategy[bytes]],
) -> None:
    with pytest.raises(InvalidArgument, match=r"max_packet_length.*max_commands"):
        strategy(RejectReason.TOO_MANY_COMMANDS, DEFAULT_PROFILE)


@SOME
@given(malformed_frames())
def test_any_reason_under_the_default_profile_is_a_possible_one(frame_bytes: bytes) -> None:
    (reason,) = rejections(frame_bytes, DEFAULT_PROFILE)
    assert reason is not RejectReason.TOO_MANY_COMMANDS


@pytest.mark.parametrize(("reason", "profile"), MALFORMED_CASES)
def test_any_reason_includes_each_possible_one(reason: RejectReason, profile: WireProfile) -> None:
    def rejected_for_reason(packet: bytes) -> bool:
        result = decode_packet(packet, profile)
        return isinstance(result, Rejection) and result.reason is reason

    example(malformed_packets(None, profile), rejected_for_reason)


# --- joint vectors and poses ---------------------------------------------------------------


@SOME
@given(joint_vectors())
def test_joint_vectors_lie_in_the_ranges(q: JointAngles) -> None:
    assert check_joint_ranges(q) is None and GRIP_MIN <= q.q5 <= GRIP_MAX


@SOME
@given(joint_vectors(whole_degrees=True))
def test_whole_degree_joint_vectors_are_whole_degrees(q: JointAngles) -> None:
    assert check_joint_ranges(q) is None and GRIP_MIN <= q.q5 <= GRIP_MAX
    assert all(angle % CENTI == 0 for angle in q[:5])


@pytest.mark.parametrize("config", CONFIGS)
@SOME
@given(data=st.data())
def test_reachable_poses_are_reached_off_the_z_axis(
    config: KinematicsConfig, data: st.DataObject
) -> None:
    pose = data.draw(workspace_poses(True, config))
    assert reached(pose, config) and (pose.x, pose.y) != (0, 0)


@pytest.mark.parametrize("config", CONFIGS)
@SOME
@given(data=st.data())
def test_unreachable_poses_are_refused(config: KinematicsConfig, data: st.DataObject) -> None:
    pose = data.draw(workspace_poses(False, config))
    assert isinstance(inverse_kinematics(pose, 0, port_routines(config)), Unreachable)
    assert (pose.x, pose.y) != (0, 0)


# --- programs ------------------------------------------------------------------------------


def check_encodes(program: Program, profile: WireProfile) -> None:
    assert decode_packet(encode_packet(program, profile), profile) == program
    assert all(command.delay >= 0 for command in program.commands)


@pytest.mark.parametrize("profile", PROFILES)
@SOME
@given(data=st.data())
def test_reachable_programs_reach_every_command(profile: WireProfile, data: st.DataObject) -> None:
    program = data.draw(programs(True, profile))
    check_encodes(program, profile)
    assert len(program.commands) >= 1 and all(map(reached, map(CommandPose, program.commands)))


@pytest.mark.parametrize("profile", PROFILES)
@SOME
@given(data=st.data())
def test_unreachable_programs_miss_a_command(profile: WireProfile, data: st.DataObject) -> None:
    program = data.draw(programs(False, profile))
    check_encodes(program, profile)
    assert not all(map(reached, map(CommandPose, program.commands)))


@SOME
@given(programs(None, SCALED, parse_config("cmsis-linear/nolerp"), min_commands=2, max_commands=5))
def test_programs_keep_their_length_bounds(program: Program) -> None:
    check_encodes(program, SCALED)
    assert 2 <= len(program.commands) <= 5


ROOMY = WireProfile(max_commands=500)
"""A program limit beyond the 100 commands the default buffer holds."""


@settings(max_examples=3, deadline=None)
@given(programs(profile=ROOMY, min_commands=100))
def test_program_length_defaults_to_what_the_buffer_holds(program: Program) -> None:
    assert len(program.commands) == 100
    check_encodes(program, ROOMY)
    with pytest.raises(InvalidArgument, match="min_commands"):
        programs(profile=ROOMY, min_commands=101)


@pytest.mark.parametrize(("least", "most"), [(3, 2), (1, 101), (-1, None)])
def test_programs_refuse_impossible_lengths(least: int, most: int | None) -> None:
    with pytest.raises(InvalidArgument, match="min_commands"):
        programs(min_commands=least, max_commands=most)


def test_unreachable_programs_need_a_command() -> None:
    with pytest.raises(InvalidArgument):
        programs(False, min_commands=0, max_commands=0)
    assert minimal(programs(False, min_commands=0)).commands == (
        ProgramCommand(*START_POSE._replace(grip=GRIP_MIN - 1), 100, 0),
    )


# --- byte streams --------------------------------------------------------------------------


@pytest.mark.parametrize(("low", "high"), [(0, 256), (5, 9), (300, 400)])
@SOME
@given(data=st.data())
def test_slip_streams_keep_their_size_bounds(low: int, high: int, data: st.DataObject) -> None:
    stream = data.draw(slip_streams(low, high))
    assert isinstance(stream, bytes) and low <= len(stream) <= high


def test_slip_streams_are_mostly_special_bytes_and_never_upset_the_receiver() -> None:
    counts: Counter[str] = Counter()

    @settings(max_examples=150, deadline=None, derandomize=True, database=None)
    @given(slip_streams())
    def measure(stream: bytes) -> None:
        for profile in (DEFAULT_PROFILE, SCALED):
            list(PacketReceiver(profile).feed_bytes(stream))
        counts["special"] += sum(byte in SPECIAL_BYTES for byte in stream)
        counts["all"] += len(stream)

    measure()
    assert counts["special"] >= 0.25 * counts["all"] > 0  # measured: 43 %


@pytest.mark.parametrize(("low", "high"), [(-1, 5), (6, 5)])
def test_slip_streams_refuse_bad_bounds(low: int, high: int) -> None:
    with pytest.raises(InvalidArgument, match="min_size"):
        slip_streams(low, high)


# --- shrinking -----------------------------------------------------------------------------


@pytest.mark.parametrize("whole_degrees", [False, True])
def test_joint_vectors_shrink_to_the_start(whole_degrees: bool) -> None:
    assert minimal(joint_vectors(whole_degrees)) == START_JOINTS


def test_poses_shrink_to_the_start_pose() -> None:
    assert minimal(workspace_poses()) == START_POSE
    assert minimal(workspace_poses(False)) == START_POSE._replace(grip=GRIP_MIN - 1)


def test_programs_shrink_to_start_pose_commands() -> None:
    assert minimal(programs(), lambda p: len(p.commands) >= 3).commands == (START_COMMAND,) * 3
    slow = ProgramCommand(*START_POSE, SCALED.speed_max, 0)
    assert minimal(programs(profile=SCALED)).commands == (slow,)


def test_protocol_strategies_shrink_to_their_simplest_bytes() -> None:
    assert minimal(messages()) == Coordinate(MessageId.X, 0)
    assert minimal(malformed_packets(RejectReason.WRONG_LENGTH)) == bytes((MessageId.X,))
    assert minimal(malformed_packets(RejectReason.UNKNOWN_ID)) == b"\0"
    assert minimal(slip_streams(min_size=3)) == bytes((END,) * 3)
