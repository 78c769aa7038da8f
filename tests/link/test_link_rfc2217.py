"""serve --rfc2217 with pyserial's rfc2217:// as the client: a session with 0xFF bytes both
ways, reconnects, the client's line settings, a second client, Telnet garbage, requests
pyserial's port manager cannot parse."""

from __future__ import annotations

import random
import re
import socket

import pytest
from link_helpers import (
    SPEED,
    move_exchanges,
    open_client,
    power_on,
    read_exact,
    reopen_cycles,
    request,
    serving,
    settle,
    wait_until,
)

from al5d_fw.host.client import Client, ClientPortError
from al5d_fw.link import ServeOptions
from al5d_fw.link.tcp import BUSY_MESSAGE
from al5d_fw.protocol import Angles, Command, Coordinate, FreeHeap, MessageId, frame

pytestmark = [
    pytest.mark.filterwarnings("ignore:set(Daemon|Name)\\(\\) is deprecated"),
    pytest.mark.filterwarnings("error::pytest.PytestUnhandledThreadExceptionWarning"),
]

FREEHEAP_3008 = bytes.fromhex("c0 1e db dc 0b 00 00 4d c2 c0")
"""The board's FREEHEAP reply (3008 bytes free) on the wire (no 0xFF: Telnet leaves it)."""
IAC_SB_COM_PORT = b"\xff\xfa\x2c"
IAC_SE = b"\xff\xf0"


def _options() -> ServeOptions:
    return ServeOptions(pty=False, rfc2217=("127.0.0.1", 0), speed=SPEED)


def _url(address: tuple[str, int] | None) -> str:
    assert address is not None
    return f"rfc2217://{address[0]}:{address[1]}"


def test_session_with_iac_bytes_both_ways() -> None:
    with serving(_options()) as served, open_client(_url(served.server.rfc2217_address)) as port:
        power_on(port)
        # Y = -100 puts 0xFF (Telnet IAC) on the wire to the board; the ANGLES reply
        # carries negative angles (0xFF high bytes) back
        assert 0xFF in frame(Coordinate(MessageId.Y, -100))
        reply = request(port, Coordinate(MessageId.Y, -100), MessageId.ANGLES)
        assert isinstance(reply, Angles) and reply.q0 < 0
        assert 0xFF in frame(reply)
        assert request(port, Command(MessageId.QFREEHEAP), MessageId.FREEHEAP) == FreeHeap(3008)
    assert served.line_warnings() == []
    assert served.server.stats().bytes_in == 3 + len(frame(Coordinate(MessageId.Y, -100))) + 3


def test_twenty_reconnects_lose_and_duplicate_nothing() -> None:
    with serving(_options()) as served:
        url = _url(served.server.rfc2217_address)
        with open_client(url) as port:
            power_on(port)
        reopen_cycles(url, 20)
    assert not any("refused" in line for line in served.log)


def test_client_line_settings_warn_once_each() -> None:
    with serving(_options()) as served:
        url = _url(served.server.rfc2217_address)
        with open_client(url, baudrate=9600) as port:
            assert request(port, Command(MessageId.QFREEHEAP), MessageId.FREEHEAP)
            wait_until(lambda: len(served.line_warnings()) == 1, "the 9600 warning")
            port.baudrate = 57600
            port.bytesize = 7
            port.parity = "O"
            port.stopbits = 2
            wait_until(lambda: len(served.line_warnings()) == 2, "the 7O2 warning")
            port.baudrate = 9600
            port.bytesize = 8
            port.parity = "N"
            port.stopbits = 1
            assert request(port, Command(MessageId.QFREEHEAP), MessageId.FREEHEAP)
        with open_client(url) as port:
            assert request(port, Command(MessageId.QFREEHEAP), MessageId.FREEHEAP)
        warnings = served.line_warnings()
    assert len(warnings) == 2, warnings  # 9600 again from the same client: no new warning
    assert re.fullmatch(
        r"warning: rfc2217: client 127\.0\.0\.1:\d+: the host set the line to 9600 8N1, but "
        r"the board's UART runs 57600 8N1: a real board would receive garbage \(bytes are "
        r"passed on unchanged\)",
        warnings[0],
    )
    assert "57600 7O2" in warnings[1]


def test_every_client_that_sets_a_wrong_baud_rate_is_warned() -> None:
    """Two successive pyserial rfc2217:// clients at 9600: a warning for each, naming it;
    the summary lists the warning once, with its count."""
    with serving(_options()) as served:
        url = _url(served.server.rfc2217_address)
        peers = []
        for count in (1, 2):
            with open_client(url, baudrate=9600) as port:
                assert request(port, Command(MessageId.QFREEHEAP), MessageId.FREEHEAP)
                wait_until(lambda n=count: len(served.line_warnings()) == n, f"warning {count}")
                peers.append(served.line_warnings()[-1].split()[3].rstrip(":"))
        warnings = served.line_warnings()
        summary = served.server.summary().splitlines()
    assert len(warnings) == 2, warnings
    assert len(set(peers)) == 2, peers
    for warning, peer in zip(warnings, peers, strict=True):
        assert warning.startswith(f"warning: rfc2217: client {peer}: the host set the line")
        assert "to 9600 8N1" in warning
    summary_warnings = [line for line in summary if line.startswith("warning: ")]
    assert summary_warnings == [
        "warning: rfc2217: the host set the line to 9600 8N1, but the board's UART runs "
        "57600 8N1: a real board would receive garbage (bytes are passed on unchanged) "
        "(2 times)"
    ]


def test_second_client_refused_and_telnet_garbage_survived() -> None:
    rng = random.Random(2217)
    exchange = move_exchanges()[0]
    with serving(_options()) as served:
        address = served.server.rfc2217_address
        assert address is not None
        with open_client(_url(address)) as port:
            power_on(port)
            with socket.create_connection(address, timeout=10) as second:
                received = b""
                while BUSY_MESSAGE not in received and (chunk := second.recv(1024)):
                    received += chunk
            # the Telnet option requests, then (this client never purges) the busy line
            assert received.startswith(b"\xff") and received.endswith(BUSY_MESSAGE)
        for _ in range(5):  # random bytes, IAC sequences among them, then a hang-up
            with socket.create_connection(address, timeout=10) as raw:
                noise = bytes(rng.randrange(256) for _ in range(500))
                raw.sendall(noise + b"\xff\xf0\xff\xfa\xff\xf0\xff\xfa\x2c\x01\xff\xf0")
        settle(served.server)
        with open_client(_url(address)) as port:
            port.write(b"\xc0")
            settle(served.server)
            port.reset_input_buffer()
            port.write(exchange.request)
            assert read_exact(port, len(exchange.reply)) == exchange.reply
        assert served.server.running


def test_a_second_pyserial_client_opens_and_reads_the_busy_line() -> None:
    with serving(_options()) as served:
        url = _url(served.server.rfc2217_address)
        with open_client(url) as first:
            power_on(first)
            with open_client(url, timeout=5) as second:
                assert second.read_until(b"\n") == BUSY_MESSAGE
            with Client(url, timeout=5) as client, pytest.raises(ClientPortError) as caught:
                client.free_heap()
            assert str(caught.value) == f"{url}: {BUSY_MESSAGE.decode().strip()}"
            assert request(first, Command(MessageId.QFREEHEAP), MessageId.FREEHEAP)
        assert served.server.stats().bytes_in == 3 + 3  # nothing of the refused clients


@pytest.mark.parametrize(
    "request_bytes",
    [b"\x01\x01", b"\x02", b"\x03", b"\x04", b"\x01"],
    ids=["baudrate-truncated", "datasize-empty", "parity-empty", "stopsize-empty", "baudrate"],
)
def test_a_request_the_port_manager_cannot_parse_frees_the_slot(request_bytes: bytes) -> None:
    """SET-BAUDRATE with one byte of its four, SET-DATASIZE/PARITY/STOPSIZE with none, each
    sent on its own then a hang-up: reported, and a proper client is served after it."""
    with serving(_options()) as served:
        address = served.server.rfc2217_address
        assert address is not None
        with socket.create_connection(address, timeout=10) as raw:
            raw.sendall(IAC_SB_COM_PORT + request_bytes + IAC_SE)
            wait_until(
                lambda: _noted(served.log, "malformed Telnet sequence skipped"), "the report"
            )
        wait_until(lambda: _noted(served.log, " disconnected", "connection error"), "the end")
        with open_client(_url(address)) as port:
            assert request(port, Command(MessageId.QFREEHEAP), MessageId.FREEHEAP)
        assert not _noted(served.log, "refused")


def _noted(log: list[str], *texts: str) -> bool:
    """A note about a client with any of ``texts`` in the log."""
    return any(line.startswith("rfc2217: client") and t in line for line in log for t in texts)


def test_the_bytes_after_a_bad_request_reach_the_board() -> None:
    with serving(_options()) as served:
        address = served.server.rfc2217_address
        assert address is not None
        with socket.create_connection(address, timeout=10) as raw:
            bad = IAC_SB_COM_PORT + b"\x01\x01" + IAC_SE
            raw.sendall(bad + frame(Command(MessageId.QFREEHEAP)))
            received = b""
            while FREEHEAP_3008 not in received and (chunk := raw.recv(1024)):
                received += chunk
        assert FREEHEAP_3008 in received
        assert served.server.stats().bytes_in == 3
