"""The view's model without a browser: the arm's geometry against the reference forward
kinematics, which servos are driven, mode and program from the packets, task states from a
verbose trace against the kernel itself, the debugger reads of serve --view, trace frames."""

from __future__ import annotations

import math
import random
from pathlib import Path

import pytest
from view_helpers import GOLDEN, PwmHistory

from al5d_fw.analysis.reference import forward
from al5d_fw.analysis.servo import match_to_joint
from al5d_fw.board import Board, ms
from al5d_fw.firmware.common import L0, L1, L2, L3, L4
from al5d_fw.firmware.pwm import NEUTRAL_MATCHES
from al5d_fw.host.program_file import load_program
from al5d_fw.protocol import Command, Coordinate, MessageId
from al5d_fw.trace import TraceEvent, TraceFormatError, TraceRecorder
from al5d_fw.view.frames import FRAME_CYCLES, read_frames
from al5d_fw.view.live import firmware_watch, task_rows
from al5d_fw.view.model import POINT_NAMES, ViewModel, arm_points, drawn_joints, render


def _distance(a: tuple[float, ...], b: tuple[float, ...]) -> float:
    return math.dist(a[:3], b[:3])


def test_the_tip_is_the_reference_forward_kinematics_and_the_links_have_their_lengths() -> None:
    generator = random.Random(5)
    for _ in range(500):
        q = (
            generator.uniform(-90, 90),
            generator.uniform(-180, 0),
            generator.uniform(0, 180),
            generator.uniform(-90, 90),
            generator.uniform(-90, 90),
            generator.uniform(7, 37),
        )
        arm = arm_points(q)
        x, y, z, _, _, _ = forward(*q)
        assert arm.chain[-1][:3] == pytest.approx((x, y, z), abs=1e-9)
        lengths = [_distance(a, b) for a, b in zip(arm.chain, arm.chain[1:], strict=False)]
        assert lengths == pytest.approx([L0, L1, L2, L3, L4], abs=1e-9)
        (_, tip_a), (_, tip_b) = arm.jaws
        assert _distance(tip_a, tip_b) == pytest.approx(q[5], abs=1e-9)
        for point in (*arm.chain, *(end for jaw in arm.jaws for end in jaw)):
            c0, s0 = math.cos(math.radians(q[0])), math.sin(math.radians(q[0]))
            assert point[3] == pytest.approx(point[0] * c0 + point[1] * s0, abs=1e-9)


def _event(cycle: int, kind: str, **fields: str) -> TraceEvent:
    return TraceEvent(cycle, kind, tuple(fields.items()))


def _pwm_start(model: ViewModel) -> None:
    model.feed(_event(0, "pwm", ch="0", value="500000"))
    for channel, value in enumerate(NEUTRAL_MATCHES, 1):
        model.feed(_event(0, "pwm", ch=str(channel), value=str(value)))
    model.feed(_event(0, "pwm_counter", action="pwm_on", tc="0"))
    model.feed(_event(0, "pwm_counter", action="start", tc="0"))


def test_a_servo_is_drawn_where_it_was_last_driven() -> None:
    model = ViewModel()
    _pwm_start(model)
    model.feed(_event(0, "pwm_enable", mask="0x00"))
    assert model.state(0).driven == (False,) * 6
    assert model.state(0).drawn == NEUTRAL_MATCHES  # never driven: at its match value
    model.feed(_event(10, "pwm_enable", mask="0x7E"))
    model.feed(_event(20, "pwm", ch="1", value="30000"))
    assert model.state(20).driven == (True,) * 6
    assert model.state(20).drawn[0] == 30000
    model.feed(_event(30, "pwm_enable", mask="0x7C"))  # channel 1 off
    model.feed(_event(40, "pwm", ch="1", value="40000"))
    state = model.state(40)
    assert state.driven == (False,) + (True,) * 5
    assert (state.matches[0], state.drawn[0]) == (40000, 30000)  # no pulses: it stays
    model.feed(_event(50, "reset", cause="pin"))
    state = model.state(50)
    assert state.driven == (False,) * 6 and state.resets == 1
    assert state.drawn[0] == 30000 and state.drawn[1] == NEUTRAL_MATCHES[1]
    assert drawn_joints(state)[0] == match_to_joint(0, 30000)


def _packet(model: ViewModel, cycle: int, direction: str, name: str, **fields: str) -> None:
    model.feed(_event(cycle, "packet", dir=direction, name=name, **fields))


def test_mode_and_program_follow_the_rx_packets() -> None:
    model = ViewModel()
    assert (model.mode, model.program.commands) == ("STARTPOS", 0)
    steps = [
        ("X", {"value": "250"}, "XYZ"),
        ("GRIP", {"value": "20"}, "ALPHAGRIP"),
        ("Q2", {"value": "40"}, "ANGLES"),
        ("bad", {"reason": "crc_mismatch", "text": "t", "raw_id": "0x01"}, "ANGLES"),
        ("SPEED", {"percent": "50"}, "ANGLES"),
        ("INSTR", {"commands": "2", "cmd1": "1,2,3,4,5,6,7,8", "cmd2": "1,2,3,4,5,6,7,8"}, "AUTO"),
        ("CYCLIC", {}, "AUTO"),
        ("PAUSE", {}, "AUTO"),
    ]
    for cycle, (name, fields, mode) in enumerate(steps):
        _packet(model, cycle, "rx", name, **fields)
        assert model.mode == mode, name
    assert (model.program.commands, model.program.cyclic, model.program.paused) == (2, True, True)
    _packet(model, 20, "tx", "XYZABG", x="1", y="2", z="3", alpha="0", beta="0", grip="22")
    assert model.mode == "AUTO"  # replies do not set it
    _packet(model, 21, "rx", "PWMOFF")
    assert model.mode == "STARTPOS" and model.program.commands == 2
    model.feed(_event(22, "reset", cause="message"))
    assert (model.mode, model.program.commands, model.program.cyclic) == ("STARTPOS", 0, False)
    rows = model.state(22).packets
    assert [row.seq for row in rows] == list(range(1, 11))
    assert rows[-2].text == " x=1 y=2 z=3 alpha=0 beta=0 grip=22"


def test_task_states_of_a_verbose_trace_are_the_kernels() -> None:
    """The k.* rule, applied to the recorder's own events as they come, gives at every
    millisecond the task table the kernel itself has."""
    model = ViewModel(tasks=True)
    recorder = TraceRecorder(model.feed, verbose=True)
    board = Board(trace=recorder.kernel_sink)
    recorder.attach(board)
    assert model.state(0).tasks is not None  # creations before attach are not in the trace
    board.send_message(Command(MessageId.PWMON))
    board.send_message(Coordinate(MessageId.X, 250), at=ms(100))
    board.send_message(Command(MessageId.QTASKLIST), at=ms(200))
    board.send_message(Command(MessageId.RESET), at=ms(300))
    board.send_message(Command(MessageId.QFREEHEAP), at=ms(400))
    compared = 0
    for millisecond in range(1, 500):
        board.run_until(ms(millisecond))
        tasks = model.state(board.now).tasks
        if tasks:  # the names are known from the first k.create on (and after a reset)
            assert tasks == task_rows(board.kernel), millisecond
            compared += 1
    assert compared >= 190  # from the reset at 300 ms on at least


def test_a_verbose_golden_trace_gives_task_states_and_a_plain_one_none() -> None:
    verbose = read_frames(GOLDEN / "tasklist_freeheap.trace")
    last = verbose.states[-1].tasks
    assert last is not None
    assert [row.name for row in last] == ["LEDB", "SCOM", "MAIN", "AUTO", "IDLE", "Tmr Svc"]
    assert read_frames(GOLDEN / "pick_and_place.trace").states[-1].tasks is None


def test_the_debugger_watch_follows_the_running_program_command() -> None:
    program = load_program(GOLDEN / "pick_and_place.txt")
    board = Board()
    board.send_message(Command(MessageId.PWMON))
    assert board.run_until_idle(ms(3_000))
    assert firmware_watch(board.firmware)[0] == "STARTPOS"
    board.send_message(program)
    seen: list[int] = []
    for _ in range(2_200):
        board.run_for(ms(10))
        mode, watch = firmware_watch(board.firmware)
        assert watch.commands in (0, len(program.commands)) and not watch.cyclic
        if watch.running is not None:
            assert mode == "AUTO"
            command = program.commands[watch.running - 1]
            assert watch.command == ",".join(str(value) for value in command.values())
            if not seen or seen[-1] != watch.running:
                seen.append(watch.running)
    assert seen == list(range(1, 26))
    assert firmware_watch(board.firmware)[1].running is None  # the run is over


def test_frames_sample_the_trace_on_the_pwm_grid() -> None:
    trace = GOLDEN / "pick_and_place.trace"
    frames = read_frames(trace)
    history = PwmHistory(trace)
    assert frames.start == 0 and frames.end % FRAME_CYCLES == 0
    assert all(cycle % FRAME_CYCLES == 0 for cycle in frames.cycles)
    assert len(frames.states) < frames.end // FRAME_CYCLES  # idle stretches cost nothing
    for cycle in range(0, frames.end + 1, 37 * FRAME_CYCLES):
        state = frames.at(cycle)
        assert state is not None
        values, mask = history.at(cycle, inclusive=True)
        assert list(state.matches) == values and state.enabled == mask
    states, packets = frames.window(ms(5_000), ms(15_000))
    assert states[0].cycle <= ms(5_000) < states[1].cycle and states[-1].cycle < ms(15_000)
    assert [row.seq for row in packets] == sorted({row.seq for s in states for row in s.packets})
    points = render(states[0])["points"]
    assert isinstance(points, dict) and set(points) == set(POINT_NAMES)


@pytest.mark.parametrize(
    ("line", "reason"),
    [
        ("0 0 pwm ch=1 value=abc", "line 7: pwm value='abc' is not an integer"),
        ("0 0 pwm ch=9 value=1", "line 7: pwm ch=9 is not a PWM1 channel (0..6)"),
        ("0 0 pwm_enable", "line 7: pwm_enable event without field mask"),
        ("0 0 led level=2", "line 7: led level=2 is not 0 or 1"),
    ],
)
def test_a_malformed_event_names_its_line(tmp_path: Path, line: str, reason: str) -> None:
    header = (GOLDEN / "pick_and_place.trace").read_text().splitlines()[:6]
    trace = tmp_path / "bad.trace"
    trace.write_text("\n".join([*header, line]) + "\n")
    with pytest.raises(TraceFormatError) as failure:
        read_frames(trace)
    assert str(failure.value) == f"{trace}: {reason}"
