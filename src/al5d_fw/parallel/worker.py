"""A worker process of :class:`~al5d_fw.parallel.processes.ProcessPool`.

``python -m al5d_fw.parallel.worker`` (started with :func:`al5d_fw.python_child.start`;
its setup: the parent's module path, so that a task's function imports here as there).
Messages on the connection, each a tuple:

- parent: ``(index, payload)``, payload the pickled ``(fn, args)`` of task ``index``;
  ``None`` ends the worker;
- worker: ``("done", index, result)``, or ``("raised", index, error)`` with ``error`` the
  pickled exception the task raised (a :class:`~al5d_fw.parallel.task.TaskFailedError`
  with its text when the exception cannot be pickled), or a task that could not be
  unpickled here.

Objects the tasks keep open (:mod:`al5d_fw.parallel.resources`) are closed when the worker
ends; Ctrl-C is left to the parent, and on Linux the worker dies with it.
"""

from __future__ import annotations

import pickle
import sys
from dataclasses import dataclass
from multiprocessing.connection import Connection
from typing import Any

from al5d_fw import python_child
from al5d_fw.parallel import resources
from al5d_fw.parallel.task import TaskFailedError


@dataclass(frozen=True)
class Setup:
    """What the worker starts with: the parent's ``sys.path``."""

    path: tuple[str, ...]


def _pickled_error(error: BaseException) -> bytes:
    try:
        data = pickle.dumps(error)
        pickle.loads(data)
    except Exception:
        return pickle.dumps(TaskFailedError(f"{type(error).__name__}: {error}"))
    return data


def _run(payload: bytes) -> tuple[str, Any]:
    try:
        fn, args = pickle.loads(payload)
        return "done", fn(*args)
    except Exception as error:  # the task's own failure: the parent raises it
        return "raised", _pickled_error(error)


def serve(conn: Connection) -> None:
    """Run tasks until the parent says stop or goes away."""
    while True:
        try:
            request: tuple[int, bytes] | None = conn.recv()
        except (EOFError, OSError):
            return
        if request is None:
            return
        index, payload = request
        kind, value = _run(payload)
        try:
            conn.send((kind, index, value))
        except Exception as error:  # a result that does not pickle: nothing was sent
            conn.send(("raised", index, _pickled_error(error)))


def main(argv: list[str]) -> None:
    """``python -m al5d_fw.parallel.worker FD`` (or ``share`` on Windows)."""
    conn, setup = python_child.connect(argv)
    python_child.follow_the_parent()
    sys.path[:0] = [entry for entry in setup.path if entry not in sys.path]
    try:
        serve(conn)
    finally:
        resources.close_all()
        conn.close()


if __name__ == "__main__":
    main(sys.argv[1:])
