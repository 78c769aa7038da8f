"""GPIO port 1 and the LED on P1.18: FIO registers, one report per level change (UM10360 ch. 9)."""

from __future__ import annotations

import pytest

from al5d_fw.clock import Clock
from al5d_fw.mcu import LED_PIN, GpioPort, PinLevelChanged

LED = 1 << LED_PIN


@pytest.fixture
def clock() -> Clock:
    return Clock()


@pytest.fixture
def events() -> list[PinLevelChanged]:
    return []


@pytest.fixture
def port(clock: Clock, events: list[PinLevelChanged]) -> GpioPort:
    gpio = GpioPort(clock)
    gpio.add_observer(events.append)
    return gpio


def levels(events: list[PinLevelChanged]) -> list[tuple[int, bool]]:
    return [(e.cycle, e.level) for e in events]


def test_led_changes_are_reported_once_each(
    port: GpioPort, clock: Clock, events: list[PinLevelChanged]
) -> None:
    port.write_fiodir(LED)
    clock.run(10)
    port.write_fioset(LED)
    port.write_fioset(LED)
    clock.run(20)
    port.write_fioclr(LED)
    port.write_fioclr(LED)
    clock.run(30)
    port.write_fiopin(LED)
    assert levels(events) == [(10, True), (20, False), (30, True)]
    assert events[0] == PinLevelChanged(10, 1, LED_PIN, True)


def test_an_input_pin_does_not_light_the_led_and_reads_pulled_up(
    port: GpioPort, clock: Clock, events: list[PinLevelChanged]
) -> None:
    port.write_fioset(LED)
    assert events == []
    assert port.read_fiopin() & LED
    assert port.read_fioset() & LED
    clock.run(5)
    port.write_fiodir(LED)
    port.write_fiodir(0)
    assert levels(events) == [(5, True), (5, False)]


def test_other_pins_are_not_reported(port: GpioPort, events: list[PinLevelChanged]) -> None:
    port.write_fiodir(0xFFFF_FFFF)
    port.write_fioset(~LED & 0xFFFF_FFFF)
    assert events == []
    assert port.read_fiopin() == ~LED & 0xFFFF_FFFF


def test_mask_blocks_writes_and_reads(port: GpioPort, events: list[PinLevelChanged]) -> None:
    port.write_fiodir(LED)
    port.write_fiomask(LED)
    port.write_fioset(LED)
    port.write_fiopin(0xFFFF_FFFF)
    assert events == []
    assert not port.read_fiopin() & LED
    port.write_fiomask(0)
    port.write_fiopin(LED)
    assert port.level(LED_PIN)


def test_reset_darkens_the_led(port: GpioPort, clock: Clock, events: list[PinLevelChanged]) -> None:
    port.write_fiodir(LED)
    port.write_fioset(LED)
    clock.run(99)
    port.reset()
    assert levels(events) == [(0, True), (99, False)]
    assert (port.read_fiodir(), port.read_fiomask(), port.read_fioset()) == (0, 0, 0)
