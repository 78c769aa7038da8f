"""``al5d-fw crosscheck``: our C twin passes; altered copies fail with the first mismatches
computed independently from the port; compile errors, signature conflicts and missing
functions are reported clearly; C that crashes or never returns is reported per function
and does not stop the other checks. The header matches the twin's declarations."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from al5d_fw.analysis import crosscheck as xc
from al5d_fw.analysis.kinematic_np import VectorKinematics
from al5d_fw.analysis.sweep import Grid, parse_grid
from al5d_fw.analysis.tables import sine_on_table
from al5d_fw.cli import main
from al5d_fw.firmware.fixed_point import KinematicsConfig
from al5d_fw.fixmath import sin_q15
from al5d_fw.fixmath.table_file import Table
from al5d_fw.fixmath.tables import ATAN_LIST, SINE_CUBIC_LIST
from al5d_fw.user_c import build as user_c_build

TWIN = Path(__file__).resolve().parents[1] / "c_twin"
FIXMATH_C, KINEMATIC_C = TWIN / "al5d_fixmath.c", TWIN / "al5d_kinematic.c"
SMALL_GRID = "x=-450:450:75,y=-450:450:75,z=-360:500:60,beta=-90:90:45"


def altered(tmp_path: Path, source: Path, old: str, new: str, count: int = 1) -> Path:
    """A copy of ``source`` (with its headers) in tmp_path with ``old`` replaced by ``new``."""
    text = source.read_text(encoding="utf-8")
    assert text.count(old) == count, old
    for header in TWIN.glob("*.h"):
        (tmp_path / header.name).write_text(header.read_text(encoding="utf-8"), encoding="utf-8")
    out = tmp_path / source.name
    out.write_text(text.replace(old, new), encoding="utf-8")
    return out


def outcome(report: xc.Report, name: str) -> xc.Outcome:
    return next(o for o in report.outcomes if o.name == name)


def inverse_inputs(grid: Grid) -> tuple[np.ndarray, np.ndarray]:
    """Every (pose, previous q0) of the inverse kinematics check, in order."""
    blocks = list(xc.inverse_blocks(grid))
    return np.concatenate([p for p, _ in blocks]), np.concatenate([q for _, q in blocks])


def test_the_c_twin_passes(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["crosscheck", str(FIXMATH_C), str(KINEMATIC_C)]) == 0
    out = capsys.readouterr().out
    assert out.rstrip().endswith("all 14 checks passed")
    assert "twin_kin_inverse cmsis-linear/nolerp" in out and "missing" not in out


def test_one_sine_table_entry_changed(tmp_path: Path) -> None:
    source = altered(
        tmp_path,
        FIXMATH_C,
        "    tables_ready = 1;",
        "    sin_cubic_table[100] += 1;\n    tables_ready = 1;",
    )
    report = xc.check_sources([source], functions=["twin_sin_q15_cubic", "twin_sin_q15_linear"])
    values = list(SINE_CUBIC_LIST)
    values[100] += 1
    x = np.arange(-32768, 32768, dtype=np.int32)
    want = sine_on_table(Table("cmsis-cubic", tuple(values), "changed"), x)
    port = sin_q15(x)
    differs = np.flatnonzero(want != port)
    got = outcome(report, "twin_sin_q15_cubic")
    assert got.mismatches == differs.size > xc.EXAMPLES
    assert got.examples == tuple(
        f"x={int(x[i])}: C {int(want[i])}, port {int(port[i])}" for i in differs[: xc.EXAMPLES]
    )
    assert got.first == got.examples[0]
    text = report.format()
    row = next(line for line in text.splitlines() if line.startswith("twin_sin_q15_cubic "))
    assert row.endswith(f"{got.mismatches:>10}  {got.examples[0]}")
    column = row.index(got.examples[0])
    for example in got.examples[1:]:
        assert " " * column + example in text.splitlines()
    assert outcome(report, "twin_sin_q15_linear").ok
    assert not report.ok


def test_one_atan_table_entry_changed(tmp_path: Path) -> None:
    source = altered(
        tmp_path,
        FIXMATH_C,
        "    tables_ready = 1;",
        "    atan_table[64] += 24;\n    tables_ready = 1;",
    )
    grid = parse_grid(SMALL_GRID, xc.DEFAULT_GRID)
    report = xc.check_sources(
        [source, KINEMATIC_C],
        functions=["twin_atan2_lookup", "twin_kin_inverse"],
        profiles=[("cmsis-cubic", "lerp")],
        grid=grid,
    )
    values = list(ATAN_LIST)
    values[64] += 24
    changed = VectorKinematics(KinematicsConfig(atan_table=Table("atan", tuple(values), "t")))
    firmware = VectorKinematics()
    x, y = xc.atan2_inputs()
    want, port = changed.atan2(x, y), firmware.atan2(x, y)
    i = int(np.flatnonzero(want != port)[0])
    got = outcome(report, "twin_atan2_lookup")
    assert got.first == f"x={int(x[i])}, y={int(y[i])}: C {int(want[i])}, port {int(port[i])}"
    assert got.mismatches == int(np.count_nonzero(want != port))
    poses, prev = inverse_inputs(grid)
    a, b = changed.inverse(poses, prev), firmware.inverse(poses, prev)
    bad = (a.reason != b.reason) | (a.q != b.q).any(axis=1)
    got = outcome(report, "twin_kin_inverse cmsis-cubic/lerp")
    assert got.mismatches == int(np.count_nonzero(bad)) > xc.EXAMPLES
    assert len(got.examples) == xc.EXAMPLES
    for example, j in zip(got.examples, np.flatnonzero(bad), strict=False):
        assert example.startswith(
            f"pose={tuple(int(v) for v in poses[j])}, prev_q0={int(prev[j])}: "
        )


def test_a_changed_rounding_in_the_kinematics(tmp_path: Path) -> None:
    """Dropping the rounding terms of the Q15 products is the port's products=floor knob."""
    text = KINEMATIC_C.read_text(encoding="utf-8")
    source = tmp_path / KINEMATIC_C.name
    for old, new in (
        (" + 128) >> 8", ") >> 8"),
        (" + 32768) >> 16)", ") >> 16)"),
        (" + 256) >> 9)", ") >> 9)"),
        (" + 64) >> 7", ") >> 7"),
        ("(zz + 16384) >> 15", "zz >> 15"),
    ):
        assert old in text, old
        text = text.replace(old, new)
    source.write_text(text, encoding="utf-8")
    report = xc.check_sources(
        [FIXMATH_C, source],
        functions=["twin_kin_forward", "twin_pwm_match"],
        profiles=[("cmsis-cubic", "lerp")],
    )
    q = xc.forward_inputs()
    floor = VectorKinematics(KinematicsConfig(products="floor")).forward(q)
    port = VectorKinematics().forward(q)
    bad = (floor != port).any(axis=1)
    i = int(np.flatnonzero(bad)[0])
    got = outcome(report, "twin_kin_forward cmsis-cubic")
    assert got.mismatches == int(bad.sum()) > 0
    assert got.first == (
        f"q={tuple(int(v) for v in q[i])}: C {tuple(int(v) for v in floor[i])}, "
        f"port {tuple(int(v) for v in port[i])}"
    )
    assert len(got.examples) == min(xc.EXAMPLES, int(bad.sum()))
    assert outcome(report, "twin_pwm_match").ok


def test_missing_functions_are_listed(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["crosscheck", str(FIXMATH_C)]) == 1
    out = capsys.readouterr().out
    assert (
        "missing (not defined by the files): twin_pwm_match, twin_kin_inverse, twin_kin_forward"
        in out
    )
    assert (
        main(["crosscheck", str(FIXMATH_C), "--functions", "twin_sin_q15_cubic,twin_sqrt_f32"]) == 0
    )


def test_compilation_errors_are_clear(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    broken = tmp_path / "broken.c"
    broken.write_text(
        "int twin_pwm_match(int joint, int value) { return joint +; }\n", encoding="utf-8"
    )
    assert main(["crosscheck", str(broken)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"al5d-fw crosscheck: compiling {broken} failed")
    assert "broken.c:1" in err and "Traceback" not in err


def test_a_signature_that_differs_from_the_header(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    other = tmp_path / "other.c"
    other.write_text(
        "#include <stdint.h>\nint32_t twin_pwm_match(int joint, int16_t v) { return joint + v; }\n",
        encoding="utf-8",
    )
    assert main(["crosscheck", str(other)]) == 2
    assert "conflicting types for" in capsys.readouterr().err


def test_a_library_that_does_not_load(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    undefined = tmp_path / "undefined.c"
    undefined.write_text(
        "#include <stdint.h>\n"
        "int32_t firmware_match(int, int32_t);\n"
        "int32_t twin_pwm_match(int j, int32_t v) { return firmware_match(j, v); }\n",
        encoding="utf-8",
    )
    assert main(["crosscheck", str(undefined)]) == 2
    err = capsys.readouterr().err
    assert "cannot load the compiled library" in err and "firmware_match" in err


FAULTY_C = """#include <stdint.h>
int16_t twin_sin_q15_cubic(int16_t x) { while (x) {} return x; }
int32_t twin_sqrt_f32(float in, float *out) { volatile int *p = 0; *out = in; return *p; }
int32_t twin_pwm_match(int joint, int32_t value) { return joint + value; }
"""


def test_crashes_and_endless_loops_are_reported_per_function(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A NULL dereference and an endless loop end their own checks only: the checks after
    them run in a fresh child process and still report their mismatches."""
    faulty = tmp_path / "faulty.c"
    faulty.write_text(FAULTY_C, encoding="utf-8")
    functions = "twin_sin_q15_cubic,twin_sqrt_f32,twin_pwm_match"
    argv = ["crosscheck", str(faulty), "--functions", functions, "--timeout", "0.5"]
    assert main(argv) == 1
    out = capsys.readouterr().out.splitlines()
    assert out[1] == "twin_sin_q15_cubic: timed out after 0.5 s"
    assert out[2] == "twin_sqrt_f32: crashed (SIGSEGV)"
    assert out[3].startswith("twin_pwm_match ") and "joint=0, value=-32768: C -32768" in out[3]
    assert out[-1] == "FAILED: 1 checks mismatch, 2 crashed or timed out, 0 functions missing"


def test_a_crash_in_twin_init(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    faulty = tmp_path / "init.c"
    faulty.write_text(
        "#include <stdint.h>\n"
        "void twin_init(void) { volatile int *p = 0; *p = 1; }\n"
        "int32_t twin_pwm_match(int joint, int32_t value) { return joint + value; }\n",
        encoding="utf-8",
    )
    assert main(["crosscheck", str(faulty), "--functions", "twin_pwm_match"]) == 1
    out = capsys.readouterr().out
    assert "twin_init: crashed (SIGSEGV)\n" in out and out.rstrip().endswith(
        "FAILED: 0 checks mismatch, 1 crashed or timed out, 0 functions missing"
    )


def test_the_grid_is_sent_in_chunks() -> None:
    grid = parse_grid("x=-450:450:75,y=-450:450:75,z=-360:500:60,beta=-90:90:45")
    blocks = list(xc.inverse_blocks(grid, chunk=1000))
    sizes = [len(p) for p, _ in blocks]
    assert sizes[:-2] == [1000] * (grid.size // 1000) + [grid.size % 1000]
    got = np.concatenate([p for p, _ in blocks[:-2]])
    assert np.array_equal(got, grid.poses(0, grid.size))
    assert not np.concatenate([q for _, q in blocks[:-2]]).any()
    poses, prev = inverse_inputs(grid)
    assert np.array_equal(poses, np.concatenate([p for p, _ in blocks]))
    assert np.array_equal(prev, np.concatenate([q for _, q in blocks]))


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["/no/such.c"], "/no/such.c: no such file"),
        (
            [str(FIXMATH_C), "--grid", "x=-450:450:1,y=-450:450:1"],
            "has 198891245 poses; crosscheck takes at most 20000000",
        ),
        (
            [str(FIXMATH_C), "--grid", "x=-32768:32767:1,y=-32768:32767:1"],
            "1052266987520 poses, more than the 1000000000000 a grid may hold",
        ),
        ([str(FIXMATH_C), "--timeout", "0"], "--timeout 0: must be a positive number"),
        ([str(FIXMATH_C), "--timeout", "nan"], "--timeout nan: must be a positive number"),
        ([str(FIXMATH_C), "--cc", "no-such-compiler-xyz"], "not found on PATH"),
        ([str(FIXMATH_C), "--functions", "twin_tan"], "unknown twin_tan"),
        ([str(FIXMATH_C), "--fixmath-profile", "cmsis-cubic/fast"], "choose one of lerp, nolerp"),
        ([str(FIXMATH_C), "--grid", "x=1:0:1"], "STOP is below START"),
    ],
)
def test_bad_arguments(argv: list[str], message: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["crosscheck", *argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith("al5d-fw crosscheck: ") and message in err


def _prototypes(text: str) -> set[str]:
    """Function declarations of a C header, whitespace and comments normalised."""
    text = re.sub(r"/\*.*?\*/", " ", text, flags=re.DOTALL)
    found = re.findall(r"^[a-z][\w ]*\btwin_\w+\s*\([^;{]*\)\s*;", text, flags=re.MULTILINE)
    return {re.sub(r"\s+", " ", p).replace("( ", "(").replace(" )", ")") for p in found}


def test_the_header_declares_the_twins_functions() -> None:
    header = (Path(user_c_build.__file__).parent / user_c_build.HEADER).read_text(encoding="utf-8")
    ours = _prototypes(header)
    twin = _prototypes((TWIN / "al5d_fixmath.h").read_text(encoding="utf-8"))
    twin |= _prototypes((TWIN / "al5d_kinematic.h").read_text(encoding="utf-8"))
    assert ours and ours <= twin
    names = {re.search(r"(twin_\w+)\s*\(", p).group(1) for p in ours}  # type: ignore[union-attr]
    assert names == {*xc.FUNCTIONS, "twin_init"}


def test_memory_errors_are_reported(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    def exhausted(*args: object, **kwargs: object) -> None:
        raise MemoryError

    monkeypatch.setattr(xc, "check_sources", exhausted)
    assert main(["crosscheck", str(FIXMATH_C)]) == 2
    assert capsys.readouterr().err == "al5d-fw crosscheck: out of memory: use a smaller --grid\n"
