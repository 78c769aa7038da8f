"""A RESET (message ID 45) cuts off the reply being sent: the firmware resets the MCU
(NVIC_SystemReset), the UART's FIFO and shift register are cleared, so the host receives
the reply's first bytes and then the start-up replies. Faithful to the board; documented
in docs/serve.md."""

from __future__ import annotations

import socket
import time

from link_helpers import REPLY_TIMEOUT_S, serving, tcp_options

from al5d_fw.board import Board, ms
from al5d_fw.mcu.uart import ByteSent
from al5d_fw.protocol import Angles, Command, MessageId, PacketReceiver, Pose, Rejection, frame

END = 0xC0


def _wire(board: Board, data: bytes, cycles: int) -> bytes:
    """What ``board`` sends while it runs ``cycles`` after receiving ``data``."""
    sent = bytearray()
    board.subscribe(lambda event: sent.append(event.byte) if isinstance(event, ByteSent) else None)
    board.send(data)
    board.run_for(cycles)
    return bytes(sent)


def test_a_reset_cuts_off_the_reply_in_flight_on_the_wire() -> None:
    start_up = _wire(Board(), b"", ms(200))  # XYZABG and ANGLES, after any start
    assert len(start_up) > 20
    with serving(tcp_options()) as served:
        address = served.server.tcp_address
        assert address is not None
        with socket.create_connection(address, timeout=REPLY_TIMEOUT_S) as raw:
            # TASKLIST's reply is long (about 100 bytes, 17 ms on the line): the RESET
            # behind the request is taken while the reply is still being sent
            raw.sendall(frame(Command(MessageId.QTASKLIST)) + frame(Command(MessageId.RESET)))
            received = b""
            deadline = time.monotonic() + REPLY_TIMEOUT_S
            while not received.endswith(start_up) and time.monotonic() < deadline:
                received += raw.recv(4096)
    assert received.endswith(start_up), received.hex(" ")
    cut = received[: -len(start_up)]
    assert cut[:2] == bytes((END, MessageId.TASKLIST)) and len(cut) > 20
    assert cut.count(END) == 1  # the frame was never closed: the rest of the reply is lost
    receiver = PacketReceiver()
    decoded = [d for byte in received if (d := receiver.feed(byte)) is not None]
    assert isinstance(decoded[0], Rejection) and decoded[0].raw_id == MessageId.TASKLIST
    assert [type(d) for d in decoded[1:]] == [Pose, Angles]
    assert served.server.stats().resets == 1
