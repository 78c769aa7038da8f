"""Which back end runs a list of tasks: :class:`Parallel` (what ``--jobs`` and ``--dask``
ask for) and :func:`open_backend`."""

from __future__ import annotations

import os
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

from al5d_fw.parallel.task import Task

LOCAL = "local"
"""``--dask local``: a dask.distributed LocalCluster on this machine."""


class Backend(Protocol):
    """Runs tasks: :meth:`run` gives (task index, result) as each finishes. A context
    manager: what it starts (processes, a cluster) ends with it."""

    def describe(self) -> str: ...

    def run(self, tasks: Sequence[Task[Any]]) -> Iterator[tuple[int, Any]]: ...

    def __enter__(self) -> Backend: ...

    def __exit__(self, kind: type[BaseException] | None, *exc: object) -> None: ...


def default_jobs() -> int:
    """The cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


@dataclass(frozen=True)
class Parallel:
    """``jobs``: local worker processes (None: :func:`default_jobs`; with ``dask ==
    "local"`` the local cluster's workers); ``dask``: a scheduler address
    (``tcp://HOST:PORT``) or ``"local"``, None for the process pool. The library's default
    is one job, this process; the commands' ``--jobs`` defaults to None, one per core."""

    jobs: int | None = 1
    dask: str | None = None

    def workers(self) -> int:
        """The local processes asked for."""
        return default_jobs() if self.jobs is None else self.jobs


SERIAL = Parallel(jobs=1)
"""Every task in this process."""


def open_backend(parallel: Parallel, tasks: int) -> Backend:
    """The back end for ``tasks`` tasks: the dask cluster if asked for; else this process
    for one job or at most one task, or a pool of at most ``tasks`` processes."""
    if parallel.dask is not None:
        from al5d_fw.parallel.dask_cluster import DaskCluster

        return DaskCluster(parallel.dask, parallel.workers())
    if parallel.workers() == 1 or tasks <= 1:
        from al5d_fw.parallel.inprocess import InProcess

        return InProcess()
    from al5d_fw.parallel.processes import ProcessPool

    return ProcessPool(min(parallel.workers(), tasks))
