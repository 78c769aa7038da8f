"""``al5d_golden``: a run compared tick by tick with a golden trace beside the test file.

The golden of check ``NAME`` in ``tests/test_arm.py`` is ``tests/test_arm/NAME.trace``;
``NAME`` is the test's name (parameters included, characters other than letters, digits,
``_.-`` as ``_``) unless ``check(..., name=...)`` gives one. What can be checked:

- the board of the ``al5d_board`` fixture (it records its trace when the test asks for
  ``al5d_golden``): everything it did up to now;
- a :class:`~al5d_fw.scenario.Scenario`, or the path of a scenario file (``.toml``,
  relative to the test file), run here on a fresh board;
- a :class:`~al5d_fw.scenario.RunSummary` (the trace its run wrote) or a trace file.

A difference fails the test with the tick-by-tick report of ``al5d-fw diff``; a missing
golden fails naming the option that writes it. With ``--al5d-force-regen`` a golden that is
missing or differs is rewritten (atomically) and the test fails naming it, as
pytest-regressions does; an equal one is left untouched and the test passes. Goldens are
never written otherwise.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import NoReturn

import pytest

from al5d_fw.board import Board
from al5d_fw.errors import Al5dError
from al5d_fw.output_file import write_output
from al5d_fw.scenario import RunSummary, Scenario, load_scenario, run_scenario
from al5d_fw.scenario.bless import SCENARIO_SUFFIX, TRACE_SUFFIX, is_trace
from al5d_fw.trace import TraceFormatError, TraceWriter
from al5d_fw.trace.diff import DiffResult, diff_traces

Checked = Board | Scenario | RunSummary | Path | str
"""What :meth:`Golden.check` takes (module docstring)."""

_UNSAFE = re.compile(r"[^A-Za-z0-9_.-]")


def golden_name(test_name: str) -> str:
    """A test's name as a file name: other characters than ``A-Za-z0-9_.-`` become ``_``."""
    return _UNSAFE.sub("_", test_name).strip(".") or "golden"


def _fail(text: str) -> NoReturn:
    """Fail the test with ``text`` alone (no traceback, no chained exception)."""
    raise pytest.fail.Exception(text, pytrace=False) from None


class Golden:
    """The ``al5d_golden`` fixture of one test (module docstring)."""

    def __init__(self, test_file: Path, test_name: str, tmp_path: Path, force_regen: bool) -> None:
        self.folder = test_file.parent / test_file.stem
        self.base_dir = test_file.parent
        self.test_name = golden_name(test_name)
        self.tmp_path = tmp_path
        self.force_regen = force_regen
        self.recordings: dict[int, TraceWriter] = {}
        """The al5d_board fixture's recordings: id(board) -> its trace writer."""
        self._checked: set[str] = set()

    def path(self, name: str | None = None) -> Path:
        """The golden trace of check ``name`` (default: the test's name)."""
        return self.folder / f"{golden_name(name or self.test_name)}{TRACE_SUFFIX}"

    def check(self, run: Checked, name: str | None = None) -> None:
        """Compare ``run`` with its golden (module docstring); fail the test if it differs."""
        golden = self.path(name)
        if golden.name in self._checked:
            _fail(f"{golden.name} was already checked in this test: give each check a name=")
        self._checked.add(golden.name)
        fresh = self._fresh_trace(run, golden)
        if self.force_regen:
            self._regenerate(golden, fresh)
        else:
            self._compare(golden, fresh)

    def _fresh_trace(self, run: Checked, golden: Path) -> Path:
        """The trace file of ``run`` (a scenario is run here first)."""
        if isinstance(run, Board):
            writer = self.recordings.get(id(run))
            if writer is None:
                _fail(
                    "al5d_golden.check(board) checks the board of the al5d_board fixture, which "
                    "records its trace; this board was made elsewhere (check a scenario or a "
                    "trace file instead)"
                )
            writer.flush()
            return writer.path
        if isinstance(run, RunSummary):
            if run.trace_path is None:
                _fail(f"the run of {run.scenario} wrote no trace: give run_scenario a path")
            return run.trace_path
        if isinstance(run, str | Path):
            path = Path(run) if Path(run).is_absolute() else self.base_dir / run
            if path.suffix != SCENARIO_SUFFIX:
                return path
            run = self._load(path)
        if not isinstance(run, Scenario):
            _fail(f"al5d_golden.check takes a board, a scenario, a run or a path, not {run!r}")
        fresh = self.tmp_path / golden.name
        try:
            run_scenario(run, fresh)
        except (Al5dError, OSError) as error:
            _fail(f"scenario {run.name} cannot be run: {error}")
        return fresh

    @staticmethod
    def _load(path: Path) -> Scenario:
        try:
            return load_scenario(path)
        except (Al5dError, OSError) as error:
            _fail(f"scenario {path} cannot be loaded: {error}")

    @staticmethod
    def _diff(golden: Path, fresh: Path) -> DiffResult | str:
        """The comparison, or the text of why one of the traces cannot be read."""
        try:
            return diff_traces(golden, fresh)
        except (TraceFormatError, OSError) as error:
            return str(error)

    def _compare(self, golden: Path, fresh: Path) -> None:
        if not golden.exists():
            _fail(
                f"golden trace {golden} is missing: run pytest --al5d-force-regen to write it, "
                "then review it and commit it"
            )
        result = self._diff(golden, fresh)
        if isinstance(result, str):
            _fail(f"cannot compare with golden trace {golden}: {result}")
        elif not result.equal:
            _fail(f"the run differs from golden trace {golden}:\n{result.report}")

    def _regenerate(self, golden: Path, fresh: Path) -> None:
        """Rewrite ``golden`` from ``fresh`` if it is missing or differs, and fail then."""
        if golden.exists():
            if not is_trace(golden):
                _fail(f"{golden} is not an al5d-fw trace: --al5d-force-regen will not replace it")
            result = self._diff(golden, fresh)
            if isinstance(result, DiffResult) and result.equal:
                return
            if isinstance(result, DiffResult):
                what = f"changed (first at tick {result.first_tick})"
            else:
                what = f"replaced (the old one could not be read: {result})"
        else:
            what = "is new"
        try:
            golden.parent.mkdir(parents=True, exist_ok=True)
            write_output(golden, fresh.read_bytes())
        except OSError as error:
            _fail(f"--al5d-force-regen cannot write {golden}: {error}")
        _fail(f"golden trace {golden} {what}: written by --al5d-force-regen; review it, commit it")
