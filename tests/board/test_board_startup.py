"""Power-on: start-up order, the first run of MainControlTask, the Fig. 28 dump and heap."""

from __future__ import annotations

import math

from board_helpers import FIG28, FRAME_CYCLES, Recorder, exchange

from al5d_fw.board import Board, ms
from al5d_fw.firmware.common import START_POSE, JointAngles, LedState
from al5d_fw.firmware.common_h import DEFAULT_CONFIG, FirmwareConfig
from al5d_fw.firmware.kinematic import inverse_kinematics
from al5d_fw.firmware.pwm import NEUTRAL_MATCHES, joint_matches
from al5d_fw.protocol import (
    Angles,
    Command,
    Coordinate,
    FreeHeap,
    MessageId,
    Pose,
    TaskList,
    frame,
)
from al5d_fw.rtos.config import FreeRTOSConfig
from al5d_fw.rtos.trace import TraceEvent

_START = inverse_kinematics(START_POSE, 0)
assert isinstance(_START, JointAngles)
START_Q = _START


def test_power_on_sends_the_start_pose_and_its_angles_back_to_back() -> None:
    board = Board()
    board.run_for(ms(20))
    xyzabg = Pose(*START_POSE.to_wire())
    angles = Angles(*START_Q.to_wire())
    assert board.messages() == [xyzabg, angles]
    # MAIN's first run: inverse kinematics (105 us) and angles -> PWM (28 us), then both
    # packets leave back to back, each byte one 8N1 character after the previous one.
    write = DEFAULT_CONFIG.ik_cycles + DEFAULT_CONFIG.angles_to_pwm_cycles
    first, second = len(frame(xyzabg)), len(frame(angles))
    assert [reply.cycle for reply in board.replies] == [
        write + math.floor(first * FRAME_CYCLES),
        write + math.floor((first + second) * FRAME_CYCLES),
    ]
    assert bytes(board.tx_bytes) == frame(xyzabg) + frame(angles)


def test_power_on_leaves_pwm_off_led_off_and_the_arm_at_neutral() -> None:
    board = Board()
    assert board.match_values() == NEUTRAL_MATCHES
    board.run_for(ms(1_000))
    assert not board.outputs_enabled()
    assert board.pulse_widths_us() == (0,) * 6
    assert not board.led()
    assert board.state().led is LedState.OFF
    # The start pose's own match values are a few counts off neutral: the ramp runs there
    # with the outputs off.
    assert joint_matches(START_Q) != NEUTRAL_MATCHES
    assert board.match_values() == joint_matches(START_Q)
    assert board.idle()


def test_task_list_after_power_on_is_fig28() -> None:
    board = Board()
    board.run_for(ms(100))
    assert exchange(board, Command(MessageId.QTASKLIST)) == [TaskList(FIG28)]
    assert len(FIG28) == 99


def test_free_heap_is_3008_and_task_lists_do_not_leak() -> None:
    board = Board()
    board.run_for(ms(100))
    assert exchange(board, Command(MessageId.QFREEHEAP)) == [FreeHeap(3008)]
    exchange(board, Command(MessageId.QTASKLIST))
    assert exchange(board, Command(MessageId.QFREEHEAP)) == [FreeHeap(3008)]


def test_without_the_calibration_allocation_the_heap_shows_3832() -> None:
    board = Board(config=FirmwareConfig(heap_calibration_bytes=0))
    board.run_for(ms(100))
    assert exchange(board, Command(MessageId.QFREEHEAP)) == [FreeHeap(3832)]


def test_same_inputs_give_the_same_outputs_byte_for_byte() -> None:
    def session() -> tuple[bytes, list[object]]:
        board = Board()
        recorder = Recorder()
        board.subscribe(recorder)
        board.send_message(Command(MessageId.PWMON), at=ms(15))
        board.send(bytes(range(0, 256, 7)), at=ms(40))
        board.send_message(Command(MessageId.QTASKLIST), at=ms(90))
        board.run_for(ms(1_500))
        return bytes(board.tx_bytes), recorder.events

    assert session() == session()


def test_heap_scheme_is_a_configuration_choice() -> None:
    # heap_1 never frees: each vTaskList loses its 6 x 32-byte status buffer.
    for scheme, figures in ((1, [3192, 3000, 2808]), (2, [3008] * 3), (4, [3000] * 3)):
        board = Board(config=FirmwareConfig(kernel=FreeRTOSConfig(heap=scheme)))
        board.run_for(ms(50))
        seen = []
        for _ in range(3):
            (free_heap,) = exchange(board, Command(MessageId.QFREEHEAP))
            assert isinstance(free_heap, FreeHeap)
            seen.append(free_heap.free_bytes)
            exchange(board, Command(MessageId.QTASKLIST))
        assert seen == figures


def test_fast_forward_and_stepped_ticks_give_the_same_session() -> None:
    def session(fast_forward: bool) -> tuple[bytes, list[object], list[TraceEvent]]:
        trace: list[TraceEvent] = []
        board = Board(trace=trace.append, fast_forward=fast_forward)
        recorder = Recorder()
        board.subscribe(recorder)
        board.send_message(Command(MessageId.PWMON), at=ms(15))
        board.send_message(Coordinate(MessageId.X, 260), at=ms(300))
        board.send_message(Command(MessageId.QTASKLIST), at=ms(700))
        board.run_for(ms(1_200))
        return bytes(board.tx_bytes), recorder.events, trace

    fast, stepped = session(True), session(False)
    assert fast == stepped
    assert len(fast[2]) > 1_000


def test_a_task_list_longer_than_100_bytes_is_cut_to_its_first_100() -> None:
    deep = {"SCOM": 170, "IDLE": 141, "LEDB": 137, "Tmr Svc": 167, "AUTO": 170, "MAIN": 164}
    board = Board(config=FirmwareConfig(stack_profile=deep))
    board.run_for(ms(100))
    full = FIG28.replace("\t70\t", "\t170\t").replace("\t41\t", "\t141\t")
    full = (
        full.replace("\t37\t", "\t137\t").replace("\t67\t", "\t167\t").replace("\t64\t", "\t164\t")
    )
    assert len(full) == 105
    assert exchange(board, Command(MessageId.QTASKLIST)) == [TaskList(full[:100])]


def test_systick_is_programmed_by_the_port_and_agrees_with_the_kernel_tick() -> None:
    board = Board()
    board.run_until(ms(5) + 12_345)
    assert board.systick.tick_period() == 100_000
    assert board.systick.next_tick() == ms(6)
    assert board.systick.read_val() == 100_000 - 12_345
    assert board.kernel.tick_count == 5
    board.reset()
    assert board.systick.tick_period() == board.kernel.config.cycles_per_tick
