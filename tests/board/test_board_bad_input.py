"""Bad input end to end (REFERENCE.md 6): CRC, SENDAGAIN both ways, every discard rule."""

from __future__ import annotations

import re

import pytest
from board_helpers import exchange, powered_board

from al5d_fw.board import Board, ms
from al5d_fw.firmware.common import START_POSE, JointAngles
from al5d_fw.firmware.kinematic import inverse_kinematics
from al5d_fw.protocol import (
    END,
    Angles,
    Command,
    Coordinate,
    FreeHeap,
    Logger,
    MessageId,
    Pose,
    Program,
    ProgramCommand,
    Rejection,
    TaskList,
    WireProfile,
    crc16,
    decode_packet,
    encode_packet,
    frame,
    slip_encode,
)


def _angles(**fields: int) -> Angles:
    q = inverse_kinematics(START_POSE._replace(**fields), 0)
    assert isinstance(q, JointAngles)
    return Angles(*q.to_wire())


def _with_bad_crc(message: Coordinate) -> bytes:
    packet = bytearray(encode_packet(message))
    packet[-1] ^= 0x01
    return slip_encode(bytes(packet))


def test_corrupted_crc_asks_for_a_resend_and_moves_nothing() -> None:
    board = powered_board()
    before, pose = board.match_values(), board.pose()
    assert exchange(board, _with_bad_crc(Coordinate(MessageId.X, 250))) == [
        Command(MessageId.SENDAGAIN)
    ]
    board.run_for(ms(500))
    assert board.match_values() == before and board.pose() == pose
    # The GUI resends: now it moves.
    assert exchange(board, Coordinate(MessageId.X, 250)) == [_angles(x=250)]


def test_sendagain_from_the_pc_repeats_the_last_packet_byte_for_byte() -> None:
    board = powered_board()
    exchange(board, Coordinate(MessageId.Y, 50))
    last = frame(_angles(y=50))
    assert bytes(board.tx_bytes[-len(last) :]) == last
    # A firmware SENDAGAIN in between is not "the last packet": the ANGLES reply is.
    exchange(board, _with_bad_crc(Coordinate(MessageId.X, 1)))
    sent = len(board.tx_bytes)
    assert exchange(board, Command(MessageId.SENDAGAIN)) == [_angles(y=50)]
    assert bytes(board.tx_bytes[sent:]) == last
    assert exchange(board, Command(MessageId.SENDAGAIN)) == [_angles(y=50)]


@pytest.mark.parametrize(
    ("data", "text"),
    [
        (slip_encode(bytes((99,))), "unknown message ID 99"),
        (slip_encode(bytes((MessageId.X, 1, 2))), "X: 2 bytes after ID, too short for data + CRC"),
        (
            slip_encode(bytes((MessageId.PAUSE, 7))),
            "PAUSE: 1 bytes after ID, too short for data + CRC",
        ),
        (frame(Pose(1, 2, 3, 4, 5, 6)), "XYZABG: not a PC->MCU message"),
        (frame(Angles(1, 2, 3, 4, 5, 6)), "ANGLES: not a PC->MCU message"),
        (frame(FreeHeap(3008)), "FREEHEAP: not a PC->MCU message"),
        (frame(TaskList("x")), "TASKLIST: not a PC->MCU message"),
        (frame(Logger("hello")), "LOGGER: not a PC->MCU message"),
    ],
)
def test_bad_packets_are_discarded_with_a_logger_message(data: bytes, text: str) -> None:
    board = powered_board()
    state = board.state()
    before = (board.match_values(), state.pose, state.mode, state.speed)
    assert exchange(board, data) == [Logger(text)]
    assert (board.match_values(), state.pose, state.mode, state.speed) == before


def test_wrong_data_length_and_speed_out_of_range() -> None:
    board = powered_board()
    x_with_three = bytes((MessageId.X, 1, 2, 3))
    packet = x_with_three + encode_packet(Coordinate(MessageId.X, 0))[-2:]
    expected = decode_packet(packet)
    assert isinstance(expected, Rejection)
    assert exchange(board, slip_encode(packet)) == [expected.reply()]
    speed_zero = bytes((MessageId.SPEED,)) + (0).to_bytes(4, "little")
    speed_packet = speed_zero + crc16(speed_zero[1:]).to_bytes(2, "little")
    assert exchange(board, slip_encode(speed_packet)) == [Logger("SPEED 0 outside 1..100")]
    assert board.state().speed == 30


def _program_packet(commands: int) -> bytes:
    command = ProgramCommand(250, 0, 215, 0, 0, 22, 50, 0)
    data = b"".join(encode_packet(Program([command]))[1:-2] for _ in range(commands))
    return slip_encode(bytes((MessageId.INSTR,)) + data + crc16(data).to_bytes(2, "little"))


def test_a_101_command_program_is_refused_and_nothing_runs() -> None:
    # With the default 1603-byte receive buffer a 101-command program (1619 bytes) is
    # overlong before its command count can be looked at.
    board = powered_board()
    assert exchange(board, _program_packet(101), timeout=ms(10_000)) == [
        Logger("packet of 1619 bytes, buffer holds 1603")
    ]
    big_buffer = WireProfile(max_packet_length=1 + 101 * 16 + 2)
    board = Board(profile=big_buffer)
    board.run_for(ms(100))
    assert exchange(board, _program_packet(101), timeout=ms(10_000)) == [
        Logger("INSTR: 101 commands, at most 100")
    ]
    assert board.state().program == ()
    board.run_for(ms(500))
    assert board.idle()


def test_an_overlong_packet_is_discarded_with_its_length() -> None:
    board = powered_board()
    data = slip_encode(bytes((MessageId.INSTR,)) + bytes(1_700))
    assert exchange(board, data, timeout=ms(10_000)) == [
        Logger("packet of 1701 bytes, buffer holds 1603")
    ]
    assert exchange(board, Coordinate(MessageId.Z, 180)) == [_angles(z=180)]


def test_garbage_between_packets_costs_one_answer_and_empty_packets_none() -> None:
    board = powered_board()
    garbage = b"\x07\x08\x09\x0a\x0b"
    rejection = decode_packet(garbage)
    assert isinstance(rejection, Rejection)
    expected = rejection.reply()
    stream = (
        frame(Coordinate(MessageId.X, 260))
        + garbage
        + bytes((END, END, END))
        + frame(Coordinate(MessageId.Y, 30))
    )
    assert exchange(board, stream) == [_angles(x=260), expected, _angles(x=260, y=30)]


def test_bytes_beyond_a_full_serial_queue_are_dropped_by_the_isr() -> None:
    board = powered_board()
    # SCOM busy-waits ~18 ms writing the task list; 8 packets of 7 bytes arrive meanwhile,
    # the queue holds 32: X 250..253 get through (MAIN acts on the latest) and the first
    # four bytes of the fifth packet (END, ID, data); the rest is lost.
    board.send_message(Command(MessageId.QTASKLIST))
    board.send(b"".join(frame(Coordinate(MessageId.X, 250 + i)) for i in range(8)))
    assert board.run_until_idle(ms(3_000))
    assert board.messages()[-1] == _angles(x=253)
    assert exchange(board, Coordinate(MessageId.X, 270)) == [
        Logger("X: 2 bytes after ID, too short for data + CRC"),
        _angles(x=270),
    ]


@pytest.mark.parametrize(
    ("data", "error", "text"),
    [
        ("abc", TypeError, "Board.send: data must be bytes or ints 0..255, not str"),
        (5, TypeError, "Board.send: data must be bytes or ints 0..255, not int"),
        ([1, 2, 300], ValueError, "Board.send: data[2] = 300 is not a byte (0..255)"),
        ([0xC0, -1], ValueError, "Board.send: data[1] = -1 is not a byte (0..255)"),
        ([0xC0, "x"], TypeError, "Board.send: data[1] must be an int 0..255, not str"),
    ],
)
def test_send_refuses_what_is_not_bytes_at_once(
    data: object, error: type[Exception], text: str
) -> None:
    board = powered_board()
    with pytest.raises(error, match=re.escape(text)):
        board.send(data)  # type: ignore[arg-type]
    assert board.uart.host_pending() == 0
    assert exchange(board, Command(MessageId.QFREEHEAP)) == [FreeHeap(3008)]


@pytest.mark.parametrize(
    ("at", "error", "text"),
    [
        (1.5e8, TypeError, "Board.send: the cycle must be an int, not float"),
        (True, TypeError, "Board.send: the cycle must be an int, not bool"),
        (0, ValueError, "Board.send: cycle 0 is in the past"),
    ],
)
def test_send_refuses_a_bad_cycle(at: object, error: type[Exception], text: str) -> None:
    board = powered_board()
    with pytest.raises(error, match=re.escape(text)):
        board.send(b"\xc0", at=at)  # type: ignore[arg-type]
    assert board.uart.host_pending() == 0


def test_uart_host_send_names_itself() -> None:
    board = powered_board()
    with pytest.raises(ValueError, match=re.escape("Uart3.host_send: data[0] = 256")):
        board.uart.host_send([256], board.now)
    with pytest.raises(TypeError, match=re.escape("Uart3.host_send: the cycle must be an int")):
        board.uart.host_send(b"\xc0", 1.0)  # type: ignore[arg-type]


def test_send_takes_any_bytes_like_or_ints() -> None:
    board = powered_board()
    packet = frame(Command(MessageId.QFREEHEAP))
    for data in (bytearray(packet), memoryview(packet), list(packet)):
        before = len(board.replies)
        board.send(data)
        assert board.run_until_idle(ms(1_000))
        assert board.messages(before) == [FreeHeap(3008)]


def test_run_until_refuses_a_float_cycle() -> None:
    board = powered_board()
    with pytest.raises(TypeError, match=re.escape("Board.run_until: the cycle must be an int")):
        board.run_until(1.5e9)  # type: ignore[arg-type]
    assert isinstance(board.now, int)
