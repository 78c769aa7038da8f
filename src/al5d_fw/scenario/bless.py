"""Golden traces: a scenario ``golden/<name>.toml`` has its trace beside it as
``golden/<name>.trace``; :func:`bless` rewrites it (atomically) and says what changed.

Nothing here runs implicitly: a golden changes only through ``al5d-fw bless`` or the test
suite's ``--force-regen`` option, and the change is reviewed in git.
"""

from __future__ import annotations

import errno
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from al5d_fw.firmware.fixed_point import KinematicsConfig
from al5d_fw.output_file import OutputFile
from al5d_fw.scenario.format import Scenario, ScenarioError, load_scenario
from al5d_fw.scenario.runner import run_scenario
from al5d_fw.trace import TraceFormatError, TraceReader
from al5d_fw.trace.diff import diff_traces

TRACE_SUFFIX = ".trace"
"""The golden trace of ``x.toml`` is ``x.trace`` in the same folder."""

SCENARIO_SUFFIX = ".toml"
"""What a blessed scenario's file name ends with."""

Status = Literal["new", "unchanged", "changed"]


def golden_trace(scenario_path: Path | str) -> Path:
    """The golden trace path of a scenario file."""
    return Path(scenario_path).with_suffix(TRACE_SUFFIX)


@dataclass(frozen=True)
class BlessResult:
    """What blessing one scenario did: ``status``; for "changed", how many event lines
    differ (both sides counted) and the first diverging tick (None: only the header
    changed, or the old trace could not be read)."""

    scenario: Path
    trace: Path
    status: Status
    lines: int = 0
    first_tick: int | None = None
    note: str = ""

    def describe(self) -> str:
        """``unchanged``, ``new`` or ``changed (N lines differ, first at tick T)``."""
        if self.status != "changed":
            return self.status
        if self.note:
            return f"changed ({self.note})"
        return f"changed ({self.lines} lines differ, first at tick {self.first_tick})"


def _compare(old: Path, new: Path, scenario: Path) -> BlessResult:
    if old.read_bytes() == new.read_bytes():
        return BlessResult(scenario, old, "unchanged")
    try:
        result = diff_traces(old, new)
    except TraceFormatError as error:
        return BlessResult(scenario, old, "changed", note=f"old trace unreadable: {error}")
    if result.equal:
        return BlessResult(scenario, old, "changed", note="header only")
    lines = sum(a + b for a, b in result.counts.values())
    return BlessResult(scenario, old, "changed", lines, result.first_tick)


def is_trace(path: Path) -> bool:
    """Whether ``path`` starts like a trace (its first line is the trace's), even if damaged
    further on; OSError if it cannot be read."""
    try:
        with TraceReader(path):
            return True
    except TraceFormatError as error:
        return error.line > 1


def _check_paths(path: Path, target: Path) -> None:
    """OSError naming the file unless ``path`` ends ``.toml`` and ``target`` is absent or a
    trace (bless replaces nothing else)."""
    if path.suffix != SCENARIO_SUFFIX:
        reason = f"not a scenario: the name must end {SCENARIO_SUFFIX} (its golden: {TRACE_SUFFIX})"
        raise OSError(errno.EINVAL, reason, str(path))
    if target.exists() and not is_trace(target):
        reason = "exists and is not an al5d-fw trace; bless will not replace it"
        raise OSError(errno.EEXIST, reason, str(target))


def check_configuration(scenario: Scenario, math: KinematicsConfig) -> None:
    """ScenarioError at the ``[board]`` line unless ``math`` is the configuration the
    scenario names itself: a golden is only ever the trace of its own scenario."""
    if math == scenario.config.math:
        return
    reason = (
        f"bless refuses the configuration {math.label()}: the scenario names "
        f"{scenario.config.math.label()} (put the configuration in its [board] table)"
    )
    raise ScenarioError(scenario.source, scenario.board_line, reason)


def bless(
    scenario_path: Path | str,
    configure: Callable[[KinematicsConfig], KinematicsConfig] | None = None,
) -> BlessResult:
    """Run the scenario and write its golden trace beside it if it is new or differs.

    The fresh trace is written to a temporary file next to the golden and renamed over it
    (:class:`~al5d_fw.output_file.OutputFile`): the golden is either the old file or the
    complete new one, also after Ctrl-C, SIGTERM or SIGHUP, and no temporary file is left.
    An OSError writing it names the golden.
    ``configure`` gives the fixed-point configuration asked for from the scenario's own
    (``--config``, ``--c``); it must be that same one (:func:`check_configuration`).
    ScenarioError (file:line) if the scenario cannot be loaded or run or the configuration
    is another; OSError naming the file for a scenario not named ``*.toml`` or a golden path
    holding something other than a trace (nothing is written then)."""
    path = Path(scenario_path)
    target = golden_trace(path)
    _check_paths(path, target)
    scenario = load_scenario(path)
    if configure is not None:
        check_configuration(scenario, configure(scenario.config.math))
    with OutputFile(target) as fresh:
        run_scenario(scenario, fresh.temp)
        if target.exists():
            result = _compare(target, fresh.temp, path)
        else:
            result = BlessResult(path, target, "new")
        if result.status == "unchanged":
            fresh.discard()
    return result
