"""Task functions for the parallel tests (imported by name in the workers)."""

from __future__ import annotations

import os
import signal
from pathlib import Path


def square(n: int) -> int:
    return n * n


def crash_once(marker: Path, n: int) -> int:
    """Kill this worker the first time (``marker`` missing), then return n."""
    if not marker.exists():
        marker.touch()
        os.kill(os.getpid(), signal.SIGKILL)
    return n


def crash_always(n: int) -> int:
    os.kill(os.getpid(), signal.SIGKILL)
    return n


def fail(n: int) -> int:
    raise ValueError(f"task {n} refused")


class UnpicklableError(Exception):
    def __init__(self, a: int, b: int) -> None:
        super().__init__(f"{a}/{b}")


def fail_unpicklable(n: int) -> int:
    raise UnpicklableError(n, n + 1)


def pid(n: int) -> int:
    return os.getpid()


def sleep_then(seconds: float, n: int) -> int:
    import time

    time.sleep(seconds)
    return n
