"""The virtual clock: (cycle, rank, sequence) order, cancel, reschedule, the loop's one rule
for events at the target cycle, and a read-only ``now``."""

from __future__ import annotations

import pytest

from al5d_fw.clock import Clock, Event


def test_events_run_in_cycle_rank_sequence_order() -> None:
    clock = Clock()
    ran: list[str] = []
    for name, cycle, rank in [("c", 20, 1), ("a", 10, 2), ("b", 10, 1), ("d", 10, 1)]:
        clock.schedule(cycle, lambda n=name: ran.append(n), rank)
    clock.run(21)
    assert ran == ["b", "d", "a", "c"]
    assert clock.now == 21
    assert clock.handled == 4


def test_events_at_the_target_cycle_stay_pending() -> None:
    clock = Clock()
    seen: list[int] = []
    event = clock.schedule(10, lambda: seen.append(clock.now))
    clock.run(10)
    assert seen == [] and clock.now == 10
    assert clock.peek() is event
    clock.run(11)
    assert seen == [10] and clock.now == 11
    assert clock.peek() is None


def test_cancel_reschedule_and_next_except() -> None:
    clock = Clock()
    first = clock.schedule(5, lambda: None)
    second = clock.schedule(7, lambda: None)
    assert clock.next_except(first) is second
    assert clock.next_except(second) is first
    Clock.cancel(first)
    assert clock.peek() is second
    assert clock.next_except(second) is None
    clock.reschedule(first, 6)
    assert clock.peek() is first


def test_an_event_scheduled_now_runs_within_the_same_run() -> None:
    clock = Clock()
    ran: list[int] = []
    clock.schedule(3, lambda: clock.schedule(3, lambda: ran.append(clock.now)))
    clock.run(4)
    assert ran == [3]


def test_time_never_goes_back_and_now_is_read_only() -> None:
    clock = Clock()
    clock.run(50)
    with pytest.raises(ValueError, match="cannot run until"):
        clock.run(49)
    with pytest.raises(ValueError, match="cannot schedule"):
        clock.schedule(49, lambda: None)
    with pytest.raises(AttributeError):
        clock.now = 60  # type: ignore[misc]
    assert clock.horizon == 50


def test_peek_second_is_a_deprecated_alias() -> None:
    clock = Clock()
    clock.schedule(5, lambda: None)
    second = clock.schedule(7, lambda: None)
    with pytest.deprecated_call():
        assert clock.peek_second() is second


class _Computations:
    """A processor that computes ``slices`` one after the other, each through
    :meth:`Clock.compute_undisturbed` when the clock lets it (marks: how each one ended)."""

    def __init__(self, clock: Clock, slices: list[int]) -> None:
        self.clock = clock
        self.slices = slices
        self.marks: list[tuple[str, int]] = []
        self.end: int | None = None

    def resume(self, now: int) -> int | None:
        if self.end is not None:
            self.marks.append(("loop", now))
        while self.slices:
            cycles = self.slices.pop(0)
            if not self.clock.compute_undisturbed(cycles):
                self.end = now + cycles
                return self.end
            now = self.clock.now
            self.marks.append(("at once", now))
        self.end = None
        return None

    def masked(self) -> bool:
        return False

    def take(self, event: Event, now: int, end: int | None) -> bool:
        event.action()
        return end == now

    def elapse(self, now: int, end: int) -> None:
        pass


def test_a_computation_no_event_can_preempt_ends_at_once() -> None:
    clock = Clock()
    ran: list[int] = []
    clock.schedule(250, lambda: ran.append(clock.now))  # exactly where the third one ends
    clock.cancel(clock.schedule(120, lambda: ran.append(-1)))
    processor = _Computations(clock, [100, 50, 100, 30, 500, 0])
    clock.attach(processor)
    clock.run(800)
    assert processor.marks == [
        ("at once", 100),
        ("at once", 150),  # the cancelled event at 120 does not count
        ("loop", 250),  # the event due at its end runs first, so the loop ran it
        ("at once", 280),
        ("at once", 780),
        ("loop", 780),  # zero cycles: left to the loop
    ]
    assert ran == [250] and clock.now == 800


def test_a_computation_to_the_horizon_is_left_to_the_loop() -> None:
    clock = Clock()
    processor = _Computations(clock, [300])
    clock.attach(processor)
    assert not clock.compute_undisturbed(10)  # outside run: now is the horizon
    clock.run(300)
    assert processor.marks == [] and clock.now == 300
    clock.run(400)
    assert processor.marks == [("loop", 300)]
