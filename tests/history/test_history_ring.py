"""al5d_fw.history: bounded histories read at absolute positions, against a full list."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from al5d_fw.history import ByteHistory, DroppedError, History


def _filled(keep: int | None, count: int) -> tuple[History[int], list[int]]:
    history = History[int](keep, "reply")
    every = list(range(100, 100 + count))
    for item in every:
        history.append(item)
    return history, every


@settings(max_examples=300, deadline=None)
@given(
    keep=st.integers(1, 12),
    count=st.integers(0, 60),
    start=st.integers(-70, 70) | st.none(),
    stop=st.integers(-70, 70) | st.none(),
    step=st.sampled_from([None, 1, 2, -1]),
)
def test_a_slice_is_the_full_lists_or_refused(
    keep: int, count: int, start: int | None, stop: int | None, step: int | None
) -> None:
    history, every = _filled(keep, count)
    assert len(history) == count
    assert history.dropped == history.first <= max(0, count - keep)
    assert count <= keep or history.first >= count - keep - keep // 8
    assert len(history.kept()) <= keep + keep // 8
    assert history.kept() == every[history.first :]
    window = slice(start, stop, step)
    positions = range(count)[window]
    if positions and min(positions) < history.first:
        with pytest.raises(DroppedError, match="was dropped"):
            history[window]
    else:
        assert history[window] == every[window]


@settings(max_examples=300, deadline=None)
@given(keep=st.integers(1, 12), count=st.integers(0, 60), index=st.integers(-70, 70))
def test_an_index_is_the_full_lists_or_refused(keep: int, count: int, index: int) -> None:
    history, every = _filled(keep, count)
    position = index + count if index < 0 else index
    if not 0 <= position < count:
        with pytest.raises(IndexError, match="out of range"):
            history[index]
    elif position < history.first:
        with pytest.raises(DroppedError, match=f"reply {position} was dropped"):
            history[index]
    else:
        assert history[index] == every[index]


def test_keep_none_keeps_everything_and_compares_as_a_list() -> None:
    history, every = _filled(None, 5_000)
    assert history == every and history.first == 0 and history[0] == 100
    bounded, _ = _filled(10, 5_000)
    assert bounded != every  # not every item is there to compare
    assert list(reversed(bounded)) == every[::-1][: len(bounded.kept())]


def test_bytes_history_refuses_a_whole_copy_once_bytes_were_dropped() -> None:
    data = ByteHistory(4, "TX byte")
    for byte in b"abcdefgh":
        data.append(byte)
    assert len(data) == 8 and data[data.first :] == b"efgh" and data[-1] == ord("h")
    with pytest.raises(DroppedError, match="TX byte 0 was dropped"):
        bytes(data)
    whole = ByteHistory(None)
    for byte in b"abc":
        whole.append(byte)
    assert bytes(whole) == b"abc" and whole == b"abc" and whole[1:] == b"bc"


@pytest.mark.parametrize("keep", [0, -1, 1.5, True, "10"])
def test_a_keep_that_is_not_a_count_is_refused(keep: object) -> None:
    with pytest.raises(ValueError, match="keep must be None"):
        History(keep, "reply")  # type: ignore[arg-type]
