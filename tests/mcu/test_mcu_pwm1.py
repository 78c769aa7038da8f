"""PWM1 model: latch-enable semantics, single-edge rules, arithmetic edges (UM10360 ch. 24)."""

from __future__ import annotations

from fractions import Fraction

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from al5d_fw.clock import Clock
from al5d_fw.mcu import (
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
    UnsupportedConfigurationError,
)
from al5d_fw.mcu.pwm import MCR_MR0_RESET, TCR_COUNTER_ENABLE, TCR_COUNTER_RESET, TCR_PWM_ENABLE

PERIOD = 2_000_000
"""MR0 = 500 000 counts x 4 CPU cycles."""
START = 1_000
"""CPU cycle at which the test fixture starts the counter."""
T0 = START + PERIOD
"""The first cycle start: the fixture runs to it, so the start-up LER bits are spent."""
NEUTRAL = (36500, 37000, 37500, 39000, 37000, 39500)
ALL_OUTPUTS = 0x3F << 9
RUN = TCR_COUNTER_ENABLE | TCR_PWM_ENABLE


def configure(pwm: Pwm1, mr0: int = SERVO_MR0, values: tuple[int, ...] = NEUTRAL) -> None:
    """The firmware's start-up sequence: reset, timer-mode writes, PWM mode, counting."""
    pwm.write_tcr(TCR_COUNTER_RESET)
    pwm.write_pr(0)
    pwm.write_mr(0, mr0)
    pwm.write_mcr(MCR_MR0_RESET)
    for channel, value in zip(CHANNELS, values, strict=True):
        pwm.write_mr(channel, value)
    pwm.write_ler(0x7F)
    pwm.write_pcr(ALL_OUTPUTS)
    pwm.write_tcr(RUN)


@pytest.fixture
def clock() -> Clock:
    return Clock()


@pytest.fixture
def events() -> list[PwmEvent]:
    return []


@pytest.fixture
def pwm(clock: Clock, events: list[PwmEvent]) -> Pwm1:
    model = Pwm1(clock)
    clock.run(START)
    configure(model)
    clock.run(T0)
    model.add_observer(events.append)
    return model


def took_effect(events: list[PwmEvent]) -> list[tuple[int, dict[int, int]]]:
    return [(e.cycle, dict(e.values)) for e in events if isinstance(e, MatchValuesTookEffect)]


def test_cycle_is_mr0_counts_of_four_cpu_cycles(pwm: Pwm1) -> None:
    assert pwm.period_cycles() == PERIOD
    assert pwm.next_cycle_start() == T0 + PERIOD
    assert pwm.next_cycle_start(T0 + PERIOD) == T0 + 2 * PERIOD


def test_tc_is_computed_from_the_clock_and_resets_to_1(pwm: Pwm1, clock: Clock) -> None:
    clock.run(T0 + 4 * 1234 + 3)
    assert pwm.read_tc() == 1234
    clock.run(T0 + PERIOD)
    assert pwm.read_tc() == SERVO_MR0
    clock.run(T0 + PERIOD + 4)
    assert pwm.read_tc() == 1


def test_write_without_ler_never_takes_effect(
    pwm: Pwm1, clock: Clock, events: list[PwmEvent]
) -> None:
    pwm.write_mr(1, 40000)
    assert clock.peek() is None
    clock.run(T0 + 20 * PERIOD + 1)
    assert pwm.match_value(1) == 36500
    assert pwm.read_mr(1) == 40000
    assert took_effect(events) == []


def test_value_takes_effect_at_the_cycle_start_after_ler(
    pwm: Pwm1, clock: Clock, events: list[PwmEvent]
) -> None:
    clock.run(T0 + PERIOD // 2)
    pwm.write_mr(2, 45000)
    pwm.write_ler(1 << 2)
    start = T0 + PERIOD
    assert pwm.read_ler() == 1 << 2
    clock.run(start - 1)
    assert pwm.match_value(2) == 37000
    clock.run(start + 1)
    assert pwm.match_value(2) == 45000
    assert pwm.read_ler() == 0
    assert took_effect(events) == [(start, {2: 45000})]
    assert pwm.output_level(2, start + 4 * 45000 - 1)
    assert not pwm.output_level(2, start + 4 * 45000)


def test_ler_before_the_write_latches_the_last_value(pwm: Pwm1, clock: Clock) -> None:
    pwm.write_ler(1 << 3)
    pwm.write_mr(3, 41000)
    clock.run(T0 + PERIOD + 1)
    assert pwm.match_value(3) == 41000


def test_two_writes_in_one_cycle_only_the_last_takes_effect(
    pwm: Pwm1, clock: Clock, events: list[PwmEvent]
) -> None:
    pwm.write_mr(1, 20000)
    pwm.write_ler(1 << 1)
    pwm.write_mr(1, 30000)
    pwm.write_ler(1 << 1)
    clock.run(T0 + 3 * PERIOD + 1)
    assert took_effect(events) == [(T0 + PERIOD, {1: 30000})]


def test_ler_is_cleared_so_a_later_write_needs_it_again(pwm: Pwm1, clock: Clock) -> None:
    pwm.write_mr(4, 20000)
    pwm.write_ler(1 << 4)
    clock.run(T0 + PERIOD + 10 + 1)
    pwm.write_mr(4, 25000)
    clock.run(T0 + 5 * PERIOD + 1)
    assert pwm.match_value(4) == 20000


def test_only_changed_channels_are_reported(
    pwm: Pwm1, clock: Clock, events: list[PwmEvent]
) -> None:
    for channel, value in zip(CHANNELS, NEUTRAL, strict=True):
        pwm.write_mr(channel, value + (100 if channel == 5 else 0))
    pwm.write_ler(0x7F)
    clock.run(T0 + PERIOD + 1)
    assert took_effect(events) == [(T0 + PERIOD, {5: 37100})]


def test_a_pending_latch_costs_one_clock_event(pwm: Pwm1, clock: Clock) -> None:
    pwm.write_mr(1, 20000)
    pwm.write_ler(0x02)
    pwm.write_mr(2, 20000)
    pwm.write_ler(0x06)
    handled = clock.handled
    clock.run(T0 + 10 * PERIOD + 1)
    assert clock.handled - handled == 1


def test_pulse_width_in_us_is_match_over_25(pwm: Pwm1, clock: Clock) -> None:
    assert pwm.pulse_width_us(1) == 1460
    assert pwm.pulse_width_counts(6) == 39500
    pwm.write_mr(1, 36501)
    pwm.write_ler(0x02)
    clock.run(T0 + PERIOD + 1)
    assert pwm.pulse_width_us(1) == Fraction(36501, 25)


def test_single_edge_waveform_rises_at_start_falls_at_match(pwm: Pwm1) -> None:
    start = T0 + 7 * PERIOD
    fall = start + 4 * 36500
    assert pwm.output_level(1, start)
    assert pwm.output_level(1, fall - 1)
    assert not pwm.output_level(1, fall)
    assert not pwm.output_level(1, start - 1)


def test_zero_mr0_and_above_mr0(pwm: Pwm1, clock: Clock) -> None:
    pwm.write_mr(1, 0)
    pwm.write_mr(2, SERVO_MR0)
    pwm.write_mr(3, SERVO_MR0 + 1)
    pwm.write_mr(4, SERVO_MR0 - 1)
    pwm.write_ler(0x1E)
    clock.run(T0 + PERIOD + 1)
    start = T0 + 3 * PERIOD
    samples = [start + k * 4 * 50_000 for k in range(10)] + [start + PERIOD - 1]
    assert not any(pwm.output_level(1, c) for c in samples), "0 %: never rises"
    assert not any(pwm.output_level(2, c) for c in samples), "MR0: the clear wins"
    assert all(pwm.output_level(3, c) for c in samples), "above MR0: 100 %"
    assert pwm.output_level(4, start + PERIOD - 5) and not pwm.output_level(4, start + PERIOD - 1)
    assert [pwm.pulse_width_counts(n) for n in (1, 2, 3, 4)] == [0, 0, SERVO_MR0, SERVO_MR0 - 1]


def test_mr0_change_takes_effect_at_a_cycle_start(pwm: Pwm1, clock: Clock) -> None:
    pwm.write_mr(0, 400_000)
    pwm.write_ler(0x01)
    first = T0 + PERIOD
    assert pwm.next_cycle_start(first) == first + 1_600_000
    clock.run(first + 1)
    assert pwm.period_cycles() == 1_600_000
    assert pwm.next_cycle_start() == first + 1_600_000


def test_mr0_written_in_pwm_mode_before_counting_waits_for_a_wrap(clock: Clock) -> None:
    """UM10360 24.6.2: MR0 must be set before PWM mode, else no match-0 event latches it."""
    pwm = Pwm1(clock)
    pwm.write_tcr(TCR_PWM_ENABLE)
    pwm.write_mcr(MCR_MR0_RESET)
    pwm.write_mr(0, SERVO_MR0)
    pwm.write_ler(0x01)
    pwm.write_tcr(RUN)
    assert pwm.next_cycle_start() == 4 * 2**32


def test_counter_reset_stop_and_restart(pwm: Pwm1, clock: Clock, events: list[PwmEvent]) -> None:
    clock.run(T0 + 400)
    pwm.write_tcr(TCR_PWM_ENABLE)
    clock.run(T0 + 4000)
    assert pwm.read_tc() == 100
    assert pwm.next_cycle_start() is None
    pwm.write_tcr(RUN)
    clock.run(T0 + 4000 + 40)
    assert pwm.read_tc() == 110
    pwm.write_tcr(TCR_COUNTER_RESET | RUN)
    clock.run(T0 + 10_000)
    assert pwm.read_tc() == 0
    pwm.write_tcr(RUN)
    assert pwm.next_cycle_start() == T0 + 10_000 + PERIOD
    assert events == [
        CounterStopped(T0 + 400, 100),
        CounterStarted(T0 + 4000, 100),
        CounterStopped(T0 + 4040, 110),
        CounterReset(T0 + 4040),
        CounterStarted(T0 + 10_000, 0),
    ]


def test_output_enables(pwm: Pwm1, events: list[PwmEvent]) -> None:
    high = T0 + 3 * PERIOD + 8
    assert pwm.output_level(2, high)
    pwm.write_pcr(ALL_OUTPUTS & ~(1 << 10))
    assert not pwm.output_level(2, high)
    assert pwm.output_level(1, high)
    pwm.write_pcr(ALL_OUTPUTS & ~(1 << 10))
    assert events == [OutputsEnabledChanged(T0, 0b1111010)]


def test_the_1000th_period_needs_no_clock_event(pwm: Pwm1, clock: Clock) -> None:
    start_1000 = T0 + 1000 * PERIOD
    clock.run(T0 + 1)  # the configuration's latch at T0
    handled = clock.handled
    clock.run(start_1000 + 101)
    assert clock.handled == handled
    assert pwm.next_cycle_start(start_1000 - 1) == start_1000
    assert pwm.read_tc() == 25
    assert pwm.output_level(6, start_1000 + 4 * 39500 - 1)
    assert not pwm.output_level(6, start_1000 + 4 * 39500)


def test_a_late_clock_event_still_latches_at_its_cycle_start(
    pwm: Pwm1, clock: Clock, events: list[PwmEvent]
) -> None:
    pwm.write_mr(1, 20000)
    pwm.write_ler(0x02)
    clock.run(T0 + PERIOD + 500)
    pwm.write_mr(1, 30000)
    assert pwm.match_value(1) == 20000
    clock.run(T0 + 3 * PERIOD + 1)
    assert took_effect(events) == [(T0 + PERIOD, {1: 20000})]


def test_outputs_stay_low_until_the_first_cycle_start(clock: Clock) -> None:
    pwm = Pwm1(clock)
    configure(pwm)
    assert not any(pwm.output_level(1, c) for c in (0, 8, 4 * 36500, PERIOD - 1))
    assert pwm.output_level(1, PERIOD)


def test_ler_written_at_start_up_stays_set_until_the_first_cycle_start(clock: Clock) -> None:
    """Start-up writes in timer mode are direct, but their LER bits wait for a match 0."""
    pwm = Pwm1(clock)
    configure(pwm)
    assert pwm.read_ler() == 0x7F
    clock.run(PERIOD // 2)
    pwm.write_mr(1, 20000)
    clock.run(PERIOD + 1)
    assert (pwm.match_value(1), pwm.read_ler()) == (20000, 0)


def test_unmodelled_settings_are_refused(pwm: Pwm1) -> None:
    with pytest.raises(UnsupportedConfigurationError):
        pwm.write_pcr(ALL_OUTPUTS | 1 << 2)
    with pytest.raises(UnsupportedConfigurationError):
        pwm.write_mcr(MCR_MR0_RESET | 1 << 2)
    with pytest.raises(ValueError, match="MR7"):
        pwm.write_mr(7, 1)


def test_reset_returns_every_register_to_0(pwm: Pwm1, clock: Clock, events: list[PwmEvent]) -> None:
    clock.run(T0 + 40)
    pwm.write_ler(0x02)
    pwm.reset()
    assert (pwm.read_tcr(), pwm.read_tc(), pwm.read_pcr(), pwm.read_ler(), pwm.read_mcr()) == (
        0,
        0,
        0,
        0,
        0,
    )
    assert pwm.match_values() == dict.fromkeys(range(7), 0)
    assert clock.peek() is None
    assert events[:3] == [
        CounterStopped(T0 + 40, 10),
        PwmModeChanged(T0 + 40, False),
        OutputsEnabledChanged(T0 + 40, 0),
    ]


# ----------------------------------------------------------------- stepped reference


def stepped(
    mr0: int, values: list[int], pr: int, change: tuple[int, int, int], cycles: int
) -> tuple[list[int], list[int]]:
    """A naive PCLK-by-PCLK PWM1: (TC, output bits) at every CPU cycle from the start.

    ``change`` = (cycle, register, value): written with its LER bit at that cycle."""
    match = [mr0, *values]
    shadow, ler = list(match), 0
    tc = pc = levels = 0
    reset_pending = False
    tcs, outs = [], []
    for cycle in range(cycles):
        if cycle and cycle % 4 == 0:
            pc += 1
            if pc > pr:
                pc = 0
                tc = 1 if reset_pending else tc + 1
                reset_pending = False
                if tc == match[0]:
                    for n in range(7):
                        if ler >> n & 1:
                            match[n] = shadow[n]
                    ler, reset_pending = 0, True
                    levels = sum(1 << n for n in CHANNELS if match[n] != 0)
                levels &= ~sum(1 << n for n in CHANNELS if match[n] == tc)
        if cycle == change[0]:
            shadow[change[1]] = change[2]
            ler |= 1 << change[1]
        tcs.append(tc)
        outs.append(levels)
    return tcs, outs


@settings(max_examples=60, deadline=None)
@given(
    mr0=st.integers(1, 9),
    values=st.lists(st.integers(0, 11), min_size=6, max_size=6),
    pr=st.integers(0, 2),
    change_at=st.integers(0, 200),
    register=st.integers(0, 6),
    new=st.integers(1, 11),
)
def test_arithmetic_edges_match_a_stepped_counter(
    mr0: int, values: list[int], pr: int, change_at: int, register: int, new: int
) -> None:
    cycles = 400
    tcs, outs = stepped(mr0, values, pr, (change_at, register, new), cycles)
    clock = Clock()
    pwm = Pwm1(clock)
    configure(pwm, mr0, tuple(values))
    pwm.write_pr(pr)
    for cycle in range(cycles):
        clock.run(cycle)
        if cycle == change_at:
            pwm.write_mr(register, new)
            pwm.write_ler(1 << register)
        got = sum(1 << n for n in CHANNELS if pwm.output_level(n, cycle))
        assert (pwm.read_tc(), got) == (tcs[cycle], outs[cycle]), f"cycle {cycle}"
