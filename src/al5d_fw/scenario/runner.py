"""Replay a :class:`Scenario` on a fresh board in virtual time, recording its trace.

:func:`run_scenario` builds ``Board(config=..., profile=..., trace=recorder.kernel_sink)``,
attaches a :class:`~al5d_fw.trace.TraceRecorder`, applies each action at its time (with a
``host`` annotation), runs to the end time and returns a :class:`RunSummary`. Nothing here
reads the wall clock: the trace depends on the scenario only.
"""

from __future__ import annotations

import contextlib
import dataclasses
import errno
import os
import sys
from collections import Counter
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

from al5d_fw import __version__
from al5d_fw.board import CYCLES_PER_MS, Board, BoardEvent, BoardObserver, Reply
from al5d_fw.firmware.common_h import DEFAULT_CONFIG, FirmwareConfig
from al5d_fw.firmware.kinematic import Kinematics
from al5d_fw.firmware.main import FirmwareStartError
from al5d_fw.health import DEFAULT_LIMITS, Crossing, HealthReport, Limits
from al5d_fw.protocol import MessageId, Rejection, WireProfile
from al5d_fw.protocol.profile import UNSCALED
from al5d_fw.scenario.format import (
    Action,
    Condition,
    ResetPin,
    Scenario,
    ScenarioError,
    Send,
    Until,
    Wait,
    describe_cycle,
    minimum_duration,
)
from al5d_fw.trace import TraceEvent, TraceHeader, TraceRecorder, TraceWriter

SLICE_CYCLES = 100 * CYCLES_PER_MS
"""The board runs at most this long between progress updates (the trace does not depend on
it: a test runs the same scenario in other slices)."""


@dataclass(frozen=True)
class RunSummary:
    """What a run did: virtual time (CPU cycles), trace events by kind, board replies by
    name (``bad`` for a packet the host could not decode), resets, the trace written, the
    health monitors' report and the monitors that fail the run (``fail_on``)."""

    scenario: str
    end_cycle: int
    events: Mapping[str, int]
    replies: Mapping[str, int]
    resets: int
    trace_path: Path | None
    health: HealthReport
    fail_on: frozenset[str] = frozenset()

    def failures(self) -> list[Crossing]:
        """The limits crossed by the monitors in ``fail_on`` (the run failed if any)."""
        return self.health.failures(self.fail_on)

    def lines(self) -> list[str]:
        """The summary as text lines."""
        events = sum(self.events.values())
        out = [
            f"scenario {self.scenario}: {self.end_cycle / CYCLES_PER_MS:.3f} ms of virtual time "
            f"({self.end_cycle} cycles)",
            f"events: {events} ({_counts(self.events)})",
            f"replies: {sum(self.replies.values())} ({_counts(self.replies)})",
            f"resets: {self.resets}",
        ]
        if self.trace_path is not None:
            out.append(f"trace: {self.trace_path}")
        out.extend(self.health.lines())
        return out


def _counts(counts: Mapping[str, int]) -> str:
    return ", ".join(f"{name} {count}" for name, count in sorted(counts.items())) or "none"


def wire_text(profile: WireProfile) -> str:
    """A one-line description of a wire profile, for the trace header (field scales only
    when they are not all 1)."""
    text = (
        f"wire {profile.byteorder}-endian {profile.crc.name} crc-{profile.crc_byteorder} "
        f"buffer {profile.max_packet_length} commands<={profile.max_commands} "
        f"speed {profile.speed_min}..{profile.speed_max}"
    )
    if profile.scales == UNSCALED:
        return text
    scales = profile.scales
    return (
        f"{text} scales length={scales.length} angle={scales.angle} "
        f"speed={scales.speed} delay={scales.delay}"
    )


def config_text(config: FirmwareConfig) -> str:
    """The firmware settings that differ from the defaults (the fixed-point configuration
    aside: the header's ``fixmath`` line names it), as
    ``name=value`` (``name=custom`` for a non-integer); empty when none do."""
    changed = []
    for field in dataclasses.fields(FirmwareConfig):
        value = getattr(config, field.name)
        if field.name == "math" or value == getattr(DEFAULT_CONFIG, field.name):
            continue
        shown = value if isinstance(value, int) else "custom"
        changed.append(f"{field.name}={shown}")
    return " ".join(changed)


def trace_header(scenario: Scenario, verbose: bool) -> TraceHeader:
    """The header of a scenario's trace: firmware version, wire profile and settings, the
    fixed-point configuration (KinematicsConfig.describe: files with their SHA-256)."""
    return session_header(scenario.name, scenario.config, scenario.profile, verbose)


def session_header(
    name: str, config: FirmwareConfig, profile: WireProfile, verbose: bool
) -> TraceHeader:
    """The header of a trace named ``name`` of a board with ``config`` and ``profile``: that
    of a scenario (:func:`trace_header`), also for a session recorded live (serve, a test's
    board)."""
    settings = config_text(config)
    firmware = f"al5d-fw {__version__}; {wire_text(profile)}"
    if settings:
        firmware += f"; config {settings}"
    return TraceHeader(
        firmware=firmware,
        fixmath=config.math.describe(),
        scenario=name,
        verbose=verbose,
    )


def planned_end(scenario: Scenario) -> int:
    """The end cycle if every ``until`` held at once (the real end may be later)."""
    cursor = 0
    for action in scenario.actions:
        cursor = action.start(cursor) + minimum_duration(action.step)
    return cursor + scenario.end_after if scenario.end_at is None else scenario.end_at


def condition_check(condition: Condition, board: Board) -> Callable[[], bool]:
    """Whether ``condition`` holds on ``board``, replies counted from now on: chosen once
    per ``until``, called every ms where something happened."""
    if condition.kind == "idle":
        return board.idle
    if condition.kind == "led":
        return lambda: board.led() == condition.on
    if condition.kind == "pwm":
        return board.outputs_enabled if condition.on else lambda: board.pwm.enabled_mask() == 0
    before = len(board.replies)
    if condition.kind == "replies":
        return lambda: len(board.replies) - before >= condition.count
    return _reply_came(board, condition.reply)


def _reply_came(board: Board, reply: MessageId | None) -> Callable[[], bool]:
    """Whether a ``reply`` came from now on: each call reads only the replies after those
    the last one read (the board keeps only the latest)."""
    cursor = len(board.replies)
    came = False

    def check() -> bool:
        nonlocal cursor, came
        if not came:
            came = any(
                not isinstance(r.message, Rejection) and r.message.id is reply
                for r in board.replies[cursor:]
            )
            cursor = len(board.replies)
        return came

    return check


class ProgressBar(Protocol):
    """What the runner needs of a tqdm bar (ms of virtual time)."""

    total: float | None
    n: float

    def update(self, n: float = 1) -> bool | None: ...


class _NoBar:
    """The bar when none is shown (tqdm is then not even imported)."""

    def __init__(self, total: int) -> None:
        self.total: float | None = total
        self.n: float = 0

    def update(self, n: float = 1) -> bool | None:
        self.n += n
        return None


@contextlib.contextmanager
def _progress(scenario: Scenario, show: bool) -> Iterator[ProgressBar]:
    """A tqdm bar over virtual time on stderr if ``show``, else a silent counter."""
    total = planned_end(scenario) // CYCLES_PER_MS
    if not show:
        yield _NoBar(total)
        return
    from tqdm import tqdm

    with tqdm(total=total, unit="ms", desc=scenario.name, file=sys.stderr, leave=False) as bar:
        yield bar


class _Player:
    """Applies the actions of one scenario to one board, advancing the progress bar."""

    def __init__(
        self,
        scenario: Scenario,
        board: Board,
        recorder: TraceRecorder,
        bar: ProgressBar,
        slice_cycles: int,
    ) -> None:
        self.scenario = scenario
        self.board = board
        self.recorder = recorder
        self.bar = bar
        self.slice = slice_cycles
        self.cursor = board.now

    def error(self, line: int, reason: str) -> ScenarioError:
        return ScenarioError(self.scenario.source, line, reason)

    def advance(self, target: int) -> None:
        """Run the board until cycle ``target``, in slices, updating the bar."""
        board = self.board
        while board.now < target:
            board.run_until(min(target, board.now + self.slice))
            shown = board.now // CYCLES_PER_MS
            if self.bar.total is not None and shown > self.bar.total:
                self.bar.total = shown
            self.bar.update(shown - self.bar.n)

    def play(self) -> int:
        """Every action, then the end time; the end cycle."""
        for action in self.scenario.actions:
            self.perform(action)
        scenario = self.scenario
        end = self.cursor + scenario.end_after if scenario.end_at is None else scenario.end_at
        if end < self.cursor:
            reason = f"end {describe_cycle(end)} has passed: the last action ended at"
            raise self.error(scenario.end_line, f"{reason} {describe_cycle(self.cursor)}")
        self.advance(end)
        return end

    def perform(self, action: Action) -> None:
        start = action.start(self.cursor)
        if start < self.cursor:
            reason = f"time {describe_cycle(start)} has passed: the previous action ended at"
            raise self.error(action.line, f"{reason} {describe_cycle(self.cursor)}")
        self.advance(start)
        self.recorder.host_action(start, action.text)
        step = action.step
        if isinstance(step, Send):
            self.board.send(step.data, at=start)
        elif isinstance(step, Wait):
            self.advance(start + step.cycles)
        elif isinstance(step, Until):
            self.until(action, step)
        elif isinstance(step, ResetPin):
            self.board.reset()
        self.cursor = self.board.now

    def until(self, action: Action, step: Until) -> None:
        """Check the condition every ms, skipping the ms where nothing happened
        (Board.next_check: the condition cannot have changed there)."""
        board = self.board
        holds = condition_check(step.condition, board)
        deadline = board.now + step.timeout
        while not holds():
            if board.now >= deadline:
                timeout = step.timeout // CYCLES_PER_MS
                reason = f"until {step.condition.text}: not reached within {timeout} ms"
                raise self.error(action.line, f"{reason} (at {describe_cycle(board.now)})")
            self.advance(min(deadline, board.next_check(CYCLES_PER_MS)))
        self.recorder.host_action(board.now, f"until {step.condition.text}: met")


def _discard(event: TraceEvent) -> None:
    """A trace sink that keeps nothing (a run without a trace file)."""


@contextlib.contextmanager
def _sink(trace_path: Path | None, header: TraceHeader) -> Iterator[TraceWriter | None]:
    if trace_path is None:
        yield None
        return
    with TraceWriter(trace_path, header) as writer:
        yield writer


def _board(
    scenario: Scenario,
    recorder: TraceRecorder,
    kinematics: Kinematics | None,
    limits: Limits,
    strict_kernel: bool,
) -> Board:
    """A new board for the scenario, the recorder attached; its C configuration compiled
    and started (BuildError, ConfigError, UserCodeError) unless ``kinematics`` are given."""
    try:
        board = Board(
            profile=scenario.profile,
            config=scenario.config,
            trace=recorder.kernel_sink,
            kinematics=kinematics,
            health_limits=limits,
            strict_kernel=strict_kernel,
        )
    except FirmwareStartError as error:
        reason = f"the firmware does not start: {error}"
        raise ScenarioError(scenario.source, scenario.board_line, reason) from None
    recorder.attach(board)
    return board


def _reply_counter(counts: Counter[str]) -> BoardObserver:
    """A board observer counting every reply by message name (``bad``: not decoded); the
    board itself keeps only the latest replies."""

    def count(event: BoardEvent) -> None:
        if isinstance(event, Reply):
            message = event.message
            counts["bad" if isinstance(message, Rejection) else message.id.name] += 1

    return count


def _check_trace_path(scenario: Scenario, trace_path: Path | None) -> None:
    """OSError naming ``trace_path`` if it is the scenario's own file."""
    if trace_path is None:
        return
    source = Path(scenario.source)
    same = trace_path.resolve() == source.resolve()
    with contextlib.suppress(OSError):
        same = same or os.path.samefile(trace_path, source)
    if same:
        reason = "is the scenario file itself; write the trace elsewhere"
        raise OSError(errno.EINVAL, reason, str(trace_path))


def run_scenario(
    scenario: Scenario,
    trace_path: Path | None,
    verbose: bool = False,
    progress: bool = False,
    slice_cycles: int = SLICE_CYCLES,
    kinematics: Kinematics | None = None,
    fail_on: Mapping[str, int] | None = None,
    strict_kernel: bool = False,
) -> RunSummary:
    """Run ``scenario`` on a new board; write its trace to ``trace_path`` (None: no file;
    ``.gz``: gzip). ``verbose`` (or the scenario's own ``verbose``) adds the kernel events;
    ``progress`` shows a bar over virtual time on stderr when it is a terminal;
    ``kinematics``: the scenario's configuration already opened, reused (e.g. one C child
    process for many runs; the board resets it first, as at power-on); ``fail_on``: monitors
    that fail the run (al5d_fw.health.parse_fail_on), over the scenario's own ``[health]``
    ones; their thresholds replace the default limits (the trace's ``health`` lines);
    ``strict_kernel``: Board(strict_kernel=True).

    Raises ScenarioError (file:line) for an ``until`` that times out, a time already passed,
    or a firmware that does not start; BuildError or ConfigError when the configuration's C
    cannot be built or does not fit it, UserCodeError when the user's C fails during the
    run; the trace file is then left untouched. OSError naming the trace file if it cannot
    be written or is the scenario's own file."""
    _check_trace_path(scenario, trace_path)
    verbose = verbose or scenario.verbose
    header = trace_header(scenario, verbose)
    show = progress and sys.stderr.isatty()
    with (
        _sink(trace_path, header) as writer,
        _progress(scenario, show) as bar,
    ):
        recorder = TraceRecorder(
            _discard if writer is None else writer.write, verbose=verbose, profile=scenario.profile
        )
        thresholds = {**scenario.fail_on, **(fail_on or {})}
        limits = DEFAULT_LIMITS.overridden(thresholds)
        replies: Counter[str] = Counter()
        with _board(scenario, recorder, kinematics, limits, strict_kernel) as board:
            board.subscribe(_reply_counter(replies))
            end = _Player(scenario, board, recorder, bar, slice_cycles).play()
    return RunSummary(
        scenario=scenario.name,
        end_cycle=end,
        events=dict(sorted(recorder.counts.items())),
        replies=dict(sorted(replies.items())),
        resets=len(board.resets),
        trace_path=trace_path,
        health=board.health_report(),
        fail_on=frozenset(thresholds),
    )
