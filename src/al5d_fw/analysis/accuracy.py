"""Accuracy of the fixed-point kinematics against the float64 reference: ``al5d-fw accuracy``.

Sweeps the workspace (a grid, :mod:`al5d_fw.analysis.sweep`, by default 4.7 million poses;
or ``--random N`` joint-space samples) through the vectorised port
(:mod:`al5d_fw.analysis.kinematic_np`, any
:class:`~al5d_fw.firmware.fixed_point.KinematicsConfig`, the user's C included) and the
float64 reference, and reports per class of pose, per joint (degrees and PWM match
counts) and for the end effector (mm): max, percentiles, worst-case poses; optionally a
JSON report and PNG maps over the x-z plane (:mod:`al5d_fw.analysis.maps`).

Each pose is classified from the float64 solution first (:func:`classify`,
:func:`classify_np`): only ``comparable`` poses (reachable, away from the limits, outside
the closed form's limits) enter the accuracy figures; the closed-form-limit poses are
reported apart, and every other class is counted, not hidden. A *mismatch* is a pose where
the port and the reference disagree on reachability or on the failed check.

The scalar :class:`Comparison` / :func:`compare` do the same on a few poses with the scalar
port (the bounds of tests/firmware/test_kinematic_accuracy.py).

Limits, checked before the sweep: at most :data:`MAX_ACCURACY_POSES` poses (the errors of
every compared pose are kept for the percentiles), maps of at most
:data:`~al5d_fw.analysis.maps.MAX_MAP_CELLS` cells; the output paths and matplotlib (for
``--maps``) are checked up front as well, so a long sweep never ends in an error.
"""

from __future__ import annotations

import argparse
import sys
from collections import Counter
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from al5d_fw.analysis.classes import (
    C_COMPARABLE,
    C_LIMIT,
    C_UNREACHABLE,
    CLASSES,
    CLOSED_FORM_LIMIT,
    COMPARABLE,
    JOINT_EXCLUSION_DEG,
    NEAR_JOINT_LIMIT,
    NEAR_REACH_LIMIT,
    REACH_EXCLUSION_MM,
    UNREACHABLE,
    classify,
    classify_np,
)
from al5d_fw.analysis.kinematic_np import REASON_TEXT, VectorKinematics
from al5d_fw.analysis.maps import XZMaps, require_matplotlib
from al5d_fw.analysis.options import add_accuracy_arguments
from al5d_fw.analysis.reference import forward, forward_np, inverse, inverse_np
from al5d_fw.analysis.stats import (
    ErrorCollector,
    ErrorStats,
    check_output_dir,
    check_output_file,
)
from al5d_fw.analysis.sweep import Grid, PoseSource, chunk_tasks, source_from_options
from al5d_fw.firmware.common import CENTI, JointAngles, Pose
from al5d_fw.firmware.fixed_point import (
    DEFAULT_CONFIG,
    KinematicsConfig,
    with_profile,
)
from al5d_fw.firmware.kinematic import Kinematics, PortKinematics, Unreachable
from al5d_fw.firmware.pwm import CALIBRATION
from al5d_fw.json_file import write_json
from al5d_fw.parallel import resources
from al5d_fw.parallel.backend import SERIAL, Backend, Parallel
from al5d_fw.parallel.options import parallel_from_args
from al5d_fw.parallel.run import run_tasks
from al5d_fw.user_c.options import math_from_args

PORT = PortKinematics()
"""The firmware's own kinematics."""

__all__ = [
    "CLASSES",
    "CLOSED_FORM_LIMIT",
    "COMPARABLE",
    "JOINT_EXCLUSION_DEG",
    "NEAR_JOINT_LIMIT",
    "NEAR_REACH_LIMIT",
    "REACH_EXCLUSION_MM",
    "UNREACHABLE",
    "AccuracyReport",
    "AccuracySweep",
    "Comparison",
    "classify",
    "classify_np",
    "compare",
    "main",
    "max_slope",
    "pose_errors",
    "reference_match",
    "reference_match_np",
    "run",
    "run_accuracy",
    "sweep_chunk",
]


def max_slope(joint: int) -> float:
    """Steepest calibration slope of ``joint`` in counts per degree (per mm for q5)."""
    cal = CALIBRATION[joint]
    per_unit = 1 if joint == 5 else CENTI
    return per_unit * max(
        abs(cal.high_match - cal.neutral_match) / (cal.high_value - cal.neutral_value),
        abs(cal.low_match - cal.neutral_match) / (cal.neutral_value - cal.low_value),
    )


def reference_match(joint: int, degrees: float) -> float:
    """The ideal calibration line (Table 5, piecewise linear) at a float angle in degrees."""
    cal = CALIBRATION[joint]
    value = degrees * (1 if joint == 5 else CENTI)
    end_value, end_match = (
        (cal.high_value, cal.high_match)
        if value >= cal.neutral_value
        else (cal.low_value, cal.low_match)
    )
    slope = (end_match - cal.neutral_match) / (end_value - cal.neutral_value)
    return cal.neutral_match + (value - cal.neutral_value) * slope


@dataclass
class Comparison:
    """Maxima over the compared poses and the count of every class.

    Errors: joints in degrees (q0..q3), match values in counts (MR1..MR4), over the
    ``comparable`` poses; ``limit_joint_error`` the same over the closed-form-limit poses
    (reported, outside the accuracy bound); forward
    kinematics and round trip in mm (largest of |dx|, |dy|, |dz|): ``round_trip_error`` is the
    port's forward kinematics (rounded to mm) of the port's inverse, ``round_trip_ref_error``
    the float64 forward kinematics of the port's inverse (no rounding). ``mismatches`` lists
    poses where the port and the reference disagree on reachability or its reason.
    """

    classes: Counter[str] = field(default_factory=Counter)
    joint_error: list[float] = field(default_factory=lambda: [0.0] * 4)
    match_error: list[float] = field(default_factory=lambda: [0.0] * 4)
    limit_joint_error: list[float] = field(default_factory=lambda: [0.0] * 4)
    forward_error: float = 0.0
    round_trip_error: float = 0.0
    round_trip_ref_error: float = 0.0
    mismatches: list[tuple[Pose, str, str]] = field(default_factory=list)

    def add(self, pose: Pose, previous_q0: int, kinematics: Kinematics = PORT) -> None:
        """Classify one pose and fold its errors into the maxima (``kinematics``: the
        firmware's, or a configuration's)."""
        ref = inverse(*pose[:3], pose.alpha, pose.beta, pose.grip, previous_q0 / CENTI)
        kind = classify(ref)
        self.classes[kind] += 1
        port = kinematics.inverse(pose, previous_q0)
        if kind == UNREACHABLE:
            if not isinstance(port, Unreachable) or port.reason != ref.reason:
                self.mismatches.append((pose, str(ref.reason), str(port)))
            return
        if kind not in (COMPARABLE, CLOSED_FORM_LIMIT):
            return
        if isinstance(port, Unreachable) or ref.joints is None:
            self.mismatches.append((pose, "reachable", str(port)))
            return
        self._fold(pose, port, ref.joints, kind == COMPARABLE, kinematics)

    def _fold(
        self,
        pose: Pose,
        port: JointAngles,
        ref_joints: tuple[float, ...],
        comparable: bool,
        kinematics: Kinematics,
    ) -> None:
        fk = kinematics.forward(port)
        fk_ref = forward(
            port.q0 / CENTI,
            port.q1 / CENTI,
            port.q2 / CENTI,
            port.q3 / CENTI,
            port.q4 / CENTI,
            port.q5,
        )
        self.forward_error = max(self.forward_error, *(abs(fk[i] - fk_ref[i]) for i in range(3)))
        errors = [abs(port[j] / CENTI - ref_joints[j]) for j in range(4)]
        if not comparable:
            self.limit_joint_error = [
                max(m, e) for m, e in zip(self.limit_joint_error, errors, strict=True)
            ]
            return
        self.joint_error = [max(m, e) for m, e in zip(self.joint_error, errors, strict=True)]
        matches = kinematics.matches(port)
        for j in range(4):
            m_err = abs(matches[j] - reference_match(j, ref_joints[j]))
            self.match_error[j] = max(self.match_error[j], m_err)
        self.round_trip_error = max(
            self.round_trip_error, *(abs(fk[i] - pose[i]) for i in range(3))
        )
        self.round_trip_ref_error = max(
            self.round_trip_ref_error, *(abs(fk_ref[i] - pose[i]) for i in range(3))
        )


def compare(poses: Iterable[Pose], kinematics: Kinematics = PORT) -> Comparison:
    """Compare the scalar port (or ``kinematics``) with the reference on ``poses``
    (previous q0 = 0)."""
    result = Comparison()
    for pose in poses:
        result.add(pose, 0, kinematics)
    return result


# ---------------------------------------------------------------- vectorised sweep

ERRORS = (
    "q0_deg",
    "q1_deg",
    "q2_deg",
    "q3_deg",
    "q0_counts",
    "q1_counts",
    "q2_counts",
    "q3_counts",
    "end_effector_mm",
)
"""The errors of a compared pose (see :func:`pose_errors`)."""
ERROR_LABELS = dict(
    zip(
        ERRORS,
        (
            *(f"q{j} (deg)" for j in range(4)),
            *(f"q{j} (counts)" for j in range(4)),
            "end effector (mm)",
        ),
        strict=True,
    )
)
MISMATCH_EXAMPLES = 20
MAX_ACCURACY_POSES = 20_000_000
"""Largest sweep of :func:`run_accuracy`: the errors of every compared pose are kept (about
165 bytes each at the summary, measured), about 2.2 GB for 20 million joint-space samples,
65 % of them compared; a grid of that size compares far fewer (the default grid: 10 %)."""


def reference_match_np(joint: int, degrees: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """:func:`reference_match` on an array of float angles (degrees; mm for q5)."""
    cal = CALIBRATION[joint]
    value = degrees * (1 if joint == 5 else CENTI)
    high = value >= cal.neutral_value
    end_value = np.where(high, cal.high_value, cal.low_value)
    end_match = np.where(high, cal.high_match, cal.low_match)
    slope = (end_match - cal.neutral_match) / (end_value - cal.neutral_value)
    line: npt.NDArray[np.float64] = cal.neutral_match + (value - cal.neutral_value) * slope
    return line


def pose_errors(
    vk: VectorKinematics,
    poses: npt.NDArray[np.int32],
    q: npt.NDArray[np.int32],
    ref: npt.NDArray[np.float64],
) -> npt.NDArray[np.float64]:
    """The ERRORS of reachable poses (n, len(ERRORS)): port joints ``q`` (centidegrees)
    against the float64 ``ref`` joints (degrees) for q0..q3, in degrees and in match counts
    (the port's against the ideal Table 5 line at the float64 angle); the end effector:
    Euclidean distance (mm) from the target to the float64 forward kinematics of the
    port's joints (where the arm really goes)."""
    deg = q / CENTI
    out = np.empty((len(q), len(ERRORS)))
    out[:, 0:4] = np.abs(deg[:, :4] - ref[:, :4])
    matches = vk.matches(q)
    for j in range(4):
        out[:, 4 + j] = np.abs(matches[:, j] - reference_match_np(j, ref[:, j]))
    out[:, 8] = np.linalg.norm(forward_np(deg)[:, :3] - poses[:, :3], axis=1)
    return out


def _text(code: int) -> str:
    return REASON_TEXT[code]


@dataclass
class AccuracySweep:
    """Accumulates a sweep chunk by chunk: class and reason counts, mismatches (the port
    and the float64 reference disagree on reachability or its reason), the errors of the
    compared poses, and the x-z maps of a grid. Sweeps of consecutive pieces of a source
    fold into one (:meth:`merge`) as if one sweep had added every chunk."""

    maps: XZMaps | None = None
    classes: npt.NDArray[np.int64] = field(default_factory=lambda: np.zeros(len(CLASSES), np.int64))
    port_reasons: npt.NDArray[np.int64] = field(
        default_factory=lambda: np.zeros(len(REASON_TEXT), np.int64)
    )
    mismatch_count: int = 0
    mismatches: list[tuple[int, str, str]] = field(default_factory=list)
    comparable: ErrorCollector = field(default_factory=lambda: ErrorCollector(ERRORS))
    limit: ErrorCollector = field(default_factory=lambda: ErrorCollector(ERRORS))

    def add(self, vk: VectorKinematics, start: int, poses: npt.NDArray[np.int32]) -> None:
        """Fold in the poses with flat indices start, start + 1, ... under ``vk`` (previous
        q0 = 0); the user's C, if the configuration has its inverse kinematics, works
        meanwhile."""
        pending = vk.start_inverse(poses, 0)
        ref = inverse_np(poses, 0.0)
        port = pending()
        cls = classify_np(ref)
        self.classes += np.bincount(cls, minlength=len(CLASSES))
        self.port_reasons += np.bincount(port.reason, minlength=len(REASON_TEXT))
        unreachable = cls == C_UNREACHABLE
        compared = (cls == C_COMPARABLE) | (cls == C_LIMIT)
        mismatch = (unreachable & (port.reason != ref.reason)) | (compared & ~port.reachable)
        self._note_mismatches(start, np.flatnonzero(mismatch), port.reason, ref.reason)
        ok = np.flatnonzero(compared & port.reachable)
        errors = pose_errors(vk, poses[ok], port.q[ok], ref.joints[ok])
        is_comparable = cls[ok] == C_COMPARABLE
        self.comparable.add(start + ok[is_comparable], errors[is_comparable])
        self.limit.add(start + ok[~is_comparable], errors[~is_comparable])
        if self.maps is not None:
            self.maps.add(
                start, cls, port.reason, mismatch, ok[is_comparable], errors[is_comparable]
            )

    def merge(self, later: AccuracySweep) -> None:
        """Fold in the sweep of the poses that follow this one's."""
        self.classes += later.classes
        self.port_reasons += later.port_reasons
        self.mismatch_count += later.mismatch_count
        self.mismatches = (self.mismatches + later.mismatches)[:MISMATCH_EXAMPLES]
        self.comparable.extend(later.comparable)
        self.limit.extend(later.limit)
        if self.maps is not None and later.maps is not None:
            self.maps.merge(later.maps)

    def _note_mismatches(
        self,
        start: int,
        lanes: npt.NDArray[np.intp],
        port: npt.NDArray[np.int8],
        ref: npt.NDArray[np.int8],
    ) -> None:
        self.mismatch_count += len(lanes)
        room = MISMATCH_EXAMPLES - len(self.mismatches)
        for lane in lanes[: max(room, 0)]:
            self.mismatches.append((start + int(lane), _text(ref[lane]), _text(port[lane])))


def sweep_chunk(
    config: KinematicsConfig, with_maps: bool, source: PoseSource, start: int, stop: int
) -> AccuracySweep:
    """The sweep of poses start..stop - 1 of ``source`` under ``config`` (a task of
    :func:`run_accuracy`; the kinematics stay open in the worker for its next chunk)."""
    vk = resources.cached(("kinematics", config), lambda: VectorKinematics(config))
    maps = XZMaps(source, (start, stop)) if with_maps and isinstance(source, Grid) else None
    sweep = AccuracySweep(maps)
    sweep.add(vk, start, source.poses(start, stop))
    return sweep


@dataclass(frozen=True)
class AccuracyReport:
    """The result of :func:`run_accuracy`; :meth:`to_json` and :meth:`format` render it."""

    config: KinematicsConfig
    source: PoseSource
    classes: dict[str, int]
    port_reasons: dict[str, int]
    mismatch_count: int
    mismatches: tuple[tuple[int, str, str], ...]
    comparable: dict[str, ErrorStats]
    limit: dict[str, ErrorStats]

    def pose(self, flat: int) -> list[int]:
        """The pose (XYZABG list) of a flat index of the source."""
        return [int(v) for v in self.source.poses(flat, flat + 1)[0]]

    def to_json(self) -> dict[str, Any]:
        """The JSON report (docs/fixed-point.md, "al5d-fw accuracy")."""
        return {
            "report": "al5d-fw accuracy",
            "format": REPORT_FORMAT,
            "config": self.config.spec(),
            "source": self.source.describe(),
            "poses": self.source.size,
            "exclusions": {"reach_mm": REACH_EXCLUSION_MM, "joint_deg": JOINT_EXCLUSION_DEG},
            "classes": self.classes,
            "port_reasons": self.port_reasons,
            "mismatches": {
                "count": self.mismatch_count,
                "examples": [
                    {"pose": self.pose(i), "reference": want, "port": got}
                    for i, want, got in self.mismatches
                ],
            },
            "comparable": {k: v.to_json(self.pose) for k, v in self.comparable.items()},
            "closed_form_limit": {k: v.to_json(self.pose) for k, v in self.limit.items()},
        }

    def format(self) -> str:
        """The human summary printed by ``al5d-fw accuracy``."""
        lines = [
            f"accuracy of {self.config.spec()} on {self.source.describe()}: "
            f"{self.source.size} poses",
            "classes: " + ", ".join(f"{k} {v}" for k, v in self.classes.items()),
            "port: " + ", ".join(f"{k} {v}" for k, v in self.port_reasons.items() if v),
            f"mismatches (port vs float64 reference, reachability or reason): "
            f"{self.mismatch_count}",
        ]
        lines += [
            f"  {self.pose(i)}: reference {want}, port {got}" for i, want, got in self.mismatches
        ]
        for title, stats in (("comparable", self.comparable), ("closed-form limit", self.limit)):
            lines += _stats_table(title, stats, self.pose)
        return "\n".join(lines) + "\n"


REPORT_FORMAT = 1
"""Version of the JSON report's layout."""


def _stats_table(title: str, stats: dict[str, ErrorStats], pose_of: Any) -> list[str]:
    count = next(iter(stats.values())).count
    heads = ["max", "p50", "p90", "p99", "p99.9", "mean"]
    lines = [
        f"{title} poses ({count}):".ljust(30) + "".join(h.rjust(9) for h in heads) + "  worst at"
    ]
    for name, st in stats.items():
        cells = [st.maximum, *(v for _, v in st.percentiles), st.mean]
        worst = str(pose_of(st.worst[0][0])) if st.worst else "-"
        lines.append(
            f"  {ERROR_LABELS[name]}".ljust(30) + "".join(f"{c:9.4f}" for c in cells) + f"  {worst}"
        )
    return lines


def run_accuracy(
    source: PoseSource,
    config: KinematicsConfig = DEFAULT_CONFIG,
    with_maps: bool = False,
    progress: bool = True,
    parallel: Parallel | Backend = SERIAL,
) -> tuple[AccuracyReport, XZMaps | None]:
    """Sweep ``source`` under ``config``; the report, and the x-z maps if ``with_maps``
    (a :class:`~al5d_fw.analysis.sweep.Grid` source only). The chunks run as ``parallel``
    says (al5d_fw.parallel; the same report whatever it is). ValueError before the sweep if
    the source has more than MAX_ACCURACY_POSES poses or the maps too many cells."""
    if source.size > MAX_ACCURACY_POSES:
        raise ValueError(
            f"{source.describe()} has {source.size} poses; accuracy takes at most "
            f"{MAX_ACCURACY_POSES} (docs/fixed-point.md)"
        )
    maps = None
    if with_maps:
        if not isinstance(source, Grid):
            raise ValueError("maps need a grid source (--grid), not --random")
        maps = XZMaps(source)
    sweep = AccuracySweep(maps)
    tasks = chunk_tasks(source, sweep_chunk, (config, with_maps))
    for part in run_tasks(tasks, parallel, desc="accuracy", unit="pose", progress=progress):
        sweep.merge(part)
    report = AccuracyReport(
        config=config,
        source=source,
        classes={name: int(n) for name, n in zip(CLASSES, sweep.classes, strict=True)},
        port_reasons={
            name: int(n) for name, n in zip(REASON_TEXT, sweep.port_reasons, strict=True)
        },
        mismatch_count=sweep.mismatch_count,
        mismatches=tuple(sweep.mismatches),
        comparable=sweep.comparable.summaries(),
        limit=sweep.limit.summaries(),
    )
    return report, maps


def run(args: argparse.Namespace) -> int:
    """``al5d-fw accuracy`` (options: al5d_fw.analysis.options): exit 0, 1 if the port and
    the reference disagree on any pose's reachability, 2 on bad arguments or files."""
    try:
        config = math_from_args(args, DEFAULT_CONFIG)
        config = with_profile(config, args.fixmath_profile, args.atan_profile)
        source = source_from_options(args.grid, args.random, args.seed)
        _check_outputs(args)
        parallel = parallel_from_args(args)
        report, maps = run_accuracy(
            source, config, args.maps is not None, not args.no_progress, parallel
        )
        sys.stdout.write(report.format())
        if args.out_json is not None:
            write_json(args.out_json, report.to_json())
        if maps is not None:
            for path in maps.render(args.maps, config.spec()):
                print(f"wrote {path}")
    except (ValueError, OSError) as error:
        print(f"al5d-fw accuracy: {error}", file=sys.stderr)
        return 2
    except MemoryError:
        print("al5d-fw accuracy: out of memory: use a smaller --grid or --random", file=sys.stderr)
        return 2
    return 1 if report.mismatch_count else 0


def _check_outputs(args: argparse.Namespace) -> None:
    """What would fail after the sweep, checked before it: matplotlib for ``--maps`` and
    the output paths (ValueError)."""
    if args.maps is not None:
        require_matplotlib()
        check_output_dir(args.maps, "--maps")
    if args.out_json is not None:
        check_output_file(args.out_json, "--out-json")


def main(argv: list[str] | None = None) -> int:
    """``python -m al5d_fw.analysis.accuracy``: the same as ``al5d-fw accuracy``."""
    parser = argparse.ArgumentParser(prog="al5d-fw accuracy", description=__doc__.splitlines()[0])
    add_accuracy_arguments(parser)
    return run(parser.parse_args(argv))


if __name__ == "__main__":
    raise SystemExit(main())
