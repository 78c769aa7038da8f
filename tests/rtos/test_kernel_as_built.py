"""Issue 15, item 3c: the kernel does what V7.6.0 does where it checks nothing; only a strict
kernel (``Kernel(strict=True)``, ``Board(strict_kernel=True)``) raises there.

- A mutex given by a task that does not hold it: 7.6.0 accepts it (prvCopyDataToQueue
  disinherits and clears the holder); strict raises as later kernels' asserts do.
- A block time while the scheduler is suspended: 7.6.0's xQueueGenericSend/Receive assert only
  their pointer arguments. Pass 1 of their loop puts the task on the event list and a delayed
  list while it keeps running, pass 2 vListInserts its event item a second time, pass 3 spins
  in vListInsert for ever: the call never returns (a zero-time loop in the model); strict
  raises V8.0.0's configASSERT when the call first blocks.
- vTaskDelay / vTaskDelayUntil while suspended: 7.6.0 has no assert (the task runs on until
  xTaskResumeAll); strict raises as V8.0.0's configASSERT( uxSchedulerSuspended == 0 ) does.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import pytest
from rtos_helpers import FOREVER, kinds, records, rets, run, scenario, switches, task

from al5d_fw.board import Board
from al5d_fw.oracle.replay import replay
from al5d_fw.oracle.scenario import Spec
from al5d_fw.rtos.calls import KernelAssertError, TaskBody, ZeroTimeLoopError
from al5d_fw.rtos.config import PORT_MAX_DELAY, FreeRTOSConfig
from al5d_fw.rtos.kernel import Kernel
from al5d_fw.rtos.queue import Queue
from al5d_fw.rtos.tcb import TCB

CYCLES_PER_TICK = FreeRTOSConfig().cycles_per_tick
MUTEX = [{"kind": "mutex", "name": "m"}]

# ------------------------------------------------- a mutex given by a non-holder

NON_HOLDER_GIVE = scenario(
    [
        # L takes m and sleeps; H blocks on m (L inherits 3) and times out (no disinherit at
        # a time-out in 7.6.0); G, which does not hold m, gives it.
        task(
            "L",
            1,
            [
                {"op": "mutex_take", "mutex": "m", "timeout": 0},
                {"op": "delay", "ticks": 10},
                {"op": "record", "label": "L awake"},
                {"op": "priority_get", "task": None},
            ],
        ),
        task(
            "H",
            3,
            [
                {"op": "delay", "ticks": 1},
                {"op": "mutex_take", "mutex": "m", "timeout": 2},
            ],
        ),
        task(
            "G",
            2,
            [
                {"op": "delay", "ticks": 4},
                {"op": "mutex_holder", "mutex": "m"},
                {"op": "priority_get", "task": "L"},
                {"op": "mutex_give", "mutex": "m"},
                {"op": "mutex_holder", "mutex": "m"},
                {"op": "priority_get", "task": "L"},
            ],
        ),
    ],
    run_ticks=6,
    objects=MUTEX,
)


def test_a_mutex_given_by_a_task_that_does_not_hold_it_replays_as_7_6_0() -> None:
    events = run(NON_HOLDER_GIVE)  # fast-forwarded and stepped, identical
    assert rets(events, "mutex_take") == [(0, "L", {"ret": 1}), (3, "H", {"ret": 0})]
    assert [(e["tick"], e["holder"], e["to"]) for e in kinds(events, "inherit")] == [(1, "L", 3)]
    # the give succeeds, disinherits the holder at once and clears it
    assert rets(events, "mutex_give") == [(4, "G", {"ret": 1})]
    disinherit = kinds(events, "disinherit")
    assert [(e["tick"], e["task"], e["holder"], e["from"], e["to"]) for e in disinherit] == [
        (4, "G", "L", 3, 1)
    ]
    assert rets(events, "mutex_holder") == [(4, "G", {"holder": "L"}), (4, "G", {"holder": None})]
    assert [f["ret"] for _, _, f in rets(events, "priority_get")] == [3, 1, 1]
    # vTaskPriorityDisinherit moves the holder to a ready list wherever it was: L's
    # vTaskDelay(10) ends at tick 4, when G suspends itself
    assert (4, "G", "L") in switches(events)
    assert records(events) == [(4, "L", "L awake")]


def test_a_mutex_given_by_a_task_that_does_not_hold_it_raises_on_a_strict_kernel() -> None:
    with pytest.raises(KernelAssertError, match=r"task 'G': xSemaphoreGive: .*held by 'L'"):
        replay(Spec(NON_HOLDER_GIVE, "scenario"), strict=True)


def _kernel(strict: bool) -> tuple[Kernel, Queue, Queue]:
    kernel = Kernel(FreeRTOSConfig(), strict=strict)
    queue = kernel.queue_create(2, 1, "q")
    mutex = kernel.mutex_create("m")
    assert queue is not None and mutex is not None
    return kernel, queue, mutex


def _holder_and_giver(kernel: Kernel, mutex: Queue, results: list[object]) -> TCB:
    """HOLDER (1) takes ``mutex`` and sleeps; HIGH (3) inherits to it and times out; GIVER
    (2), which does not hold it, gives it at tick 4. Returns HOLDER."""

    def holder() -> TaskBody:
        yield mutex.take(0)
        yield kernel.delay(100)
        results.append(("HOLDER awake", kernel.tick_count_get()))
        yield kernel.task_suspend(None)

    def high() -> TaskBody:
        yield kernel.delay(1)
        results.append((yield mutex.take(2)))
        yield kernel.task_suspend(None)

    def giver() -> TaskBody:
        yield kernel.delay(4)
        results.append((yield mutex.give()))
        yield kernel.task_suspend(None)

    tcb = kernel.create_task(holder, "HOLDER", 128, 1)
    assert tcb is not None
    assert kernel.create_task(high, "HIGH", 128, 3) is not None
    assert kernel.create_task(giver, "GIVER", 128, 2) is not None
    assert kernel.start_scheduler()
    return tcb


def test_a_give_by_a_non_holder_clears_the_holder_and_restores_its_base_priority() -> None:
    kernel, _, mutex = _kernel(strict=False)
    results: list[object] = []
    holder = _holder_and_giver(kernel, mutex, results)
    kernel.run_until(4 * CYCLES_PER_TICK - 1)
    assert mutex.get_mutex_holder() is holder and holder.priority == 3
    kernel.run_until(5 * CYCLES_PER_TICK)
    # HIGH timed out; GIVER's give succeeded; vTaskPriorityDisinherit moved HOLDER from the
    # delayed list to a ready list: its vTaskDelay(100) ended at tick 4
    assert results == [0, 1, ("HOLDER awake", 4)]
    assert mutex.get_mutex_holder() is None and mutex.messages_waiting_get() == 1
    assert holder.priority == holder.base_priority == 1


def test_a_give_by_a_non_holder_raises_on_a_strict_kernel() -> None:
    kernel, _, mutex = _kernel(strict=True)
    results: list[object] = []
    holder = _holder_and_giver(kernel, mutex, results)
    with pytest.raises(KernelAssertError, match=r"task 'GIVER': xSemaphoreGive: .*'HOLDER'"):
        kernel.run_until(5 * CYCLES_PER_TICK)
    assert results == [0]
    assert mutex.get_mutex_holder() is holder and holder.priority == 3
    assert kernel.task_state(holder).name == "BLOCKED"


def test_a_holder_readied_by_a_non_holder_give_while_it_waits_is_diagnosed() -> None:
    # HOLDER waits on queue q when GIVER's give disinherits it: 7.6.0 moves it to a ready list
    # with its event item still in q's event list; blocking again re-inserts that item (7.6.0
    # corrupts the list there), which the model reports instead of following.
    kernel, queue, mutex = _kernel(strict=False)

    def holder() -> TaskBody:
        yield mutex.take(0)
        yield queue.receive(100)

    def high() -> TaskBody:
        yield kernel.delay(1)
        yield mutex.take(2)
        yield kernel.task_suspend(None)

    def giver() -> TaskBody:
        yield kernel.delay(4)
        yield mutex.give()
        yield kernel.task_suspend(None)

    assert kernel.create_task(holder, "HOLDER", 128, 1) is not None
    assert kernel.create_task(high, "HIGH", 128, 3) is not None
    assert kernel.create_task(giver, "GIVER", 128, 2) is not None
    assert kernel.start_scheduler()
    message = (
        r"task 'HOLDER': xQueueReceive: vTaskPlaceOnEventList: task 'HOLDER' would wait on "
        r"q\.xTasksWaitingToReceive while its event item is still in q\.xTasksWaitingToReceive"
    )
    with pytest.raises(KernelAssertError, match=message):
        kernel.run_until(6 * CYCLES_PER_TICK)
    assert queue.waiting_to_receive.length == 1  # the model left the lists as they were


# ------------------------------------------ blocking while the scheduler is suspended


def _blocking_body(
    kernel: Kernel, queue: Queue, mutex: Queue, call: str, results: list[object]
) -> Callable[[], TaskBody]:
    def body() -> TaskBody:
        yield queue.send(b"a", 0)
        yield queue.send(b"b", 0)  # full now
        yield mutex.take(0)  # held by T now
        kernel.suspend_all()
        results.append((yield queue.receive(3)))  # need not block: returns at once
        if call == "receive":
            results.append((yield queue.receive(0)))
            yield queue.receive(3)
        elif call == "send":
            results.append((yield queue.send(b"c", 3)))  # room for one: no block
            yield queue.send(b"d", 3)
        else:
            yield mutex.take(PORT_MAX_DELAY)
        results.append("returned")

    return body


BLOCKING_CALLS = [
    ("receive", "xQueueReceive", "q.xTasksWaitingToReceive", 3),
    ("send", "xQueueSendToBack", "q.xTasksWaitingToSend", 3),
    ("take", "xSemaphoreTake", "m.xTasksWaitingToReceive", PORT_MAX_DELAY),
]


@pytest.mark.parametrize(("call", "api", "event_list", "ticks"), BLOCKING_CALLS)
def test_a_block_time_while_the_scheduler_is_suspended_never_returns_as_in_7_6_0(
    call: str, api: str, event_list: str, ticks: int
) -> None:
    kernel, queue, mutex = _kernel(strict=False)
    results: list[object] = []
    tcb = kernel.create_task(_blocking_body(kernel, queue, mutex, call, results), "T", 128, 2)
    assert tcb is not None and kernel.start_scheduler()
    message = (
        rf"task 'T': {api}: blocks while the scheduler is suspended: FreeRTOS 7\.6\.0 never "
        rf"returns from this call \(its loop vListInserts the task's event item, already in "
        rf"{event_list.replace('.', r'.')}, a second time, then spins in vListInsert for ever\)"
    )
    with pytest.raises(ZeroTimeLoopError, match=message):
        kernel.run_until(3 * CYCLES_PER_TICK)
    assert "returned" not in results
    assert results[0] == (1, b"a")
    # pass 1 of the loop, as 7.6.0 leaves it: the task is still the running one, waits on
    # the event list and sits on a delayed list (suspended list for portMAX_DELAY); its
    # PendSV only set xYieldPending; the loop's own vTaskSuspendAll is one level deeper
    assert kernel.current is tcb
    waiters = {"q.xTasksWaitingToReceive": queue.waiting_to_receive}
    waiters["q.xTasksWaitingToSend"] = queue.waiting_to_send
    waiters["m.xTasksWaitingToReceive"] = mutex.waiting_to_receive
    assert tcb.event_item.container is waiters[event_list]
    assert waiters[event_list].length == 1
    if ticks == PORT_MAX_DELAY:
        assert tcb.generic_item.container is kernel.suspended_list
    else:
        assert tcb.generic_item.container is kernel.delayed_list
        assert tcb.generic_item.value == kernel.tick_count + ticks
    assert kernel.yield_pending
    assert kernel.scheduler_suspended == 2
    assert kernel.tick_count == 0


@pytest.mark.parametrize(("call", "api", "event_list", "ticks"), BLOCKING_CALLS)
def test_a_block_time_while_the_scheduler_is_suspended_raises_on_a_strict_kernel(
    call: str, api: str, event_list: str, ticks: int
) -> None:
    kernel, queue, mutex = _kernel(strict=True)
    results: list[object] = []
    tcb = kernel.create_task(_blocking_body(kernel, queue, mutex, call, results), "T", 128, 2)
    assert tcb is not None and kernel.start_scheduler()
    message = rf"task 'T': {api}: xQueueGeneric\w+: blocks \({ticks} ticks\) while the scheduler"
    with pytest.raises(KernelAssertError, match=message):
        kernel.run_until(3 * CYCLES_PER_TICK)
    assert "returned" not in results
    assert tcb.event_item.container is None
    assert tcb.generic_item.container is kernel.ready_lists[2]
    assert kernel.scheduler_suspended == 1


SUSPENDED_RECEIVE = scenario(
    [
        task(
            "A",
            1,
            [
                {"op": "suspend_all"},
                {"op": "queue_receive", "queue": "q", "timeout": 3},
                {"op": "resume_all"},
            ],
        )
    ],
    run_ticks=3,
    objects=[{"kind": "queue", "name": "q", "length": 1, "item_size": 1}],
)


@pytest.mark.parametrize("fast_forward", [True, False], ids=["fast-forward", "stepped"])
def test_a_scenario_that_blocks_while_suspended_replays_to_the_7_6_0_hang(
    fast_forward: bool,
) -> None:
    with pytest.raises(ZeroTimeLoopError, match=r"task 'A': xQueueReceive: blocks while the"):
        replay(Spec(SUSPENDED_RECEIVE, "scenario"), fast_forward)
    with pytest.raises(KernelAssertError, match=r"xQueueGenericReceive: blocks \(3 ticks\)"):
        replay(Spec(SUSPENDED_RECEIVE, "scenario"), fast_forward, strict=True)


# ----------------------------------------------- delays while the scheduler is suspended


def _suspended_delay(op: dict[str, Any]) -> dict[str, Any]:
    return scenario(
        [
            task(
                "S",
                1,
                [
                    {"op": "suspend_all"},
                    op,
                    {"op": "record", "label": "S runs on"},
                    {"op": "resume_all"},
                    {"op": "record", "label": "S back"},
                ],
            )
        ],
        run_ticks=4,
    )


@pytest.mark.parametrize(
    ("op", "api"),
    [
        ({"op": "delay", "ticks": 2}, "vTaskDelay"),
        ({"op": "delay_until", "increment": 2}, "vTaskDelayUntil"),
    ],
)
def test_a_delay_while_suspended_runs_on_as_in_7_6_0_and_raises_on_a_strict_kernel(
    op: dict[str, Any], api: str
) -> None:
    events = run(_suspended_delay(op))
    # on the delayed list but still running: the PendSV only sets xYieldPending; the
    # xTaskResumeAll then switches away (returns pdTRUE) and the task wakes at tick 2
    assert records(events) == [(0, "S", "S runs on"), (2, "S", "S back")]
    assert rets(events, "resume_all") == [(2, "S", {"ret": 1})]
    assert [(e["tick"], e["task"]) for e in kinds(events, "resched")] == [(0, "S")]
    assert [s for s in switches(events) if "S" in s] == [
        (0, "Tmr Svc", "S"),
        (0, "S", "IDLE"),
        (2, "IDLE", "S"),
        (2, "S", "IDLE"),
    ]
    with pytest.raises(KernelAssertError, match=rf"task 'S': {api}: {api}: delays while the"):
        replay(Spec(_suspended_delay(op), "scenario"), strict=True)


def test_a_scenario_within_what_7_6_0_checks_runs_the_same_on_a_strict_kernel() -> None:
    data = scenario(
        [
            task("A", 2, [{"op": "mutex_take", "mutex": "m", "timeout": FOREVER}]),
            task("B", 1, [{"op": "mutex_take", "mutex": "m", "timeout": 2}]),
        ],
        run_ticks=3,
        objects=MUTEX,
    )
    assert replay(Spec(data, "scenario")) == replay(Spec(data, "scenario"), strict=True)


# -------------------------------------------------------------------- pass-through


def test_the_board_passes_strict_kernel_to_its_kernel() -> None:
    with Board() as board:
        assert board.kernel.strict is False
    with Board(strict_kernel=True) as board:
        assert board.kernel.strict is True
        board._restart("test")  # a reset boots a strict kernel again
        assert board.kernel.strict is True
