"""``al5d-fw run --fail-on``, ``--health-json``, a scenario's ``[health]`` table and the trace's
``health`` lines: exit codes, messages, files."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from al5d_fw.cli import EXIT_ERROR, EXIT_HEALTH, main
from al5d_fw.health import HealthSpecError, parse_fail_on
from al5d_fw.scenario import ScenarioError, parse_scenario
from al5d_fw.trace import TraceReader

GOLDEN = Path(__file__).resolve().parents[2] / "golden"
CI_SPEC = "starvation=100ms,overrun,queue-drop,logger-flood=10/s"
ZERO_MOVE = """\
[scenario]
name = "zero_move"
end_after_ms = 400
{health}
[[action]]
send = "PWMON"

[[action]]
until = "idle"

[[action]]
send = "CYCLIC"

[[action]]
send = "INSTR"
commands = [[304, 0, 215, 0, 0, 22, 50, 0]]
"""


def _zero_move(folder: Path, health: str = "") -> Path:
    path = folder / "zero_move.toml"
    path.write_text(ZERO_MOVE.format(health=health), encoding="utf-8")
    return path


def test_fail_on_exits_with_its_code_naming_monitor_task_and_time(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    report = tmp_path / "health.json"
    status = main(
        [
            "run",
            str(_zero_move(tmp_path)),
            "--quiet",
            "--fail-on",
            CI_SPEC,
            "--health-json",
            str(report),
        ]
    )
    err = capsys.readouterr().err
    assert status == EXIT_HEALTH == 5
    assert err.splitlines() == [
        "al5d-fw run: health: starvation: task IDLE: Ready without running for 100.000 ms "
        "(since 44.169 ms) at 144.169 ms (limit 100.000 ms)",
        "al5d-fw run: health: starvation: task LEDB: Ready without running for 100.000 ms "
        "(since 261.000 ms) at 361.000 ms (limit 100.000 ms)",
    ]
    document = json.loads(report.read_text(encoding="utf-8"))
    assert document["fail_on"] == ["starvation", "overrun", "queue-drop", "logger-flood"]
    assert [(c["monitor"], c["subject"], c["cycle"]) for c in document["failed"]] == [
        ("starvation", "task IDLE", 14_416_914),
        ("starvation", "task LEDB", 36_100_000),
    ]
    tasks = {task["name"]: task for task in document["tasks"]}
    assert (
        tasks["LEDB"]["cpu_cycles"] == 0
        and tasks["AUTO"]["cpu_cycles"] > 0.8 * document["elapsed_cycles"]
    )
    assert sum(task["cpu_cycles"] for task in document["tasks"]) == document["elapsed_cycles"]


def test_a_healthy_golden_passes_the_ci_limits(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    report = tmp_path / "health.json"
    args = [
        "run",
        str(GOLDEN / "pick_and_place.toml"),
        "--fail-on",
        CI_SPEC,
        "--health-json",
        str(report),
    ]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "limits crossed: none" in out and "health over 21800.000 ms:" in out
    assert json.loads(report.read_text(encoding="utf-8"))["failed"] == []


def test_crossings_without_fail_on_are_reported_but_do_not_fail(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    trace = tmp_path / "out.trace"
    assert main(["run", str(_zero_move(tmp_path)), "--trace", str(trace)]) == 0
    out = capsys.readouterr().out
    assert "limits crossed: 2" in out
    with TraceReader(trace) as reader:
        lines = [event for event in reader if event.kind == "health"]
    assert [dict(event.fields)["subject"] for event in lines] == ["task IDLE", "task LEDB"]
    first = dict(lines[0].fields)
    assert first["monitor"] == "starvation" and first["crossed"] == "14416914"
    assert lines[0].cycle >= 14_416_914 and first["limit"] == "100.000 ms"


def test_a_scenario_sets_its_own_limits(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    strict = _zero_move(tmp_path, '\n[health]\nfail_on = "starvation=200ms"\n')
    assert main(["run", str(strict), "--quiet"]) == EXIT_HEALTH
    err = capsys.readouterr().err
    assert "(since 261.000 ms) at 461.000 ms (limit 200.000 ms)" not in err  # ends at 440 ms
    assert err.splitlines()[0].startswith("al5d-fw run: health: starvation: task IDLE:")
    assert "(limit 200.000 ms)" in err
    # the command line's threshold for the same monitor wins
    assert main(["run", str(strict), "--quiet", "--fail-on", "starvation=1s"]) == 0
    listed = _zero_move(tmp_path, '\n[health]\nfail_on = ["queue-drop", "overrun=3"]\n')
    assert parse_scenario(listed.read_text(encoding="utf-8")).fail_on == {
        "queue-drop": 0,
        "overrun": 3,
    }


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("starvation=1x", "'starvation=1x': not a time (e.g. starvation=100ms, 500us or 2s)"),
        ("hunger", "'hunger': unknown monitor (one of starvation, overrun, queue-drop"),
        ("stack", "'stack': stack needs a value (stack=WORDS)"),
        ("overrun,overrun=2", "'overrun=2': overrun is named twice"),
        ("overrun=", "'overrun=': no value after '='"),
        ("logger-flood=10/min", "'logger-flood=10/min': not a rate (e.g. logger-flood=10/s)"),
        ("queue-drop=-1", "'queue-drop=-1': not a whole number (queue-drop or queue-drop=N)"),
        ("overrun,,", "empty item in 'overrun,,'"),
    ],
)
def test_a_bad_spec_is_one_line(
    spec: str, message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(
        HealthSpecError, match="^" + message.replace("(", r"\(").replace(")", r"\)")
    ):
        parse_fail_on(spec)
    assert main(["run", str(_zero_move(tmp_path)), "--quiet", "--fail-on", spec]) == EXIT_ERROR
    (line,) = capsys.readouterr().err.splitlines()
    assert line.startswith(f"al5d-fw run: {message}")


def test_a_bad_health_table_names_file_and_line(tmp_path: Path) -> None:
    bad = _zero_move(tmp_path, '\n[health]\nfail_on = "starvation=soon"\n')
    with pytest.raises(
        ScenarioError, match=r"zero_move.toml:6: fail_on: 'starvation=soon': not a time"
    ):
        parse_scenario(bad.read_text(encoding="utf-8"), str(bad))
    wrong = _zero_move(tmp_path, "\n[health]\nfail_on = 3\n")
    with pytest.raises(ScenarioError, match=r":6: fail_on must be a string or an array of strings"):
        parse_scenario(wrong.read_text(encoding="utf-8"), str(wrong))
    unknown = _zero_move(tmp_path, "\n[health]\nlimit = 3\n")
    with pytest.raises(ScenarioError, match=r":6: unknown key 'limit' in \[health\]"):
        parse_scenario(unknown.read_text(encoding="utf-8"), str(unknown))


def test_strict_kernel_runs_a_golden_unchanged(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", str(GOLDEN / "tasklist_freeheap.toml"), "--quiet", "--strict-kernel"]) == 0
