"""A GUI-equivalent client: every function of the PC GUI (REFERENCE.md section 10) as a method.

``Client(url)`` opens any pyserial port URL at 57600 baud (a device path such as
``/dev/ttyUSB0`` or a pty, ``socket://HOST:PORT``, ``rfc2217://HOST:PORT``) and speaks the
wire protocol of :mod:`al5d_fw.protocol` (one definition of the wire rules, shared with the
firmware). Replies come back as the protocol's typed messages.

What the firmware answers (docs/firmware.md, docs/client.md):

- PWMON, PWMOFF, STARTPOS, RESET: XYZABG then ANGLES (the start position);
- X, Y, Z, BETA: ANGLES; Q0..Q3: XYZABG; an unreachable target: LOGGER instead;
- ALPHA, GRIP: nothing, or LOGGER when out of range (the client listens ``settle`` seconds);
- SPEED, INSTR, CYCLIC, ONCE, PAUSE, CONTINUE: nothing (a running program sends LOGGER for
  each command it skips as unreachable, and nothing else);
- QFREEHEAP: FREEHEAP; QTASKLIST: TASKLIST.

Every LOGGER is kept in :attr:`Client.log` (and passed to ``on_log``) whenever it arrives.
SENDAGAIN is answered (a reply that fails its CRC is asked for again) and honoured (when the
board asks, the last packet sent is sent again), at most ``max_resends`` times in a row.
A reply that does not come within ``timeout`` seconds raises :class:`ClientTimeout`.

``socket://`` and ``rfc2217://`` URLs are checked before opening
(:func:`~al5d_fw.port_url.check_url`: a host and a port 1..65535). A server that is busy
with another client (``al5d-fw serve`` answers a second client with one line starting
:data:`~al5d_fw.port_url.BUSY_PREFIX`, then closes) is a :class:`ClientPortError` carrying
that line.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from types import TracebackType
from typing import Protocol, cast

import serial

from al5d_fw.errors import Al5dError
from al5d_fw.expect import Expecting
from al5d_fw.history import History
from al5d_fw.mcu.clocking import CCLK_HZ
from al5d_fw.mcu.uart import BAUD_RATE
from al5d_fw.port_url import BUSY_PREFIX, check_url
from al5d_fw.protocol import (
    DEFAULT_PROFILE,
    Angles,
    Command,
    Coordinate,
    Decoded,
    FreeHeap,
    Logger,
    Message,
    MessageId,
    PacketReceiver,
    Pose,
    Program,
    Rejection,
    RejectReason,
    Speed,
    TaskList,
    WireProfile,
    frame,
)

BAUDRATE = BAUD_RATE
"""UART3's line rate (8N1), as the GUI opens the port."""
DEFAULT_TIMEOUT = 2.0
"""Seconds to wait for an awaited reply."""
DEFAULT_SETTLE = 0.1
"""Seconds to listen for a LOGGER after ALPHA or GRIP (they have no positive reply)."""
POLL_INTERVAL = 0.01
"""Seconds one read of the port blocks at most while waiting."""
KEEP_MESSAGES = 1_000
"""LOGGERs, unsolicited messages and rejected packets a Client keeps by default (each)."""

Awaited = tuple[MessageId, ...]
_START_REPLIES: Awaited = (MessageId.XYZABG, MessageId.ANGLES)
CARTESIAN_AXES = (MessageId.X, MessageId.Y, MessageId.Z, MessageId.BETA)
"""The controls answered with ANGLES."""
JOINT_AXES = (MessageId.Q0, MessageId.Q1, MessageId.Q2, MessageId.Q3)
"""The controls answered with XYZABG."""


class _Port(Protocol):
    """What the client uses of a pyserial port."""

    @property
    def in_waiting(self) -> int: ...

    def read(self, size: int = 1) -> bytes: ...

    def write(self, data: bytes, /) -> int | None: ...

    def close(self) -> None: ...


class ClientError(Al5dError):
    """The client could not do what was asked (port, line or board trouble)."""


class ClientPortError(ClientError):
    """The port could not be opened, or reading or writing it failed."""


class ClientTimeout(ClientError, TimeoutError):  # noqa: N818 (the name users catch)
    """An awaited reply did not come: names the command, what was awaited and the wait."""

    def __init__(
        self, command: str, awaited: str, timeout: float, received: tuple[Message, ...]
    ) -> None:
        got = ", ".join(message.id.name for message in received) or "nothing"
        super().__init__(
            f"{command}: no {awaited} from the board within {timeout:g} s (received {got})"
        )
        self.command = command
        self.awaited = awaited
        self.timeout = timeout
        self.received = received


@dataclass(frozen=True)
class Result:
    """The board's answer to one command: the awaited replies in arrival order and every
    LOGGER that came meanwhile."""

    command: str
    replies: tuple[Message, ...] = ()
    log: tuple[Logger, ...] = ()

    @property
    def ok(self) -> bool:
        """No LOGGER came (the target was reachable, the value in range)."""
        return not self.log

    @property
    def pose(self) -> Pose | None:
        """The XYZABG reply (mm, degrees), if one came."""
        return next((m for m in reversed(self.replies) if isinstance(m, Pose)), None)

    @property
    def angles(self) -> Angles | None:
        """The ANGLES reply (q0..q4 degrees, q5 mm), if one came."""
        return next((m for m in reversed(self.replies) if isinstance(m, Angles)), None)


def _label(message: Message) -> str:
    """The command as a user would type it: ``X 250``, ``SPEED 60``, ``INSTR (3 commands)``."""
    if isinstance(message, Coordinate):
        return f"{message.id.name} {message.value}"
    if isinstance(message, Speed):
        return f"SPEED {message.percent}"
    if isinstance(message, Program):
        return f"INSTR ({len(message.commands)} commands)"
    return message.id.name


class Client(Expecting):
    """A connection to a board over a pyserial port URL (57600 8N1); a context manager.

    ``timeout``: seconds to wait for a reply; ``settle``: seconds to listen after ALPHA and
    GRIP; ``max_resends``: SENDAGAIN rounds in a row, each way; ``on_log``: called with
    every LOGGER as it arrives; ``keep``: how many of the latest LOGGERs, unsolicited
    messages and rejected packets :attr:`log`, :attr:`unsolicited` and :attr:`rejections`
    keep (bounded histories, :mod:`al5d_fw.history`; None keeps all), and how many
    messages of every kind :attr:`received` keeps. Raises :class:`ClientPortError` if the
    port cannot be opened.

    The expectations of :mod:`al5d_fw.expect` (``wait_for_reply``, ``expect_logger``, ...)
    read :attr:`received`, whichever call read the messages from the port, and wait on the
    wall clock (``within`` cycles as real time: 1 s per 100 M cycles); ``expect_idle`` waits
    for ``settle`` seconds without a byte.
    """

    def __init__(
        self,
        url: str,
        timeout: float = DEFAULT_TIMEOUT,
        profile: WireProfile = DEFAULT_PROFILE,
        settle: float = DEFAULT_SETTLE,
        max_resends: int = 3,
        on_log: Callable[[Logger], None] | None = None,
        keep: int | None = KEEP_MESSAGES,
    ) -> None:
        self.url = url
        self.timeout = timeout
        self.profile = profile
        self.settle = settle
        self.max_resends = max_resends
        self.on_log = on_log
        self.log = History[Logger](keep, "LOGGER")
        self.unsolicited = History[Message](keep, "unsolicited message")
        self.rejections = History[Rejection](keep, "rejected packet")
        self.received = History[Decoded](keep, "received message")
        self.last_pose: Pose | None = None
        self.last_angles: Angles | None = None
        self.bytes_sent = 0
        self._receiver = PacketReceiver(profile)
        self._pending: deque[Message] = deque()
        self._last_frame = b""
        self._resends = 0
        self._crc_answers = 0
        self._head: bytes | None = b""  # the first bytes read while they may be a busy line
        self._port = _open(url, timeout)
        self._last_rx = time.monotonic()

    # ------------------------------------------------------------ connection

    def close(self) -> None:
        """Close the port (idempotent)."""
        self._port.close()

    def __enter__(self) -> Client:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        self.close()

    # ------------------------------------------------------------ the GUI functions

    def power_on(self) -> Result:
        """ON (PWMON): servos on, to the start position; XYZABG and ANGLES."""
        return self._request(Command(MessageId.PWMON), _START_REPLIES)

    def power_off(self) -> Result:
        """OFF (PWMOFF): to the start position, then servos off; XYZABG and ANGLES."""
        return self._request(Command(MessageId.PWMOFF), _START_REPLIES)

    def start_position(self) -> Result:
        """STARTPOS: stop an automatic run and go to the start position; XYZABG, ANGLES."""
        return self._request(Command(MessageId.STARTPOS), _START_REPLIES)

    def reset(self) -> Result:
        """RESET: the board restarts; the start-up's XYZABG and ANGLES."""
        return self._request(Command(MessageId.RESET), _START_REPLIES)

    def move(self, axis: MessageId, value: int) -> Result:
        """One Cartesian or joint control: X, Y, Z (mm), BETA (deg) reply ANGLES; Q0..Q3
        (deg) reply XYZABG; ALPHA (deg), GRIP (mm) have no reply. LOGGER if unreachable."""
        message = Coordinate(axis, value)
        if axis in CARTESIAN_AXES:
            return self._request(message, (MessageId.ANGLES,))
        if axis in JOINT_AXES:
            return self._request(message, (MessageId.XYZABG,))
        return self._send_and_settle(message)

    def x(self, mm: int) -> Result:
        """X (mm): ANGLES, or LOGGER if unreachable."""
        return self.move(MessageId.X, mm)

    def y(self, mm: int) -> Result:
        """Y (mm): ANGLES, or LOGGER if unreachable."""
        return self.move(MessageId.Y, mm)

    def z(self, mm: int) -> Result:
        """Z (mm): ANGLES, or LOGGER if unreachable."""
        return self.move(MessageId.Z, mm)

    def beta(self, degrees: int) -> Result:
        """BETA, wrist angle to the base plane (deg): ANGLES, or LOGGER if unreachable."""
        return self.move(MessageId.BETA, degrees)

    def alpha(self, degrees: int) -> Result:
        """ALPHA, wrist rotation (deg): no reply, LOGGER if out of range."""
        return self.move(MessageId.ALPHA, degrees)

    def grip(self, mm: int) -> Result:
        """GRIP, gripper opening (mm, 7..37): no reply, LOGGER if out of range."""
        return self.move(MessageId.GRIP, mm)

    def joint(self, index: int, degrees: int) -> Result:
        """Q0..Q3 (``index`` 0..3, deg): XYZABG, or LOGGER if out of range."""
        if not 0 <= index < len(JOINT_AXES):
            raise ValueError(f"joint index {index} is outside 0..{len(JOINT_AXES) - 1}")
        return self.move(JOINT_AXES[index], degrees)

    def speed(self, percent: int) -> None:
        """SPEED (percent, the profile's range): no reply. ValueError if out of range."""
        self._send_only(Speed(percent))

    def send_program(self, program: Program) -> None:
        """INSTR: upload ``program``; the board starts it at once (no reply)."""
        self._send_only(program)

    def cyclic(self) -> None:
        """CYCLIC: programs repeat (no reply)."""
        self._send_only(Command(MessageId.CYCLIC))

    def once(self) -> None:
        """ONCE: programs run once (no reply)."""
        self._send_only(Command(MessageId.ONCE))

    def pause(self) -> None:
        """PAUSE: hold the automatic run after the command under way (no reply)."""
        self._send_only(Command(MessageId.PAUSE))

    def resume(self) -> None:
        """CONTINUE: resume a paused automatic run (no reply)."""
        self._send_only(Command(MessageId.CONTINUE))

    def free_heap(self) -> FreeHeap:
        """QFREEHEAP: the free FreeRTOS heap (bytes)."""
        reply = self._request(Command(MessageId.QFREEHEAP), (MessageId.FREEHEAP,), False)
        message = reply.replies[0]
        assert isinstance(message, FreeHeap)
        return message

    def task_list(self) -> TaskList:
        """QTASKLIST: the vTaskList text (see :func:`parse_task_list`)."""
        reply = self._request(Command(MessageId.QTASKLIST), (MessageId.TASKLIST,), False)
        message = reply.replies[0]
        assert isinstance(message, TaskList)
        return message

    def listen(self, seconds: float) -> Result:
        """Read for ``seconds``: the LOGGERs that came (other messages go to unsolicited)."""
        return self._settle(f"listen {seconds:g} s", seconds)

    # ------------------------------------------------------------ expectations (al5d_fw.expect)

    def _expect_count(self) -> int:
        return len(self.received)

    def _expect_since(self, position: int) -> tuple[int, list[Decoded]]:
        self._pump(block=False)
        first = max(position, self.received.first)
        return first, self.received[first:]

    def _expect_wait(self, condition: Callable[[], bool], within: int) -> bool:
        deadline = time.monotonic() + within / CCLK_HZ
        while not condition():
            if time.monotonic() >= deadline:
                return False
            self._pump()
        return True

    def _expect_quiet(self, within: int) -> list[str]:
        def quiet() -> bool:
            return time.monotonic() - self._last_rx >= self.settle

        if self._expect_wait(quiet, within):
            return []
        return [f"bytes kept coming: the line was never quiet for {self.settle:g} s"]

    def _expect_where(self) -> str:
        return f"client {self.url}"

    # ------------------------------------------------------------ wire

    def send(self, message: Message) -> None:
        """Frame ``message`` with the profile and write it; it becomes the packet a SENDAGAIN
        from the board repeats (SENDAGAIN itself never does). ValueError if the profile
        refuses it (speed range, program length)."""
        data = frame(message, self.profile)
        if message.id is not MessageId.SENDAGAIN:
            self._last_frame = data
            self._resends = 0
        self._write(data)

    def _write(self, data: bytes) -> None:
        try:
            self._port.write(data)
        except (serial.SerialException, OSError) as error:
            raise self._port_error("write", error) from None
        self.bytes_sent += len(data)

    def _waiting(self) -> int:
        try:
            return self._port.in_waiting
        except (serial.SerialException, OSError) as error:
            raise self._port_error("read", error) from None

    def _read_chunk(self) -> bytes:
        waiting = self._waiting()
        try:
            return bytes(self._port.read(waiting or 1))
        except (serial.SerialException, OSError) as error:
            raise self._port_error("read", error) from None

    def _port_error(self, action: str, error: Exception) -> ClientPortError:
        """``URL: read failed: reason`` (or ``write``; pyserial's own ``read failed:`` not
        repeated), or the server's busy line if that is how the connection began."""
        if self._head is not None and self._head.startswith(BUSY_PREFIX):
            return self._busy()
        reason = str(error).removeprefix(f"{action} failed: ")
        return ClientPortError(f"{self.url}: {action} failed: {reason}")

    def _busy(self) -> ClientPortError:
        """The server is busy with another client: its line, and the port closed."""
        head = self._head or b""
        line = head.split(b"\n", 1)[0].decode("ascii", "replace").strip()
        self._head = None
        self.close()
        return ClientPortError(f"{self.url}: {line}")

    def _watch_start(self, data: bytes) -> None:
        """While the bytes received so far could be the server's busy line: raise it once
        complete (ClientPortError), or stop watching when they cannot be."""
        head = (self._head or b"") + data
        if not (head.startswith(BUSY_PREFIX) or BUSY_PREFIX.startswith(head)):
            self._head = None
            return
        self._head = head
        if head.startswith(BUSY_PREFIX) and b"\n" in head:
            raise self._busy()

    def _pump(self, block: bool = True) -> None:
        """Read what has arrived (waiting up to POLL_INTERVAL if ``block``) and handle it."""
        if not block and not self._waiting():
            return
        data = self._read_chunk()
        if data:
            self._last_rx = time.monotonic()
        if self._head is not None and data:
            self._watch_start(data)
        for decoded in self._receiver.feed_bytes(data):
            self._handle(decoded)

    def _handle(self, decoded: Decoded) -> None:
        """Every message into :attr:`received`; SENDAGAIN both ways, LOGGER into the log;
        the rest to the pending queue."""
        self.received.append(decoded)
        if isinstance(decoded, Rejection):
            self.rejections.append(decoded)
            if decoded.reason is RejectReason.CRC_MISMATCH and self._crc_answers < self.max_resends:
                self._crc_answers += 1
                self.send(Command(MessageId.SENDAGAIN))
            return
        self._crc_answers = 0
        if decoded.id is MessageId.SENDAGAIN:
            if self._last_frame and self._resends < self.max_resends:
                self._resends += 1
                self._write(self._last_frame)
            return
        if isinstance(decoded, Logger):
            self.log.append(decoded)
            if self.on_log is not None:
                self.on_log(decoded)
        elif isinstance(decoded, Pose):
            self.last_pose = decoded
        elif isinstance(decoded, Angles):
            self.last_angles = decoded
        self._pending.append(decoded)

    def _drain(self) -> None:
        """Before a command: what came unasked (already read or waiting) is set aside."""
        self._pump(block=False)
        while self._pending:
            message = self._pending.popleft()
            if not isinstance(message, Logger):
                self.unsolicited.append(message)

    def _incoming(self, deadline: float) -> Iterator[Message]:
        """Handled messages one by one until the wall-clock ``deadline`` passes."""
        while True:
            while self._pending:
                yield self._pending.popleft()
            if time.monotonic() >= deadline:
                return
            self._pump()

    def _send_only(self, message: Message) -> None:
        self._drain()
        self.send(message)

    def _request(self, message: Message, awaited: Awaited, stop_on_logger: bool = True) -> Result:
        """Send ``message`` and wait for the last of the ``awaited`` replies, keeping the
        ones before it that come first (a lost one cannot be asked for again: SENDAGAIN
        repeats only the board's last packet). A LOGGER ends the wait if ``stop_on_logger``
        (the board refused the target)."""
        self._drain()
        self.send(message)
        command = _label(message)
        got: list[Message] = []
        log: list[Logger] = []
        for incoming in self._incoming(time.monotonic() + self.timeout):
            if isinstance(incoming, Logger):
                log.append(incoming)
                if stop_on_logger:
                    break
            elif incoming.id in awaited[len(got) :]:
                got.append(incoming)
                if incoming.id is awaited[-1]:
                    break
            else:
                self.unsolicited.append(incoming)
        else:
            names = " then ".join(m.name for m in awaited if m not in {g.id for g in got})
            awaited_text = f"{names} or LOGGER" if stop_on_logger else names
            raise ClientTimeout(command, awaited_text, self.timeout, (*got, *log))
        return Result(command, tuple(got), tuple(log))

    def _send_and_settle(self, message: Message) -> Result:
        self._drain()
        self.send(message)
        return self._settle(_label(message), self.settle)

    def _settle(self, command: str, seconds: float) -> Result:
        log: list[Logger] = []
        for incoming in self._incoming(time.monotonic() + seconds):
            if isinstance(incoming, Logger):
                log.append(incoming)
            else:
                self.unsolicited.append(incoming)
        return Result(command, (), tuple(log))


def _open(url: str, timeout: float) -> _Port:
    """The port at 57600 8N1 (a write blocks at most ``timeout`` s where pyserial supports
    it: not over RFC 2217); ClientPortError naming the URL if it cannot be opened."""
    write_timeout = None if url.lower().startswith("rfc2217://") else timeout
    try:
        check_url(url)
        port = serial.serial_for_url(
            url, baudrate=BAUDRATE, timeout=POLL_INTERVAL, write_timeout=write_timeout
        )
    except (serial.SerialException, ValueError, OSError) as error:
        raise ClientPortError(f"cannot open {url}: {error}") from None
    return cast(_Port, port)


@dataclass(frozen=True)
class TaskRow:
    """One vTaskList line: name, state (R ready, B blocked, S suspended, D deleted),
    priority, stack high-water mark (words), task number."""

    name: str
    state: str
    priority: int
    stack: int
    number: int


def parse_task_list(text: str) -> tuple[TaskRow, ...]:
    """The rows of a TASKLIST text (tab-separated, CRLF lines); ValueError on a bad row."""
    rows = []
    for line in text.splitlines():
        if not line.strip():
            continue
        parts = [part for part in line.split("\t") if part]
        if len(parts) != 5 or not all(part.isdigit() for part in parts[2:]):
            raise ValueError(f"not a vTaskList row: {line!r}")
        rows.append(TaskRow(parts[0], parts[1], int(parts[2]), int(parts[3]), int(parts[4])))
    return tuple(rows)
