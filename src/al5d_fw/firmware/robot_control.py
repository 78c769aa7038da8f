"""RobotControl.c: MainControlTask (thesis Fig. 22) and AutModeTask (Fig. 23).

MainControlTask ("MAIN", priority 3) first goes to the start position and sends XYZABG and
ANGLES, then waits on SemaphoreCOM and acts on the mode SerialCOMTask set:

- XYZ: inverse kinematics of the pose, new targets (FIRSTMULTI), reply ANGLES;
- ANGLES: new targets from the joints (FIRSTSINGLE), forward kinematics, reply XYZABG;
- ALPHAGRIP: new q4 (alpha) and q5 (grip) targets (FIRSTSINGLE), no reply;
- AUTO: give SemaphoreStartAut;
- STARTPOS: clear a pending automatic start, go to the start position.

An unreachable target changes no target: the LED blinks and a LOGGER message carries the
reason (:data:`~al5d_fw.firmware.kinematic.REASONS`); there is no ANGLES / XYZABG reply then.

AutModeTask ("AUTO", priority 2) waits on SemaphoreStartAut and runs the program: per
command inverse kinematics, new targets at the command's speed (FIRSTMULTI), then vTaskDelay
for the move time (ceil(e_max / speed) timer periods) plus the command's delay (ms; a
negative delay counts as 0). Before each command it looks at the globals: a mode other than
AUTO ends the run (STARTPOS, or an online command), a new start (SemaphoreStartAut given
again by a new INSTR) begins the new program from its first command, PAUSE holds (looking
again every ``pause_poll`` ticks) until CONTINUE. At the end a CYCLIC program starts again.
An unreachable command is skipped with a LOGGER message, no move and no delay: the next
command follows at once (so an all-unreachable cyclic program never blocks: AUTO floods the
line with LOGGERs and starves LEDB and IDLE, as the firmware does; the health monitors
report it, docs/health.md). MAIN counts every time it takes the arm over
(``SharedState.main_takeovers``); AUTO stores a command's targets only if, under the
mutex, the mode is still AUTO and the count is the one it saw before the command: otherwise
(MAIN preempted it during the inverse kinematics) it drops them and the run ends.

CPU time (Table 4) is spent through kernel.compute: inverse kinematics 105 us, forward
36 us, angles -> match values 28 us. The three are ``fw.kinematics`` (kinematic.c and pwm.c's
conversion as linked: the port on the fixed-point configuration, or the user's C), called
here exactly where the firmware calls them, whatever computes them.
"""

from __future__ import annotations

from collections.abc import Generator
from operator import sub
from typing import Any

from al5d_fw.firmware.common import (
    CENTI,
    FIRSTMULTI,
    FIRSTSINGLE,
    GRIP_MAX,
    GRIP_MIN,
    LED_OFF,
    LED_ON,
    MODE_AUTO,
    JointAngles,
    LedState,
    Mode,
    Pose,
)
from al5d_fw.firmware.common_h import Firmware
from al5d_fw.firmware.kinematic import REASON_GRIP, Unreachable, check_joint_ranges
from al5d_fw.firmware.pwm import speed_counts
from al5d_fw.firmware.serial_com import SendPacket
from al5d_fw.fixmath.c_int import c_div
from al5d_fw.protocol import Angles, Logger, ProgramCommand
from al5d_fw.protocol import Pose as XyzAbg
from al5d_fw.rtos.calls import KernelCall, TaskBody
from al5d_fw.rtos.config import PORT_MAX_DELAY


def LargestDistance(targets: tuple[int, ...], actual: tuple[int, ...]) -> int:  # noqa: N802
    """e_max: the largest |target - actual| over the servos, PWM counts (the C loop over
    the six servos, as one max over their distances)."""
    e_max: int = max(map(abs, map(sub, targets, actual)))
    return e_max


def CommandPose(command: ProgramCommand) -> Pose:  # noqa: N802
    """The Cartesian target of a program command (mm, degrees)."""
    return Pose(command.x, command.y, command.z, command.alpha, command.beta, command.grip)


def MoveTicks(e_max: int, speed_percent: int, delay: int, period: int) -> int:  # noqa: N802
    """vTaskDelay ticks after a move: ceil(e_max / speed counts) timer periods of ``period``
    ticks, plus the command's delay (ms = ticks; a negative delay counts as 0)."""
    speed = speed_counts(speed_percent)
    return c_div(e_max + speed - 1, speed) * period + max(delay, 0)


def _StoreTargets(  # noqa: N802
    fw: Firmware,
    matches: tuple[int, ...],
    q: JointAngles,
    multi: bool,
    pose: Pose | None,
    speed: int | None,
) -> int:
    """Store new targets (the caller holds the mutex); e_max in PWM counts.

    A new target cancels a pending PWMOFF switch-off: the latest command wins.
    """
    g = fw.g
    g.pwm_off_pending = False
    g.pwm_target = matches
    g.speed_mode = FIRSTMULTI if multi else FIRSTSINGLE
    g.joints = q
    g.joint_request = q
    if pose is not None:
        g.pose = pose
    if speed is not None:
        g.speed = speed
    g.led = LED_ON if g.pwm_on else LED_OFF
    return LargestDistance(matches, g.pwm_actual)


def SetTargets(  # noqa: N802
    fw: Firmware,
    q: JointAngles,
    multi: bool,
    pose: Pose | None = None,
    home: bool = False,
) -> Generator[KernelCall, Any, int]:
    """New servo targets for joints ``q`` (and the pose, if given).

    The start position's targets (``home``) take up a PWMOFF request: the outputs go off on
    arrival. Any other new target cancels a pending switch-off (:func:`_StoreTargets`).
    Returns e_max, the largest distance in PWM counts from the actual values.
    """
    matches = fw.kinematics.matches(q)
    yield fw.kernel.compute(fw.config.angles_to_pwm_cycles)
    g = fw.g
    yield fw.xMutex.take(PORT_MAX_DELAY)
    e_max = _StoreTargets(fw, matches, q, multi, pose, None)
    if home:
        g.pwm_off_pending, g.pwm_off_request = g.pwm_off_request, False
    yield fw.xMutex.give()
    return e_max


def _RunGoesOn(fw: Firmware, takeovers: int) -> bool:  # noqa: N802
    """The automatic run is still on (mutex held): mode AUTO and MAIN has not taken the arm
    over since AUTO saw ``takeovers``."""
    return fw.g.mode is MODE_AUTO and fw.g.main_takeovers == takeovers


def SetAutoTargets(  # noqa: N802
    fw: Firmware, q: JointAngles, pose: Pose, speed: int, takeovers: int
) -> Generator[KernelCall, Any, int | None]:
    """A program command's targets (FIRSTMULTI) at ``speed`` percent, stored only while the
    run goes on (:func:`_RunGoesOn`); e_max in PWM counts, None when they were dropped."""
    matches = fw.kinematics.matches(q)
    yield fw.kernel.compute(fw.config.angles_to_pwm_cycles)
    yield fw.xMutex.take(PORT_MAX_DELAY)
    e_max = None
    if _RunGoesOn(fw, takeovers):
        e_max = _StoreTargets(fw, matches, q, True, pose, speed)
    yield fw.xMutex.give()
    return e_max


def ReportUnreachable(  # noqa: N802
    fw: Firmware, reason: str, takeovers: int | None = None
) -> Generator[KernelCall, Any, bool]:
    """The arm holds its pose: blink the LED and send LOGGER with ``reason``.

    From AUTO (``takeovers`` given) only while its run goes on; False: nothing was done.
    """
    yield fw.xMutex.take(PORT_MAX_DELAY)
    report = takeovers is None or _RunGoesOn(fw, takeovers)
    if report:
        fw.g.led = LedState.BLINK
    yield fw.xMutex.give()
    if report:
        yield from SendPacket(fw, Logger(reason))
    return report


def InverseKinematics(  # noqa: N802
    fw: Firmware, pose: Pose, previous_q0: int
) -> Generator[KernelCall, Any, JointAngles | Unreachable]:
    """kinematic.c's inverse kinematics with its CPU time (105 us)."""
    result = fw.kinematics.inverse(pose, previous_q0)
    yield fw.kernel.compute(fw.config.ik_cycles)
    return result


def GoToStartPosition(fw: Firmware) -> TaskBody:  # noqa: N802
    """Inverse kinematics of the start position, new targets, send XYZABG and ANGLES."""
    pose = fw.config.start_pose
    yield fw.xMutex.take(PORT_MAX_DELAY)
    previous_q0 = fw.g.joints.q0
    yield fw.xMutex.give()
    q = yield from InverseKinematics(fw, pose, previous_q0)
    if isinstance(q, Unreachable):
        yield from ReportUnreachable(fw, q.reason)
        return
    yield from SetTargets(fw, q, multi=True, pose=pose, home=True)
    yield from SendPacket(fw, XyzAbg(*pose.to_wire()))
    yield from SendPacket(fw, Angles(*q.to_wire()))


def MoveXYZ(fw: Firmware, pose: Pose, previous_q0: int) -> TaskBody:  # noqa: N802
    """Mode XYZ: inverse kinematics, new targets, reply ANGLES."""
    q = yield from InverseKinematics(fw, pose, previous_q0)
    if isinstance(q, Unreachable):
        yield from ReportUnreachable(fw, q.reason)
        return
    yield from SetTargets(fw, q, multi=True)
    yield from SendPacket(fw, Angles(*q.to_wire()))


def MoveAngles(fw: Firmware, q: JointAngles) -> TaskBody:  # noqa: N802
    """Mode ANGLES: the requested joints as new targets, forward kinematics, reply XYZABG."""
    reason = check_joint_ranges(q)
    if reason is not None:
        yield from ReportUnreachable(fw, reason)
        return
    yield from SetTargets(fw, q, multi=False)
    pose = fw.kinematics.forward(q)
    yield fw.kernel.compute(fw.config.fk_cycles)
    yield fw.xMutex.take(PORT_MAX_DELAY)
    fw.g.pose = pose
    yield fw.xMutex.give()
    yield from SendPacket(fw, XyzAbg(*pose.to_wire()))


def MoveAlphaGrip(fw: Firmware, pose: Pose, joints: JointAngles) -> TaskBody:  # noqa: N802
    """Mode ALPHAGRIP: alpha drives q4, grip drives q5; new targets, no reply."""
    q = joints._replace(q4=pose.alpha * CENTI, q5=pose.grip)
    reason = REASON_GRIP if not GRIP_MIN <= q.q5 <= GRIP_MAX else check_joint_ranges(q)
    if reason is not None:
        yield from ReportUnreachable(fw, reason)
        return
    yield from SetTargets(fw, q, multi=False)


def MainControlTask(fw: Firmware) -> TaskBody:  # noqa: N802
    """MAIN: the start position, then one mode branch per SemaphoreCOM (Fig. 22)."""
    g = fw.g
    yield from GoToStartPosition(fw)
    while True:
        yield fw.SemaphoreCOM.take(PORT_MAX_DELAY)
        yield fw.xMutex.take(PORT_MAX_DELAY)
        mode, pose, joints, joint_request = g.mode, g.pose, g.joints, g.joint_request
        if mode is not Mode.AUTO:
            g.main_takeovers += 1
        yield fw.xMutex.give()
        if mode is Mode.XYZ:
            yield from MoveXYZ(fw, pose, joints.q0)
        elif mode is Mode.ANGLES:
            yield from MoveAngles(fw, joint_request)
        elif mode is Mode.ALPHAGRIP:
            yield from MoveAlphaGrip(fw, pose, joints)
        elif mode is Mode.AUTO:
            yield fw.SemaphoreStartAut.give()
        else:
            yield fw.SemaphoreStartAut.take(0)
            yield from GoToStartPosition(fw)


def RunCommand(  # noqa: N802
    fw: Firmware, command: ProgramCommand, previous_q0: int, takeovers: int
) -> Generator[KernelCall, Any, bool]:
    """One program command: targets at its speed, then wait for the move and its delay.

    An unreachable command is skipped: LOGGER, no move, no delay. False: MAIN took the arm
    over meanwhile (``takeovers`` is MAIN's count before the command), the run ends.
    """
    pose = CommandPose(command)
    q = yield from InverseKinematics(fw, pose, previous_q0)
    if isinstance(q, Unreachable):
        return (yield from ReportUnreachable(fw, q.reason, takeovers))
    e_max = yield from SetAutoTargets(fw, q, pose, command.speed, takeovers)
    if e_max is None:
        return False
    period = fw.config.speed_timer_period
    yield fw.kernel.delay(MoveTicks(e_max, command.speed, command.delay, period))
    return True


def AutModeTask(fw: Firmware) -> TaskBody:  # noqa: N802
    """AUTO: run the program after each SemaphoreStartAut (Fig. 23)."""
    g = fw.g
    while True:
        yield fw.SemaphoreStartAut.take(PORT_MAX_DELAY)
        index = 0
        while True:
            yield fw.xMutex.take(PORT_MAX_DELAY)
            mode, paused, program, cyclic = g.mode, g.paused, g.program, g.cyclic
            previous_q0, takeovers = g.joints.q0, g.main_takeovers
            yield fw.xMutex.give()
            if mode is not MODE_AUTO:
                break
            if (yield fw.SemaphoreStartAut.take(0)):
                index = 0
                continue
            if paused:
                yield fw.kernel.delay(fw.config.pause_poll)
                continue
            if index >= len(program):
                if not (cyclic and program):
                    break
                index = 0
            command = program[index]
            index += 1
            if not (yield from RunCommand(fw, command, previous_q0, takeovers)):
                break
