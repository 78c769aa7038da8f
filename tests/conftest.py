"""Shared pytest fixtures for the al5d_fw test suite."""

from __future__ import annotations

import os
import sys
import threading
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING

import pytest

# Helper modules of the C twin live in tests/c_twin/, those every folder's tests share in
# tests/support/ (no __init__.py in tests).
for _helpers in ("c_twin", "support"):
    _dir = str(Path(__file__).resolve().parent / _helpers)
    if _dir not in sys.path:
        sys.path.insert(0, _dir)

from twin_build import CTwin, CTwinBuildError, build_twin  # noqa: E402

if TYPE_CHECKING:
    from al5d_fw.parallel.dask_cluster import DaskCluster


@pytest.fixture(scope="session")
def c_twin(tmp_path_factory: pytest.TempPathFactory) -> CTwin:
    """The C twin of al5d_fw.fixmath, compiled once per session.

    Fails (does not skip) when no C compiler is available or compilation fails.
    """
    try:
        return build_twin(tmp_path_factory.mktemp("c_twin"))
    except CTwinBuildError as exc:
        pytest.fail(f"C twin unavailable: {exc}", pytrace=False)


def pytest_addoption(parser: pytest.Parser) -> None:
    """``--force-regen``: the golden tests rewrite their traces (and fail where one changed)."""
    parser.addoption(
        "--force-regen",
        action="store_true",
        default=False,
        help="rewrite the golden traces of golden/*.toml; tests whose trace changed fail",
    )


FedFifo = Callable[[str, bytes], Path]


@pytest.fixture
def fed_fifo(tmp_path: Path) -> Iterator[FedFifo]:
    """Make FIFOs in tmp_path: ``fed_fifo(name, line)``. Should anything open one for reading
    (as a reader without the regular-file check does), a thread writes ``line`` and closes
    it, so that such a reader fails instead of hanging."""
    stop = threading.Event()
    threads: list[threading.Thread] = []

    def feed(path: Path, line: bytes) -> None:
        while not stop.is_set():
            try:
                fd = os.open(path, os.O_WRONLY | os.O_NONBLOCK)
            except OSError:  # ENXIO: nobody is reading
                stop.wait(0.01)
                continue
            os.write(fd, line)
            os.close(fd)
            return

    def make(name: str, line: bytes) -> Path:
        path = tmp_path / name
        os.mkfifo(path)
        thread = threading.Thread(target=feed, args=(path, line), daemon=True)
        thread.start()
        threads.append(thread)
        return path

    yield make
    stop.set()
    for thread in threads:
        thread.join(5)


@pytest.fixture(scope="module")
def dask_cluster() -> Iterator[DaskCluster]:
    """An open ``--dask local`` cluster of 2 workers for the module's tests (about 1.5 s to
    start); its lost-worker notes collect in ``notes``. Per module, not per session: once, in
    CI, a session-wide cluster's client found its event loop closed when it was stopped at
    the end of the run (cause not found; not seen with a cluster per module)."""
    from al5d_fw.parallel.dask_cluster import DaskCluster

    notes: list[str] = []
    with DaskCluster("local", 2, notify=notes.append) as cluster:
        cluster.notes = notes  # type: ignore[attr-defined]
        yield cluster
