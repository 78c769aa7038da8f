"""Observability: switches, ticks, object operations with results and ISRs reach the sink.

Both tests run fast-forwarded and stepped (:func:`in_both_modes`) and compare the results.
"""

from __future__ import annotations

from rtos_helpers import in_both_modes, traced_kernel

from al5d_fw.rtos.calls import TaskBody
from al5d_fw.rtos.config import PORT_MAX_DELAY, FreeRTOSConfig
from al5d_fw.rtos.kernel import Kernel
from al5d_fw.rtos.trace import TraceEvent

TICK = FreeRTOSConfig().cycles_per_tick


def test_sink_sees_creations_operations_isrs_switches_and_ticks() -> None:
    def run_once(fast_forward: bool) -> list[TraceEvent]:
        kernel, events = traced_kernel(fast_forward)
        queue = kernel.queue_create(1, 2, "q", item_format="<H")
        assert queue is not None

        def consumer() -> TaskBody:
            while True:
                yield queue.receive(PORT_MAX_DELAY)

        def uart_isr() -> bool:
            _ret, woken = queue.send_from_isr((513,))
            return woken

        kernel.create_task(consumer, "C", 128, 2)
        kernel.schedule_interrupt(TICK + 5, uart_isr)
        kernel.start_scheduler()
        kernel.run_until(2 * TICK)
        return events

    events = in_both_modes(run_once)
    summary = [(e.kind, e.data["name"]) for e in events if e.kind == "create"]
    assert summary == [
        ("create", "q"),
        ("create", "C"),
        ("create", "IDLE"),
        ("create", "Tmr Svc"),
    ]
    ops = [(e.cycle, e.task, e.data["call"], e.data["result"]) for e in events if e.kind == "op"]
    assert ops == [
        (TICK + 5, "IDLE", "xQueueSendToBackFromISR", (1, True)),
        (TICK + 5, "C", "xQueueReceive", (1, (513,))),
    ]
    isr = [(e.kind, e.cycle) for e in events if e.kind.startswith("isr")]
    assert isr == [("isr", TICK + 5), ("isr_exit", TICK + 5)]
    assert [e.cycle for e in events if e.kind == "tick"] == [TICK]


def test_an_untraced_kernel_builds_no_events() -> None:
    def run_once(fast_forward: bool) -> tuple[object, int, int, int]:
        kernel = Kernel(FreeRTOSConfig(), fast_forward=fast_forward)
        kernel.start_scheduler()
        kernel.run_until(50 * TICK)
        return kernel.trace, kernel.tick_count, kernel.context_switches, kernel.clock.now

    trace, tick_count, context_switches, now = in_both_modes(run_once)
    assert trace is None
    assert (tick_count, now) == (49, 50 * TICK)
    assert context_switches == 3  # Tmr Svc -> IDLE at 0, IDLE -> Tmr Svc -> IDLE at tick 1
