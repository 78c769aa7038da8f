"""Fuzzing the Telnet/RFC 2217 handling and serve's socket endpoints (issue 19, item 6).

In process: any byte stream, in any chunks, through :class:`~al5d_fw.link.rfc2217.Telnet`
raises nothing, gives the same result however it is split, never leaves the parser out of
step (after any garbage and a resynchronising tail, a well-formed stream's data come out
exactly), and a well-formed stream's data bytes are what an independent reference filter
written here finds. Through real sockets: fuzzed clients of the RFC 2217 and raw TCP
endpoints, then a proper pyserial client is served, every data byte reached the board, and no
note or summary line holds exception text.
"""

from __future__ import annotations

import itertools
import socket
from collections.abc import Iterable
from dataclasses import dataclass

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from link_helpers import (
    SPEED,
    TIMEOUT_S,
    Served,
    open_client,
    request,
    serving,
    settle,
    tcp_options,
    wait_until,
)

from al5d_fw.link import ServeOptions
from al5d_fw.link.rfc2217 import MAX_SUBNEGOTIATION, PortSettings, Telnet
from al5d_fw.protocol import Command, FreeHeap, MessageId

pytestmark = [
    pytest.mark.filterwarnings("ignore:set(Daemon|Name)\\(\\) is deprecated"),
    pytest.mark.filterwarnings("error::pytest.PytestUnhandledThreadExceptionWarning"),
]

IAC, SB, SE, WILL, WONT, DO, DONT, NOP = 255, 250, 240, 251, 252, 253, 254, 241
COM_PORT = 44
EXCEPTION_TEXTS = ("Error(", "Error:", "Exception", "Traceback", "NoneType")

# ------------------------------------------------------------ the streams


def _escape(value: bytes) -> bytes:
    return value.replace(b"\xff", b"\xff\xff")


def _sub(payload: bytes) -> bytes:
    return bytes((IAC, SB)) + _escape(payload) + bytes((IAC, SE))


def _com_port(command: int, value: bytes) -> bytes:
    return _sub(bytes((COM_PORT, command)) + value)


_byte_values = st.integers(0, 255)
_request_values: dict[int, st.SearchStrategy[bytes]] = {
    0: st.binary(max_size=20),  # SIGNATURE
    1: st.binary(min_size=4, max_size=4),  # SET-BAUDRATE
    2: st.sampled_from([0, 5, 6, 7, 8]).map(lambda v: bytes([v])),
    3: st.integers(0, 5).map(lambda v: bytes([v])),
    4: st.integers(0, 3).map(lambda v: bytes([v])),
    5: st.integers(0, 19).map(lambda v: bytes([v])),
    6: st.binary(max_size=2),
    7: st.binary(max_size=2),
    8: st.just(b""),
    9: st.just(b""),
    10: st.binary(min_size=1, max_size=1),
    11: st.binary(min_size=1, max_size=1),
    12: st.integers(1, 3).map(lambda v: bytes([v])),
}


@dataclass(frozen=True)
class Piece:
    """Bytes of a well-formed stream and the data bytes they carry."""

    wire: bytes
    data: bytes


_data_piece = st.binary(min_size=1, max_size=30).map(
    lambda data: Piece(_escape(data), data)  # data with 0xFF doubled
)
_negotiation = st.tuples(st.integers(WILL, DONT), _byte_values).map(
    lambda pair: Piece(bytes((IAC, *pair)), b"")
)
_plain_command = st.sampled_from([c for c in range(236, 250) if c != SE]).map(
    lambda command: Piece(bytes((IAC, command)), b"")
)
_com_port_request = st.sampled_from(sorted(_request_values)).flatmap(
    lambda command: _request_values[command].map(
        lambda value: Piece(_com_port(command, value), b"")
    )
)
_other_subnegotiation = st.tuples(
    _byte_values.filter(lambda option: option != COM_PORT), st.binary(max_size=40)
).map(lambda pair: Piece(_sub(bytes([pair[0]]) + pair[1]), b""))
_pieces = st.lists(
    st.one_of(_data_piece, _negotiation, _plain_command, _com_port_request, _other_subnegotiation),
    max_size=25,
)
well_formed = _pieces.map(
    lambda pieces: Piece(b"".join(p.wire for p in pieces), b"".join(p.data for p in pieces))
)
"""Well-formed Telnet streams with their data bytes."""

_special = st.sampled_from(
    [IAC, SB, SE, WILL, WONT, DO, DONT, NOP, COM_PORT, *range(13), 0x41, 0xC0, 0xDB]
)
_fragments = st.one_of(
    st.one_of(_special, _byte_values).map(lambda value: bytes([value])),
    st.sampled_from(
        [
            bytes((IAC, SB, COM_PORT)),
            bytes((IAC, SB)),
            bytes((IAC, SE)),
            bytes((IAC, IAC)),
            bytes((IAC, WILL, COM_PORT)),
            bytes((IAC, DO)),
            bytes((IAC, SB, COM_PORT, 1, 1, IAC, SE)),  # SET-BAUDRATE with one byte of four
            bytes((IAC, SB, COM_PORT, 3, 9, IAC, SE)),  # an unknown parity
            bytes((IAC, SB, COM_PORT, 10, IAC, SE)),  # SET-LINESTATE-MASK without its value
            bytes((IAC, SB, COM_PORT)) + bytes(MAX_SUBNEGOTIATION + 10),  # never ended
        ]
    ),
    well_formed.map(lambda piece: piece.wire),
)
arbitrary = st.lists(_fragments, max_size=40).map(b"".join)
"""Any byte stream, biased towards Telnet commands and RFC 2217 requests."""

RESYNC = bytes((0x00, IAC, SE))
"""After any bytes, the parser is back in data mode once these followed."""


# ------------------------------------------------------------ the reference filter


def reference_data(stream: bytes) -> bytes:
    """The data bytes of a well-formed Telnet stream (RFC 854/855), written independently
    of the code under test: IAC IAC is 0xFF; IAC DO/DONT/WILL/WONT takes one option byte;
    IAC SB runs to IAC SE (IAC IAC inside); IAC and any other command byte is a command."""
    out = bytearray()
    index = 0
    while index < len(stream):
        byte = stream[index]
        if byte != IAC:
            out.append(byte)
            index += 1
            continue
        command = stream[index + 1]
        if command == IAC:
            out.append(IAC)
            index += 2
        elif WILL <= command <= DONT:
            index += 3
        elif command == SB:
            index += 2
            while not (stream[index] == IAC and stream[index + 1] == SE):
                index += 2 if stream[index] == IAC else 1
            index += 2
        else:
            index += 2
    return bytes(out)


# ------------------------------------------------------------ running the filter


@dataclass(frozen=True)
class Outcome:
    """Everything a stream did to a fresh Telnet."""

    data: bytes
    replies: bytes
    skipped: tuple[str, ...]
    settings: tuple[object, ...]


def run_telnet(chunks: Iterable[bytes]) -> Outcome:
    """Feed ``chunks`` to a fresh Telnet; no failure of the port manager is allowed."""
    replies = bytearray()
    skipped: list[str] = []
    purged: list[int] = []
    port = PortSettings(lambda: purged.append(1))
    telnet = Telnet(port, replies.extend, skipped.append)
    data = b"".join(telnet.filter(chunk) for chunk in chunks)
    assert telnet.failures == 0, skipped
    assert telnet.skipped == len(skipped)
    for text in skipped:
        assert not any(word in text for word in EXCEPTION_TEXTS), text
    state = (
        port.line(),
        port.xonxoff,
        port.rtscts,
        port.dtr,
        port.rts,
        port.break_condition,
        port.output_purged,
        len(purged),
    )
    return Outcome(data, bytes(replies), tuple(skipped), state)


def split(stream: bytes, cuts: list[int]) -> list[bytes]:
    """``stream`` cut at the positions ``cuts``."""
    points = [0, *sorted(min(cut, len(stream)) for cut in cuts), len(stream)]
    return [stream[a:b] for a, b in itertools.pairwise(points)]


@settings(max_examples=400, deadline=None)
@given(arbitrary, st.lists(st.integers(0, 400), max_size=12))
def test_any_stream_any_chunks_same_outcome(stream: bytes, cuts: list[int]) -> None:
    whole = run_telnet([stream])
    assert run_telnet(split(stream, cuts)) == whole
    assert run_telnet(stream[i : i + 1] for i in range(len(stream))) == whole
    if IAC not in stream:
        assert whole.data == stream and whole.skipped == ()


@settings(max_examples=300, deadline=None)
@given(arbitrary, well_formed, st.lists(st.integers(0, 600), max_size=8))
def test_garbage_never_desynchronises_the_stream_after_it(
    garbage: bytes, after: Piece, cuts: list[int]
) -> None:
    before = run_telnet([garbage + RESYNC])
    stream = garbage + RESYNC + after.wire
    outcome = run_telnet(split(stream, cuts))
    assert outcome.data == before.data + after.data
    assert outcome.skipped == before.skipped  # the well-formed part skips nothing


@settings(max_examples=300, deadline=None)
@given(well_formed, st.lists(st.integers(0, 600), max_size=8))
def test_well_formed_streams_pass_their_data_exactly(piece: Piece, cuts: list[int]) -> None:
    assert reference_data(piece.wire) == piece.data
    outcome = run_telnet(split(piece.wire, cuts))
    assert outcome.data == piece.data
    assert outcome.skipped == ()


@pytest.mark.parametrize(
    ("stream", "data", "what"),
    [
        (b"\xff\xf0ab", b"ab", "IAC SE outside a subnegotiation"),
        (b"\xff\xfa\xff\xf0ab", b"ab", "empty subnegotiation"),
        (b"\xff\xfa\x2c\xff\xf0ab", b"ab", "truncated COM-PORT-OPTION subnegotiation"),
        (b"\xff\xfa\x2c\x01\x01\xff\xf0ab", b"ab", "truncated COM-PORT-OPTION SET-BAUDRATE"),
        (b"\xff\xfa\x2c\x03\x09\xff\xf0ab", b"ab", "SET-PARITY with the invalid value 9"),
        (b"\xff\xfa\x2c\x0b\xff\xf0ab", b"ab", "truncated COM-PORT-OPTION SET-MODEMSTATE-MASK"),
        (b"\xff\x41b", b"Ab", "IAC followed by 0x41"),
        (b"\xff\xfa\x2c\x01\xff\xfb\x01ab", b"ab", "not ended by IAC SE before a Telnet command"),
    ],
)
def test_a_malformed_sequence_is_skipped_in_words(stream: bytes, data: bytes, what: str) -> None:
    outcome = run_telnet([stream])
    assert outcome.data == data
    assert len(outcome.skipped) == 1 and what in outcome.skipped[0], outcome.skipped


def test_an_unended_subnegotiation_gives_its_bytes_back_past_the_limit() -> None:
    stream = b"\xff\xfa\x2c" + bytes(MAX_SUBNEGOTIATION) + b"tail"
    outcome = run_telnet([stream])
    # option 44 and 255 zeros fill the subnegotiation: the last zero and the tail are data
    assert outcome.data == bytes(1) + b"tail"
    assert outcome.skipped == (f"a subnegotiation longer than {MAX_SUBNEGOTIATION} bytes",)


def test_what_pyserial_s_manager_raised_on_is_now_skipped_cleanly() -> None:
    """IAC SE with no subnegotiation made PortManager.filter raise TypeError; the short
    requests raised struct.error, TypeError or KeyError."""
    for stream in (b"\xff\xf0", b"\xff\xfa\x2c\x01\x01\xff\xf0", b"\xff\xfa\x2c\x0a\xff\xf0"):
        outcome = run_telnet([stream + b"x"])
        assert outcome.data == b"x" and len(outcome.skipped) == 1


# ------------------------------------------------------------ through real sockets


def _send_and_hang_up(address: tuple[str, int], stream: bytes) -> None:
    """Connect, send ``stream``, close our side, read until the server closes (so that all
    of it has been handled)."""
    with socket.create_connection(address, timeout=TIMEOUT_S) as raw:
        raw.sendall(stream)
        raw.shutdown(socket.SHUT_WR)
        while raw.recv(4096):
            pass


def _no_exception_text(served: Served) -> None:
    text = "\n".join([*served.log, served.server.summary()])
    for word in EXCEPTION_TEXTS:
        assert word not in text, text


def _proper_exchange(served: Served, url: str) -> None:
    """A pyserial client after the fuzzing: an END closes any partial packet left on the
    line, then a real request and its reply."""
    with open_client(url) as port:
        port.write(b"\xc0")
        settle(served.server)
        port.reset_input_buffer()
        assert isinstance(request(port, Command(MessageId.QFREEHEAP), MessageId.FREEHEAP), FreeHeap)


def _client_notes(served: Served, kind: str) -> list[str]:
    return [line for line in served.log if line.startswith(f"{kind}: client")]


def test_fuzzed_rfc2217_clients_then_a_proper_one() -> None:
    options = ServeOptions(pty=False, rfc2217=("127.0.0.1", 0), speed=SPEED)
    with serving(options) as served:
        address = served.server.rfc2217_address
        assert address is not None
        expected = {"data": 0, "skipped": 0, "clients": 0}

        @settings(
            max_examples=12,
            deadline=None,
            database=None,
            suppress_health_check=[HealthCheck.too_slow],
        )
        @given(arbitrary)
        def one_client(stream: bytes) -> None:
            outcome = run_telnet([stream])
            expected["data"] += len(outcome.data)
            expected["skipped"] += len(outcome.skipped)
            expected["clients"] += 1
            _send_and_hang_up(address, stream)

        one_client()
        flood = b"\xff\xf0" * 500  # a flood of one malformed sequence: two notes, not 500
        _send_and_hang_up(address, flood)
        expected["skipped"] += 500
        expected["clients"] += 1
        wait_until(lambda: served.server.stats().bytes_in == expected["data"], "every data byte")
        _proper_exchange(served, f"rfc2217://{address[0]}:{address[1]}")
    notes = _client_notes(served, "rfc2217")
    skipped_notes = [line for line in notes if "malformed Telnet sequence" in line]
    assert len(skipped_notes) <= 2 * expected["clients"]  # at most first + rest per client
    flood_client = next(line for line in skipped_notes if " 499 more " in line).split(": ")[1]
    assert [line for line in skipped_notes if f": {flood_client}: " in line] == [
        f"rfc2217: {flood_client}: 1 malformed Telnet sequence skipped "
        "(IAC SE outside a subnegotiation)",
        f"rfc2217: {flood_client}: 499 more malformed Telnet sequences skipped "
        "(last: IAC SE outside a subnegotiation)",
    ]
    assert not any("refused" in line for line in notes)
    summary = served.server.summary()
    line = next(line for line in summary.splitlines() if line.startswith("rfc2217 "))
    assert f"; {expected['skipped']} malformed Telnet sequences skipped (last: " in line
    _no_exception_text(served)


def test_fuzzed_tcp_clients_then_a_proper_one() -> None:
    with serving(tcp_options()) as served:
        address = served.server.tcp_address
        assert address is not None
        sent = {"bytes": 0}

        @settings(
            max_examples=10,
            deadline=None,
            database=None,
            suppress_health_check=[HealthCheck.too_slow],
        )
        @given(st.one_of(st.binary(max_size=1500), arbitrary))
        def one_client(stream: bytes) -> None:
            sent["bytes"] += len(stream)
            _send_and_hang_up(address, stream)

        one_client()
        wait_until(lambda: served.server.stats().bytes_in == sent["bytes"], "every byte")
        _proper_exchange(served, f"socket://{address[0]}:{address[1]}")
    assert not any("refused" in line for line in _client_notes(served, "tcp"))
    _no_exception_text(served)
