"""Speed of ``al5d-fw perfetto`` (pytest-benchmark; not part of the test suite).

Run: ``.venv/bin/python -m pytest benchmarks/bench_perfetto.py --benchmark-only -s``. It
converts a synthetic verbose trace of about one million events to a Perfetto trace and
prints events per second. Target: under 10 s. The trace repeats one millisecond of a busy
board, with the events in the order the recorder writes them: a SysTick that wakes the timer
service (a timer callback taking the mutex and latching three match values), a received
byte (UART ISR, queue send, switch to SCOM, queue receive, SCOM blocks again), a sent byte,
MAIN delaying, and every few rounds a decoded packet, a heap change or an LED toggle. The
kernel events are consistent (every switch names the task running), so every rule of the
converter runs. Under ``--benchmark-disable`` (the CI smoke run) the trace is 2 000 rounds.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from al5d_fw.trace import TraceEvent, TraceHeader, TraceWriter

ROUNDS = 39_400
"""Rounds of the full benchmark (25.4 events each on average: 1 000 000 events)."""
SMOKE_ROUNDS = 2_000
HEADER = TraceHeader("al5d-fw bench", "cmsis-cubic/lerp", "bench", verbose=True)
TICK = 100_000
"""CPU cycles per SysTick (1 ms)."""
_HEX = tuple(f"0x{byte:02X}" for byte in range(256))
_NONE = "none"
Fields = tuple[tuple[str, str], ...]


def _k(task: str, *fields: tuple[str, str]) -> Fields:
    return (("task", task), *fields)


def _state(task: str, subject: str, state: str, on: str, wake: str) -> Fields:
    return _k(task, ("subject", subject), ("state", state), ("on", on), ("wake_tick", wake))


def _switch(source: str, target: str) -> Fields:
    return _k(source, ("from", source), ("to", target))


def _op(task: str, call: str, target: str, result: str) -> Fields:
    return _k(task, ("call", call), ("object", target), ("result", result))


def _start() -> Iterator[TraceEvent]:
    """Power-on: the kernel objects and tasks, the scheduler started, the board's state."""
    mutex = (("kind", "mutex"), ("name", "xMutex"), ("ret", "1"), ("free_heap", "8008"))
    queue = (("kind", "queue"), ("name", "xSerialReceive"), ("ret", "1"), ("free_heap", "7000"))
    yield TraceEvent(0, "k.create", _k(_NONE, *mutex))
    yield TraceEvent(0, "k.create", _k(_NONE, *queue))
    tasks = (("task", "SCOM", "4"), ("task", "MAIN", "3"), ("kernel_task", "IDLE", "0"))
    for number, (kind, name, priority) in enumerate((*tasks, ("kernel_task", "Tmr Svc", "5")), 1):
        fields = (("kind", kind), ("name", name), ("priority", priority), ("number", str(number)))
        heap = ("free_heap", str(6_000 - 500 * number))
        yield TraceEvent(0, "k.create", _k("SCOM", *fields, heap))
    yield TraceEvent(0, "k.start", _k("Tmr Svc", ("free_heap", "4000")))
    for channel in range(7):
        yield TraceEvent(0, "pwm", (("ch", str(channel)), ("value", str(37_000 + channel))))
    yield TraceEvent(0, "pwm_enable", (("mask", "0x7E"),))
    yield TraceEvent(0, "led", (("level", "0"),))
    yield TraceEvent(
        0, "k.state", _state("Tmr Svc", "Tmr Svc", "blocked", "TmrQ.xTasksWaitingToReceive", "20")
    )
    yield TraceEvent(0, "k.switch", _switch("Tmr Svc", "IDLE"))


def _round(index: int) -> Iterator[TraceEvent]:
    """One millisecond: IDLE running at its start and at its end."""
    base = (index + 1) * TICK
    byte = _HEX[index * 7 & 0xFF]
    wake = str(index + 2)
    yield TraceEvent(base, "k.tick", _k("IDLE"))
    yield TraceEvent(base, "k.state", _state("IDLE", "MAIN", "ready", _NONE, _NONE))
    yield TraceEvent(base, "k.state", _state("IDLE", "Tmr Svc", "ready", _NONE, _NONE))
    yield TraceEvent(base, "k.switch", _switch("IDLE", "Tmr Svc"))
    yield TraceEvent(base + 100, "k.timer", _k("Tmr Svc", ("name", "SpeedControlTimer")))
    yield TraceEvent(base + 100, "k.op", _op("Tmr Svc", "xSemaphoreTake", "xMutex", "1"))
    for channel in (1, 2, 3):
        value = str(36_000 + (index * channel) % 3_000)
        yield TraceEvent(base + 100, "pwm", (("ch", str(channel)), ("value", value)))
    yield TraceEvent(base + 2_500, "k.op", _op("Tmr Svc", "xSemaphoreGive", "xMutex", "1"))
    yield TraceEvent(base + 2_500, "k.timer_exit", _k("Tmr Svc", ("name", "SpeedControlTimer")))
    yield TraceEvent(
        base + 2_500,
        "k.state",
        _state("Tmr Svc", "Tmr Svc", "blocked", "TmrQ.xTasksWaitingToReceive", str(index + 21)),
    )
    yield TraceEvent(base + 2_500, "k.switch", _switch("Tmr Svc", "MAIN"))
    rx = base + 20_000
    yield TraceEvent(rx, "rx", (("byte", byte), ("overrun", "0")))
    yield TraceEvent(rx, "k.isr", _k("MAIN", ("name", "Board._uart3_vector")))
    yield TraceEvent(rx, "k.state", _state("MAIN", "SCOM", "ready", _NONE, _NONE))
    yield TraceEvent(rx, "k.op", _op("MAIN", "xQueueSendToBackFromISR", "xSerialReceive", "1,1"))
    yield TraceEvent(rx, "k.isr_exit", _k("MAIN", ("name", "Board._uart3_vector"), ("yield", "1")))
    yield TraceEvent(rx, "k.switch", _switch("MAIN", "SCOM"))
    yield TraceEvent(rx + 300, "k.op", _op("SCOM", "xQueueReceive", "xSerialReceive", f"1,{byte}"))
    yield TraceEvent(
        rx + 300,
        "k.state",
        _state("SCOM", "SCOM", "blocked", "xSerialReceive.xTasksWaitingToReceive", _NONE),
    )
    yield TraceEvent(rx + 300, "k.switch", _switch("SCOM", "MAIN"))
    yield TraceEvent(base + 40_000, "tx", (("byte", _HEX[index & 0xFF]),))
    if index % 8 == 0:
        fields = tuple((f"q{joint}", str(index % 90 - joint)) for joint in range(6))
        yield TraceEvent(base + 40_000, "packet", (("dir", "tx"), ("name", "ANGLES"), *fields))
    elif index % 8 == 4:
        yield TraceEvent(
            base + 40_000, "k.heap", _k("MAIN", ("free_heap", str(3_000 + index % 64)))
        )
    elif index % 8 == 6:
        yield TraceEvent(base + 40_000, "led", (("level", str(index // 8 & 1)),))
    yield TraceEvent(base + 60_000, "k.state", _state("MAIN", "MAIN", "blocked", _NONE, wake))
    yield TraceEvent(base + 60_000, "k.switch", _switch("MAIN", "IDLE"))


def synthetic_events(rounds: int) -> Iterator[TraceEvent]:
    """The benchmark's trace: power-on, then ``rounds`` milliseconds."""
    yield from _start()
    for index in range(rounds):
        yield from _round(index)


def write_trace(path: Path, rounds: int) -> int:
    """Write the synthetic trace to ``path``; its number of events."""
    count = 0
    with TraceWriter(path, HEADER) as writer:
        for event in synthetic_events(rounds):
            writer.write(event)
            count += 1
    return count


@pytest.fixture(scope="module")
def trace(
    tmp_path_factory: pytest.TempPathFactory, request: pytest.FixtureRequest
) -> tuple[Path, int]:
    """The synthetic trace, written once: (path, events)."""
    rounds = SMOKE_ROUNDS if request.config.getoption("benchmark_disable") else ROUNDS
    path = tmp_path_factory.mktemp("bench_perfetto") / "busy.trace"
    return path, write_trace(path, rounds)


def test_convert_1m_events(benchmark: Any, trace: tuple[Path, int], tmp_path: Path) -> None:
    from al5d_fw.trace.perfetto import export_perfetto

    path, events = trace
    summary = benchmark.pedantic(export_perfetto, args=(path, tmp_path / "busy.pftrace"), rounds=3)
    assert summary.events == events
    assert summary.tasks == ("SCOM", "MAIN", "IDLE", "Tmr Svc")
    if benchmark.stats is None:  # None under --benchmark-disable (the CI smoke run)
        return
    mean = benchmark.stats.stats.mean
    benchmark.extra_info["seconds"] = mean
    size = (tmp_path / "busy.pftrace").stat().st_size
    print(
        f"\nperfetto {events:,} events: {mean:.2f} s ({events / mean:,.0f} events per s), "
        f"{size / 1e6:.0f} MB"
    )
