"""The wire profile: every protocol DECISION a user whose real GUI differs may change.

REFERENCE.md section 6 fixes the packet shape (``END ID data CRC1 CRC2 END``); the choices
the thesis leaves open live here, in one frozen value, with the emulator's defaults in
:data:`DEFAULT_PROFILE`: little-endian fields, CRC-16/ARC sent low byte first (CRC1), a
receive buffer of 1 + 1600 + 2 unescaped bytes, at most 100 program commands, speed 1..100 %,
every field in its physical unit (all :class:`FieldScales` 1).

A profile the firmware cannot run is refused at construction (ValueError naming the field,
the value and what is allowed): a receive buffer shorter than :data:`MIN_PACKET_LENGTH`,
``max_commands`` below 1, a speed outside :data:`SPEED_RANGE` or ``speed_min > speed_max``,
a field scale below 1.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Literal, get_args

from al5d_fw.fixmath.c_int import INT32_MAX
from al5d_fw.protocol.messages import MessageId, Quantity
from al5d_fw.protocol.spec import MESSAGE_SPECS, MessageSpec

ByteOrder = Literal["little", "big"]

CRC_WIDTH = 16
"""The packet carries two CRC bytes (CRC1, CRC2), so the wire CRC is 16 bits wide."""
ID_BYTES = 1
"""Bytes of the ID that starts every packet."""
CRC_BYTES = CRC_WIDTH // 8
"""Bytes of CRC after the data, CRC1 and CRC2 (none after an ID without data)."""

SPEED_RANGE = (1, INT32_MAX)
"""The speeds the firmware can run, in percent, inclusive: at least 1 (MoveTicks divides by
the speed's match counts, 0 ends in a division by zero, and a negative step drives the ramp
away from its target) and at most what SPEED's int32 field carries."""


def packet_length(data_length: int) -> int:
    """Unescaped bytes of a packet with ``data_length`` data bytes: the ID, the data and,
    when there is data, CRC1 CRC2."""
    return ID_BYTES + data_length + (CRC_BYTES if data_length else 0)


def _longest_bounded(specs: Mapping[MessageId, MessageSpec]) -> MessageSpec:
    """The message whose longest packet is the longest among those with a maximum data
    length: every message but INSTR, whose length ``max_commands`` bounds."""
    bounded = [spec for spec in specs.values() if spec.length.maximum is not None]
    return max(bounded, key=lambda spec: packet_length(spec.length.maximum or 0))


LONGEST_BOUNDED = _longest_bounded(MESSAGE_SPECS)
"""TASKLIST: 100 data bytes at most (``TaskList.MAX_LEN``), the longest but INSTR."""
MIN_PACKET_LENGTH = packet_length(LONGEST_BOUNDED.length.maximum or 0)
"""The smallest receive buffer (``max_packet_length``, unescaped bytes) the firmware can run
with: :data:`LONGEST_BOUNDED`'s longest packet, 1 + 100 + 2 = 103 bytes. The firmware frames
its replies with the same profile, so with less SendPacket fails on the TASKLIST reply to
QTASKLIST. SLIP escapes do not count: the receiver buffers unescaped bytes."""


@dataclass(frozen=True)
class CrcParams:
    """A CRC in the Rocksoft/"CRC catalogue" model: width in bits (8..32), the polynomial in
    normal (MSB-first) form without its top bit, the initial register value, whether input
    bytes and the final register are reflected, and the value XORed onto the result."""

    name: str
    width: int
    poly: int
    init: int
    refin: bool
    refout: bool
    xorout: int

    def __post_init__(self) -> None:
        if not 8 <= self.width <= 32:
            raise ValueError(f"CRC {self.name}: width {self.width} is outside 8..32")
        limit = 1 << self.width
        for field in ("poly", "init", "xorout"):
            value = getattr(self, field)
            if not 0 <= value < limit:
                raise ValueError(f"CRC {self.name}: {field} {value:#x} exceeds {self.width} bits")


CRC16_ARC = CrcParams("CRC-16/ARC", 16, 0x8005, 0x0000, True, True, 0x0000)
"""The default: check("123456789") = 0xBB3D."""
CRC16_CCITT_FALSE = CrcParams("CRC-16/CCITT-FALSE", 16, 0x1021, 0xFFFF, False, False, 0x0000)
"""A common alternative (catalogue name CRC-16/IBM-3740): check("123456789") = 0x29B1."""


_UNITS: Mapping[Quantity, str] = {
    "length": "mm",
    "angle": "degree",
    "speed": "percent",
    "delay": "ms",
}


@dataclass(frozen=True)
class FieldScales:
    """Wire units per physical unit of each :data:`~al5d_fw.protocol.messages.Quantity`,
    each an int in 1..INT32_MAX (1: the physical value itself is sent).

    - ``length`` per mm: X, Y, Z, GRIP; XYZABG and program x, y, z, grip; ANGLES q5.
    - ``angle`` per degree: BETA, ALPHA, Q0..Q3; XYZABG and program alpha, beta; ANGLES q0..q4.
    - ``speed`` per percent: SPEED, program speed.
    - ``delay`` per ms: program delay.

    FREEHEAP (bytes) and the texts are never scaled.
    """

    length: int = 1
    angle: int = 1
    speed: int = 1
    delay: int = 1

    def __post_init__(self) -> None:
        for quantity in get_args(Quantity):
            value = getattr(self, quantity)
            if isinstance(value, bool) or not isinstance(value, int):
                kind = type(value).__name__
                raise TypeError(f"FieldScales.{quantity} must be an int, not {kind}")
            if not 1 <= value <= INT32_MAX:
                raise ValueError(
                    f"FieldScales.{quantity} = {value} is outside 1..{INT32_MAX} "
                    f"(wire units per {_UNITS[quantity]})"
                )

    def of(self, quantity: Quantity | None) -> int:
        """The scale of ``quantity``; 1 for an unscaled field (None)."""
        if quantity is None:
            return 1
        scale: int = getattr(self, quantity)
        return scale


UNSCALED = FieldScales()
"""Every field in its physical unit: the thesis's wire format."""


@dataclass(frozen=True)
class WireProfile:
    """Protocol decisions. Lengths are unescaped bytes; speeds are percent.

    - ``byteorder``: byte order of every multi-byte data field (int16, int32, uint32).
    - ``crc``: the CRC over the data bytes; must be 16 bits wide.
    - ``crc_byteorder``: "little" sends the CRC's low byte first (as CRC1).
    - ``max_packet_length``: the firmware's receive buffer (ID + data + CRC), bytes, at least
      :data:`MIN_PACKET_LENGTH` (103); longer packets are dropped as overlong.
    - ``max_commands``: the most commands an INSTR program may carry, at least 1.
    - ``speed_min``, ``speed_max``: the accepted speed range, inclusive (SPEED and the speed
      field of every program command), in percent: checked on the physical value. Both lie
      in :data:`SPEED_RANGE` (1..INT32_MAX) and ``speed_min <= speed_max``.
    - ``scales``: wire units per physical unit of each field (:class:`FieldScales`), for a
      GUI that sends, say, tenths of a mm. Messages always hold physical units (what the
      firmware computes with). Encoding multiplies by the scale; a product outside the
      field's C type is a ValueError naming the message, field and scale. Decoding (the
      firmware's receive path and the host's decoding of replies) divides.

    DECISION (scaled decoding): the wire value divided by the scale with C truncation
    toward zero (``c_div``), as ``wire / SCALE`` on an int in the firmware: -25 tenths of a
    mm is -2 mm, not -3. The remainder is dropped, so only multiples of the scale survive a
    decode and re-encode.
    """

    byteorder: ByteOrder = "little"
    crc: CrcParams = CRC16_ARC
    crc_byteorder: ByteOrder = "little"
    max_packet_length: int = 1 + 1600 + 2
    max_commands: int = 100
    speed_min: int = 1
    speed_max: int = 100
    scales: FieldScales = UNSCALED

    def __post_init__(self) -> None:
        for field in ("byteorder", "crc_byteorder"):
            if getattr(self, field) not in ("little", "big"):
                raise ValueError(f"WireProfile.{field} must be 'little' or 'big'")
        if self.crc.width != CRC_WIDTH:
            raise ValueError(f"WireProfile.crc must be {CRC_WIDTH} bits wide, not {self.crc.width}")
        if not isinstance(self.scales, FieldScales):
            kind = type(self.scales).__name__
            raise TypeError(f"WireProfile.scales must be a FieldScales, not {kind}")
        for field in ("max_packet_length", "max_commands", "speed_min", "speed_max"):
            value = getattr(self, field)
            if isinstance(value, bool) or not isinstance(value, int):
                raise TypeError(f"WireProfile.{field} must be an int, not {type(value).__name__}")
        if self.max_packet_length < MIN_PACKET_LENGTH:
            raise ValueError(
                f"WireProfile.max_packet_length = {self.max_packet_length} is below "
                f"{MIN_PACKET_LENGTH}: the receive buffer must hold the longest "
                f"{LONGEST_BOUNDED.id.name} packet, {MIN_PACKET_LENGTH} bytes"
            )
        if self.max_commands < 1:
            raise ValueError(
                f"WireProfile.max_commands = {self.max_commands} is below 1: "
                "an INSTR program must be allowed at least 1 command"
            )
        low, high = SPEED_RANGE
        for field in ("speed_min", "speed_max"):
            value = getattr(self, field)
            if not low <= value <= high:
                raise ValueError(
                    f"WireProfile speed range: {field} = {value} is outside {low}..{high} "
                    "(percent; the firmware divides by the speed and ramps by it)"
                )
        if self.speed_min > self.speed_max:
            raise ValueError(
                "WireProfile speed range must be int32 with speed_min <= speed_max, "
                f"not {self.speed_min}..{self.speed_max}"
            )


DEFAULT_PROFILE = WireProfile()
"""The emulator's wire profile (REFERENCE.md section 6, DECISION wire-profile defaults)."""
