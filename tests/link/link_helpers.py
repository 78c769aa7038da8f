"""Helpers of the serve tests: a server with a collected log, pyserial clients that speak
the protocol, the exact bytes of known replies, and a pty pair joined by a relay."""

from __future__ import annotations

import contextlib
import os
import select
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import serial
from waits import TIMEOUT_S as TIMEOUT_S
from waits import wait_until as wait_until

from al5d_fw.board import Board, ms
from al5d_fw.link import ServeOptions, Server
from al5d_fw.protocol import (
    Command,
    Coordinate,
    Decoded,
    Message,
    MessageId,
    PacketReceiver,
    Rejection,
    frame,
)

SPEED = 5.0
"""Virtual seconds per wall second in the tests (a reply takes ~1 ms of wall time)."""
REPLY_TIMEOUT_S = 10.0
QUIET_S = 0.1
"""Wall seconds of listening that show no byte follows a reply (0.5 s of virtual time)."""


def settle(server: Server, quiet_cycles: int = ms(500)) -> None:
    """Wait until the board has sent nothing for ``quiet_cycles`` of virtual time."""
    last, since = -1, 0

    def calm() -> bool:
        nonlocal last, since
        stats = server.stats()
        if stats.bytes_out != last:
            last, since = stats.bytes_out, stats.cycle
        return stats.cycle - since >= quiet_cycles

    wait_until(calm, "the board to fall quiet", timeout=60)


@dataclass
class Served:
    """A running server and the lines it logged."""

    server: Server
    log: list[str] = field(default_factory=list)

    def line_warnings(self) -> list[str]:
        """Warnings about the host's line settings (lag warnings depend on the machine)."""
        return [line for line in self.log if line.startswith("warning:") and "line" in line]

    def booted(self) -> None:
        """Wait until the power-on replies (sent at cycle 0) are long past."""
        wait_until(lambda: self.server.stats().cycle >= ms(100), "the board to boot")


@contextlib.contextmanager
def serving(options: ServeOptions) -> Iterator[Served]:
    """A started server (stopped at the end) whose log is collected; waits for the boot."""
    log: list[str] = []
    served = Served(Server(options, log=log.append), log)
    with served.server:
        served.booted()
        yield served


def tcp_options(**changes: Any) -> ServeOptions:
    """TCP only, any free port, at :data:`SPEED`."""
    return replace(ServeOptions(pty=False, tcp=("127.0.0.1", 0), speed=SPEED), **changes)


def open_client(url: str, **settings: Any) -> serial.Serial:
    """A pyserial client at 57600 baud (``settings`` override)."""
    options: dict[str, Any] = {"baudrate": 57600, "timeout": 0.2}
    options.update(settings)
    return serial.serial_for_url(url, **options)


def read_exact(port: serial.Serial, count: int, timeout: float = REPLY_TIMEOUT_S) -> bytes:
    """Exactly ``count`` bytes (fails on timeout with what came)."""
    data = bytearray()
    deadline = time.monotonic() + timeout
    while len(data) < count:
        if time.monotonic() > deadline:
            raise AssertionError(f"got {len(data)} of {count} bytes: {bytes(data).hex(' ')}")
        data += port.read(count - len(data))
    return bytes(data)


def quiet(port: serial.Serial, seconds: float = 0.3) -> bytes:
    """What arrives within ``seconds`` (expected: nothing); polls, so that a read's own
    timeout does not stretch the wait."""
    data = bytearray()
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        waiting = port.in_waiting
        if waiting:
            data += port.read(waiting)
        else:
            time.sleep(0.005)
    return bytes(data)


def request(
    port: serial.Serial, message: Message | bytes, want: MessageId, timeout: float = REPLY_TIMEOUT_S
) -> Decoded:
    """Send ``message``; the first reply with ID ``want`` (others and rejections skipped)."""
    port.write(message if isinstance(message, bytes) else frame(message))
    receiver = PacketReceiver()
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        for byte in port.read(port.in_waiting or 1):
            decoded = receiver.feed(byte)
            if decoded is not None and not isinstance(decoded, Rejection) and decoded.id is want:
                return decoded
    raise AssertionError(f"no {want.name} reply within {timeout} s")


@dataclass(frozen=True)
class Exchange:
    """A request and the exact bytes the board answers with."""

    request: bytes
    reply: bytes


def move_exchanges() -> tuple[Exchange, Exchange]:
    """X 250 and X 200 after PWMON, with the ANGLES frames a headless board answers: sent
    alternately, each always gets the same reply."""
    board = Board()
    board.send_message(Command(MessageId.PWMON))
    assert board.run_until_idle(ms(3_000))
    out = []
    for value in (250, 200, 250):
        before = len(board.tx_bytes)
        board.send_message(Coordinate(MessageId.X, value))
        assert board.run_until_idle(ms(3_000))
        out.append(Exchange(frame(Coordinate(MessageId.X, value)), bytes(board.tx_bytes[before:])))
    assert out[0] == out[2]
    return out[0], out[1]


def power_on(port: serial.Serial) -> None:
    """PWMON: the board answers with XYZABG then ANGLES."""
    request(port, frame(Command(MessageId.PWMON)), MessageId.ANGLES)


def reopen_cycles(url: str, cycles: int = 20, **settings: Any) -> None:
    """Open, one exact exchange, a quiet read, close, ``cycles`` times: no byte lost or
    duplicated in any cycle."""
    exchanges = move_exchanges()
    for index in range(cycles):
        exchange = exchanges[index % 2]
        with open_client(url, **settings) as port:
            port.write(exchange.request)
            got = read_exact(port, len(exchange.reply))
            assert got == exchange.reply, f"cycle {index}: {got.hex(' ')}"
            extra = quiet(port, QUIET_S)
            assert extra == b"", f"cycle {index}: extra bytes {extra.hex(' ')}"


class PtyPair:
    """Two ptys joined by a relay thread (what ``socat pty,link=A pty,link=B`` does): the
    slaves are reached through the symlinks ``a`` and ``b``. Each slave is also held open by
    the relay, so its master never sees a hang-up while a client is away."""

    def __init__(self, directory: Path) -> None:
        self.a = directory / "ttyA"
        self.b = directory / "ttyB"
        self._stop = threading.Event()
        self._requests: list[tuple[Callable[[], None], threading.Event]] = []
        self._a = self._make(self.a)
        self._b = self._make(self.b)
        self.relayed_to_b = 0
        self._thread = threading.Thread(target=self._relay, daemon=True)
        self._thread.start()

    @staticmethod
    def _make(link: Path) -> tuple[int, int]:
        import tty

        master, slave = os.openpty()
        tty.setraw(slave)
        tmp = link.with_name(link.name + ".tmp")
        os.symlink(os.ttyname(slave), tmp)
        os.replace(tmp, link)
        return master, slave

    def drop_a(self) -> None:
        """End A: its device disappears (the link dangles)."""
        self._call(self._drop_a)

    def restore_a(self) -> None:
        """A new pty behind the link ``a``."""
        self._call(self._restore_a)

    def _drop_a(self) -> None:
        for fd in self._a:
            os.close(fd)
        self._a = (-1, -1)

    def _restore_a(self) -> None:
        self._a = self._make(self.a)

    def _call(self, action: Callable[[], None]) -> None:
        """Run ``action`` in the relay thread (which owns the descriptors) and wait for it."""
        done = threading.Event()
        self._requests.append((action, done))
        assert done.wait(TIMEOUT_S)

    def _relay(self) -> None:
        while not self._stop.is_set():
            while self._requests:
                action, done = self._requests.pop(0)
                action()
                done.set()
            self._relay_once(self._a[0], self._b[0])

    def wait_relayed_to_b(self, count: int) -> None:
        """Wait until ``count`` bytes written on A have reached B (so that a client opening
        B now, which flushes its input, sees none of them)."""
        wait_until(lambda: self.relayed_to_b >= count, f"{count} bytes relayed to B")

    def _relay_once(self, a: int, b: int) -> None:
        fds = [fd for fd in (a, b) if fd >= 0]
        try:
            ready, _, _ = select.select(fds, [], [], 0.02)
            for fd in ready:
                data = os.read(fd, 4096)
                other = b if fd == a else a
                if other >= 0:
                    os.write(other, data)
                    if other == b:
                        self.relayed_to_b += len(data)
        except OSError:
            time.sleep(0.01)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(2)
        for fd in (*self._a, *self._b):
            if fd >= 0:
                os.close(fd)


NOBODY = 65534
"""The unprivileged user (and group) the permission tests run the command line as."""
_AS_NOBODY = f"""
import os, sys
import importlib.readers  # imported lazily by importlib.resources; /root may be closed
from al5d_fw.cli import build_parser, main
{{imports}}

build_parser()  # every module the command line loads before it opens anything
if os.getuid() == 0:  # root: become nobody (the interpreter itself may not be readable)
    os.setgroups([])
    os.setresgid({NOBODY}, {NOBODY}, {NOBODY})
    os.setresuid({NOBODY}, {NOBODY}, {NOBODY})
assert os.geteuid() != 0
sys.exit(main(sys.argv[1:]))
"""


def run_unprivileged(
    modules: str, *arguments: str, env: dict[str, str] | None = None
) -> subprocess.CompletedProcess[str]:
    """``al5d-fw ARGUMENTS`` as an unprivileged user: as nobody when the tests run as root,
    else as the caller; ``modules`` (comma-separated) are imported first, while root can
    still read them."""
    script = _AS_NOBODY.replace("{imports}", f"import {modules}")
    return subprocess.run(
        [sys.executable, "-c", script, *arguments],
        capture_output=True,
        text=True,
        timeout=TIMEOUT_S,
        check=False,
        env=env,
    )
