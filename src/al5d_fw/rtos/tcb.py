"""tskTCB: the task control block of the V7.6.0 model."""

from __future__ import annotations

import enum
from typing import Any

from al5d_fw.rtos.calls import KernelGen
from al5d_fw.rtos.list import XListItem


class TaskState(enum.Enum):
    """eTaskState as eTaskGetState reports it."""

    RUNNING = "running"
    READY = "ready"
    BLOCKED = "blocked"
    SUSPENDED = "suspended"
    DELETED = "deleted"


def frame_high_water_mark(stack_words: int) -> int:
    """Untouched words below the CM3 initial frame: depth - 10 (even depth) or - 9 (odd).

    The top of stack is aligned down to 8 bytes, then 16 words are reserved of which the
    lowest written one (R0) is 8 words below the top: everything beneath stays 0xa5.
    """
    return stack_words - 10 if stack_words % 2 == 0 else stack_words - 9


class TCB:
    """One task: name, priorities, stack, number, its two list items and its code."""

    __slots__ = (
        "base_priority",
        "event_item",
        "generic_item",
        "halted",
        "main",
        "monitor",
        "name",
        "number",
        "priority",
        "remaining_cycles",
        "stack_address",
        "stack_high_water",
        "stack_words",
        "tcb_address",
    )

    def __init__(
        self,
        name: str,
        priority: int,
        stack_words: int,
        max_priorities: int,
        stack_high_water: int,
    ) -> None:
        self.name = name
        self.priority = priority
        self.base_priority = priority
        self.stack_words = stack_words
        self.stack_high_water = stack_high_water
        self.number = 0
        self.generic_item: XListItem[TCB] = XListItem(self, 0)
        self.event_item: XListItem[TCB] = XListItem(self, max_priorities - priority)
        self.main: KernelGen | None = None
        self.remaining_cycles: int | None = 0
        self.halted: AssertionError | None = None
        self.tcb_address: int | None = None
        self.stack_address: int | None = None
        self.monitor: Any = None
        """The kernel observer's own record of this task (rtos.observer); the kernel never
        reads it."""

    def __repr__(self) -> str:
        return f"TCB({self.name!r}, priority={self.priority}, number={self.number})"
