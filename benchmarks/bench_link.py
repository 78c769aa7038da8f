"""Speed of ``al5d-fw serve`` in paced mode (speed 1.0) over a real pty, pyserial client.

Run: ``.venv/bin/python -m pytest benchmarks/bench_link.py --benchmark-only -s``.

- Round trip X command -> ANGLES reply. The real board needs the bytes' time on the wire
  (request and reply at 57 565.8 baud, 10 bits a byte) plus about 0.13 ms of computation
  (inverse kinematics 105 us + angles -> PWM 28 us, Table 4); the excess over that is the
  emulator's own delay (pty, threads, Python), target within 2 ms. Printed, and kept in the
  benchmark's ``extra_info``.
- Sustained traffic: one second of host bytes back to back at line rate (SPEED packets with
  a QFREEHEAP every tenth); every byte must reach the UART without RX overrun and every
  FREEHEAP must come back (the test fails otherwise); wall time and worst lag are printed.

Both run three times: without the view page (``serve``), with ``serve --view`` and a reader
thread on its event stream (``/events``, what the page's EventSource reads), and with the
page open in a real headless Chromium (``/usr/bin/chromium``, driven by Selenium; the
benchmark fails if it is missing). The X commands alternate 250 / 200 mm, so the arm moves
throughout and the view publishes at its full rate; the updates the reader thread received
per second are printed too.
"""

from __future__ import annotations

import contextlib
import http.client
import shutil
import socket
import statistics
import sys
import tempfile
import threading
import time
from collections.abc import Iterator
from typing import Any

import pytest
import serial

from al5d_fw.board import Board, ms
from al5d_fw.link import ServeOptions, Server
from al5d_fw.mcu.uart import DIVISORS_57600, FRAME_BITS
from al5d_fw.protocol import Command, Coordinate, MessageId, PacketReceiver, Speed, frame

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="the pty is POSIX")

BAUD = float(DIVISORS_57600.rate())
COMPUTE_S = 133e-6
"""The board's computation for an X command (Table 4: 105 + 28 us)."""
ROUNDS = 40
PAGES = ("none", "stream", "browser")
"""No page, a reader thread on the event stream, the page in headless Chromium."""
CHROMIUM, CHROMEDRIVER = "/usr/bin/chromium", "/usr/bin/chromedriver"
BROWSER_FLAGS = (
    "--headless=new",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-dev-shm-usage",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
)


class StreamReader:
    """A thread reading the view's event stream; ``times``: when each message came."""

    def __init__(self, url: str) -> None:
        host, port = url.removeprefix("http://").rstrip("/").rsplit(":", 1)
        self.times: list[float] = []
        self._connection = http.client.HTTPConnection(host, int(port), timeout=30)
        self._connection.request("GET", "/events")
        self._socket = self._connection.sock
        self._response = self._connection.getresponse()
        self._thread = threading.Thread(target=self._read, daemon=True)
        self._thread.start()

    def _read(self) -> None:
        with contextlib.suppress(OSError, ValueError):
            for line in self._response:
                if line.startswith(b"data: "):
                    self.times.append(time.perf_counter())

    def rate(self, start: float, stop: float) -> float:
        """Messages per second between ``start`` and ``stop`` (perf_counter seconds)."""
        count = sum(1 for when in self.times if start <= when < stop)
        return count / max(stop - start, 1e-9)

    def close(self) -> None:
        """Hang up (the reader thread ends at once)."""
        with contextlib.suppress(OSError):
            self._socket.shutdown(socket.SHUT_RDWR)
        self._thread.join(5)
        self._connection.close()


@contextlib.contextmanager
def _page(kind: str, server: Server) -> Iterator[StreamReader | None]:
    """The page attached to ``server`` while the block runs (``kind`` one of PAGES)."""
    if kind == "none":
        yield None
        return
    assert server.view_url is not None
    if kind == "stream":
        reader = StreamReader(server.view_url)
        try:
            yield reader
        finally:
            reader.close()
        return
    from selenium import webdriver
    from selenium.webdriver.chrome.options import Options
    from selenium.webdriver.chrome.service import Service

    if shutil.which(CHROMIUM) is None or shutil.which(CHROMEDRIVER) is None:
        pytest.fail(f"the browser variant needs {CHROMIUM} and {CHROMEDRIVER}", pytrace=False)
    options = Options()
    options.binary_location = CHROMIUM
    for flag in BROWSER_FLAGS:
        options.add_argument(flag)
    with tempfile.TemporaryDirectory() as profile:
        options.add_argument(f"--user-data-dir={profile}")
        driver = webdriver.Chrome(options=options, service=Service(CHROMEDRIVER))
        try:
            driver.get(server.view_url)
            deadline = time.monotonic() + 10
            while driver.find_element("id", "connection").get_attribute("data-state") != "live":
                assert time.monotonic() < deadline, "the page did not go live"
                time.sleep(0.05)
            yield None
        finally:
            driver.quit()


def _options(page: str) -> ServeOptions:
    return ServeOptions(pty=True, view=None if page == "none" else ("127.0.0.1", 0))


def _page_text(page: str, reader: StreamReader | None, start: float, stop: float) -> str:
    if reader is not None:
        return f"page: event stream reader ({reader.rate(start, stop):.1f} updates/s)"
    return "page: headless Chromium" if page == "browser" else "no page"


def _wire_seconds(count: int) -> float:
    return count * FRAME_BITS / BAUD


def _exchanges() -> list[tuple[bytes, bytes]]:
    """X 250 / X 200 after PWMON and the ANGLES frames a headless board answers."""
    board = Board()
    board.send_message(Command(MessageId.PWMON))
    assert board.run_until_idle(ms(3_000))
    out = []
    for value in (250, 200):
        before = len(board.tx_bytes)
        board.send_message(Coordinate(MessageId.X, value))
        assert board.run_until_idle(ms(3_000))
        out.append((frame(Coordinate(MessageId.X, value)), bytes(board.tx_bytes[before:])))
    return out


def _read(port: serial.Serial, count: int) -> bytes:
    data = bytearray()
    deadline = time.monotonic() + 10
    while len(data) < count and time.monotonic() < deadline:
        data += port.read(count - len(data))
    return bytes(data)


def _power_on(port: serial.Serial) -> None:
    port.write(frame(Command(MessageId.PWMON)))
    receiver, deadline = PacketReceiver(), time.monotonic() + 10
    while time.monotonic() < deadline:
        for byte in port.read(port.in_waiting or 1):
            decoded = receiver.feed(byte)
            if decoded is not None and getattr(decoded, "id", None) is MessageId.ANGLES:
                return
    raise AssertionError("no reply to PWMON")


@pytest.mark.parametrize("page", PAGES)
def test_round_trip_x_to_angles(benchmark: Any, page: str) -> None:
    exchanges = _exchanges()
    wires = [_wire_seconds(len(request) + len(reply)) + COMPUTE_S for request, reply in exchanges]
    times: list[float] = []
    excess: list[float] = []
    with (
        Server(_options(page), log=lambda text: None) as server,
        _page(page, server) as reader,
    ):
        assert server.pty_path is not None
        time.sleep(0.1)  # the power-on replies are over
        with serial.Serial(server.pty_path, 57600, timeout=0.5) as port:
            _power_on(port)
            started = time.perf_counter()

            def round_trip() -> None:
                request, reply = exchanges[len(times) % 2]
                started = time.perf_counter()
                port.write(request)
                got = _read(port, len(reply))
                times.append(time.perf_counter() - started)
                excess.append(times[-1] - wires[(len(times) - 1) % 2])
                assert got == reply

            benchmark.pedantic(round_trip, rounds=ROUNDS, iterations=1, warmup_rounds=2)
            attached = _page_text(page, reader, started, time.perf_counter())
        lag = server.stats().lag
    median, median_excess = statistics.median(times), statistics.median(excess)
    benchmark.extra_info.update(
        page=attached,
        wire_plus_compute_ms=[round(wire * 1000, 3) for wire in wires],
        median_ms=round(median * 1000, 3),
        median_excess_ms=round(median_excess * 1000, 3),
        worst_excess_ms=round(max(excess) * 1000, 3),
        worst_lag_ms=round(lag.worst * 1000, 3),
    )
    print(
        f"\nX -> ANGLES over a pty at speed 1, {attached}, {len(times)} round trips: median "
        f"{median * 1000:.3f} ms; wire + compute {wires[0] * 1000:.3f} / {wires[1] * 1000:.3f} "
        f"ms; excess median {median_excess * 1000:.3f} ms, worst {max(excess) * 1000:.3f} ms "
        f"(target < 2 ms); worst lag {lag.worst * 1000:.2f} ms"
    )


@pytest.mark.parametrize("page", PAGES)
def test_sustained_line_rate_without_drops(benchmark: Any, page: str) -> None:
    unit = b"".join(frame(Speed(30 + i)) for i in range(10)) + frame(Command(MessageId.QFREEHEAP))
    data = unit * round(BAUD / FRAME_BITS / len(unit))  # one second of line time
    requests = data.count(frame(Command(MessageId.QFREEHEAP)))
    results: dict[str, Any] = {}
    with (
        Server(_options(page), log=lambda text: None) as server,
        _page(page, server) as reader,
    ):
        assert server.pty_path is not None
        time.sleep(0.1)
        with serial.Serial(server.pty_path, 57600, timeout=0.5) as port:
            _power_on(port)

            def burst() -> None:
                before = server.stats()
                started = time.perf_counter()
                port.write(data)
                replies = _count_freeheap(port, requests)
                results.update(
                    wall=time.perf_counter() - started,
                    replies=replies,
                    bytes_in=server.stats().bytes_in - before.bytes_in,
                    page=_page_text(page, reader, started, time.perf_counter()),
                )

            benchmark.pedantic(burst, rounds=1, iterations=1)
        stats = server.stats()
    assert results["replies"] == requests
    assert results["bytes_in"] == len(data)
    assert stats.overruns == 0
    line = _wire_seconds(len(data))
    benchmark.extra_info.update(
        page=results["page"],
        bytes=len(data),
        line_s=round(line, 3),
        wall_s=round(results["wall"], 3),
    )
    print(
        f"\n{results['page']}: {len(data)} bytes at line rate ({line:.3f} s of line time): "
        f"all {requests} replies in {results['wall']:.3f} s of wall time, 0 overruns, worst lag "
        f"{stats.lag.worst * 1000:.2f} ms"
    )


def _count_freeheap(port: serial.Serial, expected: int) -> int:
    receiver, count = PacketReceiver(), 0
    deadline = time.monotonic() + 30
    while count < expected and time.monotonic() < deadline:
        for byte in port.read(port.in_waiting or 1):
            decoded = receiver.feed(byte)
            if decoded is not None and getattr(decoded, "id", None) is MessageId.FREEHEAP:
                count += 1
    return count
