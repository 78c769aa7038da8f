"""pwm.c, its pure part: servo calibration, angle -> match value and the speed ramp.

The calibration (:data:`CALIBRATION`, :func:`match_value`, :func:`joint_matches`) is what
kinematic.c and the build (al5d_fw.firmware.fixed_point) link with; the ramp arithmetic
(:func:`speed_counts`, :func:`ramp_steps`, :func:`ramp_advance`) is what the speed control
computes. The part of pwm.c that drives PWM1 and runs SpeedControlTimer's callback needs the
firmware's globals (Common.h) and so lives above it, in
:mod:`al5d_fw.firmware.pwm_driver`; this module imports nothing of the firmware but
Common.c.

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
from typing import NamedTuple

from al5d_fw.firmware.common import JointAngles
from al5d_fw.fixmath.c_int import c_div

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


_MOVED_TO_DRIVER = frozenset(
    {
        "LER_CHANNELS",
        "PCR_OUTPUTS",
        "PWMOff",
        "PWMOn",
        "PWM_Init",
        "PWM_SetMatch",
        "vSpeedControlTimerCallback",
    }
)
"""Names that lived here up to 0.1.0; al5d_fw.firmware.pwm_driver now (aliased one release)."""


def __getattr__(name: str) -> object:
    """The deprecated aliases of :data:`_MOVED_TO_DRIVER` (DeprecationWarning)."""
    if name not in _MOVED_TO_DRIVER:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    import warnings

    from al5d_fw.firmware import pwm_driver

    warnings.warn(
        f"al5d_fw.firmware.pwm.{name} moved to al5d_fw.firmware.pwm_driver",
        DeprecationWarning,
        stacklevel=2,
    )
    return getattr(pwm_driver, name)
