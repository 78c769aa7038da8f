"""The kernel's trace hooks: what a run-time monitor sees (FreeRTOS's trace macros).

FreeRTOS calls trace macros at fixed places (FreeRTOS.h: traceTASK_SWITCHED_IN,
traceMOVED_TASK_TO_READY_STATE, traceQUEUE_SEND_FROM_ISR_FAILED, traceQUEUE_RECEIVE_FAILED,
traceTIMER_EXPIRED, traceMALLOC ...). The model calls a :class:`KernelObserver` at the same
places. An observer only looks: it takes no virtual time and changes nothing the firmware
sees. :class:`NoObserver` is the kernel's default; the board's health monitors
(:mod:`al5d_fw.health`) are the real one.

Times are CPU cycles; ``due`` is the first cycle at which :meth:`KernelObserver.check` has
something to check (the kernel calls it at the first event at or after it, and its SysTick
fast-forward stops before it).
"""

from __future__ import annotations

from typing import Protocol

from al5d_fw.rtos.tcb import TCB

NEVER = 1 << 62
"""A ``due`` that never comes (later than any virtual time a run can reach)."""


class KernelObserver(Protocol):
    """The hooks, named after the trace macros at whose places the kernel calls them."""

    due: int

    def task_created(self, tcb: TCB, now: int) -> None:
        """traceTASK_CREATE: ``tcb`` exists and is ready (the stack profile is known)."""

    def scheduler_started(self, running: TCB, now: int) -> None:
        """vTaskStartScheduler: ``running`` is the first task to run."""

    def task_switched(self, previous: TCB, selected: TCB, still_ready: bool, now: int) -> None:
        """traceTASK_SWITCHED_OUT / _IN: ``previous`` stops running (``still_ready``: it stays
        in a ready list, preempted), ``selected`` runs."""

    def moved_to_ready(self, tcb: TCB, now: int) -> None:
        """traceMOVED_TASK_TO_READY_STATE: a task that is not running enters a ready list
        (woken, resumed, created; or re-sorted, already ready)."""

    def left_ready(self, tcb: TCB, now: int) -> None:
        """A ready task that is not running is suspended or deleted."""

    def queue_send_failed(self, queue_name: str, now: int) -> None:
        """traceQUEUE_SEND_FAILED / _FROM_ISR_FAILED: an item was not sent, the queue of
        items full (not called for semaphores)."""

    def queue_receive_failed(self, queue_name: str, is_mutex: bool, task: TCB, now: int) -> None:
        """traceQUEUE_RECEIVE_FAILED: ``task`` got nothing (a take that timed out or had no
        block time)."""

    def timer_expired(self, timer_name: str, period: int, late_ticks: int, now: int) -> None:
        """traceTIMER_EXPIRED: the timer service calls a timer's callback ``late_ticks``
        ticks after its expiry time (0: on time); ``period`` in ticks."""

    def heap_allocated(self, free_bytes: int, now: int) -> None:
        """traceMALLOC: pvPortMalloc returned; ``free_bytes`` left (xPortGetFreeHeapSize)."""

    def check(self, now: int) -> None:
        """Time reached ``due``: look for limits crossed by now."""


class NoObserver:
    """The default observer: every hook does nothing, ``check`` is never due."""

    due = NEVER

    def task_created(self, tcb: TCB, now: int) -> None:
        """Nothing to record."""

    def scheduler_started(self, running: TCB, now: int) -> None:
        """Nothing to record."""

    def task_switched(self, previous: TCB, selected: TCB, still_ready: bool, now: int) -> None:
        """Nothing to record."""

    def moved_to_ready(self, tcb: TCB, now: int) -> None:
        """Nothing to record."""

    def left_ready(self, tcb: TCB, now: int) -> None:
        """Nothing to record."""

    def queue_send_failed(self, queue_name: str, now: int) -> None:
        """Nothing to record."""

    def queue_receive_failed(self, queue_name: str, is_mutex: bool, task: TCB, now: int) -> None:
        """Nothing to record."""

    def timer_expired(self, timer_name: str, period: int, late_ticks: int, now: int) -> None:
        """Nothing to record."""

    def heap_allocated(self, free_bytes: int, now: int) -> None:
        """Nothing to record."""

    def check(self, now: int) -> None:
        """Never due."""


NO_OBSERVER = NoObserver()
"""The one shared default (it holds no state)."""
