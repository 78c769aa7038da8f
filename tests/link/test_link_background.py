"""``serve`` started in the background by a script (``al5d-fw serve ... &``): the shell
starts it with SIGINT ignored, which stays ignored; serve says so and names SIGTERM, which
stops it cleanly (POSIX)."""

from __future__ import annotations

import os
import re
import select
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from link_helpers import TIMEOUT_S

from al5d_fw.link.command import serving_note

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="a POSIX shell's background job")

COMMAND = str(Path(sys.executable).with_name("al5d-fw"))
"""The console script of this environment (what a script runs)."""


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def test_a_background_serve_ignores_sigint_says_so_and_stops_on_sigterm(tmp_path: Path) -> None:
    record = tmp_path / "session.toml"
    script = f'"$@" --record {record} & wait $!'  # a script's background job, then its status
    shell = subprocess.Popen(
        ["sh", "-c", script, "sh", COMMAND, "serve", "--tcp", "0"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert shell.stderr is not None
        ready, _, _ = select.select([shell.stderr], [], [], TIMEOUT_S)
        assert ready, "serve said nothing"
        note = shell.stderr.readline().strip()
        found = re.fullmatch(
            r"al5d-fw serve: serving; SIGINT is ignored here \(started in the background by a "
            r"script\?\): SIGTERM stops \(kill (\d+)\)",
            note,
        )
        assert found, note
        pid = int(found.group(1))
        os.kill(pid, signal.SIGINT)
        time.sleep(0.5)
        assert _alive(pid) and shell.poll() is None, "SIGINT stopped the background serve"
        os.kill(pid, signal.SIGTERM)
        out, err = shell.communicate(timeout=TIMEOUT_S)
    finally:
        if shell.poll() is None:
            shell.kill()
            shell.communicate()
    assert shell.returncode == 0, err
    assert "virtual time" in out and "Traceback" not in err
    assert record.is_file()


def test_in_the_foreground_the_note_names_ctrl_c() -> None:
    assert signal.getsignal(signal.SIGINT) is not signal.SIG_IGN
    assert serving_note() == "serving; Ctrl-C stops"
