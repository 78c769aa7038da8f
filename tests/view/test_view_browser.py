"""The view page in a real browser (headless Chromium): ``serve --view`` follows the board's
PWM outputs, ``al5d-fw view TRACE`` plays, pauses and seeks.

The expected angles come from the session's own ``--trace`` (its pwm lines, read by
tests/view/view_helpers.PwmHistory), never from the page: the page's numbers must agree with
them within 1 degree (1 mm for the gripper) at the virtual time the page says it shows.
"""

from __future__ import annotations

import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import pytest
from view_helpers import (
    GOLDEN,
    TIMEOUT_S,
    PwmHistory,
    arm_data,
    drawn_angles,
    packet_rows,
    save_screenshot,
    wait_until,
)
from waits import reaped

from al5d_fw.host.client import Client
from al5d_fw.link import ServeOptions, Server
from al5d_fw.trace.format import fields_text

SPEED = 2.0
"""Virtual seconds per wall second of the live session."""
MOVE_S = 1.0 / SPEED
"""Wall seconds the host leaves each move (0.35 to 0.8 s of virtual time at 30 %)."""
TOLERANCE = 1.0
"""Degrees (q5: mm) between the drawing and the PWM outputs."""
ALL_DRIVEN = "111111"


def _connection(driver: Any) -> str:
    state: str = driver.find_element("id", "connection").get_attribute("data-state")
    return state


def _fields(message: object) -> str:
    """A reply's fields as the trace (and the page's packet log) writes them."""
    items = [(name, str(value)) for name, value in vars(message).items() if name != "id"]
    return fields_text(tuple(items)).strip()


def test_live_view_draws_the_pwm_outputs(browser: Any, tmp_path: Path) -> None:
    trace = tmp_path / "live.trace"
    options = ServeOptions(
        pty=False, tcp=("127.0.0.1", 0), view=("127.0.0.1", 0), speed=SPEED, trace=trace
    )
    replies: dict[str, object] = {}
    with Server(options, log=lambda text: None) as server:
        assert server.tcp_address is not None and server.view_url is not None
        browser.get(server.view_url)
        wait_until(lambda: _connection(browser) == "live", "the page to go live")

        def host() -> None:
            with Client(f"socket://127.0.0.1:{server.tcp_address[1]}", timeout=10) as arm:
                assert arm.power_on().ok
                replies["x"] = arm.x(250).angles
                time.sleep(MOVE_S)
                replies["z"] = arm.z(150).angles
                time.sleep(MOVE_S)
                assert arm.grip(30).ok
                time.sleep(MOVE_S)
                replies["q0"] = arm.joint(0, 30).pose
                time.sleep(MOVE_S)

        client = threading.Thread(target=host)
        client.start()
        samples: list[dict[str, str]] = []
        while client.is_alive():
            samples.append(arm_data(browser))
            time.sleep(0.04)
        client.join()
        final = arm_data(browser)
        wait_until(
            lambda: any(
                row["name"] == "XYZABG" and row["text"] == _fields(replies["q0"])
                for row in packet_rows(browser)
            ),
            "the last reply in the packet log",
        )
        rows = packet_rows(browser)
        tasks = browser.execute_script(
            "return [...document.querySelectorAll('#tasks tr')].map((r) => [r.dataset.task,"
            " r.dataset.state]);"
        )
        mode = browser.find_element("id", "mode").get_attribute("data-mode")
        led = browser.find_element("id", "led").get_attribute("data-level")
        save_screenshot(browser, tmp_path, "live-view.png")
    history = PwmHistory(trace)
    moving = [sample for sample in samples if sample["driven"] == ALL_DRIVEN]
    poses = {tuple(drawn_angles(sample)) for sample in moving}
    assert len(poses) >= 10, "the drawing did not follow the moves"
    for sample in [*moving, final]:
        expected, mask = history.angles(int(sample["cycle"]), inclusive=False)
        assert mask == 0x7E
        drawn = drawn_angles(sample)
        worst = max(abs(a - b) for a, b in zip(drawn, expected, strict=True))
        assert worst <= TOLERANCE, (sample, expected)
    assert drawn_angles(final)[0] == pytest.approx(30, abs=0.5)  # Q0 30 arrived
    assert drawn_angles(final)[5] == pytest.approx(30, abs=0.5)  # GRIP 30 arrived
    for key, name in (("x", "ANGLES"), ("z", "ANGLES"), ("q0", "XYZABG")):
        assert any(
            row["dir"] == "tx" and row["name"] == name and row["text"] == _fields(replies[key])
            for row in rows
        ), (key, rows)
    assert any(row["dir"] == "rx" and row["name"] == "GRIP" for row in rows)
    assert {name for name, _ in tasks} == {"LEDB", "SCOM", "MAIN", "AUTO", "IDLE", "Tmr Svc"}
    assert {state for _, state in tasks} <= {"running", "ready", "blocked", "suspended"}
    assert (mode, led) == ("ANGLES", "1")


def _seek(driver: Any, milliseconds: int) -> None:
    driver.execute_script(
        "const seek = document.getElementById('seek'); seek.value = arguments[0];"
        "seek.dispatchEvent(new Event('input'));",
        str(milliseconds),
    )


def _cycle(driver: Any) -> int:
    return int(arm_data(driver)["cycle"] or -1)


def test_view_plays_pauses_and_seeks_a_trace(browser: Any, tmp_path: Path) -> None:
    trace = GOLDEN / "pick_and_place.trace"
    command = [sys.executable, "-m", "al5d_fw", "view", str(trace), "--view", "127.0.0.1:0"]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    with reaped(process):
        assert process.stdout is not None
        line = process.stdout.readline().strip()
        assert line.startswith("view http://127.0.0.1:"), line
        browser.get(line.split()[1])
        wait_until(lambda: _cycle(browser) == 0, "the first frame")
        assert browser.find_element("id", "tasks-note").is_displayed()

        browser.find_element("id", "play").click()
        wait_until(lambda: _cycle(browser) >= 40_000_000, "the player to play")
        browser.find_element("id", "play").click()
        paused = _cycle(browser)
        time.sleep(0.3)
        assert _cycle(browser) == paused, "the player goes on while paused"
        assert browser.find_element("id", "play").get_attribute("data-playing") == "0"

        history = PwmHistory(trace)
        for milliseconds in (12_340, 5_000, 20_000):
            _seek(browser, milliseconds)
            cycle = milliseconds * 100_000
            wait_until(lambda cycle=cycle: _cycle(browser) == cycle, f"a seek to {cycle}")
            expected, mask = history.angles(cycle, inclusive=True)
            assert mask == 0x7E
            assert drawn_angles(arm_data(browser)) == pytest.approx(expected, abs=1e-9)
            clock = browser.find_element("id", "clock")
            assert clock.text == f"{milliseconds / 1000:.3f} s"
            assert clock.get_attribute("data-cycle") == str(cycle)
        assert browser.find_element("id", "mode").get_attribute("data-mode") == "AUTO"
        rows = packet_rows(browser)
        assert rows[0]["name"] == "INSTR" and "commands=25" in rows[0]["text"]
        save_screenshot(browser, tmp_path, "live-view-trace.png")
        process.send_signal(signal.SIGINT)
        _, err = process.communicate(timeout=TIMEOUT_S)
    assert process.returncode == 0, err
    assert "Traceback" not in err and "Ctrl-C stops" in err
