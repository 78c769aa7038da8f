"""Narrow faces (issue 13): outside rtos/ (and board.py, clock.py) no module reads TCB fields,
kernel lists or queue internals, and none but clock.py touches the clock's internals (``now``
has no setter: test_rtos_clock)."""

from __future__ import annotations

import re
from pathlib import Path

import al5d_fw

PACKAGE = Path(al5d_fw.__file__).parent
KERNEL_INTERNALS = re.compile(
    r"\.(generic_item|event_item|remaining_cycles|ready_lists|delayed_list|suspended_list"
    r"|pending_ready_list|messages_waiting)\b(?!_)"
)
CLOCK_INTERNALS = re.compile(r"clock\.(_\w+|advance|pop|pop_due)\b")


def modules(skip: tuple[str, ...]) -> list[Path]:
    return [
        path
        for path in sorted(PACKAGE.rglob("*.py"))
        if not any(path.relative_to(PACKAGE).as_posix().startswith(part) for part in skip)
    ]


def offenders(pattern: re.Pattern[str], skip: tuple[str, ...]) -> list[str]:
    found = []
    for path in modules(skip):
        for number, line in enumerate(path.read_text().splitlines(), 1):
            if pattern.search(line):
                found.append(f"{path.relative_to(PACKAGE)}:{number}: {line.strip()}")
    return found


def test_no_module_outside_the_kernel_reads_its_internals() -> None:
    assert offenders(KERNEL_INTERNALS, ("rtos/", "board.py", "clock.py")) == []


def test_no_module_reads_the_clocks_internals() -> None:
    assert offenders(CLOCK_INTERNALS, ("clock.py",)) == []


def test_the_patterns_find_what_they_look_for() -> None:
    assert KERNEL_INTERNALS.search("x = tcb.generic_item.container")
    assert not KERNEL_INTERNALS.search("q.messages_waiting_get()")
    assert CLOCK_INTERNALS.search("board.clock._queue")
    assert CLOCK_INTERNALS.search("self.clock._now = 5")  # now itself has no setter
