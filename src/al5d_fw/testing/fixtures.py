"""What the plugin's fixtures build: a board (recording its trace when asked), a served board.

Nothing here imports pytest: the plugin (:mod:`al5d_fw.testing.plugin`) turns the
:class:`~al5d_fw.errors.Al5dError` raised here into test failures.

- :class:`BoardOptions`: the ``@pytest.mark.al5d(...)`` options, checked
  (:func:`board_options`).
- :func:`open_board`: a fresh Board of those options, started (run until idle after the
  start-up: its XYZABG and ANGLES came and the expectations' cursor is past them), recording
  its trace to a file when given one.
- :class:`Served`: a board behind ``serve`` (:class:`~al5d_fw.link.server.Server`, in this
  process) on a free loopback TCP port and, where POSIX, on a pty with a link in a folder.
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import time
from collections.abc import Collection, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path

from al5d_fw.board import Board, ms
from al5d_fw.errors import Al5dError
from al5d_fw.expect import check_health
from al5d_fw.firmware.common_h import DEFAULT_CONFIG, FirmwareConfig
from al5d_fw.firmware.fixed_point import KinematicsConfig, parse_config
from al5d_fw.health import DEFAULT_LIMITS, HealthReport, Limits, parse_fail_on
from al5d_fw.link.server import ServeOptions, Server
from al5d_fw.protocol import DEFAULT_PROFILE, WireProfile
from al5d_fw.scenario.runner import session_header
from al5d_fw.trace import TraceRecorder, TraceWriter

START_UP = ms(1000)
"""How long a started board may take to settle after the start-up (virtual time)."""
SERVE_START_S = 10.0
"""Wall seconds a served board may take to pass its start-up."""
SERVE_SETTLED = ms(50)
"""Virtual time by which a served board's start-up replies have gone (it is idle at 40 ms)."""
LINK_NAME = "ttyAL5D"
"""The pty link's name in the served board's folder."""


class FixtureError(Al5dError):
    """A fixture cannot be built as asked (bad marker option, a board that does not start)."""


@dataclass(frozen=True)
class BoardOptions:
    """The marker's options: firmware ``config``, wire ``profile``, health ``limits``;
    ``started``: the board has run its start-up; ``verbose``: the recorded trace has the
    kernel events; ``speed``: the served board's pace (1.0: real time)."""

    config: FirmwareConfig = DEFAULT_CONFIG
    profile: WireProfile = DEFAULT_PROFILE
    limits: Limits = DEFAULT_LIMITS
    started: bool = True
    verbose: bool = False
    speed: float = 1.0


OPTION_NAMES = tuple(field.name for field in dataclasses.fields(BoardOptions))


def _config(value: object, base_dir: Path) -> FirmwareConfig:
    """A FirmwareConfig, a KinematicsConfig, or a spec string (paths from ``base_dir``)."""
    if isinstance(value, FirmwareConfig):
        return value
    if isinstance(value, str):
        value = parse_config(value, base_dir)
    if isinstance(value, KinematicsConfig):
        return dataclasses.replace(DEFAULT_CONFIG, math=value)
    raise FixtureError(
        "config= takes a spec string (as --config), a KinematicsConfig or a FirmwareConfig, "
        f"not {type(value).__name__}"
    )


def _limits(value: object) -> Limits:
    """A Limits, or thresholds as ``--fail-on`` writes them (``"starvation=50ms"``)."""
    if isinstance(value, Limits):
        return value
    if isinstance(value, str | Mapping):
        thresholds = parse_fail_on(value) if isinstance(value, str) else dict(value)
        return DEFAULT_LIMITS.overridden(thresholds)
    raise FixtureError(f"limits= takes a Limits or a text such as 'starvation=50ms', not {value!r}")


def _profile(value: object) -> WireProfile:
    if not isinstance(value, WireProfile):
        raise FixtureError(f"profile= takes a WireProfile, not {type(value).__name__}")
    return value


def _flag(name: str, value: object) -> bool:
    if not isinstance(value, bool):
        raise FixtureError(f"{name}= takes True or False, not {value!r}")
    return value


def _speed(value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not value > 0:
        raise FixtureError(f"speed= takes a positive number (1.0: real time), not {value!r}")
    return float(value)


def board_options(given: Mapping[str, object], base_dir: Path) -> BoardOptions:
    """The options of a marker's keywords; FixtureError naming a bad one (Al5dErrors of a
    config spec, a health spec pass through)."""
    unknown = sorted(set(given) - set(OPTION_NAMES))
    if unknown:
        raise FixtureError(
            f"@pytest.mark.al5d: unknown option {', '.join(unknown)} "
            f"(options: {', '.join(OPTION_NAMES)})"
        )
    default = BoardOptions()
    return BoardOptions(
        config=_config(given["config"], base_dir) if "config" in given else default.config,
        profile=_profile(given["profile"]) if "profile" in given else default.profile,
        limits=_limits(given["limits"]) if "limits" in given else default.limits,
        started=_flag("started", given.get("started", default.started)),
        verbose=_flag("verbose", given.get("verbose", default.verbose)),
        speed=_speed(given.get("speed", default.speed)),
    )


@contextlib.contextmanager
def open_board(
    options: BoardOptions, name: str, trace: Path | None = None
) -> Iterator[tuple[Board, TraceWriter | None]]:
    """A fresh board (closed afterwards: its user C child process ends) and, with a
    ``trace`` path, the writer recording it there (the trace named ``name``)."""
    header = session_header(name, options.config, options.profile, options.verbose)
    with contextlib.ExitStack() as stack:
        writer = None
        recorder = None
        if trace is not None:
            writer = stack.enter_context(TraceWriter(trace, header, in_place=True))
            recorder = TraceRecorder(writer.write, options.verbose, options.profile)
        board = Board(
            profile=options.profile,
            config=options.config,
            trace=None if recorder is None else recorder.kernel_sink,
            health_limits=options.limits,
        )
        stack.enter_context(board)
        if recorder is not None:
            recorder.attach(board)
        if options.started:
            _start(board)
        yield board, writer


def _start(board: Board) -> None:
    """Run the start-up until idle; the expectations' cursor past its replies."""
    if not board.run_until_idle(START_UP):
        busy = "; ".join(board.busy())
        raise FixtureError(f"the board is not idle {START_UP // ms(1)} ms after power-on: {busy}")
    board.mark()


class Served:
    """A board behind serve: ``tcp_url`` (``socket://127.0.0.1:PORT``), ``pty_url`` (the
    link's path, POSIX only, else None), ``urls`` (both), ``log`` (serve's notes and
    warnings), ``server``. A context manager: :meth:`stop` at the end."""

    def __init__(self, options: BoardOptions, folder: Path) -> None:
        self.log: list[str] = []
        link = folder / LINK_NAME if os.name == "posix" else None
        serve = ServeOptions(
            pty=link is not None,
            link=link,
            tcp=("127.0.0.1", 0),
            speed=options.speed,
            config=options.config,
        )
        self.server = Server(serve, log=self.log.append)
        self.server.start()
        try:
            self._wait_start_up()
        except BaseException:
            self.server.stop()
            raise
        address = self.server.tcp_address
        assert address is not None
        self.tcp_url = f"socket://{address[0]}:{address[1]}"
        self.pty_url = None if link is None else str(link)
        self.urls = tuple(url for url in (self.tcp_url, self.pty_url) if url is not None)

    def _wait_start_up(self) -> None:
        """Until the board's start-up replies have gone (an endpoint that opens later does
        not see them); FixtureError if the board thread fails first (the caller stops)."""
        deadline = time.monotonic() + SERVE_START_S
        while self.server.stats().cycle < SERVE_SETTLED:
            if not self.server.running or time.monotonic() > deadline:
                raise FixtureError(f"serve did not pass its start-up: {'; '.join(self.log)}")
            time.sleep(0.005)

    def __enter__(self) -> Served:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def stop(self) -> None:
        """Stop serve: the board thread, the endpoints, the pty link (idempotent);
        ServeError if the board thread had failed."""
        self.server.stop()

    def health_report(self) -> HealthReport:
        """The served board's health monitors now."""
        return self.server.health_report()

    def expect_healthy(self, allow: Collection[str] = ()) -> HealthReport:
        """No health limit crossed so far, but by the monitors in ``allow``."""
        __tracebackhide__ = True  # pytest shows the test's line, not this one
        return check_health(self.health_report(), f"served board at {self.tcp_url}", allow)
