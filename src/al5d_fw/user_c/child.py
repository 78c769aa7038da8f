"""The user's C in its child process, from the parent's side: start, calls, failures.

- :class:`ChildProcess`: one child (al5d_fw.user_c.worker) holding the user's library;
  every call waits at most a given time; a child that dies or stalls becomes a
  :class:`~al5d_fw.user_c.runtime.UserCodeError` naming the routine that was running (the
  shared file).
- :class:`UserCode`: a C configuration ready to call: compiled (al5d_fw.user_c.build),
  loaded in its child, checked against the configuration (:func:`check_used`).

Imported only where a configuration has C sources (al5d_fw.user_c.runtime.open_kinematics,
the sweeps, crosscheck): a board on the port's kinematics never starts a process, nor
imports what it takes (subprocess, sockets, the shared file, numpy).
"""

from __future__ import annotations

import contextlib
import pickle
import subprocess
import threading
import weakref
from collections.abc import Callable, Collection
from multiprocessing.connection import Connection
from types import TracebackType
from typing import Any

import numpy as np

from al5d_fw import python_child
from al5d_fw.firmware.fixed_point import DEFAULT_CONFIG, ConfigError, KinematicsConfig
from al5d_fw.python_child import exit_text
from al5d_fw.user_c.build import BuildError, Library, build
from al5d_fw.user_c.names import (
    FK,
    IK,
    NAMES,
    PWM,
    atan_name,
    forward_routines,
    inverse_routines,
    sine_names,
)
from al5d_fw.user_c.runtime import UserCodeError
from al5d_fw.user_c.shared import DATA_OFFSET, ArrayRef, Shared, request_size
from al5d_fw.user_c.worker import Setup

STARTUP_TIMEOUT_S = 60.0
"""Seconds a child may take to start and load the libraries."""


class ChildProcess:
    """The child process that loads a user's library (al5d_fw.user_c.worker).

    :meth:`start` starts it and returns the header functions the library defines;
    :meth:`call` sends one request and waits for the answer at most ``timeout`` seconds.
    After a crash or a timeout the child is gone (:attr:`running` is False).

    The child is ``python -m al5d_fw.user_c.worker`` (not multiprocessing's spawn, which
    would run the importing program's main module again): the requests go over a socket
    pair, the setup over its stdin; the running routine's number and the arrays of batched
    calls go through a file both map (:class:`~al5d_fw.user_c.shared.Shared`). What the
    user's C prints goes to this process's stderr.
    """

    def __init__(self, library: Library, config: KinematicsConfig) -> None:
        self.library = library
        self.config = config
        self._process: subprocess.Popen[bytes] | None = None
        self._conn: Connection | None = None
        self._shared: Shared | None = None

    @property
    def running(self) -> bool:
        """True while a child is there to call."""
        return self._conn is not None

    def start(self, timeout: float = STARTUP_TIMEOUT_S) -> frozenset[str]:
        """Start the child; the names of crosscheck.h the library defines (BuildError if it
        does not load, UserCodeError if the child dies or stalls while loading)."""
        self._shared = Shared.create()
        config = pickle.dumps(self.config)
        setup = Setup(self.library.user, self.library.driver, config, self._shared.path)
        self._process, self._conn = python_child.start("al5d_fw.user_c.worker", setup)
        kind, value = self._receive(timeout, "loading the library")
        if kind == "error":
            self.close()
            raise BuildError(value)
        names: frozenset[str] = value
        return names

    def call(self, method: str, *args: Any, timeout: float, caller: str = "") -> Any:
        """One request, its answer within ``timeout`` seconds; UserCodeError otherwise."""
        self.send(method, *args, caller=caller)
        return self.answer(timeout, caller or method)

    def send(self, method: str, *args: Any, caller: str = "") -> None:
        """Send one request (:meth:`answer` waits for its answer); its arrays go through
        the shared file."""
        if self._conn is None or self._shared is None:
            raise UserCodeError(caller or method, "cannot be called: its process has ended")
        shared = self._shared
        arrays = [a for a in args if isinstance(a, np.ndarray)]
        if arrays:
            shared.grow(request_size(arrays))
            refs = iter(shared.put(arrays, DATA_OFFSET)[0])
            args = tuple(next(refs) if isinstance(a, np.ndarray) else a for a in args)
        try:
            self._conn.send((method, shared.size, *args))
        except OSError:
            self._receive(0.0, caller or method)  # the child is gone: raises with its end

    def answer(self, timeout: float, doing: str) -> Any:
        """The answer to the request sent last, within ``timeout`` seconds (its arrays
        copied out of the shared file)."""
        kind, value = self._receive(timeout, doing)
        if kind == "raised":
            raise UserCodeError(doing, f"failed: {value}")
        if kind != "done":
            raise UserCodeError(doing, f"failed in the child process: {value}")
        assert self._shared is not None
        if isinstance(value, ArrayRef):
            return self._shared.take(value)
        if isinstance(value, tuple):
            shared = self._shared
            return tuple(shared.take(v) if isinstance(v, ArrayRef) else v for v in value)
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
            try:
                code: int | None = self._process.wait(5.0)
            except subprocess.TimeoutExpired:
                code = None
            routine = self._routine()
            self._discard()
            raise UserCodeError(routine or doing, exit_text(code), doing, "crashed") from None
        routine = self._routine()
        self._discard()
        problem = f"did not return within {wait:g} s (an endless loop?)"
        raise UserCodeError(routine or doing, problem, doing, "timeout")

    def _routine(self) -> str:
        """The user's function the child was in (the shared file says), or empty."""
        code = 0 if self._shared is None else self._shared.value
        return NAMES[code - 1] if 0 < code <= len(NAMES) else ""

    def _discard(self) -> None:
        """Kill the child (if alive) and forget it."""
        if self._process is not None:
            if self._process.poll() is None:
                self._process.kill()
            self._process.wait()
        if self._conn is not None:
            self._conn.close()
        if self._shared is not None:
            self._shared.close()
        self._process = self._conn = self._shared = None

    def close(self) -> None:
        """End the child: asked to quit (so that it ends as a program does: what the user's
        C printed is flushed), reaped by a thread of its own, not waited for here."""
        process, conn = self._process, self._conn
        if process is None or conn is None:
            self._discard()
            return
        with contextlib.suppress(OSError):
            conn.send(None)
        conn.close()
        if self._shared is not None:
            self._shared.close()
        self._process = self._conn = self._shared = None
        python_child.reap_later(process)


def _close_child(child: ChildProcess) -> None:
    child.close()


def check_used(config: KinematicsConfig, present: Collection[str]) -> None:
    """ConfigError if the C defines none of the routines the configuration calls, or a knob
    or table would have no effect because the C replaces every routine it changes."""
    sin_name = sine_names(config)[0]
    atan = atan_name(config)
    called = sorted(inverse_routines(config) | forward_routines(config) | {PWM})
    files = " + ".join(c.name for c in config.c_sources)
    if not any(name in present for name in called):
        defined = ", ".join(sorted(set(present) - {"twin_init"})) or "none"
        raise ConfigError(
            f"{files} defines none of the routines this configuration calls "
            f"({', '.join(called)}); it defines: {defined}"
        )
    ik, fk = IK in present, FK in present
    default = DEFAULT_CONFIG
    dead = {
        "sine-table": config.sine_table is not None and (sin_name in present or (ik and fk)),
        "atan-table": config.atan_table is not None and (atan in present or ik),
        f"angles={config.angles}": config.angles != default.angles and ik and fk,
        f"products={config.products}": config.products != default.products and ik and fk,
        f"atan-bits={config.atan_bits}": config.atan_bits != default.atan_bits and ik,
        f"pwm={config.pwm}": config.pwm != default.pwm and PWM in present,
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
        return self.submit(method, *args, caller=caller)()

    def submit(self, method: str, *args: Any, caller: str = "") -> Callable[[], Any]:
        """Send one request now; the function returned waits for its answer (call it
        exactly once: no other request reaches the child before it is called)."""
        self._lock.acquire()
        try:
            self._child.send(method, *args, caller=caller)
        except BaseException:
            self._lock.release()
            raise
        collected = False

        def answer() -> Any:
            nonlocal collected
            if collected:
                raise RuntimeError(f"the answer to {method!r} was already collected")
            collected = True
            try:
                return self._child.answer(self.config.c_timeout, caller or method)
            finally:
                self._lock.release()

        return answer

    def reset(self) -> None:
        """A system reset: a fresh copy of the library (its statics as after loading) and
        twin_init() again."""
        self.call("reset", caller="twin_init")

    def close(self) -> None:
        """End the child process."""
        self._finalizer()
