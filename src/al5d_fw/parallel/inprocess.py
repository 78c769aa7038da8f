"""The serial back end: every task in this process, one after the other (``--jobs 1``)."""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from typing import Any

from al5d_fw.parallel import resources
from al5d_fw.parallel.task import Task


class InProcess:
    """Runs tasks here, in order; what they open (:mod:`al5d_fw.parallel.resources`) is
    closed after the run."""

    def describe(self) -> str:
        """For messages."""
        return "this process"

    def __enter__(self) -> InProcess:
        return self

    def __exit__(self, *exc: object) -> None:
        return None

    def run(self, tasks: Sequence[Task[Any]]) -> Iterator[tuple[int, Any]]:
        """(index, result) of each task, in order."""
        try:
            for index, task in enumerate(tasks):
                yield index, task.fn(*task.args)
        finally:
            resources.close_all()
