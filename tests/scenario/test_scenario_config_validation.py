"""Scenario files with a configuration the firmware cannot run: the constructors' refusal
(issue 15, item 3d) comes out as ``<file>:<line>: <reason>``, at the line of the key it
names (the table's when it names two), and ``al5d-fw run`` prints it on one line."""

from __future__ import annotations

from pathlib import Path

import pytest

from al5d_fw.cli import main
from al5d_fw.scenario import ScenarioError, load_scenario

HEAD = '[scenario]\nname = "t"\nend_after_ms = 10\n'
"""Three lines: a table that follows starts at line 4, its first key at line 5."""


def _error(tmp_path: Path, body: str) -> ScenarioError:
    path = tmp_path / "s.toml"
    path.write_text(HEAD + body, encoding="utf-8")
    with pytest.raises(ScenarioError) as caught:
        load_scenario(path)
    assert str(caught.value).startswith(f"{path}:{caught.value.line}: ")
    return caught.value


@pytest.mark.parametrize(
    ("body", "line", "reason"),
    [
        (
            "[wire]\nspeed_min = 0\n",
            5,
            "WireProfile speed range: speed_min = 0 is outside 1..2147483647",
        ),
        (
            "[wire]\nspeed_max = 100\nspeed_min = -10\n",
            6,
            "WireProfile speed range: speed_min = -10 is outside 1..2147483647",
        ),
        (
            "[wire]\nspeed_min = 50\nspeed_max = 10\n",
            4,
            "WireProfile speed range must be int32 with speed_min <= speed_max, not 50..10",
        ),
        (
            '[wire]\ncrc_byteorder = "big"\nmax_packet_length = 50\n',
            6,
            "WireProfile.max_packet_length = 50 is below 103: the receive buffer must hold "
            "the longest TASKLIST packet, 103 bytes",
        ),
        (
            "[wire]\nmax_commands = 0\n",
            5,
            "WireProfile.max_commands = 0 is below 1: "
            "an INSTR program must be allowed at least 1 command",
        ),
        (
            "[wire.scales]\nlength = 10\nangle = 0\n",
            6,
            "FieldScales.angle = 0 is outside 1..2147483647 (wire units per degree)",
        ),
        (
            "[board]\nled_period = 0\n",
            5,
            "FirmwareConfig.led_period = 0 is below 1: "
            "LEDTask's wake-up period in ticks must be 1..4294967295",
        ),
        (
            "[board]\nstart_speed = 40\nspeed_timer_period = -20\n",
            6,
            "FirmwareConfig.speed_timer_period = -20 is below 1",
        ),
        ("[board]\npause_poll = 0\n", 5, "FirmwareConfig.pause_poll = 0 is below 1"),
        (
            "[board]\nserial_queue_length = 0\n",
            5,
            "FirmwareConfig.serial_queue_length = 0 is below 1",
        ),
        (
            "[board]\nstart_speed = 0\n",
            5,
            "FirmwareConfig.start_speed = 0 is below 1: "
            "the start speed in percent must be 1..2147483647",
        ),
        (
            "[board]\nuart_tx_chunk = 17\n",
            5,
            "FirmwareConfig.uart_tx_chunk 17 exceeds the 16-byte TX FIFO",
        ),
        (
            "[board]\nheap_calibration_bytes = -1\n",
            5,
            "FirmwareConfig.heap_calibration_bytes = -1 is below 0",
        ),
    ],
)
def test_the_constructors_refusal_is_a_scenario_error_at_its_key(
    tmp_path: Path, body: str, line: int, reason: str
) -> None:
    error = _error(tmp_path, body)
    assert error.line == line, str(error)
    assert error.reason.startswith(reason), error.reason


def test_the_start_speed_is_still_checked_against_the_profile(tmp_path: Path) -> None:
    error = _error(tmp_path, "[board]\nstart_speed = 101\n")
    assert (error.line, error.reason) == (5, "start_speed 101 is outside 1..100")


def test_good_limits_still_load(tmp_path: Path) -> None:
    path = tmp_path / "s.toml"
    board = "[board]\nstart_speed = 1\nuart_tx_chunk = 16\nheap_calibration_bytes = 0\n"
    wire = "[wire]\nmax_packet_length = 103\nmax_commands = 1\nspeed_min = 1\nspeed_max = 1\n"
    path.write_text(HEAD + board + wire, encoding="utf-8")
    scenario = load_scenario(path)
    assert scenario.profile.max_packet_length == 103 and scenario.config.uart_tx_chunk == 16


def test_al5d_fw_run_reports_it_on_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "s.toml"
    path.write_text(HEAD + "[wire]\nspeed_min = 0\n", encoding="utf-8")
    assert main(["run", str(path), "--quiet"]) == 2
    assert capsys.readouterr().err == (
        f"al5d-fw run: {path}:5: WireProfile speed range: speed_min = 0 is outside "
        "1..2147483647 (percent; the firmware divides by the speed and ramps by it)\n"
    )
