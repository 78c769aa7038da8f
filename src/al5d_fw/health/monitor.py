"""The health monitors: how the firmware uses its CPU, queues, timers, heap and line.

:class:`HealthMonitor` is the kernel's observer (:mod:`al5d_fw.rtos.observer`: the places
of FreeRTOS's trace macros) plus two board hooks (UART3 RX overruns, LOGGER replies). It
only looks: no virtual time, nothing the firmware sees. It keeps, over all boots of a board:

- per task: CPU cycles as the running task (vTaskGetRunTimeStats' counter at 100 MHz), the
  longest stretch Ready but not Running (starvation) and when it began, the stack
  high-water mark (words, from the stack profile);
- per software timer: callbacks run, run late (ticks after their expiry), and skipped (a
  take of a mutex with no block time failed in the callback: the period's work is lost);
- per queue: items dropped (a send that found the queue full), UART3 RX overruns;
- LOGGER messages, and the most within one second;
- the least free heap ever (bytes).

A limit crossed (:class:`~al5d_fw.health.limits.Limits`) is a :class:`Crossing`, reported
once per monitor and subject to every listener (the trace's ``health`` line) at the first
event at or after it; the crossing's own cycle is exact.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable

from al5d_fw.health.limits import (
    DEFAULT_LIMITS,
    HEAP,
    LOGGER_FLOOD,
    OVERRUN,
    QUEUE_DROP,
    STACK,
    STARVATION,
    TIMER_MISS,
    Limits,
    format_ms,
)
from al5d_fw.health.report import Crossing, HealthReport, TaskFigures, TimerFigures
from al5d_fw.mcu.clocking import CYCLES_PER_MS
from al5d_fw.rtos.observer import NEVER
from al5d_fw.rtos.tcb import TCB
from al5d_fw.rtos.timers import TIMER_SERVICE_NAME

SECOND = 1000 * CYCLES_PER_MS
"""The LOGGER rate's window, CPU cycles."""


class TaskHealth:
    """One task's figures (by name: a task keeps them across board resets); cycles."""

    __slots__ = (
        "longest_ready",
        "longest_ready_start",
        "name",
        "priority",
        "ready_since",
        "run_cycles",
        "stack_high_water",
    )

    def __init__(self, name: str, priority: int, stack_high_water: int) -> None:
        self.name = name
        self.priority = priority
        self.stack_high_water = stack_high_water
        self.run_cycles = 0
        self.ready_since: int | None = None
        self.longest_ready = 0
        self.longest_ready_start = 0


class TimerHealth:
    """One software timer's callbacks: run, late, skipped; ``period`` in ticks."""

    __slots__ = ("expired", "late", "name", "period", "skipped")

    def __init__(self, name: str, period: int) -> None:
        self.name = name
        self.period = period
        self.expired = 0
        self.late = 0
        self.skipped = 0


CrossingListener = Callable[[Crossing], None]


def _count(count: int, noun: str) -> str:
    """``1 item``, ``2 items``."""
    return f"{count} {noun}" if count == 1 else f"{count} {noun}s"


class HealthMonitor:
    """The monitors of one board, always on; ``limits`` decide what counts as crossed."""

    def __init__(self, limits: Limits = DEFAULT_LIMITS) -> None:
        self.limits = limits
        self.due = NEVER
        self.listeners: list[CrossingListener] = []
        self.crossings: list[Crossing] = []
        self._crossed: set[tuple[str, str]] = set()
        self.tasks: dict[str, TaskHealth] = {}
        self._booted: list[TaskHealth] = []
        """The records of this boot's tasks, in creation order (each TCB.monitor is one)."""
        self._starvation = limits.starvation
        self._running: TaskHealth | None = None
        self._switched_in_at = 0
        self.started_at: int | None = None
        self.timers: dict[str, TimerHealth] = {}
        self._expired_timer: TimerHealth | None = None
        self.queue_drops: dict[str, int] = {}
        self.overruns = 0
        self.loggers = 0
        self._logger_window: deque[int] = deque()
        self.logger_peak = 0
        self.logger_peak_at = 0
        self.min_free_heap: int | None = None

    # ------------------------------------------------------------ crossings

    def _cross(self, monitor: str, subject: str, cycle: int, text: str) -> None:
        key = (monitor, subject)
        if key in self._crossed:
            return
        self._crossed.add(key)
        crossing = Crossing(monitor, subject, cycle, self.limits.describe(monitor), text)
        self.crossings.append(crossing)
        for listener in self.listeners:
            listener(crossing)

    # ------------------------------------------------------------ tasks

    def task_created(self, tcb: TCB, now: int) -> None:
        """A task exists: its figures (those of its name, after a reset)."""
        task = self.tasks.get(tcb.name)
        if task is None:
            task = TaskHealth(tcb.name, tcb.priority, tcb.stack_high_water)
            self.tasks[tcb.name] = task
        self._booted.append(task)
        tcb.monitor = task
        limit = self.limits.stack
        if limit is not None and tcb.stack_high_water < limit:
            text = f"stack high-water mark {tcb.stack_high_water} words"
            self._cross(STACK, f"task {tcb.name}", now, text)

    def scheduler_started(self, running: TCB, now: int) -> None:
        """The first task runs; every other task is ready from now."""
        if self.started_at is None:
            self.started_at = now
        task: TaskHealth = running.monitor
        for other in self._booted:
            if other is not task and other.ready_since is None:
                self._ready(other, now)
        self._end_ready(task, now)
        self._running = task
        self._switched_in_at = now

    def kernel_stopped(self, now: int) -> None:
        """The board resets: the running task's time and every ready stretch end now."""
        running = self._running
        if running is not None:
            running.run_cycles += now - self._switched_in_at
        for task in self._booted:
            self._end_ready(task, now)
        self._booted.clear()
        self._running = None
        self._expired_timer = None

    def task_switched(self, previous: TCB, selected: TCB, still_ready: bool, now: int) -> None:
        """``previous`` stops running (still ready: preempted), ``selected`` runs (the
        hottest hook: records reached through ``TCB.monitor``, :meth:`_ready` written out)."""
        out: TaskHealth = previous.monitor
        out.run_cycles += now - self._switched_in_at
        if still_ready:
            out.ready_since = now
            limit = self._starvation
            if limit is not None and now + limit < self.due:
                self.due = now + limit
        task: TaskHealth = selected.monitor
        if task.ready_since is not None:
            self._end_ready(task, now)
        self._running = task
        self._switched_in_at = now
        self._expired_timer = None

    def moved_to_ready(self, tcb: TCB, now: int) -> None:
        """A task that is not running enters a ready list (already ready: nothing new)."""
        task: TaskHealth = tcb.monitor
        if task.ready_since is None:
            self._ready(task, now)

    def left_ready(self, tcb: TCB, now: int) -> None:
        """A ready task that was not running is suspended or deleted."""
        self._end_ready(tcb.monitor, now)

    def _ready(self, task: TaskHealth, now: int) -> None:
        task.ready_since = now
        limit = self._starvation
        if limit is not None and now + limit < self.due:
            self.due = now + limit

    def _end_ready(self, task: TaskHealth, now: int) -> None:
        since = task.ready_since
        if since is None:
            return
        task.ready_since = None
        stretch = now - since
        if stretch > task.longest_ready:
            task.longest_ready = stretch
            task.longest_ready_start = since
        limit = self._starvation
        if limit is not None and stretch >= limit:
            self._starved(task, since, limit)

    def _starved(self, task: TaskHealth, since: int, limit: int) -> None:
        text = f"Ready without running for {format_ms(limit)} (since {format_ms(since)})"
        self._cross(STARVATION, f"task {task.name}", since + limit, text)

    def check(self, now: int) -> None:
        """Starvation: every task Ready, not Running, for the limit or longer by ``now``."""
        limit = self._starvation
        due = NEVER
        if limit is not None:
            for task in self._booted:
                since = task.ready_since
                if since is None or (STARVATION, f"task {task.name}") in self._crossed:
                    continue
                if since + limit <= now:
                    self._starved(task, since, limit)
                elif since + limit < due:
                    due = since + limit
        self.due = due

    # ------------------------------------------------------------ timers, queues, heap

    def timer_expired(self, timer_name: str, period: int, late_ticks: int, now: int) -> None:
        """The timer service calls a callback, ``late_ticks`` after its expiry."""
        timer = self.timers.get(timer_name)
        if timer is None:
            timer = self.timers[timer_name] = TimerHealth(timer_name, period)
        timer.expired += 1
        self._expired_timer = timer
        if late_ticks:
            timer.late += 1
            self._timer_missed(timer, now, f"callback ran {late_ticks} ticks late")

    def queue_receive_failed(self, queue_name: str, is_mutex: bool, task: TCB, now: int) -> None:
        """A failed take of a mutex in a timer callback: the callback skips its period."""
        timer = self._expired_timer
        if timer is None or not is_mutex or task.name != TIMER_SERVICE_NAME:
            return
        self._expired_timer = None
        timer.skipped += 1
        self._timer_missed(timer, now, f"callback skipped: {queue_name} was held")

    def _timer_missed(self, timer: TimerHealth, now: int, text: str) -> None:
        limit = self.limits.timer_miss
        if limit is not None and timer.late + timer.skipped > limit:
            self._cross(TIMER_MISS, f"timer {timer.name}", now, text)

    def queue_send_failed(self, queue_name: str, now: int) -> None:
        """An item was not sent: the queue was full."""
        count = self.queue_drops.get(queue_name, 0) + 1
        self.queue_drops[queue_name] = count
        limit = self.limits.queue_drop
        if limit is not None and count > limit:
            text = f"{_count(count, 'item')} dropped (sent while the queue was full)"
            self._cross(QUEUE_DROP, f"queue {queue_name}", now, text)

    def heap_allocated(self, free_bytes: int, now: int) -> None:
        """pvPortMalloc returned; ``free_bytes`` are left."""
        if self.min_free_heap is None or free_bytes < self.min_free_heap:
            self.min_free_heap = free_bytes
            limit = self.limits.heap
            if limit is not None and free_bytes < limit:
                self._cross(HEAP, "heap", now, f"{free_bytes} bytes free")

    # ------------------------------------------------------------ board hooks

    def uart_overrun(self, cycle: int) -> None:
        """UART3 lost a received byte: the RX FIFO was full (LSR.OE)."""
        self.overruns += 1
        limit = self.limits.overrun
        if limit is not None and self.overruns > limit:
            text = f"{_count(self.overruns, 'received byte')} lost (RX FIFO full)"
            self._cross(OVERRUN, "UART3", cycle, text)

    def logger_sent(self, cycle: int) -> None:
        """The MCU sent a LOGGER message, complete at ``cycle``."""
        self.loggers += 1
        window = self._logger_window
        window.append(cycle)
        while window[0] <= cycle - SECOND:
            window.popleft()
        count = len(window)
        if count > self.logger_peak:
            self.logger_peak = count
            self.logger_peak_at = cycle
        limit = self.limits.logger_flood
        if limit is not None and count > limit:
            text = f"{_count(count, 'LOGGER message')} within 1 s"
            self._cross(LOGGER_FLOOD, "LOGGER", cycle, text)

    # ------------------------------------------------------------ report

    def report(self, now: int) -> HealthReport:
        """Every figure as of cycle ``now`` (a stretch or run still going counts to now)."""
        started = now if self.started_at is None else self.started_at
        tasks = []
        for task in self.tasks.values():
            cpu = task.run_cycles
            if task is self._running:
                cpu += now - self._switched_in_at
            longest, start = task.longest_ready, task.longest_ready_start
            since = task.ready_since
            if since is not None and now - since > longest:
                longest, start = now - since, since
            tasks.append(
                TaskFigures(
                    task.name,
                    task.priority,
                    cpu,
                    longest,
                    start,
                    task.stack_high_water,
                )
            )
        timers = tuple(
            TimerFigures(timer.name, timer.period, timer.expired, timer.late, timer.skipped)
            for timer in self.timers.values()
        )
        return HealthReport(
            elapsed=now - started,
            tasks=tuple(tasks),
            timers=timers,
            queue_drops=tuple(self.queue_drops.items()),
            uart_overruns=self.overruns,
            loggers=self.loggers,
            logger_peak=self.logger_peak,
            logger_peak_at=self.logger_peak_at,
            min_free_heap=self.min_free_heap,
            crossings=tuple(self.crossings),
        )
