"""Every golden scenario replayed and compared tick by tick with its committed trace.

``pytest --force-regen`` rewrites the traces instead (as ``al5d-fw bless``) and fails each
test whose trace was new or changed, so that nothing passes silently. The environment
variable ``AL5D_FW_GOLDEN`` points the tests at another golden folder (their own tests in
test_golden_regen.py use it).
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from al5d_fw.scenario import load_scenario, run_scenario
from al5d_fw.scenario.bless import bless, golden_trace
from al5d_fw.trace import TraceReader
from al5d_fw.trace.diff import diff_traces, pwm_changes

REPOSITORY_GOLDEN = Path(__file__).resolve().parents[2] / "golden"
GOLDEN = Path(os.environ.get("AL5D_FW_GOLDEN") or REPOSITORY_GOLDEN).resolve()
SCENARIOS = sorted(GOLDEN.glob("*.toml"))
FLAWS = {
    "serial_queue_overflow": {("queue-drop", "queue xSerialReceive")},
    "program_unreachable_cyclic": {
        ("logger-flood", "LOGGER"),
        ("starvation", "task IDLE"),
        ("starvation", "task LEDB"),
    },
    "program_zero_move": {("starvation", "task IDLE"), ("starvation", "task LEDB")},
}
"""The goldens made to show a flaw of the firmware as built, and the limits they cross
(monitor, subject) under the default limits; every other golden crosses none."""


def test_there_are_golden_scenarios() -> None:
    assert len(SCENARIOS) >= 15


@pytest.mark.parametrize("path", SCENARIOS, ids=[path.stem for path in SCENARIOS])
def test_golden_trace(path: Path, tmp_path: Path, request: pytest.FixtureRequest) -> None:
    if request.config.getoption("--force-regen"):
        result = bless(path)
        if result.status != "unchanged":
            pytest.fail(f"{result.trace}: {result.describe()} (regenerated)", pytrace=False)
        return
    golden = golden_trace(path)
    if not golden.exists():
        pytest.fail(
            f"{golden} is missing: run `al5d-fw bless {path.relative_to(GOLDEN.parent)}` "
            "(or pytest --force-regen) and review the new trace",
            pytrace=False,
        )
    scenario = load_scenario(path)
    assert scenario.name == path.stem, "a golden scenario is named after its file"
    fresh = tmp_path / golden.name
    summary = run_scenario(scenario, fresh)
    result = diff_traces(golden, fresh)
    if not result.equal:
        pytest.fail(f"{path.name} differs from its golden trace:\n{result.report}", pytrace=False)
    crossed = {(crossing.monitor, crossing.subject) for crossing in summary.health.crossings}
    assert crossed == FLAWS.get(path.stem, set()), "\n".join(summary.health.lines())


def test_golden_traces_have_their_scenarios() -> None:
    orphans = [p.name for p in GOLDEN.glob("*.trace") if not p.with_suffix(".toml").exists()]
    assert orphans == []


def test_golden_headers_name_the_scenario_and_profiles() -> None:
    """Of the traces there are (test_golden_trace reports a missing one)."""
    for path in SCENARIOS:
        if not golden_trace(path).exists():
            continue
        with TraceReader(golden_trace(path)) as reader:
            header = reader.header
        assert header.scenario == path.stem
        assert header.firmware.startswith("al5d-fw ")
        assert header.fixmath in {"cmsis-cubic/lerp", "cmsis-linear/nolerp"}


def test_pick_and_place_fixed_point_a_b(tmp_path: Path) -> None:
    """The documented result (docs/scenarios.md): the same pick-and-place run on the
    cmsis-linear sine instead of cmsis-cubic moves q1, q2 and q3 by a few counts (at most
    5 = 0.2 us); q0, the wrist rotation and the gripper are untouched."""
    scenario = load_scenario(REPOSITORY_GOLDEN / "pick_and_place.toml")
    cubic, linear = tmp_path / "cubic.trace", tmp_path / "linear.trace"
    run_scenario(scenario.with_fixmath("cmsis-cubic"), cubic)
    run_scenario(scenario.with_fixmath("cmsis-linear"), linear)
    assert pwm_changes(cubic, linear) == {
        1: (0, 0),
        2: (111, 5),
        3: (291, 3),
        4: (232, 3),
        5: (0, 0),
        6: (0, 0),
    }
    assert pwm_changes(cubic, cubic) == dict.fromkeys(range(1, 7), (0, 0))
