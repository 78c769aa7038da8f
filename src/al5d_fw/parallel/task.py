"""A piece of work for a back end, and how a run of them fails."""

from __future__ import annotations

import sys
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Generic, TypeVar

from al5d_fw.errors import Al5dError

R = TypeVar("R")

RETRIES = 1
"""Times a task whose worker crashed or was lost runs again before the run fails."""


@dataclass(frozen=True)
class Task(Generic[R]):
    """``fn(*args)`` somewhere (both picklable, ``fn`` importable by name); ``name`` says
    which piece of the run it is (``chunk 3 of 37 (poses 262144..393215)``), ``size`` its
    share of the progress bar (poses, runs)."""

    name: str
    fn: Callable[..., R]
    args: tuple[Any, ...]
    size: int = 1


class WorkerLostError(Al5dError, RuntimeError):
    """A task's worker crashed or was lost again after the retry: the run has no result."""

    def __init__(self, task: str, ends: list[str]) -> None:
        super().__init__(
            f"{task}: its worker was lost {len(ends)} times ({'; '.join(ends)}); "
            "the run has no result"
        )
        self.task = task
        self.ends = tuple(ends)


class ClusterError(Al5dError, ValueError):
    """The parallel back end cannot be used: dask missing, a cluster out of reach."""


def lost_message(task: str, end: str) -> str:
    """The line shown when a task's worker is lost the first time."""
    return f"{task}: its worker {end}; running it again"


def notify_stderr(text: str) -> None:
    """A back end's note to the user: one line on stderr (above a progress bar)."""
    from tqdm import tqdm

    tqdm.write(f"al5d-fw: {text}", file=sys.stderr)


class TaskFailedError(Al5dError, RuntimeError):
    """A task raised an exception that could not come back from its worker as itself
    (not picklable): its type and message."""
