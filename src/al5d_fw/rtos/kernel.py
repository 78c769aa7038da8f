"""The kernel as the ARM_CM3 port runs it: PendSV, SysTick, interrupts and CPU time.

:class:`Kernel` is the public entry point: create objects and tasks, start the scheduler,
then :meth:`Kernel.run_until` a CPU cycle. The clock's loop (:meth:`al5d_fw.clock.Clock.run`)
moves time; the kernel is its processor: it handles the events and runs the running task's
code between them. Kernel code takes no virtual time; a task spends time only in
:meth:`Kernel.compute` and the idle task waits for the next event. Interrupts are events on
the clock; a PendSV requested by any interrupt runs when the last interrupt of that instant
has returned (tail-chaining), as on the Cortex-M3.

Fast-forward: a SysTick that can only count (on time, no task due, no time slice, no pending
yield, no other event before it, before the run's end) counts the ones after it in one batch.
The event stream is the same as when every tick is stepped. :meth:`Kernel.next_activity`
tells the board's waits where the next thing that does more than count happens.

Example (a task fed by an ISR)::

    kernel = Kernel(FreeRTOSConfig())
    rx = kernel.queue_create(32, 1, "xSerialReceive")

    def scom() -> TaskBody:
        while True:
            ok, byte = yield rx.receive(PORT_MAX_DELAY)
            yield kernel.compute(2_000)

    kernel.create_task(scom, "SCOM", 256, 4)
    kernel.schedule_interrupt(150_000, lambda: rx.send_from_isr(b"x")[1])
    kernel.start_scheduler()
    kernel.run_until(10 * kernel.config.cycles_per_tick)
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Mapping

from al5d_fw.clock import Clock, Event
from al5d_fw.rtos.calls import (
    CONSUME,
    SWITCHED,
    CodeCall,
    ComputeCall,
    DoneCall,
    KernelAssertError,
    KernelCall,
    KernelGen,
    SchedulerNotRunningError,
    YieldCall,
)
from al5d_fw.rtos.config import FreeRTOSConfig
from al5d_fw.rtos.heap import Heap
from al5d_fw.rtos.observer import NO_OBSERVER, KernelObserver
from al5d_fw.rtos.queue import (
    Queue,
    QueueType,
    binary_semaphore_create_gen,
    counting_semaphore_create_gen,
    mutex_create_gen,
    queue_create_gen,
)
from al5d_fw.rtos.tasks import IDLE_PRIORITY, TICK_MASK, TaskKernel
from al5d_fw.rtos.tcb import TCB
from al5d_fw.rtos.timers import TIMER_SERVICE_NAME, Timer, TimerCallback, TimerService
from al5d_fw.rtos.trace import TraceSink

RANK_SYSTICK = 0
"""Clock rank of SysTick: it runs first among the events of its cycle."""
RANK_IRQ = 1
"""An interrupt raised at the same instant as others: it tail-chains before the PendSV."""
RANK_LATER = 2
"""An interrupt that arrives after the zero-time activity of its cycle has settled."""

InterruptHandler = Callable[[], bool]
"""An ISR: uses only FromISR calls; returns True to request a switch at its exit."""


@functools.lru_cache(maxsize=256, typed=True)
def _compute_call(cycles: int) -> ComputeCall:
    """The call of compute(cycles): it holds no state, so one object serves them all (the
    firmware computes a few fixed durations)."""
    return ComputeCall(cycles)  # run_user_code runs _consume_gen's code


class Kernel(TaskKernel):
    """A FreeRTOS V7.6.0 kernel on one Cortex-M3 with a shared virtual clock."""

    def __init__(
        self,
        config: FreeRTOSConfig,
        clock: Clock | None = None,
        heap: Heap | None = None,
        trace: TraceSink | None = None,
        fast_forward: bool = True,
        stack_profile: Mapping[str, int] | None = None,
        setup_timer_interrupt: Callable[[], None] | None = None,
        observer: KernelObserver = NO_OBSERVER,
        strict: bool = False,
    ) -> None:
        """``stack_profile``: task name -> stack high-water mark (words) vTaskList reports;
        ``setup_timer_interrupt``: the port's vPortSetupTimerInterrupt, called as the
        scheduler starts (a board programs its SysTick there); ``observer``: the trace hooks
        a run-time monitor implements (rtos.observer); ``strict``: also raise the
        configASSERT errors of later kernels that V7.6.0 does not have (docs/rtos.md, "As
        built (7.6.0) vs strict"); ``fast_forward``: take the shortcuts that leave the
        events as stepping makes them (inert SysTicks counted in batches, a computation no
        event can preempt ended at once: Clock.compute_undisturbed)."""
        super().__init__(config, clock, heap, trace, stack_profile, observer, strict, fast_forward)
        self._setup_timer_interrupt = setup_timer_interrupt
        self.timers = TimerService(self)
        self.critical_nesting = 0
        self.pendsv_pending = False
        self._tail_chaining = False
        self._cycles_per_tick = config.cycles_per_tick
        self._systick_event = Event(0, RANK_SYSTICK, -1, self._systick)
        self.timer_task: TCB | None = None
        self.clock.attach(self)

    # ------------------------------------------------------ object creation

    def _created(self, kind: str, name: str, created: object) -> None:
        if self.trace is not None:
            self.emit(
                "create",
                {
                    "kind": kind,
                    "name": name,
                    "ret": int(created is not None),
                    "free_heap": self.heap.free_bytes(),
                },
            )

    def queue_create(
        self, length: int, item_size: int, name: str = "", item_format: str | None = None
    ) -> Queue | None:
        """xQueueCreate (``item_format``: optional struct format of the items)."""
        queue = self.run_now(
            queue_create_gen(self, name, length, item_size, QueueType.BASE, item_format)
        )
        self._created("queue", name, queue)
        return queue

    def semaphore_create_binary(self, name: str = "", available: bool = False) -> Queue | None:
        """xSemaphoreCreateBinary (empty) or, with ``available``, vSemaphoreCreateBinary."""
        semaphore = self.run_now(binary_semaphore_create_gen(self, name, available))
        self._created("binary_semaphore", name, semaphore)
        return semaphore

    def semaphore_create_counting(
        self, max_count: int, initial_count: int, name: str = ""
    ) -> Queue | None:
        """xSemaphoreCreateCounting."""
        semaphore = self.run_now(
            counting_semaphore_create_gen(self, name, max_count, initial_count)
        )
        self._created("counting_semaphore", name, semaphore)
        return semaphore

    def mutex_create(self, name: str = "") -> Queue | None:
        """xSemaphoreCreateMutex (starts available)."""
        mutex = self.run_now(mutex_create_gen(self, name))
        self._created("mutex", name, mutex)
        return mutex

    def timer_create(
        self,
        name: str,
        period: int,
        auto_reload: bool,
        callback: TimerCallback,
        timer_id: object = None,
    ) -> Timer | None:
        """xTimerCreate (period in ticks); creates the command queue on first use."""
        timer = self.run_now(self.timers.create_gen(name, period, auto_reload, timer_id, callback))
        self._created("timer", name, timer)
        return timer

    def run_call(self, call: KernelCall) -> object:
        """Run a kernel call from start-up code (before the scheduler, or in no task)."""
        if isinstance(call, CodeCall):
            return self.run_now(call.gen)
        if isinstance(call, ComputeCall):
            return self.run_now(self._consume_gen(call.cycles))
        if isinstance(call, YieldCall):
            return self.run_now(self._yield_gen())
        if isinstance(call, DoneCall):
            return call.result
        raise self.misuse(call.name, "not a kernel call")

    # ------------------------------------------------------- scheduler start

    def end_scheduler(self) -> None:
        """vTaskEndScheduler for a system reset: the SysTick stops, no task runs again.

        The ARM_CM3 port of 7.6.0 leaves vPortEndScheduler empty; the model uses this when
        the board resets and discards the whole kernel (interrupts the board scheduled are the
        board's to cancel).
        """
        Clock.cancel(self._systick_event)

    def start_scheduler(self) -> bool:
        """vTaskStartScheduler: IDLE, the timer queue, Tmr Svc, then tick 0; False if no heap."""
        idle = self.run_now(
            self.create_task_gen(
                None,
                "IDLE",
                self.config.minimal_stack_words,
                IDLE_PRIORITY,
                kernel_main=self._idle_body(),
            )
        )
        if idle is None:
            return False
        self.idle_task = idle
        self.run_now(self.timers.check_for_valid_list_and_queue())
        if self.timers.queue is None:
            return False
        service = self.run_now(
            self.create_task_gen(
                None,
                TIMER_SERVICE_NAME,
                self.config.timer_task_stack_words,
                self.config.timer_task_priority,
                kernel_main=self.timers.task_body(),
            )
        )
        if service is None:
            return False
        self.timer_task = service
        self.scheduler_running = True
        self.tick_count = 0
        self.observer.scheduler_started(self.running_task(), self.clock.now)
        if self._setup_timer_interrupt is not None:
            self._setup_timer_interrupt()
        self.clock.reschedule(self._systick_event, self.clock.now + self._cycles_per_tick)
        if self.trace is not None:
            self.emit("start", {"free_heap": self.heap.free_bytes()})
        return True

    def _idle_body(self) -> KernelGen:
        """prvIdleTask: free deleted tasks, yield to other priority-0 tasks, wait.

        One iteration per event: the wait (the idle hook's time step) ends with the next
        event that interrupts the idle task.
        """
        idle = self.running_task()
        idle_list = self.ready_lists[IDLE_PRIORITY]
        while True:
            if self.tasks_deleted:
                yield from self.check_tasks_waiting_termination()
            if idle_list.length > 1 and self.yield_within_api():
                yield SWITCHED
            idle.remaining_cycles = None
            while idle.remaining_cycles is None:
                yield CONSUME

    # ------------------------------------------------------------ CPU time

    def compute(self, cycles: int) -> KernelCall:
        """The running task computes for ``cycles`` CPU cycles (interrupts may preempt)."""
        if self.isr_depth:
            self.require_task_context("compute")
        if cycles < 0:
            raise self.misuse("compute", f"{cycles} cycles")
        return _compute_call(cycles)

    def _consume_gen(self, cycles: int) -> KernelGen:
        """Consume ``cycles`` of CPU time, preempted by whatever interrupts it (for run_call:
        run_user_code has this code written out)."""
        tcb = self.current
        assert tcb is not None, "no current task"
        tcb.remaining_cycles = cycles
        while tcb.remaining_cycles != 0:
            yield CONSUME

    def enter_critical(self) -> None:
        """taskENTER_CRITICAL: interrupts wait until the matching exit."""
        self.critical_nesting += 1

    def exit_critical(self) -> KernelCall:
        """taskEXIT_CRITICAL: held-back interrupts (and their switches) run now."""
        if not self.critical_nesting:
            raise self.misuse("taskEXIT_CRITICAL", "not in a critical section")
        return CodeCall("taskEXIT_CRITICAL", self._exit_critical_gen())

    def _exit_critical_gen(self) -> KernelGen:
        self.critical_nesting -= 1
        if not self.critical_nesting:
            self.running_task().remaining_cycles = 0
            yield CONSUME

    # ---------------------------------------------------------- interrupts

    def schedule_interrupt(
        self, cycle: int, handler: InterruptHandler, rank: int = RANK_IRQ
    ) -> Event:
        """Raise ``handler`` at ``cycle`` (RANK_IRQ: with that instant's other interrupts)."""
        if rank < RANK_IRQ:
            raise ValueError("rank 0 is SysTick's")
        return self.clock.schedule(cycle, lambda: self._interrupt(handler), rank)

    def _interrupt(self, handler: InterruptHandler) -> None:
        """An interrupt event: run its handler; unless tail-chained, finish the instant."""
        self.isr_depth += 1
        name = getattr(handler, "__qualname__", repr(handler))
        if self.trace is not None:
            self.emit("isr", {"name": name})
        yield_requested = handler()
        if self.trace is not None:
            self.emit("isr_exit", {"name": name, "yield": yield_requested})
        if yield_requested:
            self.pendsv_pending = True
        self.isr_depth -= 1
        if not self._tail_chaining:
            self._finish_interrupts()

    def _finish_interrupts(self) -> None:
        """Tail-chain the interrupts raised at this instant, then run a pending PendSV."""
        clock = self.clock
        self._tail_chaining = True
        while (event := clock.pop_simultaneous(RANK_IRQ)) is not None:
            event.action()
        self._tail_chaining = False
        if self.pendsv_pending:
            self.pendsv_pending = False
            self.switch_context()

    def _systick(self) -> None:
        """SysTick_Handler: xTaskIncrementTick with interrupts masked; PendSV if asked.

        The timer runs freely: the next interrupt is due one period after this one was due,
        even when a critical section held this one back. Held back past that, the pending
        bit holds one interrupt only: the next is the first period boundary after now.
        (With fast-forward an inert tick never gets here: :meth:`take` counts it and the
        inert ones after it at once.)
        """
        clock = self.clock
        now = clock.now
        event = self._systick_event
        period = self._cycles_per_tick
        due = event.cycle + period
        if due <= now:
            due += ((now - due) // period + 1) * period
        clock.reschedule(event, due)
        self.systicks += 1
        self.isr_depth += 1
        switch_required = self.increment_tick()
        if self.trace is not None:
            self.emit("tick", {"switch_requested": int(switch_required)})
        if switch_required:
            self.pendsv_pending = True
        self.isr_depth -= 1
        self._finish_interrupts()

    # ---------------------------------------------------------- dispatcher

    def resume(self, now: int) -> int | None:
        """Run pxCurrentTCB's zero-time code until the running task consumes time: the cycle
        its computation ends, or None while it waits (the idle task).

        The code runs from ``now``: the zero-time budget's count (count_step) starts again
        here when ``now`` is a new cycle, and run_user_code only counts its calls. It runs
        at that one cycle, except for computations nothing can preempt: run_user_code lets
        the clock move to their end at once (Clock.compute_undisturbed), and starts a new
        count there."""
        if now != self._steps_cycle:
            self._steps_cycle = now
            self._steps = 0
        while True:
            tcb = self.current
            assert tcb is not None and tcb.main is not None
            if tcb.halted is not None:
                raise tcb.halted
            try:
                signal = tcb.main.send(None)
            except KernelAssertError as error:
                tcb.halted = error
                raise
            except Exception as error:
                tcb.halted = KernelAssertError(f"task {tcb.name!r} stopped: {error!r}")
                raise
            if signal is CONSUME:
                remaining = tcb.remaining_cycles
                return None if remaining is None else self.clock.now + remaining

    def run_until(self, cycle: int) -> None:
        """Run until the clock reaches ``cycle``; events at ``cycle`` itself have not run.

        The clock's loop (:meth:`Clock.run`) runs the events; the kernel is its processor
        (the methods below): between events it runs the running task's zero-time code.
        """
        if not self.scheduler_running:
            raise SchedulerNotRunningError("call start_scheduler() first")
        self.clock.run(cycle)

    # ------------------------------------------------- the clock's processor

    def masked(self) -> bool:
        """Inside a critical section: interrupts wait."""
        return self.critical_nesting > 0

    def take(self, event: Event, now: int, end: int | None) -> bool:
        """An event interrupts the running task at now: it keeps the cycles left (a waiting
        idle task's wait ends with the event), then the event's action runs (with
        fast-forward, an inert SysTick instead counts itself and the inert ones after it in
        one batch: :meth:`_fast_forward_ticks`).

        Afterwards the task's code resumes only when it has something to do: another task
        was selected, or its CPU time is used up (``remaining_cycles`` 0). A task still
        computing (its compute call, in run_user_code) would only yield Signal.CONSUME
        again, so resuming it changes nothing. Nor does resuming the idle task when
        :meth:`_idle_only_waits`:
        its loop would only set ``remaining_cycles`` back to None and wait again, so that is
        done here."""
        tcb = self.current
        assert tcb is not None
        tcb.remaining_cycles = 0 if end is None else end - now
        if not (
            event is self._systick_event
            and self.fast_forward
            and self.next_task_unblock_time - self.tick_count > 1  # no task wakes
            and self._fast_forward_ticks(tcb, now, end)
        ):
            event.action()
        if now >= self.observer.due:
            self.observer.check(now)
        if self.current is not tcb:
            return True
        if end is None and self._idle_only_waits(tcb):
            tcb.remaining_cycles = None
            return False
        return tcb.remaining_cycles == 0

    def elapse(self, now: int, end: int) -> None:
        """Time moved to ``now`` while the running task computes: ``end - now`` cycles left."""
        tcb = self.current
        assert tcb is not None
        tcb.remaining_cycles = end - now

    def run_for_ticks(self, ticks: int) -> None:
        """Run ``ticks`` more tick periods of virtual time."""
        self.run_until(self.clock.now + ticks * self._cycles_per_tick)

    def _idle_only_waits(self, tcb: TCB) -> bool:
        """Whether ``tcb`` is the idle task and one more round of its loop only waits.

        It has no deleted task to free and no other priority-0 task to yield to.
        """
        return (
            tcb is self.idle_task
            and not self.tasks_deleted
            and self.ready_lists[IDLE_PRIORITY].length <= 1
        )

    def _inert_ticks(self, tcb: TCB) -> int:
        """How many SysTicks from the next one on only count, ``tcb`` running (0: the next
        does more): no task wakes (xNextTaskUnblockTime), no tick wrap, no time slice,
        nothing pending, and ``tcb``, if it is the idle task, has no deleted task to free."""
        tick = self.tick_count
        count = self.next_task_unblock_time - tick - 1
        if TICK_MASK - tick < count:
            count = TICK_MASK - tick
        if count <= 0 or self.scheduler_suspended or self.yield_pending or self.pendsv_pending:
            return 0
        idle = tcb is self.idle_task
        if self.ready_lists[tcb.priority].length > 1 and (self.config.use_time_slicing or idle):
            return 0
        if idle and self.tasks_deleted:
            return 0
        return count

    def next_activity(self) -> int | None:
        """The cycle of the next thing that changes more than the tick count: the end of the
        running task's computation, a clock event other than the SysTick, or the first
        SysTick that is not inert (:meth:`_inert_ticks`); None if nothing ever will.

        Between two activities the board's state changes only by the ticks counted (and
        the registers computed from the clock: TC, STCURR), stepped or fast-forwarded."""
        cycles = [self.computation_end(), self.next_event(), self.next_active_tick()]
        return min((cycle for cycle in cycles if cycle is not None), default=None)

    def computation_end(self) -> int | None:
        """The cycle the running task's computation ends, or None while it waits (idle);
        now if its code is due to run before anything else."""
        tcb = self.current
        if tcb is None or tcb.remaining_cycles is None:
            return None
        return self.clock.now + tcb.remaining_cycles

    def next_event(self) -> int | None:
        """The cycle of the next clock event other than the SysTick, or None."""
        event = self.clock.next_except(self._systick_event)
        return None if event is None else event.cycle

    def next_active_tick(self) -> int | None:
        """The cycle of the first SysTick that does more than count (wakes a task, slices
        time, wraps the tick, runs a pending yield), or None when no SysTick is due."""
        systick = self._systick_event
        tcb = self.current
        if not self.scheduler_running or systick.cancelled or tcb is None:
            return None
        if systick.cycle < self.clock.now:  # held back by a critical section
            return self.clock.now
        return systick.cycle + self._inert_ticks(tcb) * self._cycles_per_tick

    def _fast_forward_ticks(self, tcb: TCB, now: int, end: int | None) -> bool:
        """Count a batch of inert SysTicks at once (the first one is due at ``now``), ``tcb``
        running, its computation due at ``end`` (None: the idle task waits).

        Inert: on time (not held back), no task wakes (xNextTaskUnblockTime), no tick wrap,
        no time slice, nothing pending, no other event before it, before the clock's
        horizon, and ``tcb`` neither ends its computation nor, as the idle task, has deleted
        tasks to free or another priority-0 task to yield to. Each tick is traced at its own
        cycle; the next SysTick is due one period after the last.

        False when this SysTick is not inert: the caller then runs it. Either way
        :meth:`take` decides afterwards whether the task's code resumes.
        """
        clock = self.clock
        event = self._systick_event
        if event.cycle != now:  # held back by a critical section: stepped
            return False
        count = self._inert_ticks(tcb)
        if count <= 0:
            return False
        cycles_per_tick = self._cycles_per_tick
        first = event.cycle
        limit = clock.horizon
        bound = limit - 1 if end is None or end > limit - 1 else end
        other = clock.peek()  # the SysTick is popped: the next other event
        if other is not None and other.cycle <= bound:
            bound = other.cycle - 1
        if self.observer.due <= bound:  # the observer's check comes with a stepped tick
            bound = self.observer.due - 1
        batch = (bound - first) // cycles_per_tick + 1
        if batch < count:
            if batch <= 0:
                return False
            count = batch
        last = first + (count - 1) * cycles_per_tick
        if self.trace is not None:
            for index in range(count):
                self.systicks += 1
                self.tick_count += 1
                self.emit("tick", {"switch_requested": 0}, first + index * cycles_per_tick)
        else:
            self.systicks += count
            self.tick_count += count
        clock.reschedule(event, last + cycles_per_tick)
        return True
