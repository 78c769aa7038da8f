"""Every rejection reason of decode_packet, the check order, and the reply the firmware sends."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st
from protocol_strategies import any_message, crc_bitwise

from al5d_fw.protocol import (
    MESSAGE_SPECS,
    Command,
    Logger,
    Message,
    MessageId,
    Program,
    ProgramCommand,
    Rejection,
    RejectReason,
    TaskList,
    WireProfile,
    decode_packet,
    encode_packet,
)


def with_crc(message_id: int, data: bytes) -> bytes:
    """A packet with a correct CRC-16/ARC (low byte first), built without the package."""
    crc = crc_bitwise(data)
    return bytes([message_id]) + data + bytes([crc & 0xFF, crc >> 8])


def rejected(packet: bytes, profile: WireProfile | None = None) -> Rejection:
    result = decode_packet(packet) if profile is None else decode_packet(packet, profile)
    assert isinstance(result, Rejection), result
    return result


def command(speed: int = 30) -> bytes:
    values = [304, 0, 215, 0, 0, 22, speed, 0]
    return b"".join(v.to_bytes(2, "little", signed=True) for v in values)


@pytest.mark.parametrize("raw_id", [0, 14, 20, 99, 255])
def test_unknown_ids(raw_id: int) -> None:
    for packet in (bytes([raw_id]), with_crc(raw_id, b"\x01\x02")):
        rejection = rejected(packet)
        assert rejection.reason is RejectReason.UNKNOWN_ID
        assert rejection.text == f"unknown message ID {raw_id}"
        assert rejection.raw_id == raw_id


FIXED = [
    (spec.id, spec.length.minimum)
    for spec in MESSAGE_SPECS.values()
    if spec.length.minimum == spec.length.maximum
]


@pytest.mark.parametrize(("message_id", "size"), FIXED, ids=lambda v: getattr(v, "name", str(v)))
def test_wrong_length_for_each_fixed_length_id(message_id: MessageId, size: int) -> None:
    for length in sorted({0, 1, size - 1, size + 1, size + 2, 16} - {size, -1}):
        packet = bytes([message_id]) if length == 0 else with_crc(message_id, bytes(length))
        rejection = rejected(packet)
        assert rejection.reason is RejectReason.WRONG_LENGTH
        assert rejection.text == f"{message_id.name}: {length} data bytes, expects {size}"


@pytest.mark.parametrize("message_id", list(MessageId), ids=lambda m: m.name)
def test_two_or_three_byte_packets_have_no_room_for_a_crc(message_id: MessageId) -> None:
    for extra in (1, 2):
        rejection = rejected(bytes([message_id]) + bytes(extra))
        assert rejection.reason is RejectReason.WRONG_LENGTH
        assert f"{extra} bytes after ID" in rejection.text


@pytest.mark.parametrize(
    ("message_id", "length", "rule"),
    [
        (MessageId.INSTR, 15, "16 x n"),
        (MessageId.INSTR, 17, "16 x n"),
        (MessageId.LOGGER, 0, "1..50"),
        (MessageId.LOGGER, 51, "1..50"),
        (MessageId.TASKLIST, 101, "0..100"),
    ],
)
def test_wrong_length_for_variable_length_ids(
    message_id: MessageId, length: int, rule: str
) -> None:
    packet = bytes([message_id]) if length == 0 else with_crc(message_id, b"a" * length)
    rejection = rejected(packet)
    assert rejection.reason is RejectReason.WRONG_LENGTH
    assert rejection.text == f"{message_id.name}: {length} data bytes, expects {rule}"


def test_text_length_limits_are_inclusive() -> None:
    assert decode_packet(with_crc(MessageId.LOGGER, b"a" * 50)) == Logger("a" * 50)
    assert decode_packet(with_crc(MessageId.TASKLIST, b"a" * 100)) == TaskList("a" * 100)
    assert decode_packet(bytes([MessageId.TASKLIST])) == TaskList("")


def test_a_101_command_program_overflows_the_default_buffer() -> None:
    packet = with_crc(MessageId.INSTR, command() * 101)
    assert len(packet) == 1619
    rejection = rejected(packet)
    assert rejection.reason is RejectReason.OVERLONG
    assert rejection.text == "packet of 1619 bytes, buffer holds 1603"


def test_a_101_command_program_with_a_larger_buffer_is_too_many_commands() -> None:
    profile = WireProfile(max_packet_length=4000)
    rejection = rejected(with_crc(MessageId.INSTR, command() * 101), profile)
    assert rejection.reason is RejectReason.TOO_MANY_COMMANDS
    assert rejection.text == "INSTR: 101 commands, at most 100"
    assert decode_packet(with_crc(MessageId.INSTR, command() * 100), profile) == Program(
        [ProgramCommand(304, 0, 215, 0, 0, 22, 30, 0)] * 100
    )


@pytest.mark.parametrize("percent", [0, 101, -1, 2**31 - 1, -(2**31)])
def test_speed_outside_1_to_100(percent: int) -> None:
    rejection = rejected(with_crc(MessageId.SPEED, percent.to_bytes(4, "little", signed=True)))
    assert rejection.reason is RejectReason.SPEED_OUT_OF_RANGE
    assert rejection.text == f"SPEED {percent} outside 1..100"


@pytest.mark.parametrize("percent", [1, 100])
def test_speed_limits_are_inclusive(percent: int) -> None:
    result = decode_packet(with_crc(MessageId.SPEED, percent.to_bytes(4, "little")))
    assert not isinstance(result, Rejection) and result.id is MessageId.SPEED


@pytest.mark.parametrize("speed", [0, 101])
def test_program_command_speed_outside_1_to_100(speed: int) -> None:
    rejection = rejected(with_crc(MessageId.INSTR, command() * 2 + command(speed)))
    assert rejection.reason is RejectReason.SPEED_OUT_OF_RANGE
    assert rejection.text == f"INSTR command 3: speed {speed} outside 1..100"


def test_profile_speed_range_is_used() -> None:
    profile = WireProfile(speed_min=1, speed_max=255)
    one = with_crc(MessageId.SPEED, (1).to_bytes(4, "little"))
    assert not isinstance(decode_packet(one, profile), Rejection)
    assert rejected(with_crc(MessageId.SPEED, (256).to_bytes(4, "little")), profile).text == (
        "SPEED 256 outside 1..255"
    )
    assert rejected(with_crc(MessageId.SPEED, bytes(4)), profile).text == "SPEED 0 outside 1..255"


def test_crc_mismatch_asks_for_a_resend() -> None:
    good = with_crc(MessageId.X, bytes([0x30, 0x01]))
    rejection = rejected(good[:-1] + bytes([good[-1] ^ 0x01]))
    assert rejection.reason is RejectReason.CRC_MISMATCH
    assert rejection.text == "X: CRC 0xc1d5, computed 0xc0d5"
    assert rejection.reply() == Command(MessageId.SENDAGAIN)


@given(any_message, st.data())
def test_any_single_bit_error_in_data_or_crc_is_a_crc_mismatch(
    message: Message, data: st.DataObject
) -> None:
    packet = encode_packet(message)
    if len(packet) == 1:
        return
    bit = data.draw(st.integers(8, 8 * len(packet) - 1))
    corrupted = bytearray(packet)
    corrupted[bit // 8] ^= 1 << (bit % 8)
    assert rejected(bytes(corrupted)).reason is RejectReason.CRC_MISMATCH


def test_crc_is_checked_before_the_id_as_in_fig_24() -> None:
    bad_crc = with_crc(14, b"\x01\x02")[:-1] + b"\x00"
    assert rejected(bad_crc).reason is RejectReason.CRC_MISMATCH
    assert rejected(bad_crc).text.startswith("ID 14: CRC")
    bad_length = with_crc(MessageId.X, b"\x01\x02\x03")[:-1] + b"\x00"
    assert rejected(bad_length).reason is RejectReason.CRC_MISMATCH


def test_crc_covers_the_data_only() -> None:
    """The same data under two IDs carries the same CRC bytes."""
    assert encode_packet(TaskList("ab"))[1:] == encode_packet(Logger("ab"))[1:]


@pytest.mark.parametrize(
    ("message_id", "byte"), [(MessageId.LOGGER, 0xE9), (MessageId.TASKLIST, 0x80)]
)
def test_text_not_ascii(message_id: MessageId, byte: int) -> None:
    rejection = rejected(with_crc(message_id, b"ok" + bytes([byte])))
    assert rejection.reason is RejectReason.NOT_ASCII
    assert rejection.text == f"{message_id.name}: byte {byte:#04x} at 2 is not ASCII"


def test_overlong_packet() -> None:
    rejection = rejected(bytes([MessageId.TASKLIST]) + bytes(1603))
    assert rejection.reason is RejectReason.OVERLONG and rejection.raw_id is None
    assert rejected(bytes(104), WireProfile(max_packet_length=103)).text == (
        "packet of 104 bytes, buffer holds 103"
    )


def test_other_rejections_reply_with_their_text_as_logger() -> None:
    rejection = rejected(bytes([14]))
    assert rejection.reply() == Logger("unknown message ID 14")


def test_empty_packet_is_a_clear_error() -> None:
    with pytest.raises(ValueError, match="empty packet"):
        decode_packet(b"")


@given(st.binary(min_size=1, max_size=1700), st.sampled_from([None, 103, 200]))
def test_any_bytes_decode_to_a_value_with_a_valid_logger_reply(
    packet: bytes, limit: int | None
) -> None:
    profile = WireProfile() if limit is None else WireProfile(max_packet_length=limit)
    result = decode_packet(packet, profile)
    if isinstance(result, Rejection):
        assert 1 <= len(result.text) <= 50 and result.text.isascii()
        assert isinstance(result.reply(), Command | Logger)
    else:
        assert encode_packet(result, profile) == packet


@given(st.integers(0, 255).flatmap(lambda i: st.tuples(st.just(i), st.binary(max_size=120))))
def test_packets_with_good_crc_never_raise(case: tuple[int, bytes]) -> None:
    raw_id, data = case
    packet = with_crc(raw_id, data) if data else bytes([raw_id])
    result = decode_packet(packet)
    if not isinstance(result, Rejection):
        assert encode_packet(result) == packet
