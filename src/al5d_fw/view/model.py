"""What the view page shows, built from trace events (docs/viewing.md, "The live view").

:class:`ViewModel` takes trace events (:class:`~al5d_fw.trace.TraceEvent`: live, from a
:class:`~al5d_fw.trace.TraceRecorder` on the board; played back, from a
:class:`~al5d_fw.trace.TraceReader`) and keeps the board's observable outputs: MR0 and the
effective MR1..MR6 (PWM counts), the output enables, the PWM mode and counter, the LED, the
resets and the last packets both ways. From these alone it decides which servo gets pulses
and at which match value each one was last driven: what a real arm would do.

Mode and program, as the packets show them (the player's rule; ``serve --view`` reads the
firmware's own globals instead): an rx packet sets the mode the firmware gives it (X, Y, Z,
BETA: XYZ; ALPHA, GRIP: ALPHAGRIP; Q0..Q3: ANGLES; INSTR: AUTO; STARTPOS, PWMON, PWMOFF:
STARTPOS; the tables of :mod:`al5d_fw.firmware.serial_com`); INSTR loads its commands and
clears the pause, ONCE / CYCLIC and PAUSE / CONTINUE set those flags; a rejected packet
changes nothing; a reset returns to the power-on values (STARTPOS, no program). Which
command a program is at is not in the packets: only the live view shows it.

Task states come from the kernel events of a verbose trace: ``k.create`` of a task makes it
Ready, ``k.switch`` makes ``to`` Running (and ``from`` Ready unless a ``k.state`` just said
otherwise), ``k.start`` makes the running task Running, ``k.state`` gives the other states
and the event list waited on, ``k.inherit`` / ``k.disinherit`` the priority; a reset clears
them. Without kernel events there are none (the page says a verbose trace is needed).

:func:`render` turns a :class:`ViewState` into the page's JSON: joint angles by
:func:`~al5d_fw.analysis.servo.match_to_joint` (Table 5 inverted) and joint positions by the
float64 forward kinematics of :func:`al5d_fw.analysis.reference.forward`, point by point.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

from al5d_fw.analysis.servo import Joints, match_to_joint
from al5d_fw.firmware.common import L0, L1, L2, L3, L4, Mode
from al5d_fw.firmware.pwm import CALIBRATION
from al5d_fw.firmware.serial_com import JOINT_FIELDS, POSE_FIELDS, START_COMMANDS
from al5d_fw.protocol import MessageId
from al5d_fw.trace.events import TraceEvent
from al5d_fw.trace.format import fields_text

SERVOS = 6
"""Servo channels PWM1.1..6 (joints q0..q5)."""
PACKETS_KEPT = 30
"""Packets a state carries (the newest, both directions together)."""
JAW_MM = 30.0
"""Length of a drawn gripper jaw, mm (the drawing's, not a measured part)."""

_MODES: dict[MessageId, Mode] = {
    **{message: mode for message, (_, mode) in POSE_FIELDS.items()},
    **dict.fromkeys(JOINT_FIELDS, Mode.ANGLES),
    **dict.fromkeys(START_COMMANDS, Mode.STARTPOS),
    MessageId.INSTR: Mode.AUTO,
}
"""The mode an accepted rx packet gives the firmware (SerialCOMTask's tables)."""


@dataclass(frozen=True, slots=True)
class PacketRow:
    """A decoded packet: ``seq`` (1, 2, ... in order), ``cycle``, ``direction`` ``rx`` (host
    to board) or ``tx``, ``name`` (the MessageId name, ``bad`` for a rejected one) and
    ``text``: its other fields as the trace writes them (`` q0=0 q1=-90 ...``)."""

    seq: int
    cycle: int
    direction: str
    name: str
    text: str


@dataclass(frozen=True, slots=True)
class TaskRow:
    """One task: name, task number, priority, state (``running``, ``ready``, ``blocked``,
    ``suspended``, ``deleted``) and the event list it waits in (None: none, or unknown)."""

    name: str
    number: int
    priority: int
    state: str
    waits_on: str | None = None


@dataclass(frozen=True, slots=True)
class ProgramView:
    """The program: ``commands`` loaded, ``cyclic``, ``paused``; ``running`` the number
    (1..) of the command AutModeTask is carrying out and ``command`` its
    ``x,y,z,alpha,beta,grip,speed,delay`` (None when not running or not known)."""

    commands: int = 0
    cyclic: bool = False
    paused: bool = False
    running: int | None = None
    command: str | None = None


@dataclass(frozen=True, slots=True)
class ViewState:
    """Everything the page shows at virtual time ``cycle`` (CPU cycles at 100 MHz); immutable,
    so it can cross from the board thread to the web thread.

    ``period`` MR0 and ``matches`` the effective MR1..MR6 (PWM counts, 25 MHz); ``enabled``
    the PCR output enables (bit n: channel n); ``driven`` which servos get pulses now;
    ``drawn`` the match value each servo is drawn at (PWM counts); ``led`` lit;
    ``mode`` the firmware's mode name; ``program``; ``tasks`` (None: not known);
    ``packets`` the newest :data:`PACKETS_KEPT`; ``resets`` board resets so far."""

    cycle: int
    period: int
    matches: tuple[int, ...]
    enabled: int
    driven: tuple[bool, ...]
    drawn: tuple[int, ...]
    led: bool
    mode: str
    program: ProgramView
    tasks: tuple[TaskRow, ...] | None
    packets: tuple[PacketRow, ...]
    resets: int


class ViewModel:
    """The observable state of one board from its trace events (:meth:`feed`, in order);
    ``tasks``: follow the kernel events of a verbose trace. ``version`` grows with every
    change the page would show. Events with missing or malformed fields raise ValueError."""

    def __init__(self, tasks: bool = False) -> None:
        self.version = 0
        self.resets = 0
        self.period = 0
        self.matches = [0] * SERVOS
        self.enabled = 0
        self.pwm_mode = False
        self.counting = False
        self.led = False
        self.mode = Mode.STARTPOS.value
        self.program = ProgramView()
        self._held = [0] * SERVOS
        self._packets: deque[PacketRow] = deque(maxlen=PACKETS_KEPT)
        self._packets_tuple: tuple[PacketRow, ...] = ()
        self._seq = 0
        self._tasks: dict[str, TaskRow] = {}
        self._tasks_tuple: tuple[TaskRow, ...] | None = () if tasks else None
        self._handlers: dict[str, Callable[[TraceEvent], None]] = {
            "pwm": self._pwm,
            "pwm_enable": self._pwm_enable,
            "pwm_counter": self._pwm_counter,
            "led": self._led,
            "packet": self._packet,
            "reset": self._reset,
        }
        if tasks:
            self._handlers |= {
                "k.create": self._k_create,
                "k.switch": self._k_switch,
                "k.start": self._k_start,
                "k.state": self._k_state,
                "k.inherit": self._k_priority,
                "k.disinherit": self._k_priority,
            }

    def feed(self, event: TraceEvent) -> None:
        """Take one event (kinds the view does not show are ignored)."""
        handler = self._handlers.get(event.kind)
        if handler is not None:
            handler(event)

    # ------------------------------------------------------------ PWM, LED, resets

    def driven(self) -> tuple[bool, ...]:
        """Which servos get pulses now: PWM mode on, the counter running, the output enabled
        and a match value strictly between 0 and MR0 (otherwise the pin stays low or high)."""
        on = self.pwm_mode and self.counting
        return tuple(
            on and bool(self.enabled >> (joint + 1) & 1) and 0 < match < self.period
            for joint, match in enumerate(self.matches)
        )

    def _outputs_changed(self) -> None:
        for joint, driven in enumerate(self.driven()):
            if driven:
                self._held[joint] = self.matches[joint]
        self.version += 1

    def _pwm(self, event: TraceEvent) -> None:
        channel, value = event.integer("ch"), event.integer("value")
        if channel == 0:
            self.period = value
        elif 1 <= channel <= SERVOS:
            self.matches[channel - 1] = value
        else:
            raise ValueError(f"pwm ch={channel} is not a PWM1 channel (0..6)")
        self._outputs_changed()

    def _pwm_enable(self, event: TraceEvent) -> None:
        self.enabled = event.integer("mask")
        self._outputs_changed()

    def _pwm_counter(self, event: TraceEvent) -> None:
        action = event.text("action")
        if action in ("pwm_on", "pwm_off"):
            self.pwm_mode = action == "pwm_on"
        elif action in ("start", "stop", "reset"):
            self.counting = action == "start"
        else:
            raise ValueError(f"pwm_counter action={action} is not a pwm_counter action")
        self._outputs_changed()

    def _led(self, event: TraceEvent) -> None:
        level = event.text("level")
        if level not in ("0", "1"):
            raise ValueError(f"led level={level} is not 0 or 1")
        self.led = level == "1"
        self.version += 1

    def _reset(self, event: TraceEvent) -> None:
        """Every peripheral to its reset value; the servos stay where they were driven."""
        self.resets += 1
        self.period, self.matches, self.enabled = 0, [0] * SERVOS, 0
        self.pwm_mode = self.counting = self.led = False
        self.mode, self.program = Mode.STARTPOS.value, ProgramView()
        if self._tasks_tuple is not None:  # following the tasks
            self._tasks.clear()
            self._tasks_changed()
        self.version += 1

    # ------------------------------------------------------------ packets, mode, program

    def _packet(self, event: TraceEvent) -> None:
        direction, name = event.text("dir"), event.text("name")
        rest = tuple(item for item in event.fields if item[0] not in ("dir", "name"))
        self._seq += 1
        self._packets.append(PacketRow(self._seq, event.cycle, direction, name, fields_text(rest)))
        self._packets_tuple = tuple(self._packets)
        self.version += 1
        if direction == "rx" and name in MessageId.__members__:
            self._rx_message(MessageId[name], event)

    def _rx_message(self, message: MessageId, event: TraceEvent) -> None:
        mode = _MODES.get(message)
        if mode is not None:
            self.mode = mode.value
        program = self.program
        if message is MessageId.INSTR:
            program = ProgramView(event.integer("commands"), program.cyclic)
        elif message in (MessageId.ONCE, MessageId.CYCLIC):
            program = ProgramView(program.commands, message is MessageId.CYCLIC, program.paused)
        elif message in (MessageId.PAUSE, MessageId.CONTINUE):
            program = ProgramView(program.commands, program.cyclic, message is MessageId.PAUSE)
        self.program = program

    # ------------------------------------------------------------ kernel events

    def _tasks_changed(self) -> None:
        rows = sorted(self._tasks.values(), key=lambda row: row.number)
        self._tasks_tuple = tuple(rows)
        self.version += 1

    def _set_task(self, name: str, state: str, waits_on: str | None = None) -> None:
        row = self._tasks.get(name)
        if row is not None and (row.state, row.waits_on) != (state, waits_on):
            self._tasks[name] = TaskRow(row.name, row.number, row.priority, state, waits_on)
            self._tasks_changed()

    def _k_create(self, event: TraceEvent) -> None:
        if event.text("kind") not in ("task", "kernel_task"):
            return
        name = event.text("name")
        number, priority = event.integer("number"), event.integer("priority")
        self._tasks[name] = TaskRow(name, number, priority, "ready")
        self._tasks_changed()

    def _k_switch(self, event: TraceEvent) -> None:
        before = self._tasks.get(event.text("from"))
        if before is not None and before.state == "running":
            self._set_task(before.name, "ready")
        self._set_task(event.text("to"), "running")

    def _k_start(self, event: TraceEvent) -> None:
        self._set_task(event.text("task"), "running")

    def _k_state(self, event: TraceEvent) -> None:
        on = event.text("on")
        self._set_task(event.text("subject"), event.text("state"), None if on == "none" else on)

    def _k_priority(self, event: TraceEvent) -> None:
        row = self._tasks.get(event.text("holder"))
        if row is not None:
            priority = event.integer("to")
            self._tasks[row.name] = TaskRow(row.name, row.number, priority, row.state, row.waits_on)
            self._tasks_changed()

    # ------------------------------------------------------------ snapshots

    def state(
        self,
        cycle: int,
        tasks: tuple[TaskRow, ...] | None = None,
        mode: str | None = None,
        program: ProgramView | None = None,
    ) -> ViewState:
        """The state now, labelled ``cycle``; ``tasks``, ``mode`` and ``program`` replace the
        model's own (what the live view reads from the kernel and the firmware)."""
        driven = self.driven()
        drawn = tuple(
            self._held[joint] or _undriven_match(joint, self.matches[joint], self.period)
            for joint in range(SERVOS)
        )
        return ViewState(
            cycle=cycle,
            period=self.period,
            matches=tuple(self.matches),
            enabled=self.enabled,
            driven=driven,
            drawn=drawn,
            led=self.led,
            mode=self.mode if mode is None else mode,
            program=self.program if program is None else program,
            tasks=self._tasks_tuple if tasks is None else tasks,
            packets=self._packets_tuple,
            resets=self.resets,
        )


def _undriven_match(joint: int, match: int, period: int) -> int:
    """Where a servo that was never driven is drawn: at its match value if that would give
    pulses, else at Table 5's neutral (PWM counts)."""
    return match if 0 < match < period else CALIBRATION[joint].neutral_match


# ---------------------------------------------------------------- geometry

Point = tuple[float, float, float, float]
"""x, y, z in mm and r, the distance along the arm's plane (x cos q0 + y sin q0), mm."""

POINT_NAMES = ("base", "column", "shoulder", "elbow", "wrist", "tip")
"""The drawn chain: the base on the table, the top of its column (L0 up), the shoulder
pivot (L1 out), the elbow (L2 on), the wrist (L3 on) and the gripper point (L4 on)."""


@dataclass(frozen=True, slots=True)
class ArmPoints:
    """The arm at joint angles ``q`` (q0..q4 degrees, q5 mm): the chain of
    :data:`POINT_NAMES` and the two gripper jaws, each (from, to), all in mm."""

    q: Joints
    chain: tuple[Point, ...]
    jaws: tuple[tuple[Point, Point], tuple[Point, Point]]


def arm_points(q: Joints) -> ArmPoints:
    """The joint positions of eq. 8-9 (:func:`al5d_fw.analysis.reference.forward`) link by
    link; the tip is forward's (x, y, z). The jaws open ``q5`` mm apart across the last link,
    perpendicular to the arm's plane at q4 = 0 and turned by q4 about the link."""
    q0, q1, q2, q3, q4, q5 = q
    a0, a1, a12 = math.radians(q0), math.radians(q1), math.radians(q1 + q2)
    a123 = math.radians(q1 + q2 + q3)
    c0, s0 = math.cos(a0), math.sin(a0)

    def point(r: float, z: float) -> Point:
        return (c0 * r, s0 * r, z, r)

    elbow_r, elbow_z = L1 + L2 * math.cos(a1), L0 - L2 * math.sin(a1)
    wrist_r, wrist_z = elbow_r + L3 * math.cos(a12), elbow_z - L3 * math.sin(a12)
    tip_r, tip_z = wrist_r + L4 * math.cos(a123), wrist_z - L4 * math.sin(a123)
    chain = (
        point(0.0, 0.0),
        point(0.0, float(L0)),
        point(float(L1), float(L0)),
        point(elbow_r, elbow_z),
        point(wrist_r, wrist_z),
        point(tip_r, tip_z),
    )
    along = (c0 * math.cos(a123), s0 * math.cos(a123), -math.sin(a123))
    normal = (c0 * math.sin(a123), s0 * math.sin(a123), math.cos(a123))
    across = (-s0, c0, 0.0)
    a4 = math.radians(q4)
    opening = tuple(
        math.cos(a4) * p + math.sin(a4) * n for p, n in zip(across, normal, strict=True)
    )
    tip = chain[-1][:3]

    def jaw(side: float) -> tuple[Point, Point]:
        ends = []
        for back in (JAW_MM, 0.0):
            x, y, z = (
                t - back * a + side * q5 / 2 * o
                for t, a, o in zip(tip, along, opening, strict=True)
            )
            ends.append((x, y, z, x * c0 + y * s0))
        return (ends[0], ends[1])

    return ArmPoints(q, chain, (jaw(1.0), jaw(-1.0)))


def drawn_joints(state: ViewState) -> Joints:
    """The drawn joint angles of ``state``: q0..q4 degrees, q5 mm, from its drawn match
    values through Table 5 inverted."""
    q0, q1, q2, q3, q4, q5 = (match_to_joint(joint, m) for joint, m in enumerate(state.drawn))
    return (q0, q1, q2, q3, q4, q5)


# ---------------------------------------------------------------- JSON

JsonObject = dict[str, object]


def packet_json(row: PacketRow) -> JsonObject:
    """A packet for the page."""
    return {
        "seq": row.seq,
        "cycle": row.cycle,
        "dir": row.direction,
        "name": row.name,
        "text": row.text.strip(),
    }


def render(state: ViewState) -> JsonObject:
    """``state`` as the page draws it: the cycle, angles (degrees, grip mm), match values (PWM
    counts), joint positions (mm), LED, outputs, mode, program, tasks; the packets by
    sequence number (``packet_seq``: the newest one; the packets travel separately)."""
    arm = arm_points(drawn_joints(state))
    program = state.program
    tasks = None
    if state.tasks is not None:
        tasks = [[t.name, t.number, t.priority, t.state, t.waits_on] for t in state.tasks]
    return {
        "cycle": state.cycle,
        "q": list(arm.q),
        "matches": list(state.matches),
        "drawn": list(state.drawn),
        "period": state.period,
        "driven": list(state.driven),
        "enabled": state.enabled,
        "points": dict(zip(POINT_NAMES, (list(p) for p in arm.chain), strict=True)),
        "jaws": [[list(end) for end in jaw] for jaw in arm.jaws],
        "led": state.led,
        "mode": state.mode,
        "program": {
            "commands": program.commands,
            "cyclic": program.cyclic,
            "paused": program.paused,
            "running": program.running,
            "command": program.command,
        },
        "tasks": tasks,
        "resets": state.resets,
        "packet_seq": state.packets[-1].seq if state.packets else 0,
    }
