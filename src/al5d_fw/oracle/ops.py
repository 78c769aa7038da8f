"""The ops of scenario tasks and ISRs (freertos-oracle/README.md section 1), one handler each.

:data:`TASK_OPS` and :data:`ISR_OPS` map each op name to its handler. A task op's handler
returns the fields of its ``ret`` event, or is a generator that yields the op's kernel calls
and returns them. An ISR op's handler returns an :class:`IsrResult`. The control ops
(``if_var``, ``set_var``, ``add_var``, ``record``) belong to the interpreter, not to a table.
"""

from __future__ import annotations

from collections.abc import Callable, Generator, Mapping
from dataclasses import dataclass
from typing import Any

from al5d_fw.oracle.scenario import Spec
from al5d_fw.oracle.state import RunState
from al5d_fw.rtos.calls import KernelCall
from al5d_fw.rtos.queue import Queue

OpGen = Generator[KernelCall, Any, dict[str, Any]]
"""A task op that makes kernel calls; it returns the ``ret`` event's fields."""
OpResult = dict[str, Any] | OpGen


@dataclass(frozen=True)
class IsrResult:
    """An ISR op's result: its event fields and whether it woke a higher-priority task."""

    fields: dict[str, Any]
    woken: bool


TaskOp = Callable[[RunState, Spec], OpResult]
IsrOp = Callable[[RunState, Spec], IsrResult]

TIMEOUT_OPS = frozenset(
    {
        "queue_send",
        "queue_send_front",
        "queue_receive",
        "queue_peek",
        "sem_take",
        "mutex_take",
        "timer_start",
        "timer_stop",
        "timer_reset",
        "timer_change_period",
    }
)
"""Ops whose ``call`` args get ``timeout: 0`` when the scenario omits it."""
SELF_TASK_OPS = frozenset(
    {"task_suspend", "task_delete", "priority_set", "priority_get", "task_state"}
)
"""Ops whose ``call`` args get ``task: null`` when the scenario omits it."""


def call_args(op: Spec, name: str) -> dict[str, Any]:
    """The ``args`` of a task op's ``call`` event: its fields, defaults filled in."""
    args = {key: value for key, value in op.data.items() if key != "op"}
    if name in TIMEOUT_OPS:
        args.setdefault("timeout", 0)
    if name in SELF_TASK_OPS:
        args.setdefault("task", None)
    return args


def strip_stack_column(text: str) -> str:
    """vTaskList text with the stack column replaced by ``*`` (``text_nostack``)."""
    rows = []
    for row in text.split("\r\n")[:-1]:
        fields = row.split("\t")
        fields[4] = "*"
        rows.append("\t".join(fields))
    return "".join(row + "\r\n" for row in rows)


def _item(queue: Queue, op: Spec) -> bytes:
    """The op's ``value`` as one item of ``queue`` (little-endian, truncated to its size)."""
    value = op.integer("value")
    return (value & ((1 << (8 * queue.item_size)) - 1)).to_bytes(queue.item_size, "little")


# ------------------------------------------------------------------- task ops


def delay(run: RunState, op: Spec) -> OpGen:
    """vTaskDelay."""
    yield run.kernel.delay(op.tick_value("ticks"))
    return {}


def delay_until(run: RunState, op: Spec) -> OpGen:
    """vTaskDelayUntil on the calling task's last wake time."""
    tcb = run.kernel.running_task()
    call = run.kernel.delay_until(run.last_wake.get(tcb, 0), op.tick_value("increment"))
    run.last_wake[tcb] = yield call
    return {"last_wake": run.last_wake[tcb]}


def init_last_wake(run: RunState, op: Spec) -> dict[str, Any]:
    """Set the calling task's last wake time to xTaskGetTickCount."""
    value = run.kernel.tick_count_get()
    run.last_wake[run.kernel.running_task()] = value
    return {"value": value}


def get_tick(run: RunState, op: Spec) -> dict[str, Any]:
    """xTaskGetTickCount."""
    value = run.kernel.tick_count_get()
    run.store(op, value)
    return {"value": value}


def _send(run: RunState, op: Spec, call: Callable[[Queue, bytes, int], KernelCall]) -> OpGen:
    queue = run.queue(op, "queue")
    ret = yield call(queue, _item(queue, op), op.ticks("timeout"))
    return {"ret": ret}


def queue_send(run: RunState, op: Spec) -> OpGen:
    """xQueueSend."""
    return _send(run, op, Queue.send)


def queue_send_front(run: RunState, op: Spec) -> OpGen:
    """xQueueSendToFront."""
    return _send(run, op, Queue.send_to_front)


def queue_overwrite(run: RunState, op: Spec) -> OpGen:
    """xQueueOverwrite."""
    queue = run.queue(op, "queue")
    ret = yield queue.overwrite(_item(queue, op))
    return {"ret": ret}


def _receive(run: RunState, op: Spec, peek: bool) -> OpGen:
    queue = run.queue(op, "queue")
    timeout = op.ticks("timeout")
    ret, item = yield (queue.peek(timeout) if peek else queue.receive(timeout))
    if not ret:
        run.store(op, -1)
        return {"ret": ret}
    value = int.from_bytes(item, "little")
    run.store(op, value)
    return {"ret": ret, "value": value}


def queue_receive(run: RunState, op: Spec) -> OpGen:
    """xQueueReceive."""
    return _receive(run, op, peek=False)


def queue_peek(run: RunState, op: Spec) -> OpGen:
    """xQueuePeek."""
    return _receive(run, op, peek=True)


def queue_waiting(run: RunState, op: Spec) -> dict[str, Any]:
    """uxQueueMessagesWaiting."""
    value = run.queue(op, "queue").messages_waiting_get()
    run.store(op, value)
    return {"value": value}


def _take(run: RunState, op: Spec, key: str) -> OpGen:
    ret = yield run.queue(op, key).take(op.ticks("timeout"))
    run.store(op, ret)
    return {"ret": ret}


def sem_take(run: RunState, op: Spec) -> OpGen:
    """xSemaphoreTake on a semaphore."""
    return _take(run, op, "sem")


def mutex_take(run: RunState, op: Spec) -> OpGen:
    """xSemaphoreTake on a mutex."""
    return _take(run, op, "mutex")


def sem_give(run: RunState, op: Spec) -> OpGen:
    """xSemaphoreGive on a semaphore."""
    ret = yield run.queue(op, "sem").give()
    return {"ret": ret}


def mutex_give(run: RunState, op: Spec) -> OpGen:
    """xSemaphoreGive on a mutex."""
    ret = yield run.queue(op, "mutex").give()
    return {"ret": ret}


def mutex_holder(run: RunState, op: Spec) -> dict[str, Any]:
    """xSemaphoreGetMutexHolder, as the holder's name."""
    holder = run.queue(op, "mutex").get_mutex_holder()
    return {"holder": holder.name if holder is not None else None}


def timer_start(run: RunState, op: Spec) -> OpGen:
    """xTimerStart."""
    ret = yield run.kernel.timers.start(run.timer(op), op.ticks("timeout"))
    return {"ret": ret}


def timer_stop(run: RunState, op: Spec) -> OpGen:
    """xTimerStop."""
    ret = yield run.kernel.timers.stop(run.timer(op), op.ticks("timeout"))
    return {"ret": ret}


def timer_reset(run: RunState, op: Spec) -> OpGen:
    """xTimerReset."""
    ret = yield run.kernel.timers.reset(run.timer(op), op.ticks("timeout"))
    return {"ret": ret}


def timer_change_period(run: RunState, op: Spec) -> OpGen:
    """xTimerChangePeriod."""
    timers = run.kernel.timers
    period = op.tick_value("period")
    ret = yield timers.change_period(run.timer(op), period, op.ticks("timeout"))
    return {"ret": ret}


def timer_is_active(run: RunState, op: Spec) -> dict[str, Any]:
    """xTimerIsTimerActive."""
    return {"ret": int(run.kernel.timers.is_active(run.timer(op)))}


def task_suspend(run: RunState, op: Spec) -> OpGen:
    """vTaskSuspend."""
    yield run.kernel.task_suspend(run.task(op))
    return {}


def task_resume(run: RunState, op: Spec) -> OpGen:
    """vTaskResume."""
    yield run.kernel.task_resume(run.named_task(op))
    return {}


def task_delete(run: RunState, op: Spec) -> OpGen:
    """vTaskDelete."""
    yield run.kernel.task_delete(run.task(op))
    return {}


def priority_set(run: RunState, op: Spec) -> OpGen:
    """vTaskPrioritySet."""
    yield run.kernel.priority_set(run.task(op), op.integer("priority"))
    return {}


def priority_get(run: RunState, op: Spec) -> dict[str, Any]:
    """uxTaskPriorityGet."""
    ret = run.kernel.priority_get(run.task(op))
    run.store(op, ret)
    return {"ret": ret}


def task_state(run: RunState, op: Spec) -> dict[str, Any]:
    """eTaskGetState."""
    return {"state": run.kernel.task_state(run.task(op)).value}


def task_yield(run: RunState, op: Spec) -> OpGen:
    """taskYIELD."""
    yield run.kernel.task_yield()
    return {}


def work(run: RunState, op: Spec) -> OpGen:
    """Compute for ``ticks`` ticks' worth of CPU cycles."""
    kernel = run.kernel
    yield kernel.compute(op.tick_value("ticks") * kernel.config.cycles_per_tick)
    return {}


def suspend_all(run: RunState, op: Spec) -> dict[str, Any]:
    """vTaskSuspendAll."""
    run.kernel.suspend_all()
    return {}


def resume_all(run: RunState, op: Spec) -> OpGen:
    """xTaskResumeAll."""
    already_yielded = yield run.kernel.resume_all()
    return {"ret": int(already_yielded)}


def task_list(run: RunState, op: Spec) -> OpGen:
    """vTaskList, with and without its stack column."""
    text = yield run.kernel.task_list()
    return {"text": text, "text_nostack": strip_stack_column(text)}


def free_heap(run: RunState, op: Spec) -> dict[str, Any]:
    """xPortGetFreeHeapSize."""
    value = run.kernel.free_heap_size()
    run.store(op, value)
    return {"value": value}


# -------------------------------------------------------------------- ISR ops


def _isr_send(run: RunState, op: Spec, front: bool) -> IsrResult:
    queue = run.queue(op, "queue")
    item = _item(queue, op)
    send = queue.send_to_front_from_isr if front else queue.send_from_isr
    ret, woken = send(item)
    return IsrResult({"ret": ret}, woken)


def queue_send_from_isr(run: RunState, op: Spec) -> IsrResult:
    """xQueueSendFromISR."""
    return _isr_send(run, op, front=False)


def queue_send_front_from_isr(run: RunState, op: Spec) -> IsrResult:
    """xQueueSendToFrontFromISR."""
    return _isr_send(run, op, front=True)


def queue_receive_from_isr(run: RunState, op: Spec) -> IsrResult:
    """xQueueReceiveFromISR."""
    ret, item, woken = run.queue(op, "queue").receive_from_isr()
    if not ret or not isinstance(item, bytes):
        run.store(op, -1)
        return IsrResult({"ret": ret}, woken)
    value = int.from_bytes(item, "little")
    run.store(op, value)
    return IsrResult({"ret": ret, "value": value}, woken)


def queue_waiting_from_isr(run: RunState, op: Spec) -> IsrResult:
    """uxQueueMessagesWaitingFromISR."""
    value = run.queue(op, "queue").messages_waiting_from_isr()
    run.store(op, value)
    return IsrResult({"value": value}, False)


def sem_give_from_isr(run: RunState, op: Spec) -> IsrResult:
    """xSemaphoreGiveFromISR."""
    ret, woken = run.queue(op, "sem").give_from_isr()
    return IsrResult({"ret": ret}, woken)


def sem_take_from_isr(run: RunState, op: Spec) -> IsrResult:
    """xSemaphoreTakeFromISR."""
    ret, woken = run.queue(op, "sem").take_from_isr()
    run.store(op, ret)
    return IsrResult({"ret": ret}, woken)


def timer_start_from_isr(run: RunState, op: Spec) -> IsrResult:
    """xTimerStartFromISR."""
    ret, woken = run.kernel.timers.start_from_isr(run.timer(op))
    return IsrResult({"ret": ret}, woken)


def timer_stop_from_isr(run: RunState, op: Spec) -> IsrResult:
    """xTimerStopFromISR."""
    ret, woken = run.kernel.timers.stop_from_isr(run.timer(op))
    return IsrResult({"ret": ret}, woken)


def timer_reset_from_isr(run: RunState, op: Spec) -> IsrResult:
    """xTimerResetFromISR."""
    ret, woken = run.kernel.timers.reset_from_isr(run.timer(op))
    return IsrResult({"ret": ret}, woken)


def timer_change_period_from_isr(run: RunState, op: Spec) -> IsrResult:
    """xTimerChangePeriodFromISR."""
    timer = run.timer(op)
    ret, woken = run.kernel.timers.change_period_from_isr(timer, op.tick_value("period"))
    return IsrResult({"ret": ret}, woken)


def task_resume_from_isr(run: RunState, op: Spec) -> IsrResult:
    """xTaskResumeFromISR."""
    yield_required = run.kernel.resume_from_isr(run.named_task(op))
    return IsrResult({"ret": int(yield_required)}, yield_required)


def get_tick_from_isr(run: RunState, op: Spec) -> IsrResult:
    """xTaskGetTickCountFromISR."""
    value = run.kernel.tick_count_from_isr()
    run.store(op, value)
    return IsrResult({"value": value}, False)


# ------------------------------------------------------------ dispatch tables

TASK_OPS: Mapping[str, TaskOp] = {
    "delay": delay,
    "delay_until": delay_until,
    "init_last_wake": init_last_wake,
    "get_tick": get_tick,
    "queue_send": queue_send,
    "queue_send_front": queue_send_front,
    "queue_overwrite": queue_overwrite,
    "queue_receive": queue_receive,
    "queue_peek": queue_peek,
    "queue_waiting": queue_waiting,
    "sem_take": sem_take,
    "mutex_take": mutex_take,
    "sem_give": sem_give,
    "mutex_give": mutex_give,
    "mutex_holder": mutex_holder,
    "timer_start": timer_start,
    "timer_stop": timer_stop,
    "timer_reset": timer_reset,
    "timer_change_period": timer_change_period,
    "timer_is_active": timer_is_active,
    "task_suspend": task_suspend,
    "task_resume": task_resume,
    "task_delete": task_delete,
    "priority_set": priority_set,
    "priority_get": priority_get,
    "task_state": task_state,
    "yield": task_yield,
    "work": work,
    "suspend_all": suspend_all,
    "resume_all": resume_all,
    "task_list": task_list,
    "free_heap": free_heap,
}
"""Scenario task op -> handler."""
ISR_OPS: Mapping[str, IsrOp] = {
    "queue_send_from_isr": queue_send_from_isr,
    "queue_send_front_from_isr": queue_send_front_from_isr,
    "queue_receive_from_isr": queue_receive_from_isr,
    "queue_waiting_from_isr": queue_waiting_from_isr,
    "sem_give_from_isr": sem_give_from_isr,
    "sem_take_from_isr": sem_take_from_isr,
    "timer_start_from_isr": timer_start_from_isr,
    "timer_stop_from_isr": timer_stop_from_isr,
    "timer_reset_from_isr": timer_reset_from_isr,
    "timer_change_period_from_isr": timer_change_period_from_isr,
    "task_resume_from_isr": task_resume_from_isr,
    "get_tick_from_isr": get_tick_from_isr,
}
"""Scenario ISR op -> handler."""
VARIABLE_OPS = frozenset({"set_var", "add_var"})
"""Ops that set a variable (:meth:`RunState.set_var`), in tasks and ISRs alike."""
TASK_OP_NAMES = frozenset(TASK_OPS) | VARIABLE_OPS | {"record"}
"""Every op a task or timer callback may run (if_var aside)."""
ISR_OP_NAMES = frozenset(ISR_OPS) | VARIABLE_OPS
"""Every op an ISR may run (if_var aside)."""
