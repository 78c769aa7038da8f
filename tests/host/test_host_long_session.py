"""Issue 19 F1 through serve: a host polling the live board for long holds constant memory
(the board's histories are bounded; serve keeps nothing per reply)."""

from __future__ import annotations

import gc
import socket
import tracemalloc

from host_live import quiet, started

from al5d_fw.link.server import ServeOptions
from al5d_fw.protocol import DEFAULT_PROFILE, Command, MessageId, PacketReceiver, TaskList, frame

SPEED = 20.0
"""Virtual seconds per wall second: a task list takes ~19 ms on the line."""
ROUND = 1_300
"""Task lists per round: more than the board keeps (1 000 and an eighth), so after the first
round every reply it keeps was made while tracing."""
BATCH = 1
"""Requests written at once."""


def _traced_after_gc() -> int:
    gc.collect()
    return tracemalloc.get_traced_memory()[0]


def _task_lists(conn: socket.socket, receiver: PacketReceiver) -> None:
    """ROUND task lists, BATCH requests at a time, each batch's replies awaited."""
    request = frame(Command(MessageId.QTASKLIST)) * BATCH
    for _ in range(ROUND // BATCH):
        conn.sendall(request)
        lists = 0
        while lists < BATCH:
            data = conn.recv(65_536)
            assert data, "serve closed the connection"
            lists += sum(isinstance(m, TaskList) for m in receiver.feed_bytes(data))


def test_polling_task_lists_through_serve_holds_flat_memory() -> None:
    options = ServeOptions(pty=False, tcp=("127.0.0.1", 0), speed=SPEED)
    receiver = PacketReceiver(DEFAULT_PROFILE)
    tracemalloc.start()
    try:
        with quiet(options) as server:
            address = started(server).tcp_address
            assert address is not None
            with socket.create_connection(("127.0.0.1", address[1]), timeout=10) as conn:
                _task_lists(conn, receiver)
                first = _traced_after_gc()
                _task_lists(conn, receiver)
                second = _traced_after_gc()
    finally:
        tracemalloc.stop()
    growth = second - first
    assert growth < 96 * 1024, f"{growth} bytes more held after {ROUND} more task lists"
