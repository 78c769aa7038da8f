"""The ``al5d-fw view TRACE`` command body: frames, the page, until Ctrl-C.

The trace is read into frames first (:func:`~al5d_fw.view.frames.read_frames`: a bad trace
fails before anything is opened), then the port is bound and the page served, its address
printed (``view http://127.0.0.1:8123/``). Ctrl-C, SIGTERM or SIGHUP stops it: the
web server ends, the port is freed, exit status 0. Errors propagate to the command line,
which reports each as one line (a bad trace: ``al5d-fw view: <file>: line <n>: <reason>``).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import TextIO

from al5d_fw.mcu.clocking import CCLK_HZ
from al5d_fw.view import require_packages
from al5d_fw.view.frames import read_frames

POLL_S = 0.25


def run_view(
    trace: Path,
    address: tuple[str, int],
    out: TextIO | None = None,
    err: TextIO | None = None,
) -> int:
    """Serve the player page for ``trace`` on ``address`` until Ctrl-C; 0 then. The address
    line goes to ``out``, notes and warnings to ``err`` (default: stdout, stderr).
    ViewUnavailableError without Starlette and uvicorn,
    TraceFormatError for a bad trace, OSError for the file or the port."""
    require_packages()
    from al5d_fw.link.tcp import format_address
    from al5d_fw.view.server import TraceSource, ViewServer, ViewServerError

    out = sys.stdout if out is None else out
    err = sys.stderr if err is None else err
    server = None
    try:
        frames = read_frames(trace)
        server = ViewServer(TraceSource(frames), address, f"the trace {trace}")
        try:
            server.open()
        except OSError as error:
            reason = error.strerror or str(error)
            raise ViewServerError(f"--view {format_address(address)}: {reason}") from None
        server.start()
        print(f"view {server.url}", file=out, flush=True)
        if (exposure := server.exposure()) is not None:
            print(f"al5d-fw view: warning: {exposure}", file=err, flush=True)
        seconds = (frames.end - frames.start) / CCLK_HZ
        print(
            f"al5d-fw view: {trace}: {seconds:.3f} s, {len(frames.states)} frames; Ctrl-C stops",
            file=err,
            flush=True,
        )
        while True:
            time.sleep(POLL_S)
    except KeyboardInterrupt:  # Ctrl-C, SIGTERM, SIGHUP: the normal stop
        pass
    finally:
        if server is not None:
            server.close()
    return 0
