"""SysTick as FreeRTOS 7.6.0 programs it: period, phase, STCURR and COUNTFLAG from the clock."""

from __future__ import annotations

import pytest

from al5d_fw.clock import Clock
from al5d_fw.mcu import SysTick, UnsupportedConfigurationError
from al5d_fw.mcu.systick import CTRL_COUNTFLAG, FREERTOS_CTRL, FREERTOS_LOAD

ENABLE_AT = 777


@pytest.fixture
def clock() -> Clock:
    return Clock()


@pytest.fixture
def systick(clock: Clock) -> SysTick:
    timer = SysTick(clock)
    clock.run(ENABLE_AT)
    timer.write_load(FREERTOS_LOAD)
    timer.write_ctrl(FREERTOS_CTRL)
    return timer


def test_freertos_setup_ticks_every_100000_cycles(systick: SysTick) -> None:
    assert FREERTOS_LOAD == 99_999
    assert systick.tick_period() == 100_000
    assert systick.next_tick() == ENABLE_AT + 100_000
    assert systick.next_tick(ENABLE_AT + 100_000) == ENABLE_AT + 200_000
    assert systick.next_tick(ENABLE_AT + 12_345_678) == ENABLE_AT + 12_400_000


@pytest.mark.parametrize(
    ("offset", "value"),
    [(0, 0), (1, 99_999), (2, 99_998), (99_999, 1), (100_000, 0), (100_001, 99_999)],
)
def test_current_value_counts_down_from_the_clock(
    systick: SysTick, clock: Clock, offset: int, value: int
) -> None:
    clock.run(ENABLE_AT + offset)
    assert systick.read_val() == value


def test_countflag_is_set_by_a_tick_and_cleared_by_the_read(systick: SysTick, clock: Clock) -> None:
    clock.run(ENABLE_AT + 99_999)
    assert not systick.read_ctrl() & CTRL_COUNTFLAG
    clock.run(ENABLE_AT + 100_000)
    assert systick.read_ctrl() == FREERTOS_CTRL | CTRL_COUNTFLAG
    assert systick.read_ctrl() == FREERTOS_CTRL


def test_disable_freezes_and_enable_resumes(systick: SysTick, clock: Clock) -> None:
    clock.run(ENABLE_AT + 40_000)
    systick.write_ctrl(0x4)
    clock.run(ENABLE_AT + 90_000)
    assert systick.read_val() == 60_000
    assert systick.next_tick() is None
    systick.write_ctrl(FREERTOS_CTRL)
    assert systick.next_tick() == ENABLE_AT + 150_000


def test_writing_val_clears_it(systick: SysTick, clock: Clock) -> None:
    clock.run(ENABLE_AT + 30_000)
    systick.write_val(123)
    assert systick.read_val() == 0
    assert systick.next_tick() == ENABLE_AT + 130_000


def test_reset_values_and_external_clock_refused(clock: Clock) -> None:
    timer = SysTick(clock)
    assert (timer.read_ctrl(), timer.read_load(), timer.read_val()) == (0x4, 0, 0)
    assert timer.read_calib() == 0x000F_423F
    with pytest.raises(UnsupportedConfigurationError):
        timer.write_ctrl(0x1)
