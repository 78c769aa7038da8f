"""Packets: every ID round-trips; exact bytes of hand-checked frames; encode-side errors."""

from __future__ import annotations

import binascii

import pytest
from hypothesis import given
from hypothesis import strategies as st
from protocol_strategies import any_message, crc_bitwise, messages_for, program_commands

from al5d_fw.protocol import (
    CRC16_CCITT_FALSE,
    Command,
    Coordinate,
    FreeHeap,
    Logger,
    Message,
    MessageId,
    PacketReceiver,
    Pose,
    Program,
    ProgramCommand,
    Speed,
    TaskList,
    WireProfile,
    decode_packet,
    encode_packet,
    frame,
)


@pytest.mark.parametrize("message_id", list(MessageId), ids=lambda m: m.name)
@given(data=st.data())
def test_every_id_round_trips(message_id: MessageId, data: st.DataObject) -> None:
    message = data.draw(messages_for(message_id))
    packet = encode_packet(message)
    assert packet[0] == message_id
    assert decode_packet(packet) == message
    assert list(PacketReceiver().feed_bytes(frame(message))) == [message]


@given(any_message)
def test_round_trip_under_a_non_default_profile(message: Message) -> None:
    profile = WireProfile(byteorder="big", crc=CRC16_CCITT_FALSE, crc_byteorder="big")
    assert decode_packet(encode_packet(message, profile), profile) == message


@given(any_message)
def test_packet_layout_id_data_crc(message: Message) -> None:
    """ID, then data, then CRC-16/ARC of the data only, low byte first; no CRC without data."""
    packet = encode_packet(message)
    if len(packet) == 1:
        return
    data, crc = packet[1:-2], packet[-2] | packet[-1] << 8
    assert data and crc == crc_bitwise(data)


# Hand-written from REFERENCE.md section 6: END ID data(LE) CRC1(low) CRC2(high) END, escaping
# 0xC0 -> DB DC and 0xDB -> DB DD between the ENDs. CRC values checked below with crc_bitwise.
HAND_FRAMES = [
    # X = 304 = 0x0130 -> 30 01; CRC 0xC0D5 -> D5 C0, and C0 must be escaped.
    (Coordinate(MessageId.X, 304), "C0 01 30 01 D5 DB DC C0"),
    # Q1 = -90 = 0xFFA6 -> A6 FF; CRC 0xE03B.
    (Coordinate(MessageId.Q1, -90), "C0 08 A6 FF 3B E0 C0"),
    # SPEED 30 -> int32 1E 00 00 00; CRC 0x2806.
    (Speed(30), "C0 0D 1E 00 00 00 06 28 C0"),
    # Start pose 304, 0, 215, 0, 0, 22; CRC 0x6606.
    (Pose(304, 0, 215, 0, 0, 22), "C0 15 30 01 00 00 D7 00 00 00 00 00 16 00 06 66 C0"),
    # FreeHeap is 3008 = 0x0BC0 -> C0 0B 00 00, the C0 escaped; CRC 0xC24D.
    (FreeHeap(3008), "C0 1E DB DC 0B 00 00 4D C2 C0"),
    # LOGGER "Hi"; CRC 0x2EF6.
    (Logger("Hi"), "C0 28 48 69 F6 2E C0"),
    # One program command 304,0,215,0,0,22 speed 30 delay 500 (0x01F4); CRC 0xBF61.
    (
        Program([ProgramCommand(304, 0, 215, 0, 0, 22, 30, 500)]),
        "C0 0C 30 01 00 00 D7 00 00 00 00 00 16 00 1E 00 F4 01 61 BF C0",
    ),
    # No data, no CRC.
    (Command(MessageId.PAUSE), "C0 2E C0"),
    (Command(MessageId.SENDAGAIN), "C0 35 C0"),
    (Program([]), "C0 0C C0"),
    (TaskList(""), "C0 1F C0"),
]


@pytest.mark.parametrize(("message", "wire"), HAND_FRAMES, ids=lambda v: repr(v)[:30])
def test_hand_checked_frames(message: Message, wire: str) -> None:
    assert frame(message) == bytes.fromhex(wire)
    assert list(PacketReceiver().feed_bytes(bytes.fromhex(wire))) == [message]


@pytest.mark.parametrize(
    ("data", "crc"),
    [
        ("30 01", 0xC0D5),
        ("A6 FF", 0xE03B),
        ("1E 00 00 00", 0x2806),
        ("30 01 00 00 D7 00 00 00 00 00 16 00", 0x6606),
        ("C0 0B 00 00", 0xC24D),
        ("48 69", 0x2EF6),
        ("30 01 00 00 D7 00 00 00 00 00 16 00 1E 00 F4 01", 0xBF61),
    ],
)
def test_hand_frame_crcs_by_the_bitwise_definition(data: str, crc: int) -> None:
    assert crc_bitwise(bytes.fromhex(data)) == crc


def test_profile_byte_orders_and_crc_change_the_bytes() -> None:
    profile = WireProfile(byteorder="big", crc=CRC16_CCITT_FALSE, crc_byteorder="big")
    crc = binascii.crc_hqx(bytes([0x01, 0x30]), 0xFFFF)
    assert crc == 0x186D
    assert encode_packet(Coordinate(MessageId.X, 304), profile) == bytes(
        [1, 0x01, 0x30, 0x18, 0x6D]
    )
    little_crc_first = WireProfile(crc_byteorder="big")
    assert encode_packet(Coordinate(MessageId.X, 304), little_crc_first) == bytes(
        [1, 0x30, 0x01, 0xC0, 0xD5]
    )


def test_full_program_fits_the_receive_buffer_exactly() -> None:
    program = Program([ProgramCommand(1, 2, 3, 4, 5, 6, 7, 8)] * 100)
    packet = encode_packet(program)
    assert len(packet) == 1 + 1600 + 2
    assert decode_packet(packet) == program


@given(st.lists(program_commands, min_size=101, max_size=110))
def test_encoding_more_than_100_commands_names_the_field(commands: list[ProgramCommand]) -> None:
    with pytest.raises(ValueError, match=r"Program\.commands: INSTR: \d+ commands, at most 100"):
        encode_packet(Program(commands))


@pytest.mark.parametrize("percent", [0, 101, -1, 2**31 - 1])
def test_encoding_a_speed_outside_the_range_names_the_field(percent: int) -> None:
    with pytest.raises(ValueError, match=rf"Speed\.percent: SPEED {percent} outside 1\.\.100"):
        encode_packet(Speed(percent))


def test_encoding_a_program_command_speed_outside_the_range_names_the_command() -> None:
    program = Program(
        [ProgramCommand(0, 0, 0, 0, 0, 22, 30, 0), ProgramCommand(0, 0, 0, 0, 0, 22, 0, 0)]
    )
    with pytest.raises(
        ValueError, match=r"Program\.commands\[1\]\.speed: INSTR command 2: speed 0"
    ):
        frame(program)


def test_encoding_a_packet_larger_than_the_buffer_is_refused() -> None:
    profile = WireProfile(max_packet_length=103)
    program = Program([ProgramCommand(0, 0, 0, 0, 0, 0, 50, 0)] * 7)
    with pytest.raises(
        ValueError, match="INSTR packet of 115 bytes exceeds the receive buffer of 103"
    ):
        encode_packet(program, profile)


def test_encoding_something_else_is_a_type_error() -> None:
    with pytest.raises(TypeError, match="expected a typed message, not bytes"):
        encode_packet(b"\x01\x30\x01")  # type: ignore[arg-type]
