"""The ``al5d-fw serve`` command body: start, print the endpoints, run until Ctrl-C, summary.

Shutdown needs no POSIX signal: Ctrl-C is a KeyboardInterrupt in the main thread on every
platform; SIGTERM and SIGHUP, where the platform has them, are turned into the same clean
shutdown (:mod:`al5d_fw.interrupt`). One that comes during the start is held back until the
start is complete, then stops the session at once: the outputs are written whole.
"""

from __future__ import annotations

import os
import signal
import sys
from collections.abc import Callable
from typing import TextIO

from al5d_fw.interrupt import Terminated, deferred, stop_signals
from al5d_fw.link.pacing import check_speed
from al5d_fw.link.server import ServeError, ServeOptions, Server

DEFAULT_HOST = "127.0.0.1"
"""Where ``--tcp PORT`` and ``--rfc2217 PORT`` bind without a host."""
POLL_S = 0.25


def parse_address(text: str) -> tuple[str, int]:
    """``HOST:PORT``, ``:PORT`` or ``PORT`` (IPv6 as ``[::1]:PORT``) -> (host, port);
    ValueError otherwise. Port 0 is any free port."""
    host, sep, port_text = text.rpartition(":")
    if not sep:
        host = ""
    host = host.removeprefix("[").removesuffix("]") or DEFAULT_HOST
    if not port_text.isdigit() or int(port_text) > 65535:
        raise ValueError(f"{text!r}: expected [HOST:]PORT with PORT 0..65535")
    return host, int(port_text)


def parse_speed(text: str) -> float:
    """A speed factor (virtual seconds per wall second, > 0); ValueError otherwise."""
    try:
        value = float(text)
    except ValueError:
        raise ValueError(f"{text!r} is not a number") from None
    return check_speed(value)


def serving_note() -> str:
    """The note serve logs once it serves: how to stop it. A background job of a
    non-interactive shell (``al5d-fw serve ... &`` in a script) starts with SIGINT ignored,
    and an ignored signal stays ignored (:mod:`al5d_fw.interrupt`), so the note then names
    SIGTERM and this process."""
    sigint = getattr(signal, "SIGINT", None)
    if sigint is not None and signal.getsignal(sigint) is signal.SIG_IGN:
        return (
            f"serving; SIGINT is ignored here (started in the background by a script?): "
            f"SIGTERM stops (kill {os.getpid()})"
        )
    return "serving; Ctrl-C stops"


def run_serve(options: ServeOptions, out: TextIO | None = None, err: TextIO | None = None) -> int:
    """Serve until Ctrl-C (or SIGTERM, SIGHUP); 0 after a clean shutdown, 2 on an error, 4
    when the user's C failed (crashed, endless loop). The device
    lines and the summary go to ``out``, notes and warnings to ``err`` (default: stdout,
    stderr)."""
    out = sys.stdout if out is None else out

    def log(text: str) -> None:
        print(f"al5d-fw serve: {text}", file=sys.stderr if err is None else err, flush=True)

    server = Server(options, log=log)
    with stop_signals():
        return _serve(server, out, log)


def _serve(server: Server, out: TextIO, log: Callable[[str], None]) -> int:
    try:
        with deferred():  # a SIGTERM or SIGHUP is raised once the start is complete
            server.start()
    except ServeError as error:
        log(str(error))
        return error.exit_code
    except Terminated:  # it came during the start: the session stops at once
        serving = False
    else:
        serving = True
    status = 0
    try:
        print("\n".join(server.endpoints()), file=out, flush=True)
        if serving:
            log(serving_note())
            while not server.wait(POLL_S):
                pass
    except KeyboardInterrupt:  # Ctrl-C, SIGTERM, SIGHUP
        pass
    finally:
        try:
            server.stop()
        except ServeError as error:
            log(str(error))
            status = error.exit_code
    print(server.summary(), file=out, flush=True)
    return status
