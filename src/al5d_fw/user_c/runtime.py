"""The parent's side of a user's C: its failures, and the firmware's kinematics on it.

- :class:`UserCodeError`: the user's C crashed, stalled or returned what the firmware
  cannot use.
- :class:`CKinematics`: kinematic.c and pwm.c's angle -> match conversion as linked with
  the user's C (al5d_fw.firmware.kinematic.Kinematics): a call whose routines the C defines
  goes to the child, once per firmware call (one inverse kinematics per new target, the
  six joints' conversions of one new target in one request); any other call runs in the
  port here. :func:`open_kinematics` gives the port or this, as the configuration says.

The child process itself (:class:`~al5d_fw.user_c.child.ChildProcess`,
:class:`~al5d_fw.user_c.child.UserCode`) is in al5d_fw.user_c.child, imported only for a
configuration with C sources; its names stay importable from here.
"""

from __future__ import annotations

from collections import Counter
from typing import TYPE_CHECKING, Literal

from al5d_fw.errors import Al5dError
from al5d_fw.firmware.common import JointAngles, Pose
from al5d_fw.firmware.fixed_point import KinematicsConfig
from al5d_fw.firmware.kinematic import REASONS, Kinematics, PortKinematics, Unreachable
from al5d_fw.fixmath.c_int import wrap_int16
from al5d_fw.mcu.clocking import CCLK_HZ
from al5d_fw.user_c.names import IK, PWM, forward_routines, inverse_routines

if TYPE_CHECKING:
    from al5d_fw.python_child import exit_text as exit_text
    from al5d_fw.user_c.child import STARTUP_TIMEOUT_S as STARTUP_TIMEOUT_S
    from al5d_fw.user_c.child import ChildProcess as ChildProcess
    from al5d_fw.user_c.child import UserCode as UserCode
    from al5d_fw.user_c.child import check_used as check_used

Failure = Literal["crashed", "timeout", "refused"]
"""How the user's C failed: its process ended (a signal, ``exit()``), it did not return
in time, or it returned what the firmware cannot use."""


class UserCodeError(Al5dError, RuntimeError):
    """The user's C failed while it was called (``kind``: :data:`Failure`). ``routine`` is
    the C function that was running (or the firmware call), ``caller`` the firmware call it
    ran in, ``cycle`` the virtual time of the call (set by the board, :meth:`at`)."""

    def __init__(self, routine: str, problem: str, caller: str = "", kind: Failure = "refused"):
        super().__init__(routine, problem, caller)
        self.routine = routine
        self.problem = problem
        self.caller = caller
        self.kind = kind
        self.cycle: int | None = None

    def at(self, cycle: int) -> UserCodeError:
        """This error, at virtual time ``cycle`` (CPU cycles)."""
        self.cycle = cycle
        return self

    def __str__(self) -> str:
        text = f"user C: {self.routine} {self.problem}"
        if self.caller and self.caller != self.routine:
            text += f", called by the {self.caller}"
        if self.cycle is not None:
            ms = f"{self.cycle * 1000 / CCLK_HZ:.5f}".rstrip("0").rstrip(".")
            text += f", at cycle {self.cycle} ({ms} ms)"
        return text


class CKinematics:
    """The firmware's kinematics linked with a user's C (module docstring). ``calls``
    counts the requests to the child per firmware call (``inverse``, ``forward``,
    ``matches``)."""

    def __init__(self, user: UserCode) -> None:
        self.user = user
        self.calls: Counter[str] = Counter()
        self.config = config = user.config
        self.port = PortKinematics(config)
        self._c_inverse = bool(user.present & inverse_routines(config))
        self._c_forward = bool(user.present & forward_routines(config))
        self._c_matches = user.provides(PWM)

    def inverse(self, pose: Pose, previous_q0: int) -> JointAngles | Unreachable:
        """Inverse kinematics; the user's status codes (crosscheck.h) become the answer."""
        if not self._c_inverse:
            return self.port.inverse(pose, previous_q0)
        caller = "inverse kinematics"
        self.calls["inverse"] += 1
        status, q = self.user.call("inverse_one", tuple(pose), previous_q0, caller=caller)
        if status == 0:
            return JointAngles(*q)
        if 0 < status <= len(REASONS):
            return Unreachable(REASONS[status - 1])
        problem = f"returned status {status}, not 0..{len(REASONS)}"
        raise UserCodeError(IK, problem, caller)

    def forward(self, q: JointAngles) -> Pose:
        """Forward kinematics; the pose's int32 values stored into its int16 fields."""
        if not self._c_forward:
            return self.port.forward(q)
        self.calls["forward"] += 1
        values = self.user.call("forward_one", tuple(q), caller="forward kinematics")
        return Pose(*(wrap_int16(v) for v in values))

    def matches(self, q: JointAngles) -> tuple[int, ...]:
        """Match counts MR1..MR6, one conversion per joint."""
        if not self._c_matches:
            return self.port.matches(q)
        self.calls["matches"] += 1
        caller = "angle -> match conversion"
        values: tuple[int, ...] = self.user.call("matches_one", tuple(q), caller=caller)
        return values

    def reset(self) -> None:
        """A system reset: the user's statics start again."""
        self.user.reset()

    def close(self) -> None:
        """End the user's child process."""
        self.user.close()


def open_kinematics(config: KinematicsConfig) -> Kinematics:
    """The firmware's kinematics on ``config``: the port, or the user's C (compiled and
    started here: BuildError, ConfigError or UserCodeError if that fails)."""
    if not config.uses_c:
        return PortKinematics(config)
    from al5d_fw.user_c.child import UserCode

    return CKinematics(UserCode(config))


_MOVED = frozenset({"STARTUP_TIMEOUT_S", "ChildProcess", "UserCode", "check_used", "exit_text"})
"""Names that moved to al5d_fw.user_c.child."""


def __getattr__(name: str) -> object:
    """The names of :data:`_MOVED`, from al5d_fw.user_c.child (imported when asked for)."""
    if name in _MOVED:
        from al5d_fw.user_c import child

        return getattr(child, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
