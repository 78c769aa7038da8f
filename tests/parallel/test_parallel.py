"""al5d_fw.parallel: results in task order on every back end, a lost worker's task run
once more, a second loss or a task's own error failing the run, nothing left running."""

from __future__ import annotations

import fcntl
import os
import pty
import struct
import sys
import termios
from pathlib import Path

import parallel_tasks as pt
import pytest
from waits import children, wait_until

from al5d_fw.parallel.backend import Parallel, default_jobs, open_backend
from al5d_fw.parallel.dask_cluster import DaskCluster
from al5d_fw.parallel.inprocess import InProcess
from al5d_fw.parallel.processes import ProcessPool
from al5d_fw.parallel.run import run_tasks
from al5d_fw.parallel.task import Task, TaskFailedError, WorkerLostError

REAPED_S = 5.0
"""Seconds a stopped pool's workers may take to be reaped."""


def squares(n: int) -> list[Task[int]]:
    return [Task(f"task {i}", pt.square, (i,)) for i in range(n)]


def test_open_backend_picks_by_jobs_and_tasks() -> None:
    assert isinstance(open_backend(Parallel(jobs=1), 10), InProcess)
    assert isinstance(open_backend(Parallel(jobs=4), 1), InProcess)
    pool = open_backend(Parallel(jobs=4), 3)
    assert isinstance(pool, ProcessPool) and pool.jobs == 3
    assert isinstance(open_backend(Parallel(jobs=None, dask="local"), 1), DaskCluster)
    assert Parallel(jobs=None).workers() == default_jobs() >= 1


def test_pool_results_come_in_task_order_whatever_finishes_first() -> None:
    slow_first = [Task(f"task {i}", pt.sleep_then, (0.3 if i == 0 else 0.0, i)) for i in range(6)]
    assert list(run_tasks(slow_first, Parallel(jobs=2), progress=False)) == list(range(6))


def test_a_pool_keeps_its_workers_between_runs() -> None:
    with ProcessPool(2) as pool:
        first = set(run_tasks([Task(f"t{i}", pt.pid, (i,)) for i in range(4)], pool))
        second = set(run_tasks([Task(f"t{i}", pt.pid, (i,)) for i in range(4)], pool))
        assert first == second and len(first) <= 2 and os.getpid() not in first


def test_a_crashed_worker_is_replaced_and_its_task_runs_again(tmp_path: Path) -> None:
    notes: list[str] = []
    tasks = [Task(f"task {i}", pt.crash_once, (tmp_path / f"m{i % 2}", i)) for i in range(5)]
    with ProcessPool(2, notify=notes.append) as pool:
        assert list(run_tasks(tasks, pool, progress=False)) == list(range(5))
    assert sorted(notes) == [
        "task 0: its worker crashed (SIGKILL); running it again",
        "task 1: its worker crashed (SIGKILL); running it again",
    ]


def test_a_task_lost_twice_fails_the_run_naming_it() -> None:
    before = children()
    tasks = [*squares(3), Task("chunk 4 of 4 (poses 3..3)", pt.crash_always, (3,))]
    with pytest.raises(WorkerLostError) as failure, ProcessPool(2, notify=len) as pool:
        list(run_tasks(tasks, pool, progress=False))
    assert str(failure.value) == (
        "chunk 4 of 4 (poses 3..3): its worker was lost 2 times "
        "(crashed (SIGKILL); crashed (SIGKILL)); the run has no result"
    )
    _reaped(children() - before)


def test_a_tasks_error_is_raised_as_itself_and_stops_the_workers() -> None:
    before = children()
    tasks = [*squares(2), Task("t", pt.fail, (7,)), *squares(2)]
    with pytest.raises(ValueError, match="task 7 refused"):
        list(run_tasks(tasks, Parallel(jobs=2), progress=False))
    with pytest.raises(TaskFailedError, match="UnpicklableError: 1/2"):
        list(run_tasks([Task("t", pt.fail_unpicklable, (1,)), *squares(2)], Parallel(jobs=2)))
    _reaped(children() - before)


def test_in_process_raises_as_the_serial_code_does() -> None:
    with pytest.raises(ValueError, match="task 3 refused"):
        list(run_tasks([Task("t", pt.fail, (3,))], Parallel(jobs=1)))


def _reaped(pids: set[int]) -> None:
    """Wait until none of ``pids`` is a live child (threads reap them); fail after
    REAPED_S."""
    wait_until(lambda: not pids & children(), "the workers to be reaped", REAPED_S)


def test_no_worker_outlives_its_pool() -> None:
    before = children()
    assert list(run_tasks(squares(6), Parallel(jobs=2), progress=False)) == [
        i * i for i in range(6)
    ]
    _reaped(children() - before)


def _drain(fd: int) -> bytes:
    """What a pty's master holds once its slave is closed."""
    data = b""
    try:
        while chunk := os.read(fd, 65536):
            data += chunk
    except OSError:  # EIO: nothing more
        pass
    os.close(fd)
    return data


def test_the_progress_bar_counts_done_of_total(monkeypatch: pytest.MonkeyPatch) -> None:
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))
    with os.fdopen(slave, "w") as terminal:
        monkeypatch.setattr(sys, "stderr", terminal)
        tasks = [Task(f"t{i}", pt.square, (i,), size=3) for i in range(4)]
        assert list(run_tasks(tasks, Parallel(jobs=2), desc="demo", unit="run")) == [0, 1, 4, 9]
    shown = _drain(master).decode()
    assert "demo" in shown and "12/12" in shown


def test_dask_gives_the_same_results_in_order(dask_cluster: DaskCluster) -> None:
    slow_first = [Task(f"task {i}", pt.sleep_then, (0.3 if i == 0 else 0.0, i)) for i in range(6)]
    assert list(run_tasks(slow_first, dask_cluster, progress=False)) == list(range(6))
    with pytest.raises(ValueError, match="task 5 refused"):
        list(run_tasks([*squares(2), Task("t", pt.fail, (5,))], dask_cluster, progress=False))


def test_dask_runs_a_lost_workers_task_again_once(
    dask_cluster: DaskCluster, tmp_path: Path
) -> None:
    notes: list[str] = dask_cluster.notes  # type: ignore[attr-defined]
    notes.clear()
    tasks = [Task("chunk 1 of 2", pt.crash_once, (tmp_path / "m", 1)), *squares(1)]
    assert list(run_tasks(tasks, dask_cluster, progress=False)) == [1, 0]
    assert notes == ["chunk 1 of 2: its worker died (dask: KilledWorker); running it again"]
    with pytest.raises(WorkerLostError, match=r"^chunk 2 of 2: its worker was lost 2 times"):
        list(run_tasks([*squares(1), Task("chunk 2 of 2", pt.crash_always, (2,))], dask_cluster))
    dask_cluster._client.wait_for_workers(2, timeout=30)
