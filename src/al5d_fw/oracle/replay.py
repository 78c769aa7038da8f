"""Replay of oracle scenarios on the kernel model, in the oracle's event format.

:class:`Replay` builds a scenario's objects and tasks on a :class:`Kernel`, runs it and
records the observed events (dicts, as in the recordings), dispatching each op through the
tables of :mod:`~al5d_fw.oracle.ops`. :func:`replay_file` is ``al5d-fw rtos-replay``. The
interpreter knows the format, never a particular scenario.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any, TextIO

from al5d_fw.oracle.compare import DIAGNOSTIC_KINDS, describe_difference, first_difference
from al5d_fw.oracle.ops import (
    ISR_OP_NAMES,
    ISR_OPS,
    TASK_OP_NAMES,
    TASK_OPS,
    VARIABLE_OPS,
    call_args,
)
from al5d_fw.oracle.scenario import (
    Event,
    ScenarioError,
    Spec,
    load_scenario_file,
    scenario_config,
)
from al5d_fw.oracle.state import RunState
from al5d_fw.output_file import write_output
from al5d_fw.rtos.calls import TaskBody
from al5d_fw.rtos.kernel import RANK_IRQ, RANK_LATER, Kernel
from al5d_fw.rtos.queue import Queue
from al5d_fw.rtos.timers import Timer
from al5d_fw.rtos.trace import TraceEvent

KERNEL_KINDS = frozenset({"switch", "tick", *DIAGNOSTIC_KINDS})
"""Kernel trace kinds that appear in the observed stream as they are."""
ERR_COULD_NOT_ALLOCATE = -1
"""errCOULD_NOT_ALLOCATE_REQUIRED_MEMORY, xTaskCreate's failure result."""


class Replay:
    """One scenario run: the kernel, the scenario's objects by name and the event list."""

    def __init__(self, scenario: Spec, fast_forward: bool = True, strict: bool = False) -> None:
        """``strict``: the kernel's strict option (``Kernel(strict=True)``); the recordings
        are of the real V7.6.0 kernel, which is the default."""
        self.scenario = scenario
        self.events: list[Event] = []
        self.kernel = Kernel(
            scenario_config(scenario),
            trace=self._on_kernel_event,
            fast_forward=fast_forward,
            strict=strict,
        )
        self.state = RunState(self.kernel)

    # ------------------------------------------------------------ events

    def _emit(self, ev: str, **fields: Any) -> None:
        kernel = self.kernel
        task = kernel.current.name if kernel.scheduler_running and kernel.current else None
        self.events.append({"ev": ev, "tick": kernel.systicks, "task": task, **fields})

    def _on_kernel_event(self, event: TraceEvent) -> None:
        if event.kind in KERNEL_KINDS:
            task = event.data["from"] if event.kind == "switch" else event.task
            self.events.append(
                {"ev": event.kind, "tick": event.systicks, "task": task, **event.data}
            )
        elif event.kind == "create" and event.data["kind"] == "kernel_task":
            self.events.append({"ev": "create", "tick": event.systicks, "task": None, **event.data})
        elif event.kind == "start":
            self.events.append(
                {"ev": "start", "tick": event.systicks, "task": event.task, **event.data}
            )

    # ------------------------------------------------------------- build

    def _check_ops(self) -> None:
        """Every op name, in tasks, callbacks, ISRs and if_var branches, must exist."""
        pending = [
            (spec, "task") for task in self.scenario.specs("tasks") for spec in task.specs("ops")
        ]
        pending += [
            (spec, "task")
            for obj in self.scenario.specs("objects")
            for spec in obj.specs("callback_ops")
        ]
        pending += [
            (spec, "ISR") for isr in self.scenario.specs("isr") for spec in isr.specs("ops")
        ]
        while pending:
            op, context = pending.pop()
            name = op.string("op")
            if name == "if_var":
                pending += [
                    (branch, context) for key in ("then", "else") for branch in op.specs(key)
                ]
            elif name not in (TASK_OP_NAMES if context == "task" else ISR_OP_NAMES):
                raise ScenarioError(f"{op.where}: unknown {context} op {name!r}")

    def run(self) -> list[Event]:
        """Create everything, start the scheduler, run to the end; the observed events."""
        self._check_ops()
        run_ticks = self.scenario.integer("run_ticks", low=0)
        kernel = self.kernel
        self._emit("init", free_heap=kernel.free_heap_size())
        for is_task, spec in self._creation_order():
            if is_task:
                self._create_task(spec)
            else:
                self._create_object(spec)
        self._schedule_isrs()
        if not kernel.start_scheduler():
            self._emit("end")
            return self.events
        kernel.run_until((run_ticks + 1) * kernel.config.cycles_per_tick)
        self._emit("end")
        return self.events

    def _creation_order(self) -> list[tuple[bool, Spec]]:
        """(is a task, spec) in creation order: objects then tasks, or ``create_order``."""
        entries = [(False, spec) for spec in self.scenario.specs("objects")]
        entries += [(True, spec) for spec in self.scenario.specs("tasks")]
        by_name: dict[str, tuple[bool, Spec]] = {}
        for entry in entries:
            name = entry[1].string("name")
            if name in by_name:
                raise ScenarioError(f"{entry[1].where}: name {name!r} is used twice")
            by_name[name] = entry
        if "create_order" not in self.scenario.data:
            return entries
        order = self.scenario.data["create_order"]
        if not isinstance(order, list) or sorted(map(str, order)) != sorted(by_name):
            raise ScenarioError("scenario.create_order must name every object and task once")
        return [by_name[name] for name in order]

    def _create_object(self, spec: Spec) -> None:
        kind = spec.string("kind")
        name = spec.string("name")
        extra: dict[str, Any] = {}
        if kind == "timer":
            timer = self._create_timer(spec, name, extra)
            created = timer is not None
        else:
            queue = self._create_queue(spec, kind, name)
            created = queue is not None
        self._emit(
            "create",
            ret=int(created),
            kind=kind,
            name=name,
            **extra,
            free_heap=self.kernel.free_heap_size(),
        )

    def _create_queue(self, spec: Spec, kind: str, name: str) -> Queue | None:
        kernel = self.kernel
        queue: Queue | None
        if kind == "queue":
            item_size = spec.integer("item_size")
            if not 1 <= item_size <= 4:
                raise ScenarioError(f"{spec.where}: item_size must be 1..4")
            queue = kernel.queue_create(spec.integer("length"), item_size, name)
        elif kind == "binary_semaphore":
            how = spec.string("create", "vSemaphoreCreateBinary")
            if how not in ("vSemaphoreCreateBinary", "xSemaphoreCreateBinary"):
                raise ScenarioError(f"{spec.where}: unknown create {how!r}")
            queue = kernel.semaphore_create_binary(name, how == "vSemaphoreCreateBinary")
        elif kind == "counting_semaphore":
            queue = kernel.semaphore_create_counting(
                spec.integer("max"), spec.integer("initial"), name
            )
        elif kind == "mutex":
            queue = kernel.mutex_create(name)
        else:
            raise ScenarioError(f"{spec.where}: unknown object kind {kind!r}")
        if queue is not None:
            self.state.queues[name] = queue
        return queue

    def _create_timer(self, spec: Spec, name: str, extra: dict[str, Any]) -> Timer | None:
        """xTimerCreate, then xTimerStart(t, 0) if asked (its result goes in ``extra``)."""
        kernel = self.kernel
        timer = kernel.timer_create(
            name,
            spec.tick_value("period"),
            spec.flag("auto_reload", False),
            self._timer_callback(spec.specs("callback_ops")),
        )
        if timer is None:
            return None
        self.state.timers[name] = timer
        if spec.flag("start", False):
            extra["start_ret"] = kernel.run_call(kernel.timers.start(timer, 0))
        return timer

    def _create_task(self, spec: Spec) -> None:
        kernel = self.kernel
        name = spec.string("name")
        ops = spec.specs("ops")
        at_end = self._at_end(spec)
        if at_end == "loop" and not ops:
            raise ScenarioError(f"{spec.where}: at_end 'loop' needs at least one op")
        tcb = kernel.create_task(
            lambda: self._task_body(ops, at_end),
            name,
            spec.integer("stack_words"),
            spec.integer("priority"),
        )
        if tcb is None:
            self._emit(
                "create",
                ret=ERR_COULD_NOT_ALLOCATE,
                kind="task",
                name=name,
                free_heap=kernel.free_heap_size(),
            )
            return
        self.state.tasks[name] = tcb
        self._emit(
            "create",
            ret=1,
            kind="task",
            name=name,
            kernel_name=tcb.name,
            number=tcb.number,
            free_heap=kernel.free_heap_size(),
        )

    @staticmethod
    def _at_end(spec: Spec) -> str:
        if spec.data.get("loop") is True:
            return "loop"
        at_end = spec.data.get("at_end", "suspend")
        if at_end is True:
            return "loop"
        if at_end not in ("loop", "suspend", "delete"):
            raise ScenarioError(f"{spec.where}: at_end must be loop, suspend or delete")
        return str(at_end)

    def _schedule_isrs(self) -> None:
        cycles_per_tick = self.kernel.config.cycles_per_tick
        for index, spec in enumerate(self.scenario.specs("isr")):
            when = spec.string("when", "settled")
            if when not in ("settled", "tick"):
                raise ScenarioError(f"{spec.where}: when must be 'settled' or 'tick'")
            # a tick ISR runs after SysTick T; the first SysTick is T = 1
            at_tick = spec.integer("at_tick", low=1 if when == "tick" else 0)
            rank = RANK_IRQ if when == "tick" else RANK_LATER
            handler = self._isr_handler(index, when, spec.flag("yield", True), spec.specs("ops"))
            self.kernel.schedule_interrupt(at_tick * cycles_per_tick, handler, rank)

    # ----------------------------------------------------- task side

    def _task_body(self, ops: list[Spec], at_end: str) -> TaskBody:
        kernel = self.kernel
        while True:
            yield from self._run_ops(ops)
            if at_end == "loop":
                continue
            self._emit("ops_end", action=at_end)
            if at_end == "delete":
                yield kernel.task_delete(None)
            else:
                yield kernel.task_suspend(None)

    def _timer_callback(self, ops: list[Spec]) -> Callable[[Timer], TaskBody]:
        def callback(timer: Timer) -> TaskBody:
            self._emit("timer_callback", timer=timer.name)
            yield from self._run_ops(ops)

        return callback

    def _run_ops(self, ops: list[Spec]) -> TaskBody:
        state = self.state
        for op in ops:
            self.kernel.count_step()
            name = op.string("op")
            if name == "if_var":
                yield from self._run_ops(state.branch(op))
            elif name in VARIABLE_OPS:
                state.set_var(op)
            elif name == "record":
                self._emit("record", label=op.string("label"))
            else:
                handler = TASK_OPS[name]
                self._emit("call", op=name, args=call_args(op, name))
                result = handler(state, op)
                fields = result if isinstance(result, dict) else (yield from result)
                self._emit("ret", op=name, **fields)

    # ------------------------------------------------------ ISR side

    def _isr_handler(
        self, index: int, when: str, wants_yield: bool, ops: list[Spec]
    ) -> Callable[[], bool]:
        def handler() -> bool:
            self._emit("isr", isr=index, when=when)
            woken = self._run_isr_ops(ops)
            self._emit("isr_exit", isr=index, woken=int(woken), **{"yield": int(wants_yield)})
            return wants_yield and woken

        return handler

    def _run_isr_ops(self, ops: list[Spec]) -> bool:
        state = self.state
        woken = False
        for op in ops:
            name = op.string("op")
            if name == "if_var":
                woken = self._run_isr_ops(state.branch(op)) or woken
            elif name in VARIABLE_OPS:
                state.set_var(op)
            else:
                result = ISR_OPS[name](state, op)
                woken = woken or result.woken
                args = {key: value for key, value in op.data.items() if key != "op"}
                self._emit("isr_op", op=name, args=args, **result.fields, woken=int(result.woken))
        return woken


def replay(scenario: Spec, fast_forward: bool = True, strict: bool = False) -> list[Event]:
    """Run ``scenario`` on the kernel model; the observed events in the recorded format."""
    return Replay(scenario, fast_forward, strict).run()


def replay_file(
    path: Path,
    out: Path | None = None,
    compare: bool = False,
    with_diagnostics: bool = True,
    fast_forward: bool = True,
    stream: TextIO | None = None,
    strict: bool = False,
) -> int:
    """``al5d-fw rtos-replay``: replay a scenario file; exit status (0 ok, 1 differs).

    Without ``out`` the events are printed one JSON object per line; with it they are
    written as a recording (``{"scenario", "observed"}``). ``compare`` checks them against
    the file's own ``observed`` list and prints "identical" or the first difference.
    ``strict``: replay on a strict kernel (:class:`Replay`).
    """
    stream = stream if stream is not None else sys.stdout
    scenario, recorded = load_scenario_file(path)
    observed = replay(scenario, fast_forward, strict)
    if out is not None:
        document = {"scenario": scenario.data, "observed": observed}
        write_output(out, json.dumps(document, indent=1) + "\n")
    elif not compare:
        for event in observed:
            print(json.dumps(event), file=stream)
    if not compare:
        return 0
    if recorded is None:
        raise ScenarioError(f"{path}: no 'observed' events to compare with")
    index = first_difference(recorded, observed, with_diagnostics)
    if index is None:
        print("identical", file=stream)
        return 0
    print(describe_difference(recorded, observed, index, with_diagnostics), file=stream)
    return 1
