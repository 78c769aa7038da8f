"""pwm.c: servo calibration, angle -> match value, the speed ramp, PWM1 and its timer.

The pure part (calibration, :func:`match_value`, :func:`ramp_steps`, :func:`ramp_advance`)
comes first; the RTOS part drives PWM1 through :mod:`al5d_fw.mcu`: :func:`PWM_Init`,
:func:`PWMOn` / :func:`PWMOff` (the PCR output enables) and
:func:`vSpeedControlTimerCallback`, SpeedControlTimer's callback in "Tmr Svc".

Match values are PWM1 match register counts at 25 MHz (25 counts per microsecond; the cycle
is MR0 = 500 000 counts, 20 ms). Joint angles are centidegrees (q0..q4) and the gripper
opening is mm (q5), as in :class:`al5d_fw.firmware.common.JointAngles`.

Angle -> match value (REFERENCE.md 2, Table 5 and its DECISION): two integer linear segments
per joint through the three calibration points,
``match = m_n + (a - a_n) * (m_e - m_n) / (a_e - a_n)`` with C truncating division, where
(a_n, m_n) is the neutral point and (a_e, m_e) the end point on the side of ``a``. Every
product fits int32 for any int16 input, and the result is within 1 count of the ideal line
(the truncation is the only rounding; the table points are exact).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, NamedTuple

from al5d_fw.firmware.common import JointAngles, LedState, SpeedMode
from al5d_fw.fixmath.c_int import c_div
from al5d_fw.mcu import CHANNELS
from al5d_fw.mcu.pwm import MCR_MR0_RESET, TCR_COUNTER_ENABLE, TCR_COUNTER_RESET, TCR_PWM_ENABLE
from al5d_fw.rtos.calls import TaskBody
from al5d_fw.rtos.timers import Timer

if TYPE_CHECKING:
    from al5d_fw.firmware.main import Firmware

MR0_CYCLE = 500_000
"""PWM1 MR0: 25 000 000 counts/s / 50 Hz (eq. 22)."""
COUNTS_PER_US = 25
"""Match counts per microsecond of pulse width."""
SPEED_COUNTS_PER_PERCENT = 10
"""DECISION (REFERENCE.md 2): speed in match counts per 20 ms timer period = 10 x percent."""


class Calibration(NamedTuple):
    """Table 5 for one servo: (value, match) at the two ends and at neutral.

    Values in centidegrees (q0..q4) or mm (q5); match values in PWM counts. ``low`` is the
    end with the smaller value, ``high`` the end with the larger one.
    """

    low_value: int
    low_match: int
    neutral_value: int
    neutral_match: int
    high_value: int
    high_match: int


CALIBRATION: tuple[Calibration, ...] = (
    Calibration(-9000, 59000, 0, 36500, 9000, 14000),
    Calibration(-18000, 57500, -9000, 37000, 0, 16500),
    Calibration(0, 16500, 9000, 37500, 18000, 58500),
    Calibration(-9000, 61000, 0, 39000, 9000, 17000),
    Calibration(-9000, 15500, 0, 37000, 9000, 58500),
    Calibration(7, 61000, 22, 39500, 37, 18000),
)
"""Table 5, joints q0..q5 (thesis 6.7.2)."""


def _segment(joint: int, value: int) -> tuple[int, int, int]:
    """(m_n, (a - a_n)(m_e - m_n), a_e - a_n) of the Table 5 segment that holds ``value``."""
    cal = CALIBRATION[joint]
    if value >= cal.neutral_value:
        end_value, end_match = cal.high_value, cal.high_match
    else:
        end_value, end_match = cal.low_value, cal.low_match
    offset = (value - cal.neutral_value) * (end_match - cal.neutral_match)
    return cal.neutral_match, offset, end_value - cal.neutral_value


def match_value(joint: int, value: int) -> int:
    """PWM match count of ``joint`` (0..5) at ``value`` (centidegrees; mm for the gripper)."""
    neutral, offset, span = _segment(joint, value)
    return neutral + c_div(offset, span)


def match_value_nearest(joint: int, value: int) -> int:
    """:func:`match_value` with the quotient rounded half away from zero instead of C's
    truncation (knob ``pwm=nearest``)."""
    neutral, offset, span = _segment(joint, value)
    return neutral + _div_half_away(offset, span)


def _div_half_away(a: int, b: int) -> int:
    """a / b rounded half away from zero, in integers: (2|a| + |b|) / (2|b|), signed."""
    q = (2 * abs(a) + abs(b)) // (2 * abs(b))
    return -q if (a < 0) != (b < 0) else q


def joint_matches(
    q: JointAngles, match: Callable[[int, int], int] = match_value
) -> tuple[int, ...]:
    """Match counts of all six servos (MR1..MR6) for joint angles q (centidegrees, mm);
    ``match`` is the conversion of one joint (the firmware's, or a configuration's)."""
    return tuple(match(joint, value) for joint, value in enumerate(q))


def speed_counts(percent: int) -> int:
    """Ramp speed in match counts per 20 ms period for a speed in percent (1..100)."""
    return SPEED_COUNTS_PER_PERCENT * percent


def ramp_steps(
    targets: tuple[int, ...], actuals: tuple[int, ...], speed: int, multi: bool
) -> tuple[int, ...]:
    """Per-channel step magnitudes (counts per period) when a new target is set (eq. 23).

    Multi-servo (FIRSTMULTI): step_i = |e_i| * speed / e_max with e_i = target_i - actual_i,
    e_max = max |e_i|, C truncating division, at least 1 where e_i != 0 and 0 where e_i == 0,
    so all channels arrive together. Single servo (FIRSTSINGLE): every step is ``speed``.
    """
    if not multi:
        return tuple(speed for _ in targets)
    errors = [abs(t - a) for t, a in zip(targets, actuals, strict=True)]
    e_max = max(errors)
    return tuple(0 if e == 0 else max(1, c_div(e * speed, e_max)) for e in errors)


def ramp_advance(actual: int, target: int, step: int) -> int:
    """One SpeedControlTimer period for one channel: ``step`` counts toward ``target``.

    A channel whose remaining distance is <= step lands exactly on its target.
    """
    remaining = target - actual
    if abs(remaining) <= step:
        return target
    return actual + step if remaining > 0 else actual - step


NEUTRAL_MATCHES = tuple(cal.neutral_match for cal in CALIBRATION)
"""Table 5's neutral match values of MR1..MR6: what PWM_Init writes (the start position)."""
PCR_OUTPUTS = 0x3F << 9
"""PWM1PCR PWMENA1..6: all six servo outputs enabled."""
LER_CHANNELS = 0x7E
"""PWM1LER bits 1..6: latch MR1..MR6 at the next cycle start."""


def PWM_SetMatch(fw: Firmware, matches: tuple[int, ...]) -> None:  # noqa: N802
    """Write MR1..MR6 (PWM counts) and their latch enables; they take effect at the next
    PWM cycle start."""
    pwm = fw.hw.pwm
    for channel, value in zip(CHANNELS, matches, strict=True):
        pwm.write_mr(channel, value)
    pwm.write_ler(LER_CHANNELS)


def PWM_Init(fw: Firmware) -> None:  # noqa: N802
    """PWM1 at 50 Hz in PWM mode (PR 0: 25 MHz counts, MR0 = 500 000 resets the counter),
    MR1..MR6 at the actual match values, outputs disabled (servos off until PWMON)."""
    pwm = fw.hw.pwm
    pwm.write_tcr(TCR_COUNTER_RESET)
    pwm.write_pr(0)
    pwm.write_mr(0, MR0_CYCLE)
    pwm.write_mcr(MCR_MR0_RESET)
    for channel, value in zip(CHANNELS, fw.g.pwm_actual, strict=True):
        pwm.write_mr(channel, value)
    pwm.write_ler(LER_CHANNELS | 1)
    pwm.write_pcr(0)
    pwm.write_tcr(TCR_COUNTER_ENABLE | TCR_PWM_ENABLE)


def PWMOn(fw: Firmware) -> None:  # noqa: N802
    """Enable the six servo outputs (the caller holds the mutex)."""
    fw.hw.pwm.write_pcr(PCR_OUTPUTS)
    fw.g.pwm_on = True


def PWMOff(fw: Firmware) -> None:  # noqa: N802
    """Disable the six servo outputs: the pins stay low, the servos go limp (mutex held)."""
    fw.hw.pwm.write_pcr(0)
    fw.g.pwm_on = False


def vSpeedControlTimerCallback(fw: Firmware, timer: Timer) -> TaskBody:  # noqa: N802
    """SpeedControlTimer, every 20 ms in "Tmr Svc" (Fig. 25, eq. 23).

    Takes the mutex with block time 0 and skips this period if another task holds it
    (REFERENCE.md 2 DECISION). On FIRSTMULTI / FIRSTSINGLE it computes the steps; until the
    arm has arrived it moves every actual match value one step toward its target and writes
    the match registers. A pending PWMOFF (armed with the start position's targets)
    switches the outputs off once the arm has arrived.
    """
    if not (yield fw.xMutex.take(0)):
        return
    g = fw.g
    if g.speed_mode is not SpeedMode.RUN:
        multi = g.speed_mode is SpeedMode.FIRSTMULTI
        g.pwm_step = ramp_steps(g.pwm_target, g.pwm_actual, speed_counts(g.speed), multi)
        g.speed_mode = SpeedMode.RUN
    if g.pwm_actual != g.pwm_target:
        g.pwm_actual = tuple(map(ramp_advance, g.pwm_actual, g.pwm_target, g.pwm_step))
        PWM_SetMatch(fw, g.pwm_actual)
    if g.pwm_off_pending and g.pwm_actual == g.pwm_target:
        PWMOff(fw)
        g.pwm_off_pending = False
        g.led = LedState.OFF
    yield fw.xMutex.give()
