"""The child process that runs a user's C: the user's library is loaded and called only here.

:func:`serve` runs in a process started with multiprocessing's ``spawn`` method (a fresh
interpreter importing this module, ctypes and numpy), so a crash in the user's C (a NULL
dereference: SIGSEGV, an abort, ``exit()``) ends this process only, and an endless loop
stalls it only; the parent (:mod:`al5d_fw.user_c.runtime`) reports either. Before every call
into the user's library the child writes the routine's number (1 + its index in
:data:`NAMES`) into a shared ``marker`` and 0 after it, so the parent can name the routine
that crashed or hangs.

Messages on the connection, each a tuple:

- child, once loaded: ``("loaded", names)``, the names of crosscheck.h the user's library
  defines (a frozenset), or ``("error", text)`` if a library does not load;
- parent: ``(method, *args)``; the child answers ``("done", result)``, or ``("raised",
  text)`` when the port's Python code around the user's routines refused a value;
- parent: ``None`` ends the child.

Methods: ``init`` (``twin_init()``), ``reset`` (a fresh copy of the library, its static
variables as after loading, then ``twin_init()``), the batched loops of
crosscheck_driver.c (:class:`Driver`: ``trig``, ``atan2``, ``sqrt``, ``inverse``,
``forward``, ``pwm``; numpy arrays in and out) and the firmware's calls one at a time
(:class:`Firmware`: ``inverse_one``, ``forward_one``, ``matches_one``), which run the port's
kinematics with the user's routines in place of the port's where the library defines them.
"""

from __future__ import annotations

import ctypes
import dataclasses
import shutil
import signal
import sys
from collections.abc import Callable
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import numpy.typing as npt

from al5d_fw.firmware.common import JointAngles, Pose
from al5d_fw.firmware.fixed_point import KinematicsConfig, Routines, cosine_of, port_routines
from al5d_fw.firmware.kinematic import REASONS, Unreachable, inverse_kinematics
from al5d_fw.firmware.kinematic import forward_kinematics as port_forward
from al5d_fw.firmware.pwm import joint_matches

NAMES = (
    "twin_init",
    "twin_sin_q15_cubic",
    "twin_cos_q15_cubic",
    "twin_sin_q15_linear",
    "twin_cos_q15_linear",
    "twin_atan2_lookup",
    "twin_atan2_lookup_nolerp",
    "twin_sqrt_f32",
    "twin_pwm_match",
    "twin_kin_inverse",
    "twin_kin_forward",
)
"""The functions of crosscheck.h."""
SINE_CODES = {"cmsis-cubic": 0, "cmsis-linear": 1}
ATAN_CODES = {"lerp": 0, "nolerp": 1}
"""The profile arguments of twin_kin_inverse / twin_kin_forward (crosscheck.h)."""
PR_SET_PDEATHSIG = 1
"""prctl option (linux/prctl.h): the signal this process gets when its parent exits."""

I16 = npt.NDArray[np.int16]
I32 = npt.NDArray[np.int32]
F32 = npt.NDArray[np.float32]
Int6 = tuple[int, int, int, int, int, int]


def sine_names(config: KinematicsConfig) -> tuple[str, str]:
    """The header's sine and cosine of the configuration's sine profile."""
    flavour = "cubic" if config.sine == "cmsis-cubic" else "linear"
    return f"twin_sin_q15_{flavour}", f"twin_cos_q15_{flavour}"


def atan_name(config: KinematicsConfig) -> str:
    """The header's atan2Lookup of the configuration's atan profile."""
    return "twin_atan2_lookup" if config.atan == "lerp" else "twin_atan2_lookup_nolerp"


class Marker(Protocol):
    """The shared value the child writes the running routine's number into."""

    value: int


def _ptr(dtype: Any) -> Any:
    return np.ctypeslib.ndpointer(dtype=dtype, flags="C_CONTIGUOUS")


class Driver:
    """The C loops of crosscheck_driver.c, each taking a function of the user's library."""

    def __init__(self, lib: ctypes.CDLL, user: ctypes.CDLL, marker: Marker) -> None:
        self.user = user
        self.marker = marker
        size, cint, vp = ctypes.c_size_t, ctypes.c_int, ctypes.c_void_p
        i32 = _ptr(np.int32)
        signatures: dict[str, list[Any]] = {
            "xc_trig_n": [vp, _ptr(np.int16), _ptr(np.int16), size],
            "xc_atan2_n": [vp, _ptr(np.intc), _ptr(np.intc), _ptr(np.uint16), size],
            "xc_sqrt_n": [vp, _ptr(np.float32), _ptr(np.float32), i32, size],
            "xc_inverse_n": [vp, i32, i32, size, cint, cint, i32, i32],
            "xc_forward_n": [vp, i32, size, cint, i32],
            "xc_pwm_n": [vp, cint, i32, i32, size],
        }
        for name, argtypes in signatures.items():
            fn = getattr(lib, name)
            fn.argtypes = argtypes
            fn.restype = None
        self.lib = lib

    def present(self) -> frozenset[str]:
        """The names of crosscheck.h that the user's library defines."""
        return frozenset(name for name in NAMES if hasattr(self.user, name))

    def init(self) -> None:
        """Call the user's ``twin_init()`` if it defines one."""
        if hasattr(self.user, "twin_init"):
            fn = self.user.twin_init
            fn.argtypes, fn.restype = [], None
            self._mark("twin_init")
            fn()
            self.marker.value = 0

    def _mark(self, name: str) -> None:
        self.marker.value = NAMES.index(name) + 1

    def _address(self, name: str) -> int:
        """The address of the user's function ``name``, marked as the routine running."""
        value = ctypes.cast(getattr(self.user, name), ctypes.c_void_p).value
        assert value is not None
        self._mark(name)
        return value

    def trig(self, name: str, x: I16) -> I16:
        """One of the sines or cosines on int16 angles."""
        out = np.empty_like(x)
        self.lib.xc_trig_n(self._address(name), x, out, x.size)
        return out

    def atan2(self, name: str, x: I32, y: I32) -> npt.NDArray[np.uint16]:
        """One of the atan2Lookup variants on (x, y) pairs."""
        out = np.empty(x.size, dtype=np.uint16)
        xs, ys = x.astype(np.intc), y.astype(np.intc)
        self.lib.xc_atan2_n(self._address(name), xs, ys, out, x.size)
        return out

    def sqrt(self, v: F32) -> tuple[I32, F32]:
        """twin_sqrt_f32 on float32 inputs: (status, output)."""
        out = np.empty_like(v)
        status = np.empty(v.size, dtype=np.int32)
        self.lib.xc_sqrt_n(self._address("twin_sqrt_f32"), v, out, status, v.size)
        return status, out

    def inverse(self, poses: I32, prev: I32, sine: int, atan: int) -> tuple[I32, I32]:
        """twin_kin_inverse on (n, 6) poses with their previous q0: (status, q)."""
        q = np.empty_like(poses)
        status = np.empty(len(poses), dtype=np.int32)
        fn = self._address("twin_kin_inverse")
        self.lib.xc_inverse_n(fn, poses, prev, len(poses), sine, atan, q, status)
        return status, q

    def forward(self, q: I32, sine: int) -> I32:
        """twin_kin_forward on (n, 6) joint vectors."""
        out = np.empty_like(q)
        self.lib.xc_forward_n(self._address("twin_kin_forward"), q, len(q), sine, out)
        return out

    def pwm(self, joint: int, values: I32) -> I32:
        """twin_pwm_match of one joint on its values."""
        out = np.empty_like(values)
        self.lib.xc_pwm_n(self._address("twin_pwm_match"), joint, values, out, values.size)
        return out


class Firmware:
    """The firmware's calls one at a time: the port's kinematics on the configuration's
    routines, each replaced by the user's where the library defines it (the user's
    twin_kin_inverse / twin_kin_forward replace the whole kinematics)."""

    def __init__(self, user: ctypes.CDLL, config: KinematicsConfig, marker: Marker) -> None:
        self.user = user
        self.marker = marker
        self.config = config
        self.routines = self._routines(port_routines(config))
        self._ik = self._function("twin_kin_inverse", ctypes.c_int)
        self._fk = self._function("twin_kin_forward", None)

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
        sqrt = self._c("twin_sqrt_f32", [ctypes.c_float, float_p], ctypes.c_int32)
        if sqrt is not None:
            changes["sqrt"] = _sqrt_of(sqrt)
        pwm = self._c("twin_pwm_match", [cint, ctypes.c_int32], ctypes.c_int32)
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
            status = self._marked("twin_kin_inverse", self._ik)(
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
            self._marked("twin_kin_forward", self._fk)(
                (ctypes.c_int32 * 6)(*q), SINE_CODES[self.config.sine], pose
            )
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


def _sqrt_of(fn: Callable[..., Any]) -> Callable[[np.float32], tuple[int, np.float32]]:
    """The user's arm_sqrt_f32 as the port's routine: (status, float32 output); the output
    is 0.0 unless the function writes it."""

    def sqrt(value: np.float32) -> tuple[int, np.float32]:
        out = ctypes.c_float(0.0)
        status = fn(float(value), ctypes.byref(out))
        return int(status), np.float32(out.value)

    return sqrt


class Loaded:
    """The libraries of one (re)load: the driver's loops and the firmware's calls."""

    def __init__(
        self, user_lib: Path, driver_lib: Path, config: KinematicsConfig, marker: Marker
    ) -> None:
        user = ctypes.CDLL(str(user_lib))
        self.driver = Driver(ctypes.CDLL(str(driver_lib)), user, marker)
        self.firmware = Firmware(user, config, marker)


def _follow_the_parent() -> None:
    """Leave Ctrl-C to the parent (it ends this child); on Linux, also die with it, so a
    user's endless loop never outlives a killed ``al5d-fw``."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        ctypes.CDLL(None).prctl(PR_SET_PDEATHSIG, signal.SIGKILL)


class _Session:
    """The child's state: the current load of the libraries and the request table."""

    def __init__(
        self, user_lib: Path, driver_lib: Path, config: KinematicsConfig, marker: Marker
    ) -> None:
        self.paths = (user_lib, driver_lib)
        self.config = config
        self.marker = marker
        self.loads = 0
        self.current = Loaded(user_lib, driver_lib, config, marker)

    def reset(self) -> None:
        """A fresh copy of the user's library (static variables as after loading), then
        its twin_init()."""
        self.loads += 1
        user_lib, driver_lib = self.paths
        copy = user_lib.with_name(f"{user_lib.stem}.{self.loads}{user_lib.suffix}")
        shutil.copyfile(user_lib, copy)
        self.current = Loaded(copy, driver_lib, self.config, self.marker)
        self.current.driver.init()

    def handlers(self) -> dict[str, Callable[..., Any]]:
        driver, firmware = self.current.driver, self.current.firmware
        return {
            "init": driver.init,
            "reset": self.reset,
            "trig": driver.trig,
            "atan2": driver.atan2,
            "sqrt": driver.sqrt,
            "inverse": driver.inverse,
            "forward": driver.forward,
            "pwm": driver.pwm,
            "inverse_one": firmware.inverse_one,
            "forward_one": firmware.forward_one,
            "matches_one": firmware.matches_one,
        }


def serve(
    conn: Connection, user_lib: Path, driver_lib: Path, config: KinematicsConfig, marker: Marker
) -> None:
    """The child's main loop (module docstring): load both libraries, then answer calls
    until told to stop or the parent is gone."""
    _follow_the_parent()
    try:
        session = _Session(user_lib, driver_lib, config, marker)
    except OSError as error:
        conn.send(("error", f"cannot load the compiled library: {error}"))
        return
    conn.send(("loaded", session.current.driver.present()))
    handlers = session.handlers()
    while (request := _next_request(conn)) is not None:
        method, *args = request
        handler = handlers.get(method)
        if handler is None:
            conn.send(("error", f"unknown request {method!r}"))
            continue
        try:
            result = handler(*args)
        except Exception as error:  # the port's checks on the user's values: reported
            marker.value = 0
            conn.send(("raised", f"{type(error).__name__}: {error}"))
            continue
        if method == "reset":
            handlers = session.handlers()
        conn.send(("done", result))


def _next_request(conn: Connection) -> tuple[Any, ...] | None:
    """The parent's next request; None when it says stop or has gone away."""
    try:
        request: tuple[Any, ...] | None = conn.recv()
    except (EOFError, OSError):
        return None
    return request
