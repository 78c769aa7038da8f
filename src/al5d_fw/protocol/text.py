"""One line of text per decoded message, as the client, the CLI and the expectations show it.

``NAME field=value ...`` in the message's field order (mm, degrees, percent, ms, bytes as the
message holds them); LOGGER and TASKLIST texts as JSON strings; a program by its length; a
refused packet as ``bad packet (reason): text``.
"""

from __future__ import annotations

import json

from al5d_fw.protocol.messages import IntRecord, Logger, Program, TaskList
from al5d_fw.protocol.packet import Decoded
from al5d_fw.protocol.rejection import Rejection


def describe(message: Decoded) -> str:
    """One line of text for a message: ``NAME field=value ...``; LOGGER and TASKLIST texts
    as JSON strings."""
    if isinstance(message, Rejection):
        return f"bad packet ({message.reason.value}): {message.text}"
    name = message.id.name
    if isinstance(message, Logger | TaskList):
        return f"{name} {json.dumps(message.text)}"
    if isinstance(message, Program):
        return f"{name} {len(message.commands)} commands"
    if isinstance(message, IntRecord):
        fields = (f"{f.name}={v}" for f, v in zip(message.FIELDS, message.values(), strict=True))
        return " ".join((name, *fields))
    return name
