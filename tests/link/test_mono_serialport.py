"""A real .NET serial client against serve (issue 16): tests/link/mono/Al5dSerialClient.cs,
compiled with Mono's ``mcs`` once per session and run with ``mono``, uses
System.IO.Ports.SerialPort as a GUI does (57600 8N1, DtrEnable and RtsEnable).

- Without the modem-line library (al5d_fw.link.shim) SerialPort.Open fails on serve's pty
  with "Inappropriate ioctl for device"; with it preloaded the port opens.
- A full exchange (PWMON, X, Q0, FREEHEAP, the task list, PWMOFF) read by polling, decoded
  here packet by packet with the protocol's own receiver against what the firmware answers
  the same requests on a headless board.
- SerialPort.GetPortNames() lists a ``serve --link /dev/ttyUSBn`` (needs root), and the link
  is gone when serve exits.
- Mono never raises DataReceived on Linux: the test fails the day it does, so that the
  README's statement of that limitation is revisited.

Mono missing is a failure, never a skip: CI installs it (.ci/run).
"""

from __future__ import annotations

import os
import re
import select
import shutil
import signal
import subprocess
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import pytest
from link_helpers import SPEED, TIMEOUT_S, serving
from waits import reaped

from al5d_fw.board import Board, ms
from al5d_fw.host.client import TaskRow, parse_task_list
from al5d_fw.link import ServeOptions
from al5d_fw.protocol import (
    Command,
    Coordinate,
    FreeHeap,
    Message,
    MessageId,
    PacketReceiver,
    Rejection,
    TaskList,
    frame,
)

pytestmark = pytest.mark.skipif(
    not sys.platform.startswith("linux"), reason="LD_PRELOAD and Mono's pty handling: Linux"
)

CLIENT_SOURCE = Path(__file__).resolve().parent / "mono" / "Al5dSerialClient.cs"
INSTALL = "install mono-mcs mono-runtime (apt-get install -y mono-mcs mono-runtime; CI: .ci/run)"
MONO_TIMEOUT_S = 60.0
"""Wall-clock limit of one run of the client (an exchange takes about a second)."""
NO_MODEM_LINES = "error System.IO.IOException: Inappropriate ioctl for device"
EXCHANGE: tuple[Message, ...] = (
    Command(MessageId.PWMON),
    Coordinate(MessageId.X, 250),
    Coordinate(MessageId.Q0, -30),
    Command(MessageId.QFREEHEAP),
    Command(MessageId.QTASKLIST),
    Command(MessageId.PWMOFF),
)
FREE_HEAP = FreeHeap(3008)
"""The documented free heap after the start-up (docs/firmware.md, Fig. 28 of the thesis)."""


@dataclass(frozen=True)
class MonoClient:
    """The compiled client and the ``mono`` that runs it."""

    mono: str
    exe: Path

    def run(self, *arguments: str, preload: Path | None = None) -> subprocess.CompletedProcess[str]:
        """One run with ``LD_PRELOAD`` set to ``preload`` only (none inherited)."""
        env = {name: value for name, value in os.environ.items() if name != "LD_PRELOAD"}
        if preload is not None:
            env["LD_PRELOAD"] = str(preload)
        try:
            return subprocess.run(
                [self.mono, str(self.exe), *arguments],
                env=env,
                capture_output=True,
                text=True,
                timeout=MONO_TIMEOUT_S,
                check=False,
            )
        except subprocess.TimeoutExpired:
            pytest.fail(
                f"mono client {' '.join(arguments)}: still running after {MONO_TIMEOUT_S} s"
            )


@pytest.fixture(scope="session")
def mono_client(tmp_path_factory: pytest.TempPathFactory) -> MonoClient:
    """Al5dSerialClient.cs compiled once per session (System.IO.Ports is in System.dll)."""
    mono, mcs = shutil.which("mono"), shutil.which("mcs")
    if mono is None or mcs is None:
        missing = " and ".join(name for name, path in (("mono", mono), ("mcs", mcs)) if not path)
        pytest.fail(f"the Mono SerialPort tests need {missing}: {INSTALL}", pytrace=False)
    exe = tmp_path_factory.mktemp("mono") / "Al5dSerialClient.exe"
    command = [mcs, "-nologo", "-warnaserror", f"-out:{exe}", "-r:System.dll", str(CLIENT_SOURCE)]
    try:
        built = subprocess.run(command, capture_output=True, text=True, timeout=120, check=False)
    except subprocess.TimeoutExpired:
        pytest.fail("mcs did not finish within 120 s", pytrace=False)
    if built.returncode != 0 or not exe.is_file():
        pytest.fail(
            f"mcs failed ({built.returncode}):\n{built.stdout}{built.stderr}", pytrace=False
        )
    return MonoClient(mono, exe)


@pytest.fixture(scope="session")
def modem_lines(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The LD_PRELOAD library that gives ptys modem lines, as ``al5d-fw launch`` builds it
    (into a cache of this session, so that the user's cache is left alone)."""
    from al5d_fw.link.shim import library_path

    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("XDG_CACHE_HOME", str(tmp_path_factory.mktemp("cache")))
        library = library_path()
    assert library.is_file()
    return library


def _pty() -> ServeOptions:
    return ServeOptions(pty=True, speed=SPEED)


def _firmware_replies(requests: Sequence[Message]) -> list[bytes]:
    """The bytes the firmware answers each request with, on a headless board."""
    board = Board()
    assert board.run_until_idle(ms(3_000))
    replies = []
    for message in requests:
        before = len(board.tx_bytes)
        board.send_message(message)
        assert board.run_until_idle(ms(3_000))
        replies.append(bytes(board.tx_bytes[before:]))
    return replies


def _packets(data: bytes, what: str) -> list[Message]:
    """The packets in ``data``, decoded by the protocol's receiver; every one must be good
    (a CRC mismatch, a bad length or an unknown ID is a Rejection) and nothing left over."""
    receiver = PacketReceiver()
    decoded = list(receiver.feed_bytes(data))
    rejected = [item for item in decoded if isinstance(item, Rejection)]
    assert not rejected, f"{what}: {[item.reason.name for item in rejected]} in {data.hex(' ')}"
    assert receiver.buffered == 0, f"{what}: an unfinished packet at the end of {data.hex(' ')}"
    return [item for item in decoded if not isinstance(item, Rejection)]


def _line_setting_warnings(log: list[str]) -> list[str]:
    return [line for line in log if line.startswith("warning:") and "line" in line]


def test_without_the_library_open_fails_on_the_pty(mono_client: MonoClient) -> None:
    """What the library fixes: Mono reads the modem lines (TIOCMGET), which a pty lacks."""
    with serving(_pty()) as served:
        path = served.server.pty_path
        assert path is not None
        result = mono_client.run("open", path)
    assert (result.returncode, result.stdout.strip()) == (1, NO_MODEM_LINES), result


def test_with_the_library_open_succeeds(mono_client: MonoClient, modem_lines: Path) -> None:
    with serving(_pty()) as served:
        path = served.server.pty_path
        assert path is not None
        result = mono_client.run("open", path, preload=modem_lines)
    assert (result.returncode, result.stdout.strip()) == (0, "open OK"), result
    assert _line_setting_warnings(served.log) == []  # Mono set 57600 8N1


def test_a_full_exchange_checked_packet_by_packet(
    mono_client: MonoClient, modem_lines: Path, tmp_path: Path
) -> None:
    requests = tmp_path / "requests.hex"
    requests.write_text("".join(f"{frame(message).hex()}\n" for message in EXCHANGE))
    expected = [_packets(data, "firmware") for data in _firmware_replies(EXCHANGE)]
    with serving(_pty()) as served:
        path = served.server.pty_path
        assert path is not None
        result = mono_client.run("exchange", path, str(requests), preload=modem_lines)
        bytes_in = served.server.stats().bytes_in
    assert result.returncode == 0, result
    lines = result.stdout.splitlines()
    assert lines[0].startswith("open OK"), result
    assert len(lines) == 1 + len(EXCHANGE) and all(line.startswith("reply ") for line in lines[1:])
    assert bytes_in == sum(len(frame(message)) for message in EXCHANGE)
    for message, line, want in zip(EXCHANGE, lines[1:], expected, strict=True):
        name = message.id.name
        got = _packets(bytes.fromhex(line.removeprefix("reply ")), name)
        assert [item.id for item in got] == [item.id for item in want], name
        if message.id is MessageId.QTASKLIST:
            _check_task_list(got, want)
        else:
            assert got == want, name
    assert _packets(bytes.fromhex(lines[4].removeprefix("reply ")), "FREEHEAP") == [FREE_HEAP]
    assert _line_setting_warnings(served.log) == []


def _check_task_list(got: list[Message], want: list[Message]) -> None:
    """The same tasks with the same priority, stack high-water mark and number; a state
    (R, B, S) may differ with where in its tick the live board was asked."""
    assert isinstance(got[0], TaskList) and isinstance(want[0], TaskList)
    rows, firmware = parse_task_list(got[0].text), parse_task_list(want[0].text)

    def fixed(table: Sequence[TaskRow]) -> list[tuple[str, int, int, int]]:
        return [(row.name, row.priority, row.stack, row.number) for row in table]

    assert fixed(rows) == fixed(firmware), got[0].text
    assert all(row.state in "RBSD" for row in rows), got[0].text


def test_get_port_names_lists_a_dev_link_that_serve_removes(
    mono_client: MonoClient, modem_lines: Path
) -> None:
    """A GUI that offers only the ports GetPortNames lists (/dev/ttyS*, ttyUSB*, ttyACM*)
    finds ``serve --link /dev/ttyUSBn``, opens it, and the link goes with serve."""
    if os.geteuid() != 0:
        pytest.fail(
            "serve --link /dev/ttyUSBn writes under /dev: run the tests as root (CI does)",
            pytrace=False,
        )
    link = next(
        path
        for path in (Path(f"/dev/ttyUSB{n}") for n in range(9, 256))
        if not os.path.lexists(path)
    )
    before = mono_client.run("list")
    assert before.returncode == 0, before
    assert f"port {link}" not in before.stdout.splitlines()
    command = [sys.executable, "-m", "al5d_fw", "serve", "--link", str(link), "--speed", str(SPEED)]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        with reaped(process):
            assert process.stdout is not None
            ready, _, _ = select.select([process.stdout], [], [], TIMEOUT_S)
            assert ready, "serve printed nothing"
            first = process.stdout.readline().strip()
            assert re.fullmatch(rf"pty /dev/pts/\d+ \(link {re.escape(str(link))}\)", first), first
            listed = mono_client.run("list")
            opened = mono_client.run("open", str(link), preload=modem_lines)
            process.send_signal(signal.SIGTERM)
            _, err = process.communicate(timeout=TIMEOUT_S)
    finally:
        left_behind = link.is_symlink()
        if left_behind:
            link.unlink()
    assert listed.returncode == 0 and f"port {link}" in listed.stdout.splitlines(), listed
    assert (opened.returncode, opened.stdout.strip()) == (0, "open OK"), opened
    assert process.returncode == 0, err
    assert not left_behind, f"serve left {link} behind"


def test_mono_never_raises_data_received_but_polling_reads(
    mono_client: MonoClient, modem_lines: Path
) -> None:
    """The limitation the README states: under Mono on Linux a GUI that waits for
    DataReceived receives nothing, while the reply waits in BytesToRead. Should a Mono
    raise the event, this fails: revisit the README."""
    request = Command(MessageId.QFREEHEAP)
    (reply,) = _firmware_replies([request])
    with serving(_pty()) as served:
        path = served.server.pty_path
        assert path is not None
        result = mono_client.run(
            "datareceived", path, frame(request).hex(), "500", preload=modem_lines
        )
    assert result.returncode == 0, result
    found = re.fullmatch(r"events (\d+) waiting (\d+)", result.stdout.strip())
    assert found, result
    events, waiting = int(found[1]), int(found[2])
    assert waiting == len(reply), f"the FREEHEAP reply did not arrive: {result.stdout}"
    assert events == 0, (
        f"Mono raised DataReceived {events} times: the README's DataReceived limitation is "
        "out of date"
    )
