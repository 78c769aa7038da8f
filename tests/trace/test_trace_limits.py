"""Issue 19 F5 for traces: the reader (diff, vcd, plot, bless) refuses special files before
reading a byte, and any bytes at all give a trace or a TraceFormatError.

A FIFO has a writer thread standing by that feeds it should anything open it, so that a
test fails instead of hanging. Lines are capped at MAX_LINE already (test_trace_format).
"""

from __future__ import annotations

import errno
import os
import time
from collections.abc import Callable
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from al5d_fw.cli import main
from al5d_fw.trace import TraceEvent, TraceFormatError, TraceHeader, TraceReader, TraceWriter

HEADER = TraceHeader("al5d-fw test", "cmsis-cubic/lerp", "unit test", verbose=False)
POSIX_ONLY = pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="FIFOs and /dev/zero: POSIX")
DEV_ZERO = pytest.mark.skipif(not Path("/dev/zero").exists(), reason="no /dev/zero")
ZERO = "not a regular file (a character device)"


def _good(folder: Path) -> Path:
    path = folder / "good.trace"
    with TraceWriter(path, HEADER) as writer:
        writer.write(TraceEvent(5, "pwm", (("ch", "1"),)))
    return path


@pytest.fixture
def fifo(fed_fifo: Callable[[str, bytes], Path]) -> Path:
    """A FIFO, ``pipe.trace``, fed a line that is no trace's if opened (conftest.fed_fifo)."""
    return fed_fifo("pipe.trace", b"opened\n")


@POSIX_ONLY
def test_the_reader_refuses_a_fifo_without_opening_it(fifo: Path) -> None:
    with pytest.raises(OSError, match=r"not a regular file \(a FIFO\)") as caught:
        TraceReader(fifo)
    assert (caught.value.errno, caught.value.filename) == (errno.EINVAL, str(fifo))


@POSIX_ONLY
@DEV_ZERO
def test_the_reader_refuses_dev_zero() -> None:
    with pytest.raises(OSError, match=r"not a regular file \(a character device\)"):
        TraceReader("/dev/zero")


@POSIX_ONLY
@DEV_ZERO
@pytest.mark.parametrize("command", ["diff", "vcd"])
def test_diff_and_vcd_refuse_dev_zero_in_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], command: str
) -> None:
    second = str(_good(tmp_path)) if command == "diff" else str(tmp_path / "out.vcd")
    assert main([command, "/dev/zero", second]) == 2
    assert capsys.readouterr() == ("", f"al5d-fw {command}: /dev/zero: {ZERO}\n")
    assert not (tmp_path / "out.vcd").exists()


@POSIX_ONLY
def test_diff_refuses_a_fifo(
    tmp_path: Path, fifo: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["diff", str(_good(tmp_path)), str(fifo)]) == 2
    assert capsys.readouterr() == ("", f"al5d-fw diff: {fifo}: not a regular file (a FIFO)\n")


@POSIX_ONLY
def test_bless_refuses_a_fifo_as_the_golden_and_leaves_it(
    fifo: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    scenario = fifo.with_suffix(".toml")
    scenario.write_text('[scenario]\nname = "pipe"\nend_ms = 5\n', encoding="utf-8")
    assert main(["bless", str(scenario)]) == 2
    assert capsys.readouterr() == ("", f"al5d-fw bless: {fifo}: not a regular file (a FIFO)\n")
    assert sorted(p.name for p in fifo.parent.iterdir()) == ["pipe.toml", "pipe.trace"]


GOOD_HEAD = b"".join(line.encode() + b"\n" for line in HEADER.lines())
LINES = st.sampled_from(
    [
        b"0 5 pwm ch=1\n",
        b"0 5 pwm ch=1",
        b"0 05 pwm\n",
        b"1 5 pwm\n",
        b'0 6 tx text="a b\\r\\n"\n',
        b'0 6 tx text="\\ud800"\n',
        b'0 6 tx text="unterminated\n',
        b"0 7 x a=b=c\n",
        b"\n",
        b"# format: 2\n",
        b"\x1f\x8b",
        b"\xff\xfe",
        b"\t\r",
        b" ",
        b"=",
    ]
)
BYTES = st.one_of(
    st.binary(max_size=300),
    st.lists(st.one_of(LINES, st.binary(max_size=8)), max_size=30).map(
        lambda parts: GOOD_HEAD + b"".join(parts)
    ),
)


@settings(
    max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(data=BYTES)
def test_any_bytes_give_events_or_a_trace_format_error_quickly(tmp_path: Path, data: bytes) -> None:
    path = tmp_path / "t.trace"
    path.write_bytes(data)
    start = time.perf_counter()
    outcome: list[object] = []
    for read in (lambda r: list(r), lambda r: list(r.records())):
        try:
            with TraceReader(path) as reader:
                outcome.append(read(reader))
        except TraceFormatError as error:  # any other exception fails the test
            outcome.append(error.line)
    assert time.perf_counter() - start < 5.0
    events, records = outcome
    if not isinstance(events, list) or not isinstance(records, list):
        assert events == records  # the same error line both ways
