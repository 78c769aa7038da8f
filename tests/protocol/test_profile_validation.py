"""Wire profiles the firmware cannot run are refused at construction (issue 15, item 3d).

A speed range with 0 or negatives (speed 0 divided by zero in MoveTicks, a negative speed
ramped away from its target), a receive buffer shorter than the longest packet of bounded
length, no program commands, a field scale below 1: each a ValueError naming the field,
the value and what is allowed.
"""

from __future__ import annotations

import re

import pytest

from al5d_fw.fixmath.c_int import INT32_MAX
from al5d_fw.protocol import (
    MESSAGE_SPECS,
    FieldScales,
    MessageId,
    Program,
    ProgramCommand,
    TaskList,
    WireProfile,
    encode_packet,
)
from al5d_fw.protocol.profile import (
    LONGEST_BOUNDED,
    MIN_PACKET_LENGTH,
    SPEED_RANGE,
    packet_length,
)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"speed_min": 0}, "WireProfile speed range: speed_min = 0 is outside 1..2147483647"),
        ({"speed_min": -10}, "WireProfile speed range: speed_min = -10 is outside 1..2147483647"),
        (
            {"speed_min": -(2**31), "speed_max": INT32_MAX},
            "speed_min = -2147483648 is outside 1..2147483647",
        ),
        ({"speed_max": 0}, "WireProfile speed range: speed_max = 0 is outside 1..2147483647"),
        ({"speed_max": 2**31}, "speed_max = 2147483648 is outside 1..2147483647"),
        ({"speed_min": 50, "speed_max": 10}, "speed_min <= speed_max, not 50..10"),
    ],
)
def test_speed_ranges_the_firmware_cannot_run_are_refused(
    kwargs: dict[str, int], message: str
) -> None:
    with pytest.raises(ValueError, match=message):
        WireProfile(**kwargs)  # type: ignore[arg-type]


def _exactly(message: str) -> str:
    return f"^{re.escape(message)}$"


def test_the_speed_message_says_the_unit_and_why() -> None:
    message = (
        "WireProfile speed range: speed_min = 0 is outside 1..2147483647 "
        "(percent; the firmware divides by the speed and ramps by it)"
    )
    with pytest.raises(ValueError, match=_exactly(message)):
        WireProfile(speed_min=0)


def test_the_smallest_speed_ranges_are_accepted() -> None:
    assert SPEED_RANGE == (1, INT32_MAX)
    assert WireProfile(speed_min=1, speed_max=1).speed_max == 1
    assert WireProfile(speed_min=1, speed_max=INT32_MAX).speed_min == 1


def test_the_smallest_buffer_is_the_longest_bounded_packet() -> None:
    bounded = [spec for spec in MESSAGE_SPECS.values() if spec.length.maximum is not None]
    longest = max(1 + (spec.length.maximum or 0) + 2 for spec in bounded)
    assert LONGEST_BOUNDED.id is MessageId.TASKLIST
    assert MIN_PACKET_LENGTH == longest == 1 + TaskList.MAX_LEN + 2 == 103
    assert packet_length(0) == 1 and packet_length(16) == 19
    profile = WireProfile(max_packet_length=MIN_PACKET_LENGTH)
    assert len(encode_packet(TaskList("x" * TaskList.MAX_LEN), profile)) == MIN_PACKET_LENGTH


@pytest.mark.parametrize("length", [MIN_PACKET_LENGTH - 1, 19, 4, 1, 0, -5])
def test_a_buffer_shorter_than_one_packet_is_refused(length: int) -> None:
    message = (
        f"WireProfile.max_packet_length = {length} is below 103: the receive buffer must hold "
        "the longest TASKLIST packet, 103 bytes"
    )
    with pytest.raises(ValueError, match=_exactly(message)):
        WireProfile(max_packet_length=length)


@pytest.mark.parametrize("count", [0, -1])
def test_no_program_commands_is_refused(count: int) -> None:
    message = (
        f"WireProfile.max_commands = {count} is below 1: "
        "an INSTR program must be allowed at least 1 command"
    )
    with pytest.raises(ValueError, match=_exactly(message)):
        WireProfile(max_commands=count)


def test_one_program_command_is_enough() -> None:
    profile = WireProfile(max_commands=1)
    command = ProgramCommand(250, 0, 200, 0, 0, 22, 50, 0)
    assert len(encode_packet(Program([command]), profile)) == packet_length(16)


@pytest.mark.parametrize("field", ["max_packet_length", "max_commands", "speed_min", "speed_max"])
@pytest.mark.parametrize("value", [50.0, True])
def test_a_non_int_limit_is_a_type_error(field: str, value: object) -> None:
    with pytest.raises(TypeError, match=rf"WireProfile\.{field} must be an int, not "):
        WireProfile(**{field: value})  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("field", "unit"),
    [("length", "mm"), ("angle", "degree"), ("speed", "percent"), ("delay", "ms")],
)
@pytest.mark.parametrize("value", [0, -1])
def test_zero_or_negative_scales_are_refused(field: str, unit: str, value: int) -> None:
    message = f"FieldScales.{field} = {value} is outside 1..2147483647 (wire units per {unit})"
    with pytest.raises(ValueError, match=_exactly(message)):
        FieldScales(**{field: value})


def test_the_default_profile_still_constructs() -> None:
    profile = WireProfile()
    assert (profile.max_packet_length, profile.max_commands) == (1603, 100)
    assert (profile.speed_min, profile.speed_max) == (1, 100)
