"""Waiting on the wall clock in tests that drive real processes, sockets and browsers:
polling with a deadline, a child process never left running, this process's children."""

from __future__ import annotations

import contextlib
import subprocess
import time
from collections.abc import Callable, Iterator
from pathlib import Path

TIMEOUT_S = 20.0
"""Generous wall-clock limit for anything a test waits for (a loaded CI machine)."""


def wait_until(condition: Callable[[], bool], what: str, timeout: float = TIMEOUT_S) -> None:
    """Poll ``condition`` every 10 ms; fail the test after ``timeout`` seconds."""
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.01)


@contextlib.contextmanager
def reaped(process: subprocess.Popen[str]) -> Iterator[subprocess.Popen[str]]:
    """``process`` for the block; killed and reaped after it if it still runs (a failed
    assertion, a timeout), so no test leaves a child behind."""
    try:
        yield process
    finally:
        if process.poll() is None:
            process.kill()
            process.communicate()


def children() -> set[int]:
    """This process's child processes (Linux: /proc/self/task/*/children; a thread that
    ends meanwhile is skipped)."""
    pids: set[int] = set()
    for task in Path("/proc/self/task").iterdir():
        with contextlib.suppress(FileNotFoundError):
            pids.update(int(pid) for pid in (task / "children").read_text().split())
    return pids
