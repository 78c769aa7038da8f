"""The free_heap numbers the real V7.6.0 kernel recorded, reproduced by the heap models.

Each recording's creations are turned into the pvPortMalloc requests V7.6.0 makes for them
(FREERTOS.md, "Heap"): a task allocates its TCB then depth x 4 stack bytes; a queue its
80-byte struct then length x item_size + 1 storage bytes; a binary or counting semaphore is
a queue of item size 0; a mutex is the struct only; a timer is one 40-byte block, and the
first timer also creates the timer command queue (configTIMER_QUEUE_LENGTH x 12 bytes).
vTaskStartScheduler creates IDLE, the command queue if no timer exists yet, then Tmr Svc.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import pytest
from rtos_helpers import ORACLE_DIR, ORACLE_FILES, ORACLE_SKIP, oracle_missing

from al5d_fw.rtos.config import (
    QUEUE_STRUCT_SIZE,
    STACK_WORD_SIZE,
    TASK_STATUS_SIZE,
    TIMER_COMMAND_SIZE,
    TIMER_STRUCT_SIZE,
    FreeRTOSConfig,
)
from al5d_fw.rtos.heap import Heap, create_heap

ORACLE_PARAMS = [pytest.param(path, id=path.stem) for path in ORACLE_FILES] or [
    pytest.param(None, marks=pytest.mark.skip(reason=ORACLE_SKIP), id="no-oracle")
]

Json = dict[str, Any]


def load(path: Path) -> Json:
    with path.open(encoding="utf-8") as file:
        data: Json = json.load(file)
    return data


def scenario_config(scenario: Json) -> FreeRTOSConfig:
    """The FreeRTOSConfig of a scenario's "config" (oracle README section 1.1)."""
    names = {field.name for field in dataclasses.fields(FreeRTOSConfig)}
    values = dict(scenario.get("config", {}))
    if "time_slicing" in values:
        values["use_time_slicing"] = values.pop("time_slicing")
    assert set(values) <= names, f"unknown config keys {set(values) - names}"
    return FreeRTOSConfig(**values)


class Creator:
    """Drives a heap with the requests of each creation and reports free bytes after it."""

    def __init__(self, config: FreeRTOSConfig) -> None:
        self.config = config
        self.heap: Heap = create_heap(config)
        self.timer_queue_created = False

    def allocate(self, *requests: int) -> list[int]:
        addresses = []
        for request in requests:
            address = self.heap.malloc(request)
            assert address is not None, f"pvPortMalloc({request}) failed"
            addresses.append(address)
        return addresses

    def queue(self, length: int, item_size: int) -> None:
        self.allocate(QUEUE_STRUCT_SIZE, length * item_size + 1)

    def task(self, stack_words: int) -> list[int]:
        return self.allocate(self.config.tcb_size, stack_words * STACK_WORD_SIZE)

    def timer_queue(self) -> None:
        if not self.timer_queue_created:
            self.queue(self.config.timer_queue_len, TIMER_COMMAND_SIZE)
            self.timer_queue_created = True

    def create(self, item: Json, is_task: bool) -> None:
        if is_task:
            self.task(item["stack_words"])
            return
        kind = item["kind"]
        if kind == "queue":
            self.queue(item["length"], item["item_size"])
        elif kind in ("binary_semaphore", "counting_semaphore"):
            self.queue(item.get("max", 1), 0)
        elif kind == "mutex":
            self.allocate(QUEUE_STRUCT_SIZE)
        elif kind == "timer":
            self.allocate(TIMER_STRUCT_SIZE)
            self.timer_queue()
        else:
            raise AssertionError(f"unknown object kind {kind!r}")


def creation_order(scenario: Json) -> list[tuple[Json, bool]]:
    """(object or task, is_task) in the order the oracle creates them (README 1.2, 1.3)."""
    objects = [(item, False) for item in scenario.get("objects", [])]
    tasks = [(item, True) for item in scenario.get("tasks", [])]
    if "create_order" not in scenario:
        return objects + tasks
    by_name = {item["name"]: (item, is_task) for item, is_task in objects + tasks}
    return [by_name[name] for name in scenario["create_order"]]


def replay_creations(scenario: Json) -> tuple[Creator, list[tuple[str, int]], int]:
    """Free bytes before anything, after each creation (name, bytes), at scheduler start."""
    creator = Creator(scenario_config(scenario))
    initial = creator.heap.free_bytes()
    after: list[tuple[str, int]] = []
    for item, is_task in creation_order(scenario):
        creator.create(item, is_task)
        after.append((item["name"], creator.heap.free_bytes()))
    creator.task(creator.config.minimal_stack_words)
    after.append(("IDLE", creator.heap.free_bytes()))
    creator.timer_queue()
    creator.task(creator.config.timer_task_stack_words)
    after.append(("Tmr Svc", creator.heap.free_bytes()))
    return creator, after, initial


def observed_heap(observed: list[Json]) -> tuple[int, list[tuple[str, int]], int]:
    init = next(event["free_heap"] for event in observed if event["ev"] == "init")
    creates = [(event["name"], event["free_heap"]) for event in observed if event["ev"] == "create"]
    start = next(event["free_heap"] for event in observed if event["ev"] == "start")
    return init, creates, start


@pytest.mark.parametrize("path", ORACLE_PARAMS)
def test_create_events_free_heap(path: Path) -> None:
    recording = load(path)
    init, creates, start = observed_heap(recording["observed"])
    creator, modelled, initial = replay_creations(recording["scenario"])
    assert initial == init
    assert modelled == creates
    assert creator.heap.free_bytes() == start


def test_heap2_name16_creation_by_creation() -> None:
    """heap2_name16 spelled out: every creation's cost and the figure it leaves."""
    path = ORACLE_DIR / "heap2_name16.json"
    if not path.is_file():
        pytest.skip(oracle_missing(ORACLE_DIR) if not ORACLE_FILES else f"{path} not found")
    recording = load(path)
    assert recording["scenario"]["config"]["heap"] == 2
    _, creates, start = observed_heap(recording["observed"])
    expected = [
        ("q32x1", 8184 - 88 - 48),
        ("q5x4", 8048 - 88 - 32),
        ("bin_v", 7928 - 88 - 16),
        ("bin_x", 7824 - 104),
        ("cnt", 7720 - 104),
        ("mtx", 7616 - 88),
        ("tmr1", 7528 - 48 - 88 - 136),
        ("tmr2", 7256 - 48),
        ("T64", 7208 - 88 - 264),
        ("T250", 6856 - 88 - 1008),
        ("Main", 5760 - 88 - 1032),
        ("IDLE", 4640 - 88 - 264),
        ("Tmr Svc", 4288 - 88 - 520),
    ]
    assert creates == expected
    assert start == 3680
    _, modelled, _ = replay_creations(recording["scenario"])
    assert modelled == expected


def test_heap2_name16_task_list_and_delete() -> None:
    """After start: vTaskList allocates and frees 5 x 32 bytes (neutral under heap_2); the
    deleted T64's stack and TCB come back when IDLE runs (prvDeleteTCB)."""
    path = ORACLE_DIR / "heap2_name16.json"
    if not path.is_file():
        pytest.skip(oracle_missing(ORACLE_DIR) if not ORACLE_FILES else f"{path} not found")
    recording = load(path)
    observed_values = [
        event["value"]
        for event in recording["observed"]
        if event["ev"] == "ret" and event.get("op") == "free_heap"
    ]
    scenario = recording["scenario"]
    creator = Creator(scenario_config(scenario))
    tasks: dict[str, list[int]] = {}
    for item, is_task in creation_order(scenario):
        if is_task:
            tasks[item["name"]] = creator.task(item["stack_words"])
        else:
            creator.create(item, is_task)
    creator.task(creator.config.minimal_stack_words)
    creator.timer_queue()
    creator.task(creator.config.timer_task_stack_words)
    number_of_tasks = len(tasks) + 2

    heap = creator.heap
    modelled = [heap.free_bytes()]
    for _ in range(2):
        status_array = heap.malloc(number_of_tasks * TASK_STATUS_SIZE)
        assert status_array is not None
        heap.free(status_array)
        modelled.append(heap.free_bytes())
    modelled.append(heap.free_bytes())
    tcb, stack = tasks["T64"]
    heap.free(stack)
    heap.free(tcb)
    modelled.append(heap.free_bytes())
    assert modelled == observed_values == [3680, 3680, 3680, 3680, 4032]
