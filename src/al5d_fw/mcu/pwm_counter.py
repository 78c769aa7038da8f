"""PWM1's timer counter as integer arithmetic: the one model of :mod:`al5d_fw.mcu.pwm` and
:mod:`al5d_fw.trace.vcd` (UM10360 ch. 24).

Units: ``cycle`` values are CPU cycles at 100 MHz (the virtual clock); PC counts PCLK periods
(25 MHz, :data:`~al5d_fw.mcu.clocking.PCLK_DIVIDER` = 4 CPU cycles each); TC and the match
values are PWM counts, one every PR + 1 PCLK periods (25 MHz with PR = 0). TC and the match
registers are 32 bits wide.

The counting rules (UM10360 24.6.2, 24.6.4): TC runs base + 1, base + 2, ... until it equals
MR0, the match-0 event (a PWM cycle start); with MR0R set the next count resets it, to 1 in
PWM mode ("the counter resets to 1") and to 0 otherwise, so a PWM cycle is exactly MR0 counts;
without MR0R TC counts on past MR0 and wraps at 2**32. The single-edge outputs (24.5.1) rise
at a cycle start unless their match value is 0 or the MR0 that matched (:func:`output_sets`)
and clear when TC reaches their match value, so a value above MR0 never clears.
"""

from __future__ import annotations

from typing import NamedTuple

from al5d_fw.mcu.clocking import PCLK_DIVIDER, U32_MASK

WRAP = 1 << 32
"""Counts until a 32-bit TC comes back to the same value."""


def output_sets(value: int, matched: int) -> bool:
    """Whether a channel with match ``value`` goes high at a cycle start of MR0 ``matched``.

    Not for 0, and not for MR0 itself: that match clears at the very instant of the rise and
    the clear wins (UM10360 24.5.2 rule 4), so both give 0 % duty."""
    return value not in (0, matched)


class PwmCounter(NamedTuple):
    """The counter from one anchor on while no register changes: every edge follows from it.

    ``cycle`` is a PCLK edge of the counter's grid (or where the counter stopped or started),
    CPU cycles; ``tc`` (PWM counts) and ``pc`` (PCLK periods) are TC and PC there;
    ``at_match`` says the anchor is a processed match-0 event (the next count resets TC);
    ``match`` the effective MR0..MR6 (PWM counts); ``pr`` PR; ``mr0_reset`` MCR's MR0R bit;
    ``pwm_mode`` TCR's PWM Enable; ``counting`` TCR's counter enable (and no reset).
    Immutable: a register change makes a new one (``_replace``; the hot paths below build
    theirs field by field, several times faster).
    """

    cycle: int
    tc: int
    pc: int
    at_match: bool
    match: tuple[int, ...]
    pr: int
    mr0_reset: bool
    pwm_mode: bool
    counting: bool

    def after_match(self) -> int:
        """TC after the count that follows a match-0 event, PWM counts."""
        if self.mr0_reset:
            return 1 if self.pwm_mode else 0
        return (self.match[0] + 1) & U32_MASK

    def period(self) -> int:
        """Counts from one match-0 event to the next (MR0 in PWM mode)."""
        return 1 + ((self.match[0] - self.after_match()) % WRAP)

    def period_cycles(self) -> int:
        """CPU cycles from one match-0 event to the next (a count is PR + 1 PCLK periods)."""
        return self.period() * (self.pr + 1) * PCLK_DIVIDER

    def _base(self) -> int:
        """TC "before" count 1: TC after count j (before the first match) is base + j."""
        return self.after_match() - 1 if self.at_match else self.tc

    def counts_to(self, value: int) -> int:
        """The count (>= 1) after the anchor at which TC first equals ``value``."""
        return ((value - self._base() - 1) % WRAP) + 1

    def counts_after_start(self, value: int) -> int:
        """The count (>= 1) after a match-0 event at which TC first equals ``value``: where
        a pulse of match ``value`` ends, if that comes before the next match-0 event."""
        return ((value - self.after_match()) % WRAP) + 1

    def counts_at(self, cycle: int) -> int:
        """Counts completed between the anchor and CPU cycle ``cycle`` (inclusive)."""
        if not self.counting or cycle <= self.cycle:
            return 0
        return (self.pc + (cycle - self.cycle) // PCLK_DIVIDER) // (self.pr + 1)

    def count_cycle(self, count: int) -> int:
        """CPU cycle of the anchor's ``count``-th count."""
        return self.cycle + PCLK_DIVIDER * (count * (self.pr + 1) - self.pc)

    def fall_count(self, channel: int) -> int | None:
        """The count after the anchor at which TC reaches MRn of ``channel`` before the next
        match-0 event (where a high output clears); None if it does not."""
        clear = self.counts_to(self.match[channel])
        return clear if clear < self.counts_to(self.match[0]) else None

    def tc_after(self, counts: int) -> int:
        """TC after ``counts`` counts from the anchor, PWM counts."""
        first = self.counts_to(self.match[0])
        if counts < first:
            return self.tc if counts == 0 else (self._base() + counts) & U32_MASK
        offset = (counts - first) % self.period()
        return self.match[0] if offset == 0 else (self.after_match() + offset - 1) & U32_MASK

    def level_after(self, channel: int, counts: int, high: bool) -> bool:
        """Output flip-flop of ``channel`` after ``counts`` counts, ``high`` at the anchor
        (single edge; low outside PWM mode)."""
        if not self.pwm_mode:
            return False
        first = self.counts_to(self.match[0])
        if counts < first:
            fall = self.fall_count(channel)
            return high and (fall is None or counts < fall)
        offset = (counts - first) % self.period()
        value = self.match[channel]
        return output_sets(value, self.match[0]) and offset < self.counts_after_start(value)

    def pulse_counts(self, channel: int) -> int:
        """High time per PWM cycle in PWM mode of the effective MRn and MR0, PWM counts: 0
        for MRn = 0 or MRn = MR0, a whole period for MRn > MR0."""
        pwm = self._replace(pwm_mode=True)
        value = pwm.match[channel]
        if not output_sets(value, pwm.match[0]):
            return 0
        return min(pwm.counts_after_start(value), pwm.period())

    def advance(self, cycle: int) -> PwmCounter:
        """The same counter re-anchored at the last PCLK edge at or before CPU cycle ``cycle``
        (a stopped counter keeps TC and PC)."""
        if not self.counting:
            return self._replace(cycle=max(cycle, self.cycle))
        ticks = (cycle - self.cycle) // PCLK_DIVIDER
        position = self.pc + ticks
        counts = position // (self.pr + 1)
        first = self.counts_to(self.match[0])
        at_match = (counts == 0 and self.at_match) or (
            counts >= first and (counts - first) % self.period() == 0
        )
        return PwmCounter(
            self.cycle + PCLK_DIVIDER * ticks,
            self.tc_after(counts),
            position % (self.pr + 1),
            at_match,
            self.match,
            self.pr,
            self.mr0_reset,
            self.pwm_mode,
            self.counting,
        )

    def matched_at(self, cycle: int, match: tuple[int, ...] | None = None) -> PwmCounter:
        """The counter right after its match-0 event at CPU cycle ``cycle``: TC holds the MR0
        that matched, PC is 0 (a count boundary), the anchor is a match; ``match``: the
        effective MR0..MR6 from then on (the latched shadows), if they changed."""
        return PwmCounter(
            cycle,
            self.match[0],
            0,
            True,
            self.match if match is None else match,
            self.pr,
            self.mr0_reset,
            self.pwm_mode,
            self.counting,
        )

    def with_match(self, register: int, value: int) -> PwmCounter:
        """The counter with MR``register`` (0..6) at ``value``, PWM counts."""
        match = self.match
        return PwmCounter(
            self.cycle,
            self.tc,
            self.pc,
            self.at_match,
            (*match[:register], value, *match[register + 1 :]),
            self.pr,
            self.mr0_reset,
            self.pwm_mode,
            self.counting,
        )

    def first_start(self) -> int | None:
        """CPU cycle of the first match-0 event after the anchor; None while stopped."""
        if not self.counting:
            return None
        return self.count_cycle(self.counts_to(self.match[0]))

    def last_start_at(self, cycle: int) -> int | None:
        """CPU cycle of the last match-0 event at or before ``cycle`` (on the grid of one
        every period from :meth:`first_start`); None if there is none or while stopped."""
        first = self.first_start()
        if first is None or cycle < first:
            return None
        step = self.period_cycles()
        return first + (cycle - first) // step * step

    def next_start_after(self, cycle: int) -> int | None:
        """CPU cycle of the first match-0 event strictly after ``cycle``; None while stopped."""
        first = self.first_start()
        if first is None or cycle < first:
            return first
        step = self.period_cycles()
        return first + ((cycle - first) // step + 1) * step


def reset_counter(cycle: int, mr0_reset: bool) -> PwmCounter:
    """The counter of registers at their reset values from CPU cycle ``cycle``: stopped,
    timer mode, TC = PC = PR = 0, MR0..MR6 = 0; ``mr0_reset``: MCR's MR0R bit."""
    return PwmCounter(
        cycle=cycle,
        tc=0,
        pc=0,
        at_match=False,
        match=(0,) * 7,
        pr=0,
        mr0_reset=mr0_reset,
        pwm_mode=False,
        counting=False,
    )
