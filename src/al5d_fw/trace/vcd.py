"""Trace -> VCD (value change dump) for GTKWave and PulseView, timescale 1 us (docs/viewing.md).

Signals, all in scope ``al5d``, each with its initial value stated at time 0:

- ``pwm1`` .. ``pwm6`` (wire 1): the PWM1 output pins as real pulses, rebuilt by
  :class:`PwmPins` from the trace's ``pwm``, ``pwm_counter`` and ``pwm_enable`` events.
- ``mr0`` .. ``mr6`` (integer, with ``buses``): the effective match values, PWM counts.
- ``led`` (wire 1): the status LED.
- ``rx`` / ``tx`` (wire 8): the last byte received / sent, from the end of its stop bit on;
  ``rx_strobe`` / ``tx_strobe`` (wire 1) are high for 1 us at each byte, ``rx_overrun``
  for 1 us at each received byte lost to a full RX FIFO.
- ``reset`` (wire 1): high for 1 us at each board reset (reset pin or RESET message).

With ``logic`` every signal is one bit (PulseView 0.4 / libsigrok 0.5 stop reading at the
first multi-bit value): ``rx_line`` / ``tx_line`` replace the byte buses with the serial line
levels (idle high; 8N1 frames at the firmware's 57 565.8 baud ending at each byte's stop bit),
which PulseView's UART decoder reads back as bytes.

Time: trace cycle ``c`` is VCD time ``c // 100`` us (floor); changes of one signal within
one microsecond collapse to the last. Annotations (``packet``, ``host``) and kernel events
are not exported. The dump ends at the end of the PWM cycle in which the trace's last event
falls (at the last event when the counter is stopped), or later with ``until_cycle``.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path
from typing import Any, TextIO

from vcd import VCDWriter
from vcd.writer import Variable

from al5d_fw import __version__
from al5d_fw.errors import Al5dError
from al5d_fw.mcu.clocking import CCLK_HZ, PCLK_HZ, U32_MASK
from al5d_fw.mcu.pwm import CHANNELS
from al5d_fw.mcu.pwm_counter import output_sets, reset_counter
from al5d_fw.mcu.uart import DIVISORS_57600, FRAME_BITS
from al5d_fw.output_file import OutputFile
from al5d_fw.trace.convert import check_output, progress
from al5d_fw.trace.events import TraceEvent
from al5d_fw.trace.format import FIRST_EVENT_LINE, TraceHeader, TraceReader

CYCLES_PER_US = 100
"""CPU cycles per VCD time unit (1 us at 100 MHz); cycle ``c`` is at ``c // 100``."""
SCOPE = "al5d"
"""The one VCD scope (older PulseView releases do not read nested scopes)."""
PIN_NAMES = tuple(f"pwm{channel}" for channel in CHANNELS)
BUS_NAMES = tuple(f"mr{register}" for register in range(7))

_ALL_CHANNELS = sum(1 << channel for channel in CHANNELS)
_PWM_KINDS = frozenset({"pwm", "pwm_counter", "pwm_enable"})
_BIT_CYCLES = Fraction(CCLK_HZ) / DIVISORS_57600.rate(PCLK_HZ)
"""One UART bit at the firmware's 57 565.8 baud: 12 160 / 7 CPU cycles."""
_FRAME_CYCLES = math.ceil(FRAME_BITS * _BIT_CYCLES)
"""A UART frame (8N1), CPU cycles rounded up: how far line levels reach back."""
_NEVER = 1 << 63

EdgeSink = Callable[[int, int, bool], None]
"""Called with (cycle, channel 1..6, new pin level) for every pin change, in time order."""


class VcdExportError(Al5dError, ValueError):
    """A trace that cannot be exported; the message names the file and the event."""


def _field_int(event: TraceEvent, name: str, low: int, high: int) -> int:
    """Field ``name`` of ``event`` as an integer in low..high (decimal or 0x hex)."""
    value = event.integer(name)
    if not low <= value <= high:
        raise ValueError(f"{event.kind} {name}={event.get(name)} is outside {low}..{high}")
    return value


class PwmPins:
    """The six PWM1 output pins rebuilt from trace events, edges computed arithmetically.

    The counter is :mod:`al5d_fw.mcu.pwm`'s own model, :class:`PwmCounter` (UM10360 ch. 24,
    single edge), with PR = 0 and MCR = MR0R, what PWM_Init writes (the trace records
    neither): TC counts every 4 CPU cycles; in PWM mode a cycle start (match-0 event) comes
    every MR0 counts and sets a channel's flip-flop unless its match value is 0 or the MR0
    that matched; the flip-flop clears when TC reaches the match value (never for a value
    above MR0); a pin is its flip-flop while the counter is in PWM mode and the channel is
    enabled in PCR. A mode change clears the flip-flops; a stopped counter holds them. A
    ``pwm`` event while counting in PWM mode is a latch, hence a cycle start: the model
    re-synchronises its grid there.

    Feed the events in order to :meth:`apply` (other kinds are ignored); :meth:`advance`
    runs the pins on to a later cycle.
    """

    def __init__(self, on_edge: EdgeSink) -> None:
        self._on_edge = on_edge
        self._counter = reset_counter(0, mr0_reset=True)
        self._enabled = 0
        self._matched = 0
        self._high = [False] * 7
        self._falls: list[int | None] = [None] * 7
        self._pins = [False] * 7
        self._due: int | None = None
        self._cycle = 0
        self._dirty: int | None = None

    @property
    def match(self) -> tuple[int, ...]:
        """Effective MR0..MR6, PWM counts."""
        return self._counter.match

    def next_start(self) -> int | None:
        """CPU cycle of the first cycle start after the anchor; None while stopped."""
        return self._counter.first_start()

    # ------------------------------------------------------------ pins

    def _refresh(self, cycle: int) -> None:
        """Report every pin whose level changed at ``cycle``."""
        mask = self._enabled if self._counter.pwm_mode else 0
        for channel in CHANNELS:
            level = bool(mask >> channel & 1) and self._high[channel]
            if level != self._pins[channel]:
                self._pins[channel] = level
                self._on_edge(cycle, channel, level)

    def _plan(self) -> None:
        """Schedule each high flip-flop's clear and the next internal transition."""
        counter = self._counter
        running = counter.counting and counter.pwm_mode
        for channel in CHANNELS:
            count = counter.fall_count(channel) if running and self._high[channel] else None
            self._falls[channel] = None if count is None else counter.count_cycle(count)
        start = counter.first_start() if counter.pwm_mode else None
        due = [cycle for cycle in (start, *self._falls) if cycle is not None]
        self._due = min(due) if due else None

    def _start(self, cycle: int) -> None:
        """The cycle start (match-0 event) at ``cycle``: set the flip-flops (UM10360 24.5.1)."""
        counter = self._counter = self._counter.matched_at(cycle)
        matched = self._matched = counter.match[0]
        for channel in CHANNELS:
            self._high[channel] = output_sets(counter.match[channel], matched)
        self._plan()
        self._dirty = cycle

    def _skip(self, cycle: int) -> None:
        """With every output disabled no pin can change: jump to the last start <= cycle."""
        start = self._counter.last_start_at(cycle)
        if start is not None:
            self._start(start)

    def _settle(self, before: int) -> None:
        """Report the pins of a cycle earlier than ``before`` whose changes are complete."""
        if self._dirty is not None and self._dirty < before:
            self._refresh(self._dirty)
            self._dirty = None

    def advance(self, cycle: int) -> None:
        """Run the pins up to and including ``cycle`` (no earlier than the last call).

        Pins are reported per cycle once the cycle is over (every change at one cycle,
        internal or from events, first): the changes at ``cycle`` itself wait for the next
        :meth:`advance` to a later cycle or for :meth:`finish`."""
        self._cycle = max(self._cycle, cycle)
        self._settle(cycle)
        if self._due is None or self._due > cycle:
            return
        if not self._enabled & _ALL_CHANNELS:
            self._skip(cycle)
        while self._due is not None and self._due <= cycle:
            due = self._due
            self._settle(due)
            if due == self.next_start():
                self._start(due)
                continue
            for channel in CHANNELS:
                if self._falls[channel] == due:
                    self._high[channel] = False
            self._plan()
            self._dirty = due
        self._settle(cycle)

    def finish(self) -> None:
        """Report the pins of the last cycle changed."""
        self._settle(self._cycle + 1)

    # ------------------------------------------------------------ events

    def apply(self, event: TraceEvent) -> None:
        """One trace event (time order): runs the pins to its cycle, then applies it if it is
        a pwm, pwm_counter or pwm_enable event; ValueError for a malformed one."""
        cycle = event.cycle
        self.advance(cycle)
        if event.kind not in _PWM_KINDS:
            return
        if event.kind == "pwm":
            channel = _field_int(event, "ch", 0, 6)
            self._set_match(cycle, channel, _field_int(event, "value", 0, U32_MASK))
        elif event.kind == "pwm_enable":
            self._enabled = _field_int(event, "mask", 0, 0xFF)
        else:
            action = event.text("action")
            self._counter_action(cycle, action, _field_int(event, "tc", 0, U32_MASK))
        self._plan()
        self._dirty = cycle

    def _set_match(self, cycle: int, register: int, value: int) -> None:
        """A match register took effect: a latch (at a cycle start) or a direct write."""
        counter = self._counter
        if counter.counting and counter.pwm_mode:
            if not (counter.cycle == cycle and counter.at_match):
                self._start(cycle)
            self._counter = self._counter.with_match(register, value)
            if register:
                self._high[register] = output_sets(value, self._matched)
        else:
            self._counter = counter.advance(cycle).with_match(register, value)

    def _counter_action(self, cycle: int, action: str, tc: int) -> None:
        """A pwm_counter event: TCR counter enable, reset or PWM mode changed."""
        counter = self._counter.advance(cycle)
        if action in ("start", "stop"):
            started = action == "start"
            at_match = tc == counter.match[0]  # TC holds MR0 only at a match-0 event
            counter = counter._replace(counting=started, cycle=cycle, tc=tc, at_match=at_match)
        elif action == "reset":
            counter = counter._replace(cycle=cycle, tc=0, at_match=False)
        elif action in ("pwm_on", "pwm_off"):
            counter = counter._replace(pwm_mode=action == "pwm_on")
            self._high = [False] * 7
        else:
            raise ValueError(f"pwm_counter action={action!r} is not start/stop/reset/pwm_on/off")
        self._counter = counter

    def end_cycle(self) -> int:
        """Where a dump of the events so far should end: the next cycle start while the
        pins run, else the last cycle seen."""
        start = self.next_start() if self._counter.pwm_mode else None
        return self._cycle if start is None else max(start, self._cycle)


def pin_edges(
    events: Iterable[TraceEvent], until: int | None = None
) -> list[tuple[int, int, bool]]:
    """Every PWM pin edge ``(cycle, channel, level)`` of ``events``, in time order, up to
    :meth:`PwmPins.end_cycle` (exclusive) or ``until`` (inclusive) if that is later."""
    edges: list[tuple[int, int, bool]] = []
    pins = PwmPins(lambda cycle, channel, level: edges.append((cycle, channel, level)))
    for event in events:
        pins.apply(event)
    _run_out(pins, until)
    return edges


def _run_out(pins: PwmPins, until: int | None) -> int:
    """Run ``pins`` to the end of the dump (see :meth:`PwmPins.end_cycle`); that cycle."""
    end = pins.end_cycle()
    if until is not None and until >= end:
        end = until
        pins.advance(until)
    else:
        pins.advance(end - 1)
    pins.finish()
    return end


@dataclass(frozen=True)
class VcdSummary:
    """What :func:`export_vcd` wrote: events read, dump length (us), signal names."""

    events: int
    end_us: int
    signals: tuple[str, ...]


@dataclass(frozen=True)
class VcdOptions:
    """``pulses``: the pwm1..pwm6 pins; ``buses``: the mr0..mr6 match values; ``logic``:
    1-bit signals only (PulseView 0.4 reads no vectors), the UART as line levels rather than
    byte buses; ``until_cycle``: run the pins on to this cycle if the trace ends earlier;
    ``progress``: a tqdm bar on stderr."""

    pulses: bool = True
    buses: bool = False
    logic: bool = False
    until_cycle: int | None = None
    progress: bool = False

    def __post_init__(self) -> None:
        if self.buses and self.logic:
            raise ValueError("the match-value buses are vectors: they cannot go with logic only")


def _frame_edges(byte: int) -> tuple[tuple[int, int], ...]:
    """The line changes of the 8N1 frame of ``byte`` after an idle (high) line, as (CPU
    cycles before the end of the stop bit, level): start bit 0, data bits LSB first, stop
    bit 1, at the firmware's 57 565.8 baud, edges rounded to the cycle at or after them."""
    levels = (0, *(byte >> bit & 1 for bit in range(8)), 1)
    edges: list[tuple[int, int]] = []
    previous = 1
    for index, level in enumerate(levels):
        if level != previous:
            edges.append((math.floor((FRAME_BITS - index) * _BIT_CYCLES), level))
            previous = level
    return tuple(edges)


_FRAME_EDGES = tuple(_frame_edges(byte) for byte in range(256))


class _Dump:
    """The VCD signals over a pyvcd writer. Changes are queued with their CPU cycle and
    written in time order, as us (floor), once no later event can come before them (a UART
    frame's line levels start a frame before its event)."""

    def __init__(self, writer: VCDWriter, options: VcdOptions) -> None:
        self._writer = writer
        self.names: list[str] = []
        self._queue: list[tuple[int, int, Variable[Any], int]] = []
        self._sequence = 0
        self.last_us = 0
        self.pins = [self._var(name, 1) for name in PIN_NAMES] if options.pulses else []
        self.buses = [self._var(name, 32, "integer") for name in BUS_NAMES] if options.buses else []
        self.led = self._var("led", 1)
        self.logic = options.logic
        self.rx = self._var("rx_line", 1, init=1) if self.logic else self._var("rx", 8)
        self.rx_strobe = self._var("rx_strobe", 1)
        self.rx_overrun = self._var("rx_overrun", 1)
        self.tx = self._var("tx_line", 1, init=1) if self.logic else self._var("tx", 8)
        self.tx_strobe = self._var("tx_strobe", 1)
        self.reset = self._var("reset", 1)

    def _var(self, name: str, size: int, kind: str = "wire", init: int = 0) -> Variable[Any]:
        self.names.append(name)
        return self._writer.register_var(SCOPE, name, kind, size=size, init=init)

    def change(self, var: Variable[Any], cycle: int, value: int) -> None:
        """``var`` takes ``value`` at ``cycle``."""
        heapq.heappush(self._queue, (cycle, self._sequence, var, value))
        self._sequence += 1

    def release(self, before: int) -> None:
        """Write every queued change earlier than cycle ``before``."""
        queue, writer = self._queue, self._writer
        while queue and queue[0][0] < before:
            cycle, _, var, value = heapq.heappop(queue)
            self.last_us = cycle // CYCLES_PER_US
            writer.change(var, self.last_us, value)

    def strobe(self, var: Variable[Any], cycle: int) -> None:
        """``var`` high for 1 us from ``cycle``."""
        self.change(var, cycle, 1)
        self.change(var, (cycle // CYCLES_PER_US + 1) * CYCLES_PER_US, 0)

    def edge(self, cycle: int, channel: int, level: bool) -> None:
        """A PWM pin edge (an :data:`EdgeSink`): no later event reaches back a frame
        before it, so what is older can be written."""
        if self.pins:
            self.change(self.pins[channel - 1], cycle, int(level))
            self.release(cycle - _FRAME_CYCLES)

    def _uart(self, event: TraceEvent, line: Variable[Any], strobe: Variable[Any]) -> None:
        """A UART byte: its frame on the line (logic only) or its value on the byte bus."""
        byte = _field_int(event, "byte", 0, 0xFF)
        if self.logic:
            for before, level in _FRAME_EDGES[byte]:
                self.change(line, max(0, event.cycle - before), level)
        else:
            self.change(line, event.cycle, byte)
        self.strobe(strobe, event.cycle)

    def event(self, event: TraceEvent) -> None:
        """The non-pin signals of one event; then writes what can no longer move."""
        kind, cycle = event.kind, event.cycle
        if kind == "pwm" and self.buses:
            register = _field_int(event, "ch", 0, 6)
            self.change(self.buses[register], cycle, _field_int(event, "value", 0, U32_MASK))
        elif kind == "led":
            self.change(self.led, cycle, _field_int(event, "level", 0, 1))
        elif kind == "rx":
            self._uart(event, self.rx, self.rx_strobe)
            if _field_int(event, "overrun", 0, 1):
                self.strobe(self.rx_overrun, cycle)
        elif kind == "tx":
            self._uart(event, self.tx, self.tx_strobe)
        elif kind == "reset":
            self.strobe(self.reset, cycle)
        self.release(cycle - _FRAME_CYCLES)

    def close(self, end_cycle: int) -> int:
        """Write everything and finish the dump at ``end_cycle`` (or at the last change);
        its length in us."""
        self.release(_NEVER)
        end_us = max(end_cycle // CYCLES_PER_US, self.last_us)
        self._writer.close(end_us)
        return end_us


def _comment(header: TraceHeader) -> str:
    """The VCD $comment: where the trace came from and the time rounding."""
    lines = (
        "al5d-fw trace -> VCD",
        f"firmware: {header.firmware}",
        f"fixmath: {header.fixmath}",
        f"scenario: {header.scenario}",
        f"time: floor(cycle / {CYCLES_PER_US}) us (CPU at 100 MHz)",
    )
    return "\n".join(line.replace("$", "") for line in lines)


def _write(reader: TraceReader, stream: TextIO, options: VcdOptions) -> VcdSummary:
    """Stream the events of ``reader`` into a VCD on ``stream``."""
    writer = VCDWriter(
        stream,
        timescale="1 us",
        date="",
        comment=_comment(reader.header),
        version=f"al5d-fw {__version__}",
    )
    dump = _Dump(writer, options)
    pins = PwmPins(dump.edge)
    count = previous = 0
    for event in progress(reader, options.progress, "vcd"):
        count += 1
        try:
            if event.cycle < previous:
                raise ValueError(f"cycle {event.cycle} is before the previous event's {previous}")
            previous = event.cycle
            pins.apply(event)
            dump.event(event)
        except ValueError as error:
            line = FIRST_EVENT_LINE - 1 + count
            raise VcdExportError(f"{reader.path}: line {line}: {error}") from None
    end_us = dump.close(_run_out(pins, options.until_cycle))
    return VcdSummary(count, end_us, tuple(dump.names))


def export_vcd(trace: Path | str, out: Path | str, options: VcdOptions | None = None) -> VcdSummary:
    """Convert the trace file ``trace`` to the VCD file ``out``, streaming (flat memory).

    ``out`` is written to a temporary file beside it and renamed on success; on any error
    it is left as it was. Raises TraceFormatError or VcdExportError for a bad trace and
    OSError for a file that cannot be read or written."""
    trace, out = Path(trace), Path(out)
    with TraceReader(trace) as reader:
        check_output(trace, out)
        with OutputFile(out) as output:
            stream = output.open("w", encoding="ascii", newline="\n")
            summary = _write(reader, stream, options or VcdOptions())
    return summary
