"""tasks.c of FreeRTOS V7.6.0: task lists, the scheduler, the tick and the task API.

:class:`TaskKernel` holds the kernel state with tasks.c's names (pxReadyTasksLists,
pxDelayedTaskList, xPendingReadyList, xTickCount ...). API calls that may block or switch
return a :class:`KernelCall` for a task body to yield; the others are plain methods. The
port (PendSV, SysTick, interrupts, CPU time) is the subclass :class:`Kernel` in ``kernel.py``.
"""

from __future__ import annotations

from collections.abc import Callable, Generator, Mapping
from typing import Any, TypeVar

from al5d_fw.clock import Clock
from al5d_fw.rtos.calls import (
    CONSUME,
    SWITCHED,
    CodeCall,
    ComputeCall,
    DoneCall,
    KernelAssertError,
    KernelCall,
    KernelGen,
    Signal,
    TaskBody,
    YieldCall,
    ZeroTimeLoopError,
)
from al5d_fw.rtos.config import (
    PORT_MAX_DELAY,
    STACK_WORD_SIZE,
    TASK_STATUS_SIZE,
    FreeRTOSConfig,
)
from al5d_fw.rtos.heap import Heap, create_heap
from al5d_fw.rtos.list import XList, list_remove
from al5d_fw.rtos.observer import NO_OBSERVER, KernelObserver
from al5d_fw.rtos.tcb import TCB, TaskState, frame_high_water_mark
from al5d_fw.rtos.trace import TraceEvent, TraceSink

TICK_MASK = 0xFFFFFFFF
"""portTickType is 32 bits wide."""
IDLE_PRIORITY = 0
"""tskIDLE_PRIORITY."""
ZERO_TIME_BUDGET = 100_000
"""Kernel calls and scenario ops allowed at one CPU cycle before a run is stopped.

The firmware's busiest cycle in the golden scenarios makes fewer than 60; a semaphore
ping-pong of 10 000 rounds at one cycle makes 40 000.
"""
DELAY_ZERO = YieldCall("vTaskDelay")
"""vTaskDelay(0): portYIELD_WITHIN_API only (one object for every such call)."""
TimeOut = tuple[int, int]
"""xTIME_OUT: (xOverflowCount, xTimeOnEntering)."""
ResultT = TypeVar("ResultT")
_STATE_CHARS = {
    TaskState.READY: "R",
    TaskState.BLOCKED: "B",
    TaskState.SUSPENDED: "S",
    TaskState.DELETED: "D",
}


class TaskKernel:
    """The scheduler state and task API of tasks.c (one instance is one kernel).

    By default the kernel does what V7.6.0 does where that version checks nothing (a mutex
    given by a task that does not hold it, a block time or a delay while the scheduler is
    suspended); with ``strict`` those raise :class:`KernelAssertError`, as later kernels'
    configASSERTs do (docs/rtos.md, "As built (7.6.0) vs strict").
    """

    def __init__(
        self,
        config: FreeRTOSConfig,
        clock: Clock | None = None,
        heap: Heap | None = None,
        trace: TraceSink | None = None,
        stack_profile: Mapping[str, int] | None = None,
        observer: KernelObserver = NO_OBSERVER,
        strict: bool = False,
        fast_forward: bool = True,
    ) -> None:
        self.config = config
        self.strict = strict  # also the configASSERTs of later kernels (docs/rtos.md)
        self.fast_forward = fast_forward  # shortcuts with the events of stepping (Kernel)
        self.observer = observer
        self.stack_profile: Mapping[str, int] = stack_profile or {}
        self.clock = clock if clock is not None else Clock()
        self.heap = heap if heap is not None else create_heap(config)
        self.trace = trace
        self.ready_lists: list[XList[TCB]] = [
            XList(f"pxReadyTasksLists[{p}]") for p in range(config.max_priorities)
        ]
        self.delayed_list: XList[TCB] = XList("xDelayedTaskList1")
        self.overflow_delayed_list: XList[TCB] = XList("xDelayedTaskList2")
        self.pending_ready_list: XList[TCB] = XList("xPendingReadyList")
        self.tasks_waiting_termination: XList[TCB] = XList("xTasksWaitingTermination")
        self.suspended_list: XList[TCB] = XList("xSuspendedTaskList")
        self.current: TCB | None = None
        self.tick_count = 0
        self.num_overflows = 0
        self.next_task_unblock_time = PORT_MAX_DELAY
        self.top_ready_priority = IDLE_PRIORITY
        self.scheduler_running = False
        self.scheduler_suspended = 0
        self.pended_ticks = 0
        self.yield_pending = False
        self.task_number = 0
        self.current_number_of_tasks = 0
        self.tasks_deleted = 0
        self.systicks = 0
        self.context_switches = 0
        self.isr_depth = 0
        self.no_switch_depth = 0
        self.idle_task: TCB | None = None
        self.zero_time_budget = ZERO_TIME_BUDGET
        self._steps_cycle = -1
        self._steps = 0

    # ------------------------------------------------------------------ tracing

    def emit(self, kind: str, data: dict[str, object], cycle: int | None = None) -> None:
        """Send one event to the sink (callers test ``self.trace`` first); ``cycle``: when
        it happened, if not now (a batch of fast-forwarded ticks)."""
        assert self.trace is not None
        current = self.current
        self.trace(
            TraceEvent(
                kind,
                self.clock.now if cycle is None else cycle,
                self.systicks,
                current.name if current is not None else None,
                data,
            )
        )

    def traced_call(self, call: str, target: str, gen: Generator[Signal, None, Any]) -> KernelCall:
        """A KernelCall on object ``target`` that reports its result when traced."""
        if self.trace is None:
            return CodeCall(call, gen)
        return CodeCall(call, self._report_result(call, target, gen))

    def _report_result(
        self, call: str, target: str, gen: Generator[Signal, None, Any]
    ) -> KernelGen:
        result = yield from gen
        self.trace_op(call, target, result)
        return result

    def trace_op(self, call: str, target: str, result: object) -> None:
        """Report an object operation and its result (an ``op`` event) if traced."""
        if self.trace is not None:
            self.emit("op", {"call": call, "object": target, "result": result})

    def context_name(self) -> str:
        """Who is calling: the ISR, the running task, or the start-up code."""
        if self.isr_depth:
            return "ISR"
        if self.scheduler_running and self.current is not None:
            return f"task {self.current.name!r}"
        return "start-up code"

    def misuse(self, call: str, message: str) -> KernelAssertError:
        """The configASSERT error for ``call``, naming the caller."""
        return KernelAssertError(f"{self.context_name()}: {call}: {message}")

    def require_task_context(self, call: str) -> None:
        """configASSERT that ``call`` (a blocking or switching API) is not used in an ISR.

        Hot callers test ``isr_depth`` themselves and call this only to raise.
        """
        if self.isr_depth:
            raise self.misuse(call, "blocking or switching call from an ISR")

    def require_blocking_context(self, call: str) -> None:
        """configASSERT that ``call`` is about to block inside a running task's body."""
        if self.no_switch_depth or not self.scheduler_running:
            raise self.misuse(call, "this call blocks: yield it from a task body")

    def require_queue_block_allowed(self, call: str, ticks_to_wait: int) -> None:
        """Before a queue call first blocks: it must run in a task body; strict: the
        scheduler must not be suspended either.

        V7.6.0's xQueueGenericSend / xQueueGenericReceive assert only their pointer
        arguments. Called with a block time under vTaskSuspendAll, their loop runs on: pass 1
        puts the task on the event list and on a delayed list (the suspended list for
        portMAX_DELAY) while it keeps running (xTaskResumeAll only un-nests and returns
        pdFALSE; the PendSV of portYIELD_WITHIN_API only sets xYieldPending); pass 2 finds
        the same queue and no time passed (ticks are pended) and vListInserts the task's
        event item a second time: the call never returns (:meth:`place_on_event_list`
        diagnoses it). V8.0.0 added ``configASSERT( !( ( xTaskGetSchedulerState() ==
        taskSCHEDULER_SUSPENDED ) && ( xTicksToWait != 0 ) ) )`` at the entry; strict raises
        that error, when the call would block (a call that need not block still succeeds).
        """
        self.require_blocking_context(call)
        if self.scheduler_suspended and self.strict:
            raise self.misuse(
                call, f"blocks ({ticks_to_wait} ticks) while the scheduler is suspended"
            )

    def require_isr_context(self, call: str) -> None:
        """configASSERT that ``call`` (a FromISR API) runs inside an interrupt."""
        if not self.isr_depth:
            raise self.misuse(call, "FromISR call outside an interrupt")

    def count_step(self) -> None:
        """Count one kernel call or scenario op at the current cycle (see zero_time_budget).

        Raises :class:`ZeroTimeLoopError` when more than ``zero_time_budget`` of them happen
        without virtual time advancing.
        """
        now = self.clock.now
        if now != self._steps_cycle:
            self._steps_cycle = now
            self._steps = 1
            return
        self._steps += 1
        if self._steps > self.zero_time_budget:
            raise self.zero_time_error()

    def zero_time_error(self) -> ZeroTimeLoopError:
        """The error of a run that exceeded its zero-time budget, naming task and tick."""
        name = self.current.name if self.current is not None else "start-up code"
        return ZeroTimeLoopError(
            f"task {name!r}: more than {self.zero_time_budget} kernel calls or scenario ops "
            f"at tick {self.systicks} (cycle {self.clock.now}) without virtual time "
            "advancing: a loop that neither blocks nor computes"
        )

    def _check_ticks(self, call: str, what: str, ticks: int) -> None:
        """configASSERT-style range check of a portTickType argument (0..0xFFFFFFFF)."""
        if not 0 <= ticks <= TICK_MASK:
            raise self.misuse(call, f"{what} {ticks} outside 0..{TICK_MASK:#x} ticks")

    def _check_priority(self, call: str, priority: int) -> None:
        if not 0 <= priority < self.config.max_priorities:
            raise self.misuse(
                call, f"priority {priority} outside 0..{self.config.max_priorities - 1}"
            )

    # ------------------------------------------------------------ list helpers

    def add_task_to_ready_list(self, tcb: TCB) -> None:
        """prvAddTaskToReadyList: at the end of its priority's list (before the cursor)."""
        priority = tcb.priority
        if priority > self.top_ready_priority:
            self.top_ready_priority = priority
        self.ready_lists[priority].insert_end(tcb.generic_item)
        if tcb is not self.current:  # traceMOVED_TASK_TO_READY_STATE
            self.observer.moved_to_ready(tcb, self.clock.now)
            if self.trace is not None:
                self.trace_state(tcb)

    def running_task(self) -> TCB:
        """pxCurrentTCB (there is always one once a task exists)."""
        current = self.current
        assert current is not None, "no current task"
        return current

    def add_current_task_to_delayed_list(self, time_to_wake: int) -> None:
        """prvAddCurrentTaskToDelayedList: sorted by wake tick; a wrapped tick -> overflow."""
        current = self.current
        assert current is not None, "no current task"
        item = current.generic_item
        item.value = time_to_wake
        if time_to_wake < self.tick_count:
            self.overflow_delayed_list.insert(item)
        else:
            self.delayed_list.insert(item)
            if time_to_wake < self.next_task_unblock_time:
                self.next_task_unblock_time = time_to_wake

    def _remove_current_from_ready_list(self) -> None:
        list_remove(self.running_task().generic_item)

    def remove_from_event_list(self, event_list: XList[TCB]) -> bool:
        """xTaskRemoveFromEventList: ready the head waiter; True (and xYieldPending) if >=."""
        unblocked = event_list.end.next.owner  # listGET_OWNER_OF_HEAD_ENTRY
        current = self.current
        assert unblocked is not None and current is not None
        list_remove(unblocked.event_item)
        if self.scheduler_suspended == 0:
            list_remove(unblocked.generic_item)
            priority = unblocked.priority  # prvAddTaskToReadyList (a macro in tasks.c)
            if priority > self.top_ready_priority:
                self.top_ready_priority = priority
            self.ready_lists[priority].insert_end(unblocked.generic_item)
            self.observer.moved_to_ready(unblocked, self.clock.now)
            if self.trace is not None:
                self.trace_state(unblocked)
        else:
            self.pending_ready_list.insert_end(unblocked.event_item)
        if unblocked.priority >= current.priority:
            self.yield_pending = True
            return True
        return False

    def place_on_event_list(self, event_list: XList[TCB], ticks_to_wait: int) -> None:
        """vTaskPlaceOnEventList: priority-ordered waiter; portMAX_DELAY -> suspended list.

        The running task's event item must be in no list yet: 7.6.0's vListInsert of an
        item still listed links it to itself (corrupting its list), which the model does
        not follow; it raises the diagnosis of :meth:`listed_twice_error` instead.
        """
        current = self.current
        assert current is not None, "no current task"
        item = current.event_item
        if item.container is not None:
            raise self.listed_twice_error(event_list, item.container)
        event_list.insert(item)
        list_remove(current.generic_item)
        if ticks_to_wait == PORT_MAX_DELAY:
            self.suspended_list.insert_end(current.generic_item)
        else:
            self.add_current_task_to_delayed_list((self.tick_count + ticks_to_wait) & TICK_MASK)

    def listed_twice_error(
        self, event_list: XList[TCB], listed_in: XList[TCB]
    ) -> ZeroTimeLoopError | KernelAssertError:
        """The error when the running task would wait on ``event_list`` while its event
        item is still in ``listed_in`` (what 7.6.0 does next, the model cannot follow).

        Under the caller's vTaskSuspendAll (nested in the loop's own) this is the second pass
        of a queue call's loop that blocked with the scheduler suspended
        (:meth:`require_queue_block_allowed`). V7.6.0 never returns from that call: this
        pass's vListInsert links the item to itself and the next pass's vListInsert walks
        that self-link for ever, the scheduler and the queue locked (only interrupts run,
        and every tick is pended). Kernel code takes no time in the model, so the call is a
        loop at one cycle: a :class:`ZeroTimeLoopError`.

        Otherwise the task was made ready while it still waited on an event, which 7.6.0
        allows in one way: a mutex given by a task that does not hold it disinherits the
        holder, and vTaskPriorityDisinherit moves the holder to a ready list from wherever it
        was, blocked or not. Its queue call then blocks again with its item still listed:
        a :class:`KernelAssertError` (the lists are left as they were).
        """
        task = self.running_task().name
        if self.scheduler_suspended > 1:  # the queue call's loop suspends it once itself
            return ZeroTimeLoopError(
                f"task {task!r}: blocks while the scheduler is suspended: FreeRTOS 7.6.0 "
                "never returns from this call (its loop vListInserts the task's event item, "
                f"already in {listed_in.name}, a second time, then spins in vListInsert for "
                f"ever): a loop at tick {self.systicks} (cycle {self.clock.now}) without "
                "virtual time advancing (a strict kernel reports it when the call first blocks)"
            )
        return self.misuse(
            "vTaskPlaceOnEventList",
            f"task {task!r} would wait on {event_list.name} while its event item is still in "
            f"{listed_in.name} (it was made ready while waiting, as a mutex given by a task "
            "that does not hold it does to a blocked holder): 7.6.0 corrupts the list here",
        )

    def place_on_event_list_restricted(self, event_list: XList[TCB], ticks_to_wait: int) -> None:
        """vTaskPlaceOnEventListRestricted: waiter at the end, always on a delayed list."""
        current = self.current
        assert current is not None, "no current task"
        event_list.insert_end(current.event_item)
        list_remove(current.generic_item)
        self.add_current_task_to_delayed_list((self.tick_count + ticks_to_wait) & TICK_MASK)

    def set_timeout_state(self) -> TimeOut:
        """vTaskSetTimeOutState."""
        return (self.num_overflows, self.tick_count)

    def check_for_timeout(self, timeout: TimeOut, ticks_to_wait: int) -> tuple[bool, TimeOut, int]:
        """xTaskCheckForTimeOut: (timed out, new time-out state, ticks still to wait)."""
        if ticks_to_wait == PORT_MAX_DELAY:
            return False, timeout, ticks_to_wait
        overflow_count, time_on_entering = timeout
        now = self.tick_count
        if self.num_overflows != overflow_count and now >= time_on_entering:
            return True, timeout, ticks_to_wait
        elapsed = (now - time_on_entering) & TICK_MASK
        if elapsed < ticks_to_wait:
            return False, self.set_timeout_state(), ticks_to_wait - elapsed
        return True, timeout, ticks_to_wait

    # ----------------------------------------------------------- scheduling

    def switch_context(self) -> None:
        """vTaskSwitchContext as the PendSV runs it (traced as switch or resched)."""
        previous = self.current
        assert previous is not None, "no current task"
        selected = previous
        if self.scheduler_suspended:
            self.yield_pending = True
        else:
            self.yield_pending = False
            top = self.top_ready_priority
            ready_lists = self.ready_lists
            while not ready_lists[top].length:
                if not top:  # taskSELECT_HIGHEST_PRIORITY_TASK's configASSERT( uxTopReadyPriority )
                    raise self.misuse("vTaskSwitchContext", "no task is ready, not even IDLE")
                top -= 1
            self.top_ready_priority = top
            # listGET_OWNER_OF_NEXT_ENTRY, written out (it is a macro in list.h too)
            ready = ready_lists[top]
            index = ready.index.next
            if index is ready.end:
                index = index.next
            ready.index = index
            owner = index.owner
            assert owner is not None
            selected = owner
        if selected is not previous:
            self.context_switches += 1
            still_ready = previous.generic_item.container is self.ready_lists[previous.priority]
            self.observer.task_switched(previous, selected, still_ready, self.clock.now)
            if not still_ready and self.trace is not None:
                self.trace_state(previous)
        if self.trace is not None:
            if selected is previous:
                self.emit("resched", {})
            else:
                self.emit("switch", {"from": previous.name, "to": selected.name})
        self.current = selected

    def yield_within_api(self) -> bool:
        """portYIELD_WITHIN_API: the PendSV runs at once (kernel code takes no time).

        True when another task was selected: the calling kernel generator must then
        ``yield Signal.SWITCHED`` (it resumes there when its task runs again). Outside a
        task body (:meth:`run_now`) there is nothing to switch: only xYieldPending is set.
        """
        if self.no_switch_depth:
            self.yield_pending = True
            return False
        caller = self.current
        self.switch_context()
        return self.current is not caller

    def _yield_gen(self) -> KernelGen:
        if self.yield_within_api():
            yield SWITCHED

    def increment_tick(self) -> bool:
        """xTaskIncrementTick: tick (swap lists on wrap), wake due tasks, time slicing."""
        switch_required = False
        if self.scheduler_suspended == 0:
            tick = (self.tick_count + 1) & TICK_MASK
            self.tick_count = tick
            if tick == 0:
                self._switch_delayed_lists()
            current = self.current
            assert current is not None, "no current task"
            ready_lists = self.ready_lists
            if tick >= self.next_task_unblock_time:
                # wake every task due by now (prvAddTaskToReadyList written out, as in C)
                delayed = self.delayed_list
                current_priority = current.priority
                while True:
                    if not delayed.length:
                        self.next_task_unblock_time = PORT_MAX_DELAY
                        break
                    head = delayed.end.next
                    wake = head.value
                    if tick < wake:
                        self.next_task_unblock_time = wake
                        break
                    tcb = head.owner
                    assert tcb is not None
                    list_remove(head)
                    if tcb.event_item.container is not None:
                        list_remove(tcb.event_item)
                    priority = tcb.priority
                    if priority > self.top_ready_priority:
                        self.top_ready_priority = priority
                    ready_lists[priority].insert_end(head)
                    self.observer.moved_to_ready(tcb, self.clock.now)
                    if self.trace is not None:
                        self.trace_state(tcb)
                    if priority >= current_priority:
                        switch_required = True
            if ready_lists[current.priority].length > 1 and self.config.use_time_slicing:
                switch_required = True
        else:
            self.pended_ticks += 1
        return switch_required or self.yield_pending

    def _switch_delayed_lists(self) -> None:
        """taskSWITCH_DELAYED_LISTS at the tick wrap."""
        self.delayed_list, self.overflow_delayed_list = (
            self.overflow_delayed_list,
            self.delayed_list,
        )
        self.num_overflows += 1
        self.reset_next_task_unblock_time()

    def reset_next_task_unblock_time(self) -> None:
        """xNextTaskUnblockTime from the head of the delayed list (portMAX_DELAY if empty)."""
        delayed = self.delayed_list
        self.next_task_unblock_time = delayed.head().value if delayed.length else PORT_MAX_DELAY

    # ------------------------------------------------- scheduler suspension

    def suspend_all(self) -> None:
        """vTaskSuspendAll."""
        self.scheduler_suspended += 1

    def resume_all_no_yield(self) -> bool:
        """xTaskResumeAll up to its portYIELD_WITHIN_API; True (xAlreadyYielded) if it yields.

        Moves the pending-ready tasks and replays the pended ticks. When it returns True the
        caller performs the yield: ``if kernel.yield_within_api(): yield Signal.SWITCHED``.
        The pattern ``if (xTaskResumeAll() == pdFALSE) portYIELD_WITHIN_API();`` therefore
        is this call followed by one yield either way.
        """
        if not self.scheduler_suspended:
            raise self.misuse("xTaskResumeAll", "the scheduler is not suspended")
        self.scheduler_suspended -= 1
        if self.scheduler_suspended or not self.current_number_of_tasks:
            return False
        pending = self.pending_ready_list
        if pending.length:
            current_priority = self.running_task().priority
            while pending.length:
                tcb = pending.head_owner()
                list_remove(tcb.event_item)
                list_remove(tcb.generic_item)
                self.add_task_to_ready_list(tcb)
                if tcb.priority >= current_priority:
                    self.yield_pending = True
        while self.pended_ticks:
            if self.increment_tick():
                self.yield_pending = True
            self.pended_ticks -= 1
        return self.yield_pending and self.scheduler_running

    def resume_all_gen(self) -> Generator[Signal, None, bool]:
        """xTaskResumeAll: move pending-ready tasks, replay pended ticks, maybe yield."""
        if not self.resume_all_no_yield():
            return False
        if self.yield_within_api():
            yield SWITCHED
        return True

    def resume_all(self) -> KernelCall:
        """xTaskResumeAll for a task body: returns True if it already yielded."""
        self.require_task_context("xTaskResumeAll")
        return CodeCall("xTaskResumeAll", self.resume_all_gen())

    # ------------------------------------------------------------- the heap

    def malloc_gen(self, size: int) -> Generator[Signal, None, int | None]:
        """pvPortMalloc inside vTaskSuspendAll / xTaskResumeAll (heap_1, 2 and 4)."""
        self.suspend_all()
        address = self.heap.malloc(size)
        self.observer.heap_allocated(self.heap.free_bytes(), self.clock.now)  # traceMALLOC
        if self.trace is not None:
            self.emit("heap", {"free_heap": self.heap.free_bytes()})
        yield from self.resume_all_gen()
        return address

    def free_gen(self, address: int | None) -> KernelGen:
        """vPortFree inside vTaskSuspendAll / xTaskResumeAll."""
        self.suspend_all()
        self.heap.free(address)
        if self.trace is not None:
            self.emit("heap", {"free_heap": self.heap.free_bytes()})
        yield from self.resume_all_gen()

    def run_now(self, gen: Generator[Signal, None, ResultT]) -> ResultT:
        """Run kernel code to completion outside a task body: any yield stays pending."""
        self.no_switch_depth += 1
        try:
            gen.send(None)
        except StopIteration as stop:
            result: ResultT = stop.value
            return result
        finally:
            self.no_switch_depth -= 1
        gen.close()
        raise self.misuse("kernel call", "this call blocks: yield it from a task body")

    # ------------------------------------------------------- task creation

    def create_task_gen(
        self,
        body: Callable[[], TaskBody] | None,
        name: str,
        stack_words: int,
        priority: int,
        kernel_main: KernelGen | None = None,
    ) -> Generator[Signal, None, TCB | None]:
        """xTaskGenericCreate: TCB then stack from the heap; None when out of memory."""
        self._check_priority("xTaskCreate", priority)
        if stack_words < 1:
            raise self.misuse("xTaskCreate", f"stack depth {stack_words} words")
        tcb_address = yield from self.malloc_gen(self.config.tcb_size)
        if tcb_address is None:
            return None
        stack_address = yield from self.malloc_gen(stack_words * STACK_WORD_SIZE)
        if stack_address is None:
            yield from self.free_gen(tcb_address)
            return None
        kernel_name = name[: self.config.max_task_name_len - 1]
        high_water = self.stack_profile.get(kernel_name, frame_high_water_mark(stack_words))
        tcb = TCB(kernel_name, priority, stack_words, self.config.max_priorities, high_water)
        tcb.tcb_address = tcb_address
        tcb.stack_address = stack_address
        tcb.main = kernel_main if kernel_main is not None else self._task_main(tcb, body)
        self.current_number_of_tasks += 1
        if self.current is None or (
            not self.scheduler_running and self.current.priority <= priority
        ):
            self.current = tcb
        self.task_number += 1
        tcb.number = self.task_number
        self.observer.task_created(tcb, self.clock.now)
        self.add_task_to_ready_list(tcb)
        if self.trace is not None:
            self.emit(
                "create",
                {
                    "kind": "task" if kernel_main is None else "kernel_task",
                    "name": tcb.name,
                    "priority": tcb.priority,
                    "number": tcb.number,
                    "free_heap": self.heap.free_bytes(),
                },
            )
        if (
            self.scheduler_running
            and self.running_task().priority < priority
            and self.yield_within_api()
        ):
            yield SWITCHED
        return tcb

    def create_task(
        self,
        body: Callable[[], TaskBody],
        name: str,
        stack_words: int,
        priority: int,
    ) -> TCB | None:
        """xTaskCreate from start-up code; ``body()`` makes the task's generator.

        Returns None (errCOULD_NOT_ALLOCATE_REQUIRED_MEMORY) when the heap is exhausted.
        """
        return self.run_now(self.create_task_gen(body, name, stack_words, priority))

    def task_create(
        self,
        body: Callable[[], TaskBody],
        name: str,
        stack_words: int,
        priority: int,
    ) -> KernelCall:
        """xTaskCreate from a running task (it may switch to the new task)."""
        self.require_task_context("xTaskCreate")
        return CodeCall("xTaskCreate", self.create_task_gen(body, name, stack_words, priority))

    def _task_main(self, tcb: TCB, body_factory: Callable[[], TaskBody] | None) -> KernelGen:
        """Run a task body: each yielded KernelCall runs here, its result goes back in."""
        return self.run_user_code(tcb, None, body_factory)

    def run_user_code(
        self,
        tcb: TCB,
        body: TaskBody | None,
        body_factory: Callable[[], TaskBody] | None = None,
    ) -> KernelGen:
        """Drive user code that yields KernelCalls until it returns (task or callback).

        A task passes ``body_factory``: its body is made when the task first runs, and
        returning from it is prvTaskExitError. (One generator serves both, so a task's
        code runs one ``yield from`` level less deep.)
        """
        if body is None:
            assert body_factory is not None
            body = body_factory()
        value: Any = None
        while True:
            try:
                call = body.send(value)
            except StopIteration:
                break
            # count_step written out (once per kernel call: the hottest path there is); user
            # code runs inside Kernel.resume, at one cycle, which starts the count of a new one
            steps = self._steps + 1
            self._steps = steps
            if steps > self.zero_time_budget:
                raise self.zero_time_error()
            try:  # the call's kind by its exact class, the most frequent first
                if type(call) is DoneCall:
                    value = call.result
                elif type(call) is CodeCall:
                    value = yield from call.gen
                elif type(call) is ComputeCall:
                    if self.fast_forward and self.clock.compute_undisturbed(call.cycles):
                        self._steps_cycle = self.clock.now  # a new cycle: a new count
                        self._steps = 0
                    else:  # Kernel._consume_gen written out
                        current = self.current
                        assert current is not None, "no current task"
                        current.remaining_cycles = call.cycles
                        while current.remaining_cycles != 0:
                            yield CONSUME
                    value = None
                elif type(call) is YieldCall:
                    value = None
                    if self.yield_within_api():
                        yield SWITCHED
                else:
                    raise KernelAssertError(
                        f"task {tcb.name!r}: yielded {call!r}, which is not a kernel call"
                    )
            except (KernelAssertError, ZeroTimeLoopError) as error:
                if not isinstance(call, KernelCall):
                    raise
                text = str(error).removeprefix(f"task {tcb.name!r}: ")
                raise type(error)(f"task {tcb.name!r}: {call.name}: {text}") from None
        if body_factory is not None:
            raise self.misuse("prvTaskExitError", f"the body of task {tcb.name!r} returned")

    # ------------------------------------------------------------ task API

    def handle(self, task: TCB | None) -> TCB:
        """prvGetTCBFromHandle: NULL is the running task."""
        return task if task is not None else self.running_task()

    def delay(self, ticks: int) -> KernelCall:
        """vTaskDelay(ticks): wake at now + ticks; 0 only yields.

        Under vTaskSuspendAll (7.6.0 has no check) the task goes on the delayed list, the
        PendSV only sets xYieldPending and the task runs on until xTaskResumeAll; strict
        raises there, as V8.0.0's configASSERT( uxSchedulerSuspended == 0 ) does.
        """
        if self.isr_depth:
            self.require_task_context("vTaskDelay")
        if ticks == 0:  # only portYIELD_WITHIN_API: the dispatcher runs it, no generator
            return DELAY_ZERO
        self._check_ticks("vTaskDelay", "delay", ticks)
        return CodeCall("vTaskDelay", self._delay_gen(ticks))

    def _delay_gen(self, ticks: int) -> KernelGen:
        """vTaskDelay of ``ticks`` > 0 (a delay of 0 is :data:`DELAY_ZERO`)."""
        self.require_blocking_context("vTaskDelay")
        if self.scheduler_suspended and self.strict:
            raise self.misuse("vTaskDelay", "delays while the scheduler is suspended")
        self.suspend_all()
        time_to_wake = (self.tick_count + ticks) & TICK_MASK
        self._remove_current_from_ready_list()
        self.add_current_task_to_delayed_list(time_to_wake)
        already_yielded = yield from self.resume_all_gen()
        if not already_yielded and self.yield_within_api():
            yield SWITCHED

    def delay_until(self, previous_wake_time: int, increment: int) -> KernelCall:
        """vTaskDelayUntil: returns the new *pxPreviousWakeTime (ticks).

        Under vTaskSuspendAll: as :meth:`delay` (strict raises, as V8.0.0 does).
        """
        self.require_task_context("vTaskDelayUntil")
        self._check_ticks("vTaskDelayUntil", "increment", increment)
        return CodeCall("vTaskDelayUntil", self._delay_until_gen(previous_wake_time, increment))

    def _delay_until_gen(self, previous: int, increment: int) -> Generator[Signal, None, int]:
        self.require_blocking_context("vTaskDelayUntil")
        if self.scheduler_suspended and self.strict:
            raise self.misuse("vTaskDelayUntil", "delays while the scheduler is suspended")
        self.suspend_all()
        now = self.tick_count
        time_to_wake = (previous + increment) & TICK_MASK
        if now < previous:
            should_delay = previous > time_to_wake > now
        else:
            should_delay = time_to_wake < previous or time_to_wake > now
        if should_delay:
            self._remove_current_from_ready_list()
            self.add_current_task_to_delayed_list(time_to_wake)
        already_yielded = yield from self.resume_all_gen()
        if not already_yielded and self.yield_within_api():
            yield SWITCHED
        return time_to_wake

    def task_yield(self) -> KernelCall:
        """taskYIELD."""
        self.require_task_context("taskYIELD")
        return CodeCall("taskYIELD", self._yield_gen())

    def task_suspend(self, task: TCB | None = None) -> KernelCall:
        """vTaskSuspend(task or NULL for self)."""
        self.require_task_context("vTaskSuspend")
        return CodeCall("vTaskSuspend", self._suspend_gen(task))

    def _suspend_gen(self, task: TCB | None) -> KernelGen:
        tcb = self.handle(task)
        self._check_alive("vTaskSuspend", tcb)
        self._leave_ready(tcb)
        list_remove(tcb.generic_item)
        if tcb.event_item.container is not None:
            list_remove(tcb.event_item)
        self.suspended_list.insert_end(tcb.generic_item)
        if tcb is not self.current and self.trace is not None:
            self.trace_state(tcb)
        if tcb is self.current and self.yield_within_api():
            yield SWITCHED

    def _leave_ready(self, tcb: TCB) -> None:
        """Tell the observer that a ready task, not the running one, leaves its ready list."""
        if tcb is not self.current and tcb.generic_item.container is self.ready_lists[tcb.priority]:
            self.observer.left_ready(tcb, self.clock.now)

    def _check_alive(self, call: str, tcb: TCB) -> None:
        container = tcb.generic_item.container
        if container is None or container is self.tasks_waiting_termination:
            raise self.misuse(call, f"task {tcb.name!r} has been deleted")

    def task_is_suspended(self, tcb: TCB) -> bool:
        """prvTaskIsTaskSuspended: suspended, not pending ready, not waiting on an event."""
        return (
            tcb.generic_item.container is self.suspended_list
            and tcb.event_item.container is not self.pending_ready_list
            and tcb.event_item.container is None
        )

    def task_resume(self, task: TCB) -> KernelCall:
        """vTaskResume: yields when the resumed priority >= the caller's (7.6.0)."""
        self.require_task_context("vTaskResume")
        return CodeCall("vTaskResume", self._resume_gen(task))

    def _resume_gen(self, tcb: TCB) -> KernelGen:
        if tcb is not self.current and self.task_is_suspended(tcb):
            list_remove(tcb.generic_item)
            self.add_task_to_ready_list(tcb)
            if tcb.priority >= self.running_task().priority and self.yield_within_api():
                yield SWITCHED

    def resume_from_isr(self, task: TCB) -> bool:
        """xTaskResumeFromISR: True if a yield is required (no xYieldPending in 7.6.0)."""
        self.require_isr_context("xTaskResumeFromISR")
        if not self.task_is_suspended(task):
            return False
        if self.scheduler_suspended:
            self.pending_ready_list.insert_end(task.event_item)
            return False
        yield_required = task.priority >= self.running_task().priority
        list_remove(task.generic_item)
        self.add_task_to_ready_list(task)
        return yield_required

    def priority_get(self, task: TCB | None = None) -> int:
        """uxTaskPriorityGet (an inherited priority is what it returns)."""
        return self.handle(task).priority

    def priority_set(self, task: TCB | None, priority: int) -> KernelCall:
        """vTaskPrioritySet (7.6.0 yield rules; the base priority under inheritance)."""
        self.require_task_context("vTaskPrioritySet")
        self._check_priority("vTaskPrioritySet", priority)
        return CodeCall("vTaskPrioritySet", self._priority_set_gen(task, priority))

    def _priority_set_gen(self, task: TCB | None, new_priority: int) -> KernelGen:
        tcb = self.handle(task)
        current = self.running_task()
        if tcb.base_priority == new_priority:
            return
        yield_required = False
        if new_priority > tcb.base_priority:
            if tcb is not current and new_priority >= current.priority:
                yield_required = True
        elif tcb is current:
            yield_required = True
        priority_on_entry = tcb.priority
        if tcb.base_priority == tcb.priority:
            tcb.priority = new_priority
        tcb.base_priority = new_priority
        tcb.event_item.value = self.config.max_priorities - new_priority
        if tcb.generic_item.container is self.ready_lists[priority_on_entry]:
            list_remove(tcb.generic_item)
            self.add_task_to_ready_list(tcb)
        if yield_required and self.yield_within_api():
            yield SWITCHED

    def task_delete(self, task: TCB | None = None) -> KernelCall:
        """vTaskDelete: 'D' until the idle task frees its TCB and stack."""
        self.require_task_context("vTaskDelete")
        return CodeCall("vTaskDelete", self._delete_gen(task))

    def _delete_gen(self, task: TCB | None) -> KernelGen:
        tcb = self.handle(task)
        self._check_alive("vTaskDelete", tcb)
        self._leave_ready(tcb)
        list_remove(tcb.generic_item)
        if tcb.event_item.container is not None:
            list_remove(tcb.event_item)
        self.tasks_waiting_termination.insert_end(tcb.generic_item)
        self.tasks_deleted += 1
        self.task_number += 1
        if self.trace is not None:
            self.emit("deleted", {"victim": tcb.name})
            if tcb is not self.current:
                self.trace_state(tcb)
        if tcb is self.current and self.yield_within_api():
            yield SWITCHED

    def check_tasks_waiting_termination(self) -> KernelGen:
        """prvCheckTasksWaitingTermination: free one deleted task's TCB and stack."""
        if not self.tasks_deleted:
            return
        self.suspend_all()
        list_is_empty = not self.tasks_waiting_termination.length
        yield from self.resume_all_gen()
        if list_is_empty:
            return
        tcb = self.tasks_waiting_termination.head_owner()
        list_remove(tcb.generic_item)
        self.current_number_of_tasks -= 1
        self.tasks_deleted -= 1
        yield from self.free_gen(tcb.stack_address)
        yield from self.free_gen(tcb.tcb_address)
        if tcb.main is not None:
            tcb.main.close()

    def tick_count_get(self) -> int:
        """xTaskGetTickCount (the kernel's count; it stands still while suspended)."""
        return self.tick_count

    def tick_count_from_isr(self) -> int:
        """xTaskGetTickCountFromISR."""
        self.require_isr_context("xTaskGetTickCountFromISR")
        return self.tick_count

    def task_state(self, task: TCB | None = None) -> TaskState:
        """eTaskGetState."""
        tcb = self.handle(task)
        if tcb is self.current:
            return TaskState.RUNNING
        return self.waiting_state(tcb)[0]

    def waiting_state(self, tcb: TCB) -> tuple[TaskState, str | None, int | None]:
        """eTaskGetState's answer from ``tcb``'s lists alone (never RUNNING), the event list
        it waits in (its name, e.g. ``xSerialReceive.xTasksWaitingToReceive``) and the tick
        count at which it wakes (None: no timeout)."""
        container = tcb.generic_item.container
        event = tcb.event_item.container
        on = None if event is None or event is self.pending_ready_list else event.name
        if container is self.delayed_list or container is self.overflow_delayed_list:
            return TaskState.BLOCKED, on, tcb.generic_item.value
        if container is self.suspended_list:
            return (TaskState.SUSPENDED if event is None else TaskState.BLOCKED), on, None
        if container is self.tasks_waiting_termination or container is None:
            return TaskState.DELETED, None, None
        return TaskState.READY, None, None

    def trace_state(self, tcb: TCB) -> None:
        """A ``state`` event for ``tcb``, which is not (or no longer) running: ``state``
        ready, blocked, suspended or deleted, ``on`` the event list it waits in, ``wake_tick``
        the tick count of its timeout (callers test ``self.trace`` first)."""
        state, on, wake_tick = self.waiting_state(tcb)
        self.emit(
            "state", {"subject": tcb.name, "state": state.value, "on": on, "wake_tick": wake_tick}
        )

    def task_table(self) -> list[tuple[TCB, TaskState]]:
        """Every task that exists and its eTaskGetState, in task-number order; reads the
        lists without moving a cursor (unlike :meth:`system_state`), for a debugger view."""
        lists = [
            *self.ready_lists,
            self.delayed_list,
            self.overflow_delayed_list,
            self.suspended_list,
            self.tasks_waiting_termination,
        ]
        tasks = [item.owner for task_list in lists for item in task_list.items()]
        numbered = sorted((tcb for tcb in tasks if tcb is not None), key=lambda tcb: tcb.number)
        return [(tcb, self.task_state(tcb)) for tcb in numbered]

    def waits_forever(self, task: TCB) -> bool:
        """The task is in xSuspendedTaskList: suspended, or blocked with no timeout
        (portMAX_DELAY with INCLUDE_vTaskSuspend): only another task or an ISR can wake it."""
        return task.generic_item.container is self.suspended_list

    def stack_high_water_mark(self, task: TCB | None = None) -> int:
        """uxTaskGetStackHighWaterMark in words, from the stack profile.

        The model cannot measure stack use: a task's figure is ``stack_profile[name]``,
        or the untouched-frame value of a task that never ran deeper than its start.
        """
        return self.handle(task).stack_high_water

    def free_heap_size(self) -> int:
        """xPortGetFreeHeapSize in bytes."""
        return self.heap.free_bytes()

    # ----------------------------------------------------------- vTaskList

    def task_list(self) -> KernelCall:
        """vTaskList: returns the exact text (empty if its buffer cannot be allocated)."""
        self.require_task_context("vTaskList")
        return CodeCall("vTaskList", self._task_list_gen())

    def _task_list_gen(self) -> Generator[Signal, None, str]:
        size = self.current_number_of_tasks * TASK_STATUS_SIZE
        address = yield from self.malloc_gen(size)
        if address is None:
            return ""
        self.suspend_all()
        rows = self.system_state()
        yield from self.resume_all_gen()
        text = "".join(
            f"{tcb.name}\t\t{_STATE_CHARS[state]}\t{tcb.priority}\t"
            f"{tcb.stack_high_water}\t{tcb.number}\r\n"
            for tcb, state in rows
        )
        yield from self.free_gen(address)
        return text

    def system_state(self) -> list[tuple[TCB, TaskState]]:
        """uxTaskGetSystemState's walk: every list in vTaskList order (rotates cursors)."""
        rows: list[tuple[TCB, TaskState]] = []
        for priority in range(self.config.max_priorities - 1, -1, -1):
            _list_within_single_list(rows, self.ready_lists[priority], TaskState.READY)
        _list_within_single_list(rows, self.delayed_list, TaskState.BLOCKED)
        _list_within_single_list(rows, self.overflow_delayed_list, TaskState.BLOCKED)
        _list_within_single_list(rows, self.tasks_waiting_termination, TaskState.DELETED)
        _list_within_single_list(rows, self.suspended_list, TaskState.SUSPENDED)
        return rows

    # ------------------------------------------------- mutex priority rules

    def priority_inherit(self, holder: TCB | None) -> None:
        """vTaskPriorityInherit: a lower holder takes the caller's priority (not transitive)."""
        current = self.running_task()
        if holder is None or holder.priority >= current.priority:
            return
        holder.event_item.value = self.config.max_priorities - current.priority
        base = holder.base_priority
        if holder.generic_item.container is self.ready_lists[holder.priority]:
            list_remove(holder.generic_item)
            holder.priority = current.priority
            self.add_task_to_ready_list(holder)
        else:
            holder.priority = current.priority
        if self.trace is not None:
            self.emit("inherit", {"holder": holder.name, "base": base, "to": current.priority})

    def priority_disinherit(self, holder: TCB | None) -> None:
        """vTaskPriorityDisinherit: back to the base priority, at the end of that list."""
        if holder is None or holder.priority == holder.base_priority:
            return
        list_remove(holder.generic_item)
        if self.trace is not None:
            self.emit(
                "disinherit",
                {"holder": holder.name, "from": holder.priority, "to": holder.base_priority},
            )
        holder.priority = holder.base_priority
        holder.event_item.value = self.config.max_priorities - holder.priority
        self.add_task_to_ready_list(holder)


def _list_within_single_list(
    rows: list[tuple[TCB, TaskState]], task_list: XList[TCB], state: TaskState
) -> None:
    """prvListTaskWithinSingleList: get-next first, then 2nd .. last, then the first."""
    if not task_list.length:
        return
    first = task_list.get_owner_of_next_entry()
    while True:
        tcb = task_list.get_owner_of_next_entry()
        rows.append((tcb, state))
        if tcb is first:
            return
