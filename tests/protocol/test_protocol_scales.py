"""Field scales of the wire profile: unscaled bytes unchanged, scaled encode/decode (C
truncation toward zero), overflow errors, a scaled board end to end, the scenario [wire]."""

from __future__ import annotations

import dataclasses
import math
import struct
from collections.abc import Callable
from fractions import Fraction
from pathlib import Path
from typing import TypeVar

import pytest
from hypothesis import given
from hypothesis import strategies as st
from protocol_strategies import any_message, int16s

from al5d_fw.board import Board, ms
from al5d_fw.protocol import (
    DEFAULT_PROFILE,
    Angles,
    Command,
    Coordinate,
    FieldScales,
    FreeHeap,
    Logger,
    Message,
    MessageId,
    PacketReceiver,
    Pose,
    Program,
    ProgramCommand,
    Rejection,
    RejectReason,
    Speed,
    TaskList,
    WireProfile,
    decode_packet,
    encode_packet,
    frame,
)
from al5d_fw.protocol.messages import IntRecord
from al5d_fw.scenario import ScenarioError, Send, load_scenario, parse_scenario

LENGTH, ANGLE, SPEED, DELAY = "length", "angle", "speed", "delay"
POSE_UNITS = (LENGTH, LENGTH, LENGTH, ANGLE, ANGLE, LENGTH)
# The brief's assignment of quantities, written out by hand (not read from messages.py).
RECORD_UNITS: dict[type, tuple[str | None, ...]] = {
    Pose: POSE_UNITS,
    Angles: (ANGLE,) * 5 + (LENGTH,),
    ProgramCommand: (*POSE_UNITS, SPEED, DELAY),
    Speed: (SPEED,),
    FreeHeap: (None,),
}
COORDINATE_UNITS = {
    MessageId.X: LENGTH,
    MessageId.Y: LENGTH,
    MessageId.Z: LENGTH,
    MessageId.BETA: ANGLE,
    MessageId.ALPHA: ANGLE,
    MessageId.GRIP: LENGTH,
    MessageId.Q0: ANGLE,
    MessageId.Q1: ANGLE,
    MessageId.Q2: ANGLE,
    MessageId.Q3: ANGLE,
}
WIDE = WireProfile(speed_min=1, speed_max=2**31 - 1)
"""Unscaled, any speed the firmware can run (1..INT32_MAX): reads the raw wire values of a
scaled packet."""

scale_values = st.one_of(st.sampled_from([1, 2, 10, 100]), st.integers(1, 1000))
field_scales = st.builds(FieldScales, scale_values, scale_values, scale_values, scale_values)


def _scale(value: int, unit: str | None, scales: FieldScales) -> int:
    return value if unit is None else value * getattr(scales, unit)


def _scaled_copy(message: Message, scales: FieldScales) -> Message:
    """``message`` with every field multiplied by its scale; ValueError when one no longer
    fits its C type (the message classes check their ranges)."""
    if isinstance(message, Coordinate):
        return Coordinate(message.id, _scale(message.value, COORDINATE_UNITS[message.id], scales))
    if isinstance(message, Program):
        return Program([_scaled_record(command, scales) for command in message.commands])
    if isinstance(message, Pose | Angles | Speed | FreeHeap):
        return _scaled_record(message, scales)
    return message


_R = TypeVar("_R", bound=IntRecord)


def _scaled_record(record: _R, scales: FieldScales) -> _R:
    values = dataclasses.astuple(record)  # type: ignore[call-overload]
    units = RECORD_UNITS[type(record)]
    build: Callable[..., _R] = type(record)
    return build(*[_scale(v, u, scales) for v, u in zip(values, units, strict=True)])


def _reference_packet(message: Message) -> bytes:
    """ID and data of the thesis's wire format, by struct: little-endian, unscaled (the CRC
    is tested elsewhere)."""
    if isinstance(message, Command):
        return bytes((message.id,))
    if isinstance(message, TaskList | Logger):
        data = message.text.encode("ascii")
    elif isinstance(message, Coordinate):
        data = struct.pack("<h", message.value)
    elif isinstance(message, Program):
        data = b"".join(struct.pack("<8h", *dataclasses.astuple(c)) for c in message.commands)
    elif isinstance(message, Speed):
        data = struct.pack("<i", message.percent)
    elif isinstance(message, FreeHeap):
        data = struct.pack("<I", message.free_bytes)
    else:
        data = struct.pack("<6h", *dataclasses.astuple(message))
    return bytes((message.id,)) + data


# ------------------------------------------------------------------ unscaled = unchanged


@given(any_message)
def test_scales_of_one_leave_every_packet_as_the_thesis_format(message: Message) -> None:
    explicit = WireProfile(scales=FieldScales(length=1, angle=1, speed=1, delay=1))
    packet = encode_packet(message, explicit)
    assert packet == encode_packet(message)
    crc = packet[-2:] if len(packet) > 1 else b""
    assert packet == _reference_packet(message) + crc
    assert decode_packet(packet, explicit) == message


def test_the_default_profile_has_unit_scales() -> None:
    assert DEFAULT_PROFILE.scales == FieldScales(1, 1, 1, 1)


# ------------------------------------------------------------------ scaled encode / decode


@given(any_message, field_scales)
def test_scaled_packets_carry_each_field_times_its_scale(
    message: Message, scales: FieldScales
) -> None:
    profile = WireProfile(scales=scales)
    try:
        expected_wire = _scaled_copy(message, scales)
    except ValueError:
        with pytest.raises(ValueError, match=r"scale \d+ = -?\d+ is outside the int"):
            encode_packet(message, profile)
        return
    packet = encode_packet(message, profile)
    assert decode_packet(packet, WIDE) == expected_wire
    assert decode_packet(packet, profile) == message


@given(int16s, st.integers(1, 40_000))
def test_decoding_truncates_toward_zero(wire: int, scale: int) -> None:
    packet = encode_packet(Coordinate(MessageId.Y, wire))
    decoded = decode_packet(packet, WireProfile(scales=FieldScales(length=scale)))
    assert decoded == Coordinate(MessageId.Y, math.trunc(Fraction(wire, scale)))


@pytest.mark.parametrize(
    ("wire", "mm"), [(2509, 250), (-2509, -250), (-5, 0), (5, 0), (-10, -1), (-19, -1)]
)
def test_negative_values_truncate_toward_zero_not_down(wire: int, mm: int) -> None:
    packet = encode_packet(Coordinate(MessageId.X, wire))
    assert decode_packet(packet, WireProfile(scales=FieldScales(length=10))).value == mm  # type: ignore[union-attr]


def test_each_quantity_scales_only_its_own_fields() -> None:
    profile = WireProfile(scales=FieldScales(length=2, angle=3, speed=5, delay=7))
    command = ProgramCommand(1, 2, 3, 4, 5, 6, 7, 8)
    wire = decode_packet(encode_packet(Program([command]), profile), WIDE)
    assert wire == Program([ProgramCommand(2, 4, 6, 12, 15, 12, 35, 56)])
    angles = decode_packet(encode_packet(Angles(1, 2, 3, 4, 5, 6), profile), WIDE)
    assert angles == Angles(3, 6, 9, 12, 15, 12)
    assert decode_packet(encode_packet(Speed(9), profile), WIDE) == Speed(45)
    assert decode_packet(encode_packet(FreeHeap(3008), profile), WIDE) == FreeHeap(3008)
    assert decode_packet(encode_packet(Coordinate(MessageId.Q2, 9), profile), WIDE) == (
        Coordinate(MessageId.Q2, 27)
    )


@pytest.mark.parametrize(
    ("message", "scales", "text"),
    [
        (
            Coordinate(MessageId.X, 3277),
            FieldScales(length=10),
            "X.value = 3277 x length scale 10 = 32770 is outside the int16 range -32768..32767",
        ),
        (Coordinate(MessageId.BETA, -328), FieldScales(angle=100), "BETA.value = -328 x angle"),
        (Speed(100), FieldScales(speed=2**25), "SPEED.percent = 100 x speed scale 33554432"),
        (Pose(0, 0, 0, 0, 0, 3000), FieldScales(length=11), "XYZABG.grip = 3000 x length"),
        (
            Program(
                [ProgramCommand(0, 0, 0, 0, 0, 0, 1, 0)] * 2
                + [ProgramCommand(0, 0, 0, 0, 0, 0, 1, 500)]
            ),
            FieldScales(delay=100),
            "INSTR commands[2].delay = 500 x delay scale 100 = 50000",
        ),
    ],
)
def test_a_scaled_value_that_does_not_fit_is_the_senders_error(
    message: Message, scales: FieldScales, text: str
) -> None:
    with pytest.raises(ValueError, match=r"^" + text.replace(".", r"\.").replace("[", r"\[")):
        encode_packet(message, WireProfile(scales=scales))


def test_the_speed_range_applies_to_the_physical_speed() -> None:
    profile = WireProfile(scales=FieldScales(speed=10))
    assert decode_packet(encode_packet(Speed(100), profile), WIDE) == Speed(1000)
    assert decode_packet(encode_packet(Speed(1009), WIDE), profile) == Speed(100)
    rejected = decode_packet(encode_packet(Speed(1010), WIDE), profile)
    assert isinstance(rejected, Rejection)
    assert rejected.reason is RejectReason.SPEED_OUT_OF_RANGE
    assert rejected.text == "SPEED 101 outside 1..100"
    with pytest.raises(ValueError, match=r"SPEED 101 outside 1\.\.100"):
        encode_packet(Speed(101), profile)
    too_slow = encode_packet(Program([ProgramCommand(0, 0, 0, 0, 0, 0, 9, 0)]))
    assert decode_packet(too_slow, profile) == Rejection(
        RejectReason.SPEED_OUT_OF_RANGE, "INSTR command 1: speed 0 outside 1..100", 12
    )


@pytest.mark.parametrize(
    ("kwargs", "error", "text"),
    [
        ({"length": 0}, ValueError, "FieldScales.length = 0 is outside 1..2147483647"),
        ({"angle": -10}, ValueError, "FieldScales.angle = -10 is outside"),
        ({"speed": 2**31}, ValueError, "FieldScales.speed = 2147483648 is outside"),
        ({"delay": True}, TypeError, "FieldScales.delay must be an int, not bool"),
        ({"length": 2.5}, TypeError, "FieldScales.length must be an int, not float"),
    ],
)
def test_scales_must_be_positive_int32(
    kwargs: dict[str, object], error: type[Exception], text: str
) -> None:
    with pytest.raises(error, match=text):
        FieldScales(**kwargs)  # type: ignore[arg-type]


def test_the_profile_wants_a_field_scales_value() -> None:
    with pytest.raises(TypeError, match=r"WireProfile\.scales must be a FieldScales, not dict"):
        WireProfile(scales={"length": 10})  # type: ignore[arg-type]


# ------------------------------------------------------------------ a scaled board


def _wire_messages(data: bytes) -> list[object]:
    """What an unscaled receiver reads from ``data``: the raw wire values."""
    return list(PacketReceiver(WIDE).feed_bytes(data))


def test_a_board_with_length_scale_10_moves_to_the_physical_pose() -> None:
    board = Board(profile=WireProfile(scales=FieldScales(length=10)))
    board.send(frame(Command(MessageId.PWMON)))
    assert board.run_until_idle(ms(2_000))
    start = len(board.tx_bytes)
    board.send(frame(Coordinate(MessageId.X, 2500)))  # 2500 tenths of a mm, sent unscaled
    assert board.run_until_idle(ms(5_000))
    assert board.pose().x == 250

    reference = Board()
    reference.send_message(Command(MessageId.PWMON))
    assert reference.run_until_idle(ms(2_000))
    reference.send_message(Coordinate(MessageId.X, 250))
    assert reference.run_until_idle(ms(5_000))
    assert board.joints() == reference.joints()
    assert board.match_values() == reference.match_values()

    # Replies: physical for the board's own decoding, scaled on the wire (q5 is a length).
    angles = reference.messages()[-1]
    assert isinstance(angles, Angles)
    assert board.messages()[-1] == angles
    assert _wire_messages(bytes(board.tx_bytes[start:])) == [
        dataclasses.replace(angles, q5=angles.q5 * 10)
    ]
    power_on = _wire_messages(bytes(board.tx_bytes[:start]))
    assert power_on[0] == Pose(3040, 0, 2150, 0, 0, 220)
    assert board.messages()[0] == Pose(304, 0, 215, 0, 0, 22)


def test_a_board_truncates_a_negative_scaled_coordinate_toward_zero() -> None:
    board = Board(profile=WireProfile(scales=FieldScales(length=10)))
    board.send(frame(Command(MessageId.PWMON)))
    assert board.run_until_idle(ms(2_000))
    board.send(frame(Coordinate(MessageId.Y, -9)))
    assert board.run_until_idle(ms(5_000))
    assert board.pose().y == 0
    board.send(frame(Coordinate(MessageId.Y, -15)))
    assert board.run_until_idle(ms(5_000))
    assert board.pose().y == -1


# ------------------------------------------------------------------ scenario [wire]

HEAD = '[scenario]\nname = "t"\nend_after_ms = 10\n'


def test_a_scenario_sets_the_scales_and_frames_physical_values(tmp_path: Path) -> None:
    text = HEAD + (
        '[wire]\nbyteorder = "big"\n[wire.scales]\nlength = 10\nangle = 100\n'
        '[[action]]\nsend = "X"\nvalue = 250\n'
        '[[action]]\nsend = "ALPHA"\nvalue = -45\n'
    )
    scenario = parse_scenario(text)
    profile = WireProfile(byteorder="big", scales=FieldScales(length=10, angle=100))
    assert scenario.profile == profile
    assert [action.step for action in scenario.actions] == [
        Send(frame(Coordinate(MessageId.X, 2500), WireProfile(byteorder="big"))),
        Send(frame(Coordinate(MessageId.ALPHA, -4500), WireProfile(byteorder="big"))),
    ]
    inline = parse_scenario(HEAD + "[wire]\nscales = { delay = 1000, speed = 2 }\n")
    assert inline.profile.scales == FieldScales(speed=2, delay=1000)
    alone = parse_scenario(HEAD + "[wire.scales]\nlength = 65\nangle = 121\n")
    assert alone.profile.scales == FieldScales(length=65, angle=121)


@pytest.mark.parametrize(
    ("body", "line", "reason"),
    [
        ("[wire.scales]\nlength = 0\n", 5, "FieldScales.length = 0 is outside 1.."),
        ('[wire]\ncrc = "CRC-16/ARC"\n[wire.scales]\nangle = "x"\n', 7, "angle must be an integer"),
        ("[wire.scales]\nlenght = 2\n", 5, "unknown key 'lenght' in [wire.scales]"),
        ("[wire.scales]\nspeed = 2147483648\n", 5, "FieldScales.speed = 2147483648 is outside"),
        ("[wire]\nscales = 3\n", 5, "scales must be a table ([wire.scales]), not an integer"),
        ("[wire]\nscales = { delay = -1 }\n", 5, "FieldScales.delay = -1 is outside 1.."),
        (
            "[wire.scales]\nlength = 66\n",
            4,
            "scales too large for the firmware's replies: XYZABG.z = 501 x length scale 66",
        ),
        (
            "[wire]\nmax_commands = 5\n\n[wire.scales]\nangle = 122\n",
            7,
            "firmware's replies: XYZABG.beta = 270 x angle scale 122 = 32940 is outside",
        ),
        (
            '[wire.scales]\nlength = 10\n[[action]]\nsend = "X"\nvalue = 3277\n',
            8,
            "X.value = 3277 x length scale 10 = 32770 is outside the int16 range",
        ),
    ],
)
def test_scenario_scale_errors_name_file_and_line(
    tmp_path: Path, body: str, line: int, reason: str
) -> None:
    path = tmp_path / "s.toml"
    path.write_text(HEAD + body, encoding="utf-8")
    with pytest.raises(ScenarioError) as caught:
        load_scenario(path)
    assert str(caught.value).startswith(f"{path}:{line}: "), str(caught.value)
    assert reason in caught.value.reason, caught.value.reason
