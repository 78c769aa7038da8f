"""serve's pseudo-terminal with pyserial as the client (POSIX): a session, 20 close/reopen
cycles, the link, line-setting warnings, bytes nobody reads."""

from __future__ import annotations

import os
import sys
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

import pytest
from link_helpers import (
    SPEED,
    Served,
    move_exchanges,
    open_client,
    power_on,
    quiet,
    read_exact,
    reopen_cycles,
    request,
    serving,
    wait_until,
)

from al5d_fw.link import ServeOptions
from al5d_fw.protocol import Angles, Command, Coordinate, FreeHeap, MessageId, TaskList
from al5d_fw.trace import TraceReader

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="pseudo-terminals are POSIX")


def _pty(**changes: Any) -> ServeOptions:
    return replace(ServeOptions(pty=True, speed=SPEED), **changes)


def test_pty_session_at_57600(tmp_path: Path) -> None:
    link = tmp_path / "ttyAL5D"
    with serving(_pty(link=link)) as served:
        path = served.server.pty_path
        assert path is not None and path.startswith("/dev/")
        assert os.readlink(link) == path
        assert served.server.endpoints() == [f"pty {path} (link {link})"]
        with open_client(str(link)) as port:
            power_on(port)
            reply = request(port, Coordinate(MessageId.Z, 150), MessageId.ANGLES)
            assert isinstance(reply, Angles) and reply.q1 != -90
            assert request(port, Command(MessageId.QFREEHEAP), MessageId.FREEHEAP) == FreeHeap(3008)
            tasks = request(port, Command(MessageId.QTASKLIST), MessageId.TASKLIST)
            assert isinstance(tasks, TaskList) and tasks.text.startswith("SCOM")
    assert not link.exists() and not link.is_symlink()
    assert served.line_warnings() == []


def test_twenty_close_reopen_cycles(tmp_path: Path) -> None:
    with serving(_pty()) as served:
        path = served.server.pty_path
        assert path is not None
        with open_client(path) as port:
            power_on(port)
        reopen_cycles(path, 25)
        assert served.server.stats().discarded["pty"] == 0


def test_a_stale_link_is_replaced_and_a_file_is_refused(tmp_path: Path) -> None:
    from al5d_fw.link import ServeError, Server

    link = tmp_path / "tty"
    link.symlink_to("/nonexistent/old-pty")
    with serving(_pty(link=link)) as served:
        assert os.readlink(link) == served.server.pty_path
    taken = tmp_path / "file"
    taken.write_text("keep me")
    with pytest.raises(ServeError, match="exists and is a file: serve replaces only an old link"):
        Server(_pty(link=taken)).start()
    assert taken.read_text() == "keep me"


def test_line_settings_other_than_57600_8n1_warn_once_each(tmp_path: Path) -> None:
    """Speed and stop bits show on a pty (Linux ptys force CS8 without parity)."""
    trace = tmp_path / "live.trace"
    with serving(_pty(trace=trace)) as served:
        path = served.server.pty_path
        assert path is not None
        steps: list[tuple[dict[str, Any], int]] = [
            ({"baudrate": 9600}, 1),
            ({"baudrate": 9600}, 1),
            ({"stopbits": 2}, 2),
            ({}, 2),
        ]
        for settings, warnings in steps:
            with open_client(path, **settings) as port:
                assert request(port, Command(MessageId.QFREEHEAP), MessageId.FREEHEAP)
                wait_until(_warned(served, warnings), "the warning")
        wait_until(lambda: "pty: the host set the line back to 57600 8N1" in served.log, "8N1")
        settings_changes = [line for line in served.log if "host set the line to" in line]
    assert len(settings_changes) == 2, served.log
    assert "9600 8N1" in settings_changes[0] and "57600 8N2" in settings_changes[1]
    assert all("57600 8N1" in line and "garbage" in line for line in settings_changes)
    with TraceReader(trace) as reader:
        notes = [event.get("action") for event in reader if event.kind == "host"]
    assert "pty: host line settings 9600 8N1" in notes
    assert "pty: host line settings 57600 8N2" in notes
    assert notes[-1] == "pty: host line settings 57600 8N1"


def _warned(served: Served, count: int) -> Callable[[], bool]:
    return lambda: len(served.line_warnings()) >= count


def test_bytes_nobody_reads_fill_the_pty_then_are_discarded() -> None:
    """The pty has no reader while a TCP client makes the board talk: the kernel buffer
    fills, then bytes are discarded and counted; the emulator never blocks, and a pyserial
    client opening afterwards (it flushes its input) gets exactly its own replies."""
    options = _pty(tcp=("127.0.0.1", 0), speed=20.0)
    with serving(options) as served:
        address = served.server.tcp_address
        assert address is not None
        with open_client(f"socket://{address[0]}:{address[1]}") as tcp:
            power_on(tcp)
            for _ in range(3_000):
                request(tcp, Command(MessageId.QTASKLIST), MessageId.TASKLIST)
                if served.server.stats().discarded["pty"] > 0:
                    break
        assert served.server.stats().discarded["pty"] > 0
        path = served.server.pty_path
        assert path is not None
        exchange = move_exchanges()[0]
        with open_client(path) as port:
            port.write(exchange.request)
            assert read_exact(port, len(exchange.reply)) == exchange.reply
            assert quiet(port) == b""
