"""queue.c of FreeRTOS V7.6.0: queues with copy semantics; semaphores and mutexes are queues.

Items are ``bytes`` of exactly ``item_size`` bytes, or, when the queue has a ``struct``
format, tuples packed with it (the stored copy is always bytes, so a sender can reuse its
buffer). Semaphores and mutexes have item size 0. Task-side calls return a KernelCall;
FromISR calls are plain and return ``(result, higher_priority_task_woken)``.

Queue locking (xRxLock / xTxLock) only matters when an interrupt runs between the
vTaskSuspendAll and prvUnlockQueue of a blocking call. Kernel code takes no virtual time in
this model, so no interrupt can run there and the locked window is empty. (The one call that
stays in that window, a block time with the scheduler suspended, never returns in 7.6.0: see
TaskKernel.require_queue_block_allowed.)
"""

from __future__ import annotations

import enum
import struct
from collections import deque
from collections.abc import Generator
from typing import TYPE_CHECKING

from al5d_fw.rtos.calls import SWITCHED, CodeCall, DoneCall, KernelCall, Signal
from al5d_fw.rtos.config import PORT_MAX_DELAY, QUEUE_STRUCT_SIZE
from al5d_fw.rtos.list import XList
from al5d_fw.rtos.tcb import TCB

if TYPE_CHECKING:
    from al5d_fw.rtos.tasks import TaskKernel

PD_PASS = 1
"""pdPASS / pdTRUE."""
ERR_QUEUE_FULL = 0
"""errQUEUE_FULL (0 in V7.6.0)."""
ERR_QUEUE_EMPTY = 0
"""errQUEUE_EMPTY (0 in V7.6.0)."""


class QueueType(enum.Enum):
    """ucQueueType."""

    BASE = 0
    MUTEX = 1
    COUNTING_SEMAPHORE = 2
    BINARY_SEMAPHORE = 3


class CopyPosition(enum.Enum):
    """xCopyPosition of xQueueGenericSend."""

    SEND_TO_BACK = 0
    SEND_TO_FRONT = 1
    OVERWRITE = 2


# The members used on hot paths as module constants: in Python 3.11 reading a member from
# its Enum class (QueueType.MUTEX) costs about fifteen times a global lookup.
MUTEX = QueueType.MUTEX
SEND_TO_BACK = CopyPosition.SEND_TO_BACK
OVERWRITE = CopyPosition.OVERWRITE

GIVE_PASSED = DoneCall("xSemaphoreGive", PD_PASS)
TAKE_PASSED = DoneCall("xSemaphoreTake", PD_PASS)
TAKE_FAILED = DoneCall("xSemaphoreTake", ERR_QUEUE_EMPTY)
"""Semaphore calls done when made (see DoneCall): one object for each outcome."""

Item = bytes | tuple[object, ...] | None
"""What a caller sends or receives: bytes, a tuple (with a format), None (semaphores)."""


class Queue:
    """xQUEUE: the item copies, the two waiter lists and, for a mutex, its holder."""

    __slots__ = (
        "codec",
        "internal",
        "item_size",
        "items",
        "kernel",
        "length",
        "messages_waiting",
        "mutex_holder",
        "name",
        "queue_type",
        "storage_address",
        "struct_address",
        "waiting_to_receive",
        "waiting_to_send",
    )

    def __init__(
        self,
        kernel: TaskKernel,
        name: str,
        length: int,
        item_size: int,
        queue_type: QueueType,
        item_format: str | None = None,
    ) -> None:
        self.kernel = kernel
        self.name = name
        self.length = length
        self.item_size = item_size
        self.queue_type = queue_type
        self.codec = struct.Struct(item_format) if item_format is not None else None
        if self.codec is not None and self.codec.size != item_size:
            raise ValueError(f"format {item_format!r} is {self.codec.size} bytes, not {item_size}")
        self.items: deque[object] = deque()
        self.messages_waiting = 0
        self.waiting_to_send: XList[TCB] = XList(f"{name}.xTasksWaitingToSend")
        self.waiting_to_receive: XList[TCB] = XList(f"{name}.xTasksWaitingToReceive")
        self.mutex_holder: TCB | None = None
        self.struct_address: int | None = None
        self.storage_address: int | None = None
        self.internal = False

    def __repr__(self) -> str:
        return f"Queue({self.name!r}, {self.messages_waiting}/{self.length})"

    # ------------------------------------------------------------- copies

    def _encode(self, call: str, item: object) -> object:
        """The stored copy of ``item`` (configASSERT on a wrong size or type)."""
        if self.internal:
            return item
        if self.item_size == 0:
            if item is not None:
                raise self.kernel.misuse(call, f"{self.name!r} holds no data, got {item!r}")
            return None
        if self.codec is not None:
            if not isinstance(item, tuple):
                raise self.kernel.misuse(call, f"{self.name!r} takes tuples, got {item!r}")
            try:
                return self.codec.pack(*item)
            except struct.error as error:
                message = f"item {item!r} for {self.name!r}: {error}"
                raise self.kernel.misuse(call, message) from None
        if not isinstance(item, bytes | bytearray | memoryview):
            raise self.kernel.misuse(call, f"{self.name!r} takes bytes, got {item!r}")
        if len(item) != self.item_size:
            raise self.kernel.misuse(
                call, f"item of {len(item)} bytes, {self.name!r} holds {self.item_size}-byte items"
            )
        return bytes(item)

    def _decode(self, stored: object) -> Item:
        """What the receiver gets: the bytes, unpacked with the format if any (None: no data)."""
        if not isinstance(stored, bytes):
            return None
        return self.codec.unpack(stored) if self.codec is not None else stored

    def copy_data_to_queue(self, stored: object, position: CopyPosition) -> None:
        """prvCopyDataToQueue (a mutex give disinherits and clears the holder)."""
        if self.item_size == 0:
            if self.queue_type is MUTEX:
                holder = self.mutex_holder
                # vTaskPriorityDisinherit does nothing unless the holder inherited
                if holder is not None and holder.priority != holder.base_priority:
                    self.kernel.priority_disinherit(holder)
                self.mutex_holder = None
        elif position is SEND_TO_BACK:
            self.items.append(stored)
        else:
            if position is OVERWRITE and self.messages_waiting > 0:
                self.items.popleft()
                self.messages_waiting -= 1
            self.items.appendleft(stored)
        self.messages_waiting += 1

    def _copy_data_from_queue(self, peek: bool) -> object:
        if self.item_size == 0:
            return None
        return self.items[0] if peek else self.items.popleft()

    # ---------------------------------------------------------- task side

    def send(self, item: Item, timeout: int = 0) -> KernelCall:
        """xQueueSendToBack: PD_PASS, or ERR_QUEUE_FULL after ``timeout`` ticks."""
        return self._send_call("xQueueSendToBack", item, timeout, SEND_TO_BACK)

    def send_to_front(self, item: Item, timeout: int = 0) -> KernelCall:
        """xQueueSendToFront."""
        return self._send_call("xQueueSendToFront", item, timeout, CopyPosition.SEND_TO_FRONT)

    def overwrite(self, item: Item) -> KernelCall:
        """xQueueOverwrite (queues of length 1): always PD_PASS."""
        if self.length != 1:
            raise self.kernel.misuse("xQueueOverwrite", f"{self.name!r} has length {self.length}")
        return self._send_call("xQueueOverwrite", item, 0, OVERWRITE)

    def give(self) -> KernelCall:
        """xSemaphoreGive: pdTRUE, or pdFALSE when already available / full.

        A mutex given by a task that does not hold it: 7.6.0 does not check (later kernels
        assert), so the give succeeds, and prvCopyDataToQueue disinherits the holder (back
        to its base priority, at the end of that ready list, wherever it was: blocked too)
        and clears it. A strict kernel raises instead, the mutex left as it was.
        """
        kernel = self.kernel
        holder = self.mutex_holder
        if (
            kernel.strict
            and self.queue_type is MUTEX
            and holder is not None
            and holder is not kernel.current
        ):
            raise kernel.misuse("xSemaphoreGive", f"mutex {self.name!r} is held by {holder.name!r}")
        if kernel.isr_depth:
            kernel.require_task_context("xSemaphoreGive")
        if (
            not self.item_size
            and self.messages_waiting < self.length
            and not self.waiting_to_receive.length
            and kernel.trace is None
            and kernel._steps < kernel.zero_time_budget
        ):
            # Done at once (no trace to report to): generic_send's first round, which finds
            # room and no task to wake, so it neither blocks nor yields. Not when this call
            # is the one over the zero-time budget: run_user_code stops before running it.
            if self.queue_type is MUTEX:
                self.copy_data_to_queue(None, SEND_TO_BACK)
            else:  # prvCopyDataToQueue of a semaphore only counts
                self.messages_waiting += 1
            return GIVE_PASSED
        # _send_call written out (the hottest give path); no data: what _encode returns.
        stored = None if not self.item_size else self._encode("xSemaphoreGive", None)
        gen = self.generic_send(stored, 0, SEND_TO_BACK)
        if kernel.trace is None:
            return CodeCall("xSemaphoreGive", gen)
        return kernel.traced_call("xSemaphoreGive", self.name, gen)

    def _send_call(self, call: str, item: Item, timeout: int, position: CopyPosition) -> KernelCall:
        kernel = self.kernel
        if kernel.isr_depth:
            kernel.require_task_context(call)
        # No data for a queue that holds none: what _encode returns, without the call.
        stored = None if item is None and not self.item_size else self._encode(call, item)
        gen = self.generic_send(stored, timeout, position)
        if kernel.trace is None:
            return CodeCall(call, gen)
        return kernel.traced_call(call, self.name, gen)

    def generic_send(
        self, stored: object, ticks_to_wait: int, position: CopyPosition
    ) -> Generator[Signal, None, int]:
        """xQueueGenericSend (a block time under vTaskSuspendAll: 7.6.0 never returns, see
        TaskKernel.require_queue_block_allowed)."""
        kernel = self.kernel
        timeout = None
        while True:
            if self.messages_waiting < self.length or position is OVERWRITE:
                if self.item_size or self.queue_type is MUTEX:
                    self.copy_data_to_queue(stored, position)
                else:  # prvCopyDataToQueue of a semaphore only counts
                    self.messages_waiting += 1
                if (
                    self.waiting_to_receive.length
                    and kernel.remove_from_event_list(self.waiting_to_receive)
                    and kernel.yield_within_api()
                ):
                    yield SWITCHED
                return PD_PASS
            if ticks_to_wait == 0:
                self._send_failed()
                return ERR_QUEUE_FULL
            if timeout is None:
                if (
                    kernel.no_switch_depth
                    or kernel.scheduler_suspended
                    or not kernel.scheduler_running
                ):
                    kernel.require_queue_block_allowed("xQueueGenericSend", ticks_to_wait)
                timeout = (kernel.num_overflows, kernel.tick_count)  # vTaskSetTimeOutState
            kernel.scheduler_suspended += 1  # vTaskSuspendAll
            if ticks_to_wait != PORT_MAX_DELAY:  # xTaskCheckForTimeOut: portMAX_DELAY never ends
                timed_out, timeout, ticks_to_wait = kernel.check_for_timeout(timeout, ticks_to_wait)
                if timed_out:
                    if kernel.resume_all_no_yield() and kernel.yield_within_api():
                        yield SWITCHED
                    self._send_failed()
                    return ERR_QUEUE_FULL
            if self.messages_waiting == self.length:
                kernel.place_on_event_list(self.waiting_to_send, ticks_to_wait)
                kernel.resume_all_no_yield()
                if kernel.yield_within_api():
                    yield SWITCHED
            elif kernel.resume_all_no_yield() and kernel.yield_within_api():
                yield SWITCHED

    def receive(self, timeout: int = 0) -> KernelCall:
        """xQueueReceive: (PD_PASS, item) or (ERR_QUEUE_EMPTY, None) after ``timeout``."""
        return self._receive_call("xQueueReceive", timeout, peek=False)

    def peek(self, timeout: int = 0) -> KernelCall:
        """xQueuePeek: like receive, the item stays (other receivers are woken)."""
        return self._receive_call("xQueuePeek", timeout, peek=True)

    def take(self, timeout: int = 0) -> KernelCall:
        """xSemaphoreTake: pdTRUE, or pdFALSE after ``timeout`` ticks (no buffer: pvBuffer NULL)."""
        kernel = self.kernel
        if kernel.isr_depth:
            kernel.require_task_context("xSemaphoreTake")
        if kernel.trace is None and kernel._steps < kernel.zero_time_budget:
            # Done at once when generic_receive's first round neither blocks nor yields (as
            # give): something to take and no sender to wake, or nothing and no block time.
            if self.messages_waiting > 0:
                if not self.waiting_to_send.length:
                    if self.item_size:  # the copy is dropped: pvBuffer is NULL
                        self.items.popleft()
                    self.messages_waiting -= 1
                    if self.queue_type is MUTEX:
                        self.mutex_holder = kernel.current
                    return TAKE_PASSED
            elif timeout == 0:
                self._receive_failed()
                return TAKE_FAILED
        gen = self.generic_receive(None, timeout, False)
        if kernel.trace is None:
            return CodeCall("xSemaphoreTake", gen)
        return kernel.traced_call("xSemaphoreTake", self.name, gen)

    def _receive_call(self, call: str, timeout: int, peek: bool) -> KernelCall:
        self.kernel.require_task_context(call)
        return self.kernel.traced_call(call, self.name, self._decoded_receive(timeout, peek))

    def _decoded_receive(
        self, timeout: int, peek: bool
    ) -> Generator[Signal, None, tuple[int, Item]]:
        buffer: list[object] = []
        result = yield from self.generic_receive(buffer, timeout, peek)
        return result, self._decode(buffer[0] if buffer else None)

    def generic_receive(
        self, buffer: list[object] | None, ticks_to_wait: int, peek: bool
    ) -> Generator[Signal, None, int]:
        """xQueueGenericReceive: the result; the copy received is appended to ``buffer``.

        ``buffer`` is pvBuffer: None for xSemaphoreTake, which wants no copy. A block time
        under vTaskSuspendAll: as xQueueGenericSend.
        """
        kernel = self.kernel
        timeout = None
        while True:
            if self.messages_waiting > 0:
                if self.item_size:  # a semaphore's prvCopyDataFromQueue copies nothing
                    stored = self._copy_data_from_queue(peek)
                    if buffer is not None:
                        buffer.append(stored)
                if not peek:
                    self.messages_waiting -= 1
                    if self.queue_type is MUTEX:
                        self.mutex_holder = kernel.current
                    if (
                        self.waiting_to_send.length
                        and kernel.remove_from_event_list(self.waiting_to_send)
                        and kernel.yield_within_api()
                    ):
                        yield SWITCHED
                elif (
                    self.waiting_to_receive.length
                    and kernel.remove_from_event_list(self.waiting_to_receive)
                    and kernel.yield_within_api()
                ):
                    yield SWITCHED
                return PD_PASS
            if ticks_to_wait == 0:
                self._receive_failed()
                return ERR_QUEUE_EMPTY
            if timeout is None:
                if (
                    kernel.no_switch_depth
                    or kernel.scheduler_suspended
                    or not kernel.scheduler_running
                ):
                    kernel.require_queue_block_allowed("xQueueGenericReceive", ticks_to_wait)
                timeout = (kernel.num_overflows, kernel.tick_count)  # vTaskSetTimeOutState
            kernel.scheduler_suspended += 1  # vTaskSuspendAll
            if ticks_to_wait != PORT_MAX_DELAY:  # xTaskCheckForTimeOut: portMAX_DELAY never ends
                timed_out, timeout, ticks_to_wait = kernel.check_for_timeout(timeout, ticks_to_wait)
                if timed_out:
                    if kernel.resume_all_no_yield() and kernel.yield_within_api():
                        yield SWITCHED
                    self._receive_failed()
                    return ERR_QUEUE_EMPTY
            if self.messages_waiting == 0:
                if self.queue_type is MUTEX:
                    kernel.priority_inherit(self.mutex_holder)
                kernel.place_on_event_list(self.waiting_to_receive, ticks_to_wait)
                kernel.resume_all_no_yield()
                if kernel.yield_within_api():
                    yield SWITCHED
            elif kernel.resume_all_no_yield() and kernel.yield_within_api():
                yield SWITCHED

    def _send_failed(self) -> None:
        """traceQUEUE_SEND_FAILED / _FROM_ISR_FAILED, for a queue of items: one is lost
        (a semaphore given while full loses nothing)."""
        if self.item_size:
            self.kernel.observer.queue_send_failed(self.name, self.kernel.clock.now)

    def _receive_failed(self) -> None:
        """traceQUEUE_RECEIVE_FAILED: the running task got nothing."""
        kernel = self.kernel
        running = kernel.current  # running_task written out
        assert running is not None, "no current task"
        kernel.observer.queue_receive_failed(
            self.name, self.queue_type is MUTEX, running, kernel.clock.now
        )

    def messages_waiting_get(self) -> int:
        """uxQueueMessagesWaiting."""
        return self.messages_waiting

    def get_mutex_holder(self) -> TCB | None:
        """xSemaphoreGetMutexHolder (None for other queue types)."""
        return self.mutex_holder if self.queue_type is MUTEX else None

    # ------------------------------------------------------------ ISR side

    def send_from_isr(self, item: Item) -> tuple[int, bool]:
        """xQueueSendToBackFromISR: (PD_PASS or ERR_QUEUE_FULL, woken)."""
        return self._send_from_isr("xQueueSendToBackFromISR", item, SEND_TO_BACK)

    def send_to_front_from_isr(self, item: Item) -> tuple[int, bool]:
        """xQueueSendToFrontFromISR."""
        return self._send_from_isr("xQueueSendToFrontFromISR", item, CopyPosition.SEND_TO_FRONT)

    def give_from_isr(self) -> tuple[int, bool]:
        """xSemaphoreGiveFromISR."""
        return self._send_from_isr("xSemaphoreGiveFromISR", None, SEND_TO_BACK)

    def _send_from_isr(self, call: str, item: Item, position: CopyPosition) -> tuple[int, bool]:
        self.kernel.require_isr_context(call)
        result = self.generic_send_from_isr(self._encode(call, item), position)
        self.kernel.trace_op(call, self.name, result)
        return result

    def generic_send_from_isr(self, stored: object, position: CopyPosition) -> tuple[int, bool]:
        """xQueueGenericSendFromISR."""
        if self.messages_waiting >= self.length and position is not OVERWRITE:
            self._send_failed()
            return ERR_QUEUE_FULL, False
        self.copy_data_to_queue(stored, position)
        woken = bool(self.waiting_to_receive.length) and self.kernel.remove_from_event_list(
            self.waiting_to_receive
        )
        return PD_PASS, woken

    def receive_from_isr(self) -> tuple[int, Item, bool]:
        """xQueueReceiveFromISR: (PD_PASS or pdFAIL, item, woken)."""
        self.kernel.require_isr_context("xQueueReceiveFromISR")
        if self.messages_waiting == 0:
            result: tuple[int, Item, bool] = (0, None, False)
        else:
            stored = self._copy_data_from_queue(peek=False)
            self.messages_waiting -= 1
            woken = bool(self.waiting_to_send.length) and self.kernel.remove_from_event_list(
                self.waiting_to_send
            )
            result = (PD_PASS, self._decode(stored), woken)
        self.kernel.trace_op("xQueueReceiveFromISR", self.name, result)
        return result

    def take_from_isr(self) -> tuple[int, bool]:
        """xSemaphoreTakeFromISR."""
        result, _item, woken = self.receive_from_isr()
        return result, woken

    def messages_waiting_from_isr(self) -> int:
        """uxQueueMessagesWaitingFromISR."""
        self.kernel.require_isr_context("uxQueueMessagesWaitingFromISR")
        return self.messages_waiting


def queue_create_gen(
    kernel: TaskKernel,
    name: str,
    length: int,
    item_size: int,
    queue_type: QueueType = QueueType.BASE,
    item_format: str | None = None,
) -> Generator[Signal, None, Queue | None]:
    """xQueueGenericCreate: struct, then storage of length * item_size + 1 bytes."""
    if length < 1:
        raise kernel.misuse("xQueueCreate", f"queue length {length}")
    if item_size < 0:
        raise kernel.misuse("xQueueCreate", f"item size {item_size}")
    struct_address = yield from kernel.malloc_gen(QUEUE_STRUCT_SIZE)
    if struct_address is None:
        return None
    storage_address = yield from kernel.malloc_gen(length * item_size + 1)
    if storage_address is None:
        yield from kernel.free_gen(struct_address)
        return None
    queue = Queue(kernel, name, length, item_size, queue_type, item_format)
    queue.struct_address = struct_address
    queue.storage_address = storage_address
    return queue


def mutex_create_gen(kernel: TaskKernel, name: str) -> Generator[Signal, None, Queue | None]:
    """xQueueCreateMutex: the struct only, then given once (it starts available)."""
    struct_address = yield from kernel.malloc_gen(QUEUE_STRUCT_SIZE)
    if struct_address is None:
        return None
    mutex = Queue(kernel, name, 1, 0, MUTEX)
    mutex.struct_address = struct_address
    yield from mutex.generic_send(None, 0, SEND_TO_BACK)
    return mutex


def binary_semaphore_create_gen(
    kernel: TaskKernel, name: str, available: bool
) -> Generator[Signal, None, Queue | None]:
    """vSemaphoreCreateBinary (available) or xSemaphoreCreateBinary (empty)."""
    semaphore = yield from queue_create_gen(kernel, name, 1, 0, QueueType.BINARY_SEMAPHORE)
    if semaphore is not None and available:
        yield from semaphore.generic_send(None, 0, SEND_TO_BACK)
    return semaphore


def counting_semaphore_create_gen(
    kernel: TaskKernel, name: str, max_count: int, initial_count: int
) -> Generator[Signal, None, Queue | None]:
    """xSemaphoreCreateCounting."""
    if not 0 <= initial_count <= max_count:
        raise kernel.misuse("xSemaphoreCreateCounting", f"initial {initial_count}, max {max_count}")
    semaphore = yield from queue_create_gen(
        kernel, name, max_count, 0, QueueType.COUNTING_SEMAPHORE
    )
    if semaphore is not None:
        semaphore.messages_waiting = initial_count
    return semaphore
