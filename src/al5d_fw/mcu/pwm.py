"""PWM1 of the LPC1756: six single-edge servo outputs with shadowed match registers.

Register-level model of UM10360 chapter 24 (PWM1). Time is integer CPU cycles; the counter
runs from PCLK = 25 MHz (4 CPU cycles per PCLK, :mod:`al5d_fw.mcu.clocking`), the timer counter
TC advances every PR + 1 PCLK periods (UM10360 24.6, PWM1TC/PWM1PR/PWM1PC).

What the model follows (UM10360 ch. 24):

- PWM1TCR (24.6.2): CE (bit 0) counts, CR (bit 1) holds TC and PC at 0 while set, PWM Enable
  (bit 3) selects PWM mode, in which "the counter resets to 1" on a match-0 reset and match
  register writes go to shadow registers. So with MR0 = 500 000 the counter runs
  1, 2, ..., 500 000, 1, ...: a PWM cycle is exactly MR0 counts (20 ms, 2 000 000 CPU cycles).
- PWM1MCR (24.6.4): MR0R (bit 1) resets TC on match 0. Interrupt bits are stored (the PWM
  interrupt is not wired); stop bits and resets on MR1..MR6 raise UnsupportedConfigurationError.
- PWM1LER (24.6.7): in PWM mode a written match value takes effect only at the next match-0
  event (the cycle start) after its LER bit is set; the last value written wins; the LER bits
  are cleared by that transfer. Outside PWM mode writes go straight to the match registers.
- Single-edge rules (24.5.1): every output rises at the cycle start unless its match value is
  0, and falls when TC reaches its match value; a value above MR0 never matches (100 % duty).
  A value equal to MR0 matches at the very instant of the rise and the clear wins (UM10360
  24.5.2 rule 4, "clear takes precedence"), so it gives 0 % duty like 0.
- After a counter reset TC counts from 0, so the first cycle start comes MR0 counts after
  counting starts and the outputs stay low until then. LER bits set during start-up (in
  timer mode, where the writes were direct) stay set until that first cycle start. An MR0
  written only in PWM mode before counting leaves MR0 = 0 effective, so the first match 0
  (and the latch) waits for TC to wrap: 2**32 counts (UM10360 24.6.2, "MR0 must be set up
  prior to the PWM being enabled").
- PWM1PCR (24.6.6): PWMENA1..6 (bits 9..14) enable the pins; double-edge selects (bits 2..6)
  raise UnsupportedConfigurationError.

DECISIONS where the manual is silent: counting starts at the CPU cycle of the TCR write (the
PCLK phase is not modelled) and a stop keeps TC and PC but drops the part of a PCLK period
already elapsed; a write to PR restarts PC at 0; a register access in the same CPU cycle as a
cycle start comes after it; outputs are low outside PWM mode and when disabled in PCR; a
counter reset leaves the output flip-flops as they are; reading MRn returns the last value
written (the shadow).

Edges are computed arithmetically from an anchor by :class:`~al5d_fw.mcu.pwm_counter.PwmCounter`
(the counter model :mod:`al5d_fw.trace.vcd` shares); the model schedules one clock event per
cycle start only while a latch is pending, so a cycle in which nothing changes costs nothing.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from fractions import Fraction
from types import MappingProxyType
from typing import NamedTuple

from al5d_fw.clock import Clock, Event
from al5d_fw.mcu.clocking import PCLK_HZ, U32_MASK, UnsupportedConfigurationError
from al5d_fw.mcu.pwm_counter import PwmCounter, output_sets, reset_counter

CHANNELS = (1, 2, 3, 4, 5, 6)
"""The PWM output channels PWM1.1 .. PWM1.6 (match registers MR1 .. MR6)."""

SERVO_MR0 = 500_000
"""The thesis's MR0 (eq. 22): 25 MHz / 50 Hz, in PWM counts."""

TCR_COUNTER_ENABLE = 1 << 0
TCR_COUNTER_RESET = 1 << 1
TCR_PWM_ENABLE = 1 << 3
_TCR_BITS = TCR_COUNTER_ENABLE | TCR_COUNTER_RESET | TCR_PWM_ENABLE

MCR_MR0_RESET = 1 << 1
"""PWM1MCR PWMMR0R: reset TC on match 0."""
_MCR_INTERRUPT_BITS = sum(1 << (3 * n) for n in range(7))
_MCR_SUPPORTED = _MCR_INTERRUPT_BITS | MCR_MR0_RESET

PCR_ENABLE_SHIFT = 8
"""PWMENAn is PCR bit 8 + n (n = 1..6)."""
_PCR_SELECT_BITS = 0x7C
_PCR_ENABLE_BITS = 0x3F << (PCR_ENABLE_SHIFT + 1)

_LER_BITS = 0x7F
_COUNTS_PER_US = PCLK_HZ // 1_000_000


@dataclass(frozen=True)
class MatchValuesTookEffect:
    """Effective match values changed at ``cycle`` (a cycle start, or a direct write)."""

    cycle: int
    values: Mapping[int, int] = field(hash=False)
    """Match register number (0 = MR0, 1..6 = channels) -> new value, PWM counts."""


@dataclass(frozen=True)
class OutputsEnabledChanged:
    """PCR output enables changed: bit n of ``mask`` is channel n (1..6)."""

    cycle: int
    mask: int


@dataclass(frozen=True)
class CounterStarted:
    """The counter starts counting at ``cycle`` from TC = ``tc``."""

    cycle: int
    tc: int


@dataclass(frozen=True)
class CounterStopped:
    """The counter stops at ``cycle`` holding TC = ``tc``."""

    cycle: int
    tc: int


@dataclass(frozen=True)
class CounterReset:
    """TCR counter reset asserted at ``cycle``: TC and PC are 0."""

    cycle: int


@dataclass(frozen=True)
class PwmModeChanged:
    """TCR PWM Enable changed at ``cycle``."""

    cycle: int
    enabled: bool


PwmEvent = (
    MatchValuesTookEffect
    | OutputsEnabledChanged
    | CounterStarted
    | CounterStopped
    | CounterReset
    | PwmModeChanged
)
PwmObserver = Callable[[PwmEvent], None]


class _Segment(NamedTuple):
    """The counter from one anchor on (:class:`PwmCounter`) and the output flip-flops at
    that anchor (``high``: bit n = channel n). Immutable, as the counter."""

    counter: PwmCounter
    high: int


def _reset_segment(cycle: int) -> _Segment:
    """Every register at its reset value 0: stopped, timer mode, MR0..MR6 = 0, MCR = 0."""
    return _Segment(reset_counter(cycle, mr0_reset=False), 0)


def _levels_after(seg: _Segment, counts: int) -> int:
    """The output flip-flops (bit n = channel n) after ``counts`` counts from the anchor."""
    counter, high = seg.counter, seg.high
    return sum(1 << n for n in CHANNELS if counter.level_after(n, counts, bool(high >> n & 1)))


def _advance(seg: _Segment, cycle: int) -> _Segment:
    """The same counter and outputs re-anchored at the last PCLK edge at or before ``cycle``."""
    counter = seg.counter
    if not counter.counting:
        return seg._replace(counter=counter.advance(cycle))
    return _Segment(counter.advance(cycle), _levels_after(seg, counter.counts_at(cycle)))


class Pwm1:
    """PWM1: registers as methods named after them, reads computed from the clock."""

    def __init__(self, clock: Clock, rank: int = 1) -> None:
        self._clock = clock
        self._rank = rank
        self._observers: list[PwmObserver] = []
        self._latch_event: Event | None = None
        self._init_registers()

    def _init_registers(self) -> None:
        """Reset values (UM10360 24.6): every PWM1 register reads 0."""
        now = self._clock.now
        self._seg = _reset_segment(now)
        self._shadow = [0] * 7
        self._mcr = 0
        self._ler = 0
        self._pcr = 0
        self._tcr = 0
        self._latch_cycle: int | None = None
        self._history_from = now

    def add_observer(self, observer: PwmObserver) -> None:
        """Call ``observer`` with every reported event, in time order."""
        self._observers.append(observer)

    def _emit(self, event: PwmEvent) -> None:
        for observer in self._observers:
            observer(event)

    # ------------------------------------------------------------ register writes

    def write_tcr(self, value: int) -> None:
        """PWM1TCR (UM10360 24.6.2): counter enable, counter reset, PWM enable."""
        self._sync()
        now = self._clock.now
        value &= _TCR_BITS
        old_seg = _advance(self._seg, now)
        old = old_seg.counter
        reset = bool(value & TCR_COUNTER_RESET)
        counting = bool(value & TCR_COUNTER_ENABLE) and not reset
        pwm_mode = bool(value & TCR_PWM_ENABLE)
        counter = old._replace(tc=0, pc=0, at_match=False) if reset else old
        counter = counter._replace(
            cycle=counter.cycle if (old.counting and counting) else now,
            counting=counting,
            pwm_mode=pwm_mode,
        )
        high = old_seg.high if pwm_mode == old.pwm_mode else 0
        reset_rises = reset and not self._tcr & TCR_COUNTER_RESET
        self._tcr = value
        self._replace_segment(_Segment(counter, high))
        self._report_tcr(old, counter, reset_rises, now)

    def _report_tcr(self, old: PwmCounter, new: PwmCounter, reset_rises: bool, now: int) -> None:
        if old.counting and not new.counting:
            self._emit(CounterStopped(now, old.tc))
        if reset_rises:
            self._emit(CounterReset(now))
        if new.pwm_mode != old.pwm_mode:
            self._emit(PwmModeChanged(now, new.pwm_mode))
        if new.counting and not old.counting:
            self._emit(CounterStarted(now, new.tc))

    def write_pr(self, value: int) -> None:
        """PWM1PR (UM10360 24.6): TC advances every value + 1 PCLK; PC restarts at 0."""
        self._sync()
        seg = _advance(self._seg, self._clock.now)
        counter = seg.counter._replace(pr=value & U32_MASK, pc=0)
        self._replace_segment(seg._replace(counter=counter))

    def write_mcr(self, value: int) -> None:
        """PWM1MCR (UM10360 24.6.4): only MR0R and the (unwired) interrupt bits."""
        if value & ~_MCR_SUPPORTED & U32_MASK:
            raise UnsupportedConfigurationError(
                f"PWM1MCR {value:#x}: only MR0 reset and interrupt bits are modelled"
            )
        self._sync()
        self._mcr = value & U32_MASK
        seg = _advance(self._seg, self._clock.now)
        counter = seg.counter._replace(mr0_reset=bool(value & MCR_MR0_RESET))
        self._replace_segment(seg._replace(counter=counter))

    def write_mr(self, register: int, value: int) -> None:
        """PWM1MRn (UM10360 24.6.7): shadowed in PWM mode, direct otherwise (PWM counts)."""
        if not 0 <= register <= 6:
            raise ValueError(f"no match register MR{register}")
        self._sync()
        value &= U32_MASK
        self._shadow[register] = value
        if self._seg.counter.pwm_mode:
            return
        seg = _advance(self._seg, self._clock.now)
        if seg.counter.match[register] == value:
            return
        self._replace_segment(_Segment(seg.counter.with_match(register, value), seg.high))
        self._emit(MatchValuesTookEffect(self._clock.now, MappingProxyType({register: value})))

    def write_ler(self, value: int) -> None:
        """PWM1LER (UM10360 24.6.7): bit n latches MRn at the next cycle start."""
        self._sync()
        self._ler = value & _LER_BITS
        self._plan_latch()

    def write_pcr(self, value: int) -> None:
        """PWM1PCR (UM10360 24.6.6): PWMENA1..6 (bits 9..14); single edge only."""
        if value & _PCR_SELECT_BITS:
            raise UnsupportedConfigurationError(f"PWM1PCR {value:#x}: double-edge PWM not modelled")
        self._sync()
        old_mask = self.enabled_mask()
        self._pcr = value & _PCR_ENABLE_BITS
        self._history_from = self._clock.now
        if self.enabled_mask() != old_mask:
            self._emit(OutputsEnabledChanged(self._clock.now, self.enabled_mask()))

    # ------------------------------------------------------------ register reads

    def read_tcr(self) -> int:
        """PWM1TCR as last written (bits 0, 1, 3)."""
        return self._tcr

    def read_tc(self) -> int:
        """PWM1TC now, computed from the clock (PWM counts)."""
        self._sync()
        return _advance(self._seg, self._clock.now).counter.tc

    def read_pc(self) -> int:
        """PWM1PC now (PCLK periods into the current count)."""
        self._sync()
        return _advance(self._seg, self._clock.now).counter.pc

    def read_pr(self) -> int:
        """PWM1PR."""
        return self._seg.counter.pr

    def read_mcr(self) -> int:
        """PWM1MCR."""
        return self._mcr

    def read_mr(self, register: int) -> int:
        """PWM1MRn: the last value written (the shadow), PWM counts."""
        return self._shadow[register]

    def read_ler(self) -> int:
        """PWM1LER: bits still waiting for a cycle start."""
        self._sync()
        return self._ler

    def read_pcr(self) -> int:
        """PWM1PCR."""
        return self._pcr

    def read_ir(self) -> int:
        """PWM1IR: always 0, the PWM interrupt is not modelled."""
        return 0

    # ------------------------------------------------------------ derived reads

    def enabled_mask(self) -> int:
        """Output enables, bit n = channel n (1..6)."""
        return self._pcr >> PCR_ENABLE_SHIFT

    def match_value(self, register: int) -> int:
        """The effective (latched) MRn now, PWM counts."""
        self._sync()
        return self._seg.counter.match[register]

    def match_values(self) -> dict[int, int]:
        """Effective MR0..MR6 now, PWM counts."""
        self._sync()
        return dict(enumerate(self._seg.counter.match))

    def output_level(self, channel: int, cycle: int) -> bool:
        """Pin level of PWM1.``channel`` at ``cycle`` (from the last register change on,
        assuming no further writes; a pending latch is included)."""
        self._sync()
        if cycle < self._history_from:
            raise ValueError(f"cycle {cycle} is before the last change at {self._history_from}")
        if not self.enabled_mask() >> channel & 1:
            return False
        seg = self._segment_for(cycle)
        counter = seg.counter
        return counter.level_after(channel, counter.counts_at(cycle), bool(seg.high >> channel & 1))

    def pulse_width_counts(self, channel: int) -> int:
        """High time per cycle the effective MRn and MR0 give in PWM mode, PWM counts.

        0 for MRn = 0 or MRn = MR0, a whole period for MRn > MR0. PCR and TCR are not
        considered (see :meth:`output_level` for the pin)."""
        self._sync()
        return self._seg.counter.pulse_counts(channel)

    def pulse_width_us(self, channel: int) -> Fraction:
        """:meth:`pulse_width_counts` in microseconds, exact (counts x (PR + 1) / 25)."""
        self._sync()
        counter = self._seg.counter
        counts = counter.pulse_counts(channel) * (counter.pr + 1)
        return Fraction(counts, _COUNTS_PER_US)

    def period_cycles(self) -> int:
        """Length of a PWM cycle with the effective MR0, CPU cycles."""
        self._sync()
        return self._seg.counter.period_cycles()

    def next_cycle_start(self, after: int | None = None) -> int | None:
        """CPU cycle of the first cycle start (match-0 event) after ``after`` (default now).

        None while the counter is stopped. Includes a pending latch's new MR0."""
        self._sync()
        cycle = self._clock.now if after is None else after
        return self._segment_for(cycle).counter.next_start_after(cycle)

    # ------------------------------------------------------------ reset

    def reset(self) -> None:
        """System reset: every register back to 0 (UM10360 24.6); reports what changes."""
        self._sync()
        now = self._clock.now
        counter = _advance(self._seg, now).counter
        if counter.counting:
            self._emit(CounterStopped(now, counter.tc))
        if counter.pwm_mode:
            self._emit(PwmModeChanged(now, False))
        if self.enabled_mask():
            self._emit(OutputsEnabledChanged(now, 0))
        changed = {n: 0 for n, value in enumerate(counter.match) if value}
        if changed:
            self._emit(MatchValuesTookEffect(now, MappingProxyType(changed)))
        self._cancel_latch()
        self._init_registers()

    # ------------------------------------------------------------ latching

    def _segment_for(self, cycle: int) -> _Segment:
        """The segment that governs ``cycle``: after a pending latch, the latched one."""
        if self._latch_cycle is not None and cycle >= self._latch_cycle:
            return self._latched(self._latch_cycle)
        return self._seg

    def _latched(self, cycle: int) -> _Segment:
        """The counter right after the match-0 event at ``cycle`` transfers the shadows.

        ``cycle`` is always the pending latch's, a match-0 event of the current segment
        (:meth:`_plan_latch` computes it from that segment and every segment change plans
        again), so the counter there is known without :func:`_advance`: TC holds MR0 (the
        value that matched), PC is 0 (a count boundary), the anchor is a match, and the
        flip-flops are what this cycle start sets with the new values (UM10360 24.5.1)."""
        counter = self._seg.counter
        ler, shadow, matched = self._ler, self._shadow, counter.match[0]
        match = tuple(shadow[n] if ler >> n & 1 else value for n, value in enumerate(counter.match))
        high = 0
        for channel in CHANNELS:
            if output_sets(match[channel], matched):
                high |= 1 << channel
        return _Segment(counter.matched_at(cycle, match), high)

    def _sync(self) -> None:
        """Apply a latch whose cycle start has come (the clock event may not have run yet)."""
        cycle = self._latch_cycle
        if cycle is None or cycle > self._clock.now:
            return
        old = self._seg.counter.match
        self._seg = self._latched(cycle)
        self._ler = 0
        self._history_from = cycle
        self._cancel_latch()
        if not self._observers:
            return
        changed = {n: v for n, v in enumerate(self._seg.counter.match) if v != old[n]}
        if changed:
            self._emit(MatchValuesTookEffect(cycle, MappingProxyType(changed)))

    def _replace_segment(self, seg: _Segment) -> None:
        self._seg = seg
        self._history_from = self._clock.now
        self._plan_latch()

    def _plan_latch(self) -> None:
        """Schedule the one clock event of the next cycle start if a latch is pending."""
        counter = self._seg.counter
        pending = self._ler and counter.counting and counter.pwm_mode
        cycle = counter.next_start_after(self._clock.now) if pending else None
        if cycle == self._latch_cycle:
            return
        self._cancel_latch()
        self._latch_cycle = cycle
        if cycle is not None:
            self._latch_event = self._clock.schedule(cycle, self._sync, self._rank)

    def _cancel_latch(self) -> None:
        if self._latch_event is not None:
            Clock.cancel(self._latch_event)
            self._latch_event = None
        self._latch_cycle = None
