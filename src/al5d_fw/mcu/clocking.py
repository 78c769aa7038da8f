"""Clock tree figures shared by the peripheral models (UM10360 4.7.3, PCLKSEL0/1).

The core runs at CCLK = 100 MHz; one virtual-clock unit is one CPU cycle. PCLKSEL0 and
PCLKSEL1 reset to 0, which selects PCLK = CCLK / 4 for every peripheral (PCLK_PWM1 in
PCLKSEL0[13:12], PCLK_UART3 in PCLKSEL1[19:18]); NXP's CMSIS system_LPC17xx.c writes them as
PCLKSEL0_Val = PCLKSEL1_Val = 0 (with CCLKCFG 3 for 100 MHz), and the thesis's 25 MHz PWM
counter confirms it. PCLKSEL is not modelled: the divider is this one constant.
"""

from __future__ import annotations

from al5d_fw.errors import Al5dError

CCLK_HZ = 100_000_000
"""CPU clock (Hz): the virtual clock counts these cycles."""

CYCLES_PER_MS = CCLK_HZ // 1_000
"""CPU cycles per millisecond (100 000): also one FreeRTOS tick (configTICK_RATE_HZ 1000),
the unit of every ``*_ms`` value and of the trace's tick column. The one statement of it."""

PCLK_DIVIDER = 4
"""CPU cycles per peripheral clock (PCLKSEL = 00: CCLK / 4)."""

PCLK_HZ = CCLK_HZ // PCLK_DIVIDER
"""Peripheral clock of PWM1 and UART3 (Hz): 25 MHz."""

U32_MASK = 0xFFFF_FFFF
"""A 32-bit register's bits."""


class UnsupportedConfigurationError(Al5dError, ValueError):
    """A register setting whose hardware behaviour the model does not emulate."""
