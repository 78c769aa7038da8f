"""A/B comparison of two kinematics configurations over a sweep: ``al5d-fw compare``.

Both configurations (:mod:`al5d_fw.firmware.fixed_point`: fixmath profiles, user tables,
the rounding and scale knobs, the user's C) run the vectorised inverse kinematics and the
angle -> PWM conversion on the same poses (previous q0 = 0). Reported:

- poses whose commanded match values (MR1..MR6, PWM counts) differ where both configurations
  reach the pose: how many per channel, the largest and mean |delta|, a histogram of each
  pose's largest |delta|, and the poses with the largest change;
- reachability decisions crossed: poses reachable under one configuration and not the other,
  or failing a different check, counted per transition ("reachable -> q3 outside ...").

Both modes take any configuration (al5d_fw.firmware.fixed_point), the user's C included
(``c=FILE.c+FILE2.c``; ``--cc`` and ``--c-timeout`` apply to both sides).

Scenario mode (``--scenario S.toml``): the scenario runs on the emulated board under each
configuration, laid over the scenario's own (what a spec does not name stays the
scenario's; an empty value such as ``c=`` puts a key back to the firmware's), and the two
traces are compared tick by tick (al5d_fw.trace.diff_traces: first diverging tick, both
sides, counts by kind) together with the effective PWM values per channel (pwm_changes).

Exit status: 0 when nothing differs, 1 when anything does, 2 on bad arguments or files.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from al5d_fw.analysis.kinematic_np import REASON_TEXT, VectorKinematics
from al5d_fw.analysis.stats import check_output_file
from al5d_fw.analysis.sweep import PoseSource, chunk_tasks, source_from_options
from al5d_fw.firmware.fixed_point import KinematicsConfig, overlay_config, parse_config, with_c
from al5d_fw.json_file import write_json
from al5d_fw.parallel import resources
from al5d_fw.parallel.backend import SERIAL, Backend, Parallel
from al5d_fw.parallel.options import parallel_from_args
from al5d_fw.parallel.run import run_tasks
from al5d_fw.scenario import load_scenario, run_scenario
from al5d_fw.trace import DiffResult, diff_traces, pwm_changes

CHANNELS = tuple(f"MR{j + 1} (q{j})" if j < 5 else "MR6 (grip)" for j in range(6))
"""The six servo channels, MR1..MR6."""
DELTA_BINS = (1, 2, 3, 6, 11, 26, 101)
"""Lower edges of the histogram bins of a pose's largest |delta| (counts): 1, 2, 3-5, ..."""
REPORT_FORMAT = 1
"""Version of the JSON report's layout."""


def _bin_labels() -> tuple[str, ...]:
    labels = []
    for low, high in zip(DELTA_BINS, (*DELTA_BINS[1:], None), strict=True):
        if high is None:
            labels.append(f">={low}")
        elif high - low == 1:
            labels.append(str(low))
        else:
            labels.append(f"{low}-{high - 1}")
    return tuple(labels)


BIN_LABELS = _bin_labels()


@dataclass
class _Top:
    """The ``n`` largest keys seen so far, ties to the lower flat index."""

    n: int
    keys: npt.NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, np.int64))
    flat: npt.NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, np.int64))

    def add(self, keys: npt.NDArray[np.integer], flat: npt.NDArray[np.integer]) -> None:
        k = np.concatenate((self.keys, keys.astype(np.int64)))
        f = np.concatenate((self.flat, flat.astype(np.int64)))
        order = np.lexsort((f, -k))[: self.n]
        self.keys, self.flat = k[order], f[order]


@dataclass
class CompareSweep:
    """Accumulates the A/B differences chunk by chunk; sweeps of consecutive pieces of a
    source fold into one (:meth:`merge`) as if one sweep had added every chunk."""

    examples: int = 10
    poses: int = 0
    reachable_a: int = 0
    reachable_b: int = 0
    both: int = 0
    changed: int = 0
    channel_changed: npt.NDArray[np.int64] = field(default_factory=lambda: np.zeros(6, np.int64))
    channel_max: npt.NDArray[np.int64] = field(default_factory=lambda: np.zeros(6, np.int64))
    channel_sum: npt.NDArray[np.int64] = field(default_factory=lambda: np.zeros(6, np.int64))
    histogram: npt.NDArray[np.int64] = field(
        default_factory=lambda: np.zeros(len(DELTA_BINS), np.int64)
    )
    transitions: Counter[tuple[int, int]] = field(default_factory=Counter)
    largest: _Top = field(default_factory=lambda: _Top(0))
    crossings: list[int] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.largest = _Top(self.examples)

    def add(
        self, a: VectorKinematics, b: VectorKinematics, start: int, poses: npt.NDArray[np.int32]
    ) -> None:
        """Fold in the poses with flat indices start, start + 1, ... under A and B."""
        ra, rb = a.inverse(poses, 0), b.inverse(poses, 0)
        self.poses += len(poses)
        self.reachable_a += int(np.count_nonzero(ra.reachable))
        self.reachable_b += int(np.count_nonzero(rb.reachable))
        both = np.flatnonzero(ra.reachable & rb.reachable)
        self.both += len(both)
        delta = np.abs(b.matches(rb.q[both]) - a.matches(ra.q[both])).astype(np.int64)
        self.channel_changed += np.count_nonzero(delta, axis=0)
        if len(both):
            self.channel_max = np.maximum(self.channel_max, delta.max(axis=0))
        self.channel_sum += delta.sum(axis=0)
        worst = delta.max(axis=1) if len(both) else np.zeros(0, np.int64)
        moved = worst > 0
        self.changed += int(np.count_nonzero(moved))
        self.histogram += np.bincount(
            np.searchsorted(DELTA_BINS, worst[moved], side="right") - 1, minlength=len(DELTA_BINS)
        )
        self.largest.add(worst[moved], start + both[moved])
        crossed = np.flatnonzero(ra.reason != rb.reason)
        pairs = ra.reason[crossed].astype(np.int64) * 16 + rb.reason[crossed]
        for pair, count in zip(*np.unique(pairs, return_counts=True), strict=True):
            self.transitions[(int(pair) // 16, int(pair) % 16)] += int(count)
        room = max(self.examples - len(self.crossings), 0)
        self.crossings += [start + int(i) for i in crossed[:room]]

    def merge(self, later: CompareSweep) -> None:
        """Fold in the sweep of the poses that follow this one's."""
        self.poses += later.poses
        self.reachable_a += later.reachable_a
        self.reachable_b += later.reachable_b
        self.both += later.both
        self.changed += later.changed
        self.channel_changed += later.channel_changed
        self.channel_max = np.maximum(self.channel_max, later.channel_max)
        self.channel_sum += later.channel_sum
        self.histogram += later.histogram
        self.transitions.update(later.transitions)
        self.largest.add(later.largest.keys, later.largest.flat)
        self.crossings = (self.crossings + later.crossings)[: self.examples]


def compare_chunk(
    a: KinematicsConfig,
    b: KinematicsConfig,
    examples: int,
    source: PoseSource,
    start: int,
    stop: int,
) -> CompareSweep:
    """The A/B sweep of poses start..stop - 1 of ``source`` (a task of :func:`run_compare`;
    both kinematics stay open in the worker for its next chunk)."""
    kin_a = resources.cached(("kinematics", a), lambda: VectorKinematics(a))
    kin_b = resources.cached(("kinematics", b), lambda: VectorKinematics(b))
    sweep = CompareSweep(examples)
    sweep.add(kin_a, kin_b, start, source.poses(start, stop))
    return sweep


@dataclass(frozen=True)
class CompareReport:
    """The result of :func:`run_compare`: the accumulated sweep, where its poses came from,
    and both configurations' answers for the poses the report lists (:func:`outcomes`,
    computed while the configurations' C, if any, still runs)."""

    a: KinematicsConfig
    b: KinematicsConfig
    source: PoseSource
    sweep: CompareSweep
    answers: dict[int, dict[str, Any]] = field(default_factory=dict)

    @property
    def differs(self) -> bool:
        """True when any match value or reachability decision differs."""
        return self.sweep.changed > 0 or bool(self.sweep.transitions)

    def pose(self, flat: int) -> list[int]:
        """The pose (XYZABG list) at a flat index of the source."""
        return [int(v) for v in self.source.poses(flat, flat + 1)[0]]

    def outcome(self, flat: int) -> dict[str, Any]:
        """Both configurations' answers for one listed pose: reason texts and match values."""
        return self.answers[flat]

    def transitions(self) -> list[dict[str, Any]]:
        """Reachability crossings per (A reason, B reason), most frequent first."""
        items = sorted(self.sweep.transitions.items(), key=lambda kv: (-kv[1], kv[0]))
        return [{"a": REASON_TEXT[a], "b": REASON_TEXT[b], "count": n} for (a, b), n in items]

    def to_json(self) -> dict[str, Any]:
        """The JSON report (docs/fixed-point.md, "al5d-fw compare")."""
        s = self.sweep
        return {
            "report": "al5d-fw compare",
            "format": REPORT_FORMAT,
            "a": self.a.spec(),
            "b": self.b.spec(),
            "source": self.source.describe(),
            "poses": s.poses,
            "reachable": {"a": s.reachable_a, "b": s.reachable_b, "both": s.both},
            "changed_poses": s.changed,
            "channels": [
                {
                    "channel": CHANNELS[j],
                    "changed": int(s.channel_changed[j]),
                    "max_delta": int(s.channel_max[j]),
                    "mean_delta": round(float(s.channel_sum[j]) / s.both, 6) if s.both else 0.0,
                }
                for j in range(6)
            ],
            "largest_delta_histogram": dict(
                zip(BIN_LABELS, (int(n) for n in s.histogram), strict=True)
            ),
            "largest_changes": [self.outcome(int(i)) for i in s.largest.flat],
            "crossings": {
                "count": sum(s.transitions.values()),
                "transitions": self.transitions(),
                "examples": [self.outcome(i) for i in s.crossings],
            },
        }

    def format(self) -> str:
        """The human summary printed by ``al5d-fw compare``."""
        s = self.sweep
        lines = [
            f"A: {self.a.spec()}",
            f"B: {self.b.spec()}",
            f"on {self.source.describe()}: {s.poses} poses",
            f"reachable: A {s.reachable_a}, B {s.reachable_b}, both {s.both}",
            f"changed match values (both reachable): {s.changed} poses",
            "  channel      changed  max |delta|  mean |delta|",
        ]
        for j in range(6):
            mean = s.channel_sum[j] / s.both if s.both else 0.0
            lines.append(
                f"  {CHANNELS[j]:<11}{s.channel_changed[j]:>9}{s.channel_max[j]:>13}{mean:>14.4f}"
            )
        hist = ", ".join(f"{k}: {int(v)}" for k, v in zip(BIN_LABELS, s.histogram, strict=True))
        lines.append(f"  largest |delta| per changed pose (counts): {hist}")
        for flat in s.largest.flat:
            lines.append("  " + _outcome_line(self.outcome(int(flat))))
        lines.append(f"reachability decisions crossed: {sum(s.transitions.values())} poses")
        lines += [f"  {t['a']} -> {t['b']}: {t['count']}" for t in self.transitions()]
        lines += ["  " + _outcome_line(self.outcome(i)) for i in s.crossings]
        verdict = "configurations differ" if self.differs else "no difference"
        return "\n".join([*lines, verdict]) + "\n"


def _outcome_line(outcome: dict[str, Any]) -> str:
    parts = []
    for name in ("a", "b"):
        side = outcome[name]
        parts.append(f"{name.upper()} {side['matches'] or side['reason']}")
    return f"{outcome['pose']}: " + "; ".join(parts)


def run_compare(
    source: PoseSource,
    a: KinematicsConfig,
    b: KinematicsConfig,
    examples: int = 10,
    progress: bool = True,
    parallel: Parallel | Backend = SERIAL,
) -> CompareReport:
    """Sweep ``source`` under both configurations, the chunks as ``parallel`` says
    (al5d_fw.parallel; the same report whatever it is); their C, if any, runs in child
    processes that end with the sweep."""
    sweep = CompareSweep(examples)
    tasks = chunk_tasks(source, compare_chunk, (a, b, examples))
    for part in run_tasks(tasks, parallel, desc="compare", unit="pose", progress=progress):
        sweep.merge(part)
    listed = [*(int(i) for i in sweep.largest.flat), *sweep.crossings]
    answers: dict[int, dict[str, Any]] = {}
    if listed:
        with VectorKinematics(a) as kin_a, VectorKinematics(b) as kin_b:
            answers = {flat: outcomes(source, flat, kin_a, kin_b) for flat in listed}
    return CompareReport(a, b, source, sweep, answers)


def outcomes(
    source: PoseSource, flat: int, a: VectorKinematics, b: VectorKinematics
) -> dict[str, Any]:
    """Both configurations' answers for the pose at ``flat``: reason texts, match values."""
    pose = source.poses(flat, flat + 1)
    out: dict[str, Any] = {"pose": [int(v) for v in pose[0]]}
    for name, vk in (("a", a), ("b", b)):
        result = vk.inverse(pose, 0)
        reachable = bool(result.reachable[0])
        out[name] = {
            "reason": REASON_TEXT[int(result.reason[0])],
            "matches": [int(v) for v in vk.matches(result.q)[0]] if reachable else None,
        }
    return out


@dataclass(frozen=True)
class ScenarioComparison:
    """Both runs of a scenario: the profiles used, the trace diff and the PWM differences
    (channel 1..6 -> (event times with different effective values, largest |A - B|))."""

    profile_a: str
    profile_b: str
    diff: DiffResult
    pwm: dict[int, tuple[int, int]]

    def format(self) -> str:
        """The human report: profiles, the PWM table, then the trace diff's report."""
        lines = [f"A: {self.profile_a}", f"B: {self.profile_b}"]
        lines.append("  channel  times differing  max |A - B| (counts)")
        lines += [f"  MR{ch:<6}{n:>16}{d:>22}" for ch, (n, d) in sorted(self.pwm.items())]
        return "\n".join([*lines, self.diff.report.rstrip("\n")]) + "\n"


def compare_scenario(
    path: Path | str,
    spec_a: str,
    spec_b: str,
    traces: tuple[Path | None, Path | None] = (None, None),
    mask_kinds: tuple[str, ...] = (),
    context: int = 3,
    progress: bool = False,
    cc: str | None = None,
    c_timeout: float | None = None,
) -> ScenarioComparison:
    """Run the scenario at ``path`` under both specs (laid over the scenario's own
    configuration) and compare the traces, which are written to ``traces`` (None: a
    temporary file). ScenarioError, ConfigError, BuildError (ValueError) or OSError on bad
    input, UserCodeError when a user's C fails; ValueError if two of the three paths are
    the same file."""
    _check_distinct(Path(path), traces)
    scenario = load_scenario(path)
    runs = tuple(
        scenario.with_math(
            with_c(overlay_config(scenario.config.math, spec), cc=cc, timeout=c_timeout)
        )
        for spec in (spec_a, spec_b)
    )
    with tempfile.TemporaryDirectory(prefix="al5d-compare-") as tmp:
        out = [
            t if t is not None else Path(tmp) / f"{side}.trace"
            for t, side in zip(traces, "ab", strict=True)
        ]
        for run_, trace in zip(runs, out, strict=True):
            run_scenario(run_, trace, progress=progress)
        diff = diff_traces(out[0], out[1], mask_kinds, (), context)
        pwm = pwm_changes(out[0], out[1])
    return ScenarioComparison(runs[0].config.math.label(), runs[1].config.math.label(), diff, pwm)


def _same_file(a: Path, b: Path) -> bool:
    """True when ``a`` and ``b`` name one file: the same resolved path, or (both existing)
    the same inode, e.g. hard links."""
    if a.resolve() == b.resolve():
        return True
    try:
        return a.samefile(b)
    except OSError:
        return False


def _check_distinct(scenario: Path, traces: tuple[Path | None, Path | None]) -> None:
    """ValueError if the trace paths are one file, or one of them is the scenario file:
    B's trace would overwrite A's (and then equal itself), or a trace the scenario."""
    named = [(f"--trace-{side}", t) for side, t in zip("ab", traces, strict=True) if t is not None]
    for option, trace in named:
        if _same_file(trace, scenario):
            raise ValueError(f"{option} {trace} is the scenario file: the trace would overwrite it")
    if len(named) == 2 and _same_file(named[0][1], named[1][1]):
        raise ValueError(
            f"--trace-a {named[0][1]} and --trace-b {named[1][1]} are the same file: "
            "B's trace would overwrite A's"
        )


def _run_scenario_mode(args: argparse.Namespace) -> int:
    if args.grid or args.random or args.out_json is not None:
        raise ValueError("--scenario compares traces: --grid, --random and --out-json do not apply")
    if args.jobs is not None or args.dask is not None:
        raise ValueError("--scenario runs two scenarios here: --jobs and --dask apply to sweeps")
    result = compare_scenario(
        args.scenario,
        args.a,
        args.b,
        (args.trace_a, args.trace_b),
        tuple(args.mask),
        args.context,
        not args.no_progress,
        args.cc,
        args.c_timeout,
    )
    sys.stdout.write(result.format())
    return 0 if result.diff.equal else 1


def run(args: argparse.Namespace) -> int:
    """``al5d-fw compare`` (options: al5d_fw.analysis.options)."""
    try:
        if args.scenario is not None:
            return _run_scenario_mode(args)
        if args.examples < 0:
            raise ValueError(f"--examples {args.examples}: must be >= 0")
        a, b = (
            with_c(parse_config(spec), cc=args.cc, timeout=args.c_timeout)
            for spec in (args.a, args.b)
        )
        source = source_from_options(args.grid, args.random, args.seed)
        if args.out_json is not None:
            check_output_file(args.out_json, "--out-json")
        parallel = parallel_from_args(args)
        report = run_compare(source, a, b, args.examples, not args.no_progress, parallel)
        sys.stdout.write(report.format())
        if args.out_json is not None:
            write_json(args.out_json, report.to_json())
    except (ValueError, OSError) as error:
        where = f"{error.filename}: " if isinstance(error, OSError) and error.filename else ""
        print(f"al5d-fw compare: {where}{error}", file=sys.stderr)
        return 2
    except MemoryError:
        print("al5d-fw compare: out of memory: use a smaller --grid or --random", file=sys.stderr)
        return 2
    return 1 if report.differs else 0
