"""The parent's side of a user's C: its child process, and the firmware's kinematics on it.

- :class:`ChildProcess`: one child (al5d_fw.user_c.worker) holding the user's library;
  every call waits at most a given time; a child that dies or stalls becomes a
  :class:`UserCodeError` naming the routine that was running (the child's marker).
- :class:`UserCode`: a C configuration ready to call: compiled (al5d_fw.user_c.build),
  loaded in its child, checked against the configuration (:func:`check_used`).
- :class:`CKinematics`: kinematic.c and pwm.c's angle -> match conversion as linked with
  the user's C (al5d_fw.firmware.kinematic.Kinematics): a call whose routines the C defines
  goes to the child, once per firmware call (one inverse kinematics per new target, the
  six joints' conversions of one new target in one request); any other call runs in the
  port here. :func:`open_kinematics` gives the port or this, as the configuration says.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import signal
import threading
import weakref
from collections import Counter
from collections.abc import Collection
from multiprocessing.connection import Connection
from multiprocessing.process import BaseProcess
from types import TracebackType
from typing import Any, Literal

from al5d_fw.firmware.common import JointAngles, Pose
from al5d_fw.firmware.fixed_point import ConfigError, KinematicsConfig
from al5d_fw.firmware.kinematic import REASONS, Kinematics, PortKinematics, Unreachable
from al5d_fw.fixmath.c_int import wrap_int16
from al5d_fw.user_c.build import BuildError, Library, build
from al5d_fw.user_c.worker import NAMES, atan_name, serve, sine_names

STARTUP_TIMEOUT_S = 60.0
"""Seconds a child may take to start and load the libraries."""
CYCLES_PER_MS = 100_000
"""CPU cycles per millisecond, for the virtual time in messages."""


def exit_text(code: int | None) -> str:
    """A child's end as text: ``crashed (SIGSEGV)``, ``exited (status 3)``."""
    if code is not None and code < 0:
        try:
            return f"crashed ({signal.Signals(-code).name})"
        except ValueError:
            return f"crashed (signal {-code})"
    if code is not None and code > 0xFFFF:  # a Windows exception code, e.g. 0xC0000005
        return f"crashed (exit code 0x{code:08X})"
    return f"exited (status {code})"


Failure = Literal["crashed", "timeout", "refused"]
"""How the user's C failed: its process ended (a signal, ``exit()``), it did not return
in time, or it returned what the firmware cannot use."""


class UserCodeError(RuntimeError):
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
            ms = f"{self.cycle / CYCLES_PER_MS:.5f}".rstrip("0").rstrip(".")
            text += f", at cycle {self.cycle} ({ms} ms)"
        return text


class ChildProcess:
    """The child process that loads a user's library (al5d_fw.user_c.worker).

    :meth:`start` starts it and returns the header functions the library defines;
    :meth:`call` sends one request and waits for the answer at most ``timeout`` seconds.
    After a crash or a timeout the child is gone (:attr:`running` is False).
    """

    def __init__(self, library: Library, config: KinematicsConfig) -> None:
        self.library = library
        self.config = config
        self._context = multiprocessing.get_context("spawn")
        self._marker = self._context.RawValue("i", 0)
        self._process: BaseProcess | None = None
        self._conn: Connection | None = None

    @property
    def running(self) -> bool:
        """True while a child is there to call."""
        return self._conn is not None

    def start(self, timeout: float = STARTUP_TIMEOUT_S) -> frozenset[str]:
        """Start the child; the names of crosscheck.h the library defines (BuildError if it
        does not load, UserCodeError if the child dies or stalls while loading)."""
        parent, child = self._context.Pipe()
        process = self._context.Process(
            target=serve,
            args=(child, self.library.user, self.library.driver, self.config, self._marker),
            name="al5d-user-c",
            daemon=True,
        )
        process.start()
        child.close()
        self._process, self._conn = process, parent
        kind, value = self._receive(timeout, "loading the library")
        if kind == "error":
            self.close()
            raise BuildError(value)
        names: frozenset[str] = value
        return names

    def call(self, method: str, *args: Any, timeout: float, caller: str = "") -> Any:
        """One request, its answer within ``timeout`` seconds; UserCodeError otherwise."""
        if self._conn is None:
            raise UserCodeError(caller or method, "cannot be called: its process has ended")
        try:
            self._conn.send((method, *args))
        except OSError:
            self._receive(0.0, caller or method)  # the child is gone: raises with its end
        kind, value = self._receive(timeout, caller or method)
        if kind == "raised":
            raise UserCodeError(caller or method, f"failed: {value}")
        if kind != "done":
            raise UserCodeError(caller or method, f"failed in the child process: {value}")
        return value

    def _receive(self, wait: float, doing: str) -> tuple[str, Any]:
        """The child's next message; UserCodeError (and the child stopped) if it dies or
        sends nothing within ``wait`` seconds."""
        assert self._conn is not None and self._process is not None
        try:
            if self._conn.poll(wait):
                message: tuple[str, Any] = self._conn.recv()
                return message
        except (EOFError, OSError):
            self._process.join(5.0)
            code = self._process.exitcode
            routine = self._routine()
            self._discard()
            raise UserCodeError(routine or doing, exit_text(code), doing, "crashed") from None
        routine = self._routine()
        self._discard()
        problem = f"did not return within {wait:g} s (an endless loop?)"
        raise UserCodeError(routine or doing, problem, doing, "timeout")

    def _routine(self) -> str:
        """The user's function the child was in (its marker), or empty."""
        code = int(self._marker.value)
        return NAMES[code - 1] if 0 < code <= len(NAMES) else ""

    def _discard(self) -> None:
        """Kill the child (if alive) and forget it."""
        if self._process is not None:
            if self._process.is_alive():
                self._process.kill()
            self._process.join()
            self._process.close()
        if self._conn is not None:
            self._conn.close()
        self._process = self._conn = None

    def close(self) -> None:
        """End the child: asked to quit, killed if it does not within a second."""
        if self._conn is not None and self._process is not None:
            with contextlib.suppress(OSError):
                self._conn.send(None)
            self._process.join(1.0)
        self._discard()


def _close_child(child: ChildProcess) -> None:
    child.close()


IK_NAMES = ("twin_kin_inverse",)
FK_NAMES = ("twin_kin_forward",)


def check_used(config: KinematicsConfig, present: Collection[str]) -> None:
    """ConfigError if the C defines none of the routines the configuration calls, or a knob
    or table would have no effect because the C replaces every routine it changes."""
    sin_name, cos_name = sine_names(config)
    atan = atan_name(config)
    called = (sin_name, cos_name, atan, "twin_sqrt_f32", "twin_pwm_match", *IK_NAMES, *FK_NAMES)
    files = " + ".join(c.name for c in config.c_sources)
    if not any(name in present for name in called):
        defined = ", ".join(sorted(set(present) - {"twin_init"})) or "none"
        raise ConfigError(
            f"{files} defines none of the routines this configuration calls "
            f"({', '.join(called)}); it defines: {defined}"
        )
    ik, fk = "twin_kin_inverse" in present, "twin_kin_forward" in present
    dead = {
        "sine-table": config.sine_table is not None and (sin_name in present or (ik and fk)),
        "atan-table": config.atan_table is not None and (atan in present or ik),
        f"angles={config.angles}": config.angles != "round" and ik and fk,
        f"products={config.products}": config.products != "round" and ik and fk,
        f"atan-bits={config.atan_bits}": config.atan_bits != 18 and ik,
        f"pwm={config.pwm}": config.pwm != "truncate" and "twin_pwm_match" in present,
    }
    for item, is_dead in dead.items():
        if is_dead:
            raise ConfigError(f"{item} has no effect: {files} defines every routine it changes")


class UserCode:
    """A C configuration ready to call: compiled, loaded in its child process, twin_init()
    called. ``present``: the header functions the library defines. A context manager;
    :meth:`close` (or garbage collection, or the end of the program) ends the child.

    Calls are serialised (one request at a time, from any thread). Each waits at most the
    configuration's ``c_timeout`` seconds. BuildError if the sources do not build or load,
    ConfigError if they do not fit the configuration (:func:`check_used`).
    """

    def __init__(self, config: KinematicsConfig) -> None:
        if not config.uses_c:
            raise ConfigError("the configuration names no C sources")
        self.config = config
        self.library = build(config.c_sources, config.cflags, config.cc)
        self._child = ChildProcess(self.library, config)
        self._lock = threading.Lock()
        self._finalizer = weakref.finalize(self, _close_child, self._child)
        self.present = self._child.start()
        try:
            check_used(config, self.present)
            self.call("init", caller="twin_init")
        except BaseException:
            self.close()
            raise

    def __enter__(self) -> UserCode:
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        value: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def provides(self, name: str) -> bool:
        """True when the user's library defines the header function ``name``."""
        return name in self.present

    def call(self, method: str, *args: Any, caller: str = "") -> Any:
        """One request to the child (al5d_fw.user_c.worker); UserCodeError on a failure."""
        with self._lock:
            return self._child.call(method, *args, timeout=self.config.c_timeout, caller=caller)

    def reset(self) -> None:
        """A system reset: a fresh copy of the library (its statics as after loading) and
        twin_init() again."""
        self.call("reset", caller="twin_init")

    def close(self) -> None:
        """End the child process."""
        self._finalizer()


class CKinematics:
    """The firmware's kinematics linked with a user's C (module docstring). ``calls``
    counts the requests to the child per firmware call (``inverse``, ``forward``,
    ``matches``)."""

    def __init__(self, user: UserCode) -> None:
        self.user = user
        self.calls: Counter[str] = Counter()
        self.config = config = user.config
        self.port = PortKinematics(config)
        sin_name, cos_name = sine_names(config)
        atan = atan_name(config)
        inverse = {sin_name, cos_name, atan, "twin_sqrt_f32", *IK_NAMES}
        self._c_inverse = bool(user.present & inverse)
        self._c_forward = bool(user.present & {sin_name, cos_name, *FK_NAMES})
        self._c_matches = user.provides("twin_pwm_match")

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
        raise UserCodeError("twin_kin_inverse", problem, caller)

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
        values: tuple[int, ...] = self.user.call(
            "matches_one", tuple(q), caller="angle -> match conversion"
        )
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
    return CKinematics(UserCode(config))
