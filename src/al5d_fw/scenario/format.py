"""Scenario files (TOML, docs/scenarios.md): parse and validate into a :class:`Scenario`.

A scenario is data: a ``[scenario]`` table (name, description, end time), optional
``[board]`` (the fixed-point configuration, firmware settings) and ``[wire]`` (wire profile)
tables, then
``[[action]]`` tables, each one host action at a virtual time. Every problem is a
:class:`ScenarioError` whose text is ``<file>:<line>: <reason>``.

Times in the file are integer milliseconds (``at_ms``, ``after_ms``, ``wait_ms``, ...) or CPU
cycles (``at_cycle``, ``end_cycle``); in the parsed :class:`Scenario` every time is in CPU
cycles (100 000 per ms).

Limits (docs/scenarios.md, "Limits"): a file of at most 1 MiB, a regular file; arrays and
inline tables nested at most 32 deep and integers within int64 (both checked on the text,
before tomllib: :mod:`al5d_fw.scenario.limits`); every time, and the longest the run can
last, within :data:`DEFAULT_MAX_VIRTUAL_TIME_H` hours of virtual time unless
``[scenario] max_virtual_time_h`` says otherwise.
"""

from __future__ import annotations

import dataclasses
import re
import tomllib
from collections.abc import Callable, Collection, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TypeVar, cast, get_args

from al5d_fw.board import CYCLES_PER_MS
from al5d_fw.errors import Al5dError
from al5d_fw.firmware.common import CENTI, GRIP_MAX, JOINT_RANGES_CD, L0, L1, L2, L3, L4
from al5d_fw.firmware.common_h import DEFAULT_CONFIG, FirmwareConfig
from al5d_fw.firmware.fixed_point import (
    ConfigError,
    KinematicsConfig,
    named_keys,
    overlay_config,
    with_c,
    with_profile,
)
from al5d_fw.fixmath import ATAN_PROFILES, SINE_PROFILES
from al5d_fw.health.limits import HealthSpecError, parse_fail_on
from al5d_fw.host import ProgramFileError, load_program
from al5d_fw.input_file import read_capped
from al5d_fw.protocol import (
    CRC16_ARC,
    CRC16_CCITT_FALSE,
    DEFAULT_PROFILE,
    MESSAGE_SPECS,
    Angles,
    Command,
    Coordinate,
    FieldScales,
    Message,
    MessageId,
    Pose,
    Program,
    ProgramCommand,
    WireProfile,
    frame,
)
from al5d_fw.protocol.packet import encode_data
from al5d_fw.protocol.profile import ByteOrder
from al5d_fw.scenario.limits import MAX_FILE_BYTES, check_text
from al5d_fw.scenario.source_map import SourceMap

ACTION = "action"
"""The array-of-tables name of the actions: ``[[action]]``."""
NAME_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,63}")
"""A scenario name: it names the trace (header line ``# scenario: <name>``)."""
DEFAULT_TIMEOUT_MS = 10_000
"""``until`` gives up (an error) after this long unless ``timeout_ms`` says otherwise."""
RAW_TEXT_BYTES = 16
"""Raw sends up to this many bytes show their hex in the ``host`` annotation."""
DEFAULT_MAX_VIRTUAL_TIME_H = 24
"""Hours of virtual time a scenario may last unless ``max_virtual_time_h`` says otherwise:
every time in it, and the latest its run can end (every ``until`` timing out)."""
MAX_VIRTUAL_TIME_H = 8760
"""The largest ``max_virtual_time_h`` (a year)."""
CYCLES_PER_HOUR = 3_600_000 * CYCLES_PER_MS

TIME_KEYS = ("at_ms", "after_ms", "at_cycle")
END_KEYS = ("end_ms", "end_after_ms", "end_cycle")
STEP_KEYS = ("send", "send_raw", "send_program", "wait_ms", "until", "reset_pin")
SCENARIO_KEYS = ("name", "description", "verbose", *END_KEYS, "max_virtual_time_h")
CONFIG_KEYS = (
    "start_speed",
    "speed_timer_period",
    "led_period",
    "pause_poll",
    "serial_queue_length",
    "heap_calibration_bytes",
    "uart_tx_chunk",
)
"""The FirmwareConfig fields a ``[board]`` table may set (integers)."""
MATH_KEYS = ("fixmath_profile", "atan_profile", "config", "c_sources", "cflags")
"""The ``[board]`` keys of the fixed-point configuration (FirmwareConfig.math)."""
BOARD_KEYS = (*MATH_KEYS, *CONFIG_KEYS)
CRCS = {crc.name: crc for crc in (CRC16_ARC, CRC16_CCITT_FALSE)}
BYTE_ORDERS: tuple[ByteOrder, ...] = get_args(ByteOrder)
WIRE_INT_KEYS = tuple(
    field.name
    for field in dataclasses.fields(WireProfile)
    if isinstance(getattr(DEFAULT_PROFILE, field.name), int)
)
"""The integer WireProfile fields (packet length, commands, speed range)."""
WIRE_KEYS = ("byteorder", "crc_byteorder", "crc", *WIRE_INT_KEYS, "scales")
SCALE_KEYS = tuple(field.name for field in dataclasses.fields(FieldScales))
"""The FieldScales a ``[wire.scales]`` table may set (integers >= 1)."""
HEALTH_KEYS = ("fail_on",)
TOP_KEYS = ("scenario", "board", "wire", "health", ACTION)
CONDITIONS = ("idle", "led on", "led off", "pwm on", "pwm off", "replies >= N", "reply NAME")
"""The vocabulary of ``until`` (N a whole number, NAME a MessageId name)."""


class ScenarioError(Al5dError, ValueError):
    """A scenario that cannot be loaded or run: ``str()`` is ``source:line: reason``."""

    def __init__(self, source: str, line: int, reason: str) -> None:
        super().__init__(f"{source}:{line}: {reason}")
        self.source = source
        self.line = line
        self.reason = reason


@dataclass(frozen=True)
class Send:
    """Put ``data`` (framed packets or raw bytes) on the RX line back to back."""

    data: bytes


@dataclass(frozen=True)
class Wait:
    """Run ``cycles`` CPU cycles."""

    cycles: int


@dataclass(frozen=True)
class Condition:
    """An ``until`` condition: ``kind`` is idle, led, pwm, replies or reply; ``on`` for led and
    pwm, ``count`` for replies (at least that many since the action began), ``reply`` for
    reply (one of that ID since the action began)."""

    text: str
    kind: str
    on: bool = False
    count: int = 0
    reply: MessageId | None = None


@dataclass(frozen=True)
class Until:
    """Run until ``condition`` holds, checked every ms; an error after ``timeout`` cycles."""

    condition: Condition
    timeout: int


@dataclass(frozen=True)
class ResetPin:
    """Press the reset pin."""


Step = Send | Wait | Until | ResetPin


@dataclass(frozen=True)
class Action:
    """One host action from source line ``line``: at cycle ``at`` when given, else ``after``
    cycles after the previous action ended; ``text`` is its ``host`` annotation."""

    line: int
    at: int | None
    after: int
    step: Step
    text: str

    def start(self, previous_end: int) -> int:
        """The cycle this action starts at when the previous one ended at ``previous_end``."""
        return previous_end + self.after if self.at is None else self.at


@dataclass(frozen=True)
class Scenario:
    """A parsed scenario; times in CPU cycles. ``end_at`` (absolute) or ``end_after`` (after the
    last action ended) is the end of the run; ``source`` names the file in messages and
    ``board_line`` is the line of its ``[board]`` table (1 without one); ``fail_on``: the
    ``[health]`` table's monitors that fail the run, with their thresholds
    (al5d_fw.health.limits: cycles for starvation, else counts or a rate per second)."""

    name: str
    description: str
    source: str
    verbose: bool
    config: FirmwareConfig
    profile: WireProfile
    actions: tuple[Action, ...]
    end_at: int | None
    end_after: int
    end_line: int
    board_line: int = 1
    fail_on: Mapping[str, int] = dataclasses.field(default_factory=dict)

    def with_fixmath(self, sine: str | None = None, atan: str | None = None) -> Scenario:
        """The same scenario with another sine and/or atan2 profile (ValueError if unknown)."""
        return self.with_math(with_profile(self.config.math, sine, atan))

    def with_math(self, math: KinematicsConfig) -> Scenario:
        """The same scenario on another fixed-point configuration."""
        return dataclasses.replace(self, config=dataclasses.replace(self.config, math=math))


def describe_cycle(cycle: int) -> str:
    """``"600 ms"`` for a whole millisecond, else ``"cycle 60000123"``."""
    if cycle % CYCLES_PER_MS == 0:
        return f"{cycle // CYCLES_PER_MS} ms"
    return f"cycle {cycle}"


# ------------------------------------------------------------------ value checks


Table = Mapping[str, object]
LineOf = Callable[[str], int]
_T = TypeVar("_T")


class _Context:
    """The file being parsed: its name, its line map and the folder of relative paths."""

    def __init__(self, source: str, text: str, base_dir: Path) -> None:
        self.source = source
        self.map = SourceMap(text)
        self.base_dir = base_dir
        self.max_hours = DEFAULT_MAX_VIRTUAL_TIME_H
        """The hours of virtual time the scenario may last ([scenario] sets it)."""

    @property
    def max_cycles(self) -> int:
        """The longest the scenario may last, CPU cycles."""
        return self.max_hours * CYCLES_PER_HOUR

    def error(self, line: int, reason: str) -> ScenarioError:
        return ScenarioError(self.source, line, reason)

    def check_keys(
        self, table: Table, allowed: Collection[str], where: str, line_of: LineOf
    ) -> None:
        for key in table:
            if key not in allowed:
                raise self.error(
                    line_of(key),
                    f"unknown key {key!r} in {where} (allowed: {', '.join(allowed)})",
                )

    def integer(
        self, table: Table, key: str, line_of: LineOf, minimum: int | None = 0
    ) -> int | None:
        """``table[key]`` as an int >= ``minimum`` (None: any int, the constructor it goes
        to checks it), None when absent."""
        if key not in table:
            return None
        value = table[key]
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(line_of(key), f"{key} must be an integer, not {_toml_type(value)}")
        if minimum is not None and value < minimum:
            raise self.error(line_of(key), f"{key} = {value} is below {minimum}")
        return value

    def time(self, table: Table, key: str, line_of: LineOf, minimum: int = 0) -> int | None:
        """``table[key]``, an integer >= ``minimum`` in ms (cycles for ``*_cycle`` keys), in
        CPU cycles; refused beyond :attr:`max_cycles`. None when absent."""
        value = self.integer(table, key, line_of, minimum)
        if value is None:
            return None
        in_cycles = key.endswith("_cycle")
        cycles = value if in_cycles else value * CYCLES_PER_MS
        if cycles > self.max_cycles:
            reason = f"{key} = {value} is beyond {self.max_time(in_cycles)}"
            raise self.error(line_of(key), reason)
        return cycles

    def max_time(self, in_cycles: bool = False) -> str:
        """The maximum virtual time in words (in ms, or cycles), for a message."""
        limit = (
            f"{self.max_cycles} cycles" if in_cycles else f"{self.max_cycles // CYCLES_PER_MS} ms"
        )
        return (
            f"the maximum virtual time, {self.max_hours} h = {limit} "
            "(max_virtual_time_h in [scenario] raises it)"
        )

    def string(self, table: Table, key: str, line_of: LineOf) -> str | None:
        if key not in table:
            return None
        value = table[key]
        if not isinstance(value, str):
            raise self.error(line_of(key), f"{key} must be a string, not {_toml_type(value)}")
        return value

    def boolean(self, table: Table, key: str, line_of: LineOf) -> bool | None:
        if key not in table:
            return None
        value = table[key]
        if not isinstance(value, bool):
            raise self.error(line_of(key), f"{key} must be true or false, not {_toml_type(value)}")
        return value

    def table(self, document: Table, key: str) -> Table:
        value = document.get(key, {})
        if not isinstance(value, dict):
            raise self.error(self.map.key_line("", key), f"{key} must be a table ([{key}])")
        return cast(Table, value)


def _toml_type(value: object) -> str:
    names = {bool: "a boolean", int: "an integer", float: "a float", str: "a string"}
    names |= {list: "an array", dict: "a table"}
    return names.get(type(value), type(value).__name__)


def _one_of(ctx: _Context, table: Table, keys: Collection[str], line_of: LineOf) -> str | None:
    present = [key for key in keys if key in table]
    if len(present) > 1:
        raise ctx.error(line_of(present[1]), f"{' and '.join(present)} exclude each other")
    return present[0] if present else None


# ------------------------------------------------------------------ [scenario], [board], [wire]


def _header_table(ctx: _Context, document: Table, key: str, allowed: Collection[str]) -> Table:
    table = ctx.table(document, key)
    ctx.check_keys(table, allowed, f"[{key}]", lambda name: ctx.map.key_line(key, name))
    return table


def _constructed(
    ctx: _Context, build: Callable[[], _T], keys: Collection[str], line_of: LineOf, line: int
) -> _T:
    """``build()`` (a configuration's constructor, the one check of its values), its
    ValueError a ScenarioError at the line of the one key of ``keys`` its message names,
    else at ``line`` (the table's)."""
    try:
        return build()
    except ValueError as error:
        text = str(error)
        named = [key for key in keys if re.search(rf"\b{re.escape(key)}\b", text)]
        raise ctx.error(line_of(named[0]) if len(named) == 1 else line, text) from None


def _wire_profile(ctx: _Context, document: Table) -> WireProfile:
    table = _header_table(ctx, document, "wire", WIRE_KEYS)

    def line_of(key: str) -> int:
        return ctx.map.key_line("wire", key)

    changes: dict[str, object] = {}
    for key in ("byteorder", "crc_byteorder"):
        value = ctx.string(table, key, line_of)
        if value is not None:
            if value not in BYTE_ORDERS:
                orders = " or ".join(repr(order) for order in BYTE_ORDERS)
                raise ctx.error(line_of(key), f"{key} must be {orders}, not {value!r}")
            changes[key] = value
    crc = ctx.string(table, "crc", line_of)
    if crc is not None:
        if crc not in CRCS:
            raise ctx.error(line_of("crc"), f"crc {crc!r} is not one of {', '.join(CRCS)}")
        changes["crc"] = CRCS[crc]
    for key in WIRE_INT_KEYS:
        number = ctx.integer(table, key, line_of, minimum=None)
        if number is not None:
            changes[key] = number
    scales_line = line_of("scales")
    if scales_line == 1:
        scales_line = ctx.map.table_line("wire.scales")
    if "scales" in table:
        changes["scales"] = _field_scales(ctx, table["scales"], scales_line)
    profile = _constructed(
        ctx,
        lambda: dataclasses.replace(DEFAULT_PROFILE, **changes),  # type: ignore[arg-type]
        [key for key in changes if key != "scales"],
        line_of,
        ctx.map.table_line("wire"),
    )
    _check_replies_fit(ctx, profile, scales_line)
    return profile


_Q0, _Q1, _Q2, _Q3, _Q4 = (max(-low, high) // CENTI for low, high in JOINT_RANGES_CD)
_BETA = max(abs(sum(limits)) for limits in zip(*JOINT_RANGES_CD[1:4], strict=True)) // CENTI
LARGEST_REPLIES = (
    Pose(L1 + L2 + L3 + L4, L1 + L2 + L3 + L4, L0 + L2 + L3 + L4, _Q4, _BETA, GRIP_MAX),
    Angles(_Q0, _Q1, _Q2, _Q3, _Q4, GRIP_MAX),
)
"""XYZABG and ANGLES with the largest magnitude per field the firmware can send: the arm's
reach (449 mm across, 501 mm up), the joint ranges (beta = q1 + q2 + q3, alpha = q4), the
widest grip. Negative extremes fit whenever these do (int16 reaches -32768)."""


def _check_replies_fit(ctx: _Context, profile: WireProfile, line: int) -> None:
    """The firmware's replies must fit the scaled fields (else its SendPacket would fail
    mid-run): a scale too large for them is refused here, at its line."""
    for reply in LARGEST_REPLIES:
        try:
            encode_data(reply, profile)
        except ValueError as error:
            raise ctx.error(line, f"scales too large for the firmware's replies: {error}") from None


def _field_scales(ctx: _Context, value: object, table_line: int) -> FieldScales:
    """``[wire.scales]`` (or an inline ``scales = {...}``): wire units per mm, degree,
    percent, ms."""
    if not isinstance(value, dict):
        reason = f"scales must be a table ([wire.scales]), not {_toml_type(value)}"
        raise ctx.error(table_line, reason)
    table = cast(Table, value)

    def line_of(key: str) -> int:
        line = ctx.map.key_line("wire.scales", key)
        return table_line if line == 1 else line

    ctx.check_keys(table, SCALE_KEYS, "[wire.scales]", line_of)
    changes: dict[str, int] = {}
    for key in SCALE_KEYS:
        number = ctx.integer(table, key, line_of, minimum=None)
        if number is not None:
            try:
                FieldScales(**{key: number})
            except ValueError as error:
                raise ctx.error(line_of(key), str(error)) from None
            changes[key] = number
    return FieldScales(**changes)


def _choice(
    ctx: _Context, table: Table, key: str, allowed: Collection[str], line_of: LineOf
) -> str | None:
    value = ctx.string(table, key, line_of)
    if value is not None and value not in allowed:
        raise ctx.error(line_of(key), f"{key} {value!r} is not one of {', '.join(allowed)}")
    return value


def _string_list(ctx: _Context, table: Table, key: str, line_of: LineOf) -> list[str]:
    value = table.get(key, [])
    if not isinstance(value, list) or not all(isinstance(item, str) for item in value):
        raise ctx.error(line_of(key), f"{key} must be an array of strings (file paths)")
    return cast(list[str], value)


def _kinematics_config(ctx: _Context, table: Table, line_of: LineOf) -> KinematicsConfig:
    """``fixmath_profile``, ``atan_profile``, ``config`` (a spec string), ``c_sources``
    and ``cflags``; files relative to the scenario's folder."""
    sine = _choice(ctx, table, "fixmath_profile", SINE_PROFILES, line_of)
    atan = _choice(ctx, table, "atan_profile", ATAN_PROFILES, line_of)
    spec = ctx.string(table, "config", line_of) or ""
    sources = _string_list(ctx, table, "c_sources", line_of)
    cflags = ctx.string(table, "cflags", line_of)
    stage = "config"
    try:
        named = named_keys(spec)
        if (sine is not None and "sine" in named) or (atan is not None and "atan" in named):
            raise ConfigError("config names a profile that fixmath_profile/atan_profile set too")
        if sources and "c" in named:
            raise ConfigError("c_sources and config's c= exclude each other")
        math = overlay_config(with_profile(DEFAULT_CONFIG.math, sine, atan), spec, ctx.base_dir)
        stage = "c_sources" if sources else "cflags"
        math = with_c(math, [Path(p) for p in sources], cflags, base_dir=ctx.base_dir)
    except ConfigError as error:
        raise ctx.error(line_of(stage), str(error)) from None
    return math


def _firmware_config(ctx: _Context, document: Table, profile: WireProfile) -> FirmwareConfig:
    table = _header_table(ctx, document, "board", BOARD_KEYS)

    def line_of(key: str) -> int:
        return ctx.map.key_line("board", key)

    changes: dict[str, object] = {"math": _kinematics_config(ctx, table, line_of)}
    for key in CONFIG_KEYS:
        number = ctx.integer(table, key, line_of, minimum=None)
        if number is not None:
            changes[key] = number
    config = _constructed(
        ctx,
        lambda: dataclasses.replace(DEFAULT_CONFIG, **changes),  # type: ignore[arg-type]
        [key for key in changes if key != "math"],
        line_of,
        ctx.map.table_line("board"),
    )
    if not profile.speed_min <= config.start_speed <= profile.speed_max:
        reason = (
            f"start_speed {config.start_speed} is outside {profile.speed_min}..{profile.speed_max}"
        )
        raise ctx.error(line_of("start_speed"), reason)
    return config


@dataclass(frozen=True)
class _Head:
    name: str
    description: str
    verbose: bool
    end_at: int | None
    end_after: int
    end_line: int


def _scenario_table(ctx: _Context, document: Table) -> _Head:
    if "scenario" not in document:
        raise ctx.error(1, "missing [scenario] table (name and end time)")
    table = _header_table(ctx, document, "scenario", SCENARIO_KEYS)
    header = ctx.map.table_line("scenario")

    def line_of(key: str) -> int:
        return ctx.map.key_line("scenario", key)

    name = ctx.string(table, "name", line_of)
    if name is None:
        raise ctx.error(header, "[scenario] needs a name")
    if NAME_PATTERN.fullmatch(name) is None:
        reason = f"name {name!r}: letters, digits, '_', '.', '-' (first a letter or digit), 1..64"
        raise ctx.error(line_of("name"), reason)
    _max_virtual_time(ctx, table, line_of)
    end_key = _one_of(ctx, table, END_KEYS, line_of)
    if end_key is None:
        raise ctx.error(header, f"[scenario] needs an end time: one of {', '.join(END_KEYS)}")
    end = ctx.time(table, end_key, line_of)
    assert end is not None
    absolute = end_key != "end_after_ms"
    return _Head(
        name=name,
        description=ctx.string(table, "description", line_of) or "",
        verbose=bool(ctx.boolean(table, "verbose", line_of)),
        end_at=end if absolute else None,
        end_after=0 if absolute else end,
        end_line=line_of(end_key),
    )


def _max_virtual_time(ctx: _Context, table: Table, line_of: LineOf) -> None:
    """``max_virtual_time_h`` (hours, 1..MAX_VIRTUAL_TIME_H) into ``ctx.max_hours``."""
    hours = ctx.integer(table, "max_virtual_time_h", line_of, minimum=1)
    if hours is None:
        return
    if hours > MAX_VIRTUAL_TIME_H:
        reason = f"max_virtual_time_h = {hours} is above {MAX_VIRTUAL_TIME_H} (a year)"
        raise ctx.error(line_of("max_virtual_time_h"), reason)
    ctx.max_hours = hours


def _health(ctx: _Context, document: Table) -> dict[str, int]:
    """``[health] fail_on``: a --fail-on spec (a string) or a list of its items."""
    table = _header_table(ctx, document, "health", HEALTH_KEYS)
    if "fail_on" not in table:
        return {}
    line = ctx.map.key_line("health", "fail_on")
    value = table["fail_on"]
    spec: str | list[str]
    if isinstance(value, list) and all(isinstance(item, str) for item in value):
        spec = cast(list[str], value)
    elif isinstance(value, str):
        spec = value
    else:
        reason = f"fail_on must be a string or an array of strings, not {_toml_type(value)}"
        raise ctx.error(line, reason)
    try:
        return parse_fail_on(spec)
    except HealthSpecError as error:
        raise ctx.error(line, f"fail_on: {error}") from None


# ------------------------------------------------------------------ [[action]]


def message_fields(message_id: MessageId) -> tuple[str, ...]:
    """The TOML keys of a message's fields (messages.py names), in message order: its
    dataclass fields but the ID."""
    value_type = MESSAGE_SPECS[message_id].value_type
    return tuple(field.name for field in dataclasses.fields(value_type) if field.name != "id")


def _program(ctx: _Context, rows: object, line: int) -> Program:
    if not isinstance(rows, list):
        raise ctx.error(line, f"commands must be an array of arrays, not {_toml_type(rows)}")
    commands = []
    width = len(ProgramCommand.FIELDS)
    for index, row in enumerate(rows):
        if not isinstance(row, list) or len(row) != width:
            names = ",".join(field.name for field in ProgramCommand.FIELDS)
            reason = f"commands[{index}] must be an array of {width} integers: {names}"
            raise ctx.error(line, reason)
        try:
            commands.append(ProgramCommand(*row))
        except (TypeError, ValueError) as error:
            raise ctx.error(line, f"commands[{index}]: {error}") from None
    return Program(commands)


def _message(ctx: _Context, message_id: MessageId, table: Table, line_of: LineOf) -> Message:
    names = message_fields(message_id)
    missing = [name for name in names if name not in table]
    if missing:
        raise ctx.error(line_of("send"), f"{message_id.name} needs {', '.join(missing)}")
    value_type = MESSAGE_SPECS[message_id].value_type
    if value_type is Program:
        return _program(ctx, table["commands"], line_of("commands"))
    try:
        if value_type is Command:
            return Command(message_id)
        if value_type is Coordinate:
            return Coordinate(message_id, cast(int, table["value"]))
        build: Callable[..., Message] = value_type
        return build(**{name: table[name] for name in names})
    except (TypeError, ValueError) as error:
        raise ctx.error(line_of(names[0] if names else "send"), str(error)) from None


def _message_text(message: Message, table: Table, names: tuple[str, ...]) -> str:
    if isinstance(message, Program):
        return f"send INSTR {len(message.commands)} commands"
    fields = "".join(f" {name}={table[name]}" for name in names)
    return f"send {message.id.name}{fields}"


def _send(ctx: _Context, table: Table, line_of: LineOf, profile: WireProfile) -> tuple[Step, str]:
    name = ctx.string(table, "send", line_of)
    assert name is not None
    if name not in MessageId.__members__:
        raise ctx.error(line_of("send"), f"unknown message name {name!r}")
    message_id = MessageId[name]
    names = message_fields(message_id)
    allowed = (*TIME_KEYS, "send", *names)
    ctx.check_keys(table, allowed, f"a send of {name}", line_of)
    message = _message(ctx, message_id, table, line_of)
    try:
        data = frame(message, profile)
    except ValueError as error:
        raise ctx.error(line_of(names[0] if names else "send"), str(error)) from None
    return Send(data), _message_text(message, table, names)


def _send_raw(ctx: _Context, table: Table, line_of: LineOf) -> tuple[Step, str]:
    text = ctx.string(table, "send_raw", line_of)
    assert text is not None
    try:
        data = bytes.fromhex(text)
    except ValueError:
        reason = f"send_raw {text!r} is not hex bytes (pairs of hex digits, spaces allowed)"
        raise ctx.error(line_of("send_raw"), reason) from None
    if not data:
        raise ctx.error(line_of("send_raw"), "send_raw has no bytes")
    shown = f" {data.hex(' ')}" if len(data) <= RAW_TEXT_BYTES else ""
    return Send(data), f"send raw {len(data)} bytes{shown}"


def _send_program(
    ctx: _Context, table: Table, line_of: LineOf, profile: WireProfile
) -> tuple[Step, str]:
    name = ctx.string(table, "send_program", line_of)
    assert name is not None
    path = ctx.base_dir / name
    try:
        program = load_program(path, profile)
    except ProgramFileError as error:
        raise ctx.error(line_of("send_program"), f"program file {error}") from None
    except (OSError, ValueError) as error:  # ValueError: a NUL in the name
        reason = f"program file {name}: {getattr(error, 'strerror', None) or error}"
        raise ctx.error(line_of("send_program"), reason) from None
    return Send(frame(program, profile)), f"send program {name} ({len(program.commands)} commands)"


def parse_condition(text: str) -> Condition:
    """An ``until`` condition from its text (ValueError naming the vocabulary)."""
    words = text.split()
    normal = " ".join(words)
    if normal in ("idle", "led on", "led off", "pwm on", "pwm off"):
        kind = words[0]
        return Condition(normal, kind, on=normal.endswith(" on"))
    if len(words) == 3 and words[:2] == ["replies", ">="] and words[2].isdigit():
        return Condition(normal, "replies", count=int(words[2]))
    if len(words) == 2 and words[0] == "reply" and words[1] in MessageId.__members__:
        return Condition(normal, "reply", reply=MessageId[words[1]])
    raise ValueError(f"until {text!r} is not one of: {'; '.join(CONDITIONS)}")


def _until(ctx: _Context, table: Table, line_of: LineOf) -> tuple[Step, str]:
    text = ctx.string(table, "until", line_of)
    assert text is not None
    try:
        condition = parse_condition(text)
    except ValueError as error:
        raise ctx.error(line_of("until"), str(error)) from None
    timeout = (
        ctx.time(table, "timeout_ms", line_of, minimum=1) or DEFAULT_TIMEOUT_MS * CYCLES_PER_MS
    )
    step = Until(condition, timeout)
    return step, f"until {condition.text} (timeout {timeout // CYCLES_PER_MS} ms)"


def _step(ctx: _Context, table: Table, line_of: LineOf, profile: WireProfile) -> tuple[Step, str]:
    kind = _one_of(ctx, table, STEP_KEYS, line_of)
    if kind is None:
        raise ctx.error(line_of(""), f"an action needs one of {', '.join(STEP_KEYS)}")
    if kind == "send":
        return _send(ctx, table, line_of, profile)
    extra = {"until": ("timeout_ms",)}.get(kind, ())
    ctx.check_keys(table, (*TIME_KEYS, kind, *extra), f"a {kind} action", line_of)
    if kind == "send_raw":
        return _send_raw(ctx, table, line_of)
    if kind == "send_program":
        return _send_program(ctx, table, line_of, profile)
    if kind == "until":
        return _until(ctx, table, line_of)
    if kind == "wait_ms":
        cycles = ctx.time(table, "wait_ms", line_of, minimum=1)
        assert cycles is not None
        return Wait(cycles), f"wait {cycles // CYCLES_PER_MS} ms"
    if ctx.boolean(table, "reset_pin", line_of) is not True:
        raise ctx.error(line_of("reset_pin"), "reset_pin must be true (or leave it out)")
    return ResetPin(), "reset pin"


def _timing(ctx: _Context, table: Table, line_of: LineOf) -> tuple[int | None, int]:
    """(absolute cycle or None, cycles after the previous action)."""
    key = _one_of(ctx, table, TIME_KEYS, line_of)
    if key is None:
        return None, 0
    cycles = ctx.time(table, key, line_of)
    assert cycles is not None
    return (None, cycles) if key == "after_ms" else (cycles, 0)


def _action(ctx: _Context, index: int, table: object, profile: WireProfile) -> Action:
    header = ctx.map.table_line(ACTION, index)
    if not isinstance(table, dict):
        raise ctx.error(header, f"action {index + 1} must be a table ([[action]])")

    def line_of(key: str) -> int:
        return ctx.map.key_line(ACTION, key, index)

    at, after = _timing(ctx, table, line_of)
    step, text = _step(ctx, table, line_of, profile)
    return Action(header, at, after, step, text)


def minimum_duration(step: Step) -> int:
    """Cycles the step takes at least (a wait its length; others 0)."""
    return step.cycles if isinstance(step, Wait) else 0


def maximum_duration(step: Step) -> int:
    """Cycles the step takes at most (a wait its length, an until its timeout; others 0)."""
    if isinstance(step, Until):
        return step.timeout
    return minimum_duration(step)


def _check_duration(ctx: _Context, actions: list[Action], head: _Head) -> None:
    """The latest the run can end (every ``until`` timing out) must be within the maximum
    virtual time: refused at the first action that could end beyond it, else at the end."""
    latest = 0
    for action in actions:
        latest = max(action.start(latest), latest) + maximum_duration(action.step)
        if latest > ctx.max_cycles:
            reason = f"this action could end at {describe_cycle(latest)}, beyond {ctx.max_time()}"
            raise ctx.error(action.line, reason)
    end = latest + head.end_after if head.end_at is None else max(head.end_at, latest)
    if end > ctx.max_cycles:
        reason = f"the run could end at {describe_cycle(end)}, beyond {ctx.max_time()}"
        raise ctx.error(head.end_line, reason)


def _check_times(ctx: _Context, actions: list[Action], head: _Head) -> None:
    """Absolute times must not go back: each at or after the earliest end of the previous."""
    earliest = 0
    for action in actions:
        if action.at is not None and action.at < earliest:
            reason = (
                f"time {describe_cycle(action.at)} is before {describe_cycle(earliest)}, "
                "where the previous action ends (times must not go back)"
            )
            raise ctx.error(action.line, reason)
        earliest = action.start(earliest) + minimum_duration(action.step)
    if head.end_at is not None and head.end_at < earliest:
        reason = f"end {describe_cycle(head.end_at)} is before the last action ends"
        raise ctx.error(head.end_line, f"{reason} ({describe_cycle(earliest)})")


# ------------------------------------------------------------------ entry points


def _actions(ctx: _Context, document: Table, profile: WireProfile) -> list[Action]:
    raw = document.get(ACTION, [])
    if not isinstance(raw, list):
        raise ctx.error(ctx.map.key_line("", ACTION), "action must be an array of tables")
    return [_action(ctx, index, table, profile) for index, table in enumerate(raw)]


def parse_scenario(text: str, source: str = "<scenario>", base_dir: Path | None = None) -> Scenario:
    """The scenario in ``text``; program files are found relative to ``base_dir`` (default:
    the current directory). ScenarioError naming ``source`` and the line on any problem."""
    problem = check_text(text)
    if problem is not None:
        raise ScenarioError(source, problem.line, problem.reason)
    ctx = _Context(source, text, Path() if base_dir is None else base_dir)
    document = _toml(ctx, text)
    ctx.check_keys(document, TOP_KEYS, "the file", lambda key: ctx.map.key_line("", key))
    profile = _wire_profile(ctx, document)
    config = _firmware_config(ctx, document, profile)
    head = _scenario_table(ctx, document)
    fail_on = _health(ctx, document)
    actions = _actions(ctx, document, profile)
    _check_times(ctx, actions, head)
    _check_duration(ctx, actions, head)
    return Scenario(
        name=head.name,
        description=head.description,
        source=source,
        verbose=head.verbose,
        config=config,
        profile=profile,
        actions=tuple(actions),
        end_at=head.end_at,
        end_after=head.end_after,
        end_line=head.end_line,
        board_line=ctx.map.key_line("", "board"),
        fail_on=fail_on,
    )


def _toml(ctx: _Context, text: str) -> Table:
    """The TOML document of ``text``; ScenarioError for a syntax error (and, should the
    checks of :mod:`~al5d_fw.scenario.limits` miss one, for tomllib's own limits)."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        line = _decode_error_line(str(error))
        raise ctx.error(line, f"TOML syntax: {error}") from None
    except RecursionError:
        raise ctx.error(1, "TOML nested too deep for the parser") from None
    except ValueError as error:  # an integer of more digits than int() converts
        raise ctx.error(1, f"TOML value: {error}") from None


_AT_LINE = re.compile(r"\(at line (\d+)")


def _decode_error_line(message: str) -> int:
    match = _AT_LINE.search(message)
    return 1 if match is None else int(match.group(1))


def load_scenario(path: Path | str) -> Scenario:
    """Read and parse a scenario file (UTF-8, a regular file of at most
    :data:`~al5d_fw.scenario.limits.MAX_FILE_BYTES`); ScenarioError for a missing or bad
    file."""
    source = str(path)
    try:
        data = read_capped(path, MAX_FILE_BYTES)
    except (OSError, ValueError) as error:  # ValueError: a NUL in the name
        reason = getattr(error, "strerror", None) or error
        raise ScenarioError(source, 1, f"cannot read: {reason}") from None
    if data is None:
        reason = f"larger than {MAX_FILE_BYTES} bytes ({MAX_FILE_BYTES >> 20} MiB), not a scenario"
        raise ScenarioError(source, 1, reason)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as error:
        line = data.count(b"\n", 0, error.start) + 1
        raise ScenarioError(source, line, "not UTF-8 text") from None
    return parse_scenario(text, source, Path(path).parent)
