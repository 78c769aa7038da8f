"""``al5d-fw serve``: the emulated board live, paced by the wall clock, behind real endpoints.

One thread owns the :class:`~al5d_fw.board.Board` (and the trace); each endpoint has threads
of its own that only move bytes (:mod:`al5d_fw.link.endpoint`). The board thread loops:

1. host bytes that arrived at wall time t enter the UART's RX line at virtual cycle
   ``pacer.cycle_at(t)`` (or now, if the board is already past it), in arrival order; the
   UART model puts them back to back at line rate. The cycle passed to ``Board.send`` is the
   one ``--record`` writes, so a replay feeds exactly the same bytes at the same cycles;
2. the board runs to the virtual time of the wall clock now (at most :data:`MAX_STEP_S` of
   wall time per step, so a late chunk of host bytes waits at most that long);
3. the bytes whose stop bit ended (``ByteSent``) go to every endpoint;
4. it sleeps until the wall time of the board's next activity (``Board.next_activity``: an
   event other than a tick that only counts, or the end of the running task's computation;
   at least :data:`MIN_WAIT_S`, at most :data:`MAX_WAIT_S`), or until host bytes or a note
   arrive. An idle board wakes for its timers (every 20 ms) and the LED, not every tick.

Lag: for each step, how late (wall seconds) the first activity it ran was; above
:data:`~al5d_fw.link.pacing.LAG_WARNING_S` a warning (once per episode). Virtual time then
catches up: the wall-clock mapping never moves.

Host bytes wait in the inbox (readers block: flow control to the host) while more than
:data:`HOST_BACKLOG` bytes are already on the RX line.

``--trace OUT`` is written as the session goes (:mod:`al5d_fw.link.live_trace`); ``--record``
at the stop, through a temporary file that is removed if writing fails. Either naming a
directory, or a file in a missing directory, is refused at the start.

``--view`` (:mod:`al5d_fw.view.live`, imported only then): the board thread polls the view
after each step (it publishes a snapshot about 30 times a second while the outputs change)
and wakes for the next publish slot; the page's web server runs in a thread of its own and
never touches the board.
"""

from __future__ import annotations

import dataclasses
import os
import re
import sys
import threading
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING, Self

from al5d_fw.board import CYCLES_PER_MS, Board, BoardEvent, BoardReset
from al5d_fw.errors import Al5dError
from al5d_fw.firmware.common_h import DEFAULT_CONFIG, FirmwareConfig
from al5d_fw.firmware.fixed_point import ConfigError
from al5d_fw.firmware.main import FirmwareStartError
from al5d_fw.health import HealthReport
from al5d_fw.link.endpoint import (
    BOARD_LINE,
    Control,
    Endpoint,
    Inbox,
    LineChange,
    LineSettings,
    Note,
)
from al5d_fw.link.live_trace import LiveTrace
from al5d_fw.link.pacing import LagMeter, LagReport, Pacer, check_speed
from al5d_fw.link.port import SerialPortEndpoint
from al5d_fw.link.rfc2217 import Rfc2217Endpoint
from al5d_fw.link.tcp import TcpEndpoint, format_address
from al5d_fw.mcu.clocking import CCLK_HZ
from al5d_fw.mcu.uart import ByteReceived, ByteSent
from al5d_fw.output_file import write_output
from al5d_fw.protocol import DEFAULT_PROFILE
from al5d_fw.scenario.record import record_raw_scenario
from al5d_fw.scenario.runner import session_header
from al5d_fw.trace import TraceRecorder
from al5d_fw.user_c.build import BuildError
from al5d_fw.user_c.runtime import UserCodeError

if TYPE_CHECKING:
    from al5d_fw.view.live import LiveView

MAX_WAIT_S = 0.05
"""Longest sleep of the board thread, seconds."""
MIN_WAIT_S = 0.0005
"""Shortest sleep of the board thread, seconds: events closer than this run together (at high
speed factors the thread would otherwise never sleep)."""
MAX_STEP_S = 0.005
"""Longest step of virtual time, in wall seconds at the current speed (at least 1 ms of
virtual time, at most :data:`MAX_STEP_CYCLES`)."""
MAX_STEP_CYCLES = 200 * CYCLES_PER_MS
"""Longest step of virtual time at high speed factors, cycles."""
HOST_BACKLOG = 1024
"""Host bytes on the RX line (not yet received) above which new ones wait (about 0.18 s)."""
DEFAULT_NAME = "serve"
"""The scenario name of a session's trace and recording when ``--record`` gives none."""
JOIN_S = 5.0

Log = Callable[[str], None]


class ServeError(Al5dError):
    """serve cannot start, or its board thread failed; ``exit_code`` is the command's exit
    status (2, or :data:`EXIT_USER_C` when the user's C failed)."""

    def __init__(self, message: str, exit_code: int = 2) -> None:
        super().__init__(message)
        self.exit_code = exit_code


EXIT_USER_C = 4
"""serve's exit status when the user's C failed (as ``al5d-fw run``'s)."""


@dataclass(frozen=True)
class ServeOptions:
    """What ``al5d-fw serve`` does (endpoints, pacing, outputs); see docs/serve.md."""

    pty: bool = True
    link: Path | None = None
    tcp: tuple[str, int] | None = None
    rfc2217: tuple[str, int] | None = None
    port: str | None = None
    speed: float = 1.0
    trace: Path | None = None
    verbose: bool = False
    record: Path | None = None
    config: FirmwareConfig = DEFAULT_CONFIG
    view: tuple[str, int] | None = None
    """The live view page's (host, port), port 0: any free one (docs/viewing.md)."""


@dataclass(frozen=True)
class ServeStats:
    """The session so far: virtual time (cycles) and wall seconds since the start, host bytes
    given to the UART, board bytes it sent, board bytes discarded per endpoint, host bytes
    lost to RX overrun, board resets, lag, how late host bytes entered the line (wall s, when
    it was idle), warnings given (each once, ``(N times)`` after one given more often: a
    line-settings warning once per client)."""

    cycle: int
    wall_seconds: float
    bytes_in: int
    bytes_out: int
    discarded: Mapping[str, int]
    overruns: int
    resets: int
    lag: LagReport
    input_late: float
    warnings: tuple[str, ...]


def _stderr_log(text: str) -> None:
    print(f"al5d-fw serve: {text}", file=sys.stderr, flush=True)


def scenario_name(record: Path | None) -> str:
    """The name of the session's scenario: the ``--record`` file's stem, made valid."""
    if record is None:
        return DEFAULT_NAME
    name = re.sub(r"[^A-Za-z0-9_.-]", "-", record.stem)[:64].lstrip("_.-")
    return name or DEFAULT_NAME


@dataclass
class HostLine:
    """What one endpoint's host did to its line in its current session (a new RFC 2217
    client starts a new one): the settings it applied last, those already warned about."""

    session: int
    settings: LineSettings = BOARD_LINE
    warned: set[LineSettings] = dataclasses.field(default_factory=set)


class Server:
    """The board behind the endpoints of ``options``; a context manager (start/stop).

    ``log`` receives notes and warnings as text lines (default: stderr). An endpoint that
    other machines can reach (:meth:`~al5d_fw.link.endpoint.Endpoint.exposure`) gets a
    warning at the start, which the summary repeats."""

    def __init__(self, options: ServeOptions, log: Log | None = None) -> None:
        self.options = options
        self.log = _stderr_log if log is None else log
        self.pty_path: str | None = None
        self.tcp_address: tuple[str, int] | None = None
        self.rfc2217_address: tuple[str, int] | None = None
        self.view_url: str | None = None
        self.name = scenario_name(options.record)
        self._inbox = Inbox()
        self._pacer = Pacer(check_speed(options.speed))
        self._lag = LagMeter()
        self._endpoints: list[Endpoint] = []
        self._view: LiveView | None = None
        self._stopping = threading.Event()
        self._board_lock = threading.Lock()
        self._ended = threading.Event()
        self._thread: threading.Thread | None = None
        self._error: BaseException | None = None
        self._writer: LiveTrace | None = None
        self._recorder: TraceRecorder | None = None
        self._board: Board | None = None
        self._chunks: list[tuple[int, bytes]] = []
        self._out = bytearray()
        self._host_lines: dict[str, HostLine] = {}
        self._warnings: dict[str, int] = {}
        step = self._pacer.cycles(MAX_STEP_S)
        self._max_step = min(MAX_STEP_CYCLES, max(CYCLES_PER_MS, step))
        self._started_wall = 0.0
        self._stopped_wall: float | None = None
        self.bytes_in = 0
        self.bytes_out = 0
        self.overruns = 0
        self.resets = 0
        self.input_late = 0.0

    # ------------------------------------------------------------ life cycle

    def __enter__(self) -> Self:
        self.start()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.stop()

    def start(self) -> None:
        """Open the endpoints, boot the board (the trace starts), start the board thread;
        ServeError on failure, with nothing left behind (no trace file, no link)."""
        if self._board is not None:
            raise ServeError("already started")
        view = self._make_view()
        endpoints = self._make_endpoints()
        self._check_outputs()
        for endpoint in endpoints:
            try:
                endpoint.open()
            except OSError as error:
                self._close_endpoints()
                raise ServeError(_os_text(endpoint.option(), error)) from error
            self._endpoints.append(endpoint)
        if view is not None:
            try:
                view.open()
            except OSError as error:
                self._close_endpoints()
                assert self.options.view is not None
                label = f"--view {format_address(self.options.view)}"
                raise ServeError(_os_text(label, error)) from error
            self._view = view
        try:
            self._board = self._boot()
        except OSError as error:
            self._close_endpoints()
            raise ServeError(_os_text(f"--trace {self.options.trace}", error)) from error
        except ServeError:
            self._close_endpoints()
            raise
        self._addresses()
        self._start_view()
        outlets: list[Endpoint | LiveView] = [*self._endpoints]
        if self._view is not None:
            outlets.append(self._view)
        for outlet in outlets:
            if (exposure := outlet.exposure()) is not None:
                self._warn(exposure)
        settings = dataclasses.replace(self.options.config, math=DEFAULT_CONFIG.math)
        if self.options.record is not None and settings != DEFAULT_CONFIG:
            self._warn("the recording replays with the default firmware settings")
        self._started_wall = self._pacer.now()
        self._thread = threading.Thread(target=self._run, name="serve board", daemon=True)
        self._thread.start()

    def _make_view(self) -> LiveView | None:
        """The live view of ``--view`` (ServeError without Starlette and uvicorn)."""
        if self.options.view is None:
            return None
        from al5d_fw.view import ViewUnavailableError
        from al5d_fw.view.live import LiveView

        try:
            return LiveView(self.options.view)
        except ViewUnavailableError as error:
            raise ServeError(str(error)) from None

    def _start_view(self) -> None:
        """Serve the page; if that fails, undo the start (ServeError)."""
        if self._view is None:
            return
        from al5d_fw.view.server import ViewServerError

        try:
            self._view.start()
        except ViewServerError as error:
            self._close_endpoints()
            if self._board is not None:
                self._board.close()
            self._close_trace(error)
            raise ServeError(str(error)) from error
        self.view_url = self._view.url

    def _make_endpoints(self) -> list[Endpoint]:
        options, inbox = self.options, self._inbox
        endpoints: list[Endpoint] = []
        if options.pty:
            endpoints.append(_pty_endpoint(inbox, options.link))
        if options.port is not None:
            endpoints.append(SerialPortEndpoint(inbox, options.port))
        if options.tcp is not None:
            endpoints.append(TcpEndpoint(inbox, options.tcp))
        if options.rfc2217 is not None:
            endpoints.append(Rfc2217Endpoint(inbox, options.rfc2217))
        if not endpoints:
            raise ServeError("no endpoint: give a pty, --port, --tcp or --rfc2217")
        return endpoints

    def _check_outputs(self) -> None:
        """``--trace`` and ``--record`` must name files in existing directories."""
        outputs = {"--trace": self.options.trace, "--record": self.options.record}
        for option, path in outputs.items():
            if path is None:
                continue
            if path.is_dir():
                raise ServeError(f"{option} {path}: is a directory (give a file name)")
            if not path.resolve().parent.is_dir():
                raise ServeError(f"{option} {path}: no such directory {path.parent}")
        trace, record = outputs.values()
        if trace is not None and record is not None and trace.resolve() == record.resolve():
            raise ServeError(f"--trace and --record name the same file {trace}")

    def _boot(self) -> Board:
        options = self.options
        recorder = None
        if options.trace is not None:
            header = session_header(self.name, options.config, DEFAULT_PROFILE, options.verbose)
            self._writer = LiveTrace(options.trace, header, self._pacer.now)
            recorder = TraceRecorder(self._writer.write, options.verbose, DEFAULT_PROFILE)
        try:
            board = Board(
                DEFAULT_PROFILE,
                options.config,
                trace=None if recorder is None else recorder.kernel_sink,
            )
        except FirmwareStartError as error:
            self._close_trace(error)
            raise ServeError(f"the firmware does not start: {error}") from error
        except (BuildError, ConfigError) as error:
            self._close_trace(error)
            raise ServeError(getattr(error, "summary", None) or str(error)) from error
        except UserCodeError as error:
            self._close_trace(error)
            raise ServeError(str(error), EXIT_USER_C) from error
        if recorder is not None:
            recorder.attach(board)
        self._recorder = recorder
        board.subscribe(self._board_event)
        if self._view is not None:
            self._view.attach(board)
        return board

    def _addresses(self) -> None:
        for endpoint in self._endpoints:
            if isinstance(endpoint, Rfc2217Endpoint):
                self.rfc2217_address = endpoint.address
            elif isinstance(endpoint, TcpEndpoint):
                self.tcp_address = endpoint.address
            elif endpoint.kind == "pty":
                self.pty_path = getattr(endpoint, "path", None)

    def endpoints(self) -> list[str]:
        """Where hosts connect, one line each (``pty /dev/pts/4``, ``tcp 127.0.0.1:5000``),
        then the view page's address (``view http://127.0.0.1:8123/``)."""
        lines = [endpoint.describe() for endpoint in self._endpoints]
        if self._view is not None:
            lines.append(self._view.describe())
        return lines

    @property
    def running(self) -> bool:
        """The board thread is running."""
        return self._thread is not None and not self._ended.is_set()

    def wait(self, timeout: float) -> bool:
        """Wait up to ``timeout`` s for the board thread to end (an error); True if it has."""
        return self._ended.wait(timeout)

    def stop(self) -> None:
        """Stop the board at the virtual time of now, close the endpoints (the link goes),
        close the trace and write the recording. ServeError if the board thread failed or
        an output could not be written (both are still attempted)."""
        if self._thread is None or self._stopped_wall is not None:
            return
        self._stopping.set()
        self._inbox.wake()
        self._thread.join(JOIN_S)
        self._stopped_wall = self._pacer.now()
        self._inbox.close()
        self._close_endpoints()
        if self._board is not None:
            self._board.close()
        problems: list[str] = []
        user_c = self._error if isinstance(self._error, UserCodeError) else None
        try:
            self._close_trace(user_c)
        except OSError as error:
            problems.append(_os_text(f"--trace {self.options.trace}", error))
        if self._error is None or user_c is not None:
            try:
                self._write_record()
            except OSError as error:
                problems.append(_os_text(f"--record {self.options.record}", error))
        if user_c is not None:
            kept = (
                f"; the recording {self.options.record} replays it" if self.options.record else ""
            )
            raise ServeError(f"{user_c} (no trace kept{kept})", EXIT_USER_C) from user_c
        if self._error is not None:
            raise ServeError(f"the board thread failed: {self._error!r}") from self._error
        if problems:
            raise ServeError("; ".join(problems))

    def _close_endpoints(self) -> None:
        """Close the endpoints and the view page (its streams end, its port is freed)."""
        for endpoint in self._endpoints:
            endpoint.close()
        if self._view is not None:
            self._view.close()

    def _close_trace(self, failure: BaseException | None = None) -> None:
        """Close the trace: written in full, or (a ``failure``: at the start, or the user's
        C) not at all."""
        writer, self._writer = self._writer, None
        if writer is None:
            return
        if failure is None:
            writer.close()
        else:
            writer.abort()

    def _write_record(self) -> None:
        """The session as a scenario; after a failure of the user's C it ends one cycle
        past the failed call, so that its replay makes that call too."""
        record, board = self.options.record, self._board
        if record is None or board is None:
            return
        description = f"recorded live by al5d-fw serve at speed {self.options.speed:g}"
        end = board.now + (1 if isinstance(self._error, UserCodeError) else 0)
        math = self.options.config.math
        text = record_raw_scenario(self.name, self._chunks, end, description, math)
        write_output(record, text)  # whole or not at all, no temporary file left

    # ------------------------------------------------------------ the board thread

    def _run(self) -> None:
        try:
            board = self._board
            assert board is not None
            self._pacer.start(board.now)
            while not self._stopping.is_set():
                if self._step(board):
                    self._sleep(board)
            self._step(board)
        except UserCodeError as error:
            self._error = error
            self.log(f"error: {error}")
        except BaseException as error:
            self._error = error
            self.log(f"error: the board thread failed: {error!r}")
        finally:
            self._ended.set()

    def _step(self, board: Board) -> bool:
        """One step, holding the board's lock; whether the board caught up with the wall
        clock (then it sleeps)."""
        with self._board_lock:
            return self._step_locked(board)

    def _step_locked(self, board: Board) -> bool:
        pacer = self._pacer
        self._controls(board)
        due = board.next_activity()
        self._inputs(board)
        target = max(board.now, pacer.cycle_at(pacer.now()))
        step_to = min(target, board.now + self._max_step)
        if step_to > board.now:
            board.run_until(step_to)
        self._flush()
        if self._writer is not None:
            self._writer.tick()
        late = None if due is None or due >= step_to else pacer.now() - pacer.wall_at(due)
        if late is not None and self._lag.observe(late):
            self._lag_warning(board, late)
        if self._view is not None:
            self._view.poll(board, pacer.now())
        return step_to >= target

    def _sleep(self, board: Board) -> None:
        pacer = self._pacer
        due = board.next_activity()
        timeout = MAX_WAIT_S if due is None else pacer.wall_at(due + 1) - pacer.now()
        if self._view is not None:
            timeout = min(timeout, self._view.wake_in(pacer.now()))
        timeout = min(MAX_WAIT_S, max(MIN_WAIT_S, timeout))
        self._inbox.wait(timeout, want_data=self._can_take(board))

    def _can_take(self, board: Board) -> bool:
        return board.host_backlog() < HOST_BACKLOG

    def _inputs(self, board: Board) -> None:
        """Host bytes into the UART at the cycles of their arrival, recorded as sent."""
        pacer = self._pacer
        while self._can_take(board) and (chunk := self._inbox.take_chunk()) is not None:
            cycle = pacer.cycle_at(chunk.wall)
            if cycle > board.now:
                board.run_until(cycle)
                self._flush()
            elif board.host_backlog() == 0:
                late = (board.now - cycle) / (CCLK_HZ * pacer.speed)
                self.input_late = max(self.input_late, late)
            cycle = board.now
            board.send(chunk.data, at=cycle)
            self.bytes_in += len(chunk.data)
            if self.options.record is not None:
                self._chunks.append((cycle, chunk.data))

    def _flush(self) -> None:
        if not self._out:
            return
        data = bytes(self._out)
        self._out.clear()
        self.bytes_out += len(data)
        for endpoint in self._endpoints:
            endpoint.write(data)

    def _board_event(self, event: BoardEvent) -> None:
        if isinstance(event, ByteSent):
            self._out.append(event.byte)
        elif isinstance(event, ByteReceived) and event.overrun:
            self.overruns += 1
        elif isinstance(event, BoardReset):
            self.resets += 1

    def _controls(self, board: Board) -> None:
        for control in self._inbox.take_controls():
            self._control(board, control)

    def _control(self, board: Board, control: Control) -> None:
        if isinstance(control, Note):
            self.log(f"{control.source}: {control.text}")
            if control.annotate:
                self._annotate(board, f"{control.source}: {control.text}")
            return
        self._line_change(board, control)

    def _line_change(self, board: Board, change: LineChange) -> None:
        """Annotate a host's new line settings; warn once per setting other than 57600 8N1
        and per client (a new session of the endpoint starts afresh, so every client that
        sets a wrong baud rate is told). The summary lists each warning once, with a count."""
        source, settings = change.source, change.settings
        host = self._host_lines.get(source)
        if host is None or host.session != change.session:
            host = self._host_lines[source] = HostLine(change.session)
        who = f"{source}: client {change.client}" if change.client else source
        self._annotate(board, f"{who}: host line settings {settings}")
        previous, host.settings = host.settings, settings
        if settings == BOARD_LINE and previous != BOARD_LINE:
            self.log(f"{who}: the host set the line back to {settings}")
        if settings == BOARD_LINE or settings in host.warned:
            return
        host.warned.add(settings)
        problem = (
            f"the host set the line to {settings}, but the board's UART runs {BOARD_LINE}: a "
            "real board would receive garbage (bytes are passed on unchanged)"
        )
        self._warn(f"{who}: {problem}", summary=f"{source}: {problem}")

    def _lag_warning(self, board: Board, late: float) -> None:
        self._warn(
            f"lag: the emulator ran {late * 1000:.1f} ms behind the wall clock (virtual time "
            f"{board.now / CCLK_HZ:.3f} s, speed {self._pacer.speed:g}); it catches up"
        )
        self._annotate(board, f"lag above {self._lag.threshold * 1000:g} ms")

    def _warn(self, text: str, summary: str | None = None) -> None:
        """Log ``text`` as a warning; the summary lists ``summary`` (default: the same
        text) once, with the number of times it was given."""
        key = text if summary is None else summary
        self._warnings[key] = self._warnings.get(key, 0) + 1
        self.log(f"warning: {text}")

    def _annotate(self, board: Board, text: str) -> None:
        if self._recorder is not None:
            self._recorder.host_action(board.now, text)

    # ------------------------------------------------------------ reports

    def health_report(self) -> HealthReport:
        """The board's health monitors now (taken between two steps of the board thread);
        ServeError before the start."""
        if self._board is None:
            raise ServeError("not started")
        with self._board_lock:
            return self._board.health_report()

    def stats(self) -> ServeStats:
        """The figures of the session so far."""
        board = self._board
        end = self._pacer.now() if self._stopped_wall is None else self._stopped_wall
        return ServeStats(
            cycle=0 if board is None else board.now,
            wall_seconds=max(0.0, end - self._started_wall) if self._thread else 0.0,
            bytes_in=self.bytes_in,
            bytes_out=self.bytes_out,
            discarded={endpoint.kind: endpoint.dropped() for endpoint in self._endpoints},
            overruns=self.overruns,
            resets=self.resets,
            lag=self._lag.report(),
            input_late=self.input_late,
            warnings=tuple(
                text if count == 1 else f"{text} ({count} times)"
                for text, count in self._warnings.items()
            ),
        )

    def summary(self) -> str:
        """Virtual and wall time, bytes both ways, lag, resets, one line per endpoint (bytes
        in, out, discarded), warnings, the health monitors' report (text lines; called once
        the board thread has stopped, or it reads a board that is running)."""
        stats = self.stats()
        lag = stats.lag
        lines = [
            f"virtual time {stats.cycle / CCLK_HZ:.3f} s in {stats.wall_seconds:.3f} s of wall "
            f"time (speed {self.options.speed:g})",
            f"host -> board: {stats.bytes_in} bytes ({stats.overruns} lost to RX overrun)",
            f"board -> host: {stats.bytes_out} bytes",
            f"lag behind the wall clock: worst {lag.worst * 1000:.2f} ms, mean "
            f"{lag.mean * 1000:.3f} ms over {lag.samples} steps; {lag.episodes} episodes above "
            f"{lag.threshold * 1000:g} ms",
            f"host bytes entered the line up to {stats.input_late * 1000:.2f} ms late",
            f"board resets: {stats.resets}",
        ]
        lines += [endpoint.report() for endpoint in self._endpoints]
        if self._view is not None:
            lines.append(self._view.report())
        lines += [f"warning: {text}" for text in stats.warnings]
        if self._board is not None:
            lines += self._board.health_report().lines()
        return "\n".join(lines)


def _os_text(label: str, error: OSError) -> str:
    """``label: reason`` for an OSError (its strerror when it has one)."""
    if error.strerror and error.errno is not None:
        return f"{label}: {error.strerror}"
    return f"{label}: {error}"


def _pty_endpoint(inbox: Inbox, link: Path | None) -> Endpoint:
    """The pty endpoint, imported only here (POSIX only: termios, tty)."""
    problem = "pseudo-terminals need POSIX: use --port, --tcp or --rfc2217"
    if os.name != "posix":
        raise ServeError(problem)
    try:
        from al5d_fw.link.pty import PtyEndpoint
    except ImportError as error:
        raise ServeError(f"{problem} ({error})") from None

    return PtyEndpoint(inbox, link)
