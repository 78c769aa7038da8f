"""The trace event model: one observable change of the board, at a CPU cycle.

A :class:`TraceEvent` is a kind and its fields as ``(name, value text)`` pairs in the kind's
fixed order (docs/trace-format.md lists every kind). Values are text so that a trace read
back compares equal to the events written, whatever produced them.
"""

from __future__ import annotations

from dataclasses import dataclass

from al5d_fw.mcu.clocking import CYCLES_PER_MS

FORMAT_VERSION = 1
"""The text format's version (header line ``# format: 1``)."""

CYCLES_PER_TICK = CYCLES_PER_MS
"""CPU cycles per SysTick (1 ms at 100 MHz), the trace's tick column and the diff's unit of
comparison."""

TICK_DIGITS = len(str(CYCLES_PER_TICK)) - 1
"""The tick column is the cycle column without its last TICK_DIGITS digits."""
if 10**TICK_DIGITS != CYCLES_PER_TICK:
    raise ImportError(f"the trace format needs 10**k cycles per tick, not {CYCLES_PER_TICK}")

BOARD_KINDS = frozenset({"pwm", "pwm_enable", "pwm_counter", "led", "rx", "tx", "reset"})
"""Kinds recorded from the board's own events."""

ANNOTATION_KINDS = frozenset({"packet", "host"})
"""Kinds that annotate (decoded packets, scenario actions) rather than observe."""

VERBOSE_KINDS = frozenset(
    {
        "k.switch",
        "k.op",
        "k.isr",
        "k.isr_exit",
        "k.create",
        "k.start",
        "k.inherit",
        "k.disinherit",
        "k.deleted",
        "k.resched",
        "k.state",
        "k.tick",
        "k.timer",
        "k.timer_exit",
        "k.heap",
    }
)
"""Kernel events, recorded only at the verbose level."""

KINDS = BOARD_KINDS | ANNOTATION_KINDS | VERBOSE_KINDS
"""Every kind a recorder writes."""


@dataclass(frozen=True, slots=True)
class TraceEvent:
    """One event: ``cycle`` (CPU cycles since power-on), ``kind`` and its ``fields``."""

    cycle: int
    kind: str
    fields: tuple[tuple[str, str], ...] = ()

    @property
    def tick(self) -> int:
        """SysTicks (ms) since power-on: ``cycle // CYCLES_PER_TICK``."""
        return self.cycle // CYCLES_PER_TICK

    def get(self, name: str) -> str:
        """The value of field ``name``; KeyError if the event has none."""
        for key, value in self.fields:
            if key == name:
                return value
        raise KeyError(name)

    def text(self, name: str) -> str:
        """The value of field ``name``; ValueError (naming the kind) if the event has none."""
        try:
            return self.get(name)
        except KeyError:
            raise ValueError(f"{self.kind} event without field {name}") from None

    def integer(self, name: str) -> int:
        """Field ``name`` as an integer (:func:`field_integer`); ValueError if it is missing
        or not one."""
        return field_integer(self.kind, name, self.text(name))


def field_integer(kind: str, name: str, text: str) -> int:
    """The text of field ``name`` of a ``kind`` event as an integer: decimal, or hex after
    ``0x`` (bytes, masks); ValueError naming the kind and the field if it is not one."""
    try:
        return int(text, 16) if text[:2] in ("0x", "0X") else int(text, 10)
    except ValueError:
        raise ValueError(f"{kind} {name}={text!r} is not an integer") from None
