"""The local back end: ``--jobs N`` worker processes on this machine.

Each worker (:mod:`al5d_fw.parallel.worker`) runs one task at a time; a free worker gets
the next task. A worker whose connection ends while it runs a task crashed or was killed:
the pool starts another in its place and the task runs again (first, before the tasks
not yet started), once; a second loss fails the run (:class:`WorkerLostError`). The
workers stop with the pool: asked to, after a run that ended well; killed otherwise
(Ctrl-C, a failed task), so that no worker goes on computing for nothing.
"""

from __future__ import annotations

import contextlib
import pickle
import subprocess
import sys
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from multiprocessing.connection import wait
from typing import Any

from al5d_fw import python_child
from al5d_fw.parallel.task import (
    RETRIES,
    Task,
    TaskFailedError,
    WorkerLostError,
    lost_message,
    notify_stderr,
)
from al5d_fw.parallel.worker import Setup

WORKER_MODULE = "al5d_fw.parallel.worker"
END_WAIT_S = 5.0
"""Seconds to wait for a lost worker's exit status."""


class _Worker:
    """One worker process and the task it runs (None: free)."""

    def __init__(self, setup: Setup) -> None:
        self.process, self.conn = python_child.start(WORKER_MODULE, setup)
        self.task: int | None = None

    def give(self, index: int, task: Task[Any]) -> None:
        """Send task ``index`` (a dead worker shows up as lost in :meth:`receive`)."""
        self.task = index
        with contextlib.suppress(OSError):
            self.conn.send((index, pickle.dumps((task.fn, task.args))))

    def receive(self) -> tuple[str, Any] | None:
        """The answer to the running task: ("done", result) or ("raised", the exception to
        raise here); None if the worker is gone."""
        try:
            kind, _, value = self.conn.recv()
            if kind == "raised":
                value = pickle.loads(value)
        except (EOFError, OSError):
            return None
        except Exception as error:  # an answer that does not unpickle here
            kind, value = "raised", TaskFailedError(f"an answer unreadable here: {error!r}")
        self.task = None
        return kind, value

    def end(self) -> str:
        """How a lost worker ended (``crashed (SIGKILL)``), once it is reaped."""
        self.conn.close()
        try:
            code: int | None = self.process.wait(END_WAIT_S)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait()
            code = None
        return python_child.exit_text(code) if code is not None else "stopped answering"

    def stop(self, kill: bool) -> None:
        """End the worker: asked to (reaped by a thread of its own), or killed."""
        if kill:
            self.process.kill()
        else:
            with contextlib.suppress(OSError):
                self.conn.send(None)
        self.conn.close()
        python_child.reap_later(self.process)


class ProcessPool:
    """Up to ``jobs`` worker processes, started for a run (no more than it has tasks) and
    stopped with the pool (a context manager). ``notify``: where the lost-worker notes go."""

    def __init__(self, jobs: int, notify: Callable[[str], None] = notify_stderr) -> None:
        if jobs < 1:
            raise ValueError(f"jobs must be at least 1, not {jobs}")
        self.jobs = jobs
        self.notify = notify
        self._setup = Setup(tuple(sys.path))
        self._workers: list[_Worker] = []

    def describe(self) -> str:
        """For messages."""
        return f"{self.jobs} local processes"

    def __enter__(self) -> ProcessPool:
        return self

    def __exit__(self, kind: type[BaseException] | None, *exc: object) -> None:
        workers, self._workers = self._workers, []
        for worker in workers:
            worker.stop(kill=kind is not None or worker.task is not None)

    def run(self, tasks: Sequence[Task[Any]]) -> Iterator[tuple[int, Any]]:
        """(index, result) of each task as it finishes; a task's exception is raised here."""
        queue = deque(range(len(tasks)))
        ends: dict[int, list[str]] = {}
        while len(self._workers) < min(self.jobs, len(tasks)):
            self._workers.append(_Worker(self._setup))
        while queue or any(w.task is not None for w in self._workers):
            for worker in self._workers:
                if worker.task is None and queue:
                    next_index = queue.popleft()
                    worker.give(next_index, tasks[next_index])
            busy = {w.conn: w for w in self._workers if w.task is not None}
            for conn in wait(list(busy)):
                worker = busy[conn]  # type: ignore[index]
                index = worker.task
                assert index is not None
                answer = worker.receive()
                if answer is None:
                    self._lost(worker, tasks[index].name, ends.setdefault(index, []))
                    queue.appendleft(index)
                    continue
                kind, value = answer
                if kind == "raised":
                    raise value
                yield index, value

    def _lost(self, worker: _Worker, name: str, ends: list[str]) -> None:
        """Replace a lost worker; WorkerLostError if its task was lost RETRIES times before."""
        ends.append(worker.end())
        place = self._workers.index(worker)
        if len(ends) > RETRIES:
            del self._workers[place]
            raise WorkerLostError(name, ends)
        self._workers[place] = _Worker(self._setup)
        self.notify(lost_message(name, ends[-1]))
