"""An RFC 2217 (Telnet COM port control) endpoint, on pyserial's server side.

Each client gets a :class:`Telnet`: a parser of its own splits the client's bytes into data
and Telnet commands, and hands the well-formed commands, whole, to a
``serial.rfc2217.PortManager``, which negotiates the options, answers and doubles 0xFF in
the board's bytes (``escape``). The manager applies the client's set-baud, data size, parity
and stop bits requests to a :class:`PortSettings`, which only records them: the board runs
57600 8N1 whatever is asked, and a different setting is reported (once per setting and
client: every new client is judged afresh) when the client's next bytes reach the board, or
after a quiet poll period, so that one reconfiguration (four separate requests) is judged as
a whole. A malformed sequence (a
truncated subnegotiation, an IAC SE with no IAC SB, ...) is skipped and counted, and the
bytes after it are filtered as usual; a client's skipped sequences are noted in one line at
most every :data:`REPORT_INTERVAL_S` (the first at once, the rest as a count), and the
endpoint's line of the summary gives the total.

A second client while one is connected is answered like a port (the Telnet negotiation, so
that its open completes), then gets :data:`~al5d_fw.link.tcp.BUSY_MESSAGE` as data once it
has purged its buffers (the last step of pyserial's open) or :data:`REFUSE_WAIT_S` after it
connected, whichever comes first; then, as over TCP, the connection stays open until the
client closes it (at most :data:`~al5d_fw.link.tcp.REFUSE_LINGER_S`). Everything else works
as :mod:`al5d_fw.link.tcp`.
"""

from __future__ import annotations

import select
import socket
import threading
from collections.abc import Callable
from typing import Any, cast

from serial.rfc2217 import COM_PORT_OPTION, DONT, IAC, M_NORMAL, SB, SE, WILL, PortManager

from al5d_fw.link.endpoint import BOARD_LINE, POLL_S, Inbox, LineChange, LineSettings
from al5d_fw.link.pacing import wall_clock
from al5d_fw.link.tcp import BUSY_MESSAGE, RECV_BYTES, Session, TcpEndpoint

REFUSE_WAIT_S = 2.0
"""How long a refused client's open may take before it gets the busy line anyway, seconds."""


class PortSettings:
    """The serial-port object a PortManager drives: the client's line settings (recorded),
    flow control, break and modem lines (accepted, no effect). The modem inputs read as the
    converter of a board with only RX, TX and ground wired: CTS, DSR, RI and CD inactive.
    ``purge_input`` is called for a PURGE of the receive buffer; ``output_purged`` tells
    whether a PURGE of the transmit buffer came."""

    cts = False
    dsr = False
    ri = False
    cd = False

    def __init__(self, purge_input: Callable[[], object]) -> None:
        self._purge_input = purge_input
        self.baudrate = BOARD_LINE.baudrate
        self.bytesize = BOARD_LINE.bytesize
        self.parity = BOARD_LINE.parity
        self.stopbits: float = BOARD_LINE.stopbits
        self.xonxoff = False
        self.rtscts = False
        self.dtr = False
        self.rts = False
        self.break_condition = False
        self.output_purged = False

    def line(self) -> LineSettings:
        """The settings the client asked for."""
        return LineSettings(int(self.baudrate), int(self.bytesize), str(self.parity), self.stopbits)

    def reset_input_buffer(self) -> None:
        """PURGE receive buffer: board bytes not yet sent to the client are discarded."""
        self._purge_input()

    def reset_output_buffer(self) -> None:
        """PURGE transmit buffer: host bytes already on the UART's line cannot be recalled."""
        self.output_purged = True


class _Connection:
    """The PortManager's ``connection``: Telnet replies go to ``write`` (in order with the
    data, already encoded)."""

    def __init__(self, write: Callable[[bytes], object]) -> None:
        self.write = write


_IAC, _SB, _SE, _WILL, _DONT, _COM_PORT_OPTION = (
    code[0] for code in (IAC, SB, SE, WILL, DONT, COM_PORT_OPTION)
)
"""pyserial's Telnet codes as byte values."""
_FIRST_COMMAND = 0xEC
"""The lowest Telnet command code (EOF, RFC 1184); below it a byte after IAC is no command."""
MAX_SUBNEGOTIATION = 256
"""Longest subnegotiation accepted, bytes (RFC 2217's values are at most four bytes)."""
REPORT_INTERVAL_S = 10.0
"""Malformed Telnet sequences are reported at most once per this many seconds per client
(the first at once, the count of the others later and when the client goes)."""

_VALUES: dict[int, tuple[str, frozenset[int] | None, int | None]] = {
    # command: (name, the values allowed (None: any byte), the value bytes (None: any number))
    0: ("SIGNATURE", None, None),
    1: ("SET-BAUDRATE", None, 4),
    2: ("SET-DATASIZE", frozenset({0, 5, 6, 7, 8}), 1),
    3: ("SET-PARITY", frozenset(range(6)), 1),
    4: ("SET-STOPSIZE", frozenset(range(4)), 1),
    5: ("SET-CONTROL", frozenset(range(20)), 1),
    6: ("NOTIFY-LINESTATE", None, None),
    7: ("NOTIFY-MODEMSTATE", None, None),
    8: ("FLOWCONTROL-SUSPEND", None, None),
    9: ("FLOWCONTROL-RESUME", None, None),
    10: ("SET-LINESTATE-MASK", None, 1),
    11: ("SET-MODEMSTATE-MASK", None, 1),
    12: ("PURGE-DATA", frozenset({1, 2, 3}), 1),
}
"""The COM-PORT-OPTION commands a client sends (RFC 2217), checked before the port manager
sees them; the manager ignores SIGNATURE, so it is not passed on."""


def subnegotiation_problem(payload: bytes) -> str | None:
    """What is wrong with a subnegotiation (the bytes between IAC SB and IAC SE, IAC IAC
    undoubled), or None when the port manager can take it."""
    if not payload:
        return "empty subnegotiation"
    if payload[0] != _COM_PORT_OPTION:
        return None  # another option's: the manager ignores it
    if len(payload) == 1:
        return "truncated COM-PORT-OPTION subnegotiation (no command)"
    command, value = payload[1], payload[2:]
    if command not in _VALUES:
        return f"COM-PORT-OPTION subnegotiation with unknown command {command}"
    name, allowed, size = _VALUES[command]
    if size is not None and len(value) != size:
        what = "truncated" if len(value) < size else "overlong"
        return f"{what} COM-PORT-OPTION {name} ({len(value)} value bytes, {size} expected)"
    if allowed is not None and value[0] not in allowed:
        return f"COM-PORT-OPTION {name} with the invalid value {value[0]}"
    return None


_DATA, _COMMAND, _OPTION, _SUB, _SUB_COMMAND = range(5)
"""The parser's states: data; IAC seen; DO/DONT/WILL/WONT seen; in a subnegotiation; IAC seen
in a subnegotiation."""


class Telnet:
    """The Telnet side of one connection: a parser of the client's bytes that passes the data
    on and hands only well-formed requests to a PortManager, whole (so the manager's own
    parser never sees a bad sequence and is never left in the middle of one).

    A malformed sequence is skipped, counted in :attr:`skipped` and described to
    ``malformed(text)`` (one line, no exception text); the data bytes after it are passed on
    as usual. Every byte is handled the same way whatever chunks the stream comes in:

    - IAC IAC is a data byte 0xFF; IAC NOP (and the other commands without an option) are
      ignored; IAC DO/DONT/WILL/WONT option goes to the manager.
    - IAC SB ... IAC SE (IAC IAC in it: 0xFF): a COM-PORT-OPTION request goes to the manager
      once it is checked (:func:`subnegotiation_problem`); those of other options are ignored.
    - Malformed: IAC SE outside a subnegotiation; IAC followed by a byte that is no Telnet
      command (the IAC is dropped, the byte is data); inside a subnegotiation, IAC followed by
      a byte that is no command (the IAC is dropped), IAC SB (a new subnegotiation starts) or
      another command (the subnegotiation is dropped, the command handled); a subnegotiation
      longer than :data:`MAX_SUBNEGOTIATION` bytes (dropped, the bytes after its limit are
      data); a request :func:`subnegotiation_problem` refuses.
    """

    def __init__(
        self,
        settings: PortSettings,
        write: Callable[[bytes], object],
        malformed: Callable[[str], None],
    ) -> None:
        self._malformed = malformed
        self.manager = PortManager(cast(Any, settings), cast(Any, _Connection(write)))
        self.skipped = 0
        """Malformed sequences skipped so far."""
        self.failures = 0
        """Checked requests the manager still failed on (a gap in the checks; skipped too)."""
        self._state = _DATA
        self._verb = 0
        self._sub = bytearray()

    def filter(self, data: bytes) -> bytes:
        """Bytes from the client -> the data bytes among them (Telnet commands handled)."""
        if self._state == _DATA and IAC not in data:
            return data
        out = bytearray()
        index, end = 0, len(data)
        while index < end:
            state = self._state
            if state in (_DATA, _SUB):
                stop = data.find(IAC, index)
                stop = end if stop < 0 else stop
                if state == _DATA:
                    out += data[index:stop]
                else:
                    room = MAX_SUBNEGOTIATION - len(self._sub)
                    if stop - index > room:  # the byte past the limit and the rest are data
                        self._sub += data[index : index + room]
                        index += room
                        self._overlong()
                        continue
                    self._sub += data[index:stop]
                if stop < end:
                    self._state = _COMMAND if state == _DATA else _SUB_COMMAND
                index = stop + 1
                continue
            self._command_byte(data[index], out)
            index += 1
        return bytes(out)

    def _command_byte(self, byte: int, out: bytearray) -> None:
        """A byte after IAC, or the option after DO/DONT/WILL/WONT."""
        state = self._state
        if state == _OPTION:
            self._state = _DATA
            self._hand(bytes((_IAC, self._verb, byte)))
        elif state == _COMMAND:
            self._state = _DATA
            if byte == _IAC:
                out.append(_IAC)
            elif byte == _SB:
                self._sub.clear()
                self._state = _SUB
            elif byte == _SE:
                self._skip("IAC SE outside a subnegotiation")
            elif _WILL <= byte <= _DONT:
                self._verb = byte
                self._state = _OPTION
            elif byte < _FIRST_COMMAND:
                self._skip(f"IAC followed by 0x{byte:02x}, which is no Telnet command")
                out.append(byte)
            # else NOP, DM, BRK, IP, AO, AYT, EC, EL, GA, EOR, ...: nothing to do
        elif byte == _IAC:  # IAC IAC in a subnegotiation: a 0xFF of its value
            self._state = _SUB
            if len(self._sub) < MAX_SUBNEGOTIATION:
                self._sub.append(_IAC)
            else:
                self._overlong()
                out.append(_IAC)
        elif byte == _SE:
            self._state = _DATA
            self._subnegotiation(bytes(self._sub))
        elif byte == _SB:
            self._skip("a subnegotiation not ended by IAC SE before the next IAC SB")
            self._sub.clear()
            self._state = _SUB
        elif byte < _FIRST_COMMAND:
            self._skip(f"IAC followed by 0x{byte:02x} in a subnegotiation")
            self._state = _SUB
            self._value_byte(byte, out)
        else:  # a command: the subnegotiation was never ended
            self._skip("a subnegotiation not ended by IAC SE before a Telnet command")
            self._state = _COMMAND
            self._command_byte(byte, out)

    def _value_byte(self, byte: int, out: bytearray) -> None:
        """A byte of the subnegotiation's value (not IAC)."""
        if len(self._sub) < MAX_SUBNEGOTIATION:
            self._sub.append(byte)
        else:
            self._overlong()
            out.append(byte)

    def _overlong(self) -> None:
        self._skip(f"a subnegotiation longer than {MAX_SUBNEGOTIATION} bytes")
        self._sub.clear()
        self._state = _DATA

    def _subnegotiation(self, payload: bytes) -> None:
        problem = subnegotiation_problem(payload)
        if problem is not None:
            self._skip(problem)
        elif payload[0] == _COM_PORT_OPTION and payload[1] != 0:  # not SIGNATURE
            self._hand(IAC + SB + payload.replace(IAC, IAC + IAC) + IAC + SE)

    def _hand(self, sequence: bytes) -> None:
        """A whole, checked sequence to the manager (its replies go out through ``write``)."""
        manager = self.manager
        try:
            for _ in manager.filter(sequence):
                pass  # a whole command sequence holds no data byte
        except Exception:  # a gap in the checks must not end the session
            manager.suboption = None
            manager.mode = M_NORMAL
            self.failures += 1
            self._skip("a request the port manager could not apply")

    def _skip(self, what: str) -> None:
        self.skipped += 1
        self._malformed(what)

    def escape(self, data: bytes) -> bytes:
        """Board bytes with 0xFF doubled (Telnet IAC)."""
        return b"".join(self.manager.escape(data))


class Rfc2217Session(Session):
    """A client that speaks Telnet with the COM-PORT-OPTION (RFC 2217)."""

    endpoint: Rfc2217Endpoint

    def begin(self) -> None:
        """Number the session, create the port manager (it sends the first option requests
        at once)."""
        self.endpoint.sessions += 1
        self.number = self.endpoint.sessions
        self.settings = PortSettings(self.output.clear)
        self._reported = self.settings.line()
        self._skipped_lock = threading.Lock()
        self._unreported = 0
        self._last_skipped = ""
        self._any_reported = False
        self._next_report = 0.0
        self.telnet = Telnet(self.settings, self.output.push, self._skipped)

    def _skipped(self, what: str) -> None:
        """A malformed Telnet sequence was skipped: counted, reported (rate-limited)."""
        self.endpoint.count_skipped(what)
        with self._skipped_lock:
            self._unreported += 1
            self._last_skipped = what
        self._report_skipped()

    def _report_skipped(self, final: bool = False) -> None:
        """Note the sequences skipped since the last note, if :data:`REPORT_INTERVAL_S`
        has passed since (or ``final``: the session ends)."""
        now = wall_clock()
        with self._skipped_lock:
            count = self._unreported
            if not count or (now < self._next_report and not final):
                return
            more = " more" if self._any_reported else ""
            self._unreported = 0
            self._any_reported = True
            self._next_report = now + REPORT_INTERVAL_S
            what = self._last_skipped
        detail = what if count == 1 else f"last: {what}"
        self.endpoint.note(f"client {self.peer}: {_skipped_text(count, more)} ({detail})")

    def end(self, why: str) -> None:
        """The skipped sequences not yet noted, then the end of the session."""
        if not self._ended.is_set():
            self._report_skipped(final=True)
        super().end(why)

    def decode(self, data: bytes) -> bytes:
        """Telnet commands are handled; the data bytes left go to the board."""
        out = self.telnet.filter(data)
        if out:
            self._check_line()
        if self._unreported:
            self._report_skipped()
        return out

    def encode(self, data: bytes) -> bytes:
        """0xFF doubled (Telnet IAC)."""
        return self.telnet.escape(data)

    def idle(self) -> None:
        """A quiet poll period: the client's reconfiguration is complete."""
        self._check_line()
        self._report_skipped()

    def _check_line(self) -> None:
        line = self.settings.line()
        if line != self._reported:
            self._reported = line
            change = LineChange(self.endpoint.kind, line, self.peer, self.number)
            self.endpoint.inbox.put_control(change)


def _skipped_text(count: int, more: str = "") -> str:
    """``3 malformed Telnet sequences skipped``."""
    plural = "" if count == 1 else "s"
    return f"{count}{more} malformed Telnet sequence{plural} skipped"


class Rfc2217Endpoint(TcpEndpoint):
    """An RFC 2217 server on ``address`` for one client at a time."""

    kind = "rfc2217"
    protocol = "RFC 2217"
    session_class = Rfc2217Session

    def __init__(self, inbox: Inbox, address: tuple[str, int]) -> None:
        super().__init__(inbox, address)
        self.sessions = 0
        """Client sessions begun (each one's number, :attr:`Rfc2217Session.number`)."""
        self.skipped = 0
        """Malformed Telnet sequences skipped, over every client served."""
        self.last_skipped = ""

    def count_skipped(self, what: str) -> None:
        """A client's malformed Telnet sequence ``what`` was skipped."""
        self.skipped += 1
        self.last_skipped = what

    def extra_report(self) -> str:
        """``; N clients, M refused`` and the malformed Telnet sequences skipped, if any."""
        text = super().extra_report()
        if self.skipped:
            text += f"; {_skipped_text(self.skipped)} (last: {self.last_skipped})"
        return text

    def refuse(self, conn: socket.socket) -> None:
        """The Telnet negotiation until the client has purged its transmit buffer (or
        :data:`REFUSE_WAIT_S` passed), then the busy line and :meth:`linger`; the client's
        data bytes are dropped."""
        replies = bytearray()
        settings = PortSettings(purge_input=lambda: None)
        telnet = Telnet(settings, replies.extend, lambda text: None)
        deadline = wall_clock() + REFUSE_WAIT_S
        while not settings.output_purged and not self._closed.is_set():
            conn.sendall(replies)
            replies.clear()
            if wall_clock() >= deadline:
                break
            ready, _, _ = select.select([conn], [], [], POLL_S)
            if not ready:
                continue
            data = conn.recv(RECV_BYTES)
            if not data:
                return
            telnet.filter(data)
        conn.sendall(bytes(replies) + BUSY_MESSAGE)
        self.linger(conn)
