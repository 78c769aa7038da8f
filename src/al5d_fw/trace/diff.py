"""Tick-by-tick comparison of two traces, and the PWM difference of two runs.

:func:`diff_traces` reads both traces as streams, groups each one's events by SysTick and
compares the ticks' event sequences after masking (masked kinds left out, masked fields
removed from their events). Memory stays flat: one tick of each trace, the context lines and
the counts. :func:`pwm_changes` compares the effective match values of channels 1..6.
"""

from __future__ import annotations

import gc
import heapq
import itertools
from collections import Counter, deque
from collections.abc import Callable, Collection, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from fnmatch import fnmatchcase
from operator import itemgetter
from pathlib import Path
from typing import TypeVar

from al5d_fw.mcu.pwm import CHANNELS
from al5d_fw.trace.events import CYCLES_PER_TICK, VERBOSE_KINDS
from al5d_fw.trace.format import TraceHeader, TraceReader, fields_text, parse_fields

SHOWN_PER_SIDE = 20
"""Events of the first diverging tick printed per trace; the rest are counted."""
_MASK_CACHE_SIZE = 1 << 15

_V = TypeVar("_V")

Group = tuple[int, list[str]]
"""One tick: its number and its (masked) event lines in order."""


@dataclass(frozen=True)
class DiffResult:
    """``equal``: same events after masking and the same verbose level (unless every
    kernel kind is masked); ``first_tick``: the first tick whose events differ (None if
    none does); ``report``: for a terminal; ``counts``: kind -> (events only in A, events
    only in B), summed over the ticks."""

    equal: bool
    first_tick: int | None
    report: str
    counts: Mapping[str, tuple[int, int]]


class _Table(dict[str, _V]):
    """A per-kind answer computed on first use."""

    def __init__(self, compute: Callable[[str], _V]) -> None:
        super().__init__()
        self._compute = compute

    def __missing__(self, kind: str) -> _V:
        value = self[kind] = self._compute(kind)
        return value


class _Mask:
    """Which kinds to drop and which fields to remove. Kind patterns are shell-style
    (``k.*``); a field is ``kind.field`` (last dot) or ``field`` for every kind."""

    def __init__(self, kinds: Collection[str], fields: Collection[str]) -> None:
        for spec in (*kinds, *fields):
            if not spec or spec.startswith(".") or spec.endswith("."):
                raise ValueError(f"bad mask {spec!r}")
        self.kinds = tuple(sorted(set(kinds)))
        self.fields = tuple(sorted(set(fields)))
        self._any_kind = frozenset(spec for spec in fields if "." not in spec)
        self._per_kind = tuple(spec.rpartition(".")[::2] for spec in fields if "." in spec)
        self.dropped: _Table[bool] = _Table(
            lambda kind: any(fnmatchcase(kind, pattern) for pattern in self.kinds)
        )
        self.removed = _Table(self._removed_fields)
        self._bodies: dict[str, str] = {}

    def _removed_fields(self, kind: str) -> tuple[str, ...]:
        """`` name=`` of each field removed from events of ``kind``."""
        named = {field for pattern, field in self._per_kind if fnmatchcase(kind, pattern)}
        return tuple(f" {name}=" for name in sorted(self._any_kind | named))

    def describe(self) -> str:
        """One line naming the masks ('' without masks)."""
        parts = []
        if self.kinds:
            parts.append("masked kinds: " + ", ".join(self.kinds))
        if self.fields:
            parts.append("masked fields: " + ", ".join(self.fields))
        return "; ".join(parts)

    def apply(self, line: str, needles: tuple[str, ...]) -> str:
        """``line`` without the fields whose `` name=`` texts are ``needles``."""
        for needle in needles:
            if needle in line:
                break
        else:
            return line
        tick_text, cycle_text, body = line.split(" ", 2)
        masked = self._bodies.get(body)
        if masked is None:
            removed = {needle[1:-1] for needle in needles}
            kind, _, text = body.partition(" ")
            kept = tuple(item for item in parse_fields(text) if item[0] not in removed)
            masked = kind + fields_text(kept)
            if len(self._bodies) < _MASK_CACHE_SIZE:
                self._bodies[body] = masked
        return f"{tick_text} {cycle_text} {masked}"


def _groups(reader: TraceReader, mask: _Mask) -> Iterator[Group]:
    """The reader's ticks with their masked event lines (ticks without events are absent)."""
    if not mask.kinds and not mask.fields:
        for tick_text, records in itertools.groupby(reader.records(), key=itemgetter(0)):
            yield int(tick_text), [line for _, _, line in records]
        return
    dropped, removed = mask.dropped, mask.removed
    for tick_text, records in itertools.groupby(reader.records(), key=itemgetter(0)):
        lines = [
            mask.apply(line, needles) if (needles := removed[kind]) else line
            for _, kind, line in records
            if not dropped[kind]
        ]
        if lines:
            yield int(tick_text), lines


def _pairs(a: Iterator[Group], b: Iterator[Group]) -> Iterator[tuple[int, list[str], list[str]]]:
    """Both traces' ticks side by side, in tick order (a tick one side lacks is empty)."""
    ga, gb = next(a, None), next(b, None)
    while ga is not None or gb is not None:
        if gb is None or (ga is not None and ga[0] < gb[0]):
            assert ga is not None
            yield ga[0], ga[1], []
            ga = next(a, None)
        elif ga is None or gb[0] < ga[0]:
            yield gb[0], [], gb[1]
            gb = next(b, None)
        else:
            yield ga[0], ga[1], gb[1]
            ga, gb = next(a, None), next(b, None)


def _kind(line: str) -> str:
    return line.split(" ", 3)[2]


def _marked(lines: list[str], only: Counter[str], sign: str) -> list[str]:
    """The tick's lines, those not in the other trace marked with ``sign``."""
    left = Counter(only)
    shown = []
    for line in lines[:SHOWN_PER_SIDE]:
        if left[line] > 0:
            left[line] -= 1
            shown.append(f"    {sign} {line}")
        else:
            shown.append(f"      {line}")
    if len(lines) > SHOWN_PER_SIDE:
        shown.append(f"      ... and {len(lines) - SHOWN_PER_SIDE} more events in this tick")
    return shown or ["      (no events)"]


class _Comparison:
    """The running comparison: context, the first difference, counts by kind."""

    def __init__(self, context: int) -> None:
        self.context: deque[str] = deque(maxlen=context)
        self.first: list[str] = []
        self.first_tick: int | None = None
        self.last_tick: int | None = None
        self.ticks = 0
        self.differing_ticks = 0
        self.events = [0, 0]
        self.counts: dict[str, list[int]] = {}

    def add(self, tick: int, a: list[str], b: list[str]) -> None:
        """Compare one tick."""
        self.ticks += 1
        self.events[0] += len(a)
        self.events[1] += len(b)
        if a == b:
            if self.first_tick is None:
                self.context.extend(a)
            return
        only_a, only_b = Counter(a), Counter(b)
        only_a.subtract(b)
        only_b.subtract(a)
        only_a, only_b = +only_a, +only_b
        for side, only in enumerate((only_a, only_b)):
            for line, number in only.items():
                self.counts.setdefault(_kind(line), [0, 0])[side] += number
        self.differing_ticks += 1
        self.last_tick = tick
        if self.first_tick is None:
            self.first_tick = tick
            self.first = self._first_lines(tick, a, b, only_a, only_b)

    def _first_lines(
        self, tick: int, a: list[str], b: list[str], only_a: Counter[str], only_b: Counter[str]
    ) -> list[str]:
        start = tick * CYCLES_PER_TICK
        lines = [f"first difference at tick {tick} (cycles {start}..{start + CYCLES_PER_TICK - 1})"]
        if self.context:
            lines.append(f"  last {len(self.context)} matching events before it:")
            lines.extend(f"      {line}" for line in self.context)
        if not only_a and not only_b:
            lines.append("  the same events in a different order")
        lines.append(f"  tick {tick} in A ({len(a)} events; - not in B):")
        lines.extend(_marked(a, only_a, "-"))
        lines.append(f"  tick {tick} in B ({len(b)} events; + not in A):")
        lines.extend(_marked(b, only_b, "+"))
        return lines

    def count_table(self) -> list[str]:
        """The differing events by kind, as aligned lines."""
        kinds = sorted(self.counts)
        width = max(len(kind) for kind in [*kinds, "total"])
        lines = [f"  {'kind':<{width}}  only in A  only in B"]
        for kind in kinds:
            in_a, in_b = self.counts[kind]
            lines.append(f"  {kind:<{width}}  {in_a:>9}  {in_b:>9}")
        total_a = sum(count[0] for count in self.counts.values())
        total_b = sum(count[1] for count in self.counts.values())
        lines.append(f"  {'total':<{width}}  {total_a:>9}  {total_b:>9}")
        return lines


def _header_notes(a: TraceHeader, b: TraceHeader, kernel_masked: bool) -> tuple[list[str], bool]:
    """Notes on header differences, and whether the verbose levels differ in a way that
    counts (not when ``kernel_masked``: every kernel kind is masked)."""
    notes = [
        f"note: header {name} differs: A {left!r}, B {right!r}"
        for name, left, right in (
            ("firmware", a.firmware, b.firmware),
            ("scenario", a.scenario, b.scenario),
        )
        if left != right
    ]
    if a.fixmath != b.fixmath:
        notes += [
            "note: the fixed-point configurations differ (header fixmath):",
            f"  A {a.fixmath}",
            f"  B {b.fixmath}",
        ]
    verbose_differs = a.verbose != b.verbose
    if verbose_differs:
        levels = f"A {'yes' if a.verbose else 'no'}, B {'yes' if b.verbose else 'no'}"
        if kernel_masked:
            notes.append(f"note: header verbose differs: {levels} (the kernel events are masked)")
        else:
            notes.append(f"verbose differs: {levels} (the traces count as different)")
    return notes, verbose_differs and not kernel_masked


def _report(
    paths: tuple[Path, Path], mask: _Mask, notes: list[str], comparison: _Comparison, equal: bool
) -> str:
    lines = [f"A: {paths[0]}", f"B: {paths[1]}"]
    if mask.describe():
        lines.append(mask.describe())
    lines.extend(notes)
    events_a, events_b = comparison.events
    compared = f"events: {events_a} in A, {events_b} in B"
    if comparison.first_tick is None:
        verdict = "equal" if equal else "the same events"
        lines.append(f"{verdict}: {comparison.ticks} ticks with events; {compared}")
        return "\n".join(lines)
    lines.extend(comparison.first)
    lines.append("differing events by kind:")
    lines.extend(comparison.count_table())
    lines.append(
        f"{comparison.differing_ticks} of {comparison.ticks} ticks with events differ (first "
        f"{comparison.first_tick}, last {comparison.last_tick}); {compared}"
    )
    return "\n".join(lines)


@contextmanager
def _collector_paused() -> Iterator[None]:
    """The cyclic garbage collector off: the comparison makes millions of short-lived
    acyclic objects (freed by reference counting) and the collector's passes over them
    would cost a fifth of the time."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()


def diff_traces(
    a: Path | str,
    b: Path | str,
    mask_kinds: Collection[str] = (),
    mask_fields: Collection[str] = (),
    context: int = 3,
) -> DiffResult:
    """Compare traces ``a`` and ``b`` tick by tick. ``mask_kinds``: kinds (shell patterns,
    ``k.*``) left out; ``mask_fields``: ``kind.field`` or ``field`` removed before comparing;
    ``context``: matching events shown before the first difference. TraceFormatError for a
    bad trace, OSError for an unreadable file, ValueError for a bad mask or context."""
    if context < 0:
        raise ValueError(f"context must be >= 0, not {context}")
    mask = _Mask(mask_kinds, mask_fields)
    comparison = _Comparison(context)
    with TraceReader(a) as reader_a, TraceReader(b) as reader_b, _collector_paused():
        kernel_masked = all(mask.dropped[kind] for kind in sorted(VERBOSE_KINDS))
        notes, verbose_differs = _header_notes(reader_a.header, reader_b.header, kernel_masked)
        for tick, lines_a, lines_b in _pairs(_groups(reader_a, mask), _groups(reader_b, mask)):
            comparison.add(tick, lines_a, lines_b)
    equal = comparison.first_tick is None and not verbose_differs
    counts = {kind: (pair[0], pair[1]) for kind, pair in sorted(comparison.counts.items())}
    report = _report((Path(a), Path(b)), mask, notes, comparison, equal)
    return DiffResult(equal, comparison.first_tick, report, counts)


def _pwm_values(path: Path | str, side: int) -> Iterator[tuple[int, int, int, int]]:
    """(cycle, side, channel, value) of the trace's pwm events for channels 1..6."""
    with TraceReader(path) as reader:
        for event in reader:
            if event.kind != "pwm":
                continue
            try:
                channel, value = int(event.get("ch")), int(event.get("value"))
            except (KeyError, ValueError):
                raise ValueError(f"{path}: bad pwm event at cycle {event.cycle}") from None
            if channel in CHANNELS:
                yield event.cycle, side, channel, value


def pwm_changes(a: Path | str, b: Path | str) -> dict[int, tuple[int, int]]:
    """Per channel 1..6: (number of cycles with a pwm event of that channel in either trace
    at which the two effective values differ, the largest |A - B| there, PWM counts). A
    channel with no value yet on one side differs there without a delta."""
    values: tuple[dict[int, int | None], ...] = tuple(
        dict.fromkeys(CHANNELS, None) for _ in range(2)
    )
    differing = dict.fromkeys(CHANNELS, 0)
    largest = dict.fromkeys(CHANNELS, 0)
    merged = heapq.merge(_pwm_values(a, 0), _pwm_values(b, 1), key=itemgetter(0))
    for _, group in itertools.groupby(merged, key=itemgetter(0)):
        touched = set()
        for _, side, channel, value in group:
            values[side][channel] = value
            touched.add(channel)
        for channel in touched:
            value_a, value_b = values[0][channel], values[1][channel]
            if value_a != value_b:
                differing[channel] += 1
                if value_a is not None and value_b is not None:
                    largest[channel] = max(largest[channel], abs(value_a - value_b))
    return {channel: (differing[channel], largest[channel]) for channel in CHANNELS}
