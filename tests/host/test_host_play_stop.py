"""``al5d-fw play`` stopped by SIGTERM or SIGHUP (issue 19 item 4): as by Ctrl-C, STARTPOS
ends the run on the board, and the exit status is 128 + the signal (143, 129)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from host_live import quiet, started, tcp_url
from waits import reaped

from al5d_fw.link.server import ServeOptions

SIGHUP = getattr(signal, "SIGHUP", signal.SIGTERM)


@pytest.mark.skipif(sys.platform == "win32", reason="SIGTERM, SIGHUP to a child: POSIX")
@pytest.mark.parametrize(
    ("signum", "status"),
    [pytest.param(signal.SIGTERM, 143, id="SIGTERM"), pytest.param(SIGHUP, 129, id="SIGHUP")],
)
def test_a_stop_signal_stops_the_run_with_startpos(
    tmp_path: Path, signum: int, status: int
) -> None:
    program = tmp_path / "p.txt"
    program.write_text("250,0,150,0,0,22,10,500\n200,100,150,0,0,30,10,500\n")
    options = ServeOptions(pty=False, tcp=("127.0.0.1", 0), speed=1.0)
    with quiet(options) as server:
        url = tcp_url(started(server))
        process = subprocess.Popen(
            [sys.executable, "-m", "al5d_fw", "play", url, str(program), "--cyclic"],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env={**os.environ, "PYTHONUNBUFFERED": "1"},
        )
        with reaped(process):
            assert process.stderr is not None
            shown = ""
            while "pass 1" not in shown:  # the progress bar: the run is under way
                char = process.stderr.read(1)
                assert char, "play ended before its progress bar showed"
                shown += char
            process.send_signal(signum)
            out, err = process.communicate(timeout=30)
    assert process.returncode == status, shown + err
    assert out == "stopped: STARTPOS sent, the arm goes to the start position\n"
    assert "Traceback" not in err
