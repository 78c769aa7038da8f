"""Playing a program: upload, start, and follow the automatic run to its end.

The firmware's AutModeTask sends nothing for a command it executes (docs/firmware.md,
decision 19), only a LOGGER for one it skips as unreachable. A host therefore follows a run
on the firmware's own timing: :func:`plan_program` runs the same inverse kinematics and ramp
arithmetic as AutModeTask to predict each command's wait, and :func:`play_program` steps
through that plan on the wall clock (scaled by the server's pacing factor) while it reads
the line, so LOGGERs surface as they come. At the planned end it asks the board (QTASKLIST)
until AutModeTask waits for a new start again, so that a run is over when it says so.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Never, TextIO

from al5d_fw.board import CYCLES_PER_MS
from al5d_fw.firmware.common import START_JOINTS, JointAngles
from al5d_fw.firmware.common_h import DEFAULT_CONFIG, FirmwareConfig
from al5d_fw.firmware.fixed_point import port_routines
from al5d_fw.firmware.kinematic import Unreachable, inverse_kinematics
from al5d_fw.firmware.pwm import joint_matches
from al5d_fw.firmware.robot_control import CommandPose, LargestDistance, MoveTicks
from al5d_fw.host.client import BAUDRATE, Client, ClientError, parse_task_list
from al5d_fw.host.program_file import format_line, load_program
from al5d_fw.interrupt import exit_status
from al5d_fw.mcu.uart import FRAME_BITS
from al5d_fw.protocol import DEFAULT_PROFILE, Logger, Program, ProgramCommand, WireProfile, frame

if TYPE_CHECKING:
    from tqdm import tqdm

END_MARGIN_MS = 20.0
"""Virtual ms :func:`play_program` keeps listening after a run's predicted end."""
POLL_S = 0.01
"""Seconds per look at the line while waiting for expected LOGGERs."""
AUTO_TASK = "AUTO"
"""AutModeTask's name in the vTaskList text."""
CONFIRM_POLL_S = 0.05
"""Wall seconds between two QTASKLIST queries while the board still runs the program."""
CONFIRM_FACTOR = 10.0
"""How long play waits for the board to end the run after its planned end: this many times
the planned wall duration, plus the client's timeout."""
LATE_WARNING_S = 0.25
LATE_WARNING_FRACTION = 0.05
"""A run that ends later than both LATE_WARNING_S (wall seconds) and this fraction of the
plan after its planned end is reported."""


def wire_ms(data_bytes: int) -> float:
    """Virtual ms that ``data_bytes`` take on the line at 57600 baud 8N1."""
    return data_bytes * FRAME_BITS * 1000 / BAUDRATE


@dataclass(frozen=True)
class PlannedCommand:
    """What AutModeTask does with one command, in virtual ms from its start to the next
    command's: the inverse kinematics and the new targets (0.133 ms, Table 4), then the
    vTaskDelay (move time ceil(e_max / speed) x 20 ms plus the delay, ending on a tick);
    for a command it skips as unreachable, the inverse kinematics, the LOGGER reason and
    the time AutModeTask spends sending it (until its last TX FIFO load: all but the last
    chunk of the packet on the line); the next command follows at once (no delay)."""

    index: int
    command: ProgramCommand
    duration_ms: float
    skipped: str | None = None


def plan_program(
    program: Program,
    start: JointAngles = START_JOINTS,
    config: FirmwareConfig = DEFAULT_CONFIG,
    profile: WireProfile = DEFAULT_PROFILE,
    phase_ms: float = 0.0,
) -> tuple[tuple[PlannedCommand, ...], JointAngles]:
    """One pass of ``program`` from joints ``start`` (servos at their targets there): the
    plan and the joints at its end. ``phase_ms`` (0 <= phase < 1): where in its 1 ms tick
    the first command starts; a vTaskDelay ends on a tick, so a command after one starts on
    the tick (plus the kernel's latency, not modelled). Assumes each move has arrived when
    the next command starts (true unless a delay is shorter than the ramp's last-joint lag).
    The prediction runs the port's kinematics on ``config.math`` (C sources are not run).
    """
    joints, steps, now = start, [], phase_ms
    routines = port_routines(config.math)
    ik_ms = config.ik_cycles / CYCLES_PER_MS
    targets_ms = ik_ms + config.angles_to_pwm_cycles / CYCLES_PER_MS
    for index, command in enumerate(program.commands):
        q = inverse_kinematics(CommandPose(command), joints.q0, routines)
        if isinstance(q, Unreachable):
            logger = len(frame(Logger(q.reason), profile))
            chunk = config.uart_tx_chunk
            end: float = now + ik_ms + wire_ms((logger - 1) // chunk * chunk)
            steps.append(PlannedCommand(index, command, end - now, q.reason))
            now = end
            continue
        match = routines.match_value
        e_max = LargestDistance(joint_matches(q, match), joint_matches(joints, match))
        wait = MoveTicks(e_max, command.speed, command.delay, config.speed_timer_period)
        end = math.floor(now + targets_ms) + wait if wait else now + targets_ms
        steps.append(PlannedCommand(index, command, end - now))
        joints, now = q, end
    return tuple(steps), joints


def start_joints(client: Client, config: FirmwareConfig = DEFAULT_CONFIG) -> JointAngles:
    """The joints of the client's last ANGLES reply, else those of the start position (as
    the firmware's inverse kinematics puts them)."""
    angles = client.last_angles
    if angles is not None:
        return JointAngles.from_degrees(*angles.values())
    q = inverse_kinematics(config.start_pose, START_JOINTS.q0, port_routines(config.math))
    return START_JOINTS if isinstance(q, Unreachable) else q


@dataclass
class PlayReport:
    """How a followed run went: passes completed, commands started, LOGGERs received and
    the number the plan expected (one per skipped command); the planned wall seconds from
    the upload to the end, and how many wall seconds after that end the board was seen to
    have ended the run (0.0: it had when first asked)."""

    passes: int = 0
    commands: int = 0
    log: list[Logger] = field(default_factory=list)
    expected_log: int = 0
    planned_s: float = 0.0
    late_s: float = 0.0

    def late_warning(self) -> str | None:
        """A warning when the board ended the run much later than planned."""
        if self.late_s <= max(LATE_WARNING_S, LATE_WARNING_FRACTION * self.planned_s):
            return None
        return (
            f"the board ended the run {self.late_s:.2f} s after its planned end (planned "
            f"{self.planned_s:.2f} s): is --speed the pacing of the server?"
        )


Progress = Callable[[int, PlannedCommand], None]
"""Called as each command starts (by the plan): the pass (0 first) and the command."""


@dataclass
class _Follower:
    """Steps through plans on the wall clock: ``clock`` is the wall time (s) the plan has
    reached, ``speed`` virtual seconds per wall second."""

    client: Client
    clock: float
    speed: float
    report: PlayReport
    on_command: Progress | None

    def wait_until(self, virtual_ms: float) -> None:
        """Listen to the line until the plan is ``virtual_ms`` further on."""
        self.clock += virtual_ms / 1000 / self.speed
        self.client.listen(max(0.0, self.clock - time.monotonic()))

    def follow(self, steps: tuple[PlannedCommand, ...], send_once: bool) -> None:
        """One pass; with ``send_once``, ONCE halfway through (a cyclic run's last pass)."""
        half = sum(step.duration_ms for step in steps) / 2
        elapsed = 0.0
        for step in steps:
            if self.on_command is not None:
                self.on_command(self.report.passes, step)
            self.report.commands += 1
            self.report.expected_log += step.skipped is not None
            if send_once and elapsed + step.duration_ms >= half:
                self.wait_until(half - elapsed)
                self.client.once()
                self.wait_until(elapsed + step.duration_ms - half)
                send_once = False
            else:
                self.wait_until(step.duration_ms)
            elapsed += step.duration_ms
        self.report.passes += 1


def play_program(
    client: Client,
    program: Program,
    cyclic: bool = False,
    passes: int | None = None,
    speed: float = 1.0,
    on_command: Progress | None = None,
    config: FirmwareConfig = DEFAULT_CONFIG,
) -> PlayReport:
    """Send CYCLIC or ONCE, upload ``program`` (the board starts it at once), follow the run.

    ``speed``: the server's pacing factor (virtual seconds per wall second; 1.0 for a real
    board). A once run ends after one pass; a cyclic run after ``passes`` passes (ONCE is
    sent halfway through the last one, so the board ends the run by itself), or with
    ``passes`` None only when the caller interrupts (KeyboardInterrupt). At the planned end
    the board is asked (QTASKLIST) until AutModeTask waits for a new start again
    (``report.late_s``; ClientError if it still runs :data:`CONFIRM_FACTOR` times the plan
    later), then the client waits (up to its timeout) for the LOGGERs the plan expects.
    """
    if not program.commands:
        raise ValueError("an empty program has nothing to play")
    if not speed > 0:
        raise ValueError(f"speed must be positive, not {speed}")
    if passes is not None and passes < 1:
        raise ValueError(f"passes must be at least 1, not {passes}")
    total = passes if cyclic else 1
    log_start = len(client.log)
    if cyclic:
        client.cyclic()
    else:
        client.once()
    client.send_program(program)
    started = time.monotonic()
    follower = _Follower(client, started, speed, PlayReport(), on_command)
    follower.wait_until(wire_ms(len(frame(program, client.profile))))
    joints, phase = start_joints(client, config), 0.0
    while total is None or follower.report.passes < total:
        steps, joints = plan_program(program, joints, config, client.profile, phase)
        phase = (phase + sum(step.duration_ms for step in steps)) % 1.0
        last = total is not None and follower.report.passes == total - 1
        follower.follow(steps, send_once=cyclic and last)
    report, planned_end = follower.report, follower.clock
    report.planned_s = planned_end - started
    follower.wait_until(END_MARGIN_MS)
    limit = CONFIRM_FACTOR * report.planned_s + client.timeout
    report.late_s = _confirm_end(client, planned_end, limit)
    _await_log(client, log_start + report.expected_log)
    report.log = client.log[log_start:]
    return report


def auto_waits(client: Client) -> bool:
    """Ask the board (QTASKLIST) whether AutModeTask waits for a new start: in vTaskList
    state S (blocked on SemaphoreStartAut for ever), not B (a vTaskDelay: a move, a delay,
    a pause) or R; ClientError if the list has no AUTO task."""
    for row in parse_task_list(client.task_list().text):
        if row.name == AUTO_TASK:
            return row.state == "S"
    raise ClientError(f"the board's task list has no {AUTO_TASK} task: cannot see the run end")


def _confirm_end(client: Client, planned_end: float, limit: float) -> float:
    """Ask until the board has ended the run: the wall seconds by which that came after
    ``planned_end`` (0.0 if it had at the first look); ClientError after ``limit`` s."""
    if auto_waits(client):
        return 0.0
    deadline = time.monotonic() + limit
    while True:
        client.listen(CONFIRM_POLL_S)
        if auto_waits(client):
            return max(0.0, time.monotonic() - planned_end)
        if time.monotonic() > deadline:
            raise ClientError(
                f"the board still runs the program {limit:.1f} s after its planned end"
            )


def _await_log(client: Client, count: int) -> None:
    """Listen until the client has ``count`` LOGGERs, at most ``client.timeout`` seconds:
    the LOGGER of a skipped last command may still be on its way at the planned end."""
    deadline = time.monotonic() + client.timeout
    while len(client.log) < count and time.monotonic() < deadline:
        client.listen(POLL_S)


OUTPUTS_UNKNOWN = (
    "play cannot tell whether the board's servo outputs are on (no message reports them): "
    "they are off from the board's start until a PWMON and after a PWMOFF, and a program "
    "then runs with the servos limp; --power-on sends PWMON first"
)
"""The warning of a play without ``--power-on``. The firmware's protocol has no message that
reports the output enables (PWMON, PWMOFF and STARTPOS are all answered with the same
XYZABG and ANGLES), so play says what it does not know instead of guessing."""


def run_play(
    url: str,
    path: Path | str,
    cyclic: bool = False,
    passes: int | None = None,
    speed: float = 1.0,
    timeout: float = 2.0,
    out: TextIO | None = None,
    err: TextIO | None = None,
    power_on: bool = False,
) -> int:
    """``al5d-fw play``: load the file, play it with a progress bar (stderr), print LOGGERs
    and a summary to ``out`` (default stdout), a warning to ``err`` (default stderr) when the
    board ended the run much later than planned.

    ``power_on``: send PWMON first and wait for its replies (XYZABG, ANGLES: the servo
    outputs are on, the arm goes to the start position); without it, the warning
    :data:`OUTPUTS_UNKNOWN` on ``err`` before the upload.

    Ctrl-C stops cleanly: STARTPOS (the GUI's stop: the run ends, the arm goes home), the
    port is closed, exit status 130 (143 after SIGTERM, 129 after SIGHUP). Returns 0, or 1
    if the board sent any LOGGER.
    Raises ClientError (port, timeout) and ProgramFileError / OSError (the file).
    """
    out = sys.stdout if out is None else out
    err = sys.stderr if err is None else err
    program = load_program(path)
    count = len(program.commands)
    from tqdm import tqdm  # imported here, not at start-up (about 30 ms)

    with Client(url, timeout=timeout) as client:
        if power_on:
            client.power_on()  # ClientTimeout unless XYZABG then ANGLES come
        else:
            print(f"warning: {OUTPUTS_UNKNOWN}", file=err, flush=True)
        bar = tqdm(total=count, unit="cmd", file=sys.stderr, dynamic_ncols=True)
        try:
            report = _play_with_bar(client, program, bar, cyclic, passes, speed, out)
        except KeyboardInterrupt as interrupt:  # Ctrl-C, SIGTERM, SIGHUP
            bar.close()
            return _stop(client, out, exit_status(interrupt))
        bar.close()
    warning = report.late_warning()
    if warning is not None:
        print(f"warning: {warning}", file=err)
    summary = f"{report.passes} passes, {report.commands} commands, {len(report.log)} LOGGER"
    print(f"done: {summary}", file=out)
    return 1 if report.log else 0


def _play_with_bar(
    client: Client,
    program: Program,
    bar: tqdm[Never],
    cyclic: bool,
    passes: int | None,
    speed: float,
    out: TextIO,
) -> PlayReport:
    """play_program with ``bar`` counting the commands done in the pass under way (the one
    running in its postfix); LOGGERs are printed to ``out`` above the bar."""
    count = len(program.commands)
    client.on_log = lambda logger: bar.write(f"LOGGER {logger.text}", file=out)

    def progress(pass_number: int, step: PlannedCommand) -> None:
        if step.index == 0:
            bar.reset(total=count)
            bar.set_description(f"pass {pass_number + 1}" if cyclic else "program")
        bar.n = step.index
        bar.set_postfix_str(f"command {step.index + 1}: {format_line(step.command)}")

    report = play_program(client, program, cyclic, passes, speed, progress)
    bar.n = count
    bar.set_postfix_str("done")
    return report


def _stop(client: Client, out: TextIO, status: int) -> int:
    """After Ctrl-C (SIGTERM, SIGHUP): STARTPOS so the board ends the run; returns
    ``status``."""
    try:
        client.start_position()
    except ClientError as error:
        print(f"stopped; STARTPOS not confirmed: {error}", file=out)
    else:
        print("stopped: STARTPOS sent, the arm goes to the start position", file=out)
    return status
