"""Automatic mode end to end: INSTR once and cyclic, move times, PAUSE / CONTINUE, STARTPOS
abort, unreachable commands, RESET in the middle of a program."""

from __future__ import annotations

import itertools
import math

from board_helpers import FIG28, Recorder, exchange, powered_board, target_changes

from al5d_fw.board import BoardReset, ms
from al5d_fw.firmware.common import START_POSE, JointAngles, LedState, Mode, Pose
from al5d_fw.firmware.kinematic import REASON_TOO_FAR, inverse_kinematics
from al5d_fw.firmware.pwm import joint_matches, speed_counts
from al5d_fw.mcu import PinLevelChanged
from al5d_fw.protocol import (
    Angles,
    Command,
    FreeHeap,
    Logger,
    MessageId,
    Program,
    ProgramCommand,
    TaskList,
)
from al5d_fw.protocol import Pose as XyzAbg

A = ProgramCommand(250, 0, 215, 0, 0, 22, 50, 100)
B = ProgramCommand(220, 80, 150, 0, -30, 30, 100, 40)
C = ProgramCommand(280, -60, 250, 20, 10, 12, 20, 60)
FAR = ProgramCommand(900, 0, 0, 0, 0, 22, 50, 500)


def _matches(command: ProgramCommand) -> tuple[int, ...]:
    pose = Pose(command.x, command.y, command.z, command.alpha, command.beta, command.grip)
    q = inverse_kinematics(pose, 0)
    assert isinstance(q, JointAngles)
    return joint_matches(q)


def _interval(before: tuple[int, ...], command: ProgramCommand) -> int:
    """Ticks AutModeTask waits after ``command``: move time plus the command's delay."""
    e_max = max(abs(t - a) for t, a in zip(_matches(command), before, strict=True))
    return math.ceil(e_max / speed_counts(command.speed)) * 20 + command.delay


def test_a_program_runs_once_with_move_times_and_delays() -> None:
    board = powered_board()
    start = board.match_values()
    board.send_message(Program([A, B, C]))
    changes = target_changes(board, ms(3_000))
    assert [targets for _cycle, targets in changes] == [_matches(A), _matches(B), _matches(C)]
    times = [cycle for cycle, _targets in changes]
    assert times[1] - times[0] == ms(_interval(start, A))
    assert times[2] - times[1] == ms(_interval(_matches(A), B))
    assert board.run_until_idle(ms(2_000))
    assert board.match_values() == _matches(C)
    assert board.state().speed == C.speed
    assert board.messages()[-2:] == [XyzAbg(*START_POSE.to_wire()), Angles(*_ik_start())]


def _ik_start() -> tuple[int, ...]:
    q = inverse_kinematics(START_POSE, 0)
    assert isinstance(q, JointAngles)
    return q.to_wire()


def test_an_unreachable_command_is_skipped_with_logger() -> None:
    board = powered_board()
    start = board.match_values()
    before = len(board.replies)
    board.send_message(Program([A, FAR, B]))
    changes = target_changes(board, ms(2_000))
    assert [targets for _cycle, targets in changes] == [_matches(A), _matches(B)]
    # FAR is skipped with no delay (its own 500 ms included): B follows A's move and delay,
    # FAR's inverse kinematics and the LOGGER's transmission, which AUTO busy-waits for.
    gap = changes[1][0] - changes[0][0]
    skipped = _interval(start, A)
    assert ms(skipped + 5) <= gap < ms(skipped + 8)
    assert board.messages(before) == [Logger(REASON_TOO_FAR)]
    assert board.state().led is LedState.ON


def test_a_cyclic_program_of_unreachable_commands_floods_and_starves_ledb() -> None:
    board = powered_board()
    exchange(board, Command(MessageId.CYCLIC))
    recorder = Recorder()
    board.subscribe(recorder)
    before = len(board.replies)
    board.send_message(Program([ProgramCommand(900, 0, 0, 0, 0, 22, 50, 0)]))
    board.run_for(ms(3_000))
    logs = [r.cycle for r in board.replies[before:] if isinstance(r.message, Logger)]
    # The firmware as built: a skipped command does not wait, so AUTO (priority 2) never
    # blocks. Its LOGGERs leave back to back (one per 43-byte packet time, 7.47 ms) and
    # LEDB (priority 1) never runs again: the LED stops blinking; the monitors say so.
    packet_ms = 43 * 10 / 57.6
    assert 3_000 / packet_ms - 3 <= len(logs) <= 3_000 / packet_ms + 1
    assert all(ms(7) < b - a < ms(8) for a, b in itertools.pairwise(logs))
    toggles = [e.cycle for e in recorder.events if isinstance(e, PinLevelChanged)]
    assert toggles == []
    health = board.health_report()
    crossed = {(c.monitor, c.subject) for c in health.crossings}
    assert {("starvation", "task LEDB"), ("starvation", "task IDLE")} <= crossed
    assert ("logger-flood", "LOGGER") in crossed
    assert health.task("LEDB").longest_ready_cycles > ms(2_700)
    assert board.state().led is LedState.BLINK and board.state().mode is Mode.AUTO
    assert board.match_values() == joint_matches_start()
    exchange(board, Command(MessageId.STARTPOS), timeout=ms(3_000))
    assert board.state().led is LedState.ON


def test_cyclic_program_with_pause_continue_and_startpos_abort() -> None:
    board = powered_board()
    exchange(board, Command(MessageId.CYCLIC))
    board.send_message(Program([A, B]))
    changes = target_changes(board, ms(3_500))
    sequence = [targets for _cycle, targets in changes]
    assert sequence[:4] == [_matches(A), _matches(B), _matches(A), _matches(B)]
    # PAUSE: the command under way finishes, then nothing new starts.
    board.send_message(Command(MessageId.PAUSE))
    paused = target_changes(board, ms(2_000))
    assert len(paused) <= 1
    held = board.state().pwm_target
    assert target_changes(board, ms(1_000)) == []
    assert board.match_values() == held
    # CONTINUE: the cycle goes on with the next command.
    board.send_message(Command(MessageId.CONTINUE))
    resumed = target_changes(board, ms(1_000))
    assert resumed and {resumed[0][1], held} == {_matches(A), _matches(B)}
    # QTASKLIST while AUTO waits in vTaskDelay: it shows as blocked.
    board.send_message(Command(MessageId.QTASKLIST))
    board.run_for(ms(30))
    tasks = board.messages()[-1]
    assert isinstance(tasks, TaskList) and "AUTO\t\tB\t2\t70\t4\r\n" in tasks.text
    # STARTPOS: home at once, the run is over.
    board.send_message(Command(MessageId.STARTPOS))
    assert board.run_until_idle(ms(3_000))
    assert board.state().pwm_target == joint_matches_start()
    assert target_changes(board, ms(1_500)) == []


def joint_matches_start() -> tuple[int, ...]:
    q = inverse_kinematics(START_POSE, 0)
    assert isinstance(q, JointAngles)
    return joint_matches(q)


def test_once_stops_a_cyclic_run_at_its_end() -> None:
    board = powered_board()
    exchange(board, Command(MessageId.CYCLIC))
    board.send_message(Program([A, B]))
    target_changes(board, ms(500))
    exchange(board, Command(MessageId.ONCE), timeout=ms(3_000))
    assert board.match_values() == _matches(B)
    assert target_changes(board, ms(1_500)) == []


def test_a_new_program_replaces_the_running_one_from_its_first_command() -> None:
    board = powered_board()
    board.send_message(Program([A, B, C]))
    target_changes(board, ms(150))
    board.send_message(Program([C]))
    changes = target_changes(board, ms(3_000))
    assert [targets for _cycle, targets in changes] == [_matches(C)]


def test_a_100_command_program_is_accepted() -> None:
    board = powered_board()
    commands = [A if index % 2 else B for index in range(100)]
    board.send_message(Program(commands))
    board.run_for(ms(400))
    assert board.state().program == tuple(commands)
    assert board.state().mode.name == "AUTO"


def test_reset_in_the_middle_of_a_program_restarts_the_board() -> None:
    board = powered_board()
    events: list[object] = []
    board.subscribe(events.append)
    board.send_message(Program([A, B, C]))
    target_changes(board, ms(200))
    before = len(board.replies)
    board.send_message(Command(MessageId.RESET))
    board.run_for(ms(50))
    resets = [e for e in events if isinstance(e, BoardReset)]
    assert len(resets) == 1 and resets[0].cause == "RESET message"
    assert resets[0].cycle > ms(200)  # virtual time goes on
    assert board.messages(before) == [XyzAbg(*START_POSE.to_wire()), Angles(*_ik_start())]
    assert not board.outputs_enabled() and not board.led()
    assert board.state().program == ()
    assert target_changes(board, ms(1_000)) == []
    assert exchange(board, Command(MessageId.QFREEHEAP)) == [FreeHeap(3008)]
    assert exchange(board, Command(MessageId.QTASKLIST)) == [TaskList(FIG28)]
    assert exchange(board, Command(MessageId.PWMON))[-1] == Angles(*_ik_start())
    assert board.outputs_enabled()


def test_reset_pin_restarts_the_board_too() -> None:
    board = powered_board()
    board.reset()
    board.run_for(ms(20))
    assert board.resets[-1].cause == "reset pin"
    assert board.messages()[-2:] == [XyzAbg(*START_POSE.to_wire()), Angles(*_ik_start())]
    assert not board.outputs_enabled()
