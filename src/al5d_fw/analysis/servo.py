"""Servo outputs back to joint angles: the servo calibration (REFERENCE.md 2, Table 5) inverted.

Two straight segments per joint through the neutral point, as
:func:`al5d_fw.firmware.pwm.match_value`, here in float64 and without its truncation. Used by
``al5d-fw plot`` and the live view (al5d_fw.view); it imports nothing heavier than the
firmware's calibration table, so the view of ``serve`` does not load numpy.
"""

from __future__ import annotations

from collections.abc import Sequence

from al5d_fw.firmware.common import CENTI
from al5d_fw.firmware.pwm import CALIBRATION

Joints = tuple[float, float, float, float, float, float]
"""q0..q4 in degrees, q5 (the gripper opening) in mm."""


def match_to_joint(joint: int, match: float) -> float:
    """Joint ``joint`` (0..5) at match value ``match`` (PWM counts): degrees (q5: grip mm).

    The inverse of the ideal calibration line; values beyond Table 5's ends extrapolate
    the outer segment."""
    cal = CALIBRATION[joint]
    high_side = (match - cal.neutral_match) * (cal.high_match - cal.neutral_match) >= 0
    end_value, end_match = (
        (cal.high_value, cal.high_match) if high_side else (cal.low_value, cal.low_match)
    )
    slope = (end_value - cal.neutral_value) / (end_match - cal.neutral_match)
    value = cal.neutral_value + (match - cal.neutral_match) * slope
    return value if joint == 5 else value / CENTI


def joints_from_matches(matches: Sequence[int]) -> Joints:
    """q0..q4 in degrees and q5 in mm from MR1..MR6 (PWM counts)."""
    q0, q1, q2, q3, q4, q5 = (match_to_joint(joint, m) for joint, m in enumerate(matches))
    return (q0, q1, q2, q3, q4, q5)
