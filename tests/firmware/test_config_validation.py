"""Firmware and kernel configurations the firmware cannot run are refused at construction
(issue 15, item 3d): periods of 0 ticks, an empty receive queue, a busy-wait that takes no
time, TX chunks outside the FIFO, a start speed below 1 %."""

from __future__ import annotations

import dataclasses
import re

import pytest

from al5d_fw.firmware.common_h import CONFIG_BOUNDS, DEFAULT_CONFIG, FirmwareConfig
from al5d_fw.fixmath.c_int import INT32_MAX
from al5d_fw.mcu.uart import FIFO_DEPTH
from al5d_fw.rtos.config import PORT_MAX_DELAY, FreeRTOSConfig

TICKS = f"1..{PORT_MAX_DELAY}"


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        (
            "speed_timer_period",
            0,
            f"FirmwareConfig.speed_timer_period = 0 is below 1: "
            f"SpeedControlTimer's period in ticks must be {TICKS}",
        ),
        (
            "speed_timer_period",
            -20,
            f"FirmwareConfig.speed_timer_period = -20 is below 1: "
            f"SpeedControlTimer's period in ticks must be {TICKS}",
        ),
        (
            "led_period",
            0,
            f"FirmwareConfig.led_period = 0 is below 1: "
            f"LEDTask's wake-up period in ticks must be {TICKS}",
        ),
        (
            "pause_poll",
            0,
            f"FirmwareConfig.pause_poll = 0 is below 1: "
            f"a paused AutModeTask's polling period in ticks must be {TICKS}",
        ),
        (
            "led_period",
            PORT_MAX_DELAY + 1,
            f"FirmwareConfig.led_period {PORT_MAX_DELAY + 1} exceeds {PORT_MAX_DELAY}: "
            f"LEDTask's wake-up period in ticks must be {TICKS}",
        ),
        (
            "serial_queue_length",
            0,
            "FirmwareConfig.serial_queue_length = 0 is below 1: "
            "the length of xSerialReceive in items must be at least 1",
        ),
        (
            "uart_tx_chunk",
            0,
            "FirmwareConfig.uart_tx_chunk = 0 is below 1: the bytes written per THRE must be 1..16",
        ),
        (
            "uart_tx_chunk",
            17,
            "FirmwareConfig.uart_tx_chunk 17 exceeds the 16-byte TX FIFO: "
            "the bytes written per THRE must be 1..16",
        ),
        (
            "uart_poll_cycles",
            0,
            "FirmwareConfig.uart_poll_cycles = 0 is below 1: "
            "the CPU cost of one busy-wait turn on THRE in cycles must be at least 1",
        ),
        (
            "start_speed",
            0,
            "FirmwareConfig.start_speed = 0 is below 1: "
            "the start speed in percent must be 1..2147483647",
        ),
        (
            "start_speed",
            -10,
            "FirmwareConfig.start_speed = -10 is below 1: "
            "the start speed in percent must be 1..2147483647",
        ),
        (
            "heap_calibration_bytes",
            -1,
            "FirmwareConfig.heap_calibration_bytes = -1 is below 0: "
            "the calibration allocation in bytes must be at least 0",
        ),
        (
            "ik_cycles",
            -1,
            "FirmwareConfig.ik_cycles = -1 is below 0: a CPU cost in cycles must be at least 0",
        ),
    ],
)
def test_values_the_firmware_cannot_run_are_refused(field: str, value: int, message: str) -> None:
    with pytest.raises(ValueError, match=f"^{re.escape(message)}$"):
        FirmwareConfig(**{field: value})  # type: ignore[arg-type]


def test_dataclasses_replace_is_checked_too() -> None:
    with pytest.raises(ValueError, match=r"FirmwareConfig\.pause_poll = 0 is below 1"):
        dataclasses.replace(DEFAULT_CONFIG, pause_poll=0)


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("speed_timer_period", 1),
        ("led_period", PORT_MAX_DELAY),
        ("pause_poll", 1),
        ("serial_queue_length", 1),
        ("uart_tx_chunk", 1),
        ("uart_tx_chunk", FIFO_DEPTH),
        ("uart_poll_cycles", 1),
        ("start_speed", 1),
        ("start_speed", INT32_MAX),
        ("heap_calibration_bytes", 0),
        ("ik_cycles", 0),
        ("fk_cycles", 0),
        ("angles_to_pwm_cycles", 0),
    ],
)
def test_the_limits_themselves_are_accepted(field: str, value: int) -> None:
    assert getattr(FirmwareConfig(**{field: value}), field) == value  # type: ignore[arg-type]


def test_every_integer_field_has_bounds_and_the_defaults_lie_within() -> None:
    integers = {
        field.name
        for field in dataclasses.fields(FirmwareConfig)
        if isinstance(getattr(DEFAULT_CONFIG, field.name), int)
    }
    assert set(CONFIG_BOUNDS) == integers
    FirmwareConfig()


@pytest.mark.parametrize("value", [20.0, True, "20"])
def test_a_non_int_is_a_type_error(value: object) -> None:
    with pytest.raises(TypeError, match=r"FirmwareConfig\.led_period must be an int, not "):
        FirmwareConfig(led_period=value)  # type: ignore[arg-type]


def test_the_kernel_must_be_a_freertos_config() -> None:
    with pytest.raises(
        TypeError, match=r"FirmwareConfig\.kernel must be a FreeRTOSConfig, not dict"
    ):
        FirmwareConfig(kernel={})  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"tick_rate_hz": 0}, "tick_rate_hz must be positive, not 0 Hz"),
        ({"cpu_clock_hz": -1}, "cpu_clock_hz must be positive, not -1 Hz"),
        (
            {"cpu_clock_hz": 500},
            "cpu_clock_hz 500 is below tick_rate_hz 1000: cycles_per_tick must be at least 1",
        ),
        (
            {"tick_rate_hz": 3000},
            "cpu_clock_hz 100000000 must be a whole multiple of tick_rate_hz 3000",
        ),
        (
            {"timer_task_priority": 10},
            "timer_task_priority must be 0..9 (below max_priorities), not 10",
        ),
        ({"max_task_name_len": 0}, "max_task_name_len must be at least 1, not 0"),
    ],
)
def test_kernel_configurations_name_the_field_and_the_value(
    kwargs: dict[str, int], message: str
) -> None:
    with pytest.raises(ValueError, match=f"^{re.escape(message)}$"):
        FreeRTOSConfig(**kwargs)  # type: ignore[arg-type]


def test_one_cycle_per_tick_is_enough() -> None:
    assert FreeRTOSConfig(cpu_clock_hz=1000, tick_rate_hz=1000).cycles_per_tick == 1
