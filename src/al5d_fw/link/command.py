"""The ``al5d-fw serve`` command body: start, print the endpoints, run until Ctrl-C, summary.

Shutdown needs no POSIX signal: Ctrl-C is a KeyboardInterrupt in the main thread on every
platform; where SIGTERM can be caught it is turned into the same clean shutdown.
"""

from __future__ import annotations

import contextlib
import signal
import sys
import threading
from collections.abc import Iterator
from types import FrameType
from typing import TextIO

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


def _interrupt(signum: int, frame: FrameType | None) -> None:
    raise KeyboardInterrupt


@contextlib.contextmanager
def _sigterm_interrupts() -> Iterator[None]:
    """SIGTERM raises KeyboardInterrupt meanwhile (main thread, where it exists)."""
    sigterm = getattr(signal, "SIGTERM", None)
    if sigterm is None or threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(sigterm, _interrupt)
    try:
        yield
    finally:
        signal.signal(sigterm, previous)


def run_serve(options: ServeOptions, out: TextIO | None = None, err: TextIO | None = None) -> int:
    """Serve until Ctrl-C (or SIGTERM); 0 after a clean shutdown, 2 on an error, 4 when the
    user's C failed (crashed, endless loop). The device
    lines and the summary go to ``out``, notes and warnings to ``err`` (default: stdout,
    stderr)."""
    out = sys.stdout if out is None else out

    def log(text: str) -> None:
        print(f"al5d-fw serve: {text}", file=sys.stderr if err is None else err, flush=True)

    server = Server(options, log=log)
    try:
        server.start()
    except ServeError as error:
        log(str(error))
        return error.exit_code
    status = 0
    with _sigterm_interrupts():
        try:
            print("\n".join(server.endpoints()), file=out, flush=True)
            log("serving; Ctrl-C stops")
            while not server.wait(POLL_S):
                pass
        except KeyboardInterrupt:
            pass
        finally:
            try:
                server.stop()
            except ServeError as error:
                log(str(error))
                status = error.exit_code
    print(server.summary(), file=out, flush=True)
    return status
