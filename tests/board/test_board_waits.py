"""Event-driven waits: run_until_true / run_until_idle and scenario ``until`` jump from
activity to activity, with the results of checking every 1 ms."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest

from al5d_fw.board import Board, BoardEvent, ms
from al5d_fw.protocol import Command, Coordinate, MessageId
from al5d_fw.rtos.trace import TraceEvent
from al5d_fw.scenario import load_scenario, run_scenario

GOLDEN = Path(__file__).resolve().parents[2] / "golden"


def stepped_until(board: Board, condition: Callable[[], bool], timeout: int) -> bool:
    """The reference: check ``condition`` now and after every 1 ms run."""
    deadline = board.now + timeout
    while not condition():
        if board.now >= deadline:
            return False
        board.run_until(min(deadline, board.now + ms(1)))
    return True


def busy_board() -> Board:
    board = Board()
    board.send_message(Command(MessageId.PWMON), at=ms(5))
    board.send_message(Coordinate(MessageId.X, 260), at=ms(400))
    board.send_message(Command(MessageId.QTASKLIST), at=ms(900))
    return board


def counting_runs(board: Board) -> list[int]:
    """Replace ``board.run_until`` by a wrapper that records each target cycle."""
    calls: list[int] = []
    run_until = board.run_until

    def counted(cycle: int) -> None:
        calls.append(cycle)
        run_until(cycle)

    board.run_until = counted  # type: ignore[method-assign]
    return calls


@pytest.mark.parametrize("replies", [1, 3, 6, 40, 100])
def test_run_until_true_ends_where_1_ms_steps_end(replies: int) -> None:
    fast, slow = busy_board(), busy_board()
    calls = counting_runs(fast)
    got = fast.run_until_true(lambda: len(fast.replies) >= replies, ms(3_000))
    want = stepped_until(slow, lambda: len(slow.replies) >= replies, ms(3_000))
    assert got == want
    assert fast.now == slow.now
    assert fast.replies == slow.replies
    assert fast.tx_bytes == slow.tx_bytes
    assert len(calls) <= fast.now // ms(1)


def test_run_until_idle_skips_the_quiet_milliseconds() -> None:
    board = Board()
    board.run_for(ms(50))
    calls = counting_runs(board)
    assert not board.run_until_true(lambda: False, ms(10_000))
    assert board.now == ms(10_050)
    # an idle board's activities: SpeedControlTimer every 20 ms, LEDTask every 250 ms (ticks:
    # checked the ms after)
    assert len(calls) <= 10_000 // 20 + 10_000 // 250 + 2
    stepped = Board()
    stepped.run_for(ms(50))
    stepped_until(stepped, lambda: False, ms(10_000))
    assert stepped.now == board.now and stepped.kernel.tick_count == board.kernel.tick_count


def test_next_check_is_on_the_grid_at_or_after_the_activity() -> None:
    board = Board()
    board.run_until(ms(33) + 7)
    activity = board.next_activity()
    assert activity is not None and activity > board.now
    check = board.next_check(ms(1))
    assert (check - board.now) % ms(1) == 0
    assert check >= activity and check - ms(1) < max(activity, board.now + 1)
    with pytest.raises(ValueError, match="step"):
        board.next_check(0)


def test_nothing_but_ticks_happens_before_the_next_activity() -> None:
    kernel_events: list[TraceEvent] = []
    board = Board(trace=kernel_events.append)
    board_events: list[BoardEvent] = []
    board.subscribe(board_events.append)
    board.send_message(Command(MessageId.PWMON), at=ms(3))
    checked = 0
    while board.now < ms(1_500):
        activity = board.next_activity()
        assert activity is not None
        if activity == board.now:  # a task's code runs first thing in the next run
            board.run_until(activity + 1)
            continue
        kernel_events.clear()
        board_events.clear()
        board.run_until(activity)
        assert board_events == []
        assert {(e.kind, e.data.get("switch_requested")) for e in kernel_events} <= {("tick", 0)}
        board.run_until(activity + 1)
        checked += 1
    assert checked > 50


def test_scenario_until_runs_far_fewer_than_one_run_per_ms() -> None:
    scenario = load_scenario(GOLDEN / "pick_and_place.toml")
    calls = 0
    original = Board.run_until

    def counted(self: Board, cycle: int) -> None:
        nonlocal calls
        calls += 1
        original(self, cycle)

    Board.run_until = counted  # type: ignore[method-assign]
    try:
        summary = run_scenario(scenario, None)
    finally:
        Board.run_until = original  # type: ignore[method-assign]
    assert calls < summary.end_cycle // ms(1) // 4
