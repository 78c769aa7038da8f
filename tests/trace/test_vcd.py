"""VCD export: a real board trace read back from the VCD text, and the pin model against the
PWM1 model of al5d_fw.mcu, cycle by cycle."""

from __future__ import annotations

import bisect
import itertools
import re
from collections import defaultdict
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from al5d_fw.board import Board, ms
from al5d_fw.cli import main
from al5d_fw.clock import Clock
from al5d_fw.mcu.pwm import (
    MCR_MR0_RESET,
    TCR_COUNTER_ENABLE,
    TCR_PWM_ENABLE,
    CounterReset,
    CounterStarted,
    CounterStopped,
    MatchValuesTookEffect,
    OutputsEnabledChanged,
    Pwm1,
    PwmEvent,
    PwmModeChanged,
)
from al5d_fw.protocol import Command, Coordinate, MessageId
from al5d_fw.trace import TraceEvent, TraceHeader, TraceReader, TraceRecorder, TraceWriter
from al5d_fw.trace.vcd import VcdExportError, VcdOptions, export_vcd, pin_edges

HEADER = TraceHeader("al5d-fw test", "cmsis-cubic/lerp", "vcd-test", verbose=False)
PERIOD = 2_000_000
"""One PWM cycle in CPU cycles (MR0 = 500 000 counts of 4 cycles)."""
RESET_AT = ms(1_000) + 1_234
"""The reset pin, off the 20 ms grid so that the PWM cycles after it start elsewhere."""


# ---------------------------------------------------------------- a small VCD reader


@dataclass
class Vcd:
    """A VCD file read back: header, variables, $dumpvars values and changes per name."""

    header: str
    variables: dict[str, tuple[str, int]]
    """name -> (var type, size)"""
    initial: dict[str, int]
    changes: dict[str, list[tuple[int, int]]]
    """name -> [(time us, value)] after time 0, the last one per time"""
    end: int


def parse_vcd(text: str) -> Vcd:
    head, marker, body = text.partition("$enddefinitions $end")
    assert marker, "no $enddefinitions"
    ids: dict[str, str] = {}
    variables: dict[str, tuple[str, int]] = {}
    for var_type, size, ident, name in re.findall(r"\$var (\S+) (\d+) (\S+) (\S+) \$end", head):
        ids[ident] = name
        variables[name] = (var_type, int(size))
    initial: dict[str, int] = {}
    raw: dict[str, list[tuple[int, int]]] = defaultdict(list)
    time, dumping = -1, False
    for line in body.split("\n"):
        if line in ("", "$dumpvars", "$end"):
            dumping = line == "$dumpvars" or (dumping and not line)
            continue
        if line.startswith("#"):
            time = int(line[1:])
            continue
        if line.startswith("b"):
            bits, ident = line[1:].split(" ")
            value = int(bits, 2)
        else:
            value, ident = int(line[0]), line[1:]
        if dumping:
            assert time == 0
            initial[ids[ident]] = value
        else:
            raw[ids[ident]].append((time, value))
    changes = {name: _last_per_time(items) for name, items in raw.items()}
    return Vcd(head, variables, initial, changes, time)


def _last_per_time(items: list[tuple[int, int]]) -> list[tuple[int, int]]:
    settled: dict[int, int] = {}
    for time, value in items:
        settled[time] = value
    return sorted(settled.items())


def value_at(vcd: Vcd, name: str, time: int) -> int:
    value = vcd.initial[name]
    for at, new in vcd.changes.get(name, []):
        if at > time:
            break
        value = new
    return value


def pulses(vcd: Vcd, name: str) -> list[tuple[int, int]]:
    """(rise, fall) times of a 1-bit signal, us."""
    out: list[tuple[int, int]] = []
    rise: int | None = None
    level = vcd.initial[name]
    assert level == 0
    for time, value in vcd.changes.get(name, []):
        if value == level:
            continue
        if value:
            rise = time
        else:
            assert rise is not None
            out.append((rise, time))
        level = value
    assert level == 0, f"{name} still high at the end"
    return out


# ---------------------------------------------------------------- a real board trace


def record_board(path: Path) -> None:
    """PWMON at 20 ms (inside the first pulse), X = 250 mm at 300 ms, the reset pin at
    ~1 s, PWMON again at 1.05 s, end at 1.4 s."""
    with TraceWriter(path, HEADER) as writer:
        recorder = TraceRecorder(writer.write)
        board = Board()
        recorder.attach(board)
        board.send_message(Command(MessageId.PWMON), at=ms(20))
        board.send_message(Coordinate(MessageId.X, 250), at=ms(300))
        board.run_until(RESET_AT)
        board.reset()
        board.send_message(Command(MessageId.PWMON), at=ms(1_050))
        board.run_until(ms(1_400))


@pytest.fixture(scope="module")
def board_trace(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[TraceEvent]]:
    path = tmp_path_factory.mktemp("vcd") / "board.trace"
    record_board(path)
    with TraceReader(path) as reader:
        return path, list(reader)


@pytest.fixture(scope="module")
def board_vcd(board_trace: tuple[Path, list[TraceEvent]]) -> Vcd:
    path, _ = board_trace
    out = path.with_suffix(".vcd")
    export_vcd(path, out, VcdOptions(buses=True))
    return parse_vcd(out.read_text("ascii"))


def of_kind(events: Iterable[TraceEvent], kind: str) -> list[TraceEvent]:
    return [event for event in events if event.kind == kind]


def expected_pulses(events: list[TraceEvent], channel: int) -> list[tuple[int, int]]:
    """The pulses of one channel (us) by the documented rule, independently of the exporter:
    MR0 = 500 000 here, so after each counter start at cycle c the PWM cycles start at
    c + k x 2 000 000 (k >= 1, up to the last event); an enabled output rises there and
    falls 4 x MRn cycles later (MRn the value in effect at that start), or earlier when it
    is disabled or PWM mode ends; an output enabled inside the high part of a cycle rises
    at once. Times are floor(cycle / 100)."""
    counter = [e for e in of_kind(events, "pwm_counter") if e.get("action") in ("start", "stop")]
    last_cycle = events[-1].cycle
    starts: list[int] = []
    for index, event in enumerate(counter):
        if event.get("action") == "start":
            stop = counter[index + 1].cycle if index + 1 < len(counter) else last_cycle + 1
            starts.extend(range(event.cycle + PERIOD, stop, PERIOD))
    values = [
        (e.cycle, int(e.get("value")))
        for e in of_kind(events, "pwm")
        if e.get("ch") == str(channel)
    ]
    masks = [
        (e.cycle, int(e.get("mask"), 16) >> channel & 1) for e in of_kind(events, "pwm_enable")
    ]
    offs = [at for at, on in masks if not on]
    offs += [e.cycle for e in of_kind(events, "pwm_counter") if e.get("action") == "pwm_off"]

    def last(items: list[tuple[int, int]], cycle: int) -> int:
        return [value for at, value in items if at <= cycle][-1]

    out: list[tuple[int, int]] = []
    for start in starts:
        fall = min([start + 4 * last(values, start), *(at for at in offs if at > start)])
        ons = [at for at, on in masks if on and start < at < fall]
        if last(masks, start):
            out.append((start // 100, fall // 100))
        elif ons:
            out.append((ons[0] // 100, fall // 100))
    return out


def test_header_timescale_and_initial_values(board_vcd: Vcd) -> None:
    assert "$timescale 1 us $end" in board_vcd.header
    assert "$date" not in board_vcd.header
    assert "scenario: vcd-test" in board_vcd.header
    assert "floor(cycle / 100)" in board_vcd.header
    expected = {f"pwm{n}": ("wire", 1) for n in range(1, 7)}
    expected |= {f"mr{n}": ("integer", 32) for n in range(7)}
    expected |= {"led": ("wire", 1), "rx": ("wire", 8), "tx": ("wire", 8), "reset": ("wire", 1)}
    expected |= dict.fromkeys(("rx_strobe", "tx_strobe", "rx_overrun"), ("wire", 1))
    assert board_vcd.variables == expected
    assert set(board_vcd.initial) == set(expected)
    assert board_vcd.initial["mr0"] == 500_000
    assert [board_vcd.initial[f"mr{n}"] for n in range(1, 7)] == [
        36500,
        37000,
        37500,
        39000,
        37000,
        39500,
    ]
    others = {name for name in expected if not name.startswith("mr")}
    assert {board_vcd.initial[name] for name in others} == {0}


def test_pulse_widths_are_the_match_values(
    board_trace: tuple[Path, list[TraceEvent]], board_vcd: Vcd
) -> None:
    _, events = board_trace
    widths: set[int] = set()
    for channel in range(1, 7):
        got = pulses(board_vcd, f"pwm{channel}")
        assert got == expected_pulses(events, channel)
        widths |= {fall - rise for rise, fall in got}
    assert len(got) > 50
    assert {1460, 1480, 1500, 1560, 1580} <= widths
    assert len(widths) > 30  # the move to X = 250 changes the widths on the way


def test_full_pulses_are_counts_over_25_rounded_down(
    board_trace: tuple[Path, list[TraceEvent]], board_vcd: Vcd
) -> None:
    """Before the reset the PWM cycles start on whole microseconds: width = floor(MRn / 25)."""
    _, events = board_trace
    values = [(e.cycle, int(e.get("value"))) for e in of_kind(events, "pwm") if e.get("ch") == "3"]
    checked = 0
    for rise, fall in pulses(board_vcd, "pwm3"):
        if rise % 20_000 or rise * 100 + PERIOD > RESET_AT:
            continue
        value = [v for at, v in values if at <= rise * 100][-1]
        assert fall - rise == value // 25
        checked += 1
    assert checked > 40


def test_period_is_20_ms_and_the_reset_moves_the_grid(
    board_trace: tuple[Path, list[TraceEvent]], board_vcd: Vcd
) -> None:
    _, events = board_trace
    enabled = [e.cycle for e in of_kind(events, "pwm_enable") if e.get("mask") == "0x7E"]
    first_pulse = pulses(board_vcd, "pwm1")[0]
    # PWMON sent at 20 ms takes effect inside the first pulse: the pin rises at once.
    assert first_pulse == (enabled[0] // 100, 21_460) and 20_000 < first_pulse[0] < 21_460
    rises = [rise for rise, _ in pulses(board_vcd, "pwm1")]
    before = [r for r in rises if r * 100 < RESET_AT]
    after = [r for r in rises if r * 100 > RESET_AT]
    full = before[1:]
    assert {b - a for a, b in itertools.pairwise(full)} == {20_000}
    assert {r % 20_000 for r in full} == {0}
    assert {b - a for a, b in itertools.pairwise(after)} == {20_000}
    assert {r % 20_000 for r in after} == {(RESET_AT // 100) % 20_000}


def test_led_and_reset(board_trace: tuple[Path, list[TraceEvent]], board_vcd: Vcd) -> None:
    _, events = board_trace
    led = [(e.cycle // 100, int(e.get("level"))) for e in of_kind(events, "led")]
    assert board_vcd.changes["led"] == [(t, v) for t, v in led if t > 0]
    assert [v for _, v in led] == [0, 1, 0, 1]
    assert board_vcd.changes["reset"] == [(RESET_AT // 100, 1), (RESET_AT // 100 + 1, 0)]


@pytest.mark.parametrize(("kind", "name"), [("tx", "tx"), ("rx", "rx")])
def test_uart_bytes_at_their_stop_bits(
    board_trace: tuple[Path, list[TraceEvent]], board_vcd: Vcd, kind: str, name: str
) -> None:
    _, events = board_trace
    uart = of_kind(events, kind)
    assert len(uart) > 10
    for event in uart:
        time = event.cycle // 100
        assert value_at(board_vcd, name, time) == int(event.get("byte"), 16)
        assert value_at(board_vcd, f"{name}_strobe", time) == 1
        assert value_at(board_vcd, f"{name}_strobe", time + 1) == 0
    rises = [t for t, v in board_vcd.changes[f"{name}_strobe"] if v]
    assert rises == [event.cycle // 100 for event in uart]
    assert f"{name}_overrun" not in board_vcd.changes


def test_buses_follow_the_pwm_events(
    board_trace: tuple[Path, list[TraceEvent]], board_vcd: Vcd
) -> None:
    _, events = board_trace
    last = {
        (f"mr{e.get('ch')}", e.cycle // 100): int(e.get("value")) for e in of_kind(events, "pwm")
    }
    assert len(last) > 50
    for (name, time), value in last.items():
        assert value_at(board_vcd, name, time) == value


def test_the_dump_ends_after_the_last_pwm_cycle(
    board_trace: tuple[Path, list[TraceEvent]], board_vcd: Vcd
) -> None:
    _, events = board_trace
    last = events[-1].cycle
    start = RESET_AT + ((last - RESET_AT) // PERIOD + 1) * PERIOD
    assert board_vcd.end == start // 100


def test_export_is_deterministic_and_options(
    board_trace: tuple[Path, list[TraceEvent]], tmp_path: Path
) -> None:
    path, _ = board_trace
    first, second, small = tmp_path / "1.vcd", tmp_path / "2.vcd", tmp_path / "3.vcd"
    export_vcd(path, first)
    export_vcd(path, second)
    assert first.read_bytes() == second.read_bytes()
    summary = export_vcd(path, small, VcdOptions(pulses=False, until_cycle=ms(1_500)))
    assert summary.end_us == 1_500_000
    vcd = parse_vcd(small.read_text("ascii"))
    assert not any(name.startswith(("pwm", "mr")) for name in vcd.variables)
    assert vcd.end == 1_500_000


def test_a_longer_run_out_keeps_pulsing(board_trace: tuple[Path, list[TraceEvent]]) -> None:
    _, events = board_trace
    end = events[-1].cycle
    short = pin_edges(events)
    longer = pin_edges(events, until=end + 10 * PERIOD)
    assert longer[: len(short)] == short
    assert len(longer) - len(short) == 10 * 2 * 6


# ---------------------------------------------------------------- synthetic traces


def write_trace(path: Path, lines: list[str]) -> None:
    header = "\n".join(HEADER.lines())
    path.write_text(header + "\n" + "".join(line + "\n" for line in lines), "ascii")


def test_overrun_strobe(tmp_path: Path) -> None:
    trace, out = tmp_path / "t.trace", tmp_path / "t.vcd"
    write_trace(trace, ["0 1234 rx byte=0x41 overrun=0", "0 5678 rx byte=0x42 overrun=1"])
    export_vcd(trace, out)
    vcd = parse_vcd(out.read_text("ascii"))
    assert vcd.changes["rx"] == [(12, 0x41), (56, 0x42)]
    assert vcd.changes["rx_overrun"] == [(56, 1), (57, 0)]
    assert vcd.end == 57


def run_cli(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    code = main(["vcd", *args])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_cli_writes_the_vcd(
    board_trace: tuple[Path, list[TraceEvent]], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path, events = board_trace
    out = tmp_path / "cli.vcd"
    code, stdout, stderr = run_cli(capsys, str(path), str(out), "--buses")
    assert (code, stderr) == (0, "")
    assert f"{len(events)} events" in stdout and "mr0" in stdout
    assert parse_vcd(out.read_text("ascii")).variables["mr6"] == ("integer", 32)


@pytest.mark.parametrize(
    ("lines", "message"),
    [
        (["0 5 pwm ch=9 value=1"], "line 7: pwm ch=9 is outside 0..6"),
        (["0 5 pwm ch=1"], "line 7: pwm event without field value"),
        (["0 5 led level=x"], "line 7: led level='x' is not an integer"),
        (["0 9 led level=1", "0 5 led level=0"], "line 8: cycle 5 is before"),
        (["0 5 pwm_counter action=jump tc=0"], "line 7: pwm_counter action='jump'"),
        (["0 5 tx"], "line 7: tx event without field byte"),
    ],
)
def test_cli_bad_events(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], lines: list[str], message: str
) -> None:
    trace, out = tmp_path / "bad.trace", tmp_path / "bad.vcd"
    write_trace(trace, lines)
    out.write_text("keep me")
    code, stdout, stderr = run_cli(capsys, str(trace), str(out))
    assert code == 2 and stdout == ""
    assert stderr.startswith(f"al5d-fw vcd: {trace}: ") and message in stderr
    assert out.read_text() == "keep me"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.trace", "bad.vcd"]


def test_cli_bad_files(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    missing = tmp_path / "missing.trace"
    code, _, stderr = run_cli(capsys, str(missing), str(tmp_path / "x.vcd"))
    assert code == 2 and stderr == f"al5d-fw vcd: {missing}: No such file or directory\n"
    text = tmp_path / "notes.txt"
    text.write_text("hello\n")
    code, _, stderr = run_cli(capsys, str(text), str(tmp_path / "x.vcd"))
    assert code == 2 and "not an al5d-fw trace" in stderr
    trace = tmp_path / "ok.trace"
    write_trace(trace, [])
    code, _, stderr = run_cli(capsys, str(trace), str(tmp_path / "no" / "x.vcd"))
    assert code == 2 and "no such directory" in stderr
    code, _, stderr = run_cli(capsys, str(trace), str(trace))
    assert code == 2 and "is the trace itself" in stderr
    assert not list(tmp_path.glob("*.vcd")) and not list(tmp_path.glob(".*"))
    with pytest.raises(SystemExit) as exit_info:
        main(["vcd", str(trace), str(tmp_path / "x.vcd"), "--until-ms", "-5"])
    assert exit_info.value.code == 2
    assert "whole number of milliseconds" in capsys.readouterr().err


def test_library_error_type(tmp_path: Path) -> None:
    trace = tmp_path / "bad.trace"
    write_trace(trace, ["0 5 pwm_enable mask=0x100"])
    with pytest.raises(VcdExportError, match=r"mask=0x100 is outside 0\.\.255"):
        export_vcd(trace, tmp_path / "bad.vcd")


# ---------------------------------------------------------------- the pin model vs mcu.pwm


def as_trace(event: PwmEvent) -> list[TraceEvent]:
    """A PWM1 event as the recorder writes it (the trace contract)."""
    cycle = event.cycle
    if isinstance(event, MatchValuesTookEffect):
        return [
            TraceEvent(cycle, "pwm", (("ch", str(n)), ("value", str(v))))
            for n, v in sorted(event.values.items())
        ]
    if isinstance(event, OutputsEnabledChanged):
        return [TraceEvent(cycle, "pwm_enable", (("mask", f"0x{event.mask:02X}"),))]
    if isinstance(event, CounterStarted | CounterStopped):
        action = "start" if isinstance(event, CounterStarted) else "stop"
        return [TraceEvent(cycle, "pwm_counter", (("action", action), ("tc", str(event.tc))))]
    if isinstance(event, CounterReset):
        return [TraceEvent(cycle, "pwm_counter", (("action", "reset"), ("tc", "0")))]
    assert isinstance(event, PwmModeChanged)
    action = "pwm_on" if event.enabled else "pwm_off"
    return [TraceEvent(cycle, "pwm_counter", (("action", action), ("tc", "0")))]


Op = tuple[int, str, int, int]
"""(delay in cycles, what, register or bit index, value)"""

VALUES = st.one_of(st.integers(0, 22_000), st.sampled_from([0, 10_000]))
"""Match values around MR0 (10 000 at first): 0 and MR0 give no pulse, above MR0 all high."""
OPS = st.lists(
    st.tuples(
        st.integers(0, 120_000),
        st.sampled_from(["latch"] * 4 + ["mr", "ler", "pcr", "pcr", "tcr"]),
        st.integers(0, 6),
        VALUES,
    ),
    min_size=1,
    max_size=20,
)
SETUP = st.tuples(st.lists(VALUES, min_size=6, max_size=6), st.integers(0, 0x3F))
"""MR1..MR6 written before counting starts, and the first PCR enables."""
TCR_VALUES = (0, 1, 2, 3, 8, 9, 9, 9, 10, 11)
"""PWM1TCR writes: every combination of counter enable, reset and PWM enable."""


class Program:
    """A PWM1 (PR 0, MR0R, as PWM_Init) driven through register writes at given cycles."""

    def __init__(self, setup: tuple[list[int], int], ops: list[Op]) -> None:
        self.clock = Clock()
        self.pwm = Pwm1(self.clock)
        self.events: list[TraceEvent] = []
        self.pwm.add_observer(lambda event: self.events.extend(as_trace(event)))
        self.ops = ops
        self.times = list(itertools.accumulate(delay for delay, _, _, _ in ops))
        self.end = self.times[-1] + 60_000
        values, enables = setup
        self.pwm.write_mcr(MCR_MR0_RESET)
        for register, value in enumerate([10_000, *values]):
            self.pwm.write_mr(register, value)
        self.pwm.write_pcr(enables << 9)
        self.pwm.write_tcr(TCR_COUNTER_ENABLE | TCR_PWM_ENABLE)

    def write(self, what: str, number: int, value: int) -> None:
        pwm = self.pwm
        if what in ("latch", "mr"):
            pwm.write_mr(number, 2_000 + value % 18_000 if number == 0 else value)
        if what == "latch":
            pwm.write_ler(1 << number)
        elif what == "ler":
            pwm.write_ler(value & 0x7F)
        elif what == "pcr":
            pwm.write_pcr((value & 0x3F) << 9)
        elif what == "tcr":
            pwm.write_tcr(TCR_VALUES[value % len(TCR_VALUES)])

    def run(self, probe: Iterable[int] = ()) -> dict[int, list[bool]]:
        """Every write at its cycle; the six pin levels the mcu model gives at each ``probe``
        cycle (asked right after the last write before it: valid until the next write)."""
        wanted = sorted(probe)
        levels: dict[int, list[bool]] = {}
        for index, (_, what, number, value) in enumerate(self.ops):
            self.clock.run(self.times[index])
            self.write(what, number, value)
            until = self.times[index + 1] if index + 1 < len(self.ops) else self.end + 1
            while wanted and wanted[0] < until:
                cycle = wanted.pop(0)
                if cycle >= self.times[index]:
                    levels[cycle] = [self.pwm.output_level(ch, cycle) for ch in range(1, 7)]
        self.clock.run(self.end + 1)
        return levels


def levels_of(edges: list[tuple[int, int, bool]]) -> Callable[[int], list[bool]]:
    """The six pin levels at a cycle, from the edges."""
    per_channel: dict[int, tuple[list[int], list[bool]]] = {ch: ([], []) for ch in range(1, 7)}
    for cycle, channel, level in edges:
        per_channel[channel][0].append(cycle)
        per_channel[channel][1].append(level)

    def levels(cycle: int) -> list[bool]:
        out = []
        for cycles, values in per_channel.values():
            index = bisect.bisect_right(cycles, cycle)
            out.append(values[index - 1] if index else False)
        return out

    return levels


def check_against_mcu(setup: tuple[list[int], int], ops: list[Op]) -> list[tuple[int, int, bool]]:
    """Run the program twice: once for its trace, once probing the mcu model's pins at our
    edges (and the cycle before each) and on a grid; every probe must agree. The edges."""
    first = Program(setup, ops)
    first.run()
    edges = pin_edges(first.events, until=first.end)
    assert edges == sorted(edges, key=lambda edge: edge[0])
    probe = {cycle + d for cycle, _, _ in edges for d in (-1, 0)}
    probe |= set(range(0, first.end, 4_999))
    mcu_levels = Program(setup, ops).run(c for c in probe if 0 <= c <= first.end)
    ours = levels_of(edges)
    for cycle, mcu in mcu_levels.items():
        assert ours(cycle) == mcu, f"cycle {cycle}"
    return edges


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(SETUP, OPS)
def test_pins_follow_the_mcu_model(setup: tuple[list[int], int], ops: list[Op]) -> None:
    check_against_mcu(setup, ops)


def test_pins_follow_the_mcu_model_through_every_case() -> None:
    """Enable inside a pulse, latches (0, MR0, above MR0, a new MR0), disable inside a
    pulse, stop and restart, counter reset, PWM mode off and on."""
    ops: list[Op] = [
        (42_000, "pcr", 0, 0x3F),
        (30_000, "latch", 1, 0),
        (0, "latch", 2, 10_000),
        (0, "latch", 3, 15_000),
        (50_000, "latch", 0, 3_000),
        (50_000, "pcr", 0, 0x3D),
        (30_001, "tcr", 0, TCR_VALUES.index(1)),
        (20_003, "tcr", 0, TCR_VALUES.index(9)),
        (55_555, "tcr", 0, TCR_VALUES.index(3)),
        (10_000, "tcr", 0, TCR_VALUES.index(9)),
        (33_333, "tcr", 0, TCR_VALUES.index(1)),
        (44_444, "tcr", 0, TCR_VALUES.index(9)),
    ]
    edges = check_against_mcu(([2_000, 4_000, 6_000, 8_000, 9_000, 9_999], 0), ops)
    assert len(edges) > 50
    assert {channel for _, channel, _ in edges} == {1, 2, 3, 4, 5, 6}


def test_a_counter_stopped_at_a_cycle_start_goes_on_from_there() -> None:
    """Stopped in the very cycle of a cycle start (TC = MR0), restarted later: the next count
    resets TC, so the next cycle start is one period after the restart."""
    stop, run = TCR_VALUES.index(8), TCR_VALUES.index(9)
    ops: list[Op] = [(80_000, "tcr", 0, stop), (10_000, "tcr", 0, run), (100_000, "pcr", 0, 0)]
    edges = check_against_mcu(([1_000, 2_000, 3_000, 4_000, 5_000, 6_000], 0x3F), ops)
    rises = sorted({cycle for cycle, channel, level in edges if level and channel == 1})
    assert rises == [40_000, 80_000, 130_000, 170_000]


# ---------------------------------------------------------------- logic only (PulseView 0.4)


def decode_uart(vcd: Vcd, name: str) -> list[tuple[int, int]]:
    """(stop bit end in us, byte) of every 8N1 frame on a line signal, sampled at the bit
    centres like a UART receiver (57 565.8 baud: 17.371 us a bit)."""
    bit = 12_160 / 7 / 100
    frames: list[tuple[int, int]] = []
    busy_until = -1.0
    for time, value in vcd.changes[name]:
        if value or time < busy_until:
            continue
        bits = [value_at(vcd, name, int(time + (k + 0.5) * bit)) for k in range(10)]
        assert bits[0] == 0 and bits[9] == 1, f"framing error at {time} us"
        frames.append((round(time + 10 * bit), sum(b << k for k, b in enumerate(bits[1:9]))))
        busy_until = time + 9.5 * bit
    return frames


@pytest.fixture(scope="module")
def logic_vcd(board_trace: tuple[Path, list[TraceEvent]]) -> Vcd:
    path, _ = board_trace
    out = path.with_suffix(".logic.vcd")
    export_vcd(path, out, VcdOptions(logic=True))
    return parse_vcd(out.read_text("ascii"))


def test_logic_only_has_1_bit_signals(board_vcd: Vcd, logic_vcd: Vcd) -> None:
    assert {size for _, size in logic_vcd.variables.values()} == {1}
    assert set(logic_vcd.variables) == {
        *(f"pwm{n}" for n in range(1, 7)),
        *("led", "reset", "rx_line", "rx_strobe", "rx_overrun", "tx_line", "tx_strobe"),
    }
    assert logic_vcd.initial["rx_line"] == logic_vcd.initial["tx_line"] == 1
    for channel in range(1, 7):
        assert pulses(logic_vcd, f"pwm{channel}") == pulses(board_vcd, f"pwm{channel}")


@pytest.mark.parametrize("kind", ["rx", "tx"])
def test_logic_uart_lines_decode_to_the_bytes(
    board_trace: tuple[Path, list[TraceEvent]], logic_vcd: Vcd, kind: str
) -> None:
    _, events = board_trace
    sent = [(e.cycle / 100, int(e.get("byte"), 16)) for e in of_kind(events, kind)]
    decoded = decode_uart(logic_vcd, f"{kind}_line")
    assert [byte for _, byte in decoded] == [byte for _, byte in sent]
    assert all(abs(end - at) <= 1 for (end, _), (at, _) in zip(decoded, sent, strict=True))


def test_logic_and_buses_exclude_each_other(
    board_trace: tuple[Path, list[TraceEvent]], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(ValueError, match="cannot go with logic only"):
        VcdOptions(buses=True, logic=True)
    path, _ = board_trace
    with pytest.raises(SystemExit) as exit_info:
        main(["vcd", str(path), str(tmp_path / "x.vcd"), "--logic", "--buses"])
    assert exit_info.value.code == 2
    assert "not allowed with argument" in capsys.readouterr().err
