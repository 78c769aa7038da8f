"""Perfetto export: the .pftrace read back with the protos and checked against the text trace,
whose expected timeline each test works out on its own from the trace lines (docs/viewing.md
gives the rules); the error paths, determinism, and the picture of docs/viewing.md."""

from __future__ import annotations

import bisect
import itertools
import os
import struct
import sys
from collections import Counter, defaultdict
from pathlib import Path

import pytest
from perfetto_readback import Timeline, read_pftrace

from al5d_fw.cli import main
from al5d_fw.scenario import load_scenario, run_scenario
from al5d_fw.trace import TraceEvent, TraceHeader, TraceReader, TraceWriter
from al5d_fw.trace.perfetto import (
    PerfettoExportError,
    PerfettoUnavailableError,
    export_perfetto,
)

ROOT = Path(__file__).resolve().parent.parent.parent
GOLDEN = ROOT / "golden"
NS = 10
"""ns per CPU cycle."""
TASKS = ("LEDB", "SCOM", "MAIN", "AUTO", "IDLE", "Tmr Svc")
HEADER = TraceHeader("al5d-fw test", "cmsis-cubic/lerp", "perfetto-test", verbose=True)

Slices = list[tuple[int, int, str]]
"""(begin cycle, end cycle, name)"""


class Converted:
    """A text trace, its events, and its conversion read back."""

    def __init__(self, trace: Path, out: Path) -> None:
        self.trace = trace
        self.out = out
        self.summary = export_perfetto(trace, out)
        self.timeline: Timeline = read_pftrace(out)
        with TraceReader(trace) as reader:
            self.events = list(reader)

    def fields(self, kind: str) -> list[tuple[int, dict[str, str]]]:
        return [(event.cycle, dict(event.fields)) for event in self.events if event.kind == kind]


def _verbose_run(directory: Path, scenario: str) -> Path:
    path = directory / f"{scenario}.trace"
    run_scenario(load_scenario(GOLDEN / f"{scenario}.toml"), path, verbose=True)
    return path


@pytest.fixture(scope="module")
def verbose(tmp_path_factory: pytest.TempPathFactory) -> Converted:
    directory = tmp_path_factory.mktemp("perfetto")
    return Converted(_verbose_run(directory, "pick_and_place"), directory / "pp.pftrace")


@pytest.fixture(scope="module")
def with_resets(tmp_path_factory: pytest.TempPathFactory) -> Converted:
    directory = tmp_path_factory.mktemp("perfetto_reset")
    return Converted(_verbose_run(directory, "reset"), directory / "reset.pftrace")


@pytest.fixture(scope="module")
def plain(tmp_path_factory: pytest.TempPathFactory) -> Converted:
    out = tmp_path_factory.mktemp("perfetto_plain") / "golden.pftrace"
    return Converted(GOLDEN / "pick_and_place.trace", out)


# ---------------------------------------------------------------- the timeline worked out


def _blocked(on: str, wake_tick: str) -> str:
    if on != "none":
        return f"Blocked on {on.split('.')[0]}" + (", timeout" if wake_tick != "none" else "")
    return "Blocked (delay)" if wake_tick != "none" else "Blocked"


def expected_task_slices(events: list[TraceEvent]) -> dict[str, Slices]:
    """Each task's states from the trace lines: Ready from its k.create (and when switched
    out with no k.state right before), Running from k.start / a switch to it, what k.state
    says once it was created; a state like the open one is no new slice; a reset or a
    deletion ends it, the end of the trace ends what is open."""
    slices: dict[str, Slices] = defaultdict(list)
    open_state: dict[str, tuple[int, str]] = {}
    created: set[str] = set()

    def close(task: str, cycle: int) -> None:
        if task in open_state:
            begin, name = open_state.pop(task)
            slices[task].append((begin, cycle, name))

    def enter(task: str, cycle: int, name: str) -> None:
        if task in open_state and open_state[task][1] == name:
            return
        close(task, cycle)
        open_state[task] = (cycle, name)

    for event in events:
        fields, cycle = dict(event.fields), event.cycle
        if event.kind == "k.create" and fields["kind"] in ("task", "kernel_task"):
            created.add(fields["name"])
            enter(fields["name"], cycle, "Ready")
        elif event.kind == "k.start":
            enter(fields["task"], cycle, "Running")
        elif event.kind == "k.switch":
            if open_state.get(fields["from"], (0, ""))[1] == "Running":
                enter(fields["from"], cycle, "Ready")
            enter(fields["to"], cycle, "Running")
        elif event.kind == "k.state" and fields["subject"] in created:
            task, state = fields["subject"], fields["state"]
            if state == "deleted":
                close(task, cycle)
            elif state == "blocked":
                enter(task, cycle, _blocked(fields["on"], fields["wake_tick"]))
            else:
                enter(task, cycle, state.capitalize())
        elif event.kind == "reset":
            for task in list(open_state):
                close(task, cycle)
    for task in list(open_state):
        close(task, events[-1].cycle)
    return slices


def task_slices(timeline: Timeline, task: str) -> Slices:
    return [(s.begin // NS, s.end // NS, s.name) for s in timeline.slices[task]]


def last_at(points: list[tuple[int, int]], cycle: int) -> int | None:
    """The value of a step function given as (cycle, value), in order, at ``cycle``."""
    index = bisect.bisect_right([at for at, _ in points], cycle)
    return points[index - 1][1] if index else None


def samples(cycles: list[int], count: int = 60) -> list[int]:
    """Cycles to look at: about ``count`` of ``cycles``, one cycle before each and half a
    tick after each."""
    step = max(1, len(cycles) // count)
    chosen = cycles[::step]
    return sorted({*chosen, *(max(0, c - 1) for c in chosen), *(c + 50_000 for c in chosen)})


# ---------------------------------------------------------------- tasks


def test_a_thread_track_per_task_in_one_process(verbose: Converted) -> None:
    tracks = verbose.timeline.tracks
    process = tracks["AL5D board"]
    assert process.pid == 1 and process.parent == 0
    numbers = {
        fields["name"]: int(fields["number"])
        for _, fields in verbose.fields("k.create")
        if fields["kind"] in ("task", "kernel_task")
    }
    assert set(numbers) == set(TASKS)
    for task, number in numbers.items():
        assert tracks[task].tid == number and tracks[task].parent == process.uuid
    assert all(track.parent == process.uuid for track in tracks.values() if track is not process)
    assert set(verbose.summary.tasks) == set(TASKS)


def test_task_slices_follow_the_kernel_events(verbose: Converted) -> None:
    expected = expected_task_slices(verbose.events)
    last = verbose.events[-1].cycle
    for task in TASKS:
        slices = task_slices(verbose.timeline, task)
        assert len(slices) == len(expected[task]) > 10, task
        assert slices[0] == expected[task][0], task
        assert slices[-1] == expected[task][-1], task
        assert slices == expected[task], task
        first_create = min(
            cycle for cycle, fields in verbose.fields("k.create") if fields["name"] == task
        )
        assert slices[0][0] == first_create and slices[-1][1] == last
        assert all(a[1] == b[0] for a, b in itertools.pairwise(slices)), task


def test_running_slices_are_the_switches_to_each_task(verbose: Converted) -> None:
    switches = Counter(fields["to"] for _, fields in verbose.fields("k.switch"))
    starts = Counter(fields["task"] for _, fields in verbose.fields("k.start"))
    for task in TASKS:
        running = [s for s in verbose.timeline.slices[task] if s.name == "Running"]
        assert len(running) == switches[task] + starts[task], task
        begins = sorted(
            [cycle * NS for cycle, fields in verbose.fields("k.switch") if fields["to"] == task]
            + [cycle * NS for cycle, fields in verbose.fields("k.start") if fields["task"] == task]
        )
        assert [s.begin for s in running] == begins, task


def test_blocked_slices_name_the_object_and_carry_the_wait(verbose: Converted) -> None:
    scom = verbose.timeline.slices["SCOM"]
    assert Counter(s.name for s in scom)["Blocked on xSerialReceive"] > 400
    blocked = next(s for s in scom if s.name == "Blocked on xSerialReceive")
    assert blocked.args == {"on": "xSerialReceive.xTasksWaitingToReceive"}
    service = next(s for s in verbose.timeline.slices["Tmr Svc"] if s.name.startswith("Blocked"))
    assert service.name == "Blocked on TmrQ, timeout"
    assert set(service.args) == {"on", "wake_tick"}
    assert {s.name for s in verbose.timeline.slices["LEDB"]} == {
        "Ready",
        "Running",
        "Blocked (delay)",
    }


def test_kernel_calls_are_instants_of_their_context(verbose: Converted) -> None:
    """In an interrupt handler: its track; before the scheduler starts: Kernel; else the
    calling task's track."""
    expected: dict[str, list[tuple[int, str, str, str]]] = defaultdict(list)
    started = in_isr = False
    for event in verbose.events:
        fields = dict(event.fields)
        started = started or event.kind == "k.start"
        in_isr = (in_isr or event.kind == "k.isr") and event.kind != "k.isr_exit"
        if event.kind == "k.op":
            track = "UART3 IRQ" if in_isr else fields["task"] if started else "Kernel"
            call = (event.cycle * NS, fields["call"], fields["object"], fields["result"])
            expected[track].append(call)
    assert set(expected) == {"Kernel", "UART3 IRQ", *TASKS} - {"IDLE"}
    assert [call[1] for call in expected["Kernel"]] == ["xTimerStart"]
    for track, calls in expected.items():
        instants = [i for i in verbose.timeline.instants[track] if "object" in i.args]
        assert [
            (i.ts, i.name, i.args["object"], str(i.args["result"])) for i in instants
        ] == calls, track


def test_a_reset_ends_every_slice_and_the_tasks_keep_their_tracks(
    with_resets: Converted,
) -> None:
    resets = [cycle for cycle, _ in with_resets.fields("reset")]
    assert len(resets) == 2
    expected = expected_task_slices(with_resets.events)
    threads = [track for track in with_resets.timeline.tracks.values() if track.tid is not None]
    assert sorted(track.name for track in threads) == sorted(TASKS)  # one track each
    for task in TASKS:
        slices = task_slices(with_resets.timeline, task)
        assert slices == expected[task], task
        for reset in resets:
            assert not [s for s in slices if s[0] < reset < s[1]], (task, reset)
            assert any(s[1] == reset for s in slices), (task, reset)
            assert any(s[0] == reset and s[2] == "Ready" for s in slices), (task, reset)
    board = with_resets.timeline.instants["Board"]
    assert [(i.ts, i.name) for i in board] == [
        (resets[0] * NS, "reset (message)"),
        (resets[1] * NS, "reset (pin)"),
    ]


def test_suspended_deleted_and_priority_inheritance(tmp_path: Path) -> None:
    trace = _bad_trace(
        tmp_path,
        "0 0 k.create task=none kind=task name=A priority=2 number=1 free_heap=100",
        "0 0 k.create task=A kind=task name=B priority=1 number=2 free_heap=90",
        "0 0 k.create task=A kind=kernel_task name=IDLE priority=0 number=3 free_heap=80",
        "0 0 k.start task=A free_heap=80",
        "0 100 k.state task=A subject=B state=suspended on=none wake_tick=none",
        "0 150 k.inherit task=A holder=B base=1 to=2",
        "0 160 k.disinherit task=A holder=B from=2 to=1",
        "0 200 k.resched task=A",
        "0 300 k.deleted task=A victim=B",
        "0 300 k.state task=A subject=B state=deleted on=none wake_tick=none",
        "0 400 k.state task=A subject=A state=blocked on=none wake_tick=5",
        "0 400 k.switch task=A from=A to=IDLE",
        "0 500 k.state task=IDLE subject=A state=ready on=none wake_tick=none",
        "0 500 k.switch task=IDLE from=IDLE to=A",
        "0 900 led level=1",
    )
    export_perfetto(trace, tmp_path / "x.pftrace")
    timeline = read_pftrace(tmp_path / "x.pftrace")
    assert task_slices(timeline, "B") == [(0, 100, "Ready"), (100, 300, "Suspended")]
    assert task_slices(timeline, "A") == [
        (0, 0, "Ready"),
        (0, 400, "Running"),
        (400, 500, "Blocked (delay)"),
        (500, 500, "Ready"),
        (500, 900, "Running"),
    ]
    assert task_slices(timeline, "IDLE") == [
        (0, 400, "Ready"),
        (400, 500, "Running"),
        (500, 900, "Ready"),
    ]
    assert [(i.ts // NS, i.name, i.args) for i in timeline.instants["B"]] == [
        (150, "priority inherited", {"by": "A", "base": 1, "to": 2}),
        (160, "priority disinherited", {"from": 2, "to": 1}),
        (300, "Deleted", {}),
    ]
    kernel = [(i.ts // NS, i.name) for i in timeline.instants["Kernel"]]
    assert kernel == [(0, "scheduler started"), (200, "PendSV, no switch")]


def test_a_reset_empties_the_queues_and_frees_the_mutexes(tmp_path: Path) -> None:
    trace = _bad_trace(
        tmp_path,
        "0 0 k.create task=none kind=queue name=q ret=1 free_heap=100",
        "0 0 k.create task=none kind=mutex name=m ret=1 free_heap=90",
        "0 0 k.create task=none kind=task name=A priority=1 number=7 free_heap=80",
        "0 0 k.start task=A free_heap=80",
        "0 10 k.op task=A call=xQueueSendToBack object=q result=1",
        "0 20 k.op task=A call=xQueueSendToFront object=q result=1",
        "0 25 k.op task=A call=xQueuePeek object=q result=1,0x01",
        "0 30 k.op task=A call=xQueueSendToBack object=q result=0",
        "0 40 k.op task=A call=xSemaphoreTake object=m result=1",
        "0 50 reset cause=pin",
        "0 60 led level=0",
    )
    export_perfetto(trace, tmp_path / "x.pftrace")
    timeline = read_pftrace(tmp_path / "x.pftrace")
    assert [(ts // NS, v) for ts, v in timeline.counters["q depth"]] == [
        (0, 0),
        (10, 1),
        (20, 2),
        (50, 0),
    ]
    assert [(ts // NS, v) for ts, v in timeline.counters["m holder"]] == [(0, 0), (40, 7), (50, 0)]
    assert task_slices(timeline, "A") == [(0, 0, "Ready"), (0, 50, "Running")]
    (held,) = timeline.slices["m held by"]
    assert (held.begin // NS, held.end // NS, held.name) == (40, 50, "A")


# ---------------------------------------------------------------- interrupts, timers


def test_interrupts_ticks_and_timer_callbacks(verbose: Converted) -> None:
    timeline = verbose.timeline
    isrs = verbose.fields("k.isr")
    uart = timeline.slices["UART3 IRQ"]
    assert [s.begin for s in uart] == [cycle * NS for cycle, _ in isrs]
    assert all(s.begin == s.end and s.name == "Board._uart3_vector" for s in uart)
    assert {s.args["yield"] for s in uart} <= {0, 1}
    ticks = verbose.fields("k.tick")
    assert [i.ts for i in timeline.instants["SysTick"]] == [cycle * NS for cycle, _ in ticks]
    timers = verbose.fields("k.timer")
    exits = verbose.fields("k.timer_exit")
    callbacks = timeline.slices["Tmr Svc callbacks"]
    assert [(s.begin, s.end, s.name) for s in callbacks] == [
        (begin * NS, end * NS, fields["name"])
        for (begin, fields), (end, _) in zip(timers, exits, strict=True)
    ]
    assert callbacks[0].name == "SpeedControlTimer"


# ---------------------------------------------------------------- counters


def test_queue_depth_counts_passed_sends_and_receives(verbose: Converted) -> None:
    depth = 0
    expected: list[tuple[int, int]] = []
    for cycle, fields in verbose.fields("k.op"):
        if fields["object"] != "xSerialReceive" or fields["result"].split(",")[0] != "1":
            continue
        depth += 1 if "Send" in fields["call"] else -1 if fields["call"] == "xQueueReceive" else 0
        expected.append((cycle, depth))
    points = verbose.timeline.counters["xSerialReceive depth"]
    assert min(value for _, value in points) == 0 and max(value for _, value in points) >= 1
    for cycle in samples([cycle for cycle, _ in expected]):
        assert verbose.timeline.value_at("xSerialReceive depth", cycle * NS) == (
            last_at(expected, cycle) or 0
        ), cycle


def test_mutex_holder_and_held_slices(verbose: Converted) -> None:
    numbers = {
        fields["name"]: int(fields["number"])
        for _, fields in verbose.fields("k.create")
        if "number" in fields
    }
    holder: list[tuple[int, int]] = []
    for cycle, fields in verbose.fields("k.op"):
        if fields["object"] == "xMutex" and fields["result"] == "1":
            taken = fields["call"] == "xSemaphoreTake"
            holder.append((cycle, numbers[fields["task"]] if taken else 0))
    for cycle in samples([cycle for cycle, _ in holder]):
        assert verbose.timeline.value_at("xMutex holder", cycle * NS) == (
            last_at(holder, cycle) or 0
        ), cycle
    held = verbose.timeline.slices["xMutex held by"]
    takes = [(c, v) for c, v in holder if v]
    assert len(held) == len(takes)
    assert [(s.begin, s.name) for s in held[:3]] == [
        (c * NS, next(t for t, n in numbers.items() if n == v)) for c, v in takes[:3]
    ]


def test_pwm_led_enable_and_heap_counters(verbose: Converted, plain: Converted) -> None:
    for converted in (verbose, plain):
        timeline = converted.timeline
        pwm = converted.fields("pwm")
        for channel in (0, 2, 5):
            steps = [(c, int(f["value"])) for c, f in pwm if f["ch"] == str(channel)]
            for cycle in samples([c for c, _ in steps]):
                assert timeline.value_at(f"MR{channel}", cycle * NS) == last_at(steps, cycle)
        led = [(c, int(f["level"])) for c, f in converted.fields("led")]
        enable = [(c, int(f["mask"], 16)) for c, f in converted.fields("pwm_enable")]
        for cycle in samples([c for c, _ in pwm]):
            assert timeline.value_at("LED", cycle * NS) == last_at(led, cycle)
            assert timeline.value_at("PWM enable mask", cycle * NS) == last_at(enable, cycle)
        assert timeline.tracks["MR2"].unit == "PWM counts"
    heap_lines = [
        (e.cycle, int(dict(e.fields)["free_heap"]))
        for e in verbose.events
        if e.kind in ("k.heap", "k.create", "k.start")
    ]
    for cycle in samples([c for c, _ in heap_lines]):
        assert verbose.timeline.value_at("Free heap", cycle * NS) == last_at(heap_lines, cycle)
    assert verbose.timeline.tracks["Free heap"].unit == "UNIT_SIZE_BYTES"


# ---------------------------------------------------------------- instants


def test_packets_bytes_and_host_actions_are_instants(verbose: Converted, plain: Converted) -> None:
    for converted in (verbose, plain):
        timeline = converted.timeline
        packets = converted.fields("packet")
        on_tracks = timeline.instants["Packets rx"] + timeline.instants["Packets tx"]
        assert len(on_tracks) == len(packets) > 0
        for direction in ("rx", "tx"):
            mine = [(c, f) for c, f in packets if f["dir"] == direction]
            instants = timeline.instants[f"Packets {direction}"]
            assert [(i.ts, i.name) for i in instants] == [(c * NS, f["name"]) for c, f in mine]
        instr = next(i for i in timeline.instants["Packets rx"] if i.name == "INSTR")
        assert instr.args["commands"] == 25 and instr.args["cmd25"] == "304,0,215,0,0,22,40,0"
        xyz = next(i for i in timeline.instants["Packets tx"] if i.name == "XYZABG")
        assert xyz.args == {"x": 304, "y": 0, "z": 215, "alpha": 0, "beta": 0, "grip": 22}
        rx = converted.fields("rx")
        assert [(i.ts, i.name) for i in timeline.instants["UART RX"]] == [
            (c * NS, f["byte"]) for c, f in rx
        ]
        tx = converted.fields("tx")
        assert [i.ts for i in timeline.instants["UART TX"]] == [c * NS for c, _ in tx]
        host = converted.fields("host")
        assert [i.name for i in timeline.instants["Host"]] == [f["action"] for _, f in host]


def test_a_plain_trace_gives_the_board_tracks_only(
    plain: Converted, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    tracks = plain.timeline.tracks
    assert not [track for track in tracks.values() if track.tid is not None]
    assert {"UART RX", "UART TX", "Packets rx", "Packets tx", "Host", "LED"} <= set(tracks)
    assert {f"MR{n}" for n in range(7)} <= set(tracks)
    assert plain.summary.tasks == () and plain.summary.slices == 0
    out = tmp_path / "golden.pftrace"
    assert main(["perfetto", str(plain.trace), str(out)]) == 0
    captured = capsys.readouterr()
    assert captured.out == (
        f"{out}: {plain.summary.events} events, {plain.summary.tracks} tracks (0 tasks), "
        f"0 slices, {plain.summary.instants} instants, "
        f"{plain.summary.counter_values} counter values\n"
    )
    assert captured.err == (
        "al5d-fw perfetto: no task tracks: they need a verbose trace "
        "(al5d-fw run SCENARIO --verbose)\n"
    )


def test_health_crossings_are_instants_at_the_crossing(tmp_path: Path) -> None:
    trace = tmp_path / "health.trace"
    with TraceWriter(trace, HEADER) as writer:
        writer.write(TraceEvent(5_000, "led", (("level", "1"),)))
        crossing = (
            ("monitor", "overrun"),
            ("subject", "UART3"),
            ("crossed", "4200"),
            ("limit", "0"),
            ("what", "a received byte was lost"),
        )
        writer.write(TraceEvent(7_000, "health", crossing))
    export_perfetto(trace, tmp_path / "health.pftrace")
    (instant,) = read_pftrace(tmp_path / "health.pftrace").instants["Health"]
    assert (instant.ts, instant.name) == (42_000, "overrun: UART3")
    assert instant.args == {"crossed": 4200, "limit": 0, "what": "a received byte was lost"}


# ---------------------------------------------------------------- the file


@pytest.mark.parametrize("name", ["verbose", "plain"])
def test_the_file_is_what_the_protos_serialize(name: str, request: pytest.FixtureRequest) -> None:
    """The converter frames reused packet bytes itself: parsed and serialized again by
    the protobuf runtime, the file must come out byte for byte the same."""
    from perfetto.protos.perfetto.trace.perfetto_trace_pb2 import Trace

    converted: Converted = request.getfixturevalue(name)
    data = converted.out.read_bytes()
    assert Trace.FromString(data).SerializeToString() == data


def test_output_is_deterministic(verbose: Converted, tmp_path: Path) -> None:
    first, second, packed = tmp_path / "a.pftrace", tmp_path / "b.pftrace", tmp_path / "c.pftrace"
    export_perfetto(verbose.trace, first)
    export_perfetto(verbose.trace, second)
    gz = tmp_path / "pp.trace.gz"
    with TraceWriter(gz, TraceReader(verbose.trace).header) as writer:
        for event in verbose.events:
            writer.write(event)
    export_perfetto(gz, packed)
    assert first.read_bytes() == second.read_bytes() == packed.read_bytes()
    assert verbose.summary.tracks == len(verbose.timeline.tracks)
    assert verbose.summary.events == len(verbose.events)


def test_cli_summary(
    verbose: Converted, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "pp.pftrace"
    assert main(["perfetto", str(verbose.trace), str(out)]) == 0
    captured = capsys.readouterr()
    s = verbose.summary
    assert captured.err == ""
    assert captured.out == (
        f"{out}: {s.events} events, {s.tracks} tracks (6 tasks), {s.slices} slices, "
        f"{s.instants} instants, {s.counter_values} counter values\n"
    )
    assert s.slices == sum(len(slices) for slices in verbose.timeline.slices.values())
    assert s.instants == sum(len(instants) for instants in verbose.timeline.instants.values())


def _run(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    code = main(["perfetto", *args])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def _bad_trace(tmp_path: Path, *lines: str) -> Path:
    path = tmp_path / "bad.trace"
    path.write_text("\n".join([*HEADER.lines(), *lines]) + "\n", encoding="ascii")
    return path


@pytest.mark.parametrize(
    ("lines", "message"),
    [
        (["0 5 pwm ch=1"], "line 7: pwm event without field value"),
        (["0 5 pwm ch=1 value=x"], "line 7: pwm value='x' is not an integer"),
        (["0 0 led level=0", "0 5 pwm ch=9 value=1"], "line 8: pwm ch='9' is not a match"),
        (
            ["0 5 k.switch task=A from=A to=B"],
            "line 7: task 'A' was never created (no k.create)",
        ),
        (["0 5 pwm ch=1 value=5", "0 4 led level=1"], "line 8: cycle 4 is before"),
    ],
)
def test_cli_bad_events(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], lines: list[str], message: str
) -> None:
    trace = _bad_trace(tmp_path, *lines)
    out = tmp_path / "x.pftrace"
    code, stdout, stderr = _run(capsys, str(trace), str(out))
    assert (code, stdout) == (2, "")
    assert stderr.startswith(f"al5d-fw perfetto: {trace}: line ") and message in stderr
    assert stderr.count("\n") == 1 and "Traceback" not in stderr
    assert sorted(path.name for path in tmp_path.iterdir()) == ["bad.trace"]


def test_cli_bad_files(
    verbose: Converted, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    missing = tmp_path / "missing.trace"
    code, _, stderr = _run(capsys, str(missing), str(tmp_path / "x.pftrace"))
    assert (code, stderr) == (2, f"al5d-fw perfetto: {missing}: No such file or directory\n")
    text = tmp_path / "notes.txt"
    text.write_text("hello\n", encoding="ascii")
    code, _, stderr = _run(capsys, str(text), str(tmp_path / "x.pftrace"))
    assert code == 2 and stderr.count("\n") == 1 and "not an al5d-fw trace" in stderr
    code, _, stderr = _run(capsys, str(verbose.trace), str(tmp_path / "no" / "x.pftrace"))
    assert code == 2 and stderr.count("\n") == 1 and "no such directory" in stderr
    code, _, stderr = _run(capsys, str(verbose.trace), str(verbose.trace))
    assert code == 2 and "is the trace itself" in stderr
    assert sorted(path.name for path in tmp_path.iterdir()) == ["notes.txt"]


def test_library_error_type(tmp_path: Path) -> None:
    trace = _bad_trace(tmp_path, "0 5 k.state task=A subject=A state=odd on=none wake_tick=none")
    export_perfetto(trace, tmp_path / "ok.pftrace")  # a task that does not exist: no state
    trace = _bad_trace(
        tmp_path,
        "0 0 k.create task=none kind=task name=A priority=1 number=1 free_heap=10",
        "0 5 k.state task=A subject=A state=odd on=none wake_tick=none",
    )
    with pytest.raises(PerfettoExportError, match=r"line 8: k\.state state='odd'"):
        export_perfetto(trace, tmp_path / "x.pftrace")
    assert not (tmp_path / "x.pftrace").exists()


def test_without_the_perfetto_package(
    verbose: Converted,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    for name in [name for name in sys.modules if name.split(".")[0] == "perfetto"]:
        monkeypatch.setitem(sys.modules, name, None)
    monkeypatch.setitem(sys.modules, "perfetto", None)
    with pytest.raises(PerfettoUnavailableError, match=r"install al5d-fw\[perfetto\]"):
        export_perfetto(verbose.trace, tmp_path / "x.pftrace")
    code, stdout, stderr = _run(capsys, str(verbose.trace), str(tmp_path / "x.pftrace"))
    assert (code, stdout) == (2, "")
    assert stderr == (
        "al5d-fw perfetto: the perfetto package is not installed: install al5d-fw[perfetto]\n"
    )
    assert list(tmp_path.iterdir()) == []


# ---------------------------------------------------------------- the picture


PICTURE = "perfetto-pick-and-place.png"
PICTURE_SIZE = (1200, 760)
"""Pixels: 12 x 7.6 inches at 100 dpi."""
WINDOW_MS = (235.0, 535.0)
"""Virtual time shown: the program's upload (from 240 ms) and the first moves."""
COLOURS = {"Running": "tab:green", "Ready": "tab:orange", "Suspended": "tab:purple"}
BLOCKED_COLOUR = "0.75"


def render_timeline(timeline: Timeline, out: Path) -> None:
    """Task states as bars, the UART3 ISR and timer callbacks, and two counters, over
    WINDOW_MS, drawn from the read-back file: slices that last as bars of their length,
    zero-length Running slices, ISRs and callbacks as ticks (other zero-length states are
    invisible at this scale and left out)."""
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    start, stop = WINDOW_MS
    low, high = start * 1e6, stop * 1e6
    figure = Figure(figsize=(12, 7.6), dpi=100, layout="constrained")
    bars, depth, pwm = figure.subplots(3, 1, sharex=True, height_ratios=(3.2, 1, 1.4))
    rows = [*TASKS, "UART3 IRQ", "Tmr Svc callbacks"]
    for row, name in enumerate(rows):
        spans: dict[str, list[tuple[float, float]]] = defaultdict(list)
        ticks: list[float] = []
        for s in timeline.slices[name]:
            if s.end < low or s.begin > high:
                continue
            colour = "tab:blue" if row >= len(TASKS) else COLOURS.get(s.name, BLOCKED_COLOUR)
            if s.end > s.begin:
                spans[colour].append((s.begin / 1e6, (s.end - s.begin) / 1e6))
            elif s.name == "Running" or row >= len(TASKS):
                ticks.append(s.begin / 1e6)
        for colour, items in spans.items():
            bars.broken_barh(items, (row - 0.4, 0.8), facecolors=colour)
        bars.vlines(ticks, row - 0.4, row + 0.4, colors="black", linewidth=0.5)
    bars.set_yticks(range(len(rows)), rows)
    bars.set_ylim(len(rows) - 0.5, -1.4)  # a free row at the top for the legend
    bars.set_title("golden/pick_and_place run --verbose, converted by al5d-fw perfetto")
    legend: list[Patch | Line2D] = [
        Patch(color=COLOURS["Running"], label="Running"),
        Patch(color=COLOURS["Ready"], label="Ready"),
        Patch(color=BLOCKED_COLOUR, label="Blocked"),
        Patch(color="tab:blue", label="ISR, callback"),
        Line2D([], [], color="black", linewidth=0.8, label="for no virtual time"),
    ]
    bars.legend(handles=legend, loc="upper right", ncols=5, fontsize="small")
    for axes, names, label in (
        (depth, ["xSerialReceive depth"], "items"),
        (pwm, ["MR1", "MR2", "MR3", "MR4", "MR5", "MR6"], "PWM counts"),
    ):
        for name in names:
            points = [(ts / 1e6, value) for ts, value in timeline.counters[name]]
            before = [p for p in points if p[0] <= start][-1:]
            inside = [p for p in points if start < p[0] <= stop]
            shown = [(start, before[0][1]), *inside] if before else inside
            xs = [x for x, _ in shown] + [stop]
            ys = [y for _, y in shown] + [shown[-1][1]]
            axes.step(xs, ys, where="post", label=name)
        axes.set_ylabel(label)
        axes.legend(loc="upper left", ncols=6, fontsize="small")
    depth.set_title(
        "counter tracks (xSerialReceive depth: 1, and 0 again, at each byte's instant)",
        fontsize="medium",
        loc="left",
    )
    pwm.set_xlim(start, stop)
    pwm.set_xlabel("virtual time (ms)")
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(figure)
    figure.savefig(out, format="png", metadata={"Software": "al5d-fw tests"})


def png_size(path: Path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and data[12:16] == b"IHDR"
    width, height = struct.unpack(">II", data[16:24])
    return width, height


def test_picture_of_the_timeline(verbose: Converted, tmp_path: Path) -> None:
    """Set AL5D_DOCS_PICTURES=1 to write the picture of docs/viewing.md."""
    directory = (
        ROOT / "docs" / "images" if os.environ.get("AL5D_DOCS_PICTURES") == "1" else tmp_path
    )
    directory.mkdir(parents=True, exist_ok=True)
    out = directory / PICTURE
    render_timeline(verbose.timeline, out)
    assert png_size(out) == PICTURE_SIZE
