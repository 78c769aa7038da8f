"""Hypothesis strategies for the wire protocol and the arm's kinematics.

Built from ``st.integers``, ``st.lists``, ``st.sampled_from`` and ``st.builds`` (a few
``@st.composite``), so that every strategy shrinks toward a small, meaningful example. The
values are checked by the project's own code: :func:`~al5d_fw.protocol.encode_packet` and
:func:`~al5d_fw.protocol.decode_packet` for the protocol, the firmware's forward and inverse
kinematics for poses and programs.

Protocol (:mod:`al5d_fw.protocol`; messages hold physical units, the profile scales them):

- :func:`messages`: valid typed messages of a direction that encode under the profile and
  decode back equal. Coordinate X, Y, Z, GRIP in mm, BETA, ALPHA, Q0..Q3 in degrees;
  Speed in percent (within the profile's speed range); Pose (XYZABG) x, y, z, grip in mm,
  alpha, beta in degrees; Angles q0..q4 in degrees, q5 in mm; FreeHeap in bytes; Program commands
  x, y, z, grip in mm, alpha, beta in degrees, speed in percent, delay in ms (at most the
  profile's ``max_commands``, fitting its receive buffer); TaskList (0..100) and Logger
  (1..50) texts of 7-bit ASCII characters; the Commands without data, SENDAGAIN included.
  Every scaled value fits its C type. Shrinks toward ``Coordinate(X, 0)``: numbers toward 0,
  speeds toward 100 % (clamped into the profile's range), texts and programs toward fewer
  characters and commands.
- :func:`malformed_packets`: unescaped packets (bytes: ``ID data CRC1 CRC2``) that the
  decoder refuses with one :class:`~al5d_fw.protocol.RejectReason`; :func:`malformed_frames`:
  the same SLIP-framed, each giving exactly one rejection in a
  :class:`~al5d_fw.protocol.PacketReceiver`. Lengths in bytes. Shrinks toward the simplest
  packet of the reason (e.g. ``b"\\x01"``, X without its 2 data bytes, for WRONG_LENGTH;
  ``b"\\x00"``, the unknown ID 0 alone, for UNKNOWN_ID).
- :func:`slip_streams`: byte strings of ``min_size..max_size`` bytes, biased toward the SLIP
  special bytes END 0xC0, ESC 0xDB, ESC_END 0xDC, ESC_ESC 0xDD (over 40 % of the bytes):
  runs of them, random bytes and pieces of valid frames. Shrinks toward ``min_size`` END
  bytes.

Kinematics (:mod:`al5d_fw.firmware`; the port's routines of a ``KinematicsConfig``, C
sources aside):

- :func:`joint_vectors`: JointAngles q0..q4 in centidegrees within JOINT_RANGES_CD, q5 (the
  gripper) in mm within GRIP_MIN..GRIP_MAX. Shrinks toward START_JOINTS.
- :func:`workspace_poses`: firmware Poses (x, y, z, grip in mm; alpha, beta in degrees;
  int16) that the inverse kinematics reaches (the forward kinematics of whole-degree joint
  vectors), or refuses (grip, reach or a joint range). Never on the z axis
  (x == y == 0), where the inverse keeps the previous q0 and so the result depends on it;
  elsewhere the previous q0 (taken as 0) does not matter. Shrinks toward START_POSE (the
  forward kinematics of START_JOINTS under the configuration).
- :func:`programs`: protocol Programs of such poses, speeds in percent (the profile's range),
  delays in ms (>= 0), all reachable, at least one unreachable, or either. Shrinks toward
  one command at the start pose, speed 100 % (clamped), delay 0 ms (unreachable: grip 6 mm).

Usage::

    from hypothesis import given
    from al5d_fw.protocol import (Command, Direction, MessageId, PacketReceiver,
                                  RejectReason, decode_packet, encode_packet)
    from al5d_fw.testing.strategies import malformed_frames, messages

    @given(messages(Direction.PC_TO_MCU))
    def test_host_messages_round_trip(message):
        assert decode_packet(encode_packet(message)) == message

    @given(malformed_frames(RejectReason.CRC_MISMATCH))
    def test_a_bad_crc_asks_for_a_resend(wire):
        (rejection,) = PacketReceiver().feed_bytes(wire)
        assert rejection.reply() == Command(MessageId.SENDAGAIN)
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import replace
from functools import partial

from hypothesis import strategies as st
from hypothesis.errors import InvalidArgument
from hypothesis.strategies import SearchStrategy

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
    START_JOINTS,
    JointAngles,
    Pose,
)
from al5d_fw.firmware.fixed_point import DEFAULT_CONFIG, KinematicsConfig, Routines, port_routines
from al5d_fw.firmware.kinematic import forward_kinematics, inverse_kinematics
from al5d_fw.fixmath.c_int import INT16_MAX, INT16_MIN, c_div
from al5d_fw.protocol import (
    DEFAULT_PROFILE,
    END,
    ESC,
    ESC_END,
    ESC_ESC,
    MESSAGE_SPECS,
    Angles,
    Command,
    Coordinate,
    Direction,
    FreeHeap,
    Logger,
    Message,
    MessageId,
    MessageSpec,
    Program,
    ProgramCommand,
    RejectReason,
    Speed,
    TaskList,
    WireProfile,
    encode_packet,
    frame,
    lookup_spec,
    slip_encode,
)
from al5d_fw.protocol import Pose as ProtocolPose
from al5d_fw.protocol.messages import Field
from al5d_fw.protocol.packet import encode_data, packet_bytes
from al5d_fw.protocol.profile import CRC_BYTES, ID_BYTES

__all__ = [
    "joint_vectors",
    "malformed_frames",
    "malformed_packets",
    "messages",
    "programs",
    "slip_streams",
    "workspace_poses",
]

_UNKNOWN_IDS = [raw_id for raw_id in range(256) if lookup_spec(raw_id) is None]
_KNOWN_IDS = [int(message_id) for message_id in MESSAGE_SPECS]
_TEXT_SPECS = [spec for spec in MESSAGE_SPECS.values() if spec.value_type in (TaskList, Logger)]
_COMMAND_FIELDS = {field.name: field for field in ProgramCommand.wire_fields(MessageId.INSTR)}
"""The fields of a program command by name, each with its quantity."""
_RECORDS: dict[type[Message], type[Speed] | type[ProtocolPose] | type[Angles] | type[FreeHeap]] = {
    Speed: Speed,
    ProtocolPose: ProtocolPose,
    Angles: Angles,
    FreeHeap: FreeHeap,
}
"""The messages of fixed integer fields but Coordinate, by their value type."""
_SLIP_SPECIALS = (END, ESC, ESC_END, ESC_ESC)
"""The bytes the SLIP framing treats specially, END first (where streams shrink to)."""
_FULL_SPEED = 100
"""Percent: where every generated speed shrinks to, clamped into the profile's range."""
_FAR_MM = 2 * (L1 + L2 + L3 + L4) + 1
"""mm: a reachable tool point lies within l1 + l2 + l3 + l4 of the shoulder; moved this far
along one axis, its wrist point (within l1 + l4 of it) is beyond l2 + l3: too far."""
_NEAR_MM = 25
"""With beta 0, a tool point within this many mm (per axis) of (l1 + l4, 0, l0) puts the
wrist point within |l3 - l2| = 41 mm of the shoulder: too close."""


def _near(target: int, low: int, high: int, step: int = 1) -> SearchStrategy[int]:
    """Integers in ``low..high`` at whole ``step``s from ``target`` (clamped into the range),
    shrinking toward it."""
    start = min(max(target, low), high)
    return st.integers(-((start - low) // step), (high - start) // step).map(
        lambda steps: start + steps * step
    )


def _outside(low: int, high: int, minimum: int, maximum: int) -> SearchStrategy[int]:
    """Integers in ``minimum..maximum`` outside ``low..high``, shrinking toward ``low - 1``
    (or ``high + 1`` when nothing lies below)."""
    below = [_near(low - 1, minimum, low - 1)] if minimum < low else []
    above = [_near(high + 1, high + 1, maximum)] if high < maximum else []
    return st.one_of(below + above)


# --- messages -------------------------------------------------------------------------------


def _fitting(field: Field, profile: WireProfile) -> tuple[int, int]:
    """The physical values (the field's unit) whose scaled wire value fits its C type."""
    scale = profile.scales.of(field.quantity)
    return -(-field.type.minimum // scale), field.type.maximum // scale


def _speeds(field: Field, profile: WireProfile) -> SearchStrategy[int]:
    """Speeds in percent within the profile's range that fit ``field`` when scaled."""
    low, high = _fitting(field, profile)
    low, high = max(low, profile.speed_min), min(high, profile.speed_max)
    if low > high:
        raise InvalidArgument(
            f"no speed in {profile.speed_min}..{profile.speed_max} % fits the "
            f"{field.type.name} field at WireProfile.scales.speed = {profile.scales.speed}"
        )
    return _near(_FULL_SPEED, low, high)


def _values(field: Field, profile: WireProfile) -> SearchStrategy[int]:
    """Valid values of one integer field under ``profile`` (speeds in its range)."""
    if field.quantity == "speed":
        return _speeds(field, profile)
    return st.integers(*_fitting(field, profile))


def _command_limit(profile: WireProfile) -> int:
    """Commands the receive buffer holds in one INSTR packet (unescaped bytes)."""
    return (profile.max_packet_length - ID_BYTES - CRC_BYTES) // ProgramCommand.size()


def _max_commands(profile: WireProfile) -> int:
    """The most commands a valid program has: ``max_commands``, clamped to the buffer."""
    return min(profile.max_commands, _command_limit(profile))


def _program_commands(profile: WireProfile) -> SearchStrategy[ProgramCommand]:
    """Commands of any field values that encode under ``profile``."""
    return st.builds(
        ProgramCommand, *(_values(field, profile) for field in _COMMAND_FIELDS.values())
    )


def _message_strategy(
    spec: MessageSpec, profile: WireProfile, with_data: bool
) -> SearchStrategy[Message] | None:
    """Valid messages of ``spec``'s ID under ``profile``; ``with_data``: only those whose
    packet carries data (None if there are none)."""
    kind, least = spec.value_type, int(with_data)
    if kind is Command:
        return None if with_data else st.just(Command(spec.id))
    if kind is Program:
        commands = st.lists(
            _program_commands(profile), min_size=least, max_size=_max_commands(profile)
        )
        return st.builds(Program, commands)
    if kind is TaskList or kind is Logger:
        text_type = TaskList if kind is TaskList else Logger
        texts = st.text(
            st.characters(codec="ascii"),
            min_size=max(text_type.MIN_LEN, least),
            max_size=text_type.MAX_LEN,
        )
        return texts.map(text_type)
    if kind is Coordinate:
        (field,) = Coordinate.wire_fields(spec.id)
        return st.builds(Coordinate, st.just(spec.id), _values(field, profile))
    record = _RECORDS[kind]
    return st.builds(record, *(_values(field, profile) for field in record.FIELDS))


def _sent(spec: MessageSpec, direction: Direction | None) -> bool:
    """``spec``'s message goes in ``direction`` (None or BOTH: any)."""
    if direction is Direction.PC_TO_MCU:
        return spec.sent_by_pc
    if direction is Direction.MCU_TO_PC:
        return spec.sent_by_mcu
    return True


def _messages(
    profile: WireProfile, direction: Direction | None = None, with_data: bool = False
) -> SearchStrategy[Message]:
    """:func:`messages`; ``with_data``: only those whose packet carries data."""
    strategies = (
        _message_strategy(spec, profile, with_data)
        for spec in MESSAGE_SPECS.values()
        if _sent(spec, direction)
    )
    return st.one_of([strategy for strategy in strategies if strategy is not None])


def messages(
    direction: Direction | None = None, profile: WireProfile = DEFAULT_PROFILE
) -> SearchStrategy[Message]:
    """Valid typed messages (units in the module docstring) that ``encode_packet`` takes
    under ``profile`` and ``decode_packet`` gives back equal.

    ``direction``: PC_TO_MCU the messages a host may send (spec direction PC_TO_MCU or
    BOTH), MCU_TO_PC those the board sends, None or BOTH all of them.
    """
    return _messages(profile, direction)


# --- malformed packets ----------------------------------------------------------------------


def _overlong(profile: WireProfile) -> SearchStrategy[bytes]:
    """1..64 bytes more than the receive buffer: up to 64 random bytes, then zeros."""
    return st.builds(
        lambda head, extra: head.ljust(profile.max_packet_length + extra, b"\0"),
        st.binary(min_size=1, max_size=64),
        st.integers(1, 64),
    )


def _with_crc_flipped(packet: bytes, mask: int) -> bytes:
    """``packet`` with its CRC bytes XORed with the non-zero 16-bit ``mask``."""
    crc = int.from_bytes(packet[-CRC_BYTES:], "big") ^ mask
    return packet[:-CRC_BYTES] + crc.to_bytes(CRC_BYTES, "big")


def _crc_mismatch(profile: WireProfile) -> SearchStrategy[bytes]:
    """A valid message's packet with data, its CRC wrong."""
    packets = _messages(profile, with_data=True).map(partial(encode_packet, profile=profile))
    return st.builds(_with_crc_flipped, packets, st.integers(1, (1 << 8 * CRC_BYTES) - 1))


def _short_tail(ids: Sequence[int], least: int) -> SearchStrategy[bytes]:
    """One of ``ids`` followed by ``least``..CRC_BYTES bytes: no room for data and a CRC."""
    return st.builds(
        lambda raw_id, tail: bytes((raw_id,)) + tail,
        st.sampled_from(ids),
        st.binary(min_size=least, max_size=CRC_BYTES),
    )


def _unknown_id(profile: WireProfile) -> SearchStrategy[bytes]:
    """An unknown ID alone, with 1..2 bytes, or with 1..64 data bytes and the right CRC."""
    with_data = st.builds(
        partial(packet_bytes, profile=profile),
        st.sampled_from(_UNKNOWN_IDS),
        st.binary(min_size=1, max_size=64),
    )
    return st.one_of(_short_tail(_UNKNOWN_IDS, 0), with_data)


@st.composite
def _sized_packet(
    draw: st.DrawFn, message_id: int, lengths: SearchStrategy[int], profile: WireProfile
) -> bytes:
    """``message_id`` with random data of a length (bytes) drawn from ``lengths``, the
    right CRC."""
    length = draw(lengths)
    return packet_bytes(message_id, draw(st.binary(min_size=length, max_size=length)), profile)


def _wrong_length(profile: WireProfile) -> SearchStrategy[bytes]:
    """A known ID with a data length its spec refuses (0 included, up to what the buffer
    holds) and the right CRC, or with 1..2 bytes after it (2- and 3-byte packets)."""
    limit = profile.max_packet_length - ID_BYTES - CRC_BYTES
    wrong = []
    for spec in MESSAGE_SPECS.values():
        refused = [n for n in range(limit + 1) if not spec.length.allows(n)]
        if refused:
            lengths = st.integers(0, len(refused) - 1).map(refused.__getitem__)
            wrong.append(_sized_packet(spec.id, lengths, profile))
    return st.one_of([*wrong, _short_tail(_KNOWN_IDS, 1)])


@st.composite
def _not_ascii(draw: st.DrawFn, profile: WireProfile) -> bytes:
    """TASKLIST or LOGGER text of an allowed length with one byte above 0x7F."""
    spec = draw(st.sampled_from(_TEXT_SPECS))
    longest = spec.length.maximum or 0
    ascii_bytes = st.integers(0, 0x7F)
    shortest = max(spec.length.minimum, 1)
    text = draw(st.lists(ascii_bytes, min_size=shortest - 1, max_size=longest - 1))
    text.insert(draw(st.integers(0, len(text))), draw(st.integers(0x80, 0xFF)))
    return packet_bytes(spec.id, bytes(text), profile)


def _program_packet(commands: Sequence[ProgramCommand], profile: WireProfile) -> bytes:
    """The INSTR packet of ``commands`` with the right CRC, whatever the profile's limits."""
    return packet_bytes(MessageId.INSTR, encode_data(Program(commands), profile), profile)


def _too_many_possible(profile: WireProfile) -> bool:
    """The receive buffer holds a program of more than ``max_commands`` commands."""
    return _command_limit(profile) > profile.max_commands


def _too_many_commands(profile: WireProfile) -> SearchStrategy[bytes]:
    """INSTR with more than ``max_commands`` commands that still fit the buffer."""
    if not _too_many_possible(profile):
        raise InvalidArgument(
            f"TOO_MANY_COMMANDS cannot occur: WireProfile.max_packet_length = "
            f"{profile.max_packet_length} holds {_command_limit(profile)} commands, not more "
            f"than WireProfile.max_commands = {profile.max_commands}"
        )
    commands = st.lists(
        _program_commands(profile),
        min_size=profile.max_commands + 1,
        max_size=_command_limit(profile),
    )
    return commands.map(partial(_program_packet, profile=profile))


def _bad_speeds(field: Field, profile: WireProfile) -> SearchStrategy[int]:
    """Speeds in percent outside the profile's range that fit ``field`` when scaled."""
    return _outside(profile.speed_min, profile.speed_max, *_fitting(field, profile))


@st.composite
def _program_with_bad_speed(draw: st.DrawFn, profile: WireProfile) -> bytes:
    """A program of valid length whose command at a drawn index has a speed out of range."""
    commands = draw(st.lists(_program_commands(profile), max_size=_max_commands(profile) - 1))
    speed = draw(_bad_speeds(_COMMAND_FIELDS["speed"], profile))
    bad = replace(draw(_program_commands(profile)), speed=speed)
    commands.insert(draw(st.integers(0, len(commands))), bad)
    return _program_packet(commands, profile)


def _speed_out_of_range(profile: WireProfile) -> SearchStrategy[bytes]:
    """SPEED, or a program command's speed, outside the profile's range."""
    (field,) = Speed.FIELDS
    speed = _bad_speeds(field, profile).map(
        lambda percent: packet_bytes(MessageId.SPEED, encode_data(Speed(percent), profile), profile)
    )
    return st.one_of(speed, _program_with_bad_speed(profile))


_MALFORMED: dict[RejectReason, Callable[[WireProfile], SearchStrategy[bytes]]] = {
    RejectReason.OVERLONG: _overlong,
    RejectReason.UNKNOWN_ID: _unknown_id,
    RejectReason.WRONG_LENGTH: _wrong_length,
    RejectReason.CRC_MISMATCH: _crc_mismatch,
    RejectReason.TOO_MANY_COMMANDS: _too_many_commands,
    RejectReason.SPEED_OUT_OF_RANGE: _speed_out_of_range,
    RejectReason.NOT_ASCII: _not_ascii,
}


def malformed_packets(
    reason: RejectReason | None = None, profile: WireProfile = DEFAULT_PROFILE
) -> SearchStrategy[bytes]:
    """Unescaped packets (``ID data CRC1 CRC2``) that ``decode_packet(packet, profile)``
    rejects with ``reason``; None: any reason that can occur under ``profile``.

    OVERLONG: longer than ``max_packet_length``. CRC_MISMATCH: a valid packet with data, its
    CRC wrong. UNKNOWN_ID: an ID outside the table (the right CRC when there is data).
    WRONG_LENGTH: a data length the ID's spec refuses, or 2 or 3 bytes in all. NOT_ASCII: a
    TASKLIST or LOGGER text with a byte above 0x7F. TOO_MANY_COMMANDS: more than
    ``max_commands`` commands (InvalidArgument if the buffer cannot hold more, as under
    DEFAULT_PROFILE). SPEED_OUT_OF_RANGE: SPEED or a command's speed (percent) outside
    ``speed_min..speed_max``. Where the decoder checks a CRC (packets of 4 bytes or more) it
    is right, but in OVERLONG and CRC_MISMATCH packets.
    """
    if reason is not None:
        return _MALFORMED[reason](profile)
    return st.one_of(
        [
            build(profile)
            for kind, build in _MALFORMED.items()
            if kind is not RejectReason.TOO_MANY_COMMANDS or _too_many_possible(profile)
        ]
    )


def malformed_frames(
    reason: RejectReason | None = None, profile: WireProfile = DEFAULT_PROFILE
) -> SearchStrategy[bytes]:
    """:func:`malformed_packets` SLIP-framed (``END packet END``, escaped): fed to
    ``PacketReceiver(profile)``, each yields exactly one Rejection with ``reason`` (an
    OVERLONG one from the SLIP decoder, which does not buffer it)."""
    return malformed_packets(reason, profile).map(slip_encode)


# --- byte streams ---------------------------------------------------------------------------


@st.composite
def _frame_piece(draw: st.DrawFn, frames: SearchStrategy[bytes]) -> bytes:
    """One of ``frames`` from a drawn offset on (shrinking toward the whole frame)."""
    wire = draw(frames)
    return wire[draw(st.integers(0, len(wire) - 1)) :]


_CHUNKS = st.one_of(
    st.lists(st.sampled_from(_SLIP_SPECIALS), min_size=1, max_size=8).map(bytes),
    st.binary(min_size=1, max_size=8),
    _frame_piece(messages().map(frame)),
)


@st.composite
def _stream(draw: st.DrawFn, min_size: int, max_size: int) -> bytes:
    """Chunks joined until a drawn size (``min_size..max_size`` bytes) is reached, cut to it."""
    size = draw(st.integers(min_size, max_size))
    data = bytearray()
    while len(data) < size:
        data += draw(_CHUNKS)
    return bytes(data[:size])


def slip_streams(min_size: int = 0, max_size: int = 256) -> SearchStrategy[bytes]:
    """Byte strings of ``min_size..max_size`` bytes: runs of the SLIP special bytes (END,
    ESC, ESC_END, ESC_ESC), random bytes and pieces of valid frames, cut to a drawn length.
    Shrinks toward ``min_size`` END bytes."""
    if min_size < 0 or min_size > max_size:
        raise InvalidArgument(
            f"slip_streams needs 0 <= min_size <= max_size, not {min_size}..{max_size}"
        )
    return _stream(min_size, max_size)


# --- kinematics -----------------------------------------------------------------------------


def joint_vectors(whole_degrees: bool = False) -> SearchStrategy[JointAngles]:
    """Firmware JointAngles: q0..q4 in centidegrees within JOINT_RANGES_CD (``whole_degrees``:
    multiples of 100), q5 (gripper) in mm within GRIP_MIN..GRIP_MAX. Shrinks toward
    START_JOINTS."""
    step = CENTI if whole_degrees else 1
    joints = (
        _near(start, low, high, step)
        for start, (low, high) in zip(START_JOINTS[:5], JOINT_RANGES_CD, strict=True)
    )
    return st.builds(JointAngles, *joints, _near(START_JOINTS.q5, GRIP_MIN, GRIP_MAX))


def _reaches(pose: Pose, routines: Routines) -> bool:
    """The inverse kinematics gives joint angles for ``pose`` (previous q0 = 0)."""
    return isinstance(inverse_kinematics(pose, 0, routines), JointAngles)


def _accepted(pose: Pose, routines: Routines) -> bool:
    """``pose`` is off the z axis and reachable."""
    return (pose.x, pose.y) != (0, 0) and _reaches(pose, routines)


def _halfway_to_start(q: JointAngles) -> JointAngles:
    """Each joint halfway (toward zero offset, whole degrees kept) to START_JOINTS."""
    angles = [
        start + c_div(value - start, 2 * CENTI) * CENTI
        for value, start in zip(q[:5], START_JOINTS[:5], strict=True)
    ]
    return JointAngles._make([*angles, START_JOINTS.q5 + c_div(q.q5 - START_JOINTS.q5, 2)])


def _reachable_pose(q: JointAngles, routines: Routines) -> Pose:
    """The forward kinematics of ``q``, pulled halfway to the start until it is accepted
    (START_JOINTS itself is: checked by :func:`workspace_poses`)."""
    pose = forward_kinematics(q, routines)
    while not _accepted(pose, routines):
        q = _halfway_to_start(q)
        pose = forward_kinematics(q, routines)
    return pose


def _moved(pose: Pose, axis: int, distance: int) -> Pose:
    """``pose`` moved ``distance`` mm along x, y or z (``axis`` 0, 1, 2)."""
    values = list(pose)
    values[axis] += distance
    return Pose(*values)


def _unreachable(reachable: SearchStrategy[Pose], routines: Routines) -> SearchStrategy[Pose]:
    """Poses the inverse kinematics refuses: grip outside GRIP_MIN..GRIP_MAX, moved too far,
    too close to the shoulder, alpha outside q4's range or mirrored behind the base (q0)."""
    int16 = (INT16_MIN, INT16_MAX)
    bad_grip = st.builds(
        lambda pose, grip: pose._replace(grip=grip),
        reachable,
        _outside(GRIP_MIN, GRIP_MAX, *int16),
    )
    too_far = st.builds(
        _moved,
        reachable,
        st.integers(0, 2),
        _outside(1 - _FAR_MM, _FAR_MM - 1, -2 * _FAR_MM, 2 * _FAR_MM),
    )
    near = st.integers(-_NEAR_MM, _NEAR_MM)
    too_close = st.builds(
        lambda pose, dx, dy, dz: pose._replace(x=L1 + L4 + dx, y=dy, z=L0 + dz, beta=0),
        reachable,
        near,
        near,
        near,
    )
    q4_low, q4_high = (limit // CENTI for limit in JOINT_RANGES_CD[4])
    bad_alpha = st.builds(
        lambda pose, alpha: pose._replace(alpha=alpha),
        reachable,
        _outside(q4_low, q4_high, *int16),
    )
    behind = reachable.map(lambda pose: pose._replace(x=-pose.x, y=-pose.y))
    candidates = st.one_of(bad_grip, too_far, too_close, bad_alpha, behind)
    return candidates.filter(lambda pose: not _reaches(pose, routines))


def workspace_poses(
    reachable: bool = True, config: KinematicsConfig = DEFAULT_CONFIG
) -> SearchStrategy[Pose]:
    """Firmware Poses (x, y, z, grip in mm; alpha, beta in degrees; int16), never on the z
    axis, that ``inverse_kinematics(pose, 0, port_routines(config))`` reaches (``reachable``)
    or refuses (Unreachable).

    Reachable: the forward kinematics of whole-degree joint vectors; one whose pose the
    inverse refuses is pulled halfway to START_JOINTS until it is accepted. Shrinks toward
    the start pose (START_POSE under the firmware's configuration). Unreachable: a reachable
    pose with grip outside 7..37 mm (first: shrinks toward the start pose with grip 6 mm),
    moved too far, moved next to the shoulder, with alpha outside -90..90 degrees or
    mirrored behind the base; the inverse filters the few that it still reaches.
    InvalidArgument if ``config`` cannot reach its own start pose.
    """
    routines = port_routines(config)
    if not _accepted(forward_kinematics(START_JOINTS, routines), routines):
        raise InvalidArgument(f"{config.label()}: the inverse kinematics refuses the start pose")
    poses = joint_vectors(whole_degrees=True).map(partial(_reachable_pose, routines=routines))
    return poses if reachable else _unreachable(poses, routines)


# --- programs -------------------------------------------------------------------------------


def _command(pose: Pose, speed: int, delay: int) -> ProgramCommand:
    """The program command to ``pose`` at ``speed`` percent, then ``delay`` ms."""
    return ProgramCommand(*pose, speed, delay)


@st.composite
def _with_one(
    draw: st.DrawFn,
    others: SearchStrategy[list[ProgramCommand]],
    one: SearchStrategy[ProgramCommand],
) -> list[ProgramCommand]:
    """A list of ``others`` with one ``one`` inserted at a drawn index (shrinking to 0)."""
    commands = draw(others)
    commands.insert(draw(st.integers(0, len(commands))), draw(one))
    return commands


def programs(
    reachable: bool | None = None,
    profile: WireProfile = DEFAULT_PROFILE,
    config: KinematicsConfig = DEFAULT_CONFIG,
    min_commands: int = 1,
    max_commands: int | None = None,
) -> SearchStrategy[Program]:
    """Protocol Programs of ``min_commands..max_commands`` commands (default at most the
    profile's ``max_commands``, clamped to what its buffer holds) that encode under
    ``profile``: each command a :func:`workspace_poses` pose (x, y, z, grip mm; alpha, beta
    degrees) whose values fit the profile's scales, a speed in percent within the profile's
    range, a delay in ms >= 0.

    ``reachable``: True every command's pose is reachable, False at least one is not (so
    at least one command), None either. Shrinks toward one start-pose command at 100 %
    (clamped), 0 ms. Under scales so large that the workspace does not fit the int16
    fields, the poses' filter fails Hypothesis's health check.
    """
    limit = _max_commands(profile)
    most = limit if max_commands is None else max_commands
    least = max(min_commands, 1) if reachable is False else min_commands
    if not 0 <= least <= most <= limit:
        raise InvalidArgument(
            f"programs needs 0 <= min_commands <= max_commands <= {limit} (the profile's "
            "max_commands, clamped to its buffer) and max_commands >= 1 for reachable=False, "
            f"not {min_commands}..{most}"
        )
    ranges = [_fitting(_COMMAND_FIELDS[name], profile) for name in Pose._fields]
    speeds = _speeds(_COMMAND_FIELDS["speed"], profile)
    delays = st.integers(0, _fitting(_COMMAND_FIELDS["delay"], profile)[1])

    def fits(pose: Pose) -> bool:
        return all(low <= value <= high for value, (low, high) in zip(pose, ranges, strict=True))

    def commands(poses: SearchStrategy[Pose]) -> SearchStrategy[ProgramCommand]:
        return st.builds(_command, poses.filter(fits), speeds, delays)

    good = workspace_poses(True, config)
    if reachable:
        chosen = st.lists(commands(good), min_size=least, max_size=most)
    else:
        bad = workspace_poses(False, config)
        either = commands(st.one_of(good, bad))
        if reachable is None:
            chosen = st.lists(either, min_size=least, max_size=most)
        else:
            others = st.lists(either, min_size=least - 1, max_size=most - 1)
            chosen = _with_one(others, commands(bad))
    return st.builds(Program, chosen)
