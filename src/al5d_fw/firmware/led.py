"""LED.c: the status LED on P1.18 and LEDTask (thesis 6.8, Table 6).

LEDTask ("LEDB", priority 1) wakes every ``led_period`` ticks (250 ms), reads the LED state
under the mutex and drives the pin: off, on, or toggled while blinking (REFERENCE.md 9
DECISION). A state change therefore shows on the pin at the task's next wake-up.
"""

from __future__ import annotations

from al5d_fw.firmware.common import LedState
from al5d_fw.firmware.common_h import Firmware
from al5d_fw.mcu import LED_PIN
from al5d_fw.rtos.calls import TaskBody
from al5d_fw.rtos.config import PORT_MAX_DELAY

LED_BIT = 1 << LED_PIN
"""The LED's bit in the FIO1 registers."""


def LED_Init(fw: Firmware) -> None:  # noqa: N802
    """P1.18 as an output, driven low (LED off)."""
    gpio = fw.hw.gpio
    gpio.write_fiodir(gpio.read_fiodir() | LED_BIT)
    gpio.write_fioclr(LED_BIT)


def LEDTask(fw: Firmware) -> TaskBody:  # noqa: N802
    """The LED task: show ``g.led`` every ``led_period`` ticks, toggling while blinking."""
    gpio = fw.hw.gpio
    while True:
        yield fw.xMutex.take(PORT_MAX_DELAY)
        state = fw.g.led
        yield fw.xMutex.give()
        lit = gpio.read_fioset() & LED_BIT
        if state is LedState.ON or (state is LedState.BLINK and not lit):
            gpio.write_fioset(LED_BIT)
        else:
            gpio.write_fioclr(LED_BIT)
        yield fw.kernel.delay(fw.config.led_period)
