"""How task code talks to the kernel model: kernel calls, signals and the errors it raises.

A task body is a generator that yields a :class:`KernelCall` for every API call that may
block or switch; the kernel runs the call's own generator (the kernel-side code), or the
few calls that need none itself (see KernelCall), and sends the call's return value back
into the body. Kernel-side generators yield a :class:`Signal`
to the dispatcher when the running task stops running zero-time code. The kernel functions
that may switch are plain (``yield_within_api`` returns whether another task was selected),
so a switch point in kernel code reads ``if kernel.yield_within_api(): yield SWITCHED``.
"""

from __future__ import annotations

import enum
from collections.abc import Generator
from typing import Any

from al5d_fw.errors import Al5dError


class Signal(enum.Enum):
    """What a kernel-side generator tells the dispatcher when it pauses."""

    SWITCHED = "switched"
    """portYIELD_WITHIN_API selected another task: run pxCurrentTCB."""
    CONSUME = "consume"
    """The running task consumes CPU time (``remaining_cycles`` of its TCB)."""


# The members as module constants, for the hot paths: in Python 3.11 reading a member from
# its Enum class (Signal.SWITCHED) costs about fifteen times a global lookup.
SWITCHED = Signal.SWITCHED
CONSUME = Signal.CONSUME


KernelGen = Generator[Signal, None, Any]
"""Kernel-side code of an API call; its return value is the call's result."""


class KernelCall:
    """One API call yielded by a task body: ``name`` for messages, ``gen`` the kernel code.

    Calls without ``gen`` have kernel code the dispatcher runs itself: with ``cycles`` the
    running task computes that long (Kernel.compute); with ``yields`` the code is
    portYIELD_WITHIN_API only (vTaskDelay(0)); otherwise the call is done at once: its
    kernel code ran when the call was made (the body yields it at once, so nothing runs in
    between) and ``result`` is its return value. Those last two hold no state of their
    own: one object serves every call with that outcome.
    """

    __slots__ = ("cycles", "gen", "name", "result", "yields")

    def __init__(
        self,
        name: str,
        gen: KernelGen | None = None,
        result: Any = None,
        yields: bool = False,
        cycles: int | None = None,
    ) -> None:
        self.name = name
        self.gen = gen
        self.result = result
        self.yields = yields
        self.cycles = cycles

    def __repr__(self) -> str:
        return f"KernelCall({self.name})"


TaskBody = Generator[KernelCall, Any, None]
"""A task function: yields kernel calls, receives their results, never returns."""


class KernelAssertError(Al5dError, AssertionError):
    """The model's configASSERT: API misuse, named by task and call; the kernel stays intact."""


class ZeroTimeLoopError(Al5dError, RuntimeError):
    """Task code kept calling the kernel without virtual time advancing (a livelock).

    Kernel code takes no time in the model, so a task that only yields, or a scenario task
    looping over ops that never block, would run forever at one CPU cycle.
    """


class SchedulerNotRunningError(Al5dError, RuntimeError):
    """An operation that needs a started scheduler was asked for before vTaskStartScheduler."""
