"""``al5d-fw compare``: A/B sweeps (match value changes, reachability crossings) checked
against direct computation, table files, and the scenario mode on the emulated board."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from al5d_fw.analysis.compare import BIN_LABELS, compare_scenario, run_compare
from al5d_fw.analysis.kinematic_np import REASON_TEXT, VectorKinematics
from al5d_fw.analysis.sweep import parse_grid
from al5d_fw.cli import main
from al5d_fw.firmware.fixed_point import parse_config
from al5d_fw.fixmath.tables import ATAN_LIST, SINE_CUBIC_LIST
from al5d_fw.trace import TraceReader

ROOT = Path(__file__).resolve().parents[2]
SCENARIO = ROOT / "golden" / "online_cartesian.toml"
GRID_SPEC = "x=-60:450:30,y=-450:450:30,z=-360:500:30,beta=-90:90:30"
GRID = parse_grid(GRID_SPEC)


def direct(spec_a: str, spec_b: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Reasons and match values of both configurations on the whole grid, in one piece."""
    poses = GRID.poses(0, GRID.size)
    out = []
    for spec in (spec_a, spec_b):
        vk = VectorKinematics(parse_config(spec))
        result = vk.inverse(poses)
        out += [result.reason, vk.matches(result.q)]
    return out[0], out[1], out[2], out[3]


def test_same_configuration_changes_nothing(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["compare", "--grid", GRID_SPEC, "--a", "default", "--b", "cmsis-cubic/lerp"]) == 0
    out = capsys.readouterr().out
    assert "changed match values (both reachable): 0 poses" in out
    assert out.rstrip().endswith("no difference")


def test_profiles_against_direct_computation(tmp_path: Path) -> None:
    report = run_compare(GRID, parse_config(""), parse_config("cmsis-linear"), progress=False)
    reason_a, match_a, reason_b, match_b = direct("", "cmsis-linear")
    both = (reason_a == 0) & (reason_b == 0)
    delta = np.abs(match_b - match_a)[both]
    s = report.sweep
    assert s.both == int(both.sum()) and s.reachable_a == int((reason_a == 0).sum())
    assert s.channel_changed.tolist() == np.count_nonzero(delta, axis=0).tolist()
    assert s.channel_max.tolist() == delta.max(axis=0).tolist()
    assert s.changed == int(np.count_nonzero(delta.max(axis=1)))
    assert int(s.histogram.sum()) == s.changed
    crossed = reason_a != reason_b
    assert sum(s.transitions.values()) == int(crossed.sum()) > 0
    data = report.to_json()
    largest = data["largest_changes"][0]
    flat = int(np.flatnonzero(both)[np.argmax(delta.max(axis=1))])  # first of the largest
    assert largest["pose"] == GRID.poses(flat, flat + 1)[0].tolist()
    assert largest["a"]["matches"] == match_a[flat].tolist()
    assert largest["b"]["matches"] == match_b[flat].tolist()
    first_crossing = int(np.flatnonzero(crossed)[0])
    example = data["crossings"]["examples"][0]
    assert example["pose"] == GRID.poses(first_crossing, first_crossing + 1)[0].tolist()
    assert example["a"]["reason"] == REASON_TEXT[reason_a[first_crossing]]
    assert list(data["largest_delta_histogram"]) == list(BIN_LABELS)


def test_user_tables(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    same = tmp_path / "same.txt"
    same.write_text("\n".join(map(str, SINE_CUBIC_LIST)), encoding="utf-8")
    argv = ["compare", "--grid", GRID_SPEC, "--b", f"sine-table={same}"]
    assert main(argv) == 0  # the firmware's own table: nothing changes
    changed = list(ATAN_LIST)
    changed[100] += 16  # 2 LSB more near atan(100/128)
    table = tmp_path / "atan.txt"
    table.write_text("{" + ", ".join(map(str, changed)) + "}", encoding="utf-8")
    out_json = tmp_path / "cmp.json"
    argv = [
        "compare",
        "--grid",
        GRID_SPEC,
        "--b",
        f"atan-table={table}",
        "--out-json",
        str(out_json),
    ]
    assert main(argv) == 1
    data = json.loads(out_json.read_text(encoding="utf-8"))
    assert data["b"] == f"sine=cmsis-cubic,atan=lerp,atan-table={table}"
    _, match_a, _, match_b = direct("", f"atan-table={table}")
    assert data["changed_poses"] == int(np.count_nonzero(np.abs(match_b - match_a).max(axis=1)))
    assert data["changed_poses"] > 0
    capsys.readouterr()


def test_rounding_knob_on_pwm(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["compare", "--grid", GRID_SPEC, "--b", "pwm=nearest", "--examples", "2"]) == 1
    out = capsys.readouterr().out
    assert "reachability decisions crossed: 0 poses" in out  # rounding the PWM moves no decision
    assert "  largest |delta| per changed pose (counts): 1: " in out


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--b", "sine=fast"], "choose one of cmsis-cubic, cmsis-linear"),
        (["--b", "atan-table=/no/table.txt"], "cannot read the table file"),
        (["--grid", "z=9:1:1"], "STOP is below START"),
        (["--examples", "-1"], "must be >= 0"),
        (["--scenario", "/no/such.toml"], "cannot read"),
        (["--scenario", str(SCENARIO), "--b", "c=/no/such.c"], "cannot read the C file"),
        (["--scenario", str(SCENARIO), "--grid", "x=1"], "do not apply"),
    ],
)
def test_bad_arguments_are_clear_errors(
    argv: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["compare", *argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith("al5d-fw compare: ") and message in err and "Traceback" not in err


def test_scenario_mode_diffs_the_traces(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    a, b = tmp_path / "a.trace", tmp_path / "b.trace"
    argv = ["compare", "--scenario", str(SCENARIO), "--b", "cmsis-linear/nolerp"]
    assert main([*argv, "--trace-a", str(a), "--trace-b", str(b)]) == 1
    out = capsys.readouterr().out
    assert "A: cmsis-cubic/lerp" in out and "B: cmsis-linear/nolerp" in out
    assert "first difference at tick" in out
    with TraceReader(a) as ra, TraceReader(b) as rb:
        assert (ra.header.fixmath, rb.header.fixmath) == ("cmsis-cubic/lerp", "cmsis-linear/nolerp")
    result = compare_scenario(SCENARIO, "default", "cmsis-linear/nolerp")
    assert not result.diff.equal
    assert any(n > 0 for n, _ in result.pwm.values())
    assert result.pwm[5] == (0, 0)  # q4 (alpha) does not depend on the maths


def test_scenario_mode_equal_profiles(capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["compare", "--scenario", str(SCENARIO), "--a", "default", "--b", "cmsis-cubic"]
    assert main(argv) == 0
    assert "MR1" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("a", "b", "message"),
    [
        ("same.trace", "same.trace", "--trace-a {a} and --trace-b {b} are the same file"),
        ("same.trace", "sub/../same.trace", "--trace-a {a} and --trace-b {b} are the same file"),
        ("link.trace", "same.trace", "--trace-a {a} and --trace-b {b} are the same file"),
        ("s.toml", "b.trace", "--trace-a {a} is the scenario file"),
        (None, "s.toml", "--trace-b {b} is the scenario file"),
    ],
)
def test_trace_paths_must_be_distinct_files(
    a: str | None,
    b: str,
    message: str,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    """Before: B's trace overwrote A's and the diff reported the two equal (exit 0)."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "sub").mkdir()
    text = SCENARIO.read_text(encoding="utf-8")
    (tmp_path / "s.toml").write_text(text, encoding="utf-8")
    (tmp_path / "same.trace").write_text("old\n", encoding="utf-8")
    (tmp_path / "link.trace").hardlink_to(tmp_path / "same.trace")
    argv = ["compare", "--scenario", "s.toml", "--b", "cmsis-linear/nolerp", "--trace-b", b]
    argv += ["--trace-a", a] if a is not None else []
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("al5d-fw compare: " + message.format(a=a, b=b)), err
    assert (tmp_path / "same.trace").read_text(encoding="utf-8") == "old\n"
    assert (tmp_path / "s.toml").read_text(encoding="utf-8") == text


def test_out_json_is_checked_before_the_sweep(capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["compare", "--grid", "x=0,y=0,z=0", "--out-json", "/no/such/dir/c.json"]
    assert main(argv) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err == (
        "al5d-fw compare: --out-json /no/such/dir/c.json: "
        "the directory /no/such/dir does not exist\n"
    )


def test_memory_errors_are_reported(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    def exhausted(*args: object, **kwargs: object) -> None:
        raise MemoryError

    monkeypatch.setattr("al5d_fw.analysis.compare.run_compare", exhausted)
    assert main(["compare", "--grid", "x=0,y=0,z=0"]) == 2
    assert capsys.readouterr().err == (
        "al5d-fw compare: out of memory: use a smaller --grid or --random\n"
    )
