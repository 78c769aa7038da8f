"""Packets: typed messages to and from unescaped frames (REFERENCE.md section 6).

A packet is ``ID data CRC1 CRC2``, or the ``ID`` byte alone when there is no data (no CRC
then). The CRC covers the data bytes only; multi-byte fields and the CRC use the profile's
byte orders. :func:`frame` adds the SLIP framing for the wire. Messages hold physical units:
each integer field is multiplied by its scale (``profile.scales``) on encoding and divided,
truncating toward zero, on decoding (DECISION in :class:`WireProfile`).

:func:`decode_packet` checks, in this order, stopping at the first problem:

1. longer than the profile's receive buffer: OVERLONG;
2. four bytes or more (so ``data CRC1 CRC2`` after the ID): CRC over the data: CRC_MISMATCH
   (as the thesis's Fig. 24, the CRC is compared before the ID is looked at);
3. the ID byte: UNKNOWN_ID;
4. the data length (2 or 3 bytes in all cannot hold data and a CRC): WRONG_LENGTH;
5. texts: NOT_ASCII; programs: TOO_MANY_COMMANDS, then SPEED_OUT_OF_RANGE per command
   (first bad command); SPEED: SPEED_OUT_OF_RANGE. Speeds are checked after scaling, as
   percent.

Field values beyond that (unreachable points, grip outside 7..37, negative delays) are the
firmware's business, not the protocol's.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TypeVar

from al5d_fw.fixmath.c_int import c_div
from al5d_fw.protocol.crc import crc16
from al5d_fw.protocol.messages import (
    Angles,
    Command,
    Coordinate,
    Field,
    FreeHeap,
    IntRecord,
    Logger,
    Message,
    MessageId,
    Pose,
    Program,
    ProgramCommand,
    Speed,
    TaskList,
)
from al5d_fw.protocol.profile import CRC_BYTES, DEFAULT_PROFILE, FieldScales, WireProfile
from al5d_fw.protocol.rejection import Rejection, RejectReason, overlong, reject
from al5d_fw.protocol.slip import slip_encode
from al5d_fw.protocol.spec import MessageSpec, lookup_spec

Decoded = Message | Rejection
"""What a received packet turns into."""

_SPEED = RejectReason.SPEED_OUT_OF_RANGE


def _to_wire(owner: str, field: Field, value: int, scales: FieldScales) -> int:
    """The physical ``value`` in wire units; ValueError if that leaves the field's C type
    (never at scale 1: the message checked its range)."""
    scale = scales.of(field.quantity)
    if scale == 1:
        return value
    wire = value * scale
    kind = field.type
    if kind.minimum <= wire <= kind.maximum:
        return wire
    raise ValueError(
        f"{owner}.{field.name} = {value} x {field.quantity} scale {scale} = {wire} is outside "
        f"the {kind.name} range {kind.minimum}..{kind.maximum}"
    )


def _pack(record: IntRecord, message_id: MessageId, owner: str, profile: WireProfile) -> bytes:
    order, scales = profile.byteorder, profile.scales
    return b"".join(
        _to_wire(owner, field, value, scales).to_bytes(
            field.type.size, order, signed=field.type.signed
        )
        for field, value in zip(record.wire_fields(message_id), record.values(), strict=True)
    )


def _unpack(fields: tuple[Field, ...], data: bytes, profile: WireProfile) -> tuple[int, ...]:
    """The physical field values in ``data``: each wire value C-divided by its scale."""
    values, offset = [], 0
    for field in fields:
        chunk = data[offset : offset + field.type.size]
        wire = int.from_bytes(chunk, profile.byteorder, signed=field.type.signed)
        scale = profile.scales.of(field.quantity)
        values.append(wire if scale == 1 else c_div(wire, scale))
        offset += field.type.size
    return tuple(values)


def encode_data(message: Message, profile: WireProfile = DEFAULT_PROFILE) -> bytes:
    """The data bytes of ``message`` (empty for the no-data messages), scaled by the
    profile; ValueError naming the message and field if a scaled value does not fit."""
    if isinstance(message, Command):
        return b""
    if isinstance(message, TaskList | Logger):
        return message.text.encode("ascii")
    if isinstance(message, Program):
        return b"".join(
            _pack(command, message.id, f"INSTR commands[{index}]", profile)
            for index, command in enumerate(message.commands)
        )
    return _pack(message, message.id, message.id.name, profile)


def _speed_problem(speed: int, profile: WireProfile) -> str | None:
    if profile.speed_min <= speed <= profile.speed_max:
        return None
    return f"{speed} outside {profile.speed_min}..{profile.speed_max}"


def _limit_problem(message: Message, profile: WireProfile) -> tuple[RejectReason, str, str] | None:
    """(reason, field, text) of the first profile limit ``message`` breaks, if any."""
    if isinstance(message, Speed):
        problem = _speed_problem(message.percent, profile)
        return None if problem is None else (_SPEED, "Speed.percent", f"SPEED {problem}")
    if not isinstance(message, Program):
        return None
    count = len(message.commands)
    if count > profile.max_commands:
        text = f"INSTR: {count} commands, at most {profile.max_commands}"
        return RejectReason.TOO_MANY_COMMANDS, "Program.commands", text
    for index, command in enumerate(message.commands):
        problem = _speed_problem(command.speed, profile)
        if problem is not None:
            field = f"Program.commands[{index}].speed"
            return _SPEED, field, f"INSTR command {index + 1}: speed {problem}"
    return None


def packet_bytes(raw_id: int, data: bytes, profile: WireProfile = DEFAULT_PROFILE) -> bytes:
    """The packet layout: ``ID data CRC1 CRC2``, or the ID alone without data; nothing is
    checked (the message table, the profile's limits), so any ID and data can be laid out."""
    if not data:
        return bytes((raw_id,))
    return bytes((raw_id,)) + data + crc16(data, profile).to_bytes(CRC_BYTES, profile.crc_byteorder)


def encode_packet(message: Message, profile: WireProfile = DEFAULT_PROFILE) -> bytes:
    """The unescaped packet: ID + data + CRC1 CRC2, or the ID alone for no data.

    Raises ValueError naming the field if ``message`` breaks a profile limit (more than
    ``max_commands`` commands, a speed outside the range), a scaled value does not fit its
    field or the packet would not fit the receive buffer; TypeError if ``message`` is not a
    typed message.
    """
    if not isinstance(message, Message):
        raise TypeError(f"expected a typed message, not {type(message).__name__}")
    problem = _limit_problem(message, profile)
    if problem is not None:
        _, field, text = problem
        raise ValueError(f"{field}: {text}")
    packet = packet_bytes(message.id, encode_data(message, profile), profile)
    if len(packet) > profile.max_packet_length:
        raise ValueError(
            f"{message.id.name} packet of {len(packet)} bytes exceeds the receive buffer "
            f"of {profile.max_packet_length} bytes"
        )
    return packet


def frame(message: Message, profile: WireProfile = DEFAULT_PROFILE) -> bytes:
    """The bytes to send: ``message``'s packet, SLIP-escaped between two ENDs."""
    return slip_encode(encode_packet(message, profile))


def _label(raw_id: int) -> str:
    spec = lookup_spec(raw_id)
    return f"ID {raw_id}" if spec is None else spec.id.name


def _crc_problem(packet: bytes, profile: WireProfile) -> Rejection | None:
    data, received = (
        packet[1:-CRC_BYTES],
        int.from_bytes(packet[-CRC_BYTES:], profile.crc_byteorder),
    )
    computed = crc16(data, profile)
    if received == computed:
        return None
    text = f"{_label(packet[0])}: CRC {received:#06x}, computed {computed:#06x}"
    return reject(RejectReason.CRC_MISMATCH, text, packet[0])


def _length_problem(spec: MessageSpec, packet: bytes) -> Rejection | None:
    name, after_id = spec.id.name, len(packet) - 1
    if 0 < after_id <= CRC_BYTES:
        text = f"{name}: {after_id} bytes after ID, too short for data + CRC"
        return reject(RejectReason.WRONG_LENGTH, text, int(spec.id))
    data_length = max(after_id - CRC_BYTES, 0)
    if spec.length.allows(data_length):
        return None
    text = f"{name}: {data_length} data bytes, expects {spec.length.describe()}"
    return reject(RejectReason.WRONG_LENGTH, text, int(spec.id))


_Decoder = Callable[[MessageSpec, bytes, WireProfile], Decoded]
_R = TypeVar("_R", Speed, Pose, Angles, FreeHeap)


def _fixed_decoder(cls: type[_R]) -> _Decoder:
    def decode(spec: MessageSpec, data: bytes, profile: WireProfile) -> Decoded:
        return cls(*_unpack(cls.wire_fields(spec.id), data, profile))

    return decode


def _decode_command(spec: MessageSpec, data: bytes, profile: WireProfile) -> Decoded:
    return Command(spec.id)


def _decode_coordinate(spec: MessageSpec, data: bytes, profile: WireProfile) -> Decoded:
    return Coordinate(spec.id, *_unpack(Coordinate.wire_fields(spec.id), data, profile))


def _decode_program(spec: MessageSpec, data: bytes, profile: WireProfile) -> Decoded:
    size = ProgramCommand.size()
    chunks = (data[offset : offset + size] for offset in range(0, len(data), size))
    fields = ProgramCommand.wire_fields(spec.id)
    return Program([ProgramCommand(*_unpack(fields, chunk, profile)) for chunk in chunks])


def _decode_text(spec: MessageSpec, data: bytes, profile: WireProfile) -> Decoded:
    bad = next((i for i, byte in enumerate(data) if byte > 0x7F), None)
    if bad is not None:
        text = f"{spec.id.name}: byte {data[bad]:#04x} at {bad} is not ASCII"
        return reject(RejectReason.NOT_ASCII, text, int(spec.id))
    text_type = TaskList if spec.value_type is TaskList else Logger
    return text_type(data.decode("ascii"))


_DECODERS: dict[type[Message], _Decoder] = {
    Command: _decode_command,
    Coordinate: _decode_coordinate,
    Program: _decode_program,
    Speed: _fixed_decoder(Speed),
    Pose: _fixed_decoder(Pose),
    Angles: _fixed_decoder(Angles),
    FreeHeap: _fixed_decoder(FreeHeap),
    TaskList: _decode_text,
    Logger: _decode_text,
}


def _decode_known(spec: MessageSpec, packet: bytes, profile: WireProfile) -> Decoded:
    data = packet[1:-CRC_BYTES] if len(packet) > 1 else b""
    decoded = _DECODERS[spec.value_type](spec, data, profile)
    if isinstance(decoded, Rejection):
        return decoded
    problem = _limit_problem(decoded, profile)
    if problem is None:
        return decoded
    reason, _, text = problem
    return reject(reason, text, int(spec.id))


def decode_packet(packet: bytes, profile: WireProfile = DEFAULT_PROFILE) -> Decoded:
    """The typed message in an unescaped packet, or the Rejection saying why not.

    Raises ValueError for an empty packet (the SLIP decoder never delivers one).
    """
    packet = bytes(packet)
    if not packet:
        raise ValueError("empty packet: a packet has at least its ID byte")
    if len(packet) > profile.max_packet_length:
        return overlong(len(packet), profile.max_packet_length)
    if len(packet) > 1 + CRC_BYTES:
        mismatch = _crc_problem(packet, profile)
        if mismatch is not None:
            return mismatch
    spec = lookup_spec(packet[0])
    if spec is None:
        return reject(RejectReason.UNKNOWN_ID, f"unknown message ID {packet[0]}", packet[0])
    return _length_problem(spec, packet) or _decode_known(spec, packet, profile)
