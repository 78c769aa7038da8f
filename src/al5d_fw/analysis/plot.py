"""Plot a trace: servo pulse widths over time and the end-effector path (docs/viewing.md).

The joint angles are recovered from the effective match values by inverting the servo
calibration (:func:`al5d_fw.analysis.servo.match_to_joint`, REFERENCE.md 2, Table 5), and the
path is the float64 reference forward kinematics
(:func:`al5d_fw.analysis.reference.forward`) of those angles. matplotlib (the ``plot``
extra) is imported only by :func:`plot_trace`, with the Agg canvas (no display needed).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from al5d_fw.analysis.reference import forward
from al5d_fw.analysis.servo import joints_from_matches
from al5d_fw.errors import Al5dError
from al5d_fw.firmware.pwm import COUNTS_PER_US
from al5d_fw.mcu.clocking import CCLK_HZ
from al5d_fw.output_file import OutputFile
from al5d_fw.trace.convert import check_output
from al5d_fw.trace.events import TraceEvent
from al5d_fw.trace.format import TraceReader

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

JOINT_NAMES = ("q0 base", "q1 shoulder", "q2 elbow", "q3 wrist", "q4 wrist rotation", "q5 grip")
"""Joint n is driven by PWM channel n + 1."""
FIGURE_INCHES = (10.0, 8.0)
FIGURE_DPI = 100


class PlotError(Al5dError, ValueError):
    """A trace with nothing to plot."""


class PlotUnavailableError(Al5dError, RuntimeError):
    """matplotlib is not installed."""


def end_effector(matches: Sequence[int]) -> tuple[float, float, float]:
    """Gripper point (x, y, z) in mm of the arm commanded by MR1..MR6 (PWM counts)."""
    x, y, z, _, _, _ = forward(*joints_from_matches(matches))
    return (x, y, z)


@dataclass
class PwmSeries:
    """The effective MR1..MR6 of a trace each time they change (after all the events of
    that cycle) and the output enables; ``end`` is the last event's cycle."""

    cycles: list[int] = field(default_factory=list)
    matches: list[tuple[int, ...]] = field(default_factory=list)
    enables: list[tuple[int, int]] = field(default_factory=list)
    """(cycle, PCR mask: bit n = channel n)"""
    end: int = 0

    def disabled_spans(self) -> list[tuple[int, int]]:
        """(from, to) cycles during which no servo output is enabled."""
        spans: list[tuple[int, int]] = []
        since: int | None = 0
        for cycle, mask in self.enables:
            if mask and since is not None:
                spans.append((since, cycle))
                since = None
            elif not mask and since is None:
                since = cycle
        if since is not None:
            spans.append((since, self.end))
        return [(a, b) for a, b in spans if b > a]

    def path(self) -> list[tuple[float, float, float]]:
        """End-effector points (mm) of every commanded set of values with no channel at 0."""
        return [end_effector(values) for values in self.matches if all(values)]


def read_series(trace: Path | str) -> PwmSeries:
    """The PWM history of a trace file, streaming (memory grows with the changes only).

    Raises TraceFormatError for a bad trace and PlotError for a malformed pwm event."""
    series = PwmSeries()
    values = [0] * 6
    with TraceReader(trace) as reader:
        for event in reader:
            series.end = event.cycle
            if event.kind == "pwm_enable":
                series.enables.append((event.cycle, _integer(reader.path, event, "mask")))
            elif event.kind == "pwm":
                channel = _integer(reader.path, event, "ch")
                if 1 <= channel <= 6:
                    values[channel - 1] = _integer(reader.path, event, "value")
                    _record(series, event.cycle, tuple(values))
    return series


def _integer(path: Path, event: TraceEvent, name: str) -> int:
    """Field ``name`` of ``event`` as an integer (decimal or 0x hex); PlotError if malformed."""
    try:
        return event.integer(name)
    except ValueError:
        raise PlotError(
            f"{path}: {event.kind} event at cycle {event.cycle}: bad or missing {name}"
        ) from None


def _record(series: PwmSeries, cycle: int, values: tuple[int, ...]) -> None:
    """Append (or, within the same cycle, replace) the values in effect at ``cycle``."""
    if series.cycles and series.cycles[-1] == cycle:
        series.matches[-1] = values
    else:
        series.cycles.append(cycle)
        series.matches.append(values)


@dataclass(frozen=True)
class PlotSummary:
    """What :func:`plot_trace` drew: value changes, path points, image size (pixels)."""

    changes: int
    path_points: int
    size: tuple[int, int]


def _import_matplotlib() -> None:
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        raise PlotUnavailableError("matplotlib is not installed: install al5d-fw[plot]") from None


def _widths_panel(ax: Axes, series: PwmSeries) -> None:
    """Pulse width (us) per joint over time (s), disabled outputs shaded."""
    times = [cycle / CCLK_HZ for cycle in series.cycles]
    times.append(series.end / CCLK_HZ)
    for joint, name in enumerate(JOINT_NAMES):
        widths = [values[joint] / COUNTS_PER_US for values in series.matches]
        ax.plot(times, [*widths, widths[-1]], drawstyle="steps-post", label=name)
    for start, stop in series.disabled_spans():
        ax.axvspan(start / CCLK_HZ, stop / CCLK_HZ, color="0.9", zorder=0)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("pulse width (us)")
    ax.set_title("servo pulse widths (grey: outputs disabled)")
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small")


def _path_panel(ax: Axes, points: list[tuple[float, float, float]], axes: tuple[int, int]) -> None:
    """The end-effector path projected on two of x, y, z (mm), start and end marked."""
    names = "xyz"
    first, second = axes
    us = [point[first] for point in points]
    vs = [point[second] for point in points]
    ax.plot(us, vs, color="tab:blue", linewidth=1)
    ax.plot(us[-1:], vs[-1:], "s", color="tab:red", label="end")
    ax.plot(us[:1], vs[:1], "o", color="tab:green", markersize=11, fillstyle="none", label="start")
    ax.set_xlabel(f"{names[first]} (mm)")
    ax.set_ylabel(f"{names[second]} (mm)")
    ax.set_title(f"end effector {names[first]}-{names[second]}")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(loc="best", fontsize="small")


def _figure(series: PwmSeries, points: list[tuple[float, float, float]], title: str) -> Figure:
    from matplotlib.figure import Figure

    figure = Figure(figsize=FIGURE_INCHES, dpi=FIGURE_DPI, layout="constrained")
    grid = figure.add_gridspec(2, 2, height_ratios=(1, 1.2))
    _widths_panel(figure.add_subplot(grid[0, :]), series)
    _path_panel(figure.add_subplot(grid[1, 0]), points, (0, 2))
    _path_panel(figure.add_subplot(grid[1, 1]), points, (0, 1))
    figure.suptitle(title)
    return figure


def plot_trace(trace: Path | str, out: Path | str) -> PlotSummary:
    """Draw the PNG ``out`` of the trace file ``trace`` (written beside ``out``, then renamed).

    Raises PlotUnavailableError without matplotlib, TraceFormatError or PlotError for a bad
    trace or one without servo values, OSError for files."""
    _import_matplotlib()
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    trace, out = Path(trace), Path(out)
    with TraceReader(trace) as reader:
        title = f"{reader.header.scenario} (fixmath {reader.header.fixmath})"
    check_output(trace, out)
    series = read_series(trace)
    points = series.path()
    if not points:
        raise PlotError(f"{trace}: no servo match values to plot (no pwm events for MR1..MR6)")
    figure = _figure(series, points, title)
    canvas = FigureCanvasAgg(figure)
    with OutputFile(out) as output:
        stream = output.open("wb")
        figure.savefig(stream, format="png", metadata={"Software": "al5d-fw plot"})
    width, height = canvas.get_width_height()
    return PlotSummary(len(series.cycles), len(points), (width, height))
