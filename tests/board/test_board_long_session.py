"""Issue 19 F1: a board that talks for hours holds constant memory (bounded histories).

Before, Board.replies and Board.tx_bytes kept every reply and byte: 2000 QTASKLIST
requests left 2002 replies and 208 034 bytes held, and a GUI left attached grew without end.
"""

from __future__ import annotations

import gc
import tracemalloc

import pytest

from al5d_fw.board import KEEP_REPLIES, KEEP_TX_BYTES, Board, ms
from al5d_fw.history import DroppedError
from al5d_fw.protocol import Command, Coordinate, FreeHeap, Message, MessageId, TaskList

QUERY_EVERY = ms(1_000)
"""One query per second of virtual time, as a GUI polling the board."""
QUERIES: tuple[Message, ...] = (
    Command(MessageId.QTASKLIST),
    Command(MessageId.QFREEHEAP),
    Coordinate(MessageId.X, 250),
    Coordinate(MessageId.X, 260),
)


def _task_lists(board: Board, count: int) -> None:
    for _ in range(count):
        board.send_message(Command(MessageId.QTASKLIST))
        assert board.run_until_idle(ms(1_000))


def test_2000_task_lists_keep_the_latest_and_count_every_one() -> None:
    board = Board()
    _task_lists(board, 2_000)
    assert len(board.replies) == 2_002  # XYZABG and ANGLES at power-on, then the lists
    assert KEEP_REPLIES <= len(board.replies.kept()) <= KEEP_REPLIES + KEEP_REPLIES // 8
    assert isinstance(board.replies[-1].message, TaskList)
    assert len(board.tx_bytes) > 200_000
    assert len(board.tx_bytes[board.tx_bytes.first :]) <= KEEP_TX_BYTES + KEEP_TX_BYTES // 8
    with pytest.raises(DroppedError, match="reply 0 was dropped"):
        board.replies[0]


def test_keep_none_keeps_every_reply_and_byte() -> None:
    board = Board(keep_replies=None, keep_tx_bytes=None)
    _task_lists(board, 1_200)
    assert len(board.replies.kept()) == len(board.replies) == 1_202
    assert len(bytes(board.tx_bytes)) == len(board.tx_bytes)


def test_replies_since_a_position_survive_the_trimming() -> None:
    board = Board(keep_replies=8)
    _task_lists(board, 20)
    before = len(board.replies)
    board.send_message(Command(MessageId.QFREEHEAP))
    assert board.run_until_idle(ms(1_000))
    assert board.messages(before) == [FreeHeap(3008)]


def _traced_after_gc() -> int:
    gc.collect()
    return tracemalloc.get_traced_memory()[0]


def test_a_simulated_hour_of_queries_holds_flat_memory() -> None:
    """One query a second for an hour; tracemalloc from minute 19 on. By minute 40 every
    reply kept was allocated after the start of tracing, so minute 60 must hold no more
    than minute 40 plus the histories' slack (1/8 of what they keep)."""
    board = Board()
    board.send_message(Command(MessageId.PWMON))
    marks: dict[int, int] = {}
    try:
        for second in range(3_600):
            if second == 19 * 60:
                tracemalloc.start()
            if second in (40 * 60, 60 * 60 - 1):
                marks[second // 60] = _traced_after_gc()
            board.send_message(QUERIES[second % len(QUERIES)])
            board.run_until(board.now + QUERY_EVERY)
    finally:
        tracemalloc.stop()
    assert len(board.replies) > 3_600  # one per query, and the power-on ones
    growth = marks[59] - marks[40]
    assert growth < 96 * 1024, f"{growth} bytes more held after 19 more minutes"
