"""LPC1756 peripherals, one register-level model per block (UM10360).

Each model schedules its hardware events on the board's :class:`~al5d_fw.clock.Clock` (never
advancing it), computes time-dependent registers from ``clock.now`` and reports observable
changes to observers as small frozen dataclasses (the frequent ones, UART bytes, PWM latches
and pin changes, are built only while an observer listens). ``reset()`` on each block is the
system reset (every register back to its documented UM10360 reset value).

- :mod:`~al5d_fw.mcu.pwm`: PWM1, the six servo outputs; its counter arithmetic is
  :mod:`~al5d_fw.mcu.pwm_counter` (shared with the VCD export).
- :mod:`~al5d_fw.mcu.uart`: UART3, the PC link at 57600 baud.
- :mod:`~al5d_fw.mcu.gpio`: GPIO port 1 and the status LED.
- :mod:`~al5d_fw.mcu.systick`: the SysTick registers FreeRTOS programs.
- :mod:`~al5d_fw.mcu.clocking`: CCLK, PCLK and the shared error type.
"""

from al5d_fw.mcu.clocking import CCLK_HZ, PCLK_DIVIDER, PCLK_HZ, UnsupportedConfigurationError
from al5d_fw.mcu.gpio import LED_PIN, LED_PORT, GpioPort, PinLevelChanged
from al5d_fw.mcu.pwm import (
    CHANNELS,
    SERVO_MR0,
    CounterReset,
    CounterStarted,
    CounterStopped,
    MatchValuesTookEffect,
    OutputsEnabledChanged,
    Pwm1,
    PwmEvent,
    PwmModeChanged,
)
from al5d_fw.mcu.systick import SysTick
from al5d_fw.mcu.uart import (
    BAUD_RATE,
    DIVISORS_57600,
    ByteReceived,
    ByteSent,
    Divisors,
    Uart3,
    UartEvent,
    uart_set_divisors,
)

__all__ = [
    "BAUD_RATE",
    "CCLK_HZ",
    "CHANNELS",
    "DIVISORS_57600",
    "LED_PIN",
    "LED_PORT",
    "PCLK_DIVIDER",
    "PCLK_HZ",
    "SERVO_MR0",
    "ByteReceived",
    "ByteSent",
    "CounterReset",
    "CounterStarted",
    "CounterStopped",
    "Divisors",
    "GpioPort",
    "MatchValuesTookEffect",
    "OutputsEnabledChanged",
    "PinLevelChanged",
    "Pwm1",
    "PwmEvent",
    "PwmModeChanged",
    "SysTick",
    "Uart3",
    "UartEvent",
    "UnsupportedConfigurationError",
    "uart_set_divisors",
]
