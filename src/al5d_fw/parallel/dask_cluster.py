"""The dask back end: tasks on a dask.distributed cluster (``--dask ADDRESS|local``).

``local`` starts a LocalCluster here (worker processes, one thread each, the scheduler's
HTTP server on a free loopback port);
an address (``tcp://HOST:PORT``) joins a running scheduler, whose workers must have this
al5d-fw installed and see the files the tasks name (scenarios, C sources, goldens) at the
same paths. Needs the extra ``al5d-fw[dask]`` (dask, distributed), imported only here.

A task whose worker is lost raises KilledWorker here once the scheduler gives up on it
(the local cluster's scheduler at the first loss; a running scheduler after its own
``distributed.scheduler.allowed-failures`` retries); it is then submitted once more, and
a second KilledWorker fails the run (:class:`~al5d_fw.parallel.task.WorkerLostError`).
"""

from __future__ import annotations

import contextlib
import logging
from collections.abc import Callable, Iterator, Sequence
from typing import Any

from al5d_fw.parallel.backend import LOCAL
from al5d_fw.parallel.task import (
    RETRIES,
    ClusterError,
    Task,
    WorkerLostError,
    lost_message,
    notify_stderr,
)

EXTRA_MISSING = "--dask needs dask and distributed: pip install 'al5d-fw[dask]'"
CONNECT_TIMEOUT_S = 10.0
"""Seconds to reach a scheduler."""
WORKER_ENVIRON = {"OMP_NUM_THREADS": 1, "MKL_NUM_THREADS": 1, "OPENBLAS_NUM_THREADS": 1}
"""The local workers' environment: distributed's default without MALLOC_TRIM_THRESHOLD_
(65536), which fixes glibc's mmap threshold at 128 KiB, so that every sweep temporary is
mapped and unmapped again: the sweep measured 2.7 times slower in such a worker."""
DASHBOARD = "127.0.0.1:0"
"""Where the local cluster's scheduler serves HTTP (its dashboard, if bokeh is installed): a
free loopback port (its default, 8787, may be taken by another cluster)."""
RESTART_WAIT_S = 30.0
"""Seconds the local cluster's restarted workers may take to come up before it stops (a
worker stopped while it starts fills stderr with distributed's tracebacks)."""


def _distributed() -> Any:
    try:
        import distributed
    except ImportError:
        raise ClusterError(EXTRA_MISSING) from None
    return distributed


class DaskCluster:
    """A client of a dask cluster (``"local"``: a LocalCluster of ``workers`` processes,
    started here and stopped with this object; a context manager)."""

    def __init__(
        self, address: str, workers: int, notify: Callable[[str], None] = notify_stderr
    ) -> None:
        self.address = address
        self.workers = workers
        self.notify = notify
        self._stack = contextlib.ExitStack()
        self._client: Any = None
        self._lost = 0

    def describe(self) -> str:
        """For messages."""
        if self.address == LOCAL:
            return f"a local dask cluster of {self.workers} workers"
        return f"the dask cluster at {self.address}"

    def __enter__(self) -> DaskCluster:
        distributed = _distributed()
        import dask

        target: Any = self.address
        try:
            if self.address == LOCAL:
                with dask.config.set(
                    {
                        "distributed.scheduler.allowed-failures": 0,
                        "distributed.scheduler.worker-saturation": 1.0,
                        "logging.distributed": "critical",
                        "distributed.nanny.pre-spawn-environ": WORKER_ENVIRON,
                    }
                ):
                    target = self._stack.enter_context(
                        distributed.LocalCluster(
                            n_workers=self.workers,
                            threads_per_worker=1,
                            processes=True,
                            dashboard_address=DASHBOARD,
                            silence_logs=logging.CRITICAL,
                        )
                    )
            self._client = self._stack.enter_context(
                distributed.Client(target, timeout=CONNECT_TIMEOUT_S, set_as_default=False)
            )
        except (OSError, TimeoutError) as error:
            self._stack.close()
            raise ClusterError(
                f"--dask {self.address}: cannot reach the scheduler: {error}"
            ) from None
        return self

    def __exit__(self, kind: type[BaseException] | None, *exc: object) -> None:
        if self._lost and self.address == LOCAL:  # let the nannies' restarts finish first
            with contextlib.suppress(Exception):
                self._client.wait_for_workers(self.workers, timeout=RESTART_WAIT_S)
        self._stack.close()

    def run(self, tasks: Sequence[Task[Any]]) -> Iterator[tuple[int, Any]]:
        """(index, result) of each task as it finishes."""
        distributed = _distributed()
        index_of: dict[Any, int] = {}
        ends: dict[int, list[str]] = {}

        def submit(index: int) -> Any:
            task = tasks[index]
            future = self._client.submit(task.fn, *task.args, pure=False)
            index_of[future] = index
            return future

        first = [submit(i) for i in range(len(tasks))]
        pending = distributed.as_completed(first, loop=self._client.loop)
        try:
            for future in pending:
                index = index_of.pop(future)
                try:
                    result = future.result()
                except distributed.KilledWorker:
                    pending.add(self._again(index, tasks[index].name, ends, submit))
                    continue
                yield index, result
        finally:
            self._client.cancel(list(index_of))

    def _again(
        self,
        index: int,
        name: str,
        ends: dict[int, list[str]],
        submit: Callable[[int], Any],
    ) -> Any:
        """The task submitted once more after KilledWorker; WorkerLostError the second time."""
        self._lost += 1
        lost = ends.setdefault(index, [])
        lost.append("died (dask: KilledWorker)")
        if len(lost) > RETRIES:
            raise WorkerLostError(name, lost)
        self.notify(lost_message(name, lost[-1]))
        return submit(index)
