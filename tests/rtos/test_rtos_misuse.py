"""Misuse raises the model's configASSERT naming the task and the call; no corruption."""

from __future__ import annotations

from collections.abc import Callable

import pytest

from al5d_fw.rtos.calls import KernelAssertError, TaskBody, ZeroTimeLoopError
from al5d_fw.rtos.config import PORT_MAX_DELAY, FreeRTOSConfig
from al5d_fw.rtos.kernel import Kernel
from al5d_fw.rtos.queue import Queue

CYCLES_PER_TICK = FreeRTOSConfig().cycles_per_tick


def _kernel(strict: bool = False) -> tuple[Kernel, Queue, Queue]:
    kernel = Kernel(FreeRTOSConfig(), strict=strict)
    queue = kernel.queue_create(2, 1, "q")
    mutex = kernel.mutex_create("m")
    assert queue is not None and mutex is not None
    return kernel, queue, mutex


def _run_task(kernel: Kernel, body: Callable[[], TaskBody], name: str = "T") -> None:
    assert kernel.create_task(body, name, 128, 2) is not None
    assert kernel.start_scheduler()
    kernel.run_until(3 * CYCLES_PER_TICK)


def _states_are_consistent(kernel: Kernel) -> None:
    listed = [tcb.name for tcb, _state in kernel.system_state()]
    assert len(listed) == len(set(listed)) == kernel.current_number_of_tasks


def test_blocking_call_from_an_isr() -> None:
    kernel, queue, _ = _kernel()

    def isr() -> bool:
        queue.send(b"x", 5)
        return False

    def idle_task() -> TaskBody:
        while True:
            yield kernel.delay(10)

    kernel.schedule_interrupt(CYCLES_PER_TICK // 2, isr)
    with pytest.raises(KernelAssertError, match=r"ISR: xQueueSendToBack: blocking"):
        _run_task(kernel, idle_task)
    assert queue.messages_waiting == 0
    _states_are_consistent(kernel)


def test_from_isr_call_from_a_task() -> None:
    kernel, queue, _ = _kernel()

    def body() -> TaskBody:
        queue.send_from_isr(b"x")
        yield kernel.delay(1)

    with pytest.raises(KernelAssertError, match=r"task 'T': xQueueSendToBackFromISR"):
        _run_task(kernel, body)
    _states_are_consistent(kernel)


def test_giving_a_mutex_held_by_another_task_with_a_strict_kernel() -> None:
    kernel, _, mutex = _kernel(strict=True)  # 7.6.0 accepts it: test_kernel_as_built.py

    def holder() -> TaskBody:
        yield mutex.take(0)
        yield kernel.delay(100)

    def thief() -> TaskBody:
        yield kernel.delay(1)
        yield mutex.give()

    kernel.create_task(holder, "HOLDER", 128, 3)
    with pytest.raises(KernelAssertError, match=r"task 'T': xSemaphoreGive: .*held by 'HOLDER'"):
        _run_task(kernel, thief)
    assert mutex.get_mutex_holder() is not None
    assert mutex.get_mutex_holder().name == "HOLDER"  # type: ignore[union-attr]
    _states_are_consistent(kernel)


def test_item_of_the_wrong_size() -> None:
    kernel, queue, _ = _kernel()

    def body() -> TaskBody:
        yield queue.send(b"too long", 0)

    with pytest.raises(KernelAssertError, match=r"task 'T': xQueueSendToBack: item of 8 bytes"):
        _run_task(kernel, body)
    assert queue.messages_waiting == 0


def test_priority_out_of_range() -> None:
    kernel, _, _ = _kernel()
    free = kernel.free_heap_size()
    with pytest.raises(KernelAssertError, match=r"xTaskCreate: priority 10 outside 0\.\.9"):
        kernel.create_task(lambda: iter(()), "BAD", 64, 10)  # type: ignore[arg-type]
    assert kernel.free_heap_size() == free

    def body() -> TaskBody:
        yield kernel.priority_set(None, -1)

    with pytest.raises(KernelAssertError, match=r"task 'T': vTaskPrioritySet: priority -1"):
        _run_task(kernel, body)


def test_task_body_that_returns() -> None:
    kernel, _, _ = _kernel()

    def body() -> TaskBody:
        yield kernel.delay(1)

    with pytest.raises(KernelAssertError, match=r"task 'T'.*prvTaskExitError.*returned"):
        _run_task(kernel, body)
    with pytest.raises(KernelAssertError, match="returned"):
        kernel.run_until(10 * CYCLES_PER_TICK)


def test_task_body_that_yields_something_else() -> None:
    kernel, _, _ = _kernel()

    def body() -> TaskBody:
        yield 42  # type: ignore[misc]

    with pytest.raises(KernelAssertError, match=r"task 'T': yielded 42, which is not a kernel"):
        _run_task(kernel, body)
    _states_are_consistent(kernel)


def test_blocking_call_outside_any_task() -> None:
    kernel, queue, _ = _kernel()
    assert kernel.run_call(queue.send(b"a", 0)) == 1
    assert kernel.run_call(queue.send(b"b", 0)) == 1
    with pytest.raises(KernelAssertError, match="blocks"):
        kernel.run_call(queue.send(b"c", 5))
    assert queue.messages_waiting == 2


@pytest.mark.parametrize(
    ("call", "message"),
    [
        ("receive", r"task 'T': xQueueReceive: xQueueGenericReceive: blocks \(3 ticks\) while"),
        ("send", r"task 'T': xQueueSendToBack: xQueueGenericSend: blocks \(3 ticks\) while"),
        ("take", r"task 'T': xSemaphoreTake: xQueueGenericReceive: blocks \(4294967295 ticks"),
    ],
)
def test_blocking_queue_call_while_the_scheduler_is_suspended_with_a_strict_kernel(
    call: str, message: str
) -> None:
    kernel, queue, mutex = _kernel(strict=True)  # 7.6.0 never returns: test_kernel_as_built.py
    results: list[object] = []

    def body() -> TaskBody:
        yield queue.send(b"a", 0)
        yield queue.send(b"b", 0)  # full now
        yield mutex.take(0)  # held by T now
        kernel.suspend_all()
        results.append((yield queue.receive(0)))  # no block time: allowed
        results.append((yield queue.send(b"c", 0)))
        results.append((yield queue.receive(0)))
        results.append((yield queue.receive(0)))
        if call == "receive":
            yield queue.receive(3)
        elif call == "send":
            yield queue.send(b"d", 0)
            yield queue.send(b"e", 0)  # full again
            yield queue.send(b"f", 3)
        else:
            yield mutex.take(PORT_MAX_DELAY)

    with pytest.raises(KernelAssertError, match=message):
        _run_task(kernel, body)
    assert results == [(1, b"a"), 1, (1, b"b"), (1, b"c")]
    assert not queue.waiting_to_receive.length and not queue.waiting_to_send.length
    assert not mutex.waiting_to_receive.length
    _states_are_consistent(kernel)


def test_suspending_the_idle_task_asserts_when_no_task_is_ready() -> None:
    kernel, _, _ = _kernel()

    def body() -> TaskBody:
        assert kernel.idle_task is not None
        yield kernel.task_suspend(kernel.idle_task)
        yield kernel.delay(1)

    with pytest.raises(KernelAssertError, match=r"vTaskSwitchContext: no task is ready"):
        _run_task(kernel, body)


def test_a_task_that_only_yields_stops_with_a_zero_time_loop_error() -> None:
    kernel, _, _ = _kernel()
    kernel.zero_time_budget = 500

    def body() -> TaskBody:
        yield kernel.delay(2)
        while True:
            yield kernel.task_yield()

    with pytest.raises(
        ZeroTimeLoopError,
        match=r"task 'T': more than 500 kernel calls .* at tick 2 \(cycle 200000\)",
    ):
        _run_task(kernel, body)


def test_the_zero_time_budget_allows_long_bursts_that_end() -> None:
    kernel, _, _ = _kernel()
    ping = kernel.semaphore_create_binary("ping")
    pong = kernel.semaphore_create_binary("pong", available=True)
    assert ping is not None and pong is not None
    finished: list[int] = []

    def player(take: Queue, give: Queue) -> TaskBody:
        for _round in range(20_000):  # 80 000 calls of both players at cycle 0
            yield take.take(PORT_MAX_DELAY)
            yield give.give()
        finished.append(kernel.clock.now)
        yield kernel.task_suspend(None)

    kernel.create_task(lambda: player(ping, pong), "PING", 128, 2)
    kernel.create_task(lambda: player(pong, ping), "PONG", 128, 2)
    kernel.start_scheduler()
    kernel.run_for_ticks(1)
    assert finished == [0, 0]  # both players made all their calls at cycle 0


@pytest.mark.parametrize("ticks", [-2, 2**32])
def test_delay_outside_the_tick_range(ticks: int) -> None:
    kernel, _, _ = _kernel()

    def body() -> TaskBody:
        yield kernel.delay(ticks)

    with pytest.raises(KernelAssertError, match=rf"vTaskDelay: delay {ticks} outside 0\.\.0x"):
        _run_task(kernel, body)


@pytest.mark.parametrize("period", [0, -1, 2**32])
def test_timer_period_must_be_positive_and_32_bit(period: int) -> None:
    kernel, _, _ = _kernel()
    timer = kernel.timer_create("t", 5, True, lambda _t: None)
    assert timer is not None
    with pytest.raises(KernelAssertError, match=rf"xTimerCreate: period {period} ticks"):
        kernel.timer_create("u", period, True, lambda _t: None)

    def body() -> TaskBody:
        yield kernel.timers.change_period(timer, period, 0)

    with pytest.raises(KernelAssertError, match=rf"xTimerChangePeriod: period {period} ticks"):
        _run_task(kernel, body)


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("total_heap_size", -100, "total_heap_size must be 32..2147483647 bytes, not -100"),
        ("total_heap_size", 31, "total_heap_size must be 32..2147483647"),
        ("minimal_stack_words", 0, "minimal_stack_words must be at least 1"),
        ("timer_queue_len", 0, "timer_queue_len must be at least 1"),
        ("timer_task_stack_words", -4, "timer_task_stack_words must be at least 1"),
        ("tick_rate_hz", 0, "tick_rate_hz must be positive"),
    ],
)
def test_configuration_out_of_range(field: str, value: int, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        FreeRTOSConfig(**{field: value})  # type: ignore[arg-type]
