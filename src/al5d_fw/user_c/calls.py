"""The firmware's calls into a user's C one at a time, in the child process
(al5d_fw.user_c.worker): the port's kinematics on the configuration's routines, each
replaced by the user's where the library defines it; the user's twin_kin_inverse /
twin_kin_forward replace the whole kinematics. Imported by the child only when the firmware
first calls (the batched sweeps never need the port)."""

from __future__ import annotations

import ctypes
import dataclasses
from collections.abc import Callable
from typing import Any, Protocol

from al5d_fw.firmware.common import JointAngles, Pose
from al5d_fw.firmware.fixed_point import KinematicsConfig, Routines, cosine_of, port_routines
from al5d_fw.firmware.kinematic import REASONS, Unreachable, inverse_kinematics
from al5d_fw.firmware.kinematic import forward_kinematics as port_forward
from al5d_fw.firmware.pwm import joint_matches
from al5d_fw.user_c.names import (
    ATAN_CODES,
    FK,
    IK,
    NAMES,
    PWM,
    SINE_CODES,
    SQRT,
    atan_name,
    sine_names,
)

Int6 = tuple[int, int, int, int, int, int]


class RoutineMarker(Protocol):
    """Where the number of the routine running is written (worker.Marker)."""

    value: int


class FirmwareCalls:
    """The firmware's calls one at a time: the port's kinematics on the configuration's
    routines, each replaced by the user's where the library defines it (the user's
    twin_kin_inverse / twin_kin_forward replace the whole kinematics)."""

    def __init__(self, user: ctypes.CDLL, config: KinematicsConfig, marker: RoutineMarker) -> None:
        self.user = user
        self.marker = marker
        self.config = config
        self.routines = self._routines(port_routines(config))
        self._ik = self._function(IK, ctypes.c_int)
        self._fk = self._function(FK, None)

    def _function(self, name: str, restype: Any) -> Any:
        """The user's function ``name`` (None if not defined) with its result type set."""
        if not hasattr(self.user, name):
            return None
        fn = getattr(self.user, name)
        fn.restype = restype
        return fn

    def _marked(self, name: str, fn: Callable[..., Any]) -> Callable[..., Any]:
        code, marker = NAMES.index(name) + 1, self.marker

        def call(*args: Any) -> Any:
            marker.value = code
            result = fn(*args)
            marker.value = 0
            return result

        return call

    def _routines(self, port: Routines) -> Routines:
        changes: dict[str, Any] = {}
        sin_name, cos_name = sine_names(self.config)
        i16, cint = ctypes.c_int16, ctypes.c_int
        sin = self._c(sin_name, [i16], i16)
        if sin is not None:
            changes["sin"] = sin
            changes["cos"] = cosine_of(sin)
        cos = self._c(cos_name, [i16], i16)
        if cos is not None:
            changes["cos"] = cos
        atan2 = self._c(atan_name(self.config), [cint, cint], ctypes.c_uint16)
        if atan2 is not None:
            changes["atan2"] = _checked_atan2(atan2)
        float_p = ctypes.POINTER(ctypes.c_float)
        sqrt = self._c(SQRT, [ctypes.c_float, float_p], ctypes.c_int32)
        if sqrt is not None:
            changes["sqrt"] = _sqrt_of(sqrt)
        pwm = self._c(PWM, [cint, ctypes.c_int32], ctypes.c_int32)
        if pwm is not None:
            changes["match_value"] = pwm
        return dataclasses.replace(port, **changes)

    def _c(self, name: str, argtypes: list[Any], restype: Any) -> Callable[..., Any] | None:
        fn = self._function(name, restype)
        if fn is None:
            return None
        fn.argtypes = argtypes
        return self._marked(name, fn)

    def inverse_one(self, pose: Int6, prev_q0: int) -> tuple[int, Int6]:
        """Inverse kinematics of one pose: (status, q) as twin_kin_inverse gives them
        (0 and the joints, or 1 + the index of the failed check)."""
        if self._ik is not None:
            q = (ctypes.c_int32 * 6)()
            status = self._marked(IK, self._ik)(
                (ctypes.c_int32 * 6)(*pose),
                ctypes.c_int32(prev_q0),
                SINE_CODES[self.config.sine],
                ATAN_CODES[self.config.atan],
                q,
            )
            return int(status), (q[0], q[1], q[2], q[3], q[4], q[5])
        result = inverse_kinematics(Pose(*pose), prev_q0, self.routines)
        if isinstance(result, Unreachable):
            return REASONS.index(result.reason) + 1, (0, 0, 0, 0, 0, 0)
        return 0, (result.q0, result.q1, result.q2, result.q3, result.q4, result.q5)

    def forward_one(self, q: Int6) -> Int6:
        """Forward kinematics of one joint vector: the pose's six int32 values."""
        if self._fk is not None:
            pose = (ctypes.c_int32 * 6)()
            self._marked(FK, self._fk)((ctypes.c_int32 * 6)(*q), SINE_CODES[self.config.sine], pose)
            return (pose[0], pose[1], pose[2], pose[3], pose[4], pose[5])
        return port_forward(JointAngles(*q), self.routines).to_wire()

    def matches_one(self, q: Int6) -> tuple[int, ...]:
        """Match counts of the six joints, one conversion per joint."""
        return joint_matches(JointAngles(*q), self.routines.match_value)


def _checked_atan2(fn: Callable[[int, int], int]) -> Callable[[int, int], int]:
    """The user's atan2Lookup behind the port's domain rule (|x|, |y| < 2^19: the
    firmware's 32-bit ``y << 12`` would overflow; the port refuses such inputs loudly)."""
    limit = 1 << 19

    def atan2(x: int, y: int) -> int:
        if abs(x) >= limit or abs(y) >= limit:
            raise ValueError(f"atan2Lookup({x}, {y}): |x| and |y| must be below 2**19")
        return int(fn(x, y))

    return atan2


def _sqrt_of(fn: Callable[..., Any]) -> Callable[[float], tuple[int, float]]:
    """The user's arm_sqrt_f32 as the port's routine: (status, float32 output, a Python
    float as the port's); the output is 0.0 unless the function writes it."""

    def sqrt(value: float) -> tuple[int, float]:
        out = ctypes.c_float(0.0)
        status = fn(value, ctypes.byref(out))
        return int(status), out.value

    return sqrt
