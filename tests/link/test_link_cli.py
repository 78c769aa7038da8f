"""``al5d-fw serve`` on the command line: it starts, prints the device, serves, and stops
cleanly on Ctrl-C (SIGINT); bad arguments, unusable outputs (at the start and at the stop)
are one clear line and exit 2."""

from __future__ import annotations

import os
import select
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from link_helpers import TIMEOUT_S, open_client, power_on, request
from waits import reaped

from al5d_fw.cli import main
from al5d_fw.protocol import Command, FreeHeap, MessageId


def _first_line(process: subprocess.Popen[str]) -> str:
    assert process.stdout is not None
    ready, _, _ = select.select([process.stdout], [], [], TIMEOUT_S)
    assert ready, "serve printed nothing"
    return process.stdout.readline().strip()


@pytest.mark.skipif(sys.platform == "win32", reason="SIGINT to a child and a pty: POSIX")
def test_serve_prints_the_pty_serves_and_stops_on_sigint(tmp_path: Path) -> None:
    link, record = tmp_path / "ttyAL5D", tmp_path / "session.toml"
    command = [sys.executable, "-m", "al5d_fw", "serve", "--link", str(link), "--speed", "5"]
    process = subprocess.Popen(
        [*command, "--record", str(record), "--trace", str(tmp_path / "live.trace")],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    with reaped(process):
        line = _first_line(process)
        assert line.startswith("pty /dev/") and line.endswith(f"(link {link})")
        assert os.readlink(link) == line.split()[1]
        with open_client(str(link)) as port:
            power_on(port)
            assert request(port, Command(MessageId.QFREEHEAP), MessageId.FREEHEAP) == FreeHeap(3008)
        process.send_signal(signal.SIGINT)
        out, err = process.communicate(timeout=TIMEOUT_S)
    assert process.returncode == 0, err
    assert "Traceback" not in err
    assert "virtual time" in out and "host -> board: 6 bytes" in out
    assert "health over " in out and "limits crossed: none" in out  # the monitors' table
    assert "  SCOM        4 " in out
    assert not link.is_symlink()
    assert "send_raw" in record.read_text()
    assert (tmp_path / "live.trace").read_text().startswith("# al5d-fw trace")


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        (["--tcp", "localhost:99999"], "PORT 0..65535"),
        (["--rfc2217", "nope"], "expected [HOST:]PORT"),
        (["--speed", "-2"], "above 0"),
        (["--speed", "fast"], "not a number"),
    ],
)
def test_bad_arguments_exit_2(
    arguments: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit) as stop:
        main(["serve", *arguments])
    assert stop.value.code == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_start_errors_are_one_line_and_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    missing = tmp_path / "no-such-device"
    assert main(["serve", "--port", str(missing)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"al5d-fw serve: --port {missing}: ") and err.count("\n") == 1
    assert main(["serve", "--tcp", "0", "--record", str(tmp_path / "x" / "y.toml")]) == 2
    assert "no such directory" in capsys.readouterr().err
    trace = tmp_path / "never.trace"
    assert main(["serve", "--port", str(missing), "--trace", str(trace)]) == 2
    assert list(tmp_path.iterdir()) == []  # no trace, no temporary file


def test_a_taken_tcp_port_is_a_clear_error(capsys: pytest.CaptureFixture[str]) -> None:
    import socket

    with socket.create_server(("127.0.0.1", 0)) as taken:
        port = taken.getsockname()[1]
        assert main(["serve", "--tcp", f"127.0.0.1:{port}"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("al5d-fw serve: ") and "Traceback" not in err


def _serve(*arguments: str) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [sys.executable, "-m", "al5d_fw", "serve", "--tcp", "0", *arguments],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


@pytest.mark.parametrize(
    ("option", "target", "message"),
    [
        ("--trace", "d", "is a directory (give a file name)"),
        ("--record", "d", "is a directory (give a file name)"),
        ("--trace", "no/such.trace", "no such directory"),
        ("--record", "no/such.toml", "no such directory"),
    ],
)
def test_unusable_outputs_are_refused_at_the_start(
    tmp_path: Path, option: str, target: str, message: str
) -> None:
    directory = tmp_path / "d"
    directory.mkdir()
    path = tmp_path / target
    process = _serve(option, str(path))
    with reaped(process):
        _, err = process.communicate(timeout=TIMEOUT_S)  # a serving process would not end
    assert process.returncode == 2
    assert err.startswith(f"al5d-fw serve: {option} {path}: {message}") and err.count("\n") == 1
    assert list(tmp_path.rglob("*")) == [directory]  # nothing written, no temporary file


@pytest.mark.skipif(sys.platform == "win32", reason="SIGINT to a child: POSIX")
def test_a_recording_that_cannot_be_written_at_the_stop_is_one_line(tmp_path: Path) -> None:
    record = tmp_path / "session.toml"
    process = _serve("--record", str(record), "--speed", "5")
    with reaped(process):
        assert _first_line(process).startswith("tcp 127.0.0.1:")
        record.mkdir()  # the target has become a directory meanwhile
        process.send_signal(signal.SIGINT)
        out, err = process.communicate(timeout=TIMEOUT_S)
    assert process.returncode == 2, err
    assert "Traceback" not in err
    assert [line for line in err.splitlines() if "--record" in line] == [
        f"al5d-fw serve: --record {record}: Is a directory"
    ]
    assert "virtual time" in out  # the summary all the same
    assert list(tmp_path.rglob("*")) == [record]  # no temporary file left
