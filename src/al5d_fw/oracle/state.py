"""What the ops of one replay read and write: the kernel, the objects by name, the variables.

The lookups take the op that names an object, so a missing one raises :class:`ScenarioError`
saying where.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from al5d_fw.oracle.scenario import ScenarioError, Spec
from al5d_fw.rtos.kernel import Kernel
from al5d_fw.rtos.queue import Queue
from al5d_fw.rtos.tcb import TCB
from al5d_fw.rtos.timers import Timer


@dataclass(eq=False)
class RunState:
    """The kernel of one run and the scenario's queues, timers, tasks and variables."""

    kernel: Kernel
    queues: dict[str, Queue] = field(default_factory=dict)
    timers: dict[str, Timer] = field(default_factory=dict)
    tasks: dict[str, TCB] = field(default_factory=dict)
    variables: dict[str, int] = field(default_factory=dict)
    last_wake: dict[TCB, int] = field(default_factory=dict)
    """Each task's pxPreviousWakeTime for delay_until."""

    def store(self, op: Spec, value: int) -> None:
        """Set the variable named by the op's ``store`` field, if it has one."""
        if op.has("store"):
            self.variables[op.string("store")] = value

    def set_var(self, op: Spec) -> None:
        """Run a ``set_var`` or ``add_var`` op."""
        var = op.string("var")
        if op.string("op") == "set_var":
            self.variables[var] = op.integer("value")
        else:
            self.variables[var] = self.variables.get(var, 0) + op.integer("value")

    def branch(self, op: Spec) -> list[Spec]:
        """The ops of the ``if_var`` branch taken."""
        taken = self.variables.get(op.string("var"), 0) == op.integer("eq")
        return op.specs("then" if taken else "else")

    def queue(self, op: Spec, key: str) -> Queue:
        """The queue, semaphore or mutex named by the op's ``key`` field."""
        name = op.string(key)
        queue = self.queues.get(name)
        if queue is None:
            raise ScenarioError(f"{op.where}: no queue or semaphore named {name!r}")
        return queue

    def timer(self, op: Spec) -> Timer:
        """The timer named by the op's ``timer`` field."""
        name = op.string("timer")
        timer = self.timers.get(name)
        if timer is None:
            raise ScenarioError(f"{op.where}: no timer named {name!r}")
        return timer

    def task(self, op: Spec) -> TCB | None:
        """The task named by the op's ``task`` field; None (the calling task) if it has none."""
        name = op.optional_str("task")
        if name is None:
            return None
        tcb = self.tasks.get(name) or self._kernel_task(name)
        if tcb is None:
            raise ScenarioError(f"{op.where}: no task named {name!r}")
        return tcb

    def named_task(self, op: Spec) -> TCB:
        """The task named by the op's ``task`` field, which it must have."""
        tcb = self.task(op)
        if tcb is None:
            raise ScenarioError(f"{op.where}: 'task' is required")
        return tcb

    def _kernel_task(self, name: str) -> TCB | None:
        kernel = self.kernel
        for tcb in (kernel.idle_task, kernel.timer_task):
            if tcb is not None and tcb.name == name:
                return tcb
        return None
