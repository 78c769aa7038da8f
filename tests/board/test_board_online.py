"""Online mode end to end: X..Q3, ALPHA, GRIP, SPEED, STARTPOS, PWMON/PWMOFF, LED, timing."""

from __future__ import annotations

import itertools
import math

import pytest
from board_helpers import FIG28, FRAME_CYCLES, Recorder, exchange, powered_board

from al5d_fw.board import Board, ms
from al5d_fw.firmware.common import CENTI, START_POSE, JointAngles, LedState
from al5d_fw.firmware.common_h import DEFAULT_CONFIG
from al5d_fw.firmware.kinematic import (
    REASON_GRIP,
    REASON_JOINT,
    REASON_TOO_FAR,
    forward_kinematics,
    inverse_kinematics,
)
from al5d_fw.firmware.pwm import joint_matches, ramp_steps, speed_counts
from al5d_fw.mcu import OutputsEnabledChanged, PinLevelChanged
from al5d_fw.protocol import (
    Angles,
    Command,
    Coordinate,
    Logger,
    Message,
    MessageId,
    Pose,
    Program,
    ProgramCommand,
    Speed,
    TaskList,
    frame,
)

START_SPEED = speed_counts(DEFAULT_CONFIG.start_speed)


def _ik(**fields: int) -> JointAngles:
    q = inverse_kinematics(START_POSE._replace(**fields), 0)
    assert isinstance(q, JointAngles)
    return q


def _arrivals(recorder: Recorder, since: int, final: tuple[int, ...]) -> dict[int, int]:
    """Channel (0-based) -> cycle at which it first showed its final value after ``since``."""
    history = [(cycle, values) for cycle, values in recorder.matches() if cycle >= since]
    arrivals: dict[int, int] = {}
    for cycle, values in history:
        for channel, value in enumerate(values):
            if value == final[channel] and channel not in arrivals:
                arrivals[channel] = cycle
    return arrivals


def test_pwmon_enables_the_outputs_goes_to_start_and_lights_the_led() -> None:
    board = Board()
    board.run_for(ms(100))
    recorder = Recorder()
    board.subscribe(recorder)
    sent = board.now
    replies = exchange(board, Command(MessageId.PWMON))
    assert replies == [Pose(*START_POSE.to_wire()), Angles(*_ik().to_wire())]
    assert board.outputs_enabled()
    assert board.state().led is LedState.ON
    board.run_until(sent + ms(250))
    assert board.led()
    lit = [e for e in recorder.events if isinstance(e, PinLevelChanged)]
    assert len(lit) == 1 and lit[0].level and lit[0].cycle - sent <= ms(250)
    assert [float(w) for w in board.pulse_widths_us()] == [m / 25 for m in joint_matches(_ik())]


@pytest.mark.parametrize(
    ("message_id", "field", "value"),
    [
        (MessageId.X, "x", 250),
        (MessageId.Y, "y", 120),
        (MessageId.Z, "z", 140),
        (MessageId.BETA, "beta", -30),
    ],
)
def test_cartesian_coordinate_moves_all_joints_together_and_replies_angles(
    message_id: MessageId, field: str, value: int
) -> None:
    board = powered_board()
    recorder = Recorder()
    board.subscribe(recorder)
    start = board.match_values()
    since = board.now
    q = _ik(**{field: value})
    assert exchange(board, Coordinate(message_id, value)) == [Angles(*q.to_wire())]
    final = joint_matches(q)
    assert board.match_values() == final
    assert board.joints() == q and board.pose() == START_POSE._replace(**{field: value})
    moving = {ch for ch in range(6) if final[ch] != start[ch]}
    assert len(moving) >= 2
    # Eq. 23 with truncated steps (REFERENCE.md 2): the joint with the longest way moves at
    # the speed (30 % = 300 counts per 20 ms); the others arrive with it, or one period
    # later where the truncation made their step a little short.
    steps = ramp_steps(final, start, START_SPEED, multi=True)
    periods = {ch: math.ceil(abs(final[ch] - start[ch]) / steps[ch]) for ch in moving}
    e_max = max(abs(final[ch] - start[ch]) for ch in moving)
    assert max(periods.values()) - min(periods.values()) <= 1
    changes = [c for c, _v in recorder.matches() if c >= since]
    assert all(b - a == ms(20) for a, b in itertools.pairwise(changes))
    arrivals = _arrivals(recorder, since, final)
    assert {ch: (arrivals[ch] - changes[0]) // ms(20) + 1 for ch in moving} == periods
    assert min(periods.values()) == math.ceil(e_max / START_SPEED)


@pytest.mark.parametrize(
    ("message_id", "joint", "degrees"),
    [
        (MessageId.Q0, 0, 30),
        (MessageId.Q1, 1, -100),
        (MessageId.Q2, 2, 100),
        (MessageId.Q3, 3, -20),
    ],
)
def test_joint_coordinate_moves_one_servo_at_the_speed_and_replies_xyzabg(
    message_id: MessageId, joint: int, degrees: int
) -> None:
    board = powered_board()
    recorder = Recorder()
    board.subscribe(recorder)
    since = board.now
    q = board.joints()._replace(**{f"q{joint}": degrees * CENTI})
    assert exchange(board, Coordinate(message_id, degrees)) == [
        Pose(*forward_kinematics(q).to_wire())
    ]
    final = joint_matches(q)
    assert board.match_values() == final
    values = [v[joint] for c, v in recorder.matches() if c >= since]
    steps = {abs(b - a) for a, b in itertools.pairwise(values)}
    assert max(steps) == START_SPEED  # FIRSTSINGLE: the step is the speed itself
    assert board.pose() == forward_kinematics(q)


def test_alpha_and_grip_drive_q4_and_q5_without_reply() -> None:
    board = powered_board()
    assert exchange(board, Coordinate(MessageId.ALPHA, 45)) == []
    assert exchange(board, Coordinate(MessageId.GRIP, 10)) == []
    q = _ik()._replace(q4=4500, q5=10)
    assert board.joints() == q
    assert board.match_values() == joint_matches(q)


def test_speed_sets_the_step_of_the_next_move() -> None:
    board = powered_board()
    assert exchange(board, Speed(100)) == []
    recorder = Recorder()
    board.subscribe(recorder)
    since = board.now
    exchange(board, Coordinate(MessageId.Q0, 60))
    values = [v[0] for c, v in recorder.matches() if c >= since]
    assert values[1] - values[0] == -speed_counts(100)


def test_startpos_returns_to_the_start_position() -> None:
    board = powered_board()
    exchange(board, Coordinate(MessageId.X, 200))
    replies = exchange(board, Command(MessageId.STARTPOS))
    assert replies == [Pose(*START_POSE.to_wire()), Angles(*_ik().to_wire())]
    assert board.match_values() == joint_matches(_ik())
    assert board.pose() == START_POSE


def test_pwmoff_goes_to_start_then_switches_the_servos_off() -> None:
    board = powered_board()
    exchange(board, Coordinate(MessageId.Z, 120))
    board.send_message(Command(MessageId.PWMOFF))
    board.run_for(ms(100))
    assert board.outputs_enabled()  # still on the way back
    assert board.run_until_idle(ms(3_000))
    assert not board.outputs_enabled()
    assert board.match_values() == joint_matches(_ik())
    board.run_for(ms(300))
    assert board.state().led is LedState.OFF and not board.led()


def _pwmoff_then(board: Board, message: Message) -> None:
    """PWMOFF from a pose off the start position, ``message`` 60 ms later (the arm still on
    its way home), then run until idle."""
    exchange(board, Coordinate(MessageId.Z, 120))
    board.send_message(Command(MessageId.PWMOFF))
    board.run_for(ms(60))
    assert board.state().pwm_actual != board.state().pwm_target
    board.send_message(message)
    assert board.run_until_idle(ms(5_000))
    board.run_for(ms(300))


@pytest.mark.parametrize(
    ("message", "q"),
    [
        (Coordinate(MessageId.X, 200), _ik(x=200)),
        (Command(MessageId.STARTPOS), _ik()),
        (Command(MessageId.PWMON), _ik()),
        (Coordinate(MessageId.Q0, 30), _ik()._replace(q0=30 * CENTI)),
        (Coordinate(MessageId.GRIP, 30), _ik()._replace(q5=30)),
    ],
    ids=["X", "STARTPOS", "PWMON", "Q0", "GRIP"],
)
def test_a_new_target_before_arrival_cancels_a_pending_pwmoff(
    message: Message, q: JointAngles
) -> None:
    board = powered_board()
    _pwmoff_then(board, message)
    assert board.outputs_enabled()
    assert board.match_values() == joint_matches(q)
    assert board.state().led is LedState.ON and board.led()
    assert not board.state().pwm_off_pending and not board.state().pwm_off_request


def test_a_program_before_arrival_cancels_a_pending_pwmoff() -> None:
    board = powered_board()
    command = ProgramCommand(250, 0, 215, 0, 0, 22, 50, 100)
    _pwmoff_then(board, Program([command]))
    assert board.outputs_enabled()
    assert board.match_values() == joint_matches(_ik(x=250))


def test_an_unreachable_request_before_arrival_keeps_the_pending_pwmoff() -> None:
    board = powered_board()
    _pwmoff_then(board, Coordinate(MessageId.X, 900))
    assert not board.outputs_enabled()
    assert board.match_values() == joint_matches(_ik())


def _actual_at_switch_off(board: Board, packet: bytes, at: int) -> list[tuple[int, ...]]:
    """Send ``packet`` at cycle ``at``, run until idle: the actual match values each time the
    outputs were switched off."""
    actual: list[tuple[int, ...]] = []

    def watch(event: object) -> None:
        if isinstance(event, OutputsEnabledChanged) and event.mask == 0:
            actual.append(board.state().pwm_actual)

    board.subscribe(watch)
    board.send(packet, at=at)
    assert board.run_until_idle(ms(3_000))
    return actual


def test_pwmoff_just_before_a_timer_firing_switches_off_only_at_the_start_position() -> None:
    # MAIN sets the start position's targets ~131 us after SCOM took PWMOFF (inverse
    # kinematics, match values); a SpeedControlTimer firing in between must not see the arm
    # "arrived" at its old targets and switch the servos off there.
    packet = frame(Command(MessageId.PWMOFF))
    length = math.floor(len(packet) * FRAME_CYCLES)
    home = joint_matches(_ik())
    for offset in range(-16_000, 3_000, 1_000):
        board = powered_board()
        exchange(board, Coordinate(MessageId.Z, 120))
        firing = (board.now // ms(20) + 5) * ms(20)
        at = firing + offset - length
        assert _actual_at_switch_off(board, packet, at) == [home], f"{offset} from a firing"


def test_pwmoff_again_after_a_cancelled_one_switches_off_at_the_start_position() -> None:
    board = powered_board()
    _pwmoff_then(board, Coordinate(MessageId.X, 200))
    exchange(board, Command(MessageId.PWMOFF))
    assert not board.outputs_enabled()
    assert board.match_values() == joint_matches(_ik())
    board.run_for(ms(300))
    assert board.state().led is LedState.OFF and not board.led()


@pytest.mark.parametrize(
    ("message", "reason"),
    [
        (Coordinate(MessageId.X, 900), REASON_TOO_FAR),
        (Coordinate(MessageId.GRIP, 40), REASON_GRIP),
        (Coordinate(MessageId.ALPHA, 95), REASON_JOINT[4]),
        (Coordinate(MessageId.Q1, 10), REASON_JOINT[1]),
    ],
)
def test_unreachable_target_holds_the_arm_blinks_and_logs_the_reason(
    message: Coordinate, reason: str
) -> None:
    board = powered_board()
    before = board.match_values()
    recorder = Recorder()
    board.subscribe(recorder)
    assert exchange(board, message) == [Logger(reason)]
    board.run_for(ms(1_100))
    assert board.match_values() == before
    assert board.state().led is LedState.BLINK
    toggles = [e.cycle for e in recorder.events if isinstance(e, PinLevelChanged)]
    assert len(toggles) >= 4
    assert all(b - a == ms(250) for a, b in itertools.pairwise(toggles))
    # A reachable target afterwards: steady light again.
    exchange(board, Coordinate(MessageId.X, 280))
    exchange(board, Coordinate(MessageId.GRIP, 22))
    exchange(board, Coordinate(MessageId.ALPHA, 0))
    exchange(board, Coordinate(MessageId.Q1, -90))
    board.run_for(ms(300))
    assert board.state().led is LedState.ON and board.led()


def test_replies_leave_after_the_table4_computation_times() -> None:
    board = powered_board()
    recorder = Recorder()
    board.subscribe(recorder)
    exchange(board, Coordinate(MessageId.X, 260))
    exchange(board, Coordinate(MessageId.Q0, 20))
    received, sent = recorder.received(), recorder.sent()
    ends = [e.cycle for e in received if e.byte == 0xC0][1::2]  # each packet's closing END
    first_sent = next(s.cycle for s in sent if s.cycle > ends[0])
    config = DEFAULT_CONFIG
    # X: inverse kinematics + angles -> PWM, then the first byte's character time.
    assert first_sent == ends[0] + config.ik_cycles + config.angles_to_pwm_cycles + math.floor(
        FRAME_CYCLES
    )
    # Q0: angles -> PWM + forward kinematics.
    first_sent = next(s.cycle for s in sent if s.cycle > ends[1])
    assert first_sent == ends[1] + config.angles_to_pwm_cycles + config.fk_cycles + math.floor(
        FRAME_CYCLES
    )


def _first_latch_after_x(end_of_packet: int) -> int:
    """Cycle of the first match value change for an X packet ending at ``end_of_packet``."""
    board = powered_board()
    recorder = Recorder()
    board.subscribe(recorder)
    packet = frame(Coordinate(MessageId.X, 250))
    board.send(packet, at=end_of_packet - math.ceil(len(packet) * FRAME_CYCLES))
    board.run_until(end_of_packet + ms(200))
    assert recorder.received()[-1].cycle in range(end_of_packet - 1, end_of_packet + 1)
    return recorder.matches()[0][0]


def test_speed_timer_skips_its_period_while_a_task_holds_the_mutex() -> None:
    # SpeedControlTimer fires at every multiple of 20 ms. An X packet ending 4 ms before a
    # firing: MAIN has set the targets and sent ANGLES by then, the ramp starts at once.
    # Ending 1 ms before: MAIN holds the mutex for the ANGLES transmission (~3 ms) at the
    # firing, which skips that period: the ramp starts 20 ms later.
    firing = ms(3_000)
    early = _first_latch_after_x(firing - ms(4))
    late = _first_latch_after_x(firing - ms(1))
    assert late - early == ms(20)


def test_task_list_during_operation_has_the_fig28_rows() -> None:
    board = powered_board()
    for message in (Coordinate(MessageId.X, 250), Coordinate(MessageId.Q0, 10), Speed(80)):
        exchange(board, message)
    replies = exchange(board, Command(MessageId.QTASKLIST))
    assert len(replies) == 1 and isinstance(replies[0], TaskList)
    # Same rows; AUTO and MAIN, both suspended, come in the order the kernel's suspended
    # list holds them (MAIN re-blocked last here).
    assert sorted(replies[0].text.splitlines()) == sorted(FIG28.splitlines())


def test_a_refused_joint_request_does_not_leak_into_later_moves() -> None:
    board = powered_board()
    assert exchange(board, Coordinate(MessageId.Q0, 20_000)) == [Logger(REASON_JOINT[0])]
    assert board.joints() == _ik()
    # Straight above the base the inverse kinematics keeps the commanded q0 (0), not 20 000.
    exchange(board, Coordinate(MessageId.X, 0))
    replies = exchange(board, Coordinate(MessageId.Y, 0))
    assert len(replies) == 1 and board.joints().q0 == 0
    # A move that succeeds makes the commanded joints the request again.
    q = board.joints()._replace(q1=-8000)
    assert exchange(board, Coordinate(MessageId.Q1, -80)) == [
        Pose(*forward_kinematics(q).to_wire())
    ]
