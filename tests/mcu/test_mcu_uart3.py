"""UART3 model: NXP divisor search, exact frame timing, FIFOs, overrun, IRQ (UM10360 ch. 14)."""

from __future__ import annotations

from fractions import Fraction

import pytest

from al5d_fw.clock import Clock
from al5d_fw.mcu import (
    DIVISORS_57600,
    PCLK_HZ,
    ByteReceived,
    ByteSent,
    Divisors,
    Uart3,
    UartEvent,
    UnsupportedConfigurationError,
    uart_set_divisors,
)
from al5d_fw.mcu.uart import (
    FCR_FIFO_ENABLE,
    FCR_RX_RESET,
    FCR_TX_RESET,
    IER_RBR,
    IER_RLS,
    IER_THRE,
    LCR_DLAB,
    LSR_OE,
    LSR_RDR,
    LSR_TEMT,
    LSR_THRE,
)

FRAME = Fraction(121_600, 7)
"""10 bit times at 1 093 750 / 19 baud, CPU cycles."""
LCR_8N1 = 0x03


def frame_end(start: int, index: int) -> int:
    """CPU cycle at which frame ``index`` of a burst from ``start`` ends."""
    return start + (index + 1) * 121_600 // 7


def configure(uart: Uart3, ier: int = IER_RBR, fcr: int = FCR_FIFO_ENABLE) -> None:
    """What UART_Init + UART_FIFOConfig + UART_IntConfig do for 57600 8N1."""
    div = DIVISORS_57600
    uart.write_lcr(LCR_DLAB)
    uart.write_dlm(div.dlm)
    uart.write_dll(div.dll)
    uart.write_lcr(LCR_8N1)
    uart.write_fdr(div.fdr)
    uart.write_fcr(fcr | FCR_RX_RESET | FCR_TX_RESET)
    uart.write_ier(ier)


class Board:
    """A UART3 on a bare clock, with its IRQ count and observed events."""

    def __init__(self, ier: int = IER_RBR, fcr: int = FCR_FIFO_ENABLE, drain: bool = False) -> None:
        self.clock = Clock()
        self.irqs = 0
        self.drain = drain
        self.events: list[UartEvent] = []
        self.uart = Uart3(self.clock, self._irq)
        configure(self.uart, ier, fcr)
        self.uart.add_observer(self.events.append)

    def _irq(self) -> None:
        """The ISR: counts, and with ``drain`` reads every byte waiting."""
        self.irqs += 1
        while self.drain and self.uart.read_lsr() & LSR_RDR:
            self.uart.read_rbr()

    def received(self) -> list[ByteReceived]:
        return [e for e in self.events if isinstance(e, ByteReceived)]

    def sent(self) -> list[ByteSent]:
        return [e for e in self.events if isinstance(e, ByteSent)]


def test_divisor_search_gives_dll_19_divaddval_3_mulval_7() -> None:
    div = uart_set_divisors(PCLK_HZ, 57_600)
    assert div == DIVISORS_57600 == Divisors(19, 3, 7)
    assert (div.dll, div.dlm, div.fdr) == (19, 0, 0x73)
    assert div.rate() == Fraction(1_093_750, 19)
    assert -595 < div.error_ppm(57_600) < -593, "-0.0594 %"


@pytest.mark.parametrize("baud", [9600, 19_200, 38_400, 57_600, 115_200])
def test_divisor_search_minimises_the_latch_fraction(baud: int) -> None:
    """An exact-rational restatement of the driver's criterion: nearest latch, first best."""
    candidates = []
    for mul in range(1, 16):
        for add in range(mul):
            exact = Fraction(PCLK_HZ * mul, 16 * baud * (mul + add))
            latch = round(exact)
            candidates.append((abs(exact - latch), Divisors(latch, add, mul)))
    best_error = min(error for error, _ in candidates)
    assert uart_set_divisors(PCLK_HZ, baud) == next(d for e, d in candidates if e == best_error)


def test_divisor_search_refuses_a_rate_3_percent_off() -> None:
    with pytest.raises(UnsupportedConfigurationError):
        uart_set_divisors(PCLK_HZ, 3_000_000)


def test_host_bytes_cannot_start_in_the_past() -> None:
    board = Board()
    board.clock.run(10)
    with pytest.raises(ValueError, match="past"):
        board.uart.host_send(b"x", 9)


def test_registers_give_the_bit_time() -> None:
    uart = Board().uart
    assert uart.baud_rate() == Fraction(1_093_750, 19)
    assert uart.bit_cycles() == Fraction(12_160, 7)


def test_reset_values() -> None:
    uart = Uart3(Clock())
    assert (uart.read_lsr(), uart.read_iir(), uart.read_fdr(), uart.read_ter()) == (
        0x60,
        0x01,
        0x10,
        0x80,
    )
    uart.write_lcr(LCR_DLAB)
    assert (uart.read_dll(), uart.read_dlm()) == (1, 0)


def test_10000_host_bytes_arrive_exactly_without_drift() -> None:
    board = Board(drain=True)
    data = bytes(k & 0xFF for k in range(10_000))
    board.uart.host_send(data, 1_000)
    board.clock.run(frame_end(1_000, 9_999) + 1)
    got = board.received()
    assert [e.byte for e in got] == list(data)
    assert [e.cycle for e in got] == [frame_end(1_000, k) for k in range(10_000)]
    assert got[-1].cycle == 1_000 + 173_714_285
    assert not any(e.overrun for e in got)


def test_host_bytes_follow_the_previous_ones_or_start_a_new_burst() -> None:
    board = Board()
    board.uart.host_send(b"ab", 100)
    board.uart.host_send(b"c", 200)
    later = frame_end(100, 2) + 50
    board.uart.host_send(b"d", later)
    board.clock.run(later + 20_000 + 1)
    assert [(e.cycle, e.byte) for e in board.received()] == [
        (frame_end(100, 0), 0x61),
        (frame_end(100, 1), 0x62),
        (frame_end(100, 2), 0x63),
        (frame_end(later, 0), 0x64),
    ]


def test_the_17th_unread_byte_overruns_and_is_lost() -> None:
    board = Board()
    board.uart.host_send(bytes(range(1, 18)), 0)
    board.clock.run(frame_end(0, 16) + 1)
    assert [e.overrun for e in board.received()] == [False] * 16 + [True]
    assert board.uart.rx_level() == 16
    lsr = board.uart.read_lsr()
    assert lsr & LSR_OE and lsr & LSR_RDR
    assert not board.uart.read_lsr() & LSR_OE, "reading LSR clears OE"
    assert [board.uart.read_rbr() for _ in range(16)] == list(range(1, 17))
    assert not board.uart.read_lsr() & LSR_RDR


def test_without_fifo_the_second_byte_overruns() -> None:
    board = Board(fcr=0)
    board.uart.host_send(b"xy", 0)
    board.clock.run(frame_end(0, 1) + 1)
    assert [e.overrun for e in board.received()] == [False, True]


def test_the_irq_is_raised_once_per_received_byte() -> None:
    board = Board()
    board.uart.host_send(b"0123456789", 0)
    board.clock.run(frame_end(0, 9) + 1)
    assert board.irqs == 10
    quiet = Board(ier=0)
    quiet.uart.host_send(b"0123", 0)
    quiet.clock.run(frame_end(0, 3) + 1)
    assert quiet.irqs == 0


def test_a_higher_trigger_level_waits_for_four_bytes() -> None:
    board = Board(fcr=FCR_FIFO_ENABLE | 0x40)
    board.uart.host_send(b"012345", 0)
    board.clock.run(frame_end(0, 2) + 1)
    assert board.irqs == 0
    board.clock.run(frame_end(0, 5) + 1)
    assert board.irqs == 3


def test_overrun_raises_the_line_status_interrupt_and_iir_says_so() -> None:
    board = Board(ier=IER_RBR | IER_RLS)
    board.uart.host_send(bytes(17), 0)
    board.clock.run(frame_end(0, 16) + 1)
    assert board.irqs == 17
    assert board.uart.irq_pending()
    assert board.uart.read_iir() == 0xC6
    board.uart.read_lsr()
    assert board.uart.read_iir() == 0xC4
    while board.uart.read_lsr() & LSR_RDR:
        board.uart.read_rbr()
    assert board.uart.read_iir() == 0xC1
    assert not board.uart.irq_pending()


def test_tx_shifts_one_byte_per_frame_with_thre_and_temt() -> None:
    board = Board()
    uart, clock = board.uart, board.clock
    clock.run(500)
    for byte in b"abc":
        uart.write_thr(byte)
    assert uart.read_lsr() & (LSR_THRE | LSR_TEMT) == 0
    clock.run(frame_end(500, 0) + 1)
    assert uart.read_lsr() & (LSR_THRE | LSR_TEMT) == 0
    clock.run(frame_end(500, 1) + 1)
    assert uart.read_lsr() & (LSR_THRE | LSR_TEMT) == LSR_THRE
    clock.run(frame_end(500, 2) + 1)
    assert uart.read_lsr() & (LSR_THRE | LSR_TEMT) == LSR_THRE | LSR_TEMT
    assert [(e.cycle, e.byte) for e in board.sent()] == [
        (frame_end(500, k), byte) for k, byte in enumerate(b"abc")
    ]


def test_tx_stream_keeps_order_and_does_not_drift() -> None:
    board = Board()
    uart, clock = board.uart, board.clock
    data = bytes((7 * k) & 0xFF for k in range(2_000))
    queued = 0
    while queued < len(data):
        if uart.read_lsr() & LSR_THRE:
            for byte in data[queued : queued + 16]:
                uart.write_thr(byte)
            queued += 16
        event = clock.peek()
        assert event is not None
        clock.run(event.cycle + 1)
    clock.run(frame_end(0, len(data)) + 1)
    assert [e.byte for e in board.sent()] == list(data)
    assert [e.cycle for e in board.sent()] == [frame_end(0, k) for k in range(len(data))]


def test_a_full_tx_fifo_drops_the_next_write() -> None:
    board = Board()
    for byte in range(18):
        board.uart.write_thr(byte)
    board.clock.run(frame_end(0, 20) + 1)
    assert [e.byte for e in board.sent()] == list(range(17)), "1 in the shift register + 16"


def test_thre_interrupt_when_the_tx_fifo_empties() -> None:
    board = Board(ier=IER_THRE)
    assert board.irqs == 1, "enabling THRE with an empty THR"
    board.uart.write_thr(0x41)
    assert board.irqs == 2, "the byte moved straight into the shift register"
    board.uart.write_thr(0x42)
    assert board.uart.read_iir() == 0xC1, "a THR write clears the THRE source"
    board.clock.run(frame_end(0, 0) - 1 + 1)
    assert board.irqs == 2
    board.clock.run(frame_end(0, 0) + 1)
    assert board.irqs == 3
    assert board.uart.read_iir() == 0xC2
    assert board.uart.read_iir() == 0xC1, "reading IIR clears a THRE source"


def test_dlab_routes_offset_0_to_dll() -> None:
    board = Board()
    board.uart.write_lcr(LCR_8N1 | LCR_DLAB)
    board.uart.write_thr(25)
    board.uart.write_lcr(LCR_8N1)
    board.clock.run(100_000 + 1)
    assert board.sent() == []
    assert board.uart.divisors().latch == 25


def test_ter_txen_holds_transmission() -> None:
    board = Board()
    board.uart.write_ter(0)
    board.uart.write_thr(0x55)
    board.clock.run(100_000)
    assert board.sent() == []
    board.uart.write_ter(0x80)
    board.clock.run(100_000 + 20_000 + 1)
    assert board.sent() == [ByteSent(frame_end(100_000, 0), 0x55)]


def test_reset_drops_the_byte_being_shifted() -> None:
    board = Board()
    board.uart.write_thr(0x55)
    board.uart.reset()
    board.clock.run(100_000 + 1)
    assert board.sent() == []
    assert board.uart.read_lsr() == 0x60
