"""Task states, timer callbacks and the heap in the kernel's trace (what a timeline needs).

A ``state`` event comes whenever a task that is not running changes list: woken, readied,
blocked (at its switch out), suspended or deleted; the running state is the ``switch``.
``timer`` / ``timer_exit`` bracket a timer callback, ``heap`` follows each pvPortMalloc and
vPortFree. Each test runs fast-forwarded and stepped and compares.
"""

from __future__ import annotations

import itertools

from rtos_helpers import in_both_modes, traced_kernel

from al5d_fw.rtos.calls import TaskBody
from al5d_fw.rtos.config import PORT_MAX_DELAY, FreeRTOSConfig
from al5d_fw.rtos.tcb import TaskState
from al5d_fw.rtos.timers import Timer
from al5d_fw.rtos.trace import TraceEvent

TICK = FreeRTOSConfig().cycles_per_tick


def _states(events: list[TraceEvent], subject: str) -> list[tuple[int, str, object, object]]:
    return [
        (e.cycle, str(e.data["state"]), e.data["on"], e.data["wake_tick"])
        for e in events
        if e.kind == "state" and e.data["subject"] == subject
    ]


def test_blocking_waking_delaying_suspending_and_deleting_are_state_events() -> None:
    def run_once(fast_forward: bool) -> list[TraceEvent]:
        kernel, events = traced_kernel(fast_forward)
        queue = kernel.queue_create(1, 2, "q", item_format="<H")
        assert queue is not None

        def consumer() -> TaskBody:
            yield queue.receive(PORT_MAX_DELAY)
            yield kernel.delay(3)
            yield kernel.task_suspend()

        def killer() -> TaskBody:
            yield kernel.delay(10)
            yield kernel.task_delete(consumer_tcb)
            yield kernel.task_suspend()

        consumer_tcb = kernel.create_task(consumer, "C", 128, 2)
        kernel.create_task(killer, "K", 128, 1)
        kernel.schedule_interrupt(TICK + 5, lambda: queue.send_from_isr((7,))[1])
        kernel.start_scheduler()
        kernel.run_until(12 * TICK)
        return events

    events = in_both_modes(run_once)
    assert _states(events, "C") == [
        (0, "blocked", "q.xTasksWaitingToReceive", None),
        (TICK + 5, "ready", None, None),
        (TICK + 5, "blocked", None, 4),
        (4 * TICK, "ready", None, None),
        (4 * TICK, "suspended", None, None),
        (10 * TICK, "deleted", None, None),
    ]
    assert _states(events, "K")[:2] == [(0, "ready", None, None), (0, "blocked", None, 10)]
    assert [e.data["victim"] for e in events if e.kind == "deleted"] == ["C"]


def test_the_state_before_a_switch_event_names_the_task_switched_out() -> None:
    def run_once(fast_forward: bool) -> list[tuple[str, str]]:
        kernel, events = traced_kernel(fast_forward)

        def sleeper() -> TaskBody:
            while True:
                yield kernel.delay(2)

        kernel.create_task(sleeper, "S", 128, 1)
        kernel.start_scheduler()
        kernel.run_until(7 * TICK)
        pairs = []
        for before, after in itertools.pairwise(events):
            if after.kind == "switch" and after.data["from"] == "S":
                pairs.append((before.kind, str(before.data.get("subject"))))
        return pairs

    pairs = in_both_modes(run_once)
    assert pairs and all(pair == ("state", "S") for pair in pairs)


def test_timer_callbacks_are_bracketed_and_take_their_compute_time() -> None:
    def run_once(fast_forward: bool) -> list[tuple[str, int, object]]:
        kernel, events = traced_kernel(fast_forward)

        def callback(_timer: Timer) -> TaskBody:
            yield kernel.compute(1234)

        timer = kernel.timer_create("T", 5, True, callback)
        assert timer is not None
        kernel.run_call(kernel.timers.start(timer, 0))
        kernel.start_scheduler()
        kernel.run_until(11 * TICK)
        return [(e.kind, e.cycle, e.data["name"]) for e in events if e.kind.startswith("timer")]

    assert in_both_modes(run_once) == [
        ("timer", 5 * TICK, "T"),
        ("timer_exit", 5 * TICK + 1234, "T"),
        ("timer", 10 * TICK, "T"),
        ("timer_exit", 10 * TICK + 1234, "T"),
    ]


def test_heap_events_follow_every_allocation_and_free() -> None:
    def run_once(fast_forward: bool) -> tuple[list[object], int]:
        kernel, events = traced_kernel(fast_forward)
        texts: list[str] = []

        def lister() -> TaskBody:
            texts.append((yield kernel.task_list()))
            yield kernel.task_suspend()

        kernel.create_task(lister, "L", 128, 1)
        kernel.start_scheduler()
        kernel.run_until(2 * TICK)
        return [e.data["free_heap"] for e in events if e.kind == "heap"], kernel.free_heap_size()

    free, final = in_both_modes(run_once)
    assert free[-1] == final and free[-2] < final  # vTaskList's buffer, then its free
    assert all(later < earlier for earlier, later in itertools.pairwise(free[:-1]))


def test_task_table_reads_every_task_without_moving_a_cursor() -> None:
    kernel, _events = traced_kernel(True)

    def spinner() -> TaskBody:
        while True:
            yield kernel.compute(50_000)

    kernel.create_task(spinner, "A", 128, 1)
    kernel.create_task(spinner, "B", 128, 1)
    kernel.start_scheduler()
    kernel.run_until(3 * TICK + 10)
    cursors = [ready.index for ready in kernel.ready_lists]
    table = [(tcb.name, state) for tcb, state in kernel.task_table()]
    assert [ready.index for ready in kernel.ready_lists] == cursors
    assert table == [
        ("A", kernel.task_state(kernel.task_table()[0][0])),
        ("B", kernel.task_state(kernel.task_table()[1][0])),
        ("IDLE", TaskState.READY),
        ("Tmr Svc", TaskState.BLOCKED),
    ]
    assert sorted(state.value for _name, state in table[:2]) == ["ready", "running"]
