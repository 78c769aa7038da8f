"""What the health monitors cost (issue 15; pytest-benchmark, not part of the test suite).

Run: ``.venv/bin/python -m pytest benchmarks/bench_health.py --benchmark-only -s``.
The same work with the monitors on (every Board) and off (the kernel's observer swapped for
rtos.observer.NO_OBSERVER right after power-on, which only the benchmark does), in simulated
seconds per wall second:

- a 25-command program (the pick_and_place golden's) run cyclic for 60 s: context switches,
  timer firings, wake-ups, the hooks' busiest ordinary case;
- an idle board over 10 simulated minutes (fast-forward);
- a spinning AUTO (a cyclic program of the current pose, delay 0) for 3 s: starvation
  tracked on every tick. With the monitors on this is also issue 15's figure for a firmware
  flaw the emulator must stay usable on (docs/firmware.md, "A spinning AUTO"): AutModeTask's
  vTaskDelay(0) never blocks, each round is 133 us of modelled CPU and eight zero-time
  kernel calls, and LEDB and IDLE never run again.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from al5d_fw.board import Board, ms
from al5d_fw.host.program_file import load_program
from al5d_fw.protocol import Command, MessageId, Program, ProgramCommand
from al5d_fw.rtos.observer import NO_OBSERVER

GOLDEN = Path(__file__).resolve().parent.parent / "golden"
CYCLIC_SECONDS = 60
IDLE_SECONDS = 600
SPIN_SECONDS = 3
MODES = ["monitors on", "monitors off"]


def _board(mode: str) -> Board:
    board = Board()
    if mode == "monitors off":
        board.kernel.observer = NO_OBSERVER
    return board


def _report(benchmark: Any, seconds: float, label: str) -> None:
    if benchmark.stats is not None:  # None under --benchmark-disable
        rate = seconds / benchmark.stats.stats.mean
        benchmark.extra_info["simulated s per wall s"] = rate
        print(f"\n{label}: {rate:,.0f} simulated s per wall s")


def _cyclic(mode: str) -> Board:
    board = _board(mode)
    board.send_message(Command(MessageId.PWMON), at=ms(100))
    board.send_message(Command(MessageId.CYCLIC), at=ms(3_000))
    board.send_message(load_program(GOLDEN / "pick_and_place.txt"), at=ms(3_200))
    board.run_until(ms(CYCLIC_SECONDS * 1_000))
    return board


@pytest.mark.parametrize("mode", MODES)
def test_cyclic_program(benchmark: Any, mode: str) -> None:
    board = benchmark.pedantic(_cyclic, args=(mode,), rounds=3)
    assert len(board.state().program) == 25
    _report(benchmark, CYCLIC_SECONDS, f"25-command cyclic program, {mode}")


def _idle(mode: str) -> Board:
    board = _board(mode)
    board.run_until(ms(IDLE_SECONDS * 1_000))
    return board


@pytest.mark.parametrize("mode", MODES)
def test_idle_board(benchmark: Any, mode: str) -> None:
    board = benchmark.pedantic(_idle, args=(mode,), rounds=3)
    assert board.idle()
    _report(benchmark, IDLE_SECONDS, f"idle board, {mode}")


def _spin(mode: str) -> Board:
    board = _board(mode)
    board.send_message(Command(MessageId.PWMON), at=ms(10))
    board.send_message(Command(MessageId.CYCLIC), at=ms(100))
    here = ProgramCommand(304, 0, 215, 0, 0, 22, 50, 0)
    board.send_message(Program([here]), at=ms(110))
    board.run_until(ms(SPIN_SECONDS * 1_000))
    return board


@pytest.mark.parametrize("mode", MODES)
def test_spinning_auto(benchmark: Any, mode: str) -> None:
    board = benchmark.pedantic(_spin, args=(mode,), rounds=3)
    if mode == "monitors on":
        assert board.health_report().task("LEDB").longest_ready_cycles > ms(2_500)
    _report(benchmark, SPIN_SECONDS, f"spinning AUTO, {mode}")
