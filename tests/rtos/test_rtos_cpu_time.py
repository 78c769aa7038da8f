"""The CPU-time model: computations in cycles, preempted by ticks and ISRs at their cycle.

Every test runs fast-forwarded and stepped (:func:`in_both_modes`) and compares the traces.
"""

from __future__ import annotations

from rtos_helpers import in_both_modes, traced_kernel

from al5d_fw.rtos.calls import TaskBody
from al5d_fw.rtos.config import PORT_MAX_DELAY, FreeRTOSConfig
from al5d_fw.rtos.trace import TraceEvent

TICK = FreeRTOSConfig().cycles_per_tick


def _tick_cycles(events: list[TraceEvent]) -> list[int]:
    return [e.cycle for e in events if e.kind == "tick"]


def test_computation_ends_at_its_cycle_with_ticks_inside_it() -> None:
    def run_once(fast_forward: bool) -> tuple[list[TraceEvent], list[int]]:
        kernel, events = traced_kernel(fast_forward)
        done: list[int] = []

        def body() -> TaskBody:
            yield kernel.compute(250_000)
            done.append(kernel.clock.now)
            yield kernel.task_suspend(None)

        kernel.create_task(body, "W", 128, 1)
        kernel.start_scheduler()
        kernel.run_until(5 * TICK)
        return events, done

    events, done = in_both_modes(run_once)
    assert done == [250_000]
    assert _tick_cycles(events) == [TICK * n for n in range(1, 5)]


def test_isr_preempts_mid_tick_and_remaining_cycles_resume() -> None:
    def run_once(fast_forward: bool) -> tuple[list[TraceEvent], list[tuple[str, int]]]:
        kernel, events = traced_kernel(fast_forward)
        semaphore = kernel.semaphore_create_binary("s")
        assert semaphore is not None
        marks: list[tuple[str, int]] = []

        def low() -> TaskBody:
            yield kernel.compute(250_000)
            marks.append(("low done", kernel.clock.now))
            yield kernel.task_suspend(None)

        def high() -> TaskBody:
            while True:
                yield semaphore.take(PORT_MAX_DELAY)
                marks.append(("high woke", kernel.clock.now))
                yield kernel.compute(30_000)

        def isr() -> bool:
            marks.append(("isr", kernel.clock.now))
            _ret, woken = semaphore.give_from_isr()
            return woken

        kernel.create_task(low, "LOW", 128, 1)
        kernel.create_task(high, "HIGH", 128, 3)
        kernel.schedule_interrupt(150_000, isr)
        kernel.start_scheduler()
        kernel.run_until(4 * TICK)
        return events, marks

    events, marks = in_both_modes(run_once)
    assert marks == [("isr", 150_000), ("high woke", 150_000), ("low done", 280_000)]
    assert [(e.cycle, e.data["to"]) for e in events if e.kind == "switch"][-3:] == [
        (150_000, "HIGH"),
        (180_000, "LOW"),
        (280_000, "IDLE"),
    ]


def test_isr_without_yield_switches_at_the_next_tick() -> None:
    def run_once(fast_forward: bool) -> list[TraceEvent]:
        kernel, events = traced_kernel(fast_forward)
        queue = kernel.queue_create(4, 1, "q")
        assert queue is not None

        def low() -> TaskBody:
            yield kernel.compute(10 * TICK)

        def high() -> TaskBody:
            while True:
                yield queue.receive(PORT_MAX_DELAY)

        def isr_without_yield() -> bool:
            queue.send_from_isr(b"\x01")
            return False

        kernel.create_task(low, "LOW", 128, 1)
        kernel.create_task(high, "HIGH", 128, 3)
        kernel.schedule_interrupt(2 * TICK + 777, isr_without_yield)
        kernel.start_scheduler()
        kernel.run_until(4 * TICK)
        return events

    events = in_both_modes(run_once)
    assert [(e.cycle, e.data["to"]) for e in events if e.kind == "switch"][-2:] == [
        (3 * TICK, "HIGH"),
        (3 * TICK, "LOW"),
    ]


def test_critical_section_holds_interrupts_until_its_exit() -> None:
    def run_once(fast_forward: bool) -> tuple[list[TraceEvent], list[int]]:
        kernel, events = traced_kernel(fast_forward)
        seen: list[int] = []

        def body() -> TaskBody:
            kernel.enter_critical()
            yield kernel.compute(50_000)
            yield kernel.exit_critical()
            seen.append(-kernel.clock.now)
            yield kernel.compute(10_000)
            yield kernel.task_suspend(None)

        def isr() -> bool:
            seen.append(kernel.clock.now)
            return False

        kernel.create_task(body, "C", 128, 1)
        kernel.schedule_interrupt(20_000, isr)
        kernel.start_scheduler()
        kernel.run_until(TICK // 2 + 20_000)
        return events, seen

    _events, seen = in_both_modes(run_once)
    assert seen == [50_000, -50_000]


def _masked_run(fast_forward: bool, start: int, masked: int) -> tuple[list[TraceEvent], list[int]]:
    """A task computes ``start`` cycles, then ``masked`` cycles in a critical section."""
    kernel, events = traced_kernel(fast_forward)
    marks: list[int] = []

    def body() -> TaskBody:
        yield kernel.compute(start)
        kernel.enter_critical()
        yield kernel.compute(masked)
        yield kernel.exit_critical()
        marks.append(kernel.clock.now)
        yield kernel.compute(2 * TICK)
        marks.append(kernel.clock.now)
        yield kernel.task_suspend(None)

    kernel.create_task(body, "A", 128, 1)
    kernel.start_scheduler()
    kernel.run_until(12 * TICK)
    return events, marks


def test_a_held_back_systick_runs_at_the_exit_and_later_ticks_stay_on_their_period() -> None:
    events, marks = in_both_modes(lambda fast_forward: _masked_run(fast_forward, 550_000, TICK))
    assert _tick_cycles(events) == [
        *(TICK * n for n in range(1, 6)),
        650_000,  # SysTick 6 (due at 600 000) waited for the critical section's exit
        *(TICK * n for n in range(7, 12)),
    ]
    assert marks == [650_000, 850_000]


def test_a_systick_masked_for_more_than_a_period_is_pending_only_once() -> None:
    events, marks = in_both_modes(lambda fast_forward: _masked_run(fast_forward, 50_000, 300_000))
    ticks = _tick_cycles(events)
    assert ticks[:3] == [350_000, 400_000, 500_000]  # 100 000 .. 300 000 made one interrupt
    assert ticks[-1] == 11 * TICK and len(ticks) == 9
    assert marks == [350_000, 550_000]


def test_short_computations_between_interrupts_end_where_stepping_ends_them() -> None:
    """Computations no event preempts end at once when fast-forwarded (Clock
    .compute_undisturbed); an ISR inside one, or due exactly at its end, runs first."""

    def run_once(fast_forward: bool) -> tuple[list[TraceEvent], list[tuple[str, int]]]:
        kernel, events = traced_kernel(fast_forward)
        marks: list[tuple[str, int]] = []

        def body() -> TaskBody:
            for _ in range(30):
                yield kernel.compute(10_000)
                marks.append(("done", kernel.clock.now))
            yield kernel.task_suspend(None)

        def isr() -> bool:
            marks.append(("isr", kernel.clock.now))
            return False

        kernel.create_task(body, "W", 128, 1)
        kernel.schedule_interrupt(45_000, isr)  # inside the fifth computation
        kernel.schedule_interrupt(120_000, isr)  # exactly at the twelfth one's end
        kernel.start_scheduler()
        kernel.run_until(4 * TICK)
        return events, marks

    _events, marks = in_both_modes(run_once)
    done = [cycle for what, cycle in marks if what == "done"]
    assert done == [10_000 * n for n in range(1, 31)]
    assert marks[4:6] == [("isr", 45_000), ("done", 50_000)]
    assert marks[12:14] == [("isr", 120_000), ("done", 120_000)]
