"""Fuzzing the board over the wire, checked with a decoder written here from REFERENCE.md 6.

Nothing of ``al5d_fw.protocol``'s framing, CRC or message table is used: this file has its
own SLIP framer/deframer, its own CRC-16/ARC and its own table of IDs and data lengths, so a
bug shared by the emulator's encoder and decoder cannot hide itself. Only the board (and a
wire profile, to lower ``max_commands``) comes from the package.

- random streams, biased toward END/ESC and escapes, mixed with valid and cut frames: the
  board never raises, every byte it sends parses into well-formed packets, and a query is
  answered afterwards;
- every malformed class, built from a valid message: exactly the firmware's reaction
  (SENDAGAIN for a CRC mismatch, else one LOGGER), nothing changes, a query still works;
- queries separated by garbage that holds no END: one answer per query, in order.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from al5d_fw.board import Board, BoardEvent, BoardReset, ms
from al5d_fw.mcu import ByteSent
from al5d_fw.protocol import WireProfile

# --- the wire, from REFERENCE.md section 6 -------------------------------------------------

END, ESC, ESC_END, ESC_ESC = 0xC0, 0xDB, 0xDC, 0xDD

# PC -> MCU IDs and their data lengths (None: variable).
X_TO_Q3 = tuple(range(1, 11))
"""X, Y, Z, BETA, ALPHA, GRIP, Q0..Q3: one int16."""
STARTPOS, INSTR, SPEED = 11, 12, 13
QFREEHEAP, QTASKLIST = 32, 33
RESET, PAUSE, CONTINUE, CYCLIC, ONCE, SENDAGAIN, PWMON, PWMOFF = 45, 46, 47, 51, 52, 53, 54, 55
NO_DATA_PC = (STARTPOS, QFREEHEAP, QTASKLIST, RESET, PAUSE, CONTINUE, CYCLIC, ONCE, SENDAGAIN)
NO_DATA_PC += (PWMON, PWMOFF)
# MCU -> PC IDs.
XYZABG, ANGLES, FREEHEAP, TASKLIST, LOGGER = 21, 22, 30, 31, 40

MCU_LENGTHS: dict[int, tuple[int, int]] = {
    XYZABG: (12, 12),
    ANGLES: (12, 12),
    FREEHEAP: (4, 4),
    TASKLIST: (1, 100),
    LOGGER: (1, 50),
    SENDAGAIN: (0, 0),
}
"""What the firmware may send: ID -> (min, max) data bytes."""
KNOWN_IDS = frozenset(
    (*X_TO_Q3, STARTPOS, INSTR, SPEED, *NO_DATA_PC, *MCU_LENGTHS, QFREEHEAP, QTASKLIST)
)
UNKNOWN_IDS = tuple(i for i in range(256) if i not in KNOWN_IDS)

MAX_PACKET = 1 + 1600 + 2
"""The default receive buffer, unescaped bytes (profile ``max_packet_length``)."""
SPEED_MIN, SPEED_MAX = 1, 100
MAX_COMMANDS = 100
START_SPEED = 30


def crc16_arc(data: bytes) -> int:
    """CRC-16/ARC: poly 0x8005 reflected (0xA001), init 0, no final xor."""
    crc = 0
    for byte in data:
        crc ^= byte
        for _ in range(8):
            crc = (crc >> 1) ^ 0xA001 if crc & 1 else crc >> 1
    return crc


def escape(payload: bytes) -> bytes:
    out = bytearray()
    for byte in payload:
        if byte == END:
            out += bytes((ESC, ESC_END))
        elif byte == ESC:
            out += bytes((ESC, ESC_ESC))
        else:
            out.append(byte)
    return bytes(out)


def slip(payload: bytes) -> bytes:
    return bytes((END,)) + escape(payload) + bytes((END,))


def packet(msg_id: int, data: bytes = b"", crc: int | None = None) -> bytes:
    """``ID data CRC1 CRC2`` (CRC over the data, low byte first), or ``ID`` without data;
    ``crc`` overrides the computed CRC."""
    if not data and crc is None:
        return bytes((msg_id,))
    value = crc16_arc(data) if crc is None else crc
    return bytes((msg_id,)) + data + value.to_bytes(2, "little")


def wire(msg_id: int, data: bytes = b"", crc: int | None = None) -> bytes:
    return slip(packet(msg_id, data, crc))


def int16(*values: int) -> bytes:
    return b"".join(v.to_bytes(2, "little", signed=True) for v in values)


def unescape_lenient(raw: bytes) -> bytes:
    """The bytes an RFC 1055 receiver keeps from ``raw`` (no END inside): ESC ESC_END is
    END, ESC ESC_ESC is ESC, ESC x is x; a trailing ESC keeps nothing."""
    out, escaped = bytearray(), False
    for byte in raw:
        if escaped:
            out.append({ESC_END: END, ESC_ESC: ESC}.get(byte, byte))
            escaped = False
        elif byte == ESC:
            escaped = True
        else:
            out.append(byte)
    return bytes(out)


@dataclass(frozen=True)
class Packet:
    msg_id: int
    data: bytes


def deframe_strict(stream: bytes, cut: bool = False) -> list[bytes]:
    """The unescaped packets of what the firmware sent; AssertionError unless every ESC is
    a proper escape and the stream ends at a frame boundary (``cut``: a reset may have cut
    the last frame short; it is dropped). Empty frames are skipped."""
    packets, current, escaped = [], bytearray(), False
    for index, byte in enumerate(stream):
        if escaped:
            assert byte in (ESC_END, ESC_ESC), f"ESC then {byte:#04x} at {index}: {stream!r}"
            current.append(END if byte == ESC_END else ESC)
            escaped = False
        elif byte == ESC:
            escaped = True
        elif byte == END:
            if current:
                packets.append(bytes(current))
            current = bytearray()
        else:
            current.append(byte)
    assert cut or (not current and not escaped), f"TX ends inside a frame: {stream!r}"
    return packets


def parse_mcu(raw: bytes) -> Packet:
    """One packet the firmware sent: a known MCU->PC ID, its data length, a good CRC,
    ASCII text; AssertionError otherwise."""
    msg_id = raw[0]
    assert msg_id in MCU_LENGTHS, f"unknown ID {msg_id} in {raw!r}"
    low, high = MCU_LENGTHS[msg_id]
    if high == 0:
        assert raw == bytes((msg_id,)), f"ID {msg_id} carries no data: {raw!r}"
        return Packet(msg_id, b"")
    assert len(raw) >= 3, f"too short for data + CRC: {raw!r}"
    data, crc = raw[1:-2], int.from_bytes(raw[-2:], "little")
    assert crc == crc16_arc(data), f"bad CRC {crc:#06x} in {raw!r}"
    assert low <= len(data) <= high, f"ID {msg_id} with {len(data)} data bytes: {raw!r}"
    if msg_id in (TASKLIST, LOGGER):
        assert all(b < 0x80 for b in data), f"text not ASCII: {raw!r}"
    return Packet(msg_id, data)


def sent_since(board: Board, start: int) -> list[Packet]:
    """Every packet the board sent from TX position ``start`` on, checked."""
    return [parse_mcu(raw) for raw in deframe_strict(board.tx_bytes[start:])]


@dataclass
class TxRecorder:
    """Every byte the board sent, with its cycle, and the cycles of its resets: a RESET
    message restarts the MCU at once, so a packet on the line then is cut short."""

    sent: list[tuple[int, int]] = field(default_factory=list)
    resets: list[int] = field(default_factory=list)

    def __call__(self, event: BoardEvent) -> None:
        if isinstance(event, ByteSent):
            self.sent.append((event.cycle, event.byte))
        elif isinstance(event, BoardReset):
            self.resets.append(event.cycle)

    def packets(self) -> list[Packet]:
        """The checked packets, run by run of the firmware: a run that a reset ended may
        end inside a frame (that frame is dropped), any other must not."""
        packets, bytes_left = [], self.sent
        for reset in [*self.resets, None]:
            run = [b for cycle, b in bytes_left if reset is None or cycle <= reset]
            bytes_left = bytes_left[len(run) :]
            raws = deframe_strict(bytes(run), cut=reset is not None)
            packets += [parse_mcu(raw) for raw in raws]
        return packets


# --- driving the board -------------------------------------------------------------------


def powered(profile: WireProfile | None = None) -> Board:
    board = Board() if profile is None else Board(profile=profile)
    board.send(wire(PWMON))
    assert board.run_until_idle(ms(2_000))
    return board


def exchange(board: Board, data: bytes, timeout: int = ms(5_000)) -> list[Packet]:
    start = len(board.tx_bytes)
    board.send(data)
    assert board.run_until_idle(timeout), "the board did not go idle"
    return sent_since(board, start)


def assert_query_works(board: Board) -> None:
    replies = exchange(board, wire(QFREEHEAP))
    assert [p.msg_id for p in replies] == [FREEHEAP], replies
    assert int.from_bytes(replies[0].data, "little") > 0


def snapshot(board: Board) -> tuple[object, ...]:
    state = board.state()
    return (board.match_values(), state.pose, state.mode, state.speed, state.program)


def assert_reaction(board: Board, data: bytes, expected: int, timeout: int = ms(5_000)) -> None:
    """``data`` is answered by exactly one ``expected`` packet (SENDAGAIN or LOGGER),
    changes nothing, and a query works afterwards."""
    before = snapshot(board)
    replies = exchange(board, data, timeout)
    assert [p.msg_id for p in replies] == [expected], replies
    board.run_for(ms(200))
    assert snapshot(board) == before
    assert_query_works(board)


FUZZ = settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
CLASS = settings(max_examples=50, deadline=None, suppress_health_check=[HealthCheck.too_slow])

INT16 = st.integers(-32768, 32767)
NEAR_START = st.integers(-50, 350)
SPECIAL = st.sampled_from((END, ESC, ESC_END, ESC_ESC))
BIASED_BYTE = st.one_of(SPECIAL, st.integers(0, 255))


def test_own_crc_and_framing_match_the_spec() -> None:
    assert crc16_arc(b"123456789") == 0xBB3D
    assert slip(bytes((END, ESC, 1))) == bytes((END, ESC, ESC_END, ESC, ESC_ESC, 1, END))
    assert deframe_strict(slip(bytes((END, ESC, 1))) + bytes((END,))) == [bytes((END, ESC, 1))]
    assert parse_mcu(packet(FREEHEAP, (3008).to_bytes(4, "little"))).data == b"\xc0\x0b\0\0"


# --- 1. random streams --------------------------------------------------------------------

VALID_FRAMES = st.one_of(
    st.builds(
        lambda i, v: wire(i, int16(v)), st.sampled_from(X_TO_Q3), st.one_of(INT16, NEAR_START)
    ),
    st.builds(lambda p: wire(SPEED, p.to_bytes(4, "little")), st.integers(SPEED_MIN, SPEED_MAX)),
    st.sampled_from(NO_DATA_PC).map(wire),
)
CUT_FRAMES = st.builds(lambda f, n: f[: n % len(f)], VALID_FRAMES, st.integers(0, 255))
ESCAPES = st.sampled_from((b"\xdb\xdc", b"\xdb\xdd", b"\xdb\xc0", b"\xdb", b"\xc0", b"\xc0\xc0"))
GARBAGE = st.lists(BIASED_BYTE, max_size=24).map(bytes)
CHUNKS = st.one_of(VALID_FRAMES, CUT_FRAMES, ESCAPES, GARBAGE)
GAPS = st.sampled_from((0, ms(1), ms(5), ms(30)))


@FUZZ
@given(st.lists(st.tuples(CHUNKS, GAPS), max_size=12))
def test_random_streams_leave_only_well_formed_packets_and_a_working_board(
    chunks: list[tuple[bytes, int]],
) -> None:
    board = powered()
    start, recorder = len(board.tx_bytes), TxRecorder()
    board.subscribe(recorder)
    at = board.now + ms(1)
    for chunk, gap in chunks:
        board.send(chunk, at=at)
        at += gap + ms(1)
    board.send(bytes((END,)), at=at)  # end whatever frame the stream left open
    board.run_until(at + ms(1_000))  # every reply is out (slow servo ramps may go on)
    query_start = len(board.tx_bytes)
    board.send(wire(QFREEHEAP))
    board.run_for(ms(300))
    assert [p.msg_id for p in sent_since(board, query_start)] == [FREEHEAP]
    assert bytes(b for _, b in recorder.sent) == board.tx_bytes[start:]
    recorder.packets()  # every TX byte parses into checked packets


# --- 2. every malformed class -------------------------------------------------------------

DATA_MESSAGES = st.one_of(
    st.builds(lambda i, v: (i, int16(v)), st.sampled_from(X_TO_Q3), INT16),
    st.builds(lambda p: (SPEED, p.to_bytes(4, "little")), st.integers(SPEED_MIN, SPEED_MAX)),
    st.builds(
        lambda cmds: (INSTR, b"".join(int16(*c, 50, 0) for c in cmds)),
        st.lists(st.tuples(*[INT16] * 6), min_size=1, max_size=3),
    ),
    st.builds(lambda t: (LOGGER, t), st.binary(min_size=1, max_size=50)),
    st.builds(
        lambda i, d: (i, d), st.sampled_from(UNKNOWN_IDS), st.binary(min_size=1, max_size=20)
    ),
)


@CLASS
@given(DATA_MESSAGES, st.integers(1, 0xFFFF))
def test_a_bad_crc_is_answered_with_sendagain(message: tuple[int, bytes], flip: int) -> None:
    msg_id, data = message
    bad = crc16_arc(data) ^ flip
    assert_reaction(powered(), wire(msg_id, data, crc=bad), SENDAGAIN)


@CLASS
@given(st.sampled_from(UNKNOWN_IDS), st.binary(max_size=20))
def test_an_unknown_id_is_discarded_with_a_logger(msg_id: int, data: bytes) -> None:
    assert_reaction(powered(), wire(msg_id, data), LOGGER)


@st.composite
def wrong_lengths(draw: st.DrawFn) -> bytes:
    kind = draw(st.sampled_from(("fixed", "no-data", "short", "program")))
    if kind == "fixed":  # X..Q3 (2 bytes), SPEED (4 bytes): any other length, good CRC
        msg_id = draw(st.sampled_from((*X_TO_Q3, SPEED)))
        right = 4 if msg_id == SPEED else 2
        length = draw(st.integers(0, 20).filter(lambda n: n != right))
        return wire(msg_id, draw(st.binary(min_size=length, max_size=length)))
    if kind == "no-data":  # commands without data, given data and a good CRC
        msg_id = draw(st.sampled_from(NO_DATA_PC))
        return wire(msg_id, draw(st.binary(min_size=1, max_size=20)))
    if kind == "short":  # 1 or 2 bytes after the ID: no room for data + CRC
        msg_id = draw(st.sampled_from((*X_TO_Q3, SPEED, INSTR, *NO_DATA_PC)))
        return slip(bytes((msg_id,)) + draw(st.binary(min_size=1, max_size=2)))
    length = 16 * draw(st.integers(0, 3)) + draw(st.integers(1, 15))  # not 16 x n
    return wire(INSTR, draw(st.binary(min_size=length, max_size=length)))


@CLASS
@given(wrong_lengths())
def test_a_wrong_length_is_discarded_with_a_logger(data: bytes) -> None:
    assert_reaction(powered(), data, LOGGER)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    st.integers(MAX_PACKET + 1, MAX_PACKET + 80),
    st.sampled_from((INSTR, QFREEHEAP, 99)),
    st.binary(min_size=8, max_size=8),
)
def test_an_overlong_packet_is_discarded_with_a_logger(
    length: int, msg_id: int, seed: bytes
) -> None:
    # Any content (escaped: the receiver counts unescaped bytes), CRC or not: too long first.
    body = (seed * (length // len(seed) + 1))[: length - 1]
    assert_reaction(powered(), slip(bytes((msg_id,)) + body), LOGGER, timeout=ms(10_000))


SPEEDS_OUT = st.one_of(st.integers(-(2**31), SPEED_MIN - 1), st.integers(SPEED_MAX + 1, 2**31 - 1))
INT16_SPEEDS_OUT = st.one_of(st.integers(-32768, SPEED_MIN - 1), st.integers(SPEED_MAX + 1, 32767))


@CLASS
@given(SPEEDS_OUT)
def test_speed_out_of_range_is_discarded_with_a_logger(percent: int) -> None:
    board = powered()
    assert_reaction(board, wire(SPEED, percent.to_bytes(4, "little", signed=True)), LOGGER)
    assert board.state().speed == START_SPEED


@CLASS
@given(st.integers(0, 3), INT16_SPEEDS_OUT, st.integers(0, 3))
def test_a_program_speed_out_of_range_is_discarded_with_a_logger(
    good_before: int, speed: int, good_after: int
) -> None:
    good = int16(250, 0, 215, 0, 0, 22, 50, 0)
    data = good * good_before + int16(250, 0, 215, 0, 0, 22, speed, 0) + good * good_after
    assert_reaction(powered(), wire(INSTR, data), LOGGER)


@CLASS
@given(st.integers(1, 4), st.integers(1, 4))
def test_too_many_commands_are_discarded_with_a_logger(max_commands: int, extra: int) -> None:
    board = powered(WireProfile(max_commands=max_commands))
    data = int16(250, 0, 215, 0, 0, 22, 50, 0) * (max_commands + extra)
    assert_reaction(board, wire(INSTR, data), LOGGER)
    assert board.state().program == ()


def test_one_command_over_the_default_limit_is_discarded_with_a_logger() -> None:
    # With the default buffer a 101-command program is overlong; with room for it, too many.
    data = int16(250, 0, 215, 0, 0, 22, 50, 0) * (MAX_COMMANDS + 1)
    assert_reaction(powered(), wire(INSTR, data), LOGGER, timeout=ms(10_000))
    board = powered(WireProfile(max_packet_length=1 + len(data) + 2))
    assert_reaction(board, wire(INSTR, data), LOGGER, timeout=ms(10_000))


@st.composite
def non_ascii_texts(draw: st.DrawFn) -> tuple[int, bytes]:
    msg_id = draw(st.sampled_from((LOGGER, TASKLIST)))
    ascii_part = draw(st.binary(max_size=30).map(lambda b: bytes(x & 0x7F for x in b)))
    high = draw(st.integers(0x80, 0xFF))
    where = draw(st.integers(0, len(ascii_part)))
    return msg_id, ascii_part[:where] + bytes((high,)) + ascii_part[where:]


@CLASS
@given(non_ascii_texts())
def test_a_non_ascii_text_is_discarded_with_a_logger(message: tuple[int, bytes]) -> None:
    msg_id, data = message
    assert_reaction(powered(), wire(msg_id, data), LOGGER)


# --- 3. queries between garbage -------------------------------------------------------------

# Garbage without END between two frames is a packet of its own: the firmware answers it
# (SENDAGAIN or LOGGER, or acts on it if it happens to be valid). Only one-byte packets can
# be a query (or SENDAGAIN, which repeats the last answer), so the garbage keeps away from
# one unescaped byte; it must not end with ESC either, as the spec does not say what ESC END
# does (the emulator's DECISION ends the frame anyway).
NO_END = st.one_of(st.sampled_from((ESC, ESC_END, ESC_ESC)), st.integers(0, 255)).filter(
    lambda b: b != END
)
BETWEEN = (
    st.lists(NO_END, max_size=40)
    .map(bytes)
    .filter(lambda g: not g.endswith(bytes((ESC,))) and len(unescape_lenient(g)) != 1)
)


@FUZZ
@given(
    st.lists(st.tuples(BETWEEN, st.sampled_from((QFREEHEAP, QTASKLIST))), min_size=1, max_size=6)
)
def test_every_query_between_garbage_is_answered_once(items: list[tuple[bytes, int]]) -> None:
    board = powered()
    start = len(board.tx_bytes)
    for garbage, query in items:
        board.send(garbage + wire(query))
        assert board.run_until_idle(ms(5_000))
    answers = [p.msg_id for p in sent_since(board, start) if p.msg_id in (FREEHEAP, TASKLIST)]
    expected = [FREEHEAP if query == QFREEHEAP else TASKLIST for _, query in items]
    assert answers == expected
