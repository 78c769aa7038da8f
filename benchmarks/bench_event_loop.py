"""Speed of the event loop (issue 13's figures; pytest-benchmark, not part of the test suite).

Run: ``.venv/bin/python -m pytest benchmarks/bench_event_loop.py --benchmark-only -s``.
Each figure is simulated seconds per wall second (or wall seconds for the whole process):

- the pick_and_place golden replayed with its trace written, in-process (run_scenario);
- a 25-command program (the golden's pick_and_place.txt) run cyclic for 60 s, no trace;
- an idle board (the whole firmware, fast-forward) over 10 simulated minutes, one run_until;
- ``al5d-fw run golden/pick_and_place.toml --trace OUT`` as a whole process (imports too,
  bytecode cached as in an installed package).
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path
from typing import Any

from al5d_fw.board import Board, ms
from al5d_fw.host.program_file import load_program
from al5d_fw.protocol import Command, MessageId
from al5d_fw.scenario import load_scenario, run_scenario

GOLDEN = Path(__file__).resolve().parent.parent / "golden"
CYCLIC_SECONDS = 60
IDLE_SECONDS = 600


def _report(benchmark: Any, seconds: float, label: str) -> None:
    if benchmark.stats is not None:  # None under --benchmark-disable (the CI smoke run)
        rate = seconds / benchmark.stats.stats.mean
        benchmark.extra_info["simulated s per wall s"] = rate
        print(f"\n{label}: {rate:,.0f} simulated s per wall s")


def test_pick_and_place_with_trace(benchmark: Any, tmp_path: Path) -> None:
    scenario = load_scenario(GOLDEN / "pick_and_place.toml")
    out = tmp_path / "out.trace"
    summary = benchmark.pedantic(run_scenario, args=(scenario, out), rounds=5)
    assert out.read_bytes() == (GOLDEN / "pick_and_place.trace").read_bytes()
    _report(benchmark, summary.end_cycle / ms(1000), "pick_and_place golden, trace on")


def run_cyclic() -> Board:
    board = Board()
    board.send_message(Command(MessageId.PWMON), at=ms(100))
    board.send_message(Command(MessageId.CYCLIC), at=ms(3_000))
    board.send_message(load_program(GOLDEN / "pick_and_place.txt"), at=ms(3_200))
    board.run_until(ms(CYCLIC_SECONDS * 1_000))
    return board


def test_cyclic_25_command_program(benchmark: Any) -> None:
    board = benchmark.pedantic(run_cyclic, rounds=3)
    state = board.state()
    assert state.cyclic and len(state.program) == 25
    _report(benchmark, CYCLIC_SECONDS, "25-command cyclic program, no trace")


def run_idle() -> Board:
    board = Board()
    board.run_until(ms(IDLE_SECONDS * 1_000))
    return board


def test_idle_board_ten_minutes(benchmark: Any) -> None:
    board = benchmark.pedantic(run_idle, rounds=3)
    assert board.now == ms(IDLE_SECONDS * 1_000)
    _report(benchmark, IDLE_SECONDS, "idle board, 10 min")


def run_process(out: Path, env: dict[str, str]) -> None:
    command = [sys.executable, "-m", "al5d_fw", "run", str(GOLDEN / "pick_and_place.toml")]
    subprocess.run([*command, "--trace", str(out)], check=True, capture_output=True, env=env)


def test_cli_run_pick_and_place_process(benchmark: Any, tmp_path: Path) -> None:
    """As an installed package runs: bytecode compiled once (kept in a temporary
    PYTHONPYCACHEPREFIX, whatever PYTHONDONTWRITEBYTECODE says)."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    env["PYTHONPYCACHEPREFIX"] = str(tmp_path / "pycache")
    out = tmp_path / "out.trace"
    run_process(out, env)
    benchmark.pedantic(run_process, args=(out, env), rounds=5)
    assert out.read_bytes() == (GOLDEN / "pick_and_place.trace").read_bytes()
    if benchmark.stats is not None:
        wall = benchmark.stats.stats.mean
        benchmark.extra_info["wall s"] = wall
        print(f"\nal5d-fw run golden/pick_and_place.toml --trace out: {wall:.3f} s wall")
