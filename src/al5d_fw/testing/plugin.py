"""The al5d-fw pytest plugin: registered through the ``pytest11`` entry point ``al5d_fw``, so
it is active wherever al5d-fw is installed; ``pytest -p no:al5d_fw`` turns it off.

Fixtures (docs/testing.md):

- ``al5d_board``: a fresh :class:`~al5d_fw.board.Board`, started (its start-up replies
  came; the expectations look only at what comes next) unless ``started=False``.
- ``al5d_served``: a board behind serve (:class:`~al5d_fw.testing.fixtures.Served`): a free
  loopback TCP port and, on POSIX, a pty link; stopped after the test, passed or failed.
- ``al5d_client``: a :class:`~al5d_fw.host.client.Client` connected to ``al5d_served``.
- ``al5d_golden``: ``al5d_golden.check(board_or_scenario)`` against a golden trace beside the
  test file (:mod:`al5d_fw.testing.golden`); ``--al5d-force-regen`` rewrites what differs.

The marker ``@pytest.mark.al5d(config=..., profile=..., limits=..., started=..., verbose=...,
speed=...)`` configures them (:class:`~al5d_fw.testing.fixtures.BoardOptions`); on a
module (``pytestmark``) or class too, the closest one winning per option.

The emulator itself is imported when a fixture is first used: a pytest run that uses none
of them pays nothing for the plugin being there.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, NoReturn

import pytest

from al5d_fw.errors import Al5dError

if TYPE_CHECKING:
    from al5d_fw.board import Board
    from al5d_fw.host.client import Client
    from al5d_fw.testing.fixtures import BoardOptions, Served
    from al5d_fw.testing.golden import Golden

FORCE_REGEN = "--al5d-force-regen"
MARKER = (
    "al5d(config=None, profile=None, limits=None, started=True, verbose=False, speed=1.0): "
    "the al5d-fw fixtures' board: its fixed-point configuration (a spec string, relative to "
    "the test file), wire profile, health limits, start-up, trace level, serve speed"
)


def pytest_addoption(parser: pytest.Parser) -> None:
    """``--al5d-force-regen``."""
    group = parser.getgroup("al5d-fw", "al5d-fw emulated board")
    group.addoption(
        FORCE_REGEN,
        action="store_true",
        default=False,
        help="rewrite the al5d_golden traces that are missing or differ (those tests fail)",
    )


def pytest_configure(config: pytest.Config) -> None:
    """Register the ``al5d`` marker."""
    config.addinivalue_line("markers", MARKER)


def _fixture_error(error: BaseException) -> NoReturn:
    """Fail the test at set-up with ``al5d-fw: <error>`` alone (no traceback)."""
    raise pytest.fail.Exception(f"al5d-fw: {error}", pytrace=False) from None


def _options(request: pytest.FixtureRequest) -> BoardOptions:
    """The ``al5d`` markers' options, the closest marker winning for each keyword."""
    from al5d_fw.testing.fixtures import board_options

    given: dict[str, object] = {}
    for marker in reversed(list(request.node.iter_markers("al5d"))):
        if marker.args:
            _fixture_error(ValueError("@pytest.mark.al5d takes keyword options only"))
        given.update(marker.kwargs)
    try:
        return board_options(given, Path(request.path).parent)
    except Al5dError as error:
        _fixture_error(error)


@pytest.fixture
def al5d_golden(request: pytest.FixtureRequest, tmp_path: Path) -> Golden:
    """Check runs against golden traces beside the test file (al5d_fw.testing.golden)."""
    from al5d_fw.testing.golden import Golden

    force = bool(request.config.getoption(FORCE_REGEN))
    return Golden(Path(request.path), request.node.name, tmp_path, force)


@pytest.fixture
def al5d_board(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[Board]:
    """A fresh board of the ``al5d`` marker's options; recording its trace when the test
    uses ``al5d_golden``."""
    from al5d_fw.testing.fixtures import open_board

    options = _options(request)
    golden: Golden | None = None
    trace = None
    if "al5d_golden" in request.fixturenames:
        golden = request.getfixturevalue("al5d_golden")
        trace = tmp_path / "al5d_board.trace"
    name = "al5d_board" if golden is None else golden.test_name
    try:
        with open_board(options, name, trace) as (board, writer):
            if golden is not None and writer is not None:
                golden.recordings[id(board)] = writer
            yield board
    except Al5dError as error:
        _fixture_error(error)


@pytest.fixture
def al5d_served(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[Served]:
    """A board behind serve on a free loopback TCP port (and a pty link on POSIX), stopped
    when the test ends, passed or failed."""
    from al5d_fw.testing.fixtures import Served

    options = _options(request)
    try:
        with Served(options, tmp_path) as served:
            yield served
    except Al5dError as error:
        _fixture_error(error)


@pytest.fixture
def al5d_client(al5d_served: Served) -> Iterator[Client]:
    """A client connected to ``al5d_served`` over TCP; closed when the test ends."""
    from al5d_fw.host.client import Client

    try:
        with Client(al5d_served.tcp_url) as client:
            yield client
    except Al5dError as error:
        _fixture_error(error)
