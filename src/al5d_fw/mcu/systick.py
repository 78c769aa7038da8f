"""SysTick of the Cortex-M3 as FreeRTOS 7.6.0 sets it (UM10360 ch. 23, ARMv7-M B3.3).

FreeRTOS's ARM_CM3 port (``vPortSetupTimerInterrupt``) writes STRELOAD = configCPU_CLOCK_HZ /
configTICK_RATE_HZ - 1 = 99 999 and STCTRL = CLKSOURCE | TICKINT | ENABLE = 7: a tick every
100 000 CPU cycles. This is a thin register model; the kernel owns the tick interrupt.

Counting (UM10360 23.4): the counter decrements once per CPU cycle; on reaching 0 it sets
COUNTFLAG (and requests the interrupt, TICKINT), and on the next cycle reloads STRELOAD.
Enabled at cycle e with STCURR = v, the ticks (counts to 0) fall at e + v + k x (LOAD + 1)
(k >= 0) for v > 0, and at e + (k + 1) x (LOAD + 1) for v = 0 (the first cycle loads LOAD).
Reset values (UM10360 23.5): STCTRL 0x4 (CLKSOURCE = CPU clock), STRELOAD 0, STCURR 0,
STCALIB 0x000F423F (10 ms at 100 MHz, as UM10360 Table 23.5.4 gives it).
"""

from __future__ import annotations

from al5d_fw.clock import Clock
from al5d_fw.mcu.clocking import CYCLES_PER_MS, UnsupportedConfigurationError

CTRL_ENABLE = 1 << 0
CTRL_TICKINT = 1 << 1
CTRL_CLKSOURCE = 1 << 2
CTRL_COUNTFLAG = 1 << 16
_CTRL_BITS = CTRL_ENABLE | CTRL_TICKINT | CTRL_CLKSOURCE
_LOAD_MASK = 0x00FF_FFFF
STCALIB_RESET = 0x000F_423F

FREERTOS_LOAD = CYCLES_PER_MS - 1
"""configCPU_CLOCK_HZ / configTICK_RATE_HZ - 1 (100 MHz, 1 kHz)."""
FREERTOS_CTRL = CTRL_CLKSOURCE | CTRL_TICKINT | CTRL_ENABLE


class SysTick:
    """STCTRL / STRELOAD / STCURR / STCALIB; STCURR and COUNTFLAG computed from the clock."""

    def __init__(self, clock: Clock) -> None:
        self._clock = clock
        self._init_registers()

    def _init_registers(self) -> None:
        self._ctrl = CTRL_CLKSOURCE
        self._load = 0
        self._anchor = self._clock.now
        self._start_value = 0
        self._flag_since = self._clock.now
        self._flag = False

    # ------------------------------------------------------------ arithmetic

    def _enabled(self) -> bool:
        return bool(self._ctrl & CTRL_ENABLE)

    def _first_tick(self) -> int:
        """Cycle of the first count to 0 after the anchor."""
        return self._anchor + (self._start_value or self._load + 1)

    def _value_at(self, cycle: int) -> int:
        elapsed = cycle - self._anchor
        if not self._enabled() or elapsed == 0:
            return self._start_value
        first = self._first_tick()
        if cycle < first:
            return self._start_value - elapsed if self._start_value else self._load + 1 - elapsed
        position = (cycle - first) % (self._load + 1)
        return 0 if position == 0 else self._load + 1 - position

    def next_tick(self, after: int | None = None) -> int | None:
        """Cycle of the first count to 0 strictly after ``after`` (default now); None when
        disabled or STRELOAD is 0 (a reload of 0 never ticks)."""
        cycle = self._clock.now if after is None else after
        if not self._enabled() or self._load == 0:
            return None
        first = self._first_tick()
        if cycle < first:
            return first
        period = self._load + 1
        return first + ((cycle - first) // period + 1) * period

    def tick_period(self) -> int | None:
        """CPU cycles between ticks (STRELOAD + 1), None when disabled."""
        return self._load + 1 if self._enabled() and self._load else None

    def _settle(self) -> None:
        """Re-anchor at now, folding the ticks since the last COUNTFLAG clear into the flag."""
        now = self._clock.now
        tick = self.next_tick(self._flag_since)
        self._flag = self._flag or (tick is not None and tick <= now)
        self._start_value = self._value_at(now)
        self._anchor = now
        self._flag_since = now

    # ------------------------------------------------------------ registers

    def write_ctrl(self, value: int) -> None:
        """STCTRL (UM10360 23.5.1): ENABLE, TICKINT, CLKSOURCE (only the CPU clock)."""
        if value & CTRL_ENABLE and not value & CTRL_CLKSOURCE:
            raise UnsupportedConfigurationError("SysTick from the external STCLK pin")
        self._settle()
        self._ctrl = value & _CTRL_BITS

    def read_ctrl(self) -> int:
        """STCTRL; COUNTFLAG (bit 16) is 1 if a count to 0 happened since the last read."""
        self._settle()
        flag, self._flag = self._flag, False
        return self._ctrl | (CTRL_COUNTFLAG if flag else 0)

    def write_load(self, value: int) -> None:
        """STRELOAD (UM10360 23.5.2): 24-bit reload, used at the next reload."""
        self._settle()
        self._load = value & _LOAD_MASK

    def read_load(self) -> int:
        """STRELOAD."""
        return self._load

    def write_val(self, value: int) -> None:
        """STCURR (UM10360 23.5.3): any write clears it and COUNTFLAG."""
        self._settle()
        self._start_value = 0
        self._flag = False

    def read_val(self) -> int:
        """STCURR now, computed from the clock."""
        return self._value_at(self._clock.now)

    def read_calib(self) -> int:
        """STCALIB (UM10360 23.5.4)."""
        return STCALIB_RESET

    def reset(self) -> None:
        """System reset: STCTRL 0x4, STRELOAD 0, STCURR 0."""
        self._init_registers()
