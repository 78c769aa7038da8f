"""The user's C in the sweeps and comparisons: ``accuracy --c`` (the twin: the firmware's
report), sweep-mode ``compare`` with ``c=`` (the twin: no difference; a changed rounding: the
same difference as the port with the equivalent table), ``compare --scenario`` with ``c=``;
a crash in a sweep is one line."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import pytest
from user_c_helpers import FIXMATH_C, KINEMATIC_C, altered_twin

from al5d_fw.cli import main
from al5d_fw.fixmath.tables import ATAN_LIST

GRID = "x=-450:450:50,y=-450:450:50,z=-360:500:60,beta=-90:90:45"
TWIN = [str(FIXMATH_C), str(KINEMATIC_C)]
SCENARIO = Path(__file__).resolve().parents[2] / "golden" / "pick_and_place.toml"
WriteC = Callable[[str, str], Path]


def cli(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    status = main(list(argv))
    out, err = capsys.readouterr()
    return status, out, err


def report(path: Path) -> dict[str, object]:
    data: dict[str, object] = json.loads(path.read_text(encoding="utf-8"))
    return data


def test_accuracy_of_the_twin_is_the_firmwares(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    port, c = tmp_path / "port.json", tmp_path / "c.json"
    base = ["accuracy", "--grid", GRID, "--no-progress"]
    assert cli(capsys, *base, "--out-json", str(port))[0] == 0
    status, out, err = cli(capsys, *base, "--out-json", str(c), "--c", *TWIN)
    assert (status, err) == (0, "")
    assert out.startswith("accuracy of sine=cmsis-cubic,atan=lerp,c=")
    want, got = report(port), report(c)
    assert str(got.pop("config")).endswith("/al5d_fixmath.c+" + str(KINEMATIC_C))
    want.pop("config")
    assert got == want


def test_compare_the_twin_with_the_port(capsys: pytest.CaptureFixture[str]) -> None:
    spec = "c=" + "+".join(TWIN)
    for b in (spec, f"cmsis-linear/nolerp,{spec}"):
        a = "default" if b == spec else "cmsis-linear/nolerp"
        status, out, _ = cli(capsys, "compare", "--grid", GRID, "--no-progress", "--a", a, "--b", b)
        assert status == 0 and out.rstrip().endswith("no difference")


def test_a_changed_rounding_in_the_sweep(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The twin with atan2Lookup's final shift rounded differs from the port exactly as the
    port with every atan table entry 4 larger does."""
    changed = altered_twin(tmp_path, "(v >> 3));", "((v + 4) >> 3));")
    table = tmp_path / "atan_plus4.txt"
    table.write_text(" ".join(str(v + 4) for v in ATAN_LIST), encoding="utf-8")
    c_json, table_json = tmp_path / "c.json", tmp_path / "table.json"
    base = ["compare", "--grid", GRID, "--no-progress"]
    assert cli(capsys, *base, "--b", f"c={changed}", "--out-json", str(c_json))[0] == 1
    assert cli(capsys, *base, "--b", f"atan-table={table}", "--out-json", str(table_json))[0] == 1
    c_report, table_report = report(c_json), report(table_json)
    for key in ("a", "b"):
        c_report.pop(key), table_report.pop(key)
    assert c_report == table_report
    assert int(str(c_report["changed_poses"])) > 0


def test_compare_a_scenario_on_the_users_c(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    spec = "c=" + "+".join(TWIN)
    status, out, _ = cli(capsys, "compare", "--scenario", str(SCENARIO), "--b", spec)
    assert status == 0
    assert out.startswith(
        "A: cmsis-cubic/lerp\nB: cmsis-cubic/lerp,c=al5d_fixmath.c+al5d_kinematic.c\n"
    )
    changed = altered_twin(tmp_path, "(v >> 3));", "((v + 4) >> 3));")
    status, out, _ = cli(capsys, "compare", "--scenario", str(SCENARIO), "--b", f"c={changed}")
    assert status == 1
    assert "first difference at tick" in out or "differ" in out


def test_a_crash_in_a_sweep_is_one_line(
    write_c: WriteC, capsys: pytest.CaptureFixture[str]
) -> None:
    source = write_c(
        "sqrt_crash.c",
        """
        int32_t twin_sqrt_f32(float in, float *out)
        { if (in > 1e6f) { volatile int *p = 0; *out = (float)*p; } *out = 0.0f; return -1; }
        """,
    )
    status, out, err = cli(capsys, "accuracy", "--grid", GRID, "--no-progress", "--c", str(source))
    assert status == 4 and out == ""
    assert err == "al5d-fw accuracy: user C: twin_sqrt_f32 crashed (SIGSEGV)\n"
