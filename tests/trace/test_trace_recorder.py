"""The recorder on a real board: the events make sense, runs are byte-identical."""

from __future__ import annotations

from pathlib import Path

import pytest

from al5d_fw.board import Board, ms
from al5d_fw.protocol import (
    Command,
    Coordinate,
    Logger,
    MessageId,
    Program,
    ProgramCommand,
    Rejection,
    RejectReason,
)
from al5d_fw.trace import TraceEvent, TraceHeader, TraceReader, TraceRecorder, TraceWriter
from al5d_fw.trace.events import CYCLES_PER_TICK
from al5d_fw.trace.recorder import message_fields, value_text

HEADER = TraceHeader("al5d-fw test", "cmsis-cubic/lerp", "recorder", verbose=False)


def record(path: Path, verbose: bool = False) -> TraceRecorder:
    """PWMON at once, X = 250 mm at 1 s, run to 2 s."""
    header = TraceHeader(HEADER.firmware, HEADER.fixmath, HEADER.scenario, verbose)
    with TraceWriter(path, header) as writer:
        recorder = TraceRecorder(writer.write, verbose=verbose)
        board = Board(trace=recorder.kernel_sink)
        recorder.attach(board)
        recorder.host_action(0, "send PWMON")
        board.send_message(Command(MessageId.PWMON))
        board.run_until(ms(1_000))
        recorder.host_action(board.now, "send X value=250")
        board.send_message(Coordinate(MessageId.X, 250))
        board.run_until(ms(2_000))
    return recorder


@pytest.fixture(scope="module")
def plain(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[TraceEvent]]:
    path = tmp_path_factory.mktemp("rec") / "plain.trace"
    record(path)
    with TraceReader(path) as reader:
        return path, list(reader)


def of_kind(events: list[TraceEvent], kind: str) -> list[TraceEvent]:
    return [event for event in events if event.kind == kind]


def test_snapshot_comes_first(plain: tuple[Path, list[TraceEvent]]) -> None:
    _, events = plain
    first = [(event.cycle, event.kind, event.fields) for event in events[:11]]
    assert first[0] == (0, "pwm", (("ch", "0"), ("value", "500000")))
    assert [kind for _, kind, _ in first] == ["pwm"] * 7 + ["pwm_counter"] * 2 + [
        "pwm_enable",
        "led",
    ]
    assert all(cycle == 0 for cycle, _, _ in first)
    assert events[7].fields == (("action", "pwm_on"), ("tc", "0"))
    assert events[8].fields == (("action", "start"), ("tc", "0"))


def test_events_are_in_time_order(plain: tuple[Path, list[TraceEvent]]) -> None:
    _, events = plain
    cycles = [event.cycle for event in events]
    assert cycles == sorted(cycles)


def test_pwm_on_and_move(plain: tuple[Path, list[TraceEvent]]) -> None:
    _, events = plain
    enables = of_kind(events, "pwm_enable")
    assert [event.get("mask") for event in enables] == ["0x00", "0x7E"]
    moves = [event for event in of_kind(events, "pwm") if event.cycle > ms(1_000)]
    assert moves, "the X move changes match values"
    assert all(event.cycle % 2_000_000 == 0 for event in moves), "latched at cycle starts"
    assert {event.get("ch") for event in moves} <= {"1", "2", "3", "4", "5", "6"}
    assert of_kind(events, "led"), "the LED is recorded"


def test_bytes_and_packets(plain: tuple[Path, list[TraceEvent]]) -> None:
    _, events = plain
    rx = of_kind(events, "rx")
    assert [event.get("byte") for event in rx[:3]] == ["0xC0", "0x36", "0xC0"]
    assert all(event.get("overrun") == "0" for event in rx)
    packets = of_kind(events, "packet")
    received = [event.fields for event in packets if event.get("dir") == "rx"]
    assert received == [
        (("dir", "rx"), ("name", "PWMON")),
        (("dir", "rx"), ("name", "X"), ("value", "250")),
    ]
    sent = [event for event in packets if event.get("dir") == "tx"]
    assert {event.get("name") for event in sent} >= {"XYZABG", "ANGLES"}
    tx_cycles = {event.cycle for event in of_kind(events, "tx")}
    assert all(event.cycle in tx_cycles for event in sent), "a reply ends with a tx byte"
    index = events.index(packets[0])
    assert events[index - 1].kind == "rx" and events[index - 1].cycle == packets[0].cycle


def test_host_annotations(plain: tuple[Path, list[TraceEvent]]) -> None:
    _, events = plain
    assert [(e.cycle, e.get("action")) for e in of_kind(events, "host")] == [
        (0, "send PWMON"),
        (ms(1_000), "send X value=250"),
    ]


def test_two_runs_are_byte_identical(tmp_path: Path, plain: tuple[Path, list[TraceEvent]]) -> None:
    again = tmp_path / "again.trace"
    recorder = record(again)
    assert again.read_bytes() == plain[0].read_bytes()
    assert sum(recorder.counts.values()) == len(plain[1])
    assert recorder.counts["packet"] == len(of_kind(plain[1], "packet"))


def test_verbose_adds_kernel_events(tmp_path: Path, plain: tuple[Path, list[TraceEvent]]) -> None:
    path = tmp_path / "verbose.trace.gz"
    recorder = record(path, verbose=True)
    with TraceReader(path) as reader:
        assert reader.header.verbose
        events = list(reader)
    kinds = {event.kind for event in events}
    assert {"k.switch", "k.op", "k.create", "k.isr", "k.isr_exit"} <= kinds
    assert {"k.state", "k.tick", "k.timer", "k.timer_exit"} <= kinds
    _only_switching_ticks(events)
    switch = of_kind(events, "k.switch")[0]
    assert [name for name, _ in switch.fields] == ["task", "from", "to"]
    assert [e for e in events if not e.kind.startswith("k.")] == plain[1]
    assert recorder.counts["k.switch"] == len(of_kind(events, "k.switch"))


def _only_switching_ticks(events: list[TraceEvent]) -> None:
    """Each written tick is followed by the switch it asked for, in its cycle; far fewer
    ticks are written than passed (those that only count are left out)."""
    ticks = [i for i, event in enumerate(events) if event.kind == "k.tick"]
    for index in ticks:
        after = [e for e in events[index + 1 :] if e.cycle == events[index].cycle]
        assert any(e.kind in ("k.switch", "k.resched") for e in after), events[index]
    assert 0 < len(ticks) < events[-1].cycle // CYCLES_PER_TICK // 2


def test_reset_message_is_recorded(tmp_path: Path) -> None:
    path = tmp_path / "reset.trace"
    with TraceWriter(path, HEADER) as writer:
        recorder = TraceRecorder(writer.write)
        board = Board()
        recorder.attach(board)
        board.send_message(Command(MessageId.RESET))
        board.run_until(ms(50))
        board.reset()
        board.run_until(ms(60))
    with TraceReader(path) as reader:
        resets = [e for e in reader if e.kind == "reset"]
    assert [event.get("cause") for event in resets] == ["message", "pin"]
    assert resets[1].cycle == ms(50)


def test_message_fields() -> None:
    program = Program([ProgramCommand(200, 0, 150, -90, 0, 20, 50, 1000)] * 2)
    assert message_fields(program) == (
        ("name", "INSTR"),
        ("commands", "2"),
        ("cmd1", "200,0,150,-90,0,20,50,1000"),
        ("cmd2", "200,0,150,-90,0,20,50,1000"),
    )
    assert message_fields(Logger("bad speed")) == (("name", "LOGGER"), ("text", "bad speed"))
    rejection = Rejection(RejectReason.CRC_MISMATCH, "CRC mismatch", 1)
    assert message_fields(rejection) == (
        ("name", "bad"),
        ("reason", "crc_mismatch"),
        ("text", "CRC mismatch"),
        ("raw_id", "0x01"),
    )


def test_value_text() -> None:
    assert [value_text(v) for v in (True, False, None, 7, "x", b"\xc0\x01", (1, True))] == [
        "1",
        "0",
        "none",
        "7",
        "x",
        "0xC001",
        "1,1",
    ]
