"""The virtual clock: (cycle, rank, sequence) order, cancel, reschedule, the loop's one rule
for events at the target cycle, and a read-only ``now``."""

from __future__ import annotations

import pytest

from al5d_fw.clock import Clock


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
