"""The wire protocol between the GUI and the firmware: one definition of every wire rule.

SLIP framing (RFC 1055) around packets ``ID data CRC1 CRC2`` (``ID`` alone without data),
a CRC over the data bytes only, and the message table of REFERENCE.md section 6. Every
choice the thesis leaves open lives in a :class:`WireProfile` (default
:data:`DEFAULT_PROFILE`), including the wire scale of each field (:class:`FieldScales`).

Sending: ``frame(Coordinate(MessageId.X, 304))``. Receiving, byte by byte:
``PacketReceiver().feed(byte)`` returns None, a typed message or a :class:`Rejection`
(whose ``reply()`` is the firmware's answer).
"""

from al5d_fw.protocol.crc import compute_crc, crc16
from al5d_fw.protocol.messages import (
    Angles,
    Command,
    Coordinate,
    FreeHeap,
    Logger,
    Message,
    MessageId,
    Pose,
    Program,
    ProgramCommand,
    Speed,
    TaskList,
)
from al5d_fw.protocol.packet import Decoded, decode_packet, encode_packet, frame
from al5d_fw.protocol.profile import (
    CRC16_ARC,
    CRC16_CCITT_FALSE,
    DEFAULT_PROFILE,
    CrcParams,
    FieldScales,
    WireProfile,
)
from al5d_fw.protocol.receiver import PacketReceiver
from al5d_fw.protocol.rejection import Rejection, RejectReason
from al5d_fw.protocol.slip import (
    END,
    ESC,
    ESC_END,
    ESC_ESC,
    CompleteFrame,
    DroppedFrame,
    SlipDecoder,
    SlipEvent,
    slip_encode,
)
from al5d_fw.protocol.spec import MESSAGE_SPECS, Direction, LengthRule, MessageSpec, lookup_spec
from al5d_fw.protocol.text import describe

__all__ = [
    "CRC16_ARC",
    "CRC16_CCITT_FALSE",
    "DEFAULT_PROFILE",
    "END",
    "ESC",
    "ESC_END",
    "ESC_ESC",
    "MESSAGE_SPECS",
    "Angles",
    "Command",
    "CompleteFrame",
    "Coordinate",
    "CrcParams",
    "Decoded",
    "Direction",
    "DroppedFrame",
    "FieldScales",
    "FreeHeap",
    "LengthRule",
    "Logger",
    "Message",
    "MessageId",
    "MessageSpec",
    "PacketReceiver",
    "Pose",
    "Program",
    "ProgramCommand",
    "RejectReason",
    "Rejection",
    "SlipDecoder",
    "SlipEvent",
    "Speed",
    "TaskList",
    "WireProfile",
    "compute_crc",
    "crc16",
    "decode_packet",
    "describe",
    "encode_packet",
    "frame",
    "lookup_spec",
    "slip_encode",
]
