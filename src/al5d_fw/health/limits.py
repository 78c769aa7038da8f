"""The health limits and the ``--fail-on`` text that sets them (docs/health.md).

A spec is a comma-separated list of monitors, each with an optional threshold::

    starvation=100ms,overrun,queue-drop,timer-miss,logger-flood=10/s

- ``starvation[=TIME]``: a task Ready but not Running this long (``us``, ``ms`` or ``s``; a
  bare number is ms). Default 100 ms.
- ``overrun[=N]``: more than N UART RX overruns (default 0: the first one).
- ``queue-drop[=N]``: more than N items dropped by one queue (sent to it while full).
- ``timer-miss[=N]``: more than N periods of one software timer missed (the callback ran
  late, or skipped its work because a mutex was held).
- ``logger-flood[=R/s]``: more than R LOGGER messages within one second (default 10/s).
- ``stack=WORDS``: a task's stack high-water mark under WORDS words.
- ``heap=BYTES``: the free heap under BYTES bytes.

Times are held in CPU cycles.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, replace

from al5d_fw.errors import Al5dError
from al5d_fw.mcu.clocking import CYCLES_PER_MS

STARVATION = "starvation"
OVERRUN = "overrun"
QUEUE_DROP = "queue-drop"
TIMER_MISS = "timer-miss"
LOGGER_FLOOD = "logger-flood"
STACK = "stack"
HEAP = "heap"
MONITORS = (STARVATION, OVERRUN, QUEUE_DROP, TIMER_MISS, LOGGER_FLOOD, STACK, HEAP)
"""Every monitor with a limit, in report order."""

_TIME_UNITS = {"us": CYCLES_PER_MS // 1000, "ms": CYCLES_PER_MS, "s": 1000 * CYCLES_PER_MS}
_TIME = re.compile(r"([0-9]+)(us|ms|s)?")
_COUNT = re.compile(r"[0-9]+")
_RATE = re.compile(r"([0-9]+)(/s)?")
MAX_VALUE = 10**12
"""The largest number a limit accepts (no virtual time or count reaches it)."""


class HealthSpecError(Al5dError, ValueError):
    """A ``--fail-on`` or ``[health]`` spec that cannot be read; the text says why."""


@dataclass(frozen=True)
class Limits:
    """A threshold per monitor; None: the monitor reports figures but never trips.

    ``starvation`` in CPU cycles; ``overrun``, ``queue_drop``, ``timer_miss``: the counts
    allowed; ``logger_flood``: LOGGER messages allowed per second; ``stack``: words a
    high-water mark must keep; ``heap``: bytes the free heap must keep.
    """

    starvation: int | None = 100 * CYCLES_PER_MS
    overrun: int | None = 0
    queue_drop: int | None = 0
    timer_miss: int | None = None
    logger_flood: int | None = 10
    stack: int | None = None
    heap: int | None = None

    def value(self, monitor: str) -> int | None:
        """The threshold of ``monitor`` (a name of :data:`MONITORS`)."""
        value: int | None = getattr(self, _attribute(monitor))
        return value

    def overridden(self, thresholds: Mapping[str, int]) -> Limits:
        """These limits with ``thresholds`` (monitor name -> threshold) put in."""
        return replace(self, **{_attribute(name): value for name, value in thresholds.items()})

    def describe(self, monitor: str) -> str:
        """The threshold of ``monitor`` as text (``100 ms``, ``10/s``, ``0`` ...)."""
        return describe_threshold(monitor, self.value(monitor))


DEFAULT_LIMITS = Limits()
"""The limits every run reports crossings of (a ``health`` trace line); a run fails only
on the monitors named by ``--fail-on`` or the scenario's ``[health] fail_on``. Timer misses
have no default: SpeedControlTimer skips a period whenever a task holds the mutex at its
firing (docs/firmware.md decision 20), which the healthy firmware does now and then."""
BARE_THRESHOLDS = {
    STARVATION: 100 * CYCLES_PER_MS,
    OVERRUN: 0,
    QUEUE_DROP: 0,
    TIMER_MISS: 0,
    LOGGER_FLOOD: 10,
}
"""The threshold of a monitor named in a spec without a value."""


def _attribute(monitor: str) -> str:
    if monitor not in MONITORS:
        raise HealthSpecError(f"unknown monitor {monitor!r} (one of {', '.join(MONITORS)})")
    return monitor.replace("-", "_")


def describe_threshold(monitor: str, value: int | None) -> str:
    """A threshold as the spec writes it, with its unit."""
    if value is None:
        return "none"
    if monitor == STARVATION:
        return format_ms(value)
    if monitor == LOGGER_FLOOD:
        return f"{value}/s"
    if monitor == STACK:
        return f"{value} words"
    if monitor == HEAP:
        return f"{value} bytes"
    return str(value)


def format_ms(cycles: int) -> str:
    """CPU cycles as milliseconds with three decimals (``100.000 ms``)."""
    return f"{cycles / CYCLES_PER_MS:.3f} ms"


def parse_fail_on(spec: str | Iterable[str]) -> dict[str, int]:
    """Read a spec (text, or its comma-separated items): monitor name -> threshold.

    HealthSpecError names the item that cannot be read; a monitor named twice is one too.
    """
    items = spec.split(",") if isinstance(spec, str) else list(spec)
    thresholds: dict[str, int] = {}
    for raw in items:
        item = raw.strip()
        if not item:
            raise HealthSpecError(f"empty item in {','.join(items)!r}")
        name, _, value = item.partition("=")
        name = name.strip()
        if name not in MONITORS:
            raise HealthSpecError(f"{item!r}: unknown monitor (one of {', '.join(MONITORS)})")
        if name in thresholds:
            raise HealthSpecError(f"{item!r}: {name} is named twice")
        thresholds[name] = _threshold(name, value.strip(), item, "=" in item)
    return thresholds


def _threshold(name: str, value: str, item: str, given: bool) -> int:
    if given and not value:
        raise HealthSpecError(f"{item!r}: no value after '='")
    if not given:
        if name not in BARE_THRESHOLDS:
            raise HealthSpecError(f"{item!r}: {name} needs a value ({_FORMS[name]})")
        return BARE_THRESHOLDS[name]
    if name == STARVATION:
        number = _TIME.fullmatch(value)
        if number is None:
            raise HealthSpecError(f"{item!r}: not a time ({_FORMS[name]})")
        result = int(number[1]) * _TIME_UNITS[number[2] or "ms"]
    elif name == LOGGER_FLOOD:
        rate = _RATE.fullmatch(value)
        if rate is None:
            raise HealthSpecError(f"{item!r}: not a rate ({_FORMS[name]})")
        result = int(rate[1])
    else:
        if _COUNT.fullmatch(value) is None:
            raise HealthSpecError(f"{item!r}: not a whole number ({_FORMS[name]})")
        result = int(value)
    if result > MAX_VALUE:
        raise HealthSpecError(f"{item!r}: more than {MAX_VALUE}")
    return result


_FORMS = {
    STARVATION: "e.g. starvation=100ms, 500us or 2s",
    OVERRUN: "overrun or overrun=N",
    QUEUE_DROP: "queue-drop or queue-drop=N",
    TIMER_MISS: "timer-miss or timer-miss=N",
    LOGGER_FLOOD: "e.g. logger-flood=10/s",
    STACK: "stack=WORDS",
    HEAP: "heap=BYTES",
}
