"""``al5d-fw rtos-replay``: print, write, compare; clear errors for bad scenario files."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from rtos_helpers import FOREVER, run, scenario, task

from al5d_fw.cli import main

SMALL = scenario(
    [task("A", 1, [{"op": "delay", "ticks": 2}, {"op": "record", "label": "x"}])], run_ticks=3
)


def _write(tmp_path: Path, data: object, name: str = "s.json") -> Path:
    path = tmp_path / name
    path.write_text(json.dumps(data), encoding="utf-8")
    return path


def test_prints_one_event_per_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["rtos-replay", str(_write(tmp_path, SMALL))]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [json.loads(line) for line in lines] == run(SMALL)


def test_out_then_compare_is_identical(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    source = _write(tmp_path, SMALL)
    out = tmp_path / "observed.json"
    assert main(["rtos-replay", str(source), "--out", str(out)]) == 0
    assert main(["rtos-replay", str(out), "--compare", "--stepped"]) == 0
    assert capsys.readouterr().out.strip() == "identical"


def test_compare_reports_the_first_difference(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    events = run(SMALL)
    changed = [dict(e) for e in events]
    record = next(e for e in changed if e["ev"] == "record")
    record["label"] = "y"
    path = _write(tmp_path, {"scenario": SMALL, "observed": changed})
    assert main(["rtos-replay", str(path), "--compare"]) == 1
    report = capsys.readouterr().out
    assert "first difference at compared event" in report
    assert ">> " in report and '"label": "y"' in report and '"label": "x"' in report


def _one_task(ops: list[dict[str, object]], at_end: str = "suspend", **extra: object) -> str:
    """A scenario of one task A (priority 1) as JSON text; ``extra``: more scenario keys."""
    return json.dumps(scenario([task("A", 1, ops, at_end)], run_ticks=3) | extra)


QUEUE_1 = {"kind": "queue", "name": "q", "length": 1, "item_size": 1}
MUTEX = {"kind": "mutex", "name": "m"}
TIMER = {"kind": "timer", "name": "t", "period": 2, "auto_reload": True}
BAD_SCENARIOS = [
    ("{not json", "not valid JSON"),
    (
        json.dumps(
            {
                "tasks": [{"name": "A", "priority": 1, "stack_words": 64, "ops": [{"op": "fly"}]}],
                "run_ticks": 1,
            }
        ),
        "unknown task op",
    ),
    (json.dumps({"tasks": [], "run_ticks": "soon"}), "'run_ticks' must be an integer"),
    (json.dumps({"tasks": [], "run_ticks": -5}), "'run_ticks' must be at least 0, got -5"),
    (json.dumps({"config": {"heap": 3}, "tasks": [], "run_ticks": 1}), "heap must be one of"),
    (
        json.dumps({"config": {"total_heap_size": -100}, "tasks": [], "run_ticks": 1}),
        "scenario.config: total_heap_size must be 32..2147483647 bytes, not -100",
    ),
    (
        json.dumps(
            {
                "objects": [{"kind": "queue", "name": "q", "length": 2, "item_size": 9}],
                "run_ticks": 1,
            }
        ),
        "item_size must be 1..4",
    ),
    (
        json.dumps(
            {
                "isr": [
                    {
                        "at_tick": 99,
                        "ops": [{"op": "if_var", "var": "x", "eq": 1, "then": [{"op": "delay"}]}],
                    }
                ],
                "run_ticks": 1,
            }
        ),
        "scenario.isr[0].ops[0].then[0]: unknown ISR op 'delay'",
    ),
    (
        json.dumps({"isr": [{"at_tick": -1, "ops": []}], "run_ticks": 1}),
        "scenario.isr[0]: 'at_tick' must be at least 0, got -1",
    ),
    (
        json.dumps({"isr": [{"at_tick": 0, "when": "tick", "ops": []}], "run_ticks": 1}),
        "scenario.isr[0]: 'at_tick' must be at least 1, got 0",
    ),
    (
        json.dumps({"tasks": [{"name": "A", "priority": 12, "stack_words": 64}], "run_ticks": 1}),
        "configASSERT: start-up code: xTaskCreate: priority 12 outside 0..9",
    ),
    (
        _one_task([{"op": "task_suspend", "task": "IDLE"}]),
        "configASSERT: task 'A': vTaskSuspend: vTaskSwitchContext: no task is ready",
    ),
    (
        _one_task([{"op": "task_delete", "task": "IDLE"}]),
        "configASSERT: task 'A': vTaskSuspend: vTaskSwitchContext: no task is ready",
    ),
    (
        _one_task(
            [
                {"op": "suspend_all"},
                {"op": "queue_receive", "queue": "q", "timeout": 3},
                {"op": "resume_all"},
            ],
            objects=[QUEUE_1],
        ),
        "task 'A': xQueueReceive: blocks while the scheduler is suspended: FreeRTOS 7.6.0 "
        "never returns from this call (its loop vListInserts the task's event item, already in "
        "q.xTasksWaitingToReceive, a second time",
    ),
    (
        _one_task(
            [
                {"op": "mutex_take", "mutex": "m"},
                {"op": "suspend_all"},
                {"op": "mutex_take", "mutex": "m", "timeout": FOREVER},
            ],
            objects=[MUTEX],
        ),
        "task 'A': xSemaphoreTake: blocks while the scheduler is suspended: FreeRTOS 7.6.0",
    ),
    (_one_task([], "loop"), "scenario.tasks[0]: at_end 'loop' needs at least one op"),
    (
        _one_task([{"op": "yield"}], "loop"),
        "task 'A': more than 100000 kernel calls or scenario ops at tick 0 (cycle 0) without "
        "virtual time advancing",
    ),
    (
        _one_task([{"op": "record", "label": "r"}], "loop"),
        "task 'A': more than 100000 kernel calls or scenario ops at tick 0",
    ),
    (
        _one_task([{"op": "delay", "ticks": -2}]),
        "scenario.tasks[0].ops[0]: 'ticks' must be 0..4294967295, got -2",
    ),
    (
        _one_task([{"op": "work", "ticks": -1}]),
        "scenario.tasks[0].ops[0]: 'ticks' must be 0..4294967295, got -1",
    ),
    (
        _one_task([{"op": "delay_until", "increment": 2**32}]),
        "scenario.tasks[0].ops[0]: 'increment' must be 0..4294967295, got 4294967296",
    ),
    (
        _one_task([{"op": "timer_change_period", "timer": "t", "period": -1}], objects=[TIMER]),
        "scenario.tasks[0].ops[0]: 'period' must be 0..4294967295, got -1",
    ),
    (
        _one_task([{"op": "timer_change_period", "timer": "t", "period": 0}], objects=[TIMER]),
        "configASSERT: task 'A': xTimerChangePeriod: period 0 ticks",
    ),
]
"""(scenario file text, message on stderr) of bad input to ``al5d-fw rtos-replay``."""


@pytest.mark.parametrize(("content", "message"), BAD_SCENARIOS)
def test_bad_scenario_gives_a_message_not_a_traceback(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], content: str, message: str
) -> None:
    path = tmp_path / "bad.json"
    path.write_text(content, encoding="utf-8")
    assert main(["rtos-replay", str(path)]) == 2
    assert message in capsys.readouterr().err


@pytest.mark.parametrize("out", ["missing/observed.json", "."])
def test_an_unwritable_out_gives_a_message_not_a_traceback(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], out: str
) -> None:
    source = _write(tmp_path, SMALL)
    target = tmp_path / out  # a missing directory; a directory
    assert main(["rtos-replay", str(source), "--out", str(target)]) == 2
    assert capsys.readouterr().err.startswith(f"al5d-fw rtos-replay: cannot write {target}: ")
