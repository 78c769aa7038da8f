"""What every endpoint (pty, TCP, RFC 2217, serial port) shares with the server.

- :class:`Inbox`: host bytes (with their wall arrival time) and notes from the endpoint
  threads to the thread that runs the board. Bounded: a reader blocks while
  :data:`INBOX_LIMIT` bytes wait, so a host that writes faster than the line is slowed by
  the operating system's flow control (TCP window, pty buffer), never by dropping bytes.
- :class:`Endpoint`: open, ``write`` (never blocks: what cannot be delivered is discarded
  and counted), close.
- :class:`OutputQueue`: a writer thread with a bounded buffer, for endpoints whose writes
  may block (sockets, serial ports).
- :class:`LineSettings`: a host's baud rate and framing (the board runs 57600 8N1).
"""

from __future__ import annotations

import threading
from abc import ABC, abstractmethod
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

from al5d_fw.link.pacing import WallClock, wall_clock

INBOX_LIMIT = 65_536
"""Host bytes waiting for the board before readers block (about 11 s at line rate)."""
OUTPUT_LIMIT = 16_384
"""Board bytes an endpoint's writer holds for a slow client before discarding (about 3 s)."""
POLL_S = 0.1
"""How often endpoint threads look at their stop flag, seconds."""


@dataclass(frozen=True)
class LineSettings:
    """A host's serial line settings: baud rate, data bits, parity (N, E, O, M, S), stop bits."""

    baudrate: int
    bytesize: int
    parity: str
    stopbits: float

    def __str__(self) -> str:
        stop = f"{self.stopbits:g}"
        return f"{self.baudrate} {self.bytesize}{self.parity}{stop}"


BOARD_LINE = LineSettings(57_600, 8, "N", 1)
"""What the firmware's UART3 runs: 57600 baud 8N1."""


@dataclass(frozen=True)
class Chunk:
    """Host bytes that arrived at wall time ``wall`` (seconds) through endpoint ``source``."""

    wall: float
    data: bytes
    source: str


@dataclass(frozen=True)
class Note:
    """A message for the log from endpoint ``source``; ``annotate``: also a trace annotation."""

    source: str
    text: str
    annotate: bool = False


@dataclass(frozen=True)
class LineChange:
    """Endpoint ``source`` saw its host apply ``settings``; on an endpoint with a session
    per client (RFC 2217), ``client`` names the client (``127.0.0.1:40522``) and
    ``session`` numbers its connection (1 for the first), so that each client's settings
    are judged afresh; a pty's line has one session, 0."""

    source: str
    settings: LineSettings
    client: str = ""
    session: int = 0


Control = Note | LineChange


class Inbox:
    """Host bytes and notes on their way to the board thread, in arrival order."""

    def __init__(self, limit: int = INBOX_LIMIT, clock: WallClock = wall_clock) -> None:
        self.limit = limit
        self.clock = clock
        self._cond = threading.Condition()
        self._chunks: deque[Chunk] = deque()
        self._controls: deque[Control] = deque()
        self._pending = 0
        self._closed = False
        self._woken = False

    def put_data(self, data: bytes, source: str) -> bool:
        """Queue host bytes, stamped now; blocks while the inbox is full. False once closed."""
        with self._cond:
            while self._pending >= self.limit and not self._closed:
                self._cond.wait(POLL_S)
            if self._closed:
                return False
            self._chunks.append(Chunk(self.clock(), data, source))
            self._pending += len(data)
            self._cond.notify_all()
            return True

    def put_control(self, control: Control) -> None:
        """Queue a note or a line-settings change."""
        with self._cond:
            self._controls.append(control)
            self._cond.notify_all()

    def note(self, source: str, text: str, annotate: bool = False) -> None:
        """Queue a :class:`Note`."""
        self.put_control(Note(source, text, annotate))

    def wake(self) -> None:
        """End the board thread's current :meth:`wait` early."""
        with self._cond:
            self._woken = True
            self._cond.notify_all()

    def close(self) -> None:
        """Refuse further data and release blocked readers."""
        with self._cond:
            self._closed = True
            self._cond.notify_all()

    def wait(self, timeout: float, want_data: bool) -> None:
        """Wait up to ``timeout`` seconds for a control, a wake-up or (``want_data``) data."""
        with self._cond:
            if not self._ready(want_data):
                self._cond.wait_for(lambda: self._ready(want_data), timeout)
            self._woken = False

    def _ready(self, want_data: bool) -> bool:
        return self._woken or bool(self._controls) or (want_data and bool(self._chunks))

    def take_controls(self) -> list[Control]:
        """Every queued control, oldest first."""
        with self._cond:
            controls = list(self._controls)
            self._controls.clear()
            return controls

    def take_chunk(self) -> Chunk | None:
        """The oldest queued chunk, or None."""
        with self._cond:
            if not self._chunks:
                return None
            chunk = self._chunks.popleft()
            self._pending -= len(chunk.data)
            self._cond.notify_all()
            return chunk


class Endpoint(ABC):
    """One way for a host to reach the board's UART. Threads of its own read the host and
    feed ``inbox``; the board thread calls :meth:`write`. ``bytes_in``/``bytes_out``: host
    and board bytes carried; ``discarded``: board bytes nobody could take."""

    kind = "endpoint"

    def __init__(self, inbox: Inbox) -> None:
        self.inbox = inbox
        self.bytes_in = 0
        self.bytes_out = 0
        self.discarded = 0
        self._closed = threading.Event()

    @abstractmethod
    def open(self) -> None:
        """Create the endpoint and start its threads (OSError or ServeError on failure)."""

    @abstractmethod
    def write(self, data: bytes) -> None:
        """Board bytes to the host now; never blocks."""

    @abstractmethod
    def close(self) -> None:
        """Stop the threads and release everything."""

    @abstractmethod
    def describe(self) -> str:
        """Where a host connects, one line."""

    @abstractmethod
    def option(self) -> str:
        """The command-line option that made this endpoint, for messages."""

    def exposure(self) -> str | None:
        """A warning when hosts beyond this machine can reach the endpoint, with no
        authentication (None: only this machine can)."""
        return None

    def dropped(self) -> int:
        """Board bytes discarded so far."""
        return self.discarded

    def report(self) -> str:
        """One summary line: where, host bytes in, board bytes out and discarded."""
        return (
            f"{self.describe()}: {self.bytes_in} bytes in, {self.bytes_out} out, "
            f"{self.dropped()} discarded{self.extra_report()}"
        )

    def extra_report(self) -> str:
        """What a kind of endpoint adds to :meth:`report` (``; ...``)."""
        return ""

    def feed(self, data: bytes) -> bool:
        """Host bytes to the board (blocks under backpressure); False once closing."""
        if not data:
            return True
        self.bytes_in += len(data)
        return self.inbox.put_data(data, self.kind)

    def note(self, text: str, annotate: bool = False) -> None:
        """A message for the log (and the trace when ``annotate``)."""
        self.inbox.note(self.kind, text, annotate)


def start_thread(target: Callable[[], None], name: str) -> threading.Thread:
    """A started daemon thread (a stuck host never keeps the process alive)."""
    thread = threading.Thread(target=target, name=name, daemon=True)
    thread.start()
    return thread


class OutputQueue:
    """Board bytes for one host connection, written by a thread of their own with ``send``
    (which may block). Above ``limit`` waiting bytes, new ones are discarded and counted.
    ``on_error(error)`` is called once when ``send`` raises; the queue then stops."""

    def __init__(
        self,
        send: Callable[[bytes], None],
        on_error: Callable[[OSError], None],
        name: str,
        limit: int = OUTPUT_LIMIT,
    ) -> None:
        self._send = send
        self._on_error = on_error
        self._limit = limit
        self._cond = threading.Condition()
        self._buffer = bytearray()
        self._stopped = False
        self.discarded = 0
        self._thread = start_thread(self._run, name)

    def push(self, data: bytes) -> None:
        """Queue ``data``; what exceeds the limit (or comes after a stop) is discarded."""
        with self._cond:
            room = 0 if self._stopped else max(0, self._limit - len(self._buffer))
            self._buffer += data[:room]
            self.discarded += max(0, len(data) - room)
            self._cond.notify_all()

    def clear(self) -> int:
        """Discard what waits (counted); returns how many bytes."""
        with self._cond:
            count = len(self._buffer)
            self._buffer.clear()
            self.discarded += count
            return count

    def stop(self) -> None:
        """Stop the writer thread; waiting bytes are discarded (counted)."""
        with self._cond:
            self._stopped = True
            self.discarded += len(self._buffer)
            self._buffer.clear()
            self._cond.notify_all()

    def join(self, timeout: float) -> None:
        """Wait for the writer thread after :meth:`stop`."""
        if self._thread is not threading.current_thread():
            self._thread.join(timeout)

    def _next(self) -> bytes | None:
        with self._cond:
            while not self._buffer and not self._stopped:
                self._cond.wait(POLL_S)
            if self._stopped:
                return None
            data = bytes(self._buffer)
            self._buffer.clear()
            return data

    def _run(self) -> None:
        while (data := self._next()) is not None:
            try:
                self._send(data)
            except OSError as error:
                self.stop()
                self._on_error(error)
                return
