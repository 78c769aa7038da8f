"""Helpers of the view tests: the expected angles from a trace's own pwm lines, an event
stream reader, the page's data attributes, screenshots."""

from __future__ import annotations

import http.client
import json
import os
import shutil
import threading
import time
from pathlib import Path
from typing import Any

from waits import TIMEOUT_S as TIMEOUT_S
from waits import wait_until as wait_until

from al5d_fw.analysis.servo import match_to_joint
from al5d_fw.trace import TraceReader

ROOT = Path(__file__).resolve().parents[2]
GOLDEN = ROOT / "golden"
DOCS_IMAGES = ROOT / "docs" / "images"


class PwmHistory:
    """MR1..MR6 and the output enables of a trace as step functions of the cycle, from its
    ``pwm`` and ``pwm_enable`` lines (independent of al5d_fw.view)."""

    def __init__(self, trace: Path) -> None:
        self.changes: list[tuple[int, int, int]] = []  # (cycle, channel, value); 7 = mask
        with TraceReader(trace) as reader:
            for event in reader:
                if event.kind == "pwm":
                    self.changes.append(
                        (event.cycle, int(event.get("ch")), int(event.get("value")))
                    )
                elif event.kind == "pwm_enable":
                    self.changes.append((event.cycle, 7, int(event.get("mask"), 16)))

    def at(self, cycle: int, inclusive: bool) -> tuple[list[int], int]:
        """MR1..MR6 and the enable mask after the events before ``cycle`` (and at it, when
        ``inclusive``)."""
        values, mask = [0] * 6, 0
        for when, channel, value in self.changes:
            if when > cycle or (when == cycle and not inclusive):
                break
            if channel == 7:
                mask = value
            elif channel >= 1:
                values[channel - 1] = value
        return values, mask

    def angles(self, cycle: int, inclusive: bool) -> tuple[list[float], int]:
        """The joint angles (degrees, q5 mm) of MR1..MR6 at ``cycle`` and the enable mask."""
        values, mask = self.at(cycle, inclusive)
        return [match_to_joint(joint, value) for joint, value in enumerate(values)], mask


ARM_SCRIPT = "return Object.assign({}, document.getElementById('arm').dataset);"


def arm_data(driver: Any) -> dict[str, str]:
    """The arm drawing's data attributes (cycle, q0..q5, driven, enabled), read at once."""
    data: dict[str, str] = driver.execute_script(ARM_SCRIPT)
    return data


def drawn_angles(data: dict[str, str]) -> list[float]:
    """q0..q5 of the drawing's data attributes."""
    return [float(data[f"q{joint}"]) for joint in range(6)]


def packet_rows(driver: Any) -> list[dict[str, str]]:
    """The packet log's rows (newest first): seq, cycle, dir, name, text."""
    rows: list[dict[str, str]] = driver.execute_script(
        "return [...document.querySelectorAll('#packets tr.packet')]"
        ".map((row) => Object.assign({}, row.dataset));"
    )
    return rows


def save_screenshot(driver: Any, tmp_path: Path, name: str) -> Path:
    """A PNG of the page in ``tmp_path``; with AL5D_DOCS_PICTURES=1 also docs/images/."""
    shot = tmp_path / name
    assert driver.save_screenshot(str(shot)), "the screenshot failed"
    if os.environ.get("AL5D_DOCS_PICTURES") == "1":
        DOCS_IMAGES.mkdir(exist_ok=True)
        shutil.copyfile(shot, DOCS_IMAGES / name)
    return shot


class EventStream:
    """A reader thread on a server-sent event stream: the wall time of each message, and
    whether the stream sent ``end`` and closed."""

    def __init__(self, address: tuple[str, int]) -> None:
        self.times: list[float] = []
        self.messages: list[dict[str, Any]] = []
        self.ended = False
        self.closed = threading.Event()
        self._connection = http.client.HTTPConnection(*address, timeout=TIMEOUT_S)
        self._connection.request("GET", "/events")
        self._response = self._connection.getresponse()
        assert self._response.status == 200
        assert self._response.getheader("Content-Type", "").startswith("text/event-stream")
        self._thread = threading.Thread(target=self._read, daemon=True)
        self._thread.start()

    def _read(self) -> None:
        try:
            event = "message"
            for raw in self._response:
                line = raw.decode().rstrip("\n")
                if line.startswith("event: "):
                    event = line[7:]
                elif line.startswith("data: "):
                    if event == "end":
                        self.ended = True
                    else:
                        self.times.append(time.monotonic())
                        self.messages.append(json.loads(line[6:]))
                    event = "message"
        finally:
            self.closed.set()
            self._connection.close()

    def count(self, start: float, stop: float) -> int:
        """Messages that arrived in [start, stop) (monotonic seconds)."""
        return sum(1 for when in list(self.times) if start <= when < stop)
