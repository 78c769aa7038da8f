"""Issue 19 F3-F5: the input limits of scenario files (docs/scenarios.md, "Limits").

Every hostile file is refused with one line, ``file:line: reason``, and exit 2, before any
run starts: special files (/dev/zero, a FIFO), a file over the size cap, nesting deeper than
the limit, integers beyond int64, times beyond the maximum virtual time (24 h unless
``max_virtual_time_h`` raises it). The tests that could hang or exhaust memory on a
scenario reader without these limits run the real console script in a subprocess, with a
timeout and an address-space limit; a FIFO has a writer thread standing by that feeds it
should anything open it, so that a test fails instead of hanging.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from al5d_fw.board import CYCLES_PER_MS
from al5d_fw.cli import main
from al5d_fw.scenario import ScenarioError, load_scenario, parse_scenario, record_raw_scenario
from al5d_fw.scenario.format import DEFAULT_MAX_VIRTUAL_TIME_H, MAX_VIRTUAL_TIME_H
from al5d_fw.scenario.limits import MAX_FILE_BYTES, MAX_NESTING

AL5D_FW = Path(sys.executable).parent / "al5d-fw"
"""The console script of this environment."""
DAY_MS = DEFAULT_MAX_VIRTUAL_TIME_H * 3_600_000
"""The default maximum virtual time, ms."""
BEYOND = "beyond the maximum virtual time, 24 h"
POSIX_ONLY = pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="FIFOs and /dev/zero: POSIX")

HEAD = '[scenario]\nname = "t"\nend_after_ms = 10\n'
"""A scenario's first three lines: its actions start at line 4."""


def _write(folder: Path, text: str, name: str = "s.toml") -> Path:
    path = folder / name
    path.write_text(text, encoding="utf-8")
    return path


def _outcome(text: str, base_dir: Path | None = None) -> ScenarioError | None:
    """The error parsing ``text`` gives, None if it parses."""
    try:
        parse_scenario(text, "f.toml", base_dir)
    except ScenarioError as error:
        return error
    return None


def _refusal(text: str, tmp_path: Path | None = None) -> ScenarioError:
    with pytest.raises(ScenarioError) as caught:
        parse_scenario(text, "s.toml", tmp_path)
    return caught.value


@pytest.fixture
def fifo(fed_fifo: Callable[[str, bytes], Path]) -> Path:
    """A FIFO, ``pipe.toml``, fed a line of bad TOML should anything open it (conftest.fed_fifo)."""
    return fed_fifo("pipe.toml", b"opened = [\n")


def _limit_memory() -> None:
    """In the child: at most 2 GiB of address space (a reader of /dev/zero without a cap
    dies of a MemoryError instead of taking the machine's memory)."""
    import resource

    resource.setrlimit(resource.RLIMIT_AS, (2 << 30, 2 << 30))


def _console(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    """``al5d-fw ARGS`` in a child process; TimeoutExpired (the test fails) after 20 s."""
    return subprocess.run(
        [str(AL5D_FW), *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=20,
        check=False,
        preexec_fn=_limit_memory,
    )


# ------------------------------------------------------------------ special files, size


@POSIX_ONLY
@pytest.mark.skipif(not Path("/dev/zero").exists(), reason="no /dev/zero")
def test_run_refuses_dev_zero_at_once(tmp_path: Path) -> None:
    done = _console("run", "/dev/zero", cwd=tmp_path)
    assert done.returncode == 2
    assert done.stderr == (
        "al5d-fw run: /dev/zero:1: cannot read: not a regular file (a character device)\n"
    )


@POSIX_ONLY
@pytest.mark.skipif(not Path("/dev/zero").exists(), reason="no /dev/zero")
def test_bless_refuses_a_link_to_dev_zero(tmp_path: Path) -> None:
    (tmp_path / "zero.toml").symlink_to("/dev/zero")
    done = _console("bless", "zero.toml", cwd=tmp_path)
    assert done.returncode == 2
    reason = "not a regular file (a character device)"
    assert done.stderr == f"al5d-fw bless: zero.toml:1: cannot read: {reason}\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["zero.toml"]


@POSIX_ONLY
def test_run_refuses_a_fifo_without_opening_it(tmp_path: Path) -> None:
    os.mkfifo(tmp_path / "pipe.toml")
    done = _console("run", "pipe.toml", cwd=tmp_path)
    assert done.returncode == 2
    assert done.stderr == "al5d-fw run: pipe.toml:1: cannot read: not a regular file (a FIFO)\n"


@POSIX_ONLY
@pytest.mark.parametrize("command", ["run", "bless"])
def test_a_fifo_is_refused_in_process(
    fifo: Path, capsys: pytest.CaptureFixture[str], command: str
) -> None:
    assert main([command, str(fifo)]) == 2
    reason = "cannot read: not a regular file (a FIFO)"
    assert capsys.readouterr() == ("", f"al5d-fw {command}: {fifo}:1: {reason}\n")


@POSIX_ONLY
def test_a_fifo_as_a_program_file_is_refused(
    fifo: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    scenario = _write(fifo.parent, HEAD + f'[[action]]\nsend_program = "{fifo.name}"\n')
    assert main(["run", str(scenario)]) == 2
    reason = f"program file {fifo.name}: not a regular file (a FIFO)"
    assert capsys.readouterr() == ("", f"al5d-fw run: {scenario}:5: {reason}\n")


def test_a_scenario_over_the_size_cap_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    body = HEAD + "# " + "x" * MAX_FILE_BYTES + "\n"
    path = _write(tmp_path, body)
    assert main(["run", str(path)]) == 2
    reason = f"larger than {MAX_FILE_BYTES} bytes (1 MiB), not a scenario"
    assert capsys.readouterr() == ("", f"al5d-fw run: {path}:1: {reason}\n")
    path.write_text(body[: MAX_FILE_BYTES - 1] + "\n", encoding="ascii")  # exactly at the cap
    assert load_scenario(path).name == "t"


# ------------------------------------------------------------------ nesting, int64


@pytest.mark.parametrize(
    "value",
    ["[" * 600 + "]" * 600, "{a = " * 600 + "1" + "}" * 600, "[" * 600, "[{a = " * 300],
    ids=["arrays", "inline-tables", "unclosed", "mixed"],
)
def test_deep_nesting_is_one_line_not_a_traceback(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], value: str
) -> None:
    path = _write(tmp_path, HEAD + f"description = {value}\n")
    assert main(["run", str(path)]) == 2
    reason = f"arrays or inline tables nested deeper than {MAX_NESTING}"
    assert capsys.readouterr() == ("", f"al5d-fw run: {path}:4: {reason}\n")


def test_nesting_up_to_the_limit_is_left_to_the_parser() -> None:
    deeper = "[" * (MAX_NESTING + 1) + "1" + "]" * (MAX_NESTING + 1)
    assert _refusal(HEAD + f"description = {deeper}\n").reason.startswith("arrays or inline")
    value = "[" * MAX_NESTING + "1" + "]" * MAX_NESTING
    error = _refusal(HEAD + f"description = {value}\n")
    assert error.reason == "description must be a string, not an array"


@pytest.mark.parametrize(
    "literal",
    [
        str(2**64),
        str(2**63),
        str(-(2**63) - 1),
        "0x8000_0000_0000_0000",
        "0o1000000000000000000000",
        "0b1" + "0" * 63,
        "9" * 5000,
    ],
)
def test_integers_beyond_int64_are_refused_at_their_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], literal: str
) -> None:
    path = _write(tmp_path, HEAD + f'[[action]]\nsend = "X"\nvalue = {literal}\n')
    assert main(["run", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"al5d-fw run: {path}:6: integer {literal[:24]}")
    assert err.endswith(" is outside TOML's 64-bit integers (-2^63..2^63-1)\n")
    assert err.count("\n") == 1


@pytest.mark.parametrize(
    "text",
    [
        HEAD + 'description = "99999999999999999999"\n',  # a string
        HEAD + "# 99999999999999999999\n",  # a comment
        HEAD + "[99999999999999999999]\n",  # a table name
        HEAD + "99999999999999999999 = 1\n",  # a key
        HEAD + "a.99999999999999999999 = 1\n",  # a dotted key
        HEAD + "description = 99999999999999999999.5\n",  # a float
        HEAD + "description = 0x99999999999999999999z\n",  # no number at all
        HEAD + f'[[action]]\nsend = "X"\nvalue = {2**63 - 1}\n',  # the bounds
        HEAD + f'[[action]]\nsend = "X"\nvalue = {-(2**63)}\n',
        HEAD + '[[action]]\nsend = "X"\nvalue = 0x7FFF_FFFF_FFFF_FFFF\n',
    ],
)
def test_only_integer_values_beyond_int64_are_refused(text: str) -> None:
    """The same text with an integer beyond int64 after it is refused at that line."""
    beyond = text + f"\n[[action]]\nsend = 'X'\nvalue = {2**64}\n"
    error = _refusal(beyond)
    assert (error.line, error.reason) == (
        beyond.count("\n"),
        f"integer {2**64} is outside TOML's 64-bit integers (-2^63..2^63-1)",
    )
    error = _outcome(text)
    assert error is None or "64-bit" not in error.reason


# ------------------------------------------------------------------ virtual time


TIME_CASES = [
    ('[scenario]\nname = "t"\nend_ms = {v}\n', 3, "end_ms", "ms"),
    ('[scenario]\nname = "t"\nend_after_ms = {v}\n', 3, "end_after_ms", "ms"),
    ('[scenario]\nname = "t"\nend_cycle = {v}\n', 3, "end_cycle", "cycles"),
    (HEAD + '[[action]]\nat_ms = {v}\nsend = "PWMON"\n', 5, "at_ms", "ms"),
    (HEAD + '[[action]]\nafter_ms = {v}\nsend = "PWMON"\n', 5, "after_ms", "ms"),
    (HEAD + '[[action]]\nat_cycle = {v}\nsend = "PWMON"\n', 5, "at_cycle", "cycles"),
    (HEAD + "[[action]]\nwait_ms = {v}\n", 5, "wait_ms", "ms"),
    (HEAD + '[[action]]\nuntil = "idle"\ntimeout_ms = {v}\n', 6, "timeout_ms", "ms"),
]


@pytest.mark.parametrize(("template", "line", "key", "unit"), TIME_CASES)
@pytest.mark.parametrize("size", ["just-beyond", "10**11", "int64"])
def test_each_time_beyond_the_maximum_is_refused_at_its_line(
    template: str, line: int, key: str, unit: str, size: str
) -> None:
    limit = DAY_MS * CYCLES_PER_MS if unit == "cycles" else DAY_MS
    value = {"just-beyond": limit + 1, "10**11": 10**11 * (limit // DAY_MS), "int64": 2**63 - 1}
    error = _refusal(template.format(v=value[size]))
    assert (error.line, error.reason) == (
        line,
        f"{key} = {value[size]} is beyond the maximum virtual time, 24 h = {limit} {unit} "
        "(max_virtual_time_h in [scenario] raises it)",
    )
    at_limit = template.format(v=limit)
    if key.startswith("end"):
        assert parse_scenario(at_limit).name == "t"
    else:  # the run ends 10 ms after the action: beyond the maximum, by the run's length
        error = _refusal(at_limit)
        assert error.line == 3 and error.reason.startswith("the run could end at 86400010 ms")


@pytest.mark.parametrize(
    "second", ["wait_ms = {v}", "until = 'idle'\ntimeout_ms = {v}", "after_ms = {v}\nsend = 'X'"]
)
def test_the_longest_the_run_can_last_counts(second: str) -> None:
    """Times each within the maximum that add up beyond it (every until timing out), at the
    header line of the action that could end beyond it."""
    half = DAY_MS // 2
    text = HEAD + f"[[action]]\nwait_ms = {half}\n\n[[action]]\n{second.format(v=half + 1)}\n"
    text = text.replace("send = 'X'", "send = 'PWMON'")
    error = _refusal(text)
    assert (error.line, error.reason) == (
        7,
        f"this action could end at {DAY_MS + 1} ms, beyond the maximum virtual time, 24 h = "
        f"{DAY_MS} ms (max_virtual_time_h in [scenario] raises it)",
    )


def test_max_virtual_time_h_raises_the_limit() -> None:
    text = '[scenario]\nname = "t"\nmax_virtual_time_h = 48\nend_ms = {v}\n'
    assert parse_scenario(text.format(v=48 * 3_600_000)).end_at == 48 * 3_600_000 * CYCLES_PER_MS
    error = _refusal(text.format(v=48 * 3_600_000 + 1))
    assert error.line == 4 and "beyond the maximum virtual time, 48 h = 172800000 ms" in (
        error.reason
    )


@pytest.mark.parametrize(
    ("value", "reason"),
    [
        ("0", "max_virtual_time_h = 0 is below 1"),
        (str(MAX_VIRTUAL_TIME_H + 1), f"max_virtual_time_h = {MAX_VIRTUAL_TIME_H + 1} is above"),
        ('"48"', "max_virtual_time_h must be an integer, not a string"),
        ("4.5", "max_virtual_time_h must be an integer, not a float"),
    ],
)
def test_max_virtual_time_h_is_bounded(value: str, reason: str) -> None:
    error = _refusal(f'[scenario]\nname = "t"\nmax_virtual_time_h = {value}\nend_ms = 1\n')
    assert error.line == 3 and error.reason.startswith(reason)


def test_run_refuses_a_huge_time_before_the_run_starts(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    def no_run(*args: object, **kwargs: object) -> object:
        raise AssertionError("the run started")

    monkeypatch.setattr("al5d_fw.scenario.run_scenario", no_run)
    monkeypatch.setattr("al5d_fw.scenario.runner.run_scenario", no_run)
    path = _write(tmp_path, '[scenario]\nname = "t"\nend_after_ms = 1000000000000\n')
    assert main(["run", str(path)]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.startswith(f"al5d-fw run: {path}:3: end_after_ms = 1000000000000 ")
    assert err.count("\n") == 1


def test_the_console_refuses_a_huge_time_at_once(tmp_path: Path) -> None:
    _write(tmp_path, '[scenario]\nname = "t"\nend_cycle = 9223372036854775807\n')
    done = _console("run", "s.toml", cwd=tmp_path)
    assert done.returncode == 2
    assert done.stderr.startswith("al5d-fw run: s.toml:3: end_cycle = 9223372036854775807 is ")
    assert done.stderr.count("\n") == 1 and done.stdout == ""


def test_a_recording_longer_than_a_day_raises_its_own_limit() -> None:
    end = (DAY_MS + 1) * CYCLES_PER_MS
    text = record_raw_scenario("long", [(end - 5, b"\xc0")], end)
    assert "max_virtual_time_h = 25\n" in text
    assert parse_scenario(text).end_at == end
    assert "max_virtual_time_h" not in record_raw_scenario("short", [(5, b"\xc0")], 10)


# ------------------------------------------------------------------ fuzz


FRAGMENTS = st.sampled_from(
    [
        "[scenario]\n",
        'name = "t"\n',
        "end_ms = ",
        "end_after_ms = ",
        "end_cycle = ",
        "max_virtual_time_h = ",
        "[[action]]\n",
        "[board]\n",
        "[wire]\n",
        "[wire.scales]\n",
        "[health]\n",
        'send = "X"\n',
        'send = "INSTR"\n',
        "commands = ",
        "value = ",
        "at_ms = ",
        "at_cycle = ",
        "after_ms = ",
        "wait_ms = ",
        'until = "idle"\n',
        "timeout_ms = ",
        'send_raw = "c0 36 c0"\n',
        'send_program = "/dev/zero"\n',
        'send_program = "."\n',
        'send_program = "a\\u0000b"\n',
        "reset_pin = true\n",
        "start_speed = ",
        "length = ",
        "fail_on = ",
        "[",
        "]",
        "{",
        "}",
        "[" * 40,
        "{a = " * 40,
        '"',
        "'",
        '"""',
        "'''",
        "#",
        "\n",
        " = ",
        ", ",
        ".",
        "1",
        "-1",
        "0",
        "86400000",
        "86400001",
        "8640000000000",
        "99999999999999999999",
        "-9223372036854775809",
        "0x" + "f" * 17,
        "9" * 4400,
        "1e400",
        "nan",
        "1979-05-27 07:32:00",
        "true",
    ]
)
TOMLISH = st.lists(st.one_of(FRAGMENTS, st.text(max_size=8)), max_size=40).map("".join)
"""Pieces of scenarios, and of hostile ones, in any order."""
KEYS = st.sampled_from(
    [
        "name",
        "end_ms",
        "end_cycle",
        "max_virtual_time_h",
        "description",
        "start_speed",
        "at_ms",
        "at_cycle",
        "after_ms",
        "wait_ms",
        "timeout_ms",
        "send",
        "value",
        "commands",
        "until",
        "send_raw",
        "send_program",
        "length",
        "max_commands",
        "fail_on",
        "x.y",
    ]
)
LITERALS = st.one_of(
    st.integers(-(2**70), 2**70).map(str),
    st.integers(0, 10**9).map(str),
    st.sampled_from(
        [
            *('"t"', '"X"', '"idle"', '"PWMON"', '"c0 36 c0"', '"/dev/zero"', "true", "1.5"),
            *("[1, 2]", "[[1, 2, 3, 4, 5, 6, 50, 0]]", "{ length = 2 }", "9" * 4400),
            *("[" * 400 + "]" * 400, "{a = " * 400 + "1" + "}" * 400, "0x" + "F" * 17),
        ]
    ),
)
HEADERS = st.sampled_from(["[scenario]", "[board]", "[wire]", "[wire.scales]", "[[action]]"])
LINES = st.one_of(HEADERS, st.builds("{} = {}".format, KEYS, LITERALS))
STRUCTURED = st.lists(LINES, max_size=20).map(lambda lines: "".join(f"{x}\n" for x in lines))
"""Lines of tables and keys with values of every kind and size."""


@settings(
    max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(text=st.one_of(STRUCTURED, TOMLISH, st.text(max_size=200)))
@example(text="a = " + "[" * 1000)  # tomllib's RecursionError
@example(text="a = " + "9" * 4400)  # int()'s ValueError beyond 4300 digits
def test_any_text_gives_a_scenario_or_a_scenario_error_quickly(tmp_path: Path, text: str) -> None:
    start = time.perf_counter()
    error = _outcome(text, tmp_path)  # any other exception fails the test
    assert time.perf_counter() - start < 5.0
    if error is not None:
        assert str(error).startswith(f"f.toml:{error.line}: ") and "\n" not in error.reason
