"""Scenario text from recorded host traffic: raw bytes at the exact CPU cycles they were sent.

:func:`record_raw_scenario` is what a live session (``al5d-fw serve --record``) writes; the
text loads back with :func:`~al5d_fw.scenario.parse_scenario` and replays byte for byte.
"""

from __future__ import annotations

from collections.abc import Sequence

from al5d_fw.firmware.fixed_point import DEFAULT_CONFIG, KinematicsConfig
from al5d_fw.scenario.format import CYCLES_PER_HOUR, DEFAULT_MAX_VIRTUAL_TIME_H, NAME_PATTERN

_ESCAPES = {'"': '\\"', "\\": "\\\\", "\b": "\\b", "\t": "\\t", "\n": "\\n", "\f": "\\f"}
_ESCAPES["\r"] = "\\r"


def toml_string(text: str) -> str:
    """``text`` as a TOML basic string literal (quotes included)."""
    out = []
    for char in text:
        if char in _ESCAPES:
            out.append(_ESCAPES[char])
        elif ord(char) < 0x20 or ord(char) == 0x7F:
            out.append(f"\\u{ord(char):04X}")
        else:
            out.append(char)
    return '"' + "".join(out) + '"'


def _check(name: str, chunks: Sequence[tuple[int, bytes]], end_cycle: int) -> None:
    if NAME_PATTERN.fullmatch(name) is None:
        raise ValueError(f"scenario name {name!r}: letters, digits, '_', '.', '-' (1..64)")
    previous = 0
    for index, (cycle, data) in enumerate(chunks):
        if cycle < previous:
            raise ValueError(f"chunk {index}: cycle {cycle} is before cycle {previous}")
        if not data:
            raise ValueError(f"chunk {index}: no bytes")
        previous = cycle
    if end_cycle < previous:
        raise ValueError(f"end_cycle {end_cycle} is before the last chunk (cycle {previous})")


def record_raw_scenario(
    name: str,
    chunks: Sequence[tuple[int, bytes]],
    end_cycle: int,
    description: str = "",
    math: KinematicsConfig = DEFAULT_CONFIG,
) -> str:
    """TOML text of a scenario that sends each ``(cycle, bytes)`` chunk (cycles since
    power-on, non-decreasing) with ``send_raw`` at ``at_cycle`` and ends at ``end_cycle``;
    a fixed-point configuration other than the firmware's is its ``[board] config`` (files
    by their absolute paths); a session longer than the default maximum virtual time gets
    a ``max_virtual_time_h`` to cover it. ValueError for a bad name, an empty chunk or
    cycles that go back."""
    _check(name, chunks, end_cycle)
    lines = [
        "# Host bytes recorded at the CPU cycles they were sent (al5d-fw); replay: al5d-fw run",
        "[scenario]",
        f"name = {toml_string(name)}",
        f"description = {toml_string(description)}",
        f"end_cycle = {end_cycle}",
    ]
    hours = -(-end_cycle // CYCLES_PER_HOUR)
    if hours > DEFAULT_MAX_VIRTUAL_TIME_H:
        lines.append(f"max_virtual_time_h = {hours}")
    if math != DEFAULT_CONFIG:
        lines += ["", "[board]", f"config = {toml_string(math.spec())}"]
    for cycle, data in chunks:
        lines += ["", "[[action]]", f"at_cycle = {cycle}", f'send_raw = "{data.hex(" ")}"']
    return "\n".join(lines) + "\n"
