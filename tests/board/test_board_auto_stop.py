"""A running program against a command that takes the arm over (REFERENCE.md 4: "an
automatic run in progress is stopped at once"), whenever it lands: in particular while AUTO
computes a command's inverse kinematics, which MAIN (priority 3) preempts."""

from __future__ import annotations

import math

import pytest
from board_helpers import FRAME_CYCLES, powered_board, target_changes

from al5d_fw.board import Board, ms
from al5d_fw.firmware.common import START_POSE, JointAngles, LedState, Mode, Pose
from al5d_fw.firmware.common_h import DEFAULT_CONFIG
from al5d_fw.firmware.kinematic import inverse_kinematics
from al5d_fw.firmware.pwm import joint_matches
from al5d_fw.protocol import (
    Angles,
    Command,
    Coordinate,
    Logger,
    MessageId,
    Program,
    ProgramCommand,
    frame,
)
from al5d_fw.protocol import Pose as XyzAbg
from al5d_fw.rtos.trace import TraceEvent

HOME = ProgramCommand(304, 0, 215, 0, 0, 22, 50, 100)
"""The start pose: no move, then 100 ms in vTaskDelay before the next command."""
NEAR = ProgramCommand(250, 50, 150, 0, 0, 22, 50, 0)
FAR = ProgramCommand(900, 0, 0, 0, 0, 22, 50, 0)
OTHER = ProgramCommand(280, -60, 250, 20, 10, 12, 20, 60)
STARTPOS = frame(Command(MessageId.STARTPOS))
STARTPOS_CYCLES = math.floor(len(STARTPOS) * FRAME_CYCLES)
"""From the first start bit to the last stop bit of STARTPOS (3 bytes back to back)."""
WINDOW = DEFAULT_CONFIG.ik_cycles + DEFAULT_CONFIG.angles_to_pwm_cycles
"""AUTO's inverse kinematics and match value conversion before it stores the targets."""
STEP = 1_000


def _matches(command: ProgramCommand) -> tuple[int, ...]:
    pose = Pose(command.x, command.y, command.z, command.alpha, command.beta, command.grip)
    q = inverse_kinematics(pose, 0)
    assert isinstance(q, JointAngles)
    return joint_matches(q)


def _start_replies() -> list[object]:
    q = inverse_kinematics(START_POSE, 0)
    assert isinstance(q, JointAngles)
    return [XyzAbg(*START_POSE.to_wire()), Angles(*q.to_wire())]


def _second_command_starts(program: Program) -> int:
    """Cycles from sending ``program`` to AUTO starting its second command (its wake-up
    after HOME's delay), from the kernel trace of a reference run."""
    events: list[TraceEvent] = []
    board = Board(trace=events.append)
    board.send_message(Command(MessageId.PWMON))
    assert board.run_until_idle(ms(2_000))
    sent, first = board.now, len(events)
    board.send_message(program)
    board.run_for(ms(HOME.delay + 20))
    switches = [e.cycle for e in events[first:] if e.kind == "switch" and e.data["to"] == "AUTO"]
    assert len(switches) == 2, switches
    return switches[1] - sent


def _startpos_lands_at(program: Program, landing: int) -> Board:
    """A powered board given ``program``, then STARTPOS whose last byte arrives ``landing``
    cycles after the program was sent; run until idle."""
    board = powered_board()
    sent = board.now
    board.send_message(program)
    board.send(STARTPOS, at=sent + landing - STARTPOS_CYCLES)
    assert board.run_until_idle(ms(10_000))
    return board


@pytest.mark.parametrize("second", [NEAR, FAR], ids=["reachable", "unreachable"])
def test_startpos_across_autos_inverse_kinematics_always_ends_at_the_start(
    second: ProgramCommand,
) -> None:
    program = Program([HOME, second])
    wake = _second_command_starts(program)
    home = _matches(HOME)
    for offset in range(-2 * STEP, WINDOW + 2 * STEP, STEP):
        board = _startpos_lands_at(program, wake + offset)
        state = board.state()
        where = f"STARTPOS {offset} cycles into AUTO's second command"
        assert board.match_values() == home, where
        assert state.pwm_target == home and state.mode is Mode.STARTPOS, where
        assert state.led is LedState.ON, where
        assert board.messages()[-2:] == _start_replies(), where


def test_startpos_then_a_new_program_during_the_inverse_kinematics_runs_the_new_one() -> None:
    program = Program([HOME, NEAR])
    landing = _second_command_starts(program) + WINDOW // 2
    board = powered_board()
    sent = board.now
    board.send_message(program)
    board.send(STARTPOS, at=sent + landing - STARTPOS_CYCLES)
    board.send_message(Program([OTHER]), at=sent + landing)
    changes = target_changes(board, ms(HOME.delay + 2_000))
    assert [targets for _cycle, targets in changes] == [_matches(OTHER)]
    assert board.run_until_idle(ms(3_000))
    assert board.match_values() == _matches(OTHER)


def test_an_online_move_during_the_inverse_kinematics_wins_over_the_program() -> None:
    program = Program([HOME, NEAR])
    landing = _second_command_starts(program) + WINDOW // 2
    board = powered_board()
    sent = board.now
    board.send_message(program)
    move = frame(Coordinate(MessageId.Z, 150))
    board.send(move, at=sent + landing - math.floor(len(move) * FRAME_CYCLES))
    assert board.run_until_idle(ms(5_000))
    far_z = _matches(ProgramCommand(304, 0, 150, 0, 0, 22, 50, 0))
    assert board.match_values() == far_z
    assert board.state().mode is Mode.XYZ
    assert not any(isinstance(m, Logger) for m in board.messages())
