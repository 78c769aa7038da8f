"""Comparing two event lists as freertos-oracle/README.md says.

The ``text`` of task lists is ignored (its stack column is not comparable); the diagnostic
kinds may be left out on both sides.
"""

from __future__ import annotations

import json

from al5d_fw.oracle.scenario import Event

DIAGNOSTIC_KINDS = frozenset({"inherit", "disinherit", "deleted", "resched"})
"""Kernel-internal events that both sides may filter out."""


def comparable(events: list[Event], with_diagnostics: bool = True) -> list[Event]:
    """Events as compared: no ``text`` field; diagnostic kinds dropped if asked."""
    kept = []
    for event in events:
        if not with_diagnostics and event.get("ev") in DIAGNOSTIC_KINDS:
            continue
        kept.append({key: value for key, value in event.items() if key != "text"})
    return kept


def first_difference(
    expected: list[Event], observed: list[Event], with_diagnostics: bool = True
) -> int | None:
    """Index (in the compared lists) of the first differing event, None if identical."""
    left = comparable(expected, with_diagnostics)
    right = comparable(observed, with_diagnostics)
    for index, (a, b) in enumerate(zip(left, right, strict=False)):
        if a != b:
            return index
    return None if len(left) == len(right) else min(len(left), len(right))


def describe_difference(
    expected: list[Event],
    observed: list[Event],
    index: int,
    with_diagnostics: bool = True,
    context: int = 3,
) -> str:
    """The first differing event with ``context`` compared events on each side."""
    left = comparable(expected, with_diagnostics)
    right = comparable(observed, with_diagnostics)
    lines = [f"first difference at compared event {index}:"]
    for position in range(max(0, index - context), index + context + 1):
        if position >= max(len(left), len(right)):
            break
        marker = ">>" if position == index else "  "
        for side, events in (("recorded", left), ("observed", right)):
            shown = json.dumps(events[position]) if position < len(events) else "(none)"
            lines.append(f"{marker} {position:4d} {side}: {shown}")
    return "\n".join(lines)
