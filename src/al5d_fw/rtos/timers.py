"""timers.c of FreeRTOS V7.6.0: software timers and the timer service task "Tmr Svc".

Commands travel through the timer command queue (configTIMER_QUEUE_LENGTH items of 12
bytes). A callback is ``callback(timer)``; it may return a generator that yields
KernelCalls (it then runs inside Tmr Svc like task code; FreeRTOS says it must not block).
"""

from __future__ import annotations

import enum
from collections.abc import Callable, Generator
from dataclasses import dataclass
from typing import TYPE_CHECKING

from al5d_fw.rtos.calls import SWITCHED, KernelCall, KernelGen, Signal, TaskBody
from al5d_fw.rtos.config import TIMER_COMMAND_SIZE, TIMER_STRUCT_SIZE
from al5d_fw.rtos.list import XList, XListItem, list_remove
from al5d_fw.rtos.queue import SEND_TO_BACK, Queue, queue_create_gen
from al5d_fw.rtos.tasks import TICK_MASK

if TYPE_CHECKING:
    from al5d_fw.rtos.tasks import TaskKernel

PD_FAIL = 0
"""pdFAIL."""
TIMER_SERVICE_NAME = "Tmr Svc"
"""The timer task's name in V7.6.0."""

TimerCallback = Callable[["Timer"], TaskBody | None]
"""pxCallbackFunction."""


class TimerCommand(enum.Enum):
    """tmrCOMMAND_* of V7.6.0 (the FromISR calls send the same ids)."""

    START = 0
    STOP = 1
    CHANGE_PERIOD = 2
    DELETE = 3


@dataclass(frozen=True)
class TimerMessage:
    """xTIMER_MESSAGE: command id, value (a tick or a period), target timer."""

    command: TimerCommand
    value: int
    timer: Timer


class Timer:
    """xTIMER: name, period (ticks), auto-reload flag, ID, callback, list item (expiry)."""

    __slots__ = ("address", "auto_reload", "callback", "list_item", "name", "period", "timer_id")

    def __init__(
        self,
        name: str,
        period: int,
        auto_reload: bool,
        timer_id: object,
        callback: TimerCallback,
    ) -> None:
        self.name = name
        self.period = period
        self.auto_reload = auto_reload
        self.timer_id = timer_id
        self.callback = callback
        self.list_item: XListItem[Timer] = XListItem(self, 0)
        self.address: int | None = None

    def __repr__(self) -> str:
        return f"Timer({self.name!r}, period={self.period}, auto_reload={self.auto_reload})"


class TimerService:
    """The timer lists, the command queue and the body of the timer service task."""

    def __init__(self, kernel: TaskKernel) -> None:
        self.kernel = kernel
        self.current_timer_list: XList[Timer] = XList("xActiveTimerList1")
        self.overflow_timer_list: XList[Timer] = XList("xActiveTimerList2")
        self.queue: Queue | None = None
        self.last_time = 0

    # ------------------------------------------------------- creation

    def check_for_valid_list_and_queue(self) -> Generator[Signal, None, None]:
        """prvCheckForValidListAndQueue: create the command queue on first use."""
        if self.queue is None:
            self.queue = yield from queue_create_gen(
                self.kernel, "TmrQ", self.kernel.config.timer_queue_len, TIMER_COMMAND_SIZE
            )
            if self.queue is not None:
                self.queue.internal = True

    def create_gen(
        self,
        name: str,
        period: int,
        auto_reload: bool,
        timer_id: object,
        callback: TimerCallback,
    ) -> Generator[Signal, None, Timer | None]:
        """xTimerCreate: one block for the timer, then the command queue if first."""
        self._check_period("xTimerCreate", period)
        address = yield from self.kernel.malloc_gen(TIMER_STRUCT_SIZE)
        if address is None:
            return None
        yield from self.check_for_valid_list_and_queue()
        timer = Timer(name, period, auto_reload, timer_id, callback)
        timer.address = address
        return timer

    def _check_period(self, call: str, period: int) -> None:
        """configASSERT( xTimerPeriodInTicks > 0 ) for a 32-bit period in ticks."""
        if not 0 < period <= TICK_MASK:
            raise self.kernel.misuse(call, f"period {period} ticks")

    def is_active(self, timer: Timer) -> bool:
        """xTimerIsTimerActive."""
        return timer.list_item.container is not None

    # ------------------------------------------------------- commands

    def command(
        self, call: str, timer: Timer, command: TimerCommand, value: int, block_ticks: int
    ) -> KernelCall:
        """xTimerGenericCommand from a task: PD_PASS, or PD_FAIL (queue full / absent)."""
        self.kernel.require_task_context(call)
        gen = self._command_gen(timer, command, value, block_ticks)
        return self.kernel.traced_call(call, timer.name, gen)

    def _command_gen(
        self, timer: Timer, command: TimerCommand, value: int, block_ticks: int
    ) -> Generator[Signal, None, int]:
        if self.queue is None:
            return PD_FAIL
        kernel = self.kernel
        if not kernel.scheduler_running or kernel.scheduler_suspended:
            block_ticks = 0
        message = TimerMessage(command, value, timer)
        return (yield from self.queue.generic_send(message, block_ticks, SEND_TO_BACK))

    def start(self, timer: Timer, block_ticks: int = 0) -> KernelCall:
        """xTimerStart: expiry = the caller's tick + period."""
        tick = self.kernel.tick_count
        return self.command("xTimerStart", timer, TimerCommand.START, tick, block_ticks)

    def reset(self, timer: Timer, block_ticks: int = 0) -> KernelCall:
        """xTimerReset (a start command in V7.6.0)."""
        tick = self.kernel.tick_count
        return self.command("xTimerReset", timer, TimerCommand.START, tick, block_ticks)

    def stop(self, timer: Timer, block_ticks: int = 0) -> KernelCall:
        """xTimerStop."""
        return self.command("xTimerStop", timer, TimerCommand.STOP, 0, block_ticks)

    def change_period(self, timer: Timer, period: int, block_ticks: int = 0) -> KernelCall:
        """xTimerChangePeriod: restarts the timer from the command's processing tick.

        7.6.0 asserts the period (> 0) when Tmr Svc processes the command; the model asserts
        at the call, which names the caller.
        """
        self._check_period("xTimerChangePeriod", period)
        return self.command(
            "xTimerChangePeriod", timer, TimerCommand.CHANGE_PERIOD, period, block_ticks
        )

    def command_from_isr(
        self, call: str, timer: Timer, command: TimerCommand, value: int
    ) -> tuple[int, bool]:
        """xTimerGenericCommand from an ISR: (PD_PASS or PD_FAIL, woken)."""
        self.kernel.require_isr_context(call)
        result = (PD_FAIL, False)
        if self.queue is not None:
            result = self.queue.generic_send_from_isr(
                TimerMessage(command, value, timer), SEND_TO_BACK
            )
        self.kernel.trace_op(call, timer.name, result)
        return result

    def start_from_isr(self, timer: Timer) -> tuple[int, bool]:
        """xTimerStartFromISR."""
        tick = self.kernel.tick_count
        return self.command_from_isr("xTimerStartFromISR", timer, TimerCommand.START, tick)

    def reset_from_isr(self, timer: Timer) -> tuple[int, bool]:
        """xTimerResetFromISR."""
        tick = self.kernel.tick_count
        return self.command_from_isr("xTimerResetFromISR", timer, TimerCommand.START, tick)

    def stop_from_isr(self, timer: Timer) -> tuple[int, bool]:
        """xTimerStopFromISR."""
        return self.command_from_isr("xTimerStopFromISR", timer, TimerCommand.STOP, 0)

    def change_period_from_isr(self, timer: Timer, period: int) -> tuple[int, bool]:
        """xTimerChangePeriodFromISR (the period is checked as in :meth:`change_period`)."""
        self._check_period("xTimerChangePeriodFromISR", period)
        return self.command_from_isr(
            "xTimerChangePeriodFromISR", timer, TimerCommand.CHANGE_PERIOD, period
        )

    # ------------------------------------------------ the service task

    def task_body(self) -> KernelGen:
        """prvTimerTask: next expiry, process it or block, then drain the command queue.

        prvGetNextExpireTime, prvProcessTimerOrBlockTask with its prvSampleTimeNow and
        prvProcessExpiredTimer, and vQueueWaitForMessageRestricted are written out in the
        loop (generators and calls less per round; C inlines these static functions too).
        An empty command queue is not received from: xQueueReceive with no block time
        returns errQUEUE_EMPTY at once and changes nothing, so the skip is exact.
        """
        kernel = self.kernel
        queue = self.queue
        assert queue is not None
        waiting_to_receive = queue.waiting_to_receive
        while True:
            # prvGetNextExpireTime
            timers = self.current_timer_list
            list_was_empty = not timers.length
            next_expire_time = 0 if list_was_empty else timers.end.next.value
            # prvProcessTimerOrBlockTask
            kernel.scheduler_suspended += 1  # vTaskSuspendAll
            time_now = kernel.tick_count  # prvSampleTimeNow (see _sample_time_now)
            if time_now < self.last_time:
                yield from self._switch_timer_lists(time_now)
                yield from kernel.resume_all_gen()
            elif not list_was_empty and next_expire_time <= time_now:
                self.last_time = time_now
                if kernel.resume_all_no_yield() and kernel.yield_within_api():
                    yield SWITCHED
                # prvProcessExpiredTimer
                item = self.current_timer_list.end.next  # listGET_OWNER_OF_HEAD_ENTRY
                timer = item.owner
                assert timer is not None
                list_remove(item)
                if timer.auto_reload and self._insert_timer_in_active_list(
                    timer, (next_expire_time + timer.period) & TICK_MASK, time_now, next_expire_time
                ):
                    yield from self._command_gen(timer, TimerCommand.START, next_expire_time, 0)
                late = (time_now - next_expire_time) & TICK_MASK
                kernel.observer.timer_expired(timer.name, timer.period, late, kernel.clock.now)
                if kernel.trace is not None:
                    kernel.emit("timer", {"name": timer.name})
                body = timer.callback(timer)  # pxTimer->pxCallbackFunction( pxTimer )
                if body is not None:
                    assert kernel.current is not None
                    yield from kernel.run_user_code(kernel.current, body)
                if kernel.trace is not None:
                    kernel.emit("timer_exit", {"name": timer.name})
            else:
                self.last_time = time_now
                if not queue.messages_waiting:  # vQueueWaitForMessageRestricted
                    kernel.place_on_event_list_restricted(
                        waiting_to_receive, (next_expire_time - time_now) & TICK_MASK
                    )
                kernel.resume_all_no_yield()
                if kernel.yield_within_api():
                    yield SWITCHED
            # prvProcessReceivedCommands
            if queue.messages_waiting:
                yield from self._process_received_commands()

    def _sample_time_now(self) -> tuple[int, bool]:
        """prvSampleTimeNow: (xTimeNow, whether the tick wrapped since xLastTime).

        When it wrapped the caller runs :meth:`_switch_timer_lists` (its callbacks need a
        generator), which ends with the ``xLastTime = xTimeNow`` that is skipped here.
        """
        time_now = self.kernel.tick_count
        if time_now < self.last_time:
            return time_now, True
        self.last_time = time_now
        return time_now, False

    def _switch_timer_lists(self, time_now: int) -> KernelGen:
        """prvSwitchTimerLists: expire everything left before the tick wrapped.

        Then the rest of prvSampleTimeNow: xLastTime = xTimeNow.
        """
        timers = self.current_timer_list
        while timers.length:
            next_expire_time = timers.head().value
            timer = timers.head_owner()
            list_remove(timer.list_item)
            yield from self._call_callback(timer, next_expire_time, time_now)
            if timer.auto_reload:
                reload_time = (next_expire_time + timer.period) & TICK_MASK
                if reload_time > next_expire_time:
                    timer.list_item.value = reload_time
                    timers.insert(timer.list_item)
                else:
                    yield from self._command_gen(timer, TimerCommand.START, next_expire_time, 0)
        self.current_timer_list, self.overflow_timer_list = (
            self.overflow_timer_list,
            self.current_timer_list,
        )
        self.last_time = time_now

    def _insert_timer_in_active_list(
        self, timer: Timer, next_expiry_time: int, time_now: int, command_time: int
    ) -> bool:
        """prvInsertTimerInActiveList: True when the expiry is already due."""
        item = timer.list_item
        item.value = next_expiry_time
        if next_expiry_time <= time_now:
            if ((time_now - command_time) & TICK_MASK) >= timer.period:
                return True
            self.overflow_timer_list.insert(item)
        elif time_now < command_time <= next_expiry_time:
            return True
        else:
            self.current_timer_list.insert(item)
        return False

    def _process_received_commands(self) -> KernelGen:
        kernel = self.kernel
        queue = self.queue
        assert queue is not None
        buffer: list[object] = []
        while True:
            if not (yield from queue.generic_receive(buffer, 0, peek=False)):
                return
            message = buffer.pop()
            assert isinstance(message, TimerMessage)
            timer = message.timer
            if timer.list_item.container is not None:
                list_remove(timer.list_item)
            time_now, lists_switched = self._sample_time_now()
            if lists_switched:
                yield from self._switch_timer_lists(time_now)
            if message.command is TimerCommand.START:
                if self._insert_timer_in_active_list(
                    timer, (message.value + timer.period) & TICK_MASK, time_now, message.value
                ):
                    expire_time = (message.value + timer.period) & TICK_MASK
                    yield from self._call_callback(timer, expire_time, time_now)
                    if timer.auto_reload:
                        yield from self._command_gen(
                            timer,
                            TimerCommand.START,
                            (message.value + timer.period) & TICK_MASK,
                            0,
                        )
            elif message.command is TimerCommand.CHANGE_PERIOD:
                timer.period = message.value
                self._insert_timer_in_active_list(
                    timer, (time_now + timer.period) & TICK_MASK, time_now, time_now
                )
            elif message.command is TimerCommand.DELETE:
                yield from kernel.free_gen(timer.address)

    def _call_callback(self, timer: Timer, expire_time: int, time_now: int) -> KernelGen:
        """Call an expired timer's callback (traceTIMER_EXPIRED first); ticks."""
        kernel = self.kernel
        late = (time_now - expire_time) & TICK_MASK
        kernel.observer.timer_expired(timer.name, timer.period, late, kernel.clock.now)
        if kernel.trace is not None:
            kernel.emit("timer", {"name": timer.name})
        body = timer.callback(timer)
        if body is not None:
            yield from kernel.run_user_code(kernel.running_task(), body)
        if kernel.trace is not None:
            kernel.emit("timer_exit", {"name": timer.name})

    def delete(self, timer: Timer, block_ticks: int = 0) -> KernelCall:
        """xTimerDelete: the service task frees the timer's block."""
        return self.command("xTimerDelete", timer, TimerCommand.DELETE, 0, block_ticks)
