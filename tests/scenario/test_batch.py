"""``al5d-fw batch``: goldens under a matrix of configurations, in parallel, one row each."""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path
from typing import Any

import pytest

from al5d_fw.cli import main
from al5d_fw.rtos.calls import KernelAssertError, ZeroTimeLoopError
from al5d_fw.rtos.heap import HeapAssertError
from al5d_fw.scenario import batch
from al5d_fw.scenario.batch import Row
from al5d_fw.trace import diff_traces
from al5d_fw.user_c.runtime import UserCodeError

ROOT = Path(__file__).resolve().parents[2]
GOLDEN = ROOT / "golden"
MATRIX = "config=default,cmsis-linear/nolerp"
WALL = re.compile(r"\d+\.\d\d s")


def run_cli(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    status = main(["batch", "--no-progress", *argv])
    out, err = capsys.readouterr()
    return status, out, err


def golden(tmp_path: Path, name: str) -> Path:
    """A copy of golden/<name>.toml and its trace in tmp_path."""
    for suffix in (".toml", ".trace"):
        shutil.copy(GOLDEN / f"{name}{suffix}", tmp_path / f"{name}{suffix}")
    return tmp_path / f"{name}.toml"


def broken(tmp_path: Path) -> Path:
    path = tmp_path / "broken.toml"
    path.write_text("[scenario\nname = 1\n", encoding="utf-8")
    return path


def report(path: Path) -> dict[str, Any]:
    data: dict[str, Any] = json.loads(path.read_text(encoding="utf-8"))
    return data


def without_wall(data: dict[str, Any]) -> dict[str, Any]:
    """The report without what depends on the back end: wall times and its description."""
    runs = [{k: v for k, v in run.items() if k != "wall_s"} for run in data["runs"]]
    return {**{k: v for k, v in data.items() if k not in ("wall_s", "parallel")}, "runs": runs}


def test_every_golden_equals_its_trace(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.chdir(ROOT)
    status, out, err = run_cli(capsys, "--all", "--jobs", "1")
    lines = out.splitlines()
    goldens = sorted(GOLDEN.glob("*.toml"))
    assert status == 0, out
    assert err == ""
    assert lines[0].split() == ["scenario", "configuration", "result", "health", "wall"]
    assert [line.split()[0] for line in lines[1:-1]] == [f"golden/{p.name}" for p in goldens]
    assert all(line.split()[2] == "equal" for line in lines[1:-1])
    assert lines[-1].startswith(f"{len(goldens)} runs: {len(goldens)} equal, 0 differ, ")


def test_a_matrix_gives_one_equal_and_one_differing_run(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.chdir(ROOT)
    out_json = tmp_path / "batch.json"
    argv = ("golden/online_cartesian.toml", "--matrix", MATRIX, "--jobs", "1")
    status, out, err = run_cli(capsys, *argv, "--json", str(out_json))
    assert (status, err) == (1, "")
    rows = out.splitlines()[1:3]
    assert "cmsis-cubic/lerp (default)" in rows[0] and " equal " in rows[0]
    assert re.search(r"cmsis-linear/nolerp +differs at tick \d+ \(\d+ lines\) +ok ", rows[1])
    data = report(out_json)
    assert (data["report"], data["format"]) == ("al5d-fw batch", 1)
    equal, differs = data["runs"]
    assert equal["status"] == "equal" and equal["first_tick"] is None
    assert equal["health"]["version"] and equal["crossings"] == []
    assert differs["status"] == "differs" and differs["exit_status"] == 1
    assert differs["spec"] == differs["config"] == "cmsis-linear/nolerp"
    assert f"first difference at tick {differs['first_tick']} " in "\n".join(differs["divergence"])
    assert not any(line.startswith(("A: ", "B: ")) for line in differs["divergence"])
    assert data["totals"] == {
        "runs": 2,
        "equal": 1,
        "differs": 1,
        "no_golden": 0,
        "error": 0,
        "exit_status": 1,
    }
    assert data["parallel"] == {"backend": "this process", "jobs": 1}


@pytest.mark.parametrize(
    ("items", "specs"),
    [
        ((), ("",)),
        (("config=default,cmsis-linear/nolerp",), ("default", "cmsis-linear/nolerp")),
        (
            ("config=sine=cmsis-linear,atan=nolerp;default",),
            ("sine=cmsis-linear,atan=nolerp", "default"),
        ),
        (("config=sine=cmsis-linear,atan=nolerp;",), ("sine=cmsis-linear,atan=nolerp",)),
        (
            ("config=default, nolerp", "config=nolerp,cmsis-linear"),
            ("default", "nolerp", "cmsis-linear"),
        ),
    ],
)
def test_matrix_values(items: tuple[str, ...], specs: tuple[str, ...]) -> None:
    assert batch.parse_matrix(items) == specs


def test_a_semicolon_list_runs_specs_with_commas(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.chdir(ROOT)
    matrix = "config=sine=cmsis-linear,atan=nolerp;cmsis-linear/nolerp"
    status, out, _ = run_cli(capsys, "golden/fixmath_linear_nolerp.toml", "--matrix", matrix)
    rows = out.splitlines()[1:3]
    assert status == 0
    spec = "(sine=cmsis-linear,atan=nolerp)"
    assert rows[0].split()[1:4] == ["cmsis-linear/nolerp", spec, "equal"]
    assert rows[1].split()[1:3] == ["cmsis-linear/nolerp", "equal"]


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (("--matrix", "profile=nolerp"), "unknown key 'profile' (known: config)"),
        (("--matrix", "config"), "expected KEY=V1,V2,..."),
        (("--matrix", "config=default,,nolerp"), "an empty value"),
        (("--matrix", "config="), "an empty value"),
        (("--matrix", "config=default;sine=cubic"), "--matrix config value 'sine=cubic': "),
        (("--matrix", "config=nolerp,frobnicate=1"), "unknown key 'frobnicate'"),
        (("--dask", "tcp://127.0.0.1:9", "--jobs", "2"), "--jobs does not apply"),
        (("--json", "/nonexistent/batch.json"), "does not exist"),
    ],
)
def test_bad_options_are_one_line_before_any_run(
    argv: tuple[str, ...], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    status, out, err = run_cli(capsys, str(GOLDEN / "reset.toml"), *argv)
    assert (status, out) == (2, "")
    assert err.startswith("al5d-fw batch: ") and message in err
    assert err.count("\n") == 1 and "Traceback" not in err


def test_nothing_to_run(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.chdir(tmp_path)
    status, out, err = run_cli(capsys, "--all")
    assert (status, out) == (2, "")
    assert err == "al5d-fw batch: nothing to run (no golden/*.toml here; see --help)\n"


def test_a_broken_scenario_is_an_error_row_and_the_others_are_reported(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    good, bad = golden(tmp_path, "reset"), broken(tmp_path)
    out_json = tmp_path / "batch.json"
    status, out, err = run_cli(capsys, str(good), str(bad), "--jobs", "1", "--json", str(out_json))
    assert (status, err) == (2, "")
    lines = out.splitlines()
    assert " equal " in lines[1]
    assert f"{bad} own " in lines[2] and f"error: {bad}:1: TOML syntax" in lines[2]
    assert lines[-1].startswith("2 runs: 1 equal, 0 differ, 0 no golden, 1 error; exit status 2;")
    row = report(out_json)["runs"][1]
    assert (row["status"], row["exit_status"], row["config"]) == ("error", 2, "")
    assert row["error"].startswith(f"{bad}:1: ") and row["health"] is None


def test_a_scenario_without_golden_is_reported(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    alone = tmp_path / "alone.toml"
    shutil.copy(GOLDEN / "reset.toml", alone)
    out_json = tmp_path / "batch.json"
    status, out, _ = run_cli(capsys, str(alone), "--json", str(out_json))
    assert status == 2
    assert " no golden " in out.splitlines()[1]
    row = report(out_json)["runs"][0]
    assert (row["status"], row["exit_status"]) == ("no golden", 2)
    assert row["error"] == f"no golden trace {tmp_path / 'alone.trace'} (al5d-fw bless {alone})"
    assert row["health"] is not None


CRASH_ON_Q0 = """\
int32_t twin_pwm_match(int joint, int32_t value)
{
    if (joint == 0 && value > 1000) { volatile int *p = 0; return *p; }
    return 36500 - value * 5 / 2;
}
"""


def test_a_crash_of_the_users_c_is_exit_status_4(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    source = tmp_path / "crash.c"
    source.write_text(CRASH_ON_Q0, encoding="utf-8")
    scenario = golden(tmp_path, "online_cartesian")
    out_json = tmp_path / "batch.json"
    matrix = f"config=default,c={source}"
    status, _, err = run_cli(capsys, str(scenario), "--matrix", matrix, "--json", str(out_json))
    assert (status, err) == (4, "")
    equal, crashed = report(out_json)["runs"]
    assert equal["status"] == "equal"
    assert (crashed["status"], crashed["exit_status"]) == ("error", 4)
    assert crashed["config"] == "cmsis-cubic/lerp,c=crash.c"
    assert crashed["error"].startswith("user C: twin_pwm_match crashed (SIGSEGV)")


def test_the_report_is_the_same_on_every_back_end(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    scenarios = [str(golden(tmp_path, "reset")), str(golden(tmp_path, "online_cartesian"))]
    scenarios.append(str(broken(tmp_path)))
    outputs = []
    backends = {
        "serial": ("--jobs", "1"),
        "pool": ("--jobs", "2"),
        "dask": ("--dask", "local", "--jobs", "2"),
    }
    for name, backend in backends.items():
        out_json = tmp_path / f"{name}.json"
        status, out, _ = run_cli(
            capsys, *scenarios, "--matrix", MATRIX, *backend, "--json", str(out_json)
        )
        assert status == 2
        outputs.append((WALL.sub("- s", out), without_wall(report(out_json))))
    assert outputs[0] == outputs[1] == outputs[2]
    statuses = [row["status"] for row in outputs[0][1]["runs"]]
    assert statuses == ["equal", "differs", "equal", "differs", "error", "error"]


def test_kept_traces_are_the_goldens_for_equal_runs(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    scenario = golden(tmp_path, "reset")
    traces = tmp_path / "traces" / "new"
    out_json = tmp_path / "batch.json"
    argv = (str(scenario), "--matrix", MATRIX, "--traces", str(traces), "--json", str(out_json))
    status, _, _ = run_cli(capsys, *argv)
    assert status == 1
    assert sorted(p.name for p in traces.iterdir()) == [
        "reset.cmsis-linear_nolerp.trace",
        "reset.default.trace",
    ]
    equal, differs = report(out_json)["runs"]
    assert equal["trace"] == str(traces / "reset.default.trace")
    assert diff_traces(tmp_path / "reset.trace", equal["trace"]).equal
    assert not diff_traces(tmp_path / "reset.trace", differs["trace"]).equal


def test_trace_names_are_unique_and_safe(tmp_path: Path) -> None:
    scenarios = [Path("a/reset.toml"), Path("b/reset.toml")]
    runs = batch.plan_runs(scenarios, ["", "c=x/y.c,pwm=nearest"], tmp_path)
    assert [Path(run.trace or "").name for run in runs] == [
        "reset.own.trace",
        "reset.c_x_y.c_pwm_nearest.trace",
        "reset.own-2.trace",
        "reset.c_x_y.c_pwm_nearest-2.trace",
    ]
    assert [run.name() for run in runs[:2]] == [
        "a/reset.toml \u00d7 its own configuration",
        "a/reset.toml \u00d7 c=x/y.c,pwm=nearest",
    ]


def test_a_kept_trace_never_overwrites_a_golden(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"a\.own\.trace would overwrite a file of"):
        batch.plan_runs([tmp_path / "a.toml", tmp_path / "a.own.toml"], [""], tmp_path)


@pytest.mark.parametrize(
    ("error", "expected"),
    [
        (UserCodeError("twin_sin", "crashed (SIGSEGV)"), (4, "user C: twin_sin crashed (SIGSEGV)")),
        (
            KernelAssertError("xQueueSend: bad"),
            (3, "the emulated firmware stopped: xQueueSend: bad"),
        ),
        (ZeroTimeLoopError("no time"), (3, "the emulated firmware stopped: no time")),
        (HeapAssertError("heap"), (3, "the emulated firmware stopped: heap")),
        (
            FileNotFoundError(2, "No such file or directory", "x.trace"),
            (2, "x.trace: No such file or directory"),
        ),
        (ValueError("bad\nsecond line"), (2, "bad")),
        (KeyError("bug"), (0, "")),
    ],
)
def test_failure_classes(error: Exception, expected: tuple[int, str]) -> None:
    status, text = batch.describe_failure(error)
    assert status == expected[0] and text.startswith(expected[1])


def test_the_exit_status_is_the_largest_rows() -> None:
    def row(status: batch.Status, error_class: int = 0) -> Row:
        return Row("s.toml", "", "", status, error_class=error_class)

    assert batch.exit_status([row("equal"), row("equal")]) == 0
    assert batch.exit_status([row("equal"), row("differs")]) == 1
    assert batch.exit_status([row("differs"), row("no golden", 2)]) == 2
    assert batch.exit_status([row("error", 4), row("error", 3), row("differs")]) == 4
