"""Playing programs: the host's plan against the firmware's timing, and runs on a live board."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
from pathlib import Path

import pytest
from host_live import quiet, started, tcp_url

from al5d_fw.board import CYCLES_PER_MS, Board, ms
from al5d_fw.firmware.common import START_JOINTS, JointAngles, Pose
from al5d_fw.firmware.kinematic import Unreachable, inverse_kinematics
from al5d_fw.host.client import Client
from al5d_fw.host.play import (
    PlannedCommand,
    PlayReport,
    auto_waits,
    plan_program,
    play_program,
    start_joints,
)
from al5d_fw.host.program_file import parse_program
from al5d_fw.link.server import ServeOptions, Server
from al5d_fw.protocol import Angles, Command, Logger, MessageId, frame
from al5d_fw.trace import TraceReader

PROGRAM = parse_program(
    "250,0,100,0,0,22,60,100\n"
    "200,100,150,0,0,30,100,0\n"
    "2000,0,0,0,0,22,50,300\n"
    "304,0,215,0,0,22,30,50\n"
    "220,-80,120,10,-20,10,80,0\n"
)
"""Five commands; the third is out of reach (the firmware skips it with a LOGGER)."""
SHORT = parse_program("250,0,150,0,0,22,100,0\n2000,0,0,0,0,22,50,0\n304,0,215,0,0,22,100,0\n")
"""Three quick commands (about 0.2 s), the second out of reach."""
STEP = CYCLES_PER_MS // 10


def _reason(text: str) -> str:
    fields = [int(value) for value in text.split(",")]
    result = inverse_kinematics(Pose(*fields[:6]), 0)
    assert isinstance(result, Unreachable)
    return result.reason


def _run_on_board() -> tuple[JointAngles, list[int], int]:
    """PROGRAM on a headless board after PWMON: the joints before it, the cycles at which
    the servo targets changed (each reachable command's start, within STEP), and the cycle
    by which AutModeTask was waiting for a new program again."""
    board = Board()
    board.send_message(Command(MessageId.PWMON))
    assert board.run_until_idle(ms(2_000))
    joints = board.joints()
    board.send_message(PROGRAM)
    auto, targets, starts = board.firmware.tasks, board.state().pwm_target, []
    assert auto is not None
    while len(starts) < 4 or not board.kernel.waits_forever(auto.AUTO):
        assert board.now < ms(10_000)
        board.run_for(STEP)
        if board.state().pwm_target != targets:
            targets = board.state().pwm_target
            starts.append(board.now)
    return joints, starts, board.now


def test_the_plan_follows_the_firmware_timing() -> None:
    joints, starts, end = _run_on_board()
    compute = ms(1) * 133 // 1000  # inverse kinematics and match values before new targets
    first = starts[0] - compute  # the first command's start, within STEP
    steps, end_joints = plan_program(PROGRAM, joints, phase_ms=first % ms(1) / ms(1))
    assert [step.skipped is not None for step in steps] == [False, False, True, False, False]
    assert steps[2].skipped == _reason("2000,0,0,0,0,22,50,300")
    predicted, cycle = [], first
    for step in steps:
        if step.skipped is None:
            predicted.append(cycle + compute)
        cycle += round(step.duration_ms * CYCLES_PER_MS)
    errors = [s - p for p, s in zip(predicted, starts, strict=True)] + [end - cycle]
    assert all(abs(error) <= ms(1) // 5 for error in errors), errors
    last = inverse_kinematics(Pose(220, -80, 120, 10, -20, 10), end_joints.q0)
    assert end_joints == last


def test_plan_durations() -> None:
    steps, _ = plan_program(PROGRAM, START_JOINTS)
    starts = [0.0]
    for step in steps:
        starts.append(starts[-1] + step.duration_ms)
    # the LOGGER (43 bytes): inverse kinematics, then 32 bytes on the line at 57600 baud;
    # the next command follows at once (no delay: the firmware as built)
    skip = 0.105 + 32 * 10 / 57.6
    assert 5 < skip < 6
    # waits ceil(e_max / speed) x 20 ms + delay, each ending on a tick
    expected = [0, 460, 700, 700 + skip, 705 + 830, 1535 + 440]
    assert starts == pytest.approx(expected)
    assert steps[2].skipped is not None and steps[2].duration_ms == pytest.approx(skip)
    assert steps[0] == PlannedCommand(0, PROGRAM.commands[0], 460.0)


def test_the_plan_keeps_the_tick_phase() -> None:
    steps, _ = plan_program(PROGRAM, START_JOINTS, phase_ms=0.5)
    assert steps[0].duration_ms == 459.5  # the vTaskDelay ends on the tick


def test_a_command_with_nothing_to_wait_for_takes_its_computation() -> None:
    here = parse_program("304,0,215,0,0,22,100,0\n")
    steps, _ = plan_program(here, start_joints_of_start_pose())
    assert steps[0].duration_ms == pytest.approx(0.105 + 0.028)  # Table 4


def start_joints_of_start_pose() -> JointAngles:
    q = inverse_kinematics(Pose(304, 0, 215, 0, 0, 22), 0)
    assert isinstance(q, JointAngles)
    return q


def test_start_joints_come_from_the_last_angles(server: Server) -> None:
    with Client(tcp_url(server)) as client:
        assert start_joints(client) == start_joints_of_start_pose() != START_JOINTS
        client.x(250)
        assert client.last_angles is not None
        assert start_joints(client) == JointAngles.from_degrees(*client.last_angles.values())


def _live(speed: float) -> ServeOptions:
    return ServeOptions(pty=False, tcp=("127.0.0.1", 0), speed=speed)


def test_play_once_follows_every_command() -> None:
    seen: list[tuple[int, int]] = []
    with quiet(_live(4.0)) as server, Client(tcp_url(started(server)), timeout=5.0) as client:
        client.power_on()
        report = play_program(
            client, SHORT, speed=4.0, on_command=lambda n, step: seen.append((n, step.index))
        )
        assert seen == [(0, 0), (0, 1), (0, 2)]
        assert (report.passes, report.commands) == (1, 3)
        assert report.log == [Logger(_reason("2000,0,0,0,0,22,50,0"))]
        assert client.unsolicited == []


def test_play_cyclic_stops_after_the_passes_asked_for() -> None:
    program = parse_program(
        "250,0,150,0,0,22,100,200\n2000,0,0,0,0,22,50,0\n304,0,215,0,0,22,100,200\n"
    )  # a pass: 765 ms, 0.38 s of wall time at speed 2; ONCE goes halfway through the last
    with quiet(_live(2.0)) as server, Client(tcp_url(started(server)), timeout=5.0) as client:
        client.power_on()
        report = play_program(client, program, cyclic=True, passes=2, speed=2.0)
        assert (report.passes, report.commands, len(report.log)) == (2, 6, 2)
        client.listen(0.5)  # more than a pass: a third pass would send a third LOGGER
        assert len(client.log) == 2
        assert client.start_position().angles == Angles(0, -90, 90, 0, 0, 22)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"speed": 0.0}, "speed must be positive"),
        ({"speed": float("nan")}, "speed must be positive"),
        ({"cyclic": True, "passes": 0}, "passes must be at least 1"),
    ],
)
def test_play_refuses_bad_arguments(
    server: Server, kwargs: dict[str, object], message: str
) -> None:
    with Client(tcp_url(server)) as client:
        with pytest.raises(ValueError, match=message):
            play_program(client, SHORT, **kwargs)  # type: ignore[arg-type]
        assert client.bytes_sent == 0


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "program.txt"
    path.write_text(text)
    return path


def test_play_command_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from al5d_fw.cli import main

    program = _write(tmp_path, "250,0,150,0,0,22,100,0\n304,0,215,0,0,22,100,0\n")
    with quiet(_live(4.0)) as server:
        url = tcp_url(started(server))
        status = main(["play", url, str(program), "--speed", "4", "--power-on"])
    out, err = capsys.readouterr()
    assert status == 0
    assert out == "done: 1 passes, 2 commands, 0 LOGGER\n"
    assert "2/2" in err and "warning" not in err


def _enables(trace: Path) -> list[str]:
    """The servo output enables of a trace, in order (``0x00`` off, ``0x7E`` all six on)."""
    with TraceReader(trace) as reader:
        return [event.text("mask") for event in reader if event.kind == "pwm_enable"]


@pytest.mark.parametrize("power_on", [False, True], ids=["outputs-off", "power-on"])
def test_play_on_a_fresh_board_warns_unless_told_to_power_on(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], power_on: bool
) -> None:
    """A board starts with its servo outputs off and no message reports them: play without
    --power-on says it cannot tell (the run goes on with the outputs off, as the trace
    shows); with --power-on it sends PWMON first, and the outputs are on for the run."""
    from al5d_fw.cli import main
    from al5d_fw.host.play import OUTPUTS_UNKNOWN

    program = _write(tmp_path, "250,0,150,0,0,22,100,0\n304,0,215,0,0,22,100,0\n")
    trace = tmp_path / "live.trace"
    options = ServeOptions(pty=False, tcp=("127.0.0.1", 0), speed=4.0, trace=trace)
    extra = ["--power-on"] if power_on else []
    with quiet(options) as server:
        url = tcp_url(started(server))
        status = main(["play", url, str(program), "--speed", "4", *extra])
        with Client(url, timeout=5.0) as client:
            assert auto_waits(client)  # the run is over
    out, err = capsys.readouterr()
    assert status == 0
    assert out == "done: 1 passes, 2 commands, 0 LOGGER\n"
    warnings = [line for line in err.splitlines() if "warning: " in line]
    if power_on:
        assert warnings == []
        assert _enables(trace) == ["0x00", "0x7E"]
    else:
        assert warnings == [f"warning: {OUTPUTS_UNKNOWN}"]
        assert _enables(trace) == ["0x00"]  # the program ran with the outputs off
    with TraceReader(trace) as reader:  # the program ran: its targets moved the servos
        assert sum(event.kind == "pwm" for event in reader) > 20


def test_power_on_waits_for_the_replies_before_the_program(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A line that never answers: play sends PWMON, waits for XYZABG and ANGLES, and stops
    with a one-line timeout before it sends anything else."""
    from al5d_fw.cli import main

    program = _write(tmp_path, "250,0,150,0,0,22,100,0\n")
    with socket.create_server(("127.0.0.1", 0)) as mute:
        url = f"socket://127.0.0.1:{mute.getsockname()[1]}"
        status = main(["play", url, str(program), "--power-on", "--timeout", "0.3"])
        connection, _ = mute.accept()
        with connection:
            connection.settimeout(1.0)
            received = connection.recv(1024)
    _, err = capsys.readouterr()
    assert status == 2
    assert err == (
        "al5d-fw play: PWMON: no XYZABG then ANGLES or LOGGER from the board within 0.3 s "
        "(received nothing)\n"
    )
    assert received == frame(Command(MessageId.PWMON))


def test_play_waits_for_the_board_when_the_speed_is_wrong(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The server runs at 2, play is told 8: the plan ends four times too early. play asks
    the board until the run has really ended, then says so with a warning."""
    from al5d_fw.cli import main

    program = _write(tmp_path, "250,0,150,0,0,22,50,300\n304,0,215,0,0,22,50,300\n")
    with quiet(_live(2.0)) as server:
        url = tcp_url(started(server))
        status = main(["play", url, str(program), "--speed", "8", "--power-on"])
        with Client(url, timeout=5.0) as client:
            assert auto_waits(client)  # the run is over when play says done
    out, err = capsys.readouterr()
    assert status == 0
    assert out == "done: 1 passes, 2 commands, 0 LOGGER\n"
    warnings = [line for line in err.splitlines() if line.startswith("warning: ")]
    assert len(warnings) == 1 and "after its planned end" in warnings[0], err
    assert "is --speed the pacing of the server?" in warnings[0]


def test_late_warning_threshold() -> None:
    assert PlayReport(planned_s=1.0, late_s=0.2).late_warning() is None
    assert PlayReport(planned_s=10.0, late_s=0.4).late_warning() is None  # within 5 %
    warning = PlayReport(planned_s=1.0, late_s=0.3).late_warning()
    assert warning is not None and warning.startswith("the board ended the run 0.30 s after")


def test_play_command_line_reports_loggers(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from al5d_fw.cli import main

    program = _write(tmp_path, "250,0,150,0,0,22,100,0\n2000,0,0,0,0,22,50,0\n")
    with quiet(_live(4.0)) as server:
        status = main(["play", tcp_url(started(server)), str(program), "--speed", "4"])
    out, _ = capsys.readouterr()
    assert status == 1
    assert out.splitlines() == [
        f"LOGGER {_reason('2000,0,0,0,0,22,50,0')}",
        "done: 1 passes, 2 commands, 1 LOGGER",
    ]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--passes", "2"], "al5d-fw play: --passes needs --cyclic"),
        (["--bad-file"], "al5d-fw play: {file}:1: 3 fields, expected 8"),
        (["--missing"], "al5d-fw play: {missing}: No such file or directory"),
        (["--no-port"], "al5d-fw play: cannot open /nonexistent/ttyAL5D"),
    ],
)
def test_play_command_line_errors(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], args: list[str], message: str
) -> None:
    from al5d_fw.cli import main

    good = _write(tmp_path, "250,0,150,0,0,22,100,0\n")
    bad = tmp_path / "bad.txt"
    bad.write_text("1,2,3\n")
    missing = tmp_path / "missing.txt"
    url, program, extra = "/nonexistent/ttyAL5D", good, args
    if args == ["--bad-file"]:
        program, extra = bad, []
    elif args == ["--missing"]:
        program, extra = missing, []
    elif args == ["--no-port"]:
        extra = []
    status = main(["play", url, str(program), *extra])
    _, err = capsys.readouterr()
    assert status == 2
    assert err.startswith(message.format(file=bad, missing=missing))
    assert "Traceback" not in err


def test_ctrl_c_stops_the_run_with_startpos(tmp_path: Path) -> None:
    program = _write(tmp_path, "250,0,150,0,0,22,10,500\n200,100,150,0,0,30,10,500\n")
    with quiet(_live(1.0)) as server:
        url = tcp_url(started(server))
        process = subprocess.Popen(
            [sys.executable, "-m", "al5d_fw", "play", url, str(program), "--cyclic"],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env={**os.environ, "PYTHONUNBUFFERED": "1"},
        )
        assert process.stderr is not None
        shown = ""
        while "pass 1" not in shown:  # the progress bar: the run is under way
            char = process.stderr.read(1)
            assert char, "play ended before its progress bar showed"
            shown += char
        process.send_signal(signal.SIGINT)
        out, err = process.communicate(timeout=30)
    assert process.returncode == 130, shown + err
    assert out == "stopped: STARTPOS sent, the arm goes to the start position\n"
    assert "Traceback" not in err
