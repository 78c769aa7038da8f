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
    """One API call yielded by a task body; ``name`` for messages.

    What its kernel code is depends on the exact class, which run_user_code, the
    dispatcher, tests first (its hottest test): :class:`CodeCall` has a generator of its
    own; the dispatcher runs the others' code itself.
    """

    __slots__ = ("name",)

    def __init__(self, name: str) -> None:
        self.name = name

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.name})"


class CodeCall(KernelCall):
    """A call with kernel code of its own: ``gen``, which returns the call's result."""

    __slots__ = ("gen",)

    def __init__(self, name: str, gen: KernelGen) -> None:
        super().__init__(name)
        self.gen = gen


class DoneCall(KernelCall):
    """A call done when made: its kernel code ran when the call was made (the body yields
    it at once, so nothing runs in between); ``result`` is its return value. It holds no
    state of its own: one object serves every call with that outcome."""

    __slots__ = ("result",)

    def __init__(self, name: str, result: object) -> None:
        super().__init__(name)
        self.result = result


class ComputeCall(KernelCall):
    """Kernel.compute: the running task computes ``cycles`` CPU cycles (interrupts may
    preempt it). One object serves every computation of that length."""

    __slots__ = ("cycles",)

    def __init__(self, cycles: int) -> None:
        super().__init__("compute")
        self.cycles = cycles


class YieldCall(KernelCall):
    """A call whose kernel code is portYIELD_WITHIN_API only (vTaskDelay(0)); one object
    serves every such call."""

    __slots__ = ()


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
