"""Random scenarios: the kernel never breaks, and fast-forward equals stepping every tick."""

from __future__ import annotations

from typing import Any

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from rtos_helpers import run

from al5d_fw.oracle.replay import Replay
from al5d_fw.oracle.scenario import Spec
from al5d_fw.rtos.kernel import Kernel

OBJECTS = [
    {"kind": "queue", "name": "q", "length": 2, "item_size": 1},
    {"kind": "binary_semaphore", "name": "s", "create": "xSemaphoreCreateBinary"},
    {"kind": "counting_semaphore", "name": "c", "max": 2, "initial": 1},
    {"kind": "mutex", "name": "m"},
    {
        "kind": "timer",
        "name": "t",
        "period": 3,
        "auto_reload": True,
        "start": True,
        "callback_ops": [{"op": "sem_give", "sem": "s"}],
    },
]
TASKS = ["A", "B", "C"]
timeouts = st.sampled_from([0, 1, 3, "portMAX_DELAY"])


def _op(draw: st.DrawFn, name: str) -> list[dict[str, Any]]:
    kind = draw(st.integers(0, 11))
    if kind == 0:
        return [{"op": "delay", "ticks": draw(st.integers(0, 4))}]
    if kind == 1:
        return [{"op": "work", "ticks": draw(st.integers(1, 3))}]
    if kind == 2:
        return [
            {
                "op": "queue_send",
                "queue": "q",
                "value": draw(st.integers(0, 300)),
                "timeout": draw(timeouts),
            }
        ]
    if kind == 3:
        return [{"op": "queue_receive", "queue": "q", "timeout": draw(timeouts)}]
    if kind == 4:
        return [
            {"op": "sem_take", "sem": draw(st.sampled_from(["s", "c"])), "timeout": draw(timeouts)}
        ]
    if kind == 5:
        return [{"op": "sem_give", "sem": draw(st.sampled_from(["s", "c"]))}]
    if kind == 6:
        flag = f"held_{name}"
        return [
            {"op": "mutex_take", "mutex": "m", "timeout": draw(timeouts), "store": flag},
            {"op": "work", "ticks": 1},
            {
                "op": "if_var",
                "var": flag,
                "eq": 1,
                "then": [{"op": "mutex_give", "mutex": "m"}],
                "else": [],
            },
        ]
    if kind == 7:
        return [
            {
                "op": "priority_set",
                "task": draw(st.sampled_from([None, *TASKS])),
                "priority": draw(st.integers(1, 4)),
            }
        ]
    if kind == 8:
        return [{"op": "task_resume", "task": draw(st.sampled_from(TASKS))}]
    if kind == 9:
        return [{"op": draw(st.sampled_from(["task_list", "yield", "get_tick", "free_heap"]))}]
    if kind == 10:
        return [{"op": "timer_change_period", "timer": "t", "period": draw(st.integers(1, 5))}]
    return [
        {"op": "suspend_all"},
        {"op": "work", "ticks": draw(st.integers(0, 2))},
        {"op": "resume_all"},
    ]


@st.composite
def scenarios(draw: st.DrawFn) -> dict[str, Any]:
    tasks = []
    for name in TASKS:
        ops = [op for _ in range(draw(st.integers(1, 5))) for op in _op(draw, name)]
        at_end = draw(st.sampled_from(["loop", "suspend", "delete"]))
        if at_end == "loop":
            ops.insert(0, {"op": "delay", "ticks": draw(st.integers(1, 3))})
        tasks.append(
            {
                "name": name,
                "priority": draw(st.integers(1, 4)),
                "stack_words": 64,
                "ops": ops,
                "at_end": at_end,
            }
        )
    isr_ops = st.sampled_from(
        [
            {"op": "queue_send_from_isr", "queue": "q", "value": 7},
            {"op": "queue_receive_from_isr", "queue": "q"},
            {"op": "sem_give_from_isr", "sem": "s"},
            {"op": "task_resume_from_isr", "task": "B"},
            {"op": "timer_reset_from_isr", "timer": "t"},
        ]
    )
    whens = draw(st.lists(st.sampled_from(["settled", "tick"]), max_size=4))
    isr = [
        {
            # a tick ISR runs after SysTick T >= 1; a settled one also after start-up (T = 0)
            "at_tick": draw(st.integers(1 if when == "tick" else 0, 12)),
            "when": when,
            "yield": draw(st.booleans()),
            "ops": draw(st.lists(isr_ops, min_size=1, max_size=2)),
        }
        for when in whens
    ]
    return {"name": "random", "objects": OBJECTS, "tasks": tasks, "isr": isr, "run_ticks": 14}


def _check_lists(kernel: Kernel) -> None:
    """Every task is in exactly one state list, ready lists match priorities, delays sort."""
    state_lists = [
        *kernel.ready_lists,
        kernel.delayed_list,
        kernel.overflow_delayed_list,
        kernel.suspended_list,
        kernel.tasks_waiting_termination,
    ]
    members = [item.owner for lst in state_lists for item in lst.items()]
    assert len(members) == len(set(map(id, members))) == kernel.current_number_of_tasks
    for priority, ready in enumerate(kernel.ready_lists):
        assert all(
            item.owner is not None and item.owner.priority == priority for item in ready.items()
        )
    for delayed in (kernel.delayed_list, kernel.overflow_delayed_list):
        wake_ticks = [item.value for item in delayed.items()]
        assert wake_ticks == sorted(wake_ticks)
    if not kernel.scheduler_suspended:
        current = kernel.running_task()
        assert current.generic_item.container is kernel.ready_lists[current.priority]


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scenarios())
def test_random_scenario_runs_identically_fast_forwarded_and_stepped(data: dict[str, Any]) -> None:
    events = run(data)
    assert events[-1]["ev"] == "end"
    assert events[-1]["tick"] == 14


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scenarios())
def test_random_scenario_leaves_the_kernel_lists_consistent(data: dict[str, Any]) -> None:
    replay = Replay(Spec(data, "scenario"))
    replay.run()
    _check_lists(replay.kernel)
