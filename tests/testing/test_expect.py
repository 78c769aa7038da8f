"""The expectation helpers (al5d_fw.expect) on a Board in virtual time and on a Client of a
served board on the wall clock: the cursor, patterns, failure texts, idle and health."""

from __future__ import annotations

import time
from collections.abc import Iterator

import pytest

from al5d_fw.board import Board, ms
from al5d_fw.expect import ExpectationError, match_diff, matches
from al5d_fw.host.client import Client
from al5d_fw.protocol import (
    Angles,
    Command,
    Coordinate,
    Logger,
    MessageId,
    Pose,
    Program,
    ProgramCommand,
)
from al5d_fw.testing.fixtures import Served

START_POSE = Pose(304, 0, 215, 0, 0, 22)
START_ANGLES = Angles(0, -90, 90, 0, 0, 22)
UNREACHABLE_LOOP = Program([ProgramCommand(900, 0, 100, 0, 0, 22, 100, 0)])
"""One unreachable command: run CYCLIC, it floods LOGGER (a flaw of the firmware as built)."""


@pytest.fixture
def board() -> Iterator[Board]:
    with Board() as fresh:
        assert fresh.run_until_idle(ms(100))
        fresh.mark()
        yield fresh


def test_wait_for_reply_passes_over_what_comes_before(board: Board) -> None:
    board.send_message(Command(MessageId.PWMON))
    assert board.wait_for_reply(MessageId.ANGLES, within=ms(500)) == START_ANGLES
    with pytest.raises(ExpectationError, match=r"no XYZABG within 100\.000 ms") as failure:
        board.wait_for_reply(MessageId.XYZABG, within=ms(100))
    assert "received instead: nothing" in str(failure.value)


def test_the_cursor_starts_after_the_start_up(board: Board) -> None:
    assert len(board.replies) == 2
    assert board.mark() == 2
    with pytest.raises(ExpectationError, match="no ANGLES"):
        board.wait_for_reply(MessageId.ANGLES, within=ms(50))


def test_expect_logger_finds_the_text_and_lists_what_came_instead(board: Board) -> None:
    board.send_message(Coordinate(MessageId.X, 900))
    logger = board.expect_logger("out of reach", within=ms(50))
    assert logger == Logger("out of reach: too far (cos gamma < -1)")
    board.send_message(Coordinate(MessageId.X, 250))
    with pytest.raises(ExpectationError) as failure:
        board.expect_logger("out of reach", within=ms(100))
    assert str(failure.value).splitlines()[1:] == [
        "received instead (1):",
        "  ANGLES q0=0 q1=-112 q2=109 q3=3 q4=0 q5=22",
    ]


def test_expect_no_logger(board: Board) -> None:
    board.send_message(Coordinate(MessageId.X, 250))
    board.expect_no_logger(within=ms(200))
    before = board.now
    board.send_message(Coordinate(MessageId.Y, 900))
    with pytest.raises(ExpectationError, match=r"LOGGER within 50\.000 ms, none expected"):
        board.expect_no_logger(within=ms(50))
    assert board.now == before + ms(50)


def test_expect_matches_takes_ids_messages_and_wildcards(board: Board) -> None:
    board.send_message(Command(MessageId.PWMON))
    board.send_message(Coordinate(MessageId.X, 250))
    got = board.expect_matches(START_POSE, MessageId.ANGLES, "ANGLES q0=0 q1=-112 *")
    assert got[:2] == [START_POSE, START_ANGLES]
    board.send_message(Command(MessageId.QFREEHEAP))
    board.expect_matches("FREEHEAP free_bytes=*")


def test_a_mismatch_shows_only_the_misfits(board: Board) -> None:
    board.send_message(Command(MessageId.PWMON))
    with pytest.raises(ExpectationError) as failure:
        board.expect_matches(MessageId.XYZABG, "ANGLES q0=5 *", MessageId.FREEHEAP, within=ms(200))
    lines = str(failure.value).splitlines()
    assert lines[0] == "board at 240.000 ms: expected 3 messages within 200.000 ms: 2 came"
    assert lines[3:] == [
        "@@ -1,3 +1,2 @@",
        " XYZABG x=304 y=0 z=215 alpha=0 beta=0 grip=22",
        "-ANGLES q0=5 *",
        "-FREEHEAP*",
        "+ANGLES q0=0 q1=-90 q2=90 q3=0 q4=0 q5=22",
    ]
    board.expect_matches(MessageId.XYZABG, MessageId.ANGLES)  # a failure consumes nothing


def test_a_cursor_older_than_the_kept_replies_is_said() -> None:
    with Board(keep_replies=8) as board:
        board.run_until_idle(ms(100))
        for _ in range(12):
            board.send_message(Command(MessageId.QFREEHEAP))
        assert board.run_until_idle(ms(1000))
        assert board.replies.first > 0, "the start-up replies were dropped"
        with pytest.raises(ExpectationError, match="of them are no longer kept"):
            board.expect_matches(*["*"] * 8)


def test_expect_idle_says_what_keeps_the_board_busy(board: Board) -> None:
    board.send_message(Command(MessageId.PWMON))
    board.send_message(Coordinate(MessageId.X, 200))
    with pytest.raises(ExpectationError) as failure:
        board.expect_idle(within=ms(45))
    assert "not idle within 45.000 ms:" in str(failure.value)
    assert "  the servos are moving to their targets" in str(failure.value).splitlines()
    board.expect_idle()
    assert board.busy() == [] and board.idle()


def test_idle_is_busy_empty_along_a_run(board: Board) -> None:
    board.send_message(Command(MessageId.PWMON))
    board.send_message(Command(MessageId.CYCLIC))
    board.send_message(UNREACHABLE_LOOP)
    seen = set()
    for _ in range(300):
        board.run_for(ms(1))
        seen.update(board.busy())
        assert board.idle() == (not board.busy())
    assert "task AUTO is not waiting for a program" in seen


def test_expect_healthy_lists_the_crossings_and_allows_some(board: Board) -> None:
    assert board.expect_healthy().crossings == ()
    board.send_message(Command(MessageId.CYCLIC))
    board.send_message(UNREACHABLE_LOOP)
    board.run_for(ms(2000))
    with pytest.raises(ExpectationError) as failure:
        board.expect_healthy()
    text = str(failure.value)
    assert "health limit(s) crossed:" in text.splitlines()[0]
    assert "  logger-flood: LOGGER:" in text
    assert "health over 2" in text, "the whole report follows"
    with pytest.raises(ExpectationError, match="1 health limit"):
        board.expect_healthy(allow={"starvation"})
    assert board.expect_healthy(allow={"starvation", "logger-flood"}).loggers > 10


def test_the_virtual_time_helpers_never_read_the_wall_clock(
    board: Board, monkeypatch: pytest.MonkeyPatch
) -> None:
    def wall(*args: object) -> float:
        raise AssertionError("a virtual-time helper read the wall clock")

    for name in ("sleep", "monotonic", "time", "perf_counter"):
        monkeypatch.setattr(time, name, wall)
    board.send_message(Command(MessageId.PWMON))
    board.wait_for_reply(MessageId.ANGLES)
    board.expect_no_logger(within=ms(5000))
    board.expect_idle()
    with pytest.raises(ExpectationError):
        board.wait_for_reply(MessageId.FREEHEAP, within=ms(3000))
    assert board.now > ms(8000)


def test_bad_arguments_are_told(board: Board) -> None:
    with pytest.raises(ValueError, match="within must be CPU cycles >= 0"):
        board.wait_for_reply(MessageId.ANGLES, within=-1)
    with pytest.raises(TypeError, match="message_id must be a MessageId, not str"):
        board.wait_for_reply("ANGLES")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="at least one pattern"):
        board.expect_matches()
    with pytest.raises(TypeError, match="a pattern is a MessageId, a typed message or a text"):
        board.expect_matches(22)  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="text must be a str"):
        board.expect_logger(None)  # type: ignore[arg-type]


def test_patterns_and_the_diff() -> None:
    assert matches(MessageId.ANGLES, START_ANGLES)
    assert not matches(MessageId.XYZABG, START_ANGLES)
    assert matches("ANGLES q0=0 *", START_ANGLES)
    assert not matches("ANGLES q0=1 *", START_ANGLES)
    assert matches(START_ANGLES, Angles(0, -90, 90, 0, 0, 22))
    assert match_diff([MessageId.ANGLES], [START_ANGLES]) == []


def test_a_client_expects_what_any_call_received(al5d_client: Client) -> None:
    assert al5d_client.power_on().ok
    assert al5d_client.wait_for_reply(MessageId.ANGLES) == START_ANGLES
    al5d_client.x(900)
    al5d_client.expect_logger("too far")
    al5d_client.expect_no_logger(within=ms(200))
    started = time.monotonic()
    with pytest.raises(ExpectationError) as failure:
        al5d_client.wait_for_reply(MessageId.FREEHEAP, within=ms(300))
    assert time.monotonic() - started >= 0.3, "a client waits on the wall clock"
    assert str(failure.value).startswith(f"client {al5d_client.url}: no FREEHEAP within 300")


def test_a_client_sees_a_flooding_board_busy_and_the_served_board_unhealthy(
    al5d_client: Client, al5d_served: Served
) -> None:
    al5d_served.expect_healthy()
    al5d_client.cyclic()
    al5d_client.send_program(UNREACHABLE_LOOP)
    with pytest.raises(ExpectationError, match="bytes kept coming"):
        al5d_client.expect_idle(within=ms(1500))
    with pytest.raises(ExpectationError, match=r"(?s)served board at socket://.*logger-flood"):
        al5d_served.expect_healthy(allow={"starvation"})
    al5d_client.start_position()
    al5d_client.expect_idle(within=ms(2000))
    assert al5d_client.received.kept()[-2:] == [START_POSE, START_ANGLES]
