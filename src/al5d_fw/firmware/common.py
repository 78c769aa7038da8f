"""Common.c: the arm's geometry, the shared pose types, the angle units and the globals.

:class:`SharedState` holds the global variables the tasks share under the one mutex;
:class:`Mode`, :class:`SpeedMode` and :class:`LedState` are their enumerations.

Units, as the firmware keeps them:

- Cartesian lengths on the wire and in :class:`Pose`: int16 mm.
- Wire angles (alpha, beta, Q0..Q3, the ANGLES reply): int16 degrees.
- Joint angles inside the firmware (:class:`JointAngles`, the servo targets): int32
  centidegrees (1/100 degree), so that every wire angle converts exactly and the
  calibration line of Table 5 is exact at whole degrees.
- Binary angles ("q15 turns", 32768 = 2 pi) for the sine, cosine and atan2 routines.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import NamedTuple

from al5d_fw.fixmath.c_int import c_div
from al5d_fw.protocol.messages import ProgramCommand

L0, L1, L2, L3, L4 = 70, 18, 145, 186, 100
"""Link lengths in mm (thesis 5): base height, shoulder offset, upper arm, forearm, wrist."""

GRIP_MIN, GRIP_MAX = 7, 37
"""Gripper opening range in mm (q5)."""

CENTI = 100
"""Centidegrees per degree."""

JOINT_RANGES_CD: tuple[tuple[int, int], ...] = (
    (-9000, 9000),
    (-18000, 0),
    (0, 18000),
    (-9000, 9000),
    (-9000, 9000),
)
"""Allowed range of q0..q4 in centidegrees, inclusive (REFERENCE.md 7)."""


class Pose(NamedTuple):
    """A Cartesian target or the XYZABG reply: x, y, z, grip in mm; alpha, beta in degrees.

    All fields are int16 values as the wire carries them.
    """

    x: int
    y: int
    z: int
    alpha: int
    beta: int
    grip: int

    def to_wire(self) -> tuple[int, int, int, int, int, int]:
        """The XYZABG field order: x, y, z, alpha, beta, grip."""
        return (self.x, self.y, self.z, self.alpha, self.beta, self.grip)


class JointAngles(NamedTuple):
    """Joint coordinates: q0..q4 in centidegrees (int32), q5 (gripper) in mm."""

    q0: int
    q1: int
    q2: int
    q3: int
    q4: int
    q5: int

    def to_wire(self) -> tuple[int, int, int, int, int, int]:
        """The ANGLES reply: q0..q4 rounded to int16 degrees (half away from zero), q5 mm."""
        return (
            cd_to_deg(self.q0),
            cd_to_deg(self.q1),
            cd_to_deg(self.q2),
            cd_to_deg(self.q3),
            cd_to_deg(self.q4),
            self.q5,
        )

    @classmethod
    def from_degrees(cls, q0: int, q1: int, q2: int, q3: int, q4: int, q5: int) -> JointAngles:
        """Joint angles from wire degrees (q0..q4) and mm (q5): exact, 100 cd per degree."""
        return cls(q0 * CENTI, q1 * CENTI, q2 * CENTI, q3 * CENTI, q4 * CENTI, q5)


START_POSE = Pose(x=304, y=0, z=215, alpha=0, beta=0, grip=22)
"""The start position (REFERENCE.md 4): the all-neutral pose."""
START_JOINTS = JointAngles.from_degrees(0, -90, 90, 0, 0, 22)
"""Joint angles of the start position."""


def cd_to_deg(cd: int) -> int:
    """Centidegrees to whole degrees, rounded half away from zero (C: (cd +- 50) / 100)."""
    return c_div(cd + 50 if cd >= 0 else cd - 50, CENTI)


CD_LIMIT = 1 << 20
"""Exclusive bound of |cd| for :func:`cd_to_bam`, whose product cd * 2048 is an int32."""


def cd_to_bam(cd: int) -> int:
    """Centidegrees to a binary angle (32768 = 2 pi), rounded half away from zero.

    C: (cd * 2048 +- 1125) / 2250 (= cd * 1024 / 1125 rounded). |cd| >= 2**20 would overflow
    the int32 product: ValueError (joint angles are range-checked long before).
    """
    if not -CD_LIMIT < cd < CD_LIMIT:
        raise ValueError(f"{cd} centidegrees: cd * 2048 overflows int32")
    return c_div(cd * 2048 + 1125 if cd >= 0 else cd * 2048 - 1125, 2250)


def deg_to_bam(deg: int) -> int:
    """Whole degrees (int16) to a binary angle, rounded half away from zero.

    C: (deg * 8192 +- 45) / 90, equal to cd_to_bam(100 deg) (the same fraction) without its
    overflow for large |deg|.
    """
    return c_div(deg * 8192 + 45 if deg >= 0 else deg * 8192 - 45, 90)


def bam_to_cd(bam: int) -> int:
    """Binary angle to centidegrees: (bam * 1125 + 512) >> 10, rounded half up."""
    return (bam * 1125 + 512) >> 10


def cd_to_bam_truncated(cd: int) -> int:
    """:func:`cd_to_bam` without its rounding term (knob ``angles=truncate``): C
    cd * 2048 / 2250, truncated toward zero; the same int32 bound."""
    if not -CD_LIMIT < cd < CD_LIMIT:
        raise ValueError(f"{cd} centidegrees: cd * 2048 overflows int32")
    return c_div(cd * 2048, 2250)


def deg_to_bam_truncated(deg: int) -> int:
    """:func:`deg_to_bam` without its rounding term (``angles=truncate``): C deg * 8192 / 90."""
    return c_div(deg * 8192, 90)


def bam_to_cd_truncated(bam: int) -> int:
    """:func:`bam_to_cd` without its rounding term (``angles=truncate``): (bam * 1125) >> 10."""
    return (bam * 1125) >> 10


class Mode(enum.Enum):
    """MainControlTask's mode (thesis Fig. 22), set by SerialCOMTask before SemaphoreCOM."""

    XYZ = "XYZ"
    """X, Y, Z, BETA: inverse kinematics, reply ANGLES."""
    ANGLES = "ANGLES"
    """Q0..Q3: forward kinematics, reply XYZABG."""
    ALPHAGRIP = "ALPHAGRIP"
    """ALPHA, GRIP: new q4 / q5 targets, no reply."""
    AUTO = "AUTO"
    """INSTR: AutModeTask runs the program."""
    STARTPOS = "STARTPOS"
    """STARTPOS, PWMON, PWMOFF: go to the start position, reply XYZABG and ANGLES."""


class SpeedMode(enum.Enum):
    """What the next SpeedControlTimer firing does (thesis Fig. 25)."""

    RUN = "RUN"
    """Add the current steps."""
    FIRSTMULTI = "FIRSTMULTI"
    """New multi-servo target: steps by eq. 23, all joints arrive together."""
    FIRSTSINGLE = "FIRSTSINGLE"
    """New single-servo target: every step is the speed."""


class LedState(enum.Enum):
    """The status LED (thesis Table 6)."""

    OFF = "off"
    """No PWM, arm off."""
    ON = "on"
    """PWM running, arm at the commanded pose."""
    BLINK = "blinking"
    """An unreachable pose was requested; the arm holds its last reachable pose."""


# The members AutModeTask's rounds read, as module constants: in Python 3.11 reading a
# member from its Enum class (Mode.AUTO) costs about fourteen times a global lookup.
MODE_AUTO = Mode.AUTO
FIRSTMULTI = SpeedMode.FIRSTMULTI
FIRSTSINGLE = SpeedMode.FIRSTSINGLE
LED_ON = LedState.ON
LED_OFF = LedState.OFF


@dataclass
class SharedState:
    """Common.c's global variables; every access holds the one mutex (take, use, give).

    ``pose``: the Cartesian pose as the GUI last set it (wire units: int16 mm, degrees);
    ``joint_request``: the joint coordinates as the GUI last set them and ``joints`` the
    commanded (reachable) ones (centidegrees, q5 mm); match values in PWM counts; ``speed`` in
    percent; ``program`` the INSTR commands; ``last_packet`` the SLIP-framed bytes of the last
    packet sent (what a SENDAGAIN from the PC repeats); ``pwm_off_request``: the latest
    start command was PWMOFF (SerialCOMTask), not yet taken up by MainControlTask;
    ``pwm_off_pending``: switch the outputs off once the arm has reached its targets (armed
    when MainControlTask sets the start position's targets for a PWMOFF, cleared by any other
    new target); ``main_takeovers``: how many times MainControlTask handled a mode other than
    AUTO (an automatic run it interrupted ends).
    """

    pose: Pose
    joints: JointAngles
    joint_request: JointAngles
    speed: int
    pwm_target: tuple[int, ...]
    pwm_actual: tuple[int, ...]
    mode: Mode = Mode.STARTPOS
    pwm_step: tuple[int, ...] = (0, 0, 0, 0, 0, 0)
    speed_mode: SpeedMode = SpeedMode.RUN
    pwm_on: bool = False
    pwm_off_request: bool = False
    pwm_off_pending: bool = False
    led: LedState = LedState.OFF
    program: tuple[ProgramCommand, ...] = ()
    paused: bool = False
    cyclic: bool = False
    last_packet: bytes = b""
    main_takeovers: int = 0
