"""FreeRTOSConfig.h of the AL5D firmware as one immutable configuration object.

Values from REFERENCE.md section 3 and the decisions of FREERTOS.md. Struct sizes are those
of FreeRTOS V7.6.0 built with GCC for ARM_CM3 (4-byte pointers, 8-byte heap alignment) with
the trace facility and mutexes on.
"""

from __future__ import annotations

from dataclasses import dataclass

PORT_MAX_DELAY = 0xFFFFFFFF
"""portMAX_DELAY for 32-bit ticks: with INCLUDE_vTaskSuspend 1 it blocks forever."""

HEAP_SCHEMES = (1, 2, 4)
HEAP_SIZE_RANGE = (32, 2**31 - 1)
"""configTOTAL_HEAP_SIZE the heap models cover, in bytes (four block links .. 2**31 - 1)."""


@dataclass(frozen=True)
class FreeRTOSConfig:
    """The kernel configuration; every field names its FreeRTOSConfig.h macro.

    A configuration the kernel cannot run is a ValueError naming the field, the value and
    what is allowed: clocks below 1 Hz, a CPU clock that is not a whole multiple (at least
    once) of the tick rate (:attr:`cycles_per_tick` >= 1), a heap outside
    :data:`HEAP_SIZE_RANGE` or not one of :data:`HEAP_SCHEMES`, stacks, the timer queue or
    the task name length below 1, 1..32 priorities with the timer task's below them.
    """

    cpu_clock_hz: int = 100_000_000  # configCPU_CLOCK_HZ
    tick_rate_hz: int = 1000  # configTICK_RATE_HZ
    use_preemption: bool = True  # configUSE_PREEMPTION
    use_time_slicing: bool = True  # configUSE_TIME_SLICING
    max_priorities: int = 10  # configMAX_PRIORITIES
    minimal_stack_words: int = 64  # configMINIMAL_STACK_SIZE (IDLE's stack, words)
    total_heap_size: int = 8192  # configTOTAL_HEAP_SIZE (bytes)
    max_task_name_len: int = 16  # configMAX_TASK_NAME_LEN (with the terminating NUL)
    timer_queue_len: int = 10  # configTIMER_QUEUE_LENGTH
    timer_task_priority: int = 5  # configTIMER_TASK_PRIORITY
    timer_task_stack_words: int = 128  # configTIMER_TASK_STACK_DEPTH (words)
    heap: int = 2  # which of heap_1.c, heap_2.c, heap_4.c is linked

    def __post_init__(self) -> None:
        for name in ("cpu_clock_hz", "tick_rate_hz"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be positive, not {getattr(self, name)} Hz")
        if self.cpu_clock_hz < self.tick_rate_hz:
            raise ValueError(
                f"cpu_clock_hz {self.cpu_clock_hz} is below tick_rate_hz {self.tick_rate_hz}: "
                "cycles_per_tick must be at least 1"
            )
        if self.cpu_clock_hz % self.tick_rate_hz:
            raise ValueError(
                f"cpu_clock_hz {self.cpu_clock_hz} must be a whole multiple of "
                f"tick_rate_hz {self.tick_rate_hz}"
            )
        low, high = HEAP_SIZE_RANGE
        if not low <= self.total_heap_size <= high:
            raise ValueError(
                f"total_heap_size must be {low}..{high} bytes, not {self.total_heap_size}"
            )
        for name in ("minimal_stack_words", "timer_queue_len", "timer_task_stack_words"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be at least 1, not {getattr(self, name)}")
        if self.heap not in HEAP_SCHEMES:
            raise ValueError(f"heap must be one of {HEAP_SCHEMES}, not {self.heap}")
        if not 1 <= self.max_priorities <= 32:
            raise ValueError(f"max_priorities must be 1..32, not {self.max_priorities}")
        if not 0 <= self.timer_task_priority < self.max_priorities:
            raise ValueError(
                f"timer_task_priority must be 0..{self.max_priorities - 1} (below "
                f"max_priorities), not {self.timer_task_priority}"
            )
        if self.max_task_name_len < 1:
            raise ValueError(f"max_task_name_len must be at least 1, not {self.max_task_name_len}")

    @property
    def cycles_per_tick(self) -> int:
        """CPU cycles between two SysTick interrupts (100 000 on the board)."""
        return self.cpu_clock_hz // self.tick_rate_hz

    @property
    def tcb_size(self) -> int:
        """sizeof(tskTCB) in bytes: 64 bytes of fields plus the name, padded to 4."""
        return 64 + (self.max_task_name_len + 3) // 4 * 4


QUEUE_STRUCT_SIZE = 80
"""sizeof(xQUEUE) in bytes (mutexes and trace facility on)."""
TIMER_STRUCT_SIZE = 40
"""sizeof(xTIMER) in bytes."""
TIMER_COMMAND_SIZE = 12
"""sizeof(xTIMER_MESSAGE): the item size of the timer command queue."""
TASK_STATUS_SIZE = 32
"""sizeof(xTaskStatusType): vTaskList allocates one per task."""
STACK_WORD_SIZE = 4
"""Bytes per stack word (portSTACK_TYPE is uint32_t)."""

DEFAULT_CONFIG = FreeRTOSConfig()
