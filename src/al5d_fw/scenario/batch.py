"""``al5d-fw batch``: many scenarios, each under a matrix of fixed-point configurations, run
in parallel (al5d_fw.parallel) and compared with their golden traces (docs/batch.md).

One task per scenario x configuration, scenario-major: the task (:func:`run_one`, in a
worker) loads the scenario, lays the configuration's spec over the scenario's own (as
``compare --scenario`` does), runs it into a trace, diffs that with the golden beside the
scenario and returns a :class:`Row`. A run's own failure comes back as a row (status
``error``) so that the other rows stay; only a lost worker or a bug stops the batch.

Exit status: the largest of the rows' (:meth:`Row.exit_status`): 0 when every run equals
its golden, 1 when some differ, else 2 (bad input, a missing golden), 3 (the emulated
firmware stopped) or 4 (the user's C failed).
"""

from __future__ import annotations

import argparse
import contextlib
import re
import sys
import tempfile
import time
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Literal, get_args

from al5d_fw.failures import EXIT_ERROR, EXIT_FIRMWARE, EXIT_USER_C, message
from al5d_fw.firmware.fixed_point import ConfigError, overlay_config, parse_config, with_c
from al5d_fw.health import MONITORS
from al5d_fw.json_file import write_json
from al5d_fw.parallel.backend import open_backend
from al5d_fw.parallel.options import parallel_from_args
from al5d_fw.parallel.run import run_tasks
from al5d_fw.parallel.task import Task
from al5d_fw.scenario.bless import golden_trace
from al5d_fw.scenario.format import Scenario, load_scenario
from al5d_fw.scenario.runner import RunSummary, run_scenario
from al5d_fw.trace.diff import DiffResult, diff_traces

MATRIX_KEYS = ("config",)
"""The keys ``--matrix KEY=V1,V2,...`` takes."""
TIMES = "\u00d7"
"""Between a task name's scenario and configuration (a multiplication sign)."""
OWN = ""
"""The spec of a scenario's own configuration (no ``--matrix``)."""
REPORT = "al5d-fw batch"
REPORT_FORMAT = 1
"""Version of the JSON report's layout."""
Status = Literal["equal", "differs", "no golden", "error"]
STATUSES: tuple[Status, ...] = get_args(Status)
RUN_ERRORS = (EXIT_ERROR, EXIT_FIRMWARE, EXIT_USER_C)
"""The exit statuses of a run's own failure (al5d_fw.failures): bad input or a missing
golden, the emulated firmware stopped, the user's C failed; any other error is a bug and
stops the batch."""
DIFF_TABLE = "differing events by kind:"
"""Where the first-divergence part of a diff report ends (the counts follow)."""
UNSAFE = re.compile(r"[^A-Za-z0-9.+-]+")
"""Characters replaced by ``_`` in a trace file's configuration label."""
MAX_LABEL = 80
"""Characters of a configuration label kept in a trace file's name."""
CELL_WIDTH = 48
"""The widest a table column is padded to (longer cells push the rest of their line)."""


@dataclass(frozen=True)
class BatchRun:
    """One task's input: the scenario (path as given), the spec laid over its own
    configuration (:data:`OWN`: none), the trace to keep (None: a temporary file), and the
    user's C's compiler and per-call timeout (s; None: the defaults)."""

    scenario: str
    spec: str
    trace: str | None = None
    cc: str | None = None
    c_timeout: float | None = None

    def name(self) -> str:
        """The task's name: ``golden/reset.toml \u00d7 cmsis-linear/nolerp`` (a times sign)."""
        return f"{self.scenario} {TIMES} {self.spec or 'its own configuration'}"


@dataclass(frozen=True)
class Row:
    """What one run gave: ``config`` its configuration's label (empty if the scenario did
    not load); for ``differs`` the first diverging tick (None: the headers' verbose levels
    differ), the event lines that differ (both sides) and the diff report's first-divergence
    lines (A the golden, B the run); for a completed run the health report
    (HealthReport.to_json) and the crossings' lines; for ``no golden`` and ``error`` the
    error line and the exit class (2, 3, 4); the trace kept (``--traces``); the worker's
    wall time for load, run and diff, s."""

    scenario: str
    spec: str
    config: str
    status: Status
    first_tick: int | None = None
    lines: int = 0
    divergence: tuple[str, ...] = ()
    health: Mapping[str, object] | None = None
    crossings: tuple[str, ...] = ()
    monitors: tuple[str, ...] = ()
    error: str = ""
    error_class: int = 0
    trace: str | None = None
    wall_s: float = field(default=0.0, compare=False)

    def exit_status(self) -> int:
        """0 equal, 1 differs, else the error class."""
        return {"equal": 0, "differs": 1}.get(self.status, self.error_class)

    def result(self) -> str:
        """The table's result: ``equal``, ``differs at tick T (N lines)``, ``no golden``,
        ``error: ...``."""
        if self.status == "differs":
            where = "in the header" if self.first_tick is None else f"at tick {self.first_tick}"
            return f"differs {where} ({self.lines} lines)"
        if self.status == "error":
            return f"error: {self.error}"
        return self.status

    def health_text(self) -> str:
        """The table's health: ``ok``, the crossed monitors, or ``-`` (no report)."""
        if self.health is None:
            return "-"
        return ",".join(self.monitors) or "ok"

    def configuration(self) -> str:
        """The table's configuration: the label and, if it is another text, the spec
        (``cmsis-cubic/lerp (default)``); without a label the spec (or ``own``)."""
        if not self.config:
            return self.spec or "own"
        if self.spec in (OWN, self.config):
            return self.config
        return f"{self.config} ({self.spec})"

    def to_json(self) -> dict[str, object]:
        """The row for the JSON report."""
        return {
            "scenario": self.scenario,
            "spec": self.spec,
            "config": self.config,
            "status": self.status,
            "exit_status": self.exit_status(),
            "first_tick": self.first_tick,
            "lines": self.lines,
            "divergence": list(self.divergence),
            "error": self.error or None,
            "health": None if self.health is None else dict(self.health),
            "crossings": list(self.crossings),
            "trace": self.trace,
            "wall_s": self.wall_s,
        }


def parse_matrix(items: Sequence[str]) -> tuple[str, ...]:
    """The configuration specs of ``--matrix KEY=V1,V2,...`` options (values split on ``;``
    when the list has one, else on ``,``; a trailing ``;`` ends a list; repeats add values,
    duplicates dropped); ``(OWN,)`` without any. ValueError naming the option."""
    values: dict[str, dict[str, None]] = {key: {} for key in MATRIX_KEYS}
    for item in items:
        key, sep, text = item.partition("=")
        if not sep:
            raise ValueError(f"--matrix {item!r}: expected KEY=V1,V2,...")
        if key.strip() not in values:
            known = ", ".join(MATRIX_KEYS)
            raise ValueError(f"--matrix {item!r}: unknown key {key.strip()!r} (known: {known})")
        for value in _split_values(item, text):
            values[key.strip()][value] = None
    return tuple(values["config"]) or (OWN,)


def _split_values(item: str, text: str) -> list[str]:
    """The values of one ``--matrix`` list; ValueError for an empty one."""
    separator = ";" if ";" in text else ","
    parts = [part.strip() for part in text.removesuffix(";").split(separator)]
    if not all(parts):
        raise ValueError(f"--matrix {item!r}: an empty value")
    return parts


def check_specs(specs: Sequence[str]) -> None:
    """ConfigError naming the first spec that does not parse (over the firmware's
    configuration; files are read, relative to the working directory)."""
    for spec in specs:
        try:
            parse_config(spec)
        except ConfigError as error:
            raise ConfigError(f"--matrix config value {spec!r}: {error}") from None


def _safe_label(spec: str) -> str:
    """A spec as part of a file name: ``cmsis-linear_nolerp``, ``own`` for :data:`OWN`."""
    return UNSAFE.sub("_", spec).strip("._")[:MAX_LABEL] or "own"


def plan_runs(
    scenarios: Sequence[Path],
    specs: Sequence[str],
    traces: Path | None = None,
    cc: str | None = None,
    c_timeout: float | None = None,
) -> list[BatchRun]:
    """One run per scenario x spec, scenario-major; with ``traces``, each keeps its trace
    there as ``<stem>.<label>.trace``, made unique (``-2``, ...; case-blind). ValueError
    if such a name is a scenario's file or golden."""
    runs: list[BatchRun] = []
    taken: set[str] = set()
    for scenario in scenarios:
        for spec in specs:
            trace = None
            if traces is not None:
                trace = str(_unique(traces, f"{scenario.stem}.{_safe_label(spec)}", taken))
            runs.append(BatchRun(str(scenario), spec, trace, cc, c_timeout))
    _check_traces(runs)
    return runs


def _unique(folder: Path, base: str, taken: set[str]) -> Path:
    """``folder/base.trace``, or ``base-N.trace`` when a name is taken (``taken`` grows)."""
    name, number = base, 1
    while name.lower() in taken:
        number += 1
        name = f"{base}-{number}"
    taken.add(name.lower())
    return folder / f"{name}.trace"


def _check_traces(runs: Sequence[BatchRun]) -> None:
    """ValueError if a kept trace would overwrite a scenario or a golden of the batch."""
    protected = {Path(run.scenario).resolve(): run.scenario for run in runs}
    protected |= {golden_trace(run.scenario).resolve(): run.scenario for run in runs}
    for run in runs:
        if run.trace is not None and Path(run.trace).resolve() in protected:
            owner = protected[Path(run.trace).resolve()]
            raise ValueError(f"--traces: {run.trace} would overwrite a file of {owner}")


def run_one(run: BatchRun) -> Row:
    """Run one scenario under one configuration and compare it with its golden (the task
    function; in a worker). A run's own failure is a row, status ``error``."""
    started = time.perf_counter()
    row = _attempt(run)
    return replace(row, wall_s=round(time.perf_counter() - started, 3))


def _attempt(run: BatchRun) -> Row:
    """The run's row; a run's own failure (:func:`describe_failure`) as an ``error`` row."""
    config = ""
    try:
        scenario = _configured(run)
        config = scenario.config.math.label()
        return _run_and_compare(run, scenario, config)
    except Exception as error:
        error_class, text = describe_failure(error)
        if not error_class:
            raise
        return Row(run.scenario, run.spec, config, "error", error=text, error_class=error_class)


def _configured(run: BatchRun) -> Scenario:
    """The scenario on its configuration with the spec laid over it."""
    scenario = load_scenario(run.scenario)
    math = overlay_config(scenario.config.math, run.spec)
    return scenario.with_math(with_c(math, cc=run.cc, timeout=run.c_timeout))


@contextlib.contextmanager
def _trace_file(run: BatchRun) -> Iterator[Path]:
    """The run's trace: the one to keep, else a temporary file (removed after)."""
    if run.trace is not None:
        yield Path(run.trace)
        return
    with tempfile.TemporaryDirectory(prefix="al5d-batch-") as folder:
        yield Path(folder) / "run.trace"


def _run_and_compare(run: BatchRun, scenario: Scenario, config: str) -> Row:
    with _trace_file(run) as trace:
        summary = run_scenario(scenario, trace)
        done = _completed(run, config, summary)
        golden = golden_trace(run.scenario)
        if not golden.exists():
            text = f"no golden trace {golden} (al5d-fw bless {run.scenario})"
            return replace(done, status="no golden", error=text, error_class=EXIT_ERROR)
        return _compared(done, diff_traces(golden, trace))


def _completed(run: BatchRun, config: str, summary: RunSummary) -> Row:
    """The row of a completed run, status ``equal`` until compared."""
    crossed = {crossing.monitor for crossing in summary.health.crossings}
    return Row(
        run.scenario,
        run.spec,
        config,
        "equal",
        health=summary.health.to_json(),
        crossings=tuple(crossing.line() for crossing in summary.health.crossings),
        monitors=tuple(monitor for monitor in MONITORS if monitor in crossed),
        trace=run.trace,
    )


def _compared(row: Row, diff: DiffResult) -> Row:
    """``row`` with the diff's verdict."""
    if diff.equal:
        return row
    lines = sum(a + b for a, b in diff.counts.values())
    return replace(
        row, status="differs", first_tick=diff.first_tick, lines=lines, divergence=_divergence(diff)
    )


def _divergence(diff: DiffResult) -> tuple[str, ...]:
    """The report's notes and first diverging tick: without its A:/B: path lines (a
    temporary file's name) and the count table."""
    lines = diff.report.splitlines()[2:]
    if DIFF_TABLE in lines:
        lines = lines[: lines.index(DIFF_TABLE)]
    return tuple(lines)


def describe_failure(error: BaseException) -> tuple[int, str]:
    """(error class, one line) of a run's exception (al5d_fw.failures, without the
    command's name); (0, "") for one that is not a run's own failure."""
    found = message(error)
    if found is None or found[1] not in RUN_ERRORS:
        return 0, ""
    line, status = found
    return status, line


def exit_status(rows: Sequence[Row]) -> int:
    """0 all equal, 1 some differ and none failed, else the largest error class."""
    return max((row.exit_status() for row in rows), default=0)


def totals(rows: Sequence[Row]) -> dict[str, int]:
    """Runs, then the rows of each status (``no golden`` as ``no_golden``)."""
    counts = {status.replace(" ", "_"): 0 for status in STATUSES}
    for row in rows:
        counts[row.status.replace(" ", "_")] += 1
    return {"runs": len(rows), **counts}


def format_table(rows: Sequence[Row], wall_s: float) -> str:
    """One line per run (scenario, configuration, result, health, wall time), then totals."""
    cells = [
        ("scenario", "configuration", "result", "health"),
        *((r.scenario, r.configuration(), r.result(), r.health_text()) for r in rows),
    ]
    walls = ["wall", *(f"{row.wall_s:.2f} s" for row in rows)]
    widths = [min(CELL_WIDTH, max(len(line[i]) for line in cells)) for i in range(4)]
    out = [
        " ".join(cell.ljust(width) for cell, width in zip(line, widths, strict=True)) + f" {wall}"
        for line, wall in zip(cells, walls, strict=True)
    ]
    count = totals(rows)
    out.append(
        f"{count['runs']} runs: {count['equal']} equal, {count['differs']} differ, "
        f"{count['no_golden']} no golden, {count['error']} error; exit status "
        f"{exit_status(rows)}; wall {wall_s:.2f} s"
    )
    return "\n".join(out) + "\n"


def report_json(
    rows: Sequence[Row], backend: str, jobs: int | None, wall_s: float
) -> dict[str, object]:
    """The ``--json`` report: runs, totals, the back end, the total wall time (s)."""
    return {
        "report": REPORT,
        "format": REPORT_FORMAT,
        "runs": [row.to_json() for row in rows],
        "totals": {**totals(rows), "exit_status": exit_status(rows)},
        "parallel": {"backend": backend, "jobs": jobs},
        "wall_s": round(wall_s, 3),
    }


def scenario_paths(given: Sequence[Path], everything: bool) -> list[Path]:
    """The scenarios given, then with ``everything`` each ``golden/*.toml`` here (sorted),
    each once; ValueError when there is none."""
    found = sorted(Path("golden").glob("*.toml")) if everything else []
    paths = list(dict.fromkeys([*given, *found]))
    if not paths:
        where = "no golden/*.toml here" if everything else "no SCENARIO given"
        raise ValueError(f"nothing to run ({where}; see --help)")
    return paths


def _check_outputs(args: argparse.Namespace) -> None:
    """ValueError (or OSError) before any run if ``--json`` or ``--traces`` cannot be
    written; ``--traces`` is made if missing (the checks import numpy: only then)."""
    if args.json is None and args.traces is None:
        return
    from al5d_fw.analysis.stats import check_output_dir, check_output_file

    if args.json is not None:
        check_output_file(args.json, "--json")
    if args.traces is not None:
        check_output_dir(args.traces, "--traces")
        args.traces.mkdir(parents=True, exist_ok=True)


def run(args: argparse.Namespace) -> int:
    """``al5d-fw batch`` (options: cli._add_batch): check everything, run, print the table,
    write ``--json``; the exit status of :func:`exit_status`."""
    paths = scenario_paths(args.scenarios, args.all)
    specs = parse_matrix(args.matrix)
    check_specs(specs)
    parallel = parallel_from_args(args)
    _check_outputs(args)
    runs = plan_runs(paths, specs, args.traces, args.cc, args.c_timeout)
    tasks = [Task(run_.name(), run_one, (run_,), 1) for run_ in runs]
    started = time.perf_counter()
    with open_backend(parallel, len(tasks)) as backend:
        progress = not args.no_progress
        rows = list(run_tasks(tasks, backend, desc="batch", unit="run", progress=progress))
    wall = time.perf_counter() - started
    sys.stdout.write(format_table(rows, wall))
    if args.json is not None:
        write_json(args.json, report_json(rows, backend.describe(), args.jobs, wall))
    return exit_status(rows)
