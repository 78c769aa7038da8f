"""PacketReceiver: the byte stream of a session in, messages and rejections out."""

from __future__ import annotations

from hypothesis import given
from hypothesis import strategies as st
from protocol_strategies import any_message

from al5d_fw.protocol import (
    END,
    Command,
    Coordinate,
    Logger,
    Message,
    MessageId,
    PacketReceiver,
    Program,
    ProgramCommand,
    Rejection,
    RejectReason,
    WireProfile,
    frame,
    slip_encode,
)


@given(st.lists(any_message, max_size=6), st.data())
def test_stream_of_frames_in_random_chunks(messages: list[Message], data: st.DataObject) -> None:
    wire = b"".join(frame(m) for m in messages)
    cuts = sorted(data.draw(st.lists(st.integers(0, len(wire)), max_size=8)))
    receiver, results = PacketReceiver(), []
    for start, stop in zip([0, *cuts], [*cuts, len(wire)], strict=True):
        results.extend(receiver.feed_bytes(wire[start:stop]))
    assert results == messages


def test_garbage_between_frames_is_rejected_and_the_frames_survive() -> None:
    x = Coordinate(MessageId.X, 304)
    pause = Command(MessageId.PAUSE)
    results = list(PacketReceiver().feed_bytes(frame(x) + b"\x0e\x99\x01\x02" + frame(pause)))
    assert results[0] == x and results[2] == pause
    garbage = results[1]
    assert isinstance(garbage, Rejection) and garbage.reason is RejectReason.CRC_MISMATCH


def test_overlong_packet_reported_once_then_recovery() -> None:
    receiver = PacketReceiver()
    step = ProgramCommand(304, 0, 215, 0, 0, 22, 30, 0)
    too_long = slip_encode(bytes([MessageId.INSTR]) + bytes(16 * 101 + 2))
    follow = frame(Program([step]))
    results = []
    for byte in too_long + follow:
        result = receiver.feed(byte)
        assert receiver.buffered <= 1603
        if result is not None:
            results.append(result)
    overlong, program = results
    assert isinstance(overlong, Rejection) and overlong.reason is RejectReason.OVERLONG
    assert overlong.reply() == Logger("packet of 1619 bytes, buffer holds 1603")
    assert program == Program([step])


def test_empty_frames_produce_nothing() -> None:
    assert list(PacketReceiver().feed_bytes(bytes([END] * 10))) == []


def test_receiver_uses_its_profile() -> None:
    small = PacketReceiver(WireProfile(max_packet_length=103))
    (result,) = small.feed_bytes(frame(Coordinate(MessageId.Y, 1)))
    assert result == Coordinate(MessageId.Y, 1)
    (result,) = small.feed_bytes(slip_encode(bytes(104)))
    assert isinstance(result, Rejection) and result.text == "packet of 104 bytes, buffer holds 103"
