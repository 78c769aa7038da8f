"""The user's C on the command line: ``run --c`` / ``--cflags -DX``, a scenario naming
``c_sources``, ``bless`` refusing another configuration, and every failure of the user's C as
one line with its exit status and no trace left behind: a crash, an abort, exit(), an
endless loop, a compile error, no compiler at all."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import pytest
from user_c_helpers import FIXMATH_C, KINEMATIC_C, TWIN, TWIN_SOURCES

from al5d_fw.cli import main
from al5d_fw.scenario import load_scenario, run_scenario
from al5d_fw.trace import TraceReader, diff_traces

WriteC = Callable[[str, str], Path]
GOLDEN = Path(__file__).resolve().parents[2] / "golden"
PICK_AND_PLACE = GOLDEN / "pick_and_place.toml"
EXIT_USER_C = 4

MOVE_SCENARIO = """
[scenario]
name = "move_q0"
end_after_ms = 100

[[action]]
send = "PWMON"

[[action]]
until = "idle"
timeout_ms = 3000

[[action]]
send = "Y"
value = 120

[[action]]
until = "idle"
"""
"""PWMON, then Y = 120 mm: the first target with q0 above 10 degrees."""

PWM_THAT_FAILS = """
    #include <stdlib.h>
    int32_t twin_pwm_match(int joint, int32_t value)
    {{
        static const int32_t cal[6][6] = {{
            {{-9000, 59000, 0, 36500, 9000, 14000}}, {{-18000, 57500, -9000, 37000, 0, 16500}},
            {{0, 16500, 9000, 37500, 18000, 58500}}, {{-9000, 61000, 0, 39000, 9000, 17000}},
            {{-9000, 15500, 0, 37000, 9000, 58500}}, {{7, 61000, 22, 39500, 37, 18000}}}};
        const int32_t *c = cal[joint];
        int32_t end_v = value >= c[2] ? c[4] : c[0], end_m = value >= c[2] ? c[5] : c[1];
        if (joint == 0 && value > 1000) {{
            {failure}
        }}
        return c[3] + (value - c[2]) * (end_m - c[3]) / (end_v - c[2]);
    }}
"""
"""Table 5's conversion (the port's, so the run is the port's until it fails), failing at
the first q0 above 10 degrees."""
FAILURES = {
    "segfault": ("{ volatile int *p = 0; return *p; }", "crashed (SIGSEGV)"),
    "abort": ("abort();", "crashed (SIGABRT)"),
    "exit": ("exit(7);", "exited (status 7)"),
    "loop": ("for (;;) { }", "did not return within 1 s (an endless loop?)"),
}


def run_cli(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    status = main(list(argv))
    out, err = capsys.readouterr()
    return status, out, err


def scenario_file(tmp_path: Path, text: str = MOVE_SCENARIO, name: str = "move_q0") -> Path:
    path = tmp_path / f"{name}.toml"
    path.write_text(text, encoding="utf-8")
    return path


def y_window(tmp_path: Path) -> tuple[int, int]:
    """Cycles of the Y action and of the ANGLES reply to it, on the port."""
    trace = tmp_path / "port.trace"
    run_scenario(load_scenario(scenario_file(tmp_path)), trace)
    with TraceReader(trace) as reader:
        events = list(reader)
    sent = next(
        e.cycle for e in events if e.kind == "host" and e.get("action").startswith("send Y")
    )
    reply = next(
        e.cycle
        for e in events
        if e.cycle > sent and e.kind == "packet" and e.get("name") == "ANGLES"
    )
    return sent, reply


@pytest.mark.parametrize("kind", FAILURES)
def test_a_failing_routine_is_one_line_with_the_time_of_the_call(
    kind: str, tmp_path: Path, write_c: WriteC, capsys: pytest.CaptureFixture[str]
) -> None:
    code, problem = FAILURES[kind]
    source = write_c(f"{kind}.c", PWM_THAT_FAILS.format(failure=code))
    scenario = scenario_file(tmp_path)
    trace = tmp_path / "out.trace"
    argv = ["run", str(scenario), "--quiet", "--trace", str(trace), "--c", str(source)]
    status, out, err = run_cli(capsys, *argv, "--c-timeout", "1")
    assert status == EXIT_USER_C
    assert out == ""
    lines = err.splitlines()
    assert len(lines) == 1
    pattern = (
        rf"al5d-fw run: user C: twin_pwm_match {re.escape(problem)}, called by the angle -> "
        r"match conversion, at cycle (\d+) \(([0-9.]+) ms\)"
    )
    match = re.fullmatch(pattern, lines[0])
    assert match, lines[0]
    cycle = int(match.group(1))
    assert float(match.group(2)) == pytest.approx(cycle / 100_000)
    sent, reply = y_window(tmp_path)
    assert sent < cycle < reply  # during MAIN's handling of Y
    assert not trace.exists()
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".out")] == []


def test_a_compile_error_is_one_line(
    tmp_path: Path, write_c: WriteC, capsys: pytest.CaptureFixture[str]
) -> None:
    source = write_c(
        "broken.c", "int32_t twin_pwm_match(int joint, int32_t value) { return 1 +; }\n"
    )
    trace = tmp_path / "out.trace"
    status, _, err = run_cli(capsys, "run", "--quiet", "--trace", str(trace), "--c", str(source))
    assert status == 2
    assert len(err.splitlines()) == 1
    assert err.startswith(f"al5d-fw run: compiling {source} failed (exit 1): ")
    assert "broken.c:1:" in err and "error" in err
    assert not trace.exists()


def test_a_signature_other_than_the_headers_does_not_compile(
    write_c: WriteC, capsys: pytest.CaptureFixture[str]
) -> None:
    source = write_c("wrong.c", "int twin_pwm_match(int joint) { return joint; }\n")
    status, _, err = run_cli(capsys, "run", "--quiet", "--c", str(source))
    assert status == 2 and "conflicting types for" in err and "twin_pwm_match" in err


def test_cflags_with_a_leading_dash(
    tmp_path: Path, write_c: WriteC, capsys: pytest.CaptureFixture[str]
) -> None:
    """``--cflags -DX`` reaches the compiler (argparse alone would refuse it), and the
    header names the flags."""
    source = write_c(
        "needs_flag.c",
        """
        #ifndef OFFSET
        #error "build with -DOFFSET=N"
        #endif
        int32_t twin_pwm_match(int joint, int32_t value)
        { return 36500 - value * 5 / 2 + OFFSET * (joint == 5); }
        """,
    )
    trace = tmp_path / "out.trace"
    base = ["run", "--quiet", "--trace", str(trace), "--c", str(source)]
    status, _, err = run_cli(capsys, *base)
    assert status == 2 and "build with -DOFFSET=N" in err
    status, _, err = run_cli(capsys, *base, "--cflags", "-DOFFSET=3")
    assert (status, err) == (0, "")
    with TraceReader(trace) as reader:
        assert reader.header.fixmath.startswith(
            "cmsis-cubic/lerp,c=needs_flag.c,cflags=-DOFFSET=3;"
        )
    status, _, _ = run_cli(capsys, *base, "--cflags", "-O1 -DOFFSET=3")
    assert status == 0


def test_without_a_compiler(tmp_path: Path) -> None:
    """No compiler on PATH and no $CC: ``--c`` fails with one line naming what was looked
    for; everything else works."""
    bare = tmp_path / "bin"
    bare.mkdir()
    env = {k: v for k, v in os.environ.items() if k != "CC"} | {"PATH": str(bare)}
    command = [sys.executable, "-m", "al5d_fw", "run", "--quiet"]
    done = subprocess.run(
        [*command, "--c", str(FIXMATH_C)], capture_output=True, text=True, env=env, timeout=120
    )
    assert done.returncode == 2
    assert done.stderr == (
        "al5d-fw run: no C compiler found: looked for --cc, $CC, gcc and cc on PATH\n"
    )
    trace = tmp_path / "demo.trace"
    done = subprocess.run(
        [*command, "--trace", str(trace)], capture_output=True, text=True, env=env, timeout=120
    )
    assert done.returncode == 0 and trace.exists()
    done = subprocess.run(
        [*command, "--c", str(FIXMATH_C), "--cc", "no-such-cc"],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )
    assert done.returncode == 2
    assert done.stderr == "al5d-fw run: C compiler 'no-such-cc' (--cc) not found on PATH\n"


C_SCENARIO = MOVE_SCENARIO.replace(
    "[[action]]",
    '[board]\nc_sources = ["twin/al5d_fixmath.c", "twin/al5d_kinematic.c"]\n'
    'cflags = "-DUNUSED_FLAG=1"\n\n[[action]]',
    1,
)


def copy_twin(directory: Path) -> None:
    twin = directory / "twin"
    twin.mkdir()
    for path in TWIN.glob("*.[ch]"):
        shutil.copy(path, twin / path.name)


def test_a_scenario_names_its_c_sources(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """``[board] c_sources``, relative to the scenario file: the trace names them and equals
    the port's run event for event."""
    copy_twin(tmp_path)
    scenario = scenario_file(tmp_path, C_SCENARIO, "with_c")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    trace = tmp_path / "c.trace"
    status, _, err = run_cli(capsys, "run", str(scenario), "--quiet", "--trace", str(trace))
    assert (status, err) == (0, "")
    with TraceReader(trace) as reader:
        assert reader.header.fixmath.startswith(
            "cmsis-cubic/lerp,c=al5d_fixmath.c+al5d_kinematic.c,cflags=-DUNUSED_FLAG=1; "
            "al5d_fixmath.c sha256 "
        )
    port = tmp_path / "port.trace"
    status, _, _ = run_cli(
        capsys, "run", str(scenario), "--quiet", "--trace", str(port), "--config", "c="
    )
    assert status == 0
    result = diff_traces(port, trace)
    assert result.equal and "the fixed-point configurations differ" in result.report


@pytest.mark.parametrize(
    ("board", "message"),
    [
        ('c_sources = ["missing.c"]', "missing.c: cannot read the C file"),
        ("c_sources = 3", "c_sources must be an array of strings"),
        ('cflags = "-DX"', "cflags '-DX' without C sources"),
        ('config = "c=a.c"\nc_sources = ["a.c"]', "c_sources and config's c= exclude each other"),
        ('fixmath_profile = "cmsis-linear"\nconfig = "sine=cmsis-cubic"', "set too"),
        ('config = "angles=sideways"', "angles='sideways': choose one of round, truncate"),
    ],
)
def test_bad_board_tables(tmp_path: Path, board: str, message: str) -> None:
    text = MOVE_SCENARIO.replace("[[action]]", f"[board]\n{board}\n\n[[action]]", 1)
    (tmp_path / "a.c").write_text("int x;\n", encoding="utf-8")
    path = scenario_file(tmp_path, text)
    with pytest.raises(ValueError, match=re.escape(message)) as info:
        load_scenario(path)
    assert str(info.value).startswith(f"{path}:")


def test_bless_refuses_another_configuration(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    golden = tmp_path / "pick_and_place.toml"
    shutil.copy(PICK_AND_PLACE, golden)
    shutil.copy(GOLDEN / "pick_and_place.txt", tmp_path)
    shutil.copy(GOLDEN / "pick_and_place.trace", tmp_path)
    before = (tmp_path / "pick_and_place.trace").read_bytes()
    twin = [str(p) for p in TWIN_SOURCES]
    for extra in (["--c", *twin], ["--config", "angles=truncate"]):
        status, out, err = run_cli(capsys, "bless", str(golden), *extra)
        assert status == 2 and out == ""
        assert "bless refuses the configuration cmsis-cubic/lerp," in err
        assert "the scenario names cmsis-cubic/lerp (put the configuration in its [board]" in err
        assert (tmp_path / "pick_and_place.trace").read_bytes() == before
    status, out, _ = run_cli(capsys, "bless", str(golden), "--config", "default")
    assert (status, out) == (0, f"{golden}: unchanged\n")


def test_bless_a_scenario_that_names_its_c(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    copy_twin(tmp_path)
    scenario = scenario_file(tmp_path, C_SCENARIO, "with_c")
    status, out, _ = run_cli(capsys, "bless", str(scenario))
    assert (status, out) == (0, f"{scenario}: new\n")
    twin = [str(tmp_path / "twin" / p.name) for p in TWIN_SOURCES]
    status, out, _ = run_cli(capsys, "bless", str(scenario), "--c", *twin)
    assert (status, out) == (0, f"{scenario}: unchanged\n")
    status, _, err = run_cli(capsys, "bless", str(scenario), "--config", "c=")
    assert status == 2 and "bless refuses the configuration cmsis-cubic/lerp:" in err


def test_c_that_defines_nothing_the_configuration_calls(
    write_c: WriteC, capsys: pytest.CaptureFixture[str]
) -> None:
    """A linear sine under the cubic profile would silently be the port: refused."""
    source = write_c("linear_only.c", "int16_t twin_sin_q15_linear(int16_t x) { return x; }\n")
    status, _, err = run_cli(capsys, "run", "--quiet", "--c", str(source))
    assert status == 2
    assert err.startswith("al5d-fw run: linear_only.c defines none of the routines this ")
    assert err.rstrip().endswith("it defines: twin_sin_q15_linear")
    status, _, err = run_cli(
        capsys, "run", "--quiet", "--config", "cmsis-linear", "--c", str(source)
    )
    assert (status, err) == (0, "")


@pytest.mark.parametrize(
    ("config", "dead"),
    [
        ("angles=truncate", "angles=truncate"),
        ("atan-bits=12", "atan-bits=12"),
        ("pwm=nearest", "pwm=nearest"),
    ],
)
def test_a_knob_the_c_makes_dead_is_refused(
    config: str, dead: str, capsys: pytest.CaptureFixture[str]
) -> None:
    twin = [str(FIXMATH_C), str(KINEMATIC_C)]
    status, _, err = run_cli(capsys, "run", "--quiet", "--config", config, "--c", *twin)
    assert status == 2
    assert err == (
        f"al5d-fw run: {dead} has no effect: al5d_fixmath.c + al5d_kinematic.c defines every "
        "routine it changes\n"
    )


def test_a_scenario_after_c_is_named(capsys: pytest.CaptureFixture[str]) -> None:
    """``--c`` takes every following word: a scenario there is refused with a hint."""
    status, _, err = run_cli(capsys, "run", "--c", str(FIXMATH_C), str(PICK_AND_PLACE))
    assert status == 2
    assert err == (
        f"al5d-fw run: --c takes C files, and {PICK_AND_PLACE} looks like a scenario: "
        "put it before --c\n"
    )
