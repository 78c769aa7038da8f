"""UART3 of the LPC1756: divisors, 16-byte FIFOs, RX interrupt, shift timing (UM10360 ch. 14).

Baud rate (UM10360 14.4.12, eq. in "UARTn Fractional Divider Register"):
rate = PCLK / (16 x (256 x DLM + DLL) x (1 + DivAddVal / MulVal)). The firmware's 57600 baud
from PCLK = 25 MHz, chosen as NXP's CMSIS driver does (:func:`uart_set_divisors`, a port of
``uart_set_divisors`` in lpc17xx_uart.c), is DLL = 19, DLM = 0, DivAddVal = 3, MulVal = 7:
rate = 1 093 750 / 19 = 57 565.789... baud, error -0.0594 % against 57600 (the driver's own
integer check reports 57565 baud, 0 %). One bit is 12 160 / 7 = 1737.142857... CPU cycles.

Timing is exact rational arithmetic: a frame is 10 bit times (8N1: start, 8 data, stop) of
``bit_num / bit_den`` CPU cycles each (bit_num = 64 x DL x (MulVal + DivAddVal),
bit_den = MulVal). Bytes sent back to back form a burst that starts at cycle S; byte k
(k = 0, 1, ...) ends at S + floor((k + 1) x 10 x bit_num / bit_den), so fractional cycles never
accumulate and a stream of any length does not drift.

Registers follow UM10360 14.4 (RBR/THR/DLL share offset 0x00, IER/DLM offset 0x04, selected
by LCR DLAB exactly as on the chip, so a write to "THR" with DLAB = 1 loads DLL). FCR enables
the FIFOs (depth 16; depth 1 with FCR[0] = 0, the 16450 mode of the reset state) and sets the
RX trigger level. LSR: RDR, OE (a byte that arrives with the RX FIFO full is lost and sets
OE; reading LSR clears it, UM10360 14.4.8), THRE (TX FIFO empty), TEMT (FIFO and shift
register empty). IER: RBR (RX data available), THRE and RX line status interrupts.

DECISIONS where the manual is silent or the model is thinner than the chip: framing is always
8N1 whatever LCR holds; a byte enters the RX FIFO (and leaves the line, for TX) when its stop
bit ends; host bytes are framed at the rate the registers give when :meth:`Uart3.host_send` is
called; a transmission starts at the THR write (no baud-clock phase); a THR write into a full
TX FIFO is lost; the character-timeout interrupt and the THRE start-up delay are not modelled;
reading an empty RBR returns the last byte read.
"""

from __future__ import annotations

import operator
from collections import deque
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from fractions import Fraction
from typing import SupportsIndex

from al5d_fw.clock import Clock, Event
from al5d_fw.mcu.clocking import CCLK_HZ, PCLK_DIVIDER, PCLK_HZ, UnsupportedConfigurationError

BAUD_RATE = 57_600
"""The firmware's line rate (REFERENCE.md 6), baud."""

FIFO_DEPTH = 16
FRAME_BITS = 10
"""8N1: start bit, 8 data bits, stop bit."""

LCR_DLAB = 1 << 7
IER_RBR = 1 << 0
IER_THRE = 1 << 1
IER_RLS = 1 << 2
_IER_BITS = IER_RBR | IER_THRE | IER_RLS
FCR_FIFO_ENABLE = 1 << 0
FCR_RX_RESET = 1 << 1
FCR_TX_RESET = 1 << 2
_RX_TRIGGER_LEVELS = (1, 4, 8, 14)
LSR_RDR = 1 << 0
LSR_OE = 1 << 1
LSR_THRE = 1 << 5
LSR_TEMT = 1 << 6
IIR_NONE = 0x01
IIR_RLS = 0x06
IIR_RDA = 0x04
IIR_THRE = 0x02
_IIR_FIFO_BITS = 0xC0
TER_TXEN = 1 << 7

_DRIVER_ERROR_LIMIT_PERCENT = 3
"""UART_ACCEPTED_BAUDRATE_ERROR of lpc17xx_uart.h."""


def host_bytes(data: object, caller: str) -> bytes:
    """``data`` as host bytes: bytes-like, or an iterable of ints 0..255.

    Anything else raises at once, naming ``caller``: TypeError (a str, an int, a non-int
    item), ValueError (an int outside 0..255).
    """
    if isinstance(data, bytes):
        return data
    if isinstance(data, bytearray | memoryview):
        return bytes(data)
    if isinstance(data, str) or not isinstance(data, Iterable):
        raise TypeError(f"{caller}: data must be bytes or ints 0..255, not {type(data).__name__}")
    items = list(data)
    for index, item in enumerate(items):
        if not isinstance(item, int):
            raise TypeError(
                f"{caller}: data[{index}] must be an int 0..255, not {type(item).__name__}"
            )
        if not 0 <= item <= 0xFF:
            raise ValueError(f"{caller}: data[{index}] = {item} is not a byte (0..255)")
    return bytes(items)


def host_cycle(at_cycle: object, caller: str) -> int:
    """``at_cycle`` as a CPU cycle number: an integer (not a bool), else TypeError naming
    ``caller``."""
    if type(at_cycle) is int:  # the common case, without the slow Protocol isinstance
        return at_cycle
    if isinstance(at_cycle, bool) or not isinstance(at_cycle, SupportsIndex):
        raise TypeError(f"{caller}: the cycle must be an int, not {type(at_cycle).__name__}")
    return operator.index(at_cycle)


@dataclass(frozen=True)
class Divisors:
    """A divisor latch and fractional divider setting (UM10360 14.4.3, 14.4.12)."""

    latch: int
    div_add_val: int
    mul_val: int

    @property
    def dll(self) -> int:
        """DLL: low byte of the divisor latch."""
        return self.latch & 0xFF

    @property
    def dlm(self) -> int:
        """DLM: high byte of the divisor latch."""
        return self.latch >> 8

    @property
    def fdr(self) -> int:
        """FDR: MulVal in bits 7:4, DivAddVal in bits 3:0."""
        return self.mul_val << 4 | self.div_add_val

    def rate(self, pclk_hz: int = PCLK_HZ) -> Fraction:
        """The exact baud rate, bits per second."""
        return Fraction(pclk_hz * self.mul_val, 16 * self.latch * (self.mul_val + self.div_add_val))

    def error_ppm(self, baud: int, pclk_hz: int = PCLK_HZ) -> Fraction:
        """Relative error of :meth:`rate` against ``baud``, parts per million (exact)."""
        return (self.rate(pclk_hz) - baud) / baud * 1_000_000


def uart_set_divisors(pclk_hz: int, baud: int) -> Divisors:
    """NXP lpc17xx_uart.c ``uart_set_divisors``: the MulVal/DivAddVal search, bit for bit.

    For MulVal 1..15 and DivAddVal 0..MulVal-1 it forms the divisor latch in 32.32 fixed
    point, rounds it to nearest, keeps the first setting with the smallest fraction error
    and stops at an exact one; latches outside 1..65536 are skipped. The driver then refuses
    (returns ERROR, writes nothing) when its integer re-computed rate is 3 % off or more:
    raised here as UnsupportedConfigurationError.
    """
    best_error, best = 0xFFFF_FFFF, Divisors(0, 0, 0)
    for mul in range(1, 16):
        for add in range(mul):
            divisor = ((pclk_hz << 28) * mul) // ((baud * (mul + add)) & 0xFFFF_FFFF)
            error, latch = divisor & 0xFFFF_FFFF, divisor >> 32
            if error > 1 << 31:
                error, latch = -error & 0xFFFF_FFFF, latch + 1
            if 1 <= latch <= 65536 and error < best_error:
                best_error, best = error, Divisors(latch, add, mul)
                if error == 0:
                    break
        if best_error == 0:
            break
    return _checked(best, pclk_hz, baud)


def _checked(best: Divisors, pclk_hz: int, baud: int) -> Divisors:
    if best.latch == 0:
        raise UnsupportedConfigurationError(f"no divisor for {baud} baud")
    recalc = (pclk_hz >> 4) * best.mul_val // (best.latch * (best.mul_val + best.div_add_val))
    if abs(baud - recalc) * 100 // baud >= _DRIVER_ERROR_LIMIT_PERCENT:
        raise UnsupportedConfigurationError(f"{baud} baud is {recalc} baud, 3 % off or more")
    return best


DIVISORS_57600 = uart_set_divisors(PCLK_HZ, BAUD_RATE)
"""What the firmware writes for 57600 baud: DLL 19, DLM 0, DivAddVal 3, MulVal 7."""


@dataclass(frozen=True)
class ByteReceived:
    """A host byte's stop bit ended at ``cycle``; ``overrun``: the RX FIFO was full, lost."""

    cycle: int
    byte: int
    overrun: bool


@dataclass(frozen=True)
class ByteSent:
    """The stop bit of ``byte`` ended on the TX line at ``cycle``."""

    cycle: int
    byte: int


UartEvent = ByteReceived | ByteSent
UartObserver = Callable[[UartEvent], None]


@dataclass(frozen=True)
class _Burst:
    """Frames back to back from ``start``: frame k ends at start + (k+1) x frame_num // den."""

    start: int
    frame_num: int
    frame_den: int

    def end(self, index: int) -> int:
        """CPU cycle at which frame ``index`` (0-based) ends."""
        return self.start + (index + 1) * self.frame_num // self.frame_den

    def ends(self, first: int, count: int) -> list[int]:
        """:meth:`end` of frames ``first`` .. ``first + count - 1``."""
        start, num, den = self.start, self.frame_num, self.frame_den
        return [start + index * num // den for index in range(first + 1, first + count + 1)]

    def over_by(self, count: int, cycle: int) -> bool:
        """Frames 0..count-1 have fully ended by ``cycle`` (exact, no rounding)."""
        return cycle * self.frame_den >= self.start * self.frame_den + count * self.frame_num


def _no_irq() -> None:
    """The default interrupt line: not connected."""


def _no_host(cycle: int, byte: int) -> None:
    """The default TX line: nothing listens at the other end."""


def _no_overrun(cycle: int) -> None:
    """The default overrun hook: nobody counts lost bytes."""


class Uart3:
    """UART3: register methods named after the registers, plus the host side of the line.

    ``host_rx`` is the host's end of the TX line: it gets (cycle, byte) for every byte whose
    stop bit ends, after the observers; ``on_overrun`` gets the cycle of every byte lost to a
    full RX FIFO (OE). Events are built only when an observer listens."""

    def __init__(
        self,
        clock: Clock,
        raise_irq: Callable[[], None] = _no_irq,
        rank: int = 1,
        host_rx: Callable[[int, int], None] = _no_host,
        on_overrun: Callable[[int], None] = _no_overrun,
    ) -> None:
        self._clock = clock
        self._on_overrun = on_overrun
        self._raise_irq = raise_irq
        self._rank = rank
        self._host_rx = host_rx
        self._observers: list[UartObserver] = []
        self._host: deque[tuple[int, int]] = deque()
        self._host_burst: _Burst | None = None
        self._host_count = 0
        self._rx_event: Event | None = None
        self._tx_event: Event | None = None
        self._init_registers()

    def _init_registers(self) -> None:
        """Reset values (UM10360 14.4): DLL 0x01, DLM 0, IER 0, IIR 0x01, FCR 0, LCR 0,
        LSR 0x60, SCR 0, FDR 0x10 (MulVal 1, DivAddVal 0), TER 0x80 (TXEN); FIFOs empty."""
        self._dll, self._dlm, self._ier, self._fcr, self._lcr = 0x01, 0x00, 0, 0, 0
        self._scr, self._fdr, self._ter = 0, 0x10, TER_TXEN
        self._set_fifo_levels()
        self._rx: deque[int] = deque()
        self._last_rbr = 0
        self._overrun = False
        self._tx: deque[int] = deque()
        self._tsr: int | None = None
        self._tx_burst: _Burst | None = None
        self._tx_count = 0
        self._tx_end = 0
        self._thre_pending = False

    def add_observer(self, observer: UartObserver) -> None:
        """Call ``observer`` with every received and sent byte, in time order."""
        self._observers.append(observer)

    def _emit(self, event: UartEvent) -> None:
        for observer in self._observers:
            observer(event)

    # ------------------------------------------------------------ timing

    def divisors(self) -> Divisors:
        """The divisor latch and fractional divider now (a latch of 0 counts as 1)."""
        mul, add = self._fdr >> 4, self._fdr & 0x0F
        latch = (self._dlm << 8 | self._dll) or 1
        if mul == 0 or add >= mul:
            raise UnsupportedConfigurationError(
                f"U3FDR {self._fdr:#x}: needs 0 <= DivAddVal < MulVal"
            )
        return Divisors(latch, add, mul)

    def baud_rate(self) -> Fraction:
        """The line rate the registers give, bits per second (exact)."""
        return self.divisors().rate()

    def bit_cycles(self) -> Fraction:
        """One bit time, CPU cycles (exact): 16 x PCLK_DIVIDER x DL x (Mul + Add) / Mul."""
        return Fraction(CCLK_HZ) / self.baud_rate()

    def _burst(self, start: int) -> _Burst:
        div = self.divisors()
        frame_num = FRAME_BITS * 16 * PCLK_DIVIDER * div.latch * (div.mul_val + div.div_add_val)
        return _Burst(start, frame_num, div.mul_val)

    # ------------------------------------------------------------ host side

    def host_send(
        self, data: bytes | Iterable[int], at_cycle: int, caller: str = "Uart3.host_send"
    ) -> None:
        """The host puts ``data`` on the RX line back to back from ``at_cycle`` (CPU cycles),
        or right after its previous byte when that is still on the line.

        ``data`` is checked at once (:func:`host_bytes`), as is the cycle (an int, not in
        the past); the errors name ``caller``. Only the first byte can start a new burst: the
        ones after it follow it on the same grid, so the burst is chosen once per call."""
        data = host_bytes(data, caller)
        at_cycle = host_cycle(at_cycle, caller)
        if at_cycle < self._clock.now:
            raise ValueError(f"{caller}: cycle {at_cycle} is in the past (now {self._clock.now})")
        if data:
            burst = self._host_burst
            if burst is None or burst.over_by(self._host_count, at_cycle):
                burst, self._host_count = self._burst(at_cycle), 0
                self._host_burst = burst
            ends = burst.ends(self._host_count, len(data))
            self._host.extend(zip(ends, data, strict=True))
            self._host_count += len(data)
        self._schedule_rx()

    def _schedule_rx(self) -> None:
        if self._rx_event is None and self._host:
            self._rx_event = self._clock.schedule(self._host[0][0], self._on_rx, self._rank)

    def _on_rx(self) -> None:
        self._rx_event = None
        cycle, byte = self._host.popleft()
        self._receive(cycle, byte)
        self._schedule_rx()

    def _receive(self, cycle: int, byte: int) -> None:
        """The receive shift register hands ``byte`` to the RX FIFO (UM10360 14.4.8 OE)."""
        if len(self._rx) >= self._depth:
            self._overrun = True
            self._on_overrun(cycle)
            if self._observers:
                self._emit(ByteReceived(cycle, byte, True))
            if self._ier & IER_RLS:
                self._raise_irq()
            return
        self._rx.append(byte)
        if self._observers:
            self._emit(ByteReceived(cycle, byte, False))
        if self._ier & IER_RBR and len(self._rx) >= self._rx_trigger:
            self._raise_irq()

    def _set_fifo_levels(self) -> None:
        """FIFO depth and RX trigger level from FCR (kept as figures: every byte needs them)."""
        enabled = self._fcr & FCR_FIFO_ENABLE
        self._depth = FIFO_DEPTH if enabled else 1
        self._rx_trigger = _RX_TRIGGER_LEVELS[self._fcr >> 6] if enabled else 1

    def host_pending(self) -> int:
        """Host bytes still on their way (not yet at the end of their stop bit)."""
        return len(self._host)

    # ------------------------------------------------------------ offset 0x00 / 0x04

    def read_rbr(self) -> int:
        """U3RBR (DLAB = 0): pops the oldest received byte; DLL when DLAB = 1."""
        if self._lcr & LCR_DLAB:
            return self._dll
        if self._rx:
            self._last_rbr = self._rx.popleft()
        return self._last_rbr

    def write_thr(self, value: int) -> None:
        """U3THR (DLAB = 0): queue a byte for transmission; DLL when DLAB = 1."""
        if self._lcr & LCR_DLAB:
            self._dll = value & 0xFF
            return
        self._thre_pending = False
        if len(self._tx) < self._depth:
            self._tx.append(value & 0xFF)
            if self._tsr is None:
                self._start_tx(self._clock.now)

    read_dll = read_rbr
    write_dll = write_thr

    def read_ier(self) -> int:
        """U3IER (DLAB = 0); DLM when DLAB = 1."""
        return self._dlm if self._lcr & LCR_DLAB else self._ier

    def write_ier(self, value: int) -> None:
        """U3IER (DLAB = 0): RBR, THRE, RX line status interrupt enables; DLM when DLAB = 1.

        Enabling a source that is already active raises the interrupt at once."""
        if self._lcr & LCR_DLAB:
            self._dlm = value & 0xFF
            return
        before, old_ier = self._active_sources(), self._ier
        self._ier = value & _IER_BITS
        if not self._tx and self._ier & ~old_ier & IER_THRE:
            self._thre_pending = True
        if self._active_sources() & ~before:
            self._raise_irq()

    read_dlm = read_ier
    write_dlm = write_ier

    def _active_sources(self) -> int:
        """IER bits whose condition holds now."""
        active = IER_RLS if self._overrun else 0
        if len(self._rx) >= self._rx_trigger:
            active |= IER_RBR
        if self._thre_pending:
            active |= IER_THRE
        return active & self._ier

    # ------------------------------------------------------------ other registers

    def read_iir(self) -> int:
        """U3IIR (UM10360 14.4.5): highest pending source; a THRE source is cleared by it."""
        active = self._active_sources()
        fifo = _IIR_FIFO_BITS if self._fcr & FCR_FIFO_ENABLE else 0
        if active & IER_RLS:
            return fifo | IIR_RLS
        if active & IER_RBR:
            return fifo | IIR_RDA
        if active & IER_THRE:
            self._thre_pending = False
            return fifo | IIR_THRE
        return fifo | IIR_NONE

    def write_fcr(self, value: int) -> None:
        """U3FCR (UM10360 14.4.6): FIFO enable, RX/TX FIFO reset, RX trigger level."""
        if (value ^ self._fcr) & FCR_FIFO_ENABLE or value & FCR_RX_RESET:
            self._rx.clear()
        if (value ^ self._fcr) & FCR_FIFO_ENABLE or value & FCR_TX_RESET:
            self._tx.clear()
        self._fcr = value & (0xC0 | FCR_FIFO_ENABLE)
        self._set_fifo_levels()

    def write_lcr(self, value: int) -> None:
        """U3LCR (UM10360 14.4.7): stored; DLAB (bit 7) selects the divisor latches."""
        self._lcr = value & 0xFF

    def read_lcr(self) -> int:
        """U3LCR."""
        return self._lcr

    def read_lsr(self) -> int:
        """U3LSR (UM10360 14.4.8): RDR, OE, THRE, TEMT; the read clears OE."""
        value = LSR_RDR if self._rx else 0
        if self._overrun:
            value |= LSR_OE
            self._overrun = False
        if not self._tx:
            value |= LSR_THRE
            if self._tsr is None:
                value |= LSR_TEMT
        return value

    def write_scr(self, value: int) -> None:
        """U3SCR: a scratch byte."""
        self._scr = value & 0xFF

    def read_scr(self) -> int:
        """U3SCR."""
        return self._scr

    def write_fdr(self, value: int) -> None:
        """U3FDR (UM10360 14.4.12): MulVal bits 7:4, DivAddVal bits 3:0."""
        self._fdr = value & 0xFF

    def read_fdr(self) -> int:
        """U3FDR."""
        return self._fdr

    def write_ter(self, value: int) -> None:
        """U3TER (UM10360 14.4, TER): TXEN (bit 7); while clear, no new byte starts."""
        self._ter = value & TER_TXEN
        self._start_tx(self._clock.now)

    def read_ter(self) -> int:
        """U3TER."""
        return self._ter

    def rx_level(self) -> int:
        """Bytes waiting in the RX FIFO."""
        return len(self._rx)

    def irq_pending(self) -> bool:
        """The UART3 interrupt line: some enabled source is active (what IIR[0] = 0 says)."""
        return bool(self._active_sources())

    # ------------------------------------------------------------ transmitter

    def _start_tx(self, cycle: int, back_to_back: bool = False) -> None:
        """Move the next byte into the shift register if it is free and TX is enabled.

        ``back_to_back``: the previous frame has just ended, this one follows it on the same
        exact grid; otherwise a new burst starts at ``cycle``."""
        if self._tsr is not None or not self._tx or not self._ter & TER_TXEN:
            return
        burst = self._tx_burst
        if burst is None or not back_to_back:
            burst, self._tx_count = self._burst(cycle), 0
            self._tx_burst = burst
        self._tsr = self._tx.popleft()
        self._tx_end = burst.end(self._tx_count)
        self._tx_count += 1
        self._tx_event = self._clock.schedule(self._tx_end, self._on_tx_end, self._rank)
        if not self._tx and self._ier & IER_THRE:
            self._thre_pending = True
            self._raise_irq()

    def _on_tx_end(self) -> None:
        """The stop bit of the byte in the shift register has ended (at ``_tx_end``)."""
        cycle = self._tx_end
        byte, self._tsr, self._tx_event = self._tsr, None, None
        if byte is not None:
            if self._observers:
                self._emit(ByteSent(cycle, byte))
            self._host_rx(cycle, byte)
        self._start_tx(cycle, back_to_back=True)

    # ------------------------------------------------------------ reset

    def reset(self) -> None:
        """System reset: registers to their reset values, FIFOs emptied, the byte being
        shifted out dropped (not reported). Host bytes on the line keep arriving."""
        if self._tx_event is not None:
            Clock.cancel(self._tx_event)
        self._tx_event = None
        self._init_registers()
