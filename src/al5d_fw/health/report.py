"""What the health monitors report: figures, limits crossed, as text lines and as JSON.

Cycles are CPU cycles at 100 MHz; the text shows them as ms. The JSON keeps integers:
``*_cycles`` in CPU cycles, ``stack_high_water`` in words, heap figures in bytes.
"""

from __future__ import annotations

from collections.abc import Collection
from dataclasses import asdict, dataclass

from al5d_fw.health.limits import MONITORS, format_ms

JSON_VERSION = 1
"""The ``version`` of the JSON document (``run --health-json``)."""


@dataclass(frozen=True)
class Crossing:
    """A limit crossed: ``monitor`` (a name of MONITORS), ``subject`` (``task LEDB``,
    ``queue xSerialReceive``, ``timer SpeedControlTimer``, ``UART3``, ``LOGGER``, ``heap``),
    ``cycle`` when it was crossed, the ``limit`` as text, and what happened."""

    monitor: str
    subject: str
    cycle: int
    limit: str
    text: str

    def line(self) -> str:
        """One line: monitor, subject, what, when, the limit."""
        return (
            f"{self.monitor}: {self.subject}: {self.text} at {format_ms(self.cycle)} "
            f"(limit {self.limit})"
        )

    def fields(self) -> tuple[tuple[str, str], ...]:
        """The ``health`` trace line's fields."""
        return (
            ("monitor", self.monitor),
            ("subject", self.subject),
            ("crossed", str(self.cycle)),
            ("limit", self.limit),
            ("what", self.text),
        )


@dataclass(frozen=True)
class TaskFigures:
    """One task: CPU cycles run, the longest Ready-not-Running stretch (cycles) and its
    start, the stack high-water mark (words)."""

    name: str
    priority: int
    cpu_cycles: int
    longest_ready_cycles: int
    longest_ready_start: int
    stack_high_water: int


@dataclass(frozen=True)
class TimerFigures:
    """One software timer (period in ticks): callbacks run, run late, skipped."""

    name: str
    period: int
    expired: int
    late: int
    skipped: int


@dataclass(frozen=True)
class HealthReport:
    """Every monitor's figures over ``elapsed`` cycles since the scheduler first started."""

    elapsed: int
    tasks: tuple[TaskFigures, ...]
    timers: tuple[TimerFigures, ...]
    queue_drops: tuple[tuple[str, int], ...]
    uart_overruns: int
    loggers: int
    logger_peak: int
    logger_peak_at: int
    min_free_heap: int | None

    crossings: tuple[Crossing, ...]

    def failures(self, fail_on: Collection[str]) -> list[Crossing]:
        """The crossings of the monitors in ``fail_on``, in time order."""
        return [crossing for crossing in self.crossings if crossing.monitor in fail_on]

    def task(self, name: str) -> TaskFigures:
        """The figures of task ``name`` (KeyError if no such task ran)."""
        for task in self.tasks:
            if task.name == name:
                return task
        raise KeyError(name)

    def lines(self) -> list[str]:
        """The report as text: a task table, then timers, queues, line, heap, crossings."""
        out = [f"health over {format_ms(self.elapsed)}:"]
        out.append(f"  {'task':<8} {'prio':>4} {'cpu':>7} {'longest ready':>15} {'stack':>6}")
        for task in self.tasks:
            share = 100 * task.cpu_cycles / self.elapsed if self.elapsed else 0.0
            out.append(
                f"  {task.name:<8} {task.priority:>4} {share:>6.1f}% "
                f"{format_ms(task.longest_ready_cycles):>15} {task.stack_high_water:>6}"
            )
        for timer in self.timers:
            out.append(
                f"  timer {timer.name} ({timer.period} ticks): {timer.expired} runs, "
                f"{timer.late} late, {timer.skipped} skipped"
            )
        drops = ", ".join(f"{name} {count}" for name, count in self.queue_drops) or "none"
        out.append(f"  queue items dropped: {drops}; UART3 RX overruns: {self.uart_overruns}")
        out.append(f"  LOGGER: {self.loggers} messages, at most {self.logger_peak} within 1 s")
        heap = "none allocated" if self.min_free_heap is None else f"{self.min_free_heap} bytes"
        out.append(f"  least free heap: {heap}")
        if not self.crossings:
            out.append("  limits crossed: none")
        else:
            out.append(f"  limits crossed: {len(self.crossings)}")
            out.extend(f"    {crossing.line()}" for crossing in self.crossings)
        return out

    def to_json(self, fail_on: Collection[str] = ()) -> dict[str, object]:
        """The report as a JSON-ready dict; ``failed``: the crossings of ``fail_on``."""
        return {
            "version": JSON_VERSION,
            "elapsed_cycles": self.elapsed,
            "tasks": [asdict(task) for task in self.tasks],
            "timers": [asdict(timer) for timer in self.timers],
            "queue_drops": dict(self.queue_drops),
            "uart_overruns": self.uart_overruns,
            "logger": {
                "messages": self.loggers,
                "peak_per_second": self.logger_peak,
                "peak_cycle": self.logger_peak_at,
            },
            "min_free_heap": self.min_free_heap,
            "fail_on": [monitor for monitor in MONITORS if monitor in fail_on],
            "crossings": [asdict(crossing) for crossing in self.crossings],
            "failed": [asdict(crossing) for crossing in self.failures(fail_on)],
        }
