"""The child process that runs a user's C: the user's library is loaded and called only here.

:func:`serve` runs in a process of its own (``python -m al5d_fw.user_c.worker``, started
by al5d_fw.user_c.child.ChildProcess), so a crash in the user's C (a NULL
dereference: SIGSEGV, an abort, ``exit()``) ends this process only, and an endless loop
stalls it only; the parent (:mod:`al5d_fw.user_c.child`) reports either. Before every call
into the user's library the child writes the routine's number (1 + its index in
:data:`NAMES`) into the shared file and 0 after it, so the parent can name the routine
that crashed or hangs.

Messages on the connection, each a tuple:

- child, once loaded: ``("loaded", names)``, the names of crosscheck.h the user's library
  defines (a frozenset), or ``("error", text)`` if a library does not load;
- parent: ``(method, size, *args)``, ``size`` the shared file's (al5d_fw.user_c.shared),
  arrays as ArrayRefs into it; the child answers ``("done", result)`` (its arrays as
  ArrayRefs too, where they fit), or ``("raised", text)`` when the port's Python code
  around the user's routines refused a value;
- parent: ``None`` ends the child.

Methods: ``init`` (``twin_init()``), ``reset`` (a fresh copy of the library, its static
variables as after loading, then ``twin_init()``), the batched loops of
crosscheck_driver.c (:class:`Driver`: ``trig``, ``atan2``, ``sqrt``, ``inverse``,
``forward``, ``pwm``; numpy arrays in and out) and the firmware's calls one at a time
(:class:`~al5d_fw.user_c.calls.FirmwareCalls`: ``inverse_one``, ``forward_one``,
``matches_one``), which run the port's kinematics with the user's routines in place of the
port's where the library defines them; the firmware's modules are imported only then.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import pickle
import shutil
import sys
import tempfile
from dataclasses import dataclass
from multiprocessing.connection import Connection
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from al5d_fw import python_child
from al5d_fw.user_c.names import NAMES
from al5d_fw.user_c.shared import DATA_OFFSET, ArrayRef, Shared

if TYPE_CHECKING:
    from al5d_fw.user_c.calls import FirmwareCalls

I16 = npt.NDArray[np.int16]
I32 = npt.NDArray[np.int32]
F32 = npt.NDArray[np.float32]


@dataclass(frozen=True)
class Setup:
    """What the child is started with: the libraries, the configuration (pickled: it is
    unpickled, and the firmware imported, only when the firmware first calls), the shared
    file (al5d_fw.user_c.shared)."""

    user_lib: Path
    driver_lib: Path
    config: bytes
    shared: Path


def _ptr(dtype: Any) -> Any:
    return np.ctypeslib.ndpointer(dtype=dtype, flags="C_CONTIGUOUS")


class Driver:
    """The C loops of crosscheck_driver.c, each taking a function of the user's library."""

    def __init__(self, lib: ctypes.CDLL, user: ctypes.CDLL, shared: Shared) -> None:
        self.user = user
        self.shared = shared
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
            self.shared.value = 0

    def _mark(self, name: str) -> None:
        self.shared.value = NAMES.index(name) + 1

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


class Loaded:
    """The libraries of one (re)load: the driver's loops, and the firmware's calls
    (:mod:`al5d_fw.user_c.calls`, built on first use)."""

    def __init__(self, user_lib: Path, driver_lib: Path, config: bytes, shared: Shared) -> None:
        self.user = ctypes.CDLL(str(user_lib))
        self.driver = Driver(ctypes.CDLL(str(driver_lib)), self.user, shared)
        self.config = config
        self.shared = shared
        self._firmware: FirmwareCalls | None = None

    @property
    def firmware(self) -> FirmwareCalls:
        """The firmware's calls on this load of the library."""
        if self._firmware is None:
            from al5d_fw.user_c.calls import FirmwareCalls

            config = pickle.loads(self.config)
            self._firmware = FirmwareCalls(self.user, config, self.shared)
        return self._firmware


class _Session:
    """The child's state: the current load of the libraries and the request table."""

    def __init__(self, user_lib: Path, driver_lib: Path, config: bytes, shared: Shared) -> None:
        self.paths = (user_lib, driver_lib)
        self.config = config
        self.shared = shared
        self.current = Loaded(user_lib, driver_lib, config, shared)

    def reset(self) -> None:
        """A fresh copy of the user's library (static variables as after loading), then
        its twin_init(). The copy has a name of its own (other children may load the same
        library) and is removed once loaded."""
        user_lib, driver_lib = self.paths
        fd, name = tempfile.mkstemp(
            prefix=f"{user_lib.stem}.", suffix=user_lib.suffix, dir=user_lib.parent
        )
        os.close(fd)
        copy = Path(name)
        try:
            shutil.copyfile(user_lib, copy)
            self.current = Loaded(copy, driver_lib, self.config, self.shared)
        finally:
            with contextlib.suppress(OSError):
                copy.unlink()
        self.current.driver.init()

    def handle(self, method: str, args: list[Any]) -> Any:
        """Answer one request (KeyError for an unknown method)."""
        if method == "reset":
            return self.reset()
        if method in DRIVER_METHODS:
            return getattr(self.current.driver, method)(*args)
        if method in FIRMWARE_METHODS:
            return getattr(self.current.firmware, method)(*args)
        raise KeyError(method)


DRIVER_METHODS = frozenset({"init", "trig", "atan2", "sqrt", "inverse", "forward", "pwm"})
"""The requests the driver's loops answer (arrays)."""
FIRMWARE_METHODS = frozenset({"inverse_one", "forward_one", "matches_one"})
"""The requests the firmware's calls answer (one pose or joint vector)."""


def serve(
    conn: Connection, user_lib: Path, driver_lib: Path, config: bytes, shared: Shared
) -> None:
    """The child's main loop (module docstring): load both libraries, then answer calls
    until told to stop or the parent is gone."""
    python_child.follow_the_parent()
    try:
        session = _Session(user_lib, driver_lib, config, shared)
    except OSError as error:
        conn.send(("error", f"cannot load the compiled library: {error}"))
        return
    conn.send(("loaded", session.current.driver.present()))
    while (request := _next_request(conn)) is not None:
        method, size, *refs = request
        shared.follow(size)
        args = [shared.view(a) if isinstance(a, ArrayRef) else a for a in refs]
        try:
            result = session.handle(method, args)
        except KeyError:
            conn.send(("error", f"unknown request {method!r}"))
            continue
        except Exception as error:  # the port's checks on the user's values: reported
            shared.value = 0
            conn.send(("raised", f"{type(error).__name__}: {error}"))
            continue
        end = max((a.offset + a.nbytes for a in refs if isinstance(a, ArrayRef)), default=0)
        del args
        conn.send(("done", _shared_result(result, shared, max(end, DATA_OFFSET))))


def _shared_result(result: Any, shared: Shared, start: int) -> Any:
    """``result`` with its arrays (an array, or a tuple holding arrays) copied into the
    shared file after the request's and sent as ArrayRefs, where they fit."""
    parts = result if isinstance(result, tuple) else (result,)
    arrays = [p for p in parts if isinstance(p, np.ndarray)]
    if not arrays or not shared.fits(arrays, start):
        return result
    refs = iter(shared.put(arrays, start)[0])
    shared_parts = tuple(next(refs) if isinstance(p, np.ndarray) else p for p in parts)
    return shared_parts if isinstance(result, tuple) else shared_parts[0]


def _next_request(conn: Connection) -> tuple[Any, ...] | None:
    """The parent's next request; None when it says stop or has gone away."""
    try:
        request: tuple[Any, ...] | None = conn.recv()
    except (EOFError, OSError):
        return None
    return request


def main(argv: list[str]) -> None:
    """``python -m al5d_fw.user_c.worker FD`` (POSIX: the inherited socket's descriptor) or
    ``... share`` (Windows: the socket comes shared on stdin): the pickled ``(shared bytes,
    Setup)`` on stdin, then :func:`serve`. The user's printing goes to stdout, which the
    parent points at its stderr."""
    conn, setup = python_child.connect(argv)
    shared = Shared(setup.shared)
    try:
        serve(conn, setup.user_lib, setup.driver_lib, setup.config, shared)
    finally:
        shared.close()


if __name__ == "__main__":
    main(sys.argv[1:])
