"""A Python child process on a connection: ``python -m MODULE``, started and joined.

The user's C (:mod:`al5d_fw.user_c.child`) and the sweep workers
(:mod:`al5d_fw.parallel.processes`) run in children of this kind. The child is
``python -m MODULE`` (not multiprocessing's spawn, which would run the importing program's
main module again): the messages go over a socket pair (a
:class:`multiprocessing.connection.Connection` on each side), the pickled setup over its
stdin, and what the child prints to stdout goes to this process's stderr. Its module
path puts this al5d_fw first.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import pickle
import signal
import socket
import subprocess
import sys
import threading
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Any

import al5d_fw

PR_SET_PDEATHSIG = 1
"""prctl option (linux/prctl.h): the signal this process gets when its parent exits."""


def start(module: str, setup: Any) -> tuple[subprocess.Popen[bytes], Connection]:
    """Start ``python -m module`` with ``setup`` (pickled) on its stdin; the process and
    this side's connection (the child gets the other side from :func:`connect`)."""
    parent, child = socket.socketpair()
    command = [sys.executable, "-m", module]
    options: dict[str, Any] = {"stdin": subprocess.PIPE, "stdout": _stderr(), "env": _env()}
    if sys.platform == "win32":
        process = subprocess.Popen([*command, "share"], **options)
        shared = child.share(process.pid)
    else:
        process = subprocess.Popen(
            [*command, str(child.fileno())], pass_fds=(child.fileno(),), **options
        )
        shared = b""
    child.close()
    conn = Connection(parent.detach())
    assert process.stdin is not None
    with contextlib.suppress(OSError):
        process.stdin.write(pickle.dumps((shared, setup)))
        process.stdin.close()
    return process, conn


def connect(argv: list[str]) -> tuple[Connection, Any]:
    """The child's side of :func:`start`: its connection and the setup. ``argv``: the
    inherited socket's descriptor (POSIX) or ``share`` (Windows: the socket comes shared
    on stdin, with the setup)."""
    shared, setup = pickle.loads(sys.stdin.buffer.read())
    if sys.platform == "win32":
        return Connection(socket.fromshare(shared).detach()), setup
    return Connection(int(argv[0])), setup


def follow_the_parent() -> None:
    """In the child: leave Ctrl-C to the parent (it ends this child); on Linux, also die
    with it, so that no child outlives a killed ``al5d-fw``."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        ctypes.CDLL(None).prctl(PR_SET_PDEATHSIG, signal.SIGKILL)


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


def reap_later(process: subprocess.Popen[bytes]) -> None:
    """Reap a child that was asked to quit, by a thread of its own: waited for a second,
    then killed."""
    threading.Thread(target=_reap, args=(process,), daemon=True).start()


def _reap(process: subprocess.Popen[bytes]) -> None:
    try:
        process.wait(1.0)
    except subprocess.TimeoutExpired:
        process.kill()
        process.wait()


def _stderr() -> int | None:
    """This process's stderr as a file descriptor for the child's stdout (None: inherit)."""
    try:
        return sys.stderr.fileno()
    except (AttributeError, OSError, ValueError):
        return None


def _env() -> dict[str, str]:
    """The child's environment: ours, with this al5d_fw first on its module path."""
    root = str(Path(al5d_fw.__file__).resolve().parent.parent)
    path = os.environ.get("PYTHONPATH", "")
    return {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in (root, path) if p)}
