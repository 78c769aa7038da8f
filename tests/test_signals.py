"""Issue 19 F6: SIGTERM and SIGHUP stop ``run``, ``bless`` and ``serve`` as Ctrl-C does.

The commands run as the console script in a real process and get the signal while they
write: ``run`` and ``bless`` exit 128 + the signal with one line on stderr, their output
absent (or as it was) and no temporary file left; ``serve`` stops cleanly (exit 0) with its
trace and recording whole. Then the pieces in-process: :mod:`al5d_fw.interrupt` itself.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

from al5d_fw.cli import main
from al5d_fw.interrupt import Terminated, deferred, exit_status, stop_signals
from al5d_fw.scenario import load_scenario
from al5d_fw.trace import TraceReader

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="SIGTERM, SIGHUP: POSIX")

COMMAND = str(Path(sys.executable).with_name("al5d-fw"))
"""The console script of this environment (what a user runs)."""
WAIT_S = 60.0
"""Longest wait for a command to get under way, or to end after the signal."""

SIGHUP = getattr(signal, "SIGHUP", signal.SIGTERM)
STOPS = [
    pytest.param(signal.SIGTERM, 143, id="SIGTERM"),
    pytest.param(SIGHUP, 129, id="SIGHUP"),
]

LONG = """\
[scenario]
name = "long"
description = "a program that repeats for an hour of virtual time (many seconds of wall time)"
end_after_ms = 3600000

[[action]]
send = "PWMON"

[[action]]
until = "idle"
timeout_ms = 3000

[[action]]
send = "CYCLIC"

[[action]]
after_ms = 10
send = "INSTR"
commands = [
    [250, 0, 215, 0, 0, 22, 100, 0],
    [220, 80, 150, 0, -30, 30, 100, 0],
]
"""

SHORT = """\
[scenario]
name = "short"
end_after_ms = 50

[[action]]
send = "PWMON"
"""


def _start(
    *arguments: str, cwd: Path | None = None, preexec_fn: Callable[[], object] | None = None
) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [COMMAND, *arguments],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=cwd,
        preexec_fn=preexec_fn,
    )


@pytest.fixture
def processes() -> Iterator[list[subprocess.Popen[str]]]:
    """The processes a test started; any still running at its end is killed."""
    started: list[subprocess.Popen[str]] = []
    yield started
    for process in started:
        if process.poll() is None:
            process.kill()
            process.communicate()


def _hidden(folder: Path) -> list[str]:
    """The names in ``folder`` starting with a dot: temporary files (and folders)."""
    return sorted(path.name for path in folder.iterdir() if path.name.startswith("."))


def _under_way(process: subprocess.Popen[str], folder: Path, after: Path | None = None) -> None:
    """Wait until ``process`` writes its output: a temporary file shows in ``folder`` (once
    the file ``after`` exists, if given)."""
    deadline = time.monotonic() + WAIT_S
    while not _hidden(folder) or (after is not None and not after.exists()):
        assert process.poll() is None, process.communicate()
        assert time.monotonic() < deadline, "no temporary file appeared"
        time.sleep(0.02)


def _stop(process: subprocess.Popen[str], signum: int) -> tuple[str, str]:
    assert process.poll() is None, "the command ended before the signal"
    process.send_signal(signum)
    return process.communicate(timeout=WAIT_S)


@pytest.mark.parametrize(("signum", "status"), STOPS)
@pytest.mark.parametrize("old", [False, True], ids=["no-old-trace", "old-trace"])
def test_run_stops_on_the_signal_with_no_temporary_file(
    tmp_path: Path,
    processes: list[subprocess.Popen[str]],
    signum: int,
    status: int,
    old: bool,
) -> None:
    scenario, out = tmp_path / "long.toml", tmp_path / "out.trace"
    scenario.write_text(LONG)
    if old:
        out.write_text("an older trace\n")
    process = _start("run", str(scenario), "--trace", str(out), "--quiet")
    processes.append(process)
    _under_way(process, tmp_path)
    stdout, err = _stop(process, signum)
    assert process.returncode == status
    assert (stdout, err) == ("", f"al5d-fw: interrupted ({signal.Signals(signum).name})\n")
    assert _hidden(tmp_path) == []
    if old:
        assert out.read_text() == "an older trace\n"  # left as it was
    else:
        assert not out.exists()


@pytest.mark.parametrize(("signum", "status"), STOPS)
def test_bless_stops_on_the_signal_and_keeps_the_goldens_done(
    tmp_path: Path, processes: list[subprocess.Popen[str]], signum: int, status: int
) -> None:
    golden = tmp_path / "golden"
    golden.mkdir()
    (golden / "a_short.toml").write_text(SHORT)
    (golden / "long.toml").write_text(LONG)
    process = _start("bless", "--all", cwd=tmp_path)
    processes.append(process)
    _under_way(process, golden, after=golden / "a_short.trace")  # now blessing long.toml
    stdout, err = _stop(process, signum)
    assert process.returncode == status
    assert stdout == "golden/a_short.toml: new\n"
    assert err == f"al5d-fw: interrupted ({signal.Signals(signum).name})\n"
    assert sorted(path.name for path in golden.iterdir()) == [
        "a_short.toml",
        "a_short.trace",
        "long.toml",
    ]


def test_an_ignored_sighup_stays_ignored(
    tmp_path: Path, processes: list[subprocess.Popen[str]]
) -> None:
    """``nohup al5d-fw run ...``: SIGHUP does nothing; SIGTERM still stops the run."""
    scenario, out = tmp_path / "long.toml", tmp_path / "out.trace"
    scenario.write_text(LONG)

    def ignore_sighup() -> None:
        signal.signal(SIGHUP, signal.SIG_IGN)

    process = _start("run", str(scenario), "--trace", str(out), "--quiet", preexec_fn=ignore_sighup)
    processes.append(process)
    _under_way(process, tmp_path)
    process.send_signal(SIGHUP)
    time.sleep(0.3)
    assert process.poll() is None, process.communicate()
    _, err = _stop(process, signal.SIGTERM)
    assert (process.returncode, err) == (143, "al5d-fw: interrupted (SIGTERM)\n")
    assert _hidden(tmp_path) == [] and not out.exists()


def _first_line(process: subprocess.Popen[str]) -> str:
    assert process.stdout is not None
    return process.stdout.readline()


def _whole_trace(path: Path) -> int:
    """The number of events of the trace ``path``, read to its end (an error if cut)."""
    with TraceReader(path) as reader:
        return sum(1 for _ in reader)


@pytest.mark.parametrize("signum", [signal.SIGTERM, SIGHUP], ids=["SIGTERM", "SIGHUP"])
def test_serve_stops_cleanly_on_the_signal_with_its_outputs_whole(
    tmp_path: Path, processes: list[subprocess.Popen[str]], signum: int
) -> None:
    trace, record = tmp_path / "live.trace.gz", tmp_path / "session.toml"
    process = _start("serve", "--tcp", "0", "--trace", str(trace), "--record", str(record))
    processes.append(process)
    assert _first_line(process).startswith("tcp 127.0.0.1:")
    out, err = _stop(process, signum)
    assert process.returncode == 0, err
    assert "Traceback" not in err and "interrupted" not in err
    assert "virtual time" in out  # the summary
    assert _whole_trace(trace) > 0
    assert load_scenario(record).name == "session"
    assert sorted(path.name for path in tmp_path.iterdir()) == ["live.trace.gz", "session.toml"]


SERVE_SIGNALLED_WHILE_STARTING = """
import os, signal, sys
from pathlib import Path
from al5d_fw.link.command import run_serve
from al5d_fw.link.server import ServeOptions, Server

start = Server.start

def start_and_get_sigterm(self):
    start(self)
    os.kill(os.getpid(), signal.SIGTERM)
    sum(range(100000))  # the handler runs meanwhile (the signal is held back)

Server.start = start_and_get_sigterm
folder = Path(sys.argv[1])
options = ServeOptions(
    pty=False, tcp=("127.0.0.1", 0), trace=folder / "live.trace", record=folder / "s.toml"
)
sys.exit(run_serve(options))
"""


def test_a_signal_during_serves_start_stops_it_once_started(tmp_path: Path) -> None:
    done = subprocess.run(
        [sys.executable, "-c", SERVE_SIGNALLED_WHILE_STARTING, str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=WAIT_S,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith("tcp 127.0.0.1:") and "virtual time" in done.stdout
    assert "serving" not in done.stderr and "Traceback" not in done.stderr
    assert _whole_trace(tmp_path / "live.trace") > 0
    assert load_scenario(tmp_path / "s.toml").name == "s"
    assert sorted(path.name for path in tmp_path.iterdir()) == ["live.trace", "s.toml"]


# ---------------------------------------------------------------- al5d_fw.interrupt


def _signal_self(signum: int) -> None:
    """Send ``signum`` to this process, once a handler is there to take it (never the
    default action: that would end the test run)."""
    assert signal.getsignal(signum) not in (signal.SIG_DFL, None)
    os.kill(os.getpid(), signum)
    sum(range(10000))  # the Python handler runs between bytecodes


@pytest.mark.parametrize(("signum", "status"), STOPS)
def test_a_stop_signal_is_a_keyboard_interrupt_with_its_status(signum: int, status: int) -> None:
    with stop_signals(), pytest.raises(KeyboardInterrupt) as caught:
        _signal_self(signum)
    assert isinstance(caught.value, Terminated) and caught.value.signum == signum
    assert str(caught.value) == signal.Signals(signum).name
    assert exit_status(caught.value) == status
    assert exit_status(KeyboardInterrupt()) == 130
    assert signal.getsignal(signum) is signal.SIG_DFL  # put back


def test_only_the_first_stop_signal_raises_so_the_cleanup_runs_to_its_end() -> None:
    cleaned = False
    with stop_signals():
        try:
            _signal_self(signal.SIGTERM)
        except Terminated:
            _signal_self(SIGHUP)  # ignored: the cleanup goes on
            cleaned = True
    assert cleaned


def test_a_deferred_signal_is_raised_at_the_end_of_the_stretch() -> None:
    steps = []

    def stretch() -> None:
        with deferred():
            _signal_self(signal.SIGTERM)
            steps.append("after the signal")
        steps.append("after the stretch")

    with stop_signals(), pytest.raises(Terminated):
        stretch()
    assert steps == ["after the signal"]


def test_a_handler_already_there_is_left_alone() -> None:
    previous = signal.signal(SIGHUP, signal.SIG_IGN)
    try:
        with stop_signals():
            assert signal.getsignal(SIGHUP) is signal.SIG_IGN
            assert signal.getsignal(signal.SIGTERM) not in (signal.SIG_DFL, signal.SIG_IGN)
        assert signal.getsignal(SIGHUP) is signal.SIG_IGN
    finally:
        signal.signal(SIGHUP, previous)


@pytest.mark.parametrize(("signum", "status"), STOPS)
def test_the_command_line_reports_a_stop_signal_in_one_line(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str], signum: int, status: int
) -> None:
    def interrupted(*args: object) -> None:
        raise Terminated(signum)

    monkeypatch.setattr("al5d_fw.trace.diff.diff_traces", interrupted)
    assert main(["diff", "a.trace", "b.trace"]) == status
    name = signal.Signals(signum).name
    assert capsys.readouterr() == ("", f"al5d-fw: interrupted ({name})\n")
