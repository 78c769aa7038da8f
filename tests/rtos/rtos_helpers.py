"""Helpers for the kernel-model tests: small scenarios in the oracle format and event views.

:func:`run` replays a scenario both with fast-forward and stepped tick by tick and checks
that the two event streams are identical, so every scenario of the suite tests that too.
:func:`in_both_modes` does the same for a test that drives :class:`Kernel` directly.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, TypeVar

from al5d_fw.oracle.compare import first_difference
from al5d_fw.oracle.replay import replay
from al5d_fw.oracle.scenario import Event, Spec
from al5d_fw.rtos.config import FreeRTOSConfig
from al5d_fw.rtos.kernel import Kernel
from al5d_fw.rtos.trace import TraceEvent

REPO_ROOT = Path(__file__).resolve().parents[2]
ORACLE_VARIABLE = "AL5D_ORACLE_DIR"
"""The environment variable that names the folder of the real kernel's recordings."""
DEFAULT_ORACLE_DIR = REPO_ROOT.parent / "shared" / "freertos-oracle"
"""Where the recordings are without it: ``../shared/freertos-oracle`` beside the clone."""


def oracle_dir(environ: Mapping[str, str] = os.environ) -> Path:
    """The oracle's folder: ``$AL5D_ORACLE_DIR`` (relative to the current directory; unset
    or empty: :data:`DEFAULT_ORACLE_DIR`)."""
    chosen = environ.get(ORACLE_VARIABLE, "")
    return Path(chosen).expanduser().resolve() if chosen else DEFAULT_ORACLE_DIR


def oracle_missing(folder: Path) -> str:
    """The skip reason of the oracle tests when ``folder`` holds no recordings."""
    return (
        f"oracle recordings (*.json) not found in {folder}: set {ORACLE_VARIABLE} to the "
        "freertos-oracle folder (default: ../shared/freertos-oracle beside the clone)"
    )


ORACLE_DIR = oracle_dir()
ORACLE_FILES = sorted(ORACLE_DIR.glob("*.json")) if ORACLE_DIR.is_dir() else []
"""The recordings (none if the folder is missing)."""
ORACLE_SKIP = oracle_missing(ORACLE_DIR)
RECORDINGS_DIR = Path(__file__).resolve().parent / "recordings"
FOREVER = "portMAX_DELAY"
ResultT = TypeVar("ResultT")


def task(
    name: str, priority: int, ops: list[dict[str, Any]], at_end: str = "suspend", stack: int = 128
) -> dict[str, Any]:
    """A scenario task."""
    return {"name": name, "priority": priority, "stack_words": stack, "ops": ops, "at_end": at_end}


def scenario(
    tasks: list[dict[str, Any]],
    run_ticks: int,
    objects: list[dict[str, Any]] | None = None,
    isr: list[dict[str, Any]] | None = None,
    config: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """A scenario object (README section 1)."""
    data: dict[str, Any] = {"name": "test", "tasks": tasks, "run_ticks": run_ticks}
    if objects:
        data["objects"] = objects
    if isr:
        data["isr"] = isr
    if config:
        data["config"] = config
    return data


def run(data: dict[str, Any]) -> list[Event]:
    """Replay ``data`` fast-forwarded and stepped; assert identical; the events."""
    fast = replay(Spec(data, "scenario"), fast_forward=True)
    stepped = replay(Spec(data, "scenario"), fast_forward=False)
    assert first_difference(stepped, fast) is None
    return fast


def traced_kernel(fast_forward: bool, **options: Any) -> tuple[Kernel, list[TraceEvent]]:
    """A kernel (default configuration) whose trace sink appends to the returned list."""
    events: list[TraceEvent] = []
    kernel = Kernel(FreeRTOSConfig(), trace=events.append, fast_forward=fast_forward, **options)
    return kernel, events


def in_both_modes(run_once: Callable[[bool], ResultT]) -> ResultT:
    """``run_once(fast_forward)`` fast-forwarded and stepped; assert equal results; the result.

    ``run_once`` builds its own kernel with the given ``fast_forward`` and returns what the
    test checks, including the kernel's trace events, so the two event streams are compared.
    """
    fast = run_once(True)
    stepped = run_once(False)
    assert fast == stepped
    return fast


def switches(events: list[Event]) -> list[tuple[int, str, str]]:
    """(tick, from, to) of every context switch."""
    return [(e["tick"], e["from"], e["to"]) for e in events if e["ev"] == "switch"]


def records(events: list[Event]) -> list[tuple[int, str, str]]:
    """(tick, task, label) of every record op."""
    return [(e["tick"], e["task"], e["label"]) for e in events if e["ev"] == "record"]


def rets(events: list[Event], op: str) -> list[tuple[int, str, dict[str, Any]]]:
    """(tick, task, result fields) of every ``ret`` of ``op``."""
    skip = {"ev", "tick", "task", "op"}
    return [
        (e["tick"], e["task"], {k: v for k, v in e.items() if k not in skip})
        for e in events
        if e["ev"] == "ret" and e["op"] == op
    ]


def kinds(events: list[Event], *wanted: str) -> list[Event]:
    """The events of the given kinds, in order."""
    return [e for e in events if e["ev"] in wanted]
