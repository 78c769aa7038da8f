"""diff_traces, pwm_changes and the ``al5d-fw diff`` command."""

from __future__ import annotations

from pathlib import Path

import pytest

from al5d_fw.cli import main
from al5d_fw.trace import (
    VERBOSE_KINDS,
    TraceEvent,
    TraceHeader,
    TraceWriter,
    diff_traces,
    pwm_changes,
)

HEADER = TraceHeader("al5d-fw test", "cmsis-cubic/lerp", "diff", verbose=False)
TICK = 100_000


def pwm(cycle: int, channel: int, value: int) -> TraceEvent:
    return TraceEvent(cycle, "pwm", (("ch", str(channel)), ("value", str(value))))


def tx(cycle: int, byte: int) -> TraceEvent:
    return TraceEvent(cycle, "tx", (("byte", f"0x{byte:02X}"),))


def packet(cycle: int, name: str) -> TraceEvent:
    return TraceEvent(cycle, "packet", (("dir", "tx"), ("name", name)))


def write(path: Path, events: list[TraceEvent], header: TraceHeader = HEADER) -> Path:
    with TraceWriter(path, header) as writer:
        for event in events:
            writer.write(event)
    return path


def base_events() -> list[TraceEvent]:
    events = []
    for tick in range(0, 40, 2):
        events.append(tx(tick * TICK + 17, tick))
        events.append(pwm(tick * TICK + 50, 1 + tick % 6, 36_000 + tick))
    events.append(packet(39 * TICK, "ANGLES"))
    return events


@pytest.fixture
def pair(tmp_path: Path) -> tuple[Path, Path]:
    a = write(tmp_path / "a.trace", base_events())
    return a, tmp_path / "b.trace"


def test_equal_traces(pair: tuple[Path, Path]) -> None:
    a, b = pair
    write(b.with_suffix(".trace.gz"), base_events())
    result = diff_traces(a, b.with_suffix(".trace.gz"))
    assert result.equal
    assert result.first_tick is None
    assert result.counts == {}
    assert "equal: 21 ticks with events; events: 41 in A, 41 in B" in result.report


def test_first_tick_context_and_counts(pair: tuple[Path, Path]) -> None:
    a, b = pair
    events = base_events()
    events[9] = pwm(events[9].cycle, 5, 99)  # tick 8
    events[20] = tx(events[20].cycle, 0xAA)  # tick 20
    del events[31]  # the pwm event of tick 30
    write(b, events)
    result = diff_traces(a, b, context=2)
    assert not result.equal
    assert result.first_tick == 8
    assert result.counts == {"pwm": (2, 1), "tx": (1, 1)}
    lines = result.report.splitlines()
    start = lines.index("first difference at tick 8 (cycles 800000..899999)")
    assert lines[start + 1 : start + 4] == [
        "  last 2 matching events before it:",
        "      6 600017 tx byte=0x06",
        "      6 600050 pwm ch=1 value=36006",
    ]
    assert "    - 8 800050 pwm ch=3 value=36008" in lines
    assert "    + 8 800050 pwm ch=5 value=99" in lines
    assert "      8 800017 tx byte=0x08" in lines
    assert "  pwm            2          1" in lines
    assert lines[-1].startswith("3 of 21 ticks with events differ (first 8, last 30)")


def test_tick_only_in_one_trace(pair: tuple[Path, Path]) -> None:
    a, b = pair
    write(b, [*base_events(), tx(45 * TICK, 1)])
    result = diff_traces(a, b)
    assert result.first_tick == 45
    assert result.counts == {"tx": (0, 1)}
    assert "      (no events)" in result.report.splitlines()


def test_order_within_a_tick_matters(pair: tuple[Path, Path]) -> None:
    a, b = pair
    events = base_events()
    same_cycle = [events[0], pwm(events[0].cycle, 1, 1)]
    write(a, [*same_cycle, *events[1:]])
    write(b, [*reversed(same_cycle), *events[1:]])
    result = diff_traces(a, b)
    assert not result.equal and result.first_tick == 0
    assert "the same events in a different order" in result.report


def test_mask_kinds(pair: tuple[Path, Path]) -> None:
    a, b = pair
    events = [event for event in base_events() if event.kind != "packet"]
    events.append(packet(39 * TICK, "XYZABG"))
    write(b, events)
    assert not diff_traces(a, b).equal
    assert diff_traces(a, b, mask_kinds=["packet"]).equal
    assert diff_traces(a, b, mask_kinds=["pack*"]).equal
    assert "masked kinds: packet" in diff_traces(a, b, mask_kinds=["packet"]).report


@pytest.mark.parametrize(
    ("masks", "equal"),
    [
        (["value"], True),
        (["pwm.value"], True),
        (["tx.value"], False),
        (["ch"], False),
        (["p*.value"], True),
    ],
)
def test_mask_fields(pair: tuple[Path, Path], masks: list[str], equal: bool) -> None:
    a, b = pair
    write(b, [pwm(e.cycle, int(e.get("ch")), 1) if e.kind == "pwm" else e for e in base_events()])
    assert diff_traces(a, b, mask_fields=masks).equal is equal


def test_header_notes_and_verbose(pair: tuple[Path, Path]) -> None:
    a, b = pair
    other = TraceHeader("al5d-fw other", "cmsis-linear/lerp", "diff", verbose=False)
    write(b, base_events(), other)
    result = diff_traces(a, b)
    assert result.equal
    assert (
        "note: the fixed-point configurations differ (header fixmath):\n"
        "  A cmsis-cubic/lerp\n"
        "  B cmsis-linear/lerp\n"
    ) in result.report
    assert "note: header firmware differs" in result.report
    verbose = TraceHeader(HEADER.firmware, HEADER.fixmath, HEADER.scenario, verbose=True)
    write(b, base_events(), verbose)
    result = diff_traces(a, b)
    assert not result.equal and result.first_tick is None
    assert "verbose differs: A no, B yes" in result.report


@pytest.mark.parametrize(
    ("masks", "equal"),
    [(["k.*"], True), (sorted(VERBOSE_KINDS), True), (["k.switch", "k.op"], False), ([], False)],
)
def test_masking_every_kernel_kind_makes_verbose_a_note(
    pair: tuple[Path, Path], masks: list[str], equal: bool
) -> None:
    a, b = pair
    verbose = TraceHeader(HEADER.firmware, HEADER.fixmath, HEADER.scenario, verbose=True)
    kernel = [
        TraceEvent(3 * TICK, "k.switch", (("task", "none"), ("from", "IDLE"), ("to", "SCOM"))),
        TraceEvent(5 * TICK, "k.resched", (("task", "SCOM"),)),
    ]
    write(b, sorted([*base_events(), *kernel], key=lambda event: event.cycle), verbose)
    result = diff_traces(a, b, mask_kinds=masks)
    assert result.equal is equal
    if equal:
        assert result.first_tick is None
        assert "note: header verbose differs: A no, B yes (the kernel events are masked)" in (
            result.report
        )
    else:
        assert "verbose differs: A no, B yes (the traces count as different)" in result.report


def test_bad_masks_and_context(pair: tuple[Path, Path]) -> None:
    a, _ = pair
    with pytest.raises(ValueError, match="context"):
        diff_traces(a, a, context=-1)
    with pytest.raises(ValueError, match="bad mask"):
        diff_traces(a, a, mask_fields=["pwm."])


def test_pwm_changes(tmp_path: Path) -> None:
    a = write(tmp_path / "a.trace", [pwm(0, 1, 100), pwm(0, 2, 200), pwm(10, 1, 110)])
    b = write(
        tmp_path / "b.trace",
        [pwm(0, 1, 100), pwm(0, 2, 203), pwm(5, 2, 200), pwm(10, 1, 117), pwm(12, 1, 110)],
    )
    changes = pwm_changes(a, b)
    # ch 1: equal at 0, differs by 7 at 10, equal at 12; ch 2: differs by 3 at 0, equal at 5.
    assert changes == {1: (1, 7), 2: (1, 3), 3: (0, 0), 4: (0, 0), 5: (0, 0), 6: (0, 0)}
    assert pwm_changes(a, a) == dict.fromkeys(range(1, 7), (0, 0))


def test_pwm_changes_missing_side(tmp_path: Path) -> None:
    a = write(tmp_path / "a.trace", [pwm(0, 3, 100)])
    b = write(tmp_path / "b.trace", [])
    assert pwm_changes(a, b)[3] == (1, 0)


def test_cli_exit_codes(pair: tuple[Path, Path], capsys: pytest.CaptureFixture[str]) -> None:
    a, b = pair
    write(b, [*base_events(), tx(45 * TICK, 1)])
    assert main(["diff", str(a), str(a)]) == 0
    assert "equal" in capsys.readouterr().out
    assert main(["diff", str(a), str(b), "--context", "1"]) == 1
    assert "first difference at tick 45" in capsys.readouterr().out
    assert main(["diff", str(a), str(b), "--mask", "tx"]) == 0


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["missing.trace", "A"], "missing.trace: No such file or directory"),
        (["A", "bad.trace"], "bad.trace: line 1: not an al5d-fw trace"),
        (["A", "A", "--mask-field", "."], "bad mask"),
    ],
)
def test_cli_errors(
    pair: tuple[Path, Path],
    capsys: pytest.CaptureFixture[str],
    args: list[str],
    message: str,
) -> None:
    a, _ = pair
    (a.parent / "bad.trace").write_text("hello\n")
    argv = [
        str(a) if arg == "A" else str(a.parent / arg) if arg.endswith(".trace") else arg
        for arg in args
    ]
    assert main(["diff", *argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith("al5d-fw diff: ")
    assert message in err
    assert "Traceback" not in err


def test_cli_bad_context(pair: tuple[Path, Path], capsys: pytest.CaptureFixture[str]) -> None:
    a, _ = pair
    with pytest.raises(SystemExit) as caught:
        main(["diff", str(a), str(a), "--context", "-2"])
    assert caught.value.code == 2
    assert "--context" in capsys.readouterr().err
