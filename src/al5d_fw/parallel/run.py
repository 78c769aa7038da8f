"""Run a list of tasks on a back end: results in the tasks' order, a progress bar."""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Iterator, Sequence
from typing import TypeVar

from tqdm import tqdm

from al5d_fw.parallel.backend import SERIAL, Backend, Parallel, open_backend
from al5d_fw.parallel.task import Task

R = TypeVar("R")

SCALED_TOTAL = 100_000
"""Totals from which the bar counts in k and M (poses), below in units (runs)."""


def run_tasks(
    tasks: Sequence[Task[R]],
    parallel: Parallel | Backend = SERIAL,
    desc: str = "tasks",
    unit: str = "task",
    progress: bool = True,
) -> Iterator[R]:
    """The results of ``tasks`` in their order, however the back end finishes them: a
    result waits here until those before it are in, so a caller folding them gets the
    serial run's result. ``parallel``: a :class:`Parallel` (a back end is opened for the
    run, :func:`open_backend`) or a back end already open, left open for the next run (its
    workers keep what the tasks opened, :mod:`al5d_fw.parallel.resources`). The bar (tqdm
    on stderr, done/total in ``unit``, task sizes summed; shown when stderr is a terminal
    and ``progress``) moves as tasks finish. RuntimeError if the back end ends without
    every result."""
    total = sum(task.size for task in tasks)
    with (
        _backend(parallel, len(tasks)) as backend,
        tqdm(
            total=total,
            unit=unit,
            unit_scale=total >= SCALED_TOTAL,
            desc=desc,
            file=sys.stderr,
            disable=None if progress else True,
        ) as bar,
    ):
        waiting: dict[int, R] = {}
        following = 0
        for index, result in backend.run(tasks):
            bar.update(tasks[index].size)
            waiting[index] = result
            while following in waiting:
                yield waiting.pop(following)
                following += 1
        if following != len(tasks):
            raise RuntimeError(f"{backend.describe()} gave {following} of {len(tasks)} results")


def _backend(
    parallel: Parallel | Backend, tasks: int
) -> contextlib.AbstractContextManager[Backend]:
    """A back end to enter for the run: opened here, or the caller's (left open)."""
    if isinstance(parallel, Parallel):
        return open_backend(parallel, tasks)
    return contextlib.nullcontext(parallel)
