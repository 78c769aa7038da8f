"""Start-up cost of the firmware path (issue 13 item 4): ``import al5d_fw.board`` in a fresh
interpreter, at most 0.1 s, with no numpy, matplotlib or pyvcd.

The benchmark times the whole child process (interpreter start included); the figure it
prints and records is the import's own, ``python -X importtime -c "import al5d_fw.board"``'s
cumulative time of al5d_fw.board, the best of the rounds (the least disturbed by other load).
Two cases: ``cached`` as an installed package runs (bytecode compiled once, kept in a
temporary PYTHONPYCACHEPREFIX), ``source`` with PYTHONDONTWRITEBYTECODE=1, where every
start compiles every module again (the development container sets it).
Run: ``.venv/bin/python -m pytest benchmarks/bench_startup.py --benchmark-only -s``.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

MODULE = "al5d_fw.board"
HEAVY = ("numpy", "matplotlib", "vcd")


def import_in_fresh_interpreter(env: dict[str, str]) -> tuple[float, str]:
    """(seconds importtime gives for MODULE, the heavy packages it left in sys.modules)."""
    code = f"import sys, {MODULE}; print(' '.join(m for m in {HEAVY!r} if m in sys.modules))"
    result = subprocess.run(
        [sys.executable, "-X", "importtime", "-c", code],
        capture_output=True,
        text=True,
        check=True,
        env=env,
    )
    line = next(ln for ln in result.stderr.splitlines() if ln.rstrip().endswith(f"| {MODULE}"))
    cumulative_us = int(line.split("|")[1])
    return cumulative_us / 1e6, result.stdout.strip()


@pytest.mark.parametrize("bytecode", ["cached", "source"])
def test_import_board(benchmark: Any, bytecode: str, tmp_path: Path) -> None:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    if bytecode == "cached":
        env["PYTHONPYCACHEPREFIX"] = str(tmp_path)
        import_in_fresh_interpreter(env)  # compiles and caches every module once
    else:
        env["PYTHONDONTWRITEBYTECODE"] = "1"
    runs: list[tuple[float, str]] = []
    benchmark.pedantic(lambda: runs.append(import_in_fresh_interpreter(env)), rounds=10)
    assert all(heavy == "" for _, heavy in runs), runs[0][1]
    best = min(seconds for seconds, _ in runs)
    benchmark.extra_info[f"import {MODULE}, s (importtime, best)"] = best
    print(f"\nimport {MODULE}, {bytecode}: {best:.3f} s (importtime, best of {len(runs)})")
