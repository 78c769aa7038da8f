"""The host side: a GUI-equivalent client over any pyserial port URL, and GUI program files.

- :mod:`al5d_fw.host.client`: :class:`Client` (every GUI function of REFERENCE.md section 10
  as a method, replies as the protocol's typed messages, LOGGER kept in ``client.log``,
  SENDAGAIN both ways, :class:`ClientTimeout`).
- :mod:`al5d_fw.host.program_file`: ``x,y,z,alpha,beta,grip,speed,delay`` files to and from
  :class:`~al5d_fw.protocol.Program` (errors: :class:`ProgramFileError`, ``source:line:``).
- :mod:`al5d_fw.host.play`: upload a program and follow the run on the firmware's timing.
- :mod:`al5d_fw.host.commands`: the command words of ``al5d-fw client``.

See docs/client.md.
"""

from al5d_fw.host.client import (
    Client,
    ClientError,
    ClientPortError,
    ClientTimeout,
    Result,
    TaskRow,
    parse_task_list,
)
from al5d_fw.host.play import PlannedCommand, PlayReport, plan_program, play_program
from al5d_fw.host.program_file import (
    FIELD_NAMES,
    MAX_FILE_BYTES,
    ProgramFileError,
    format_line,
    format_program,
    load_program,
    parse_line,
    parse_program,
    save_program,
)
from al5d_fw.protocol.text import describe

__all__ = [
    "FIELD_NAMES",
    "MAX_FILE_BYTES",
    "Client",
    "ClientError",
    "ClientPortError",
    "ClientTimeout",
    "PlannedCommand",
    "PlayReport",
    "ProgramFileError",
    "Result",
    "TaskRow",
    "describe",
    "format_line",
    "format_program",
    "load_program",
    "parse_line",
    "parse_program",
    "parse_task_list",
    "plan_program",
    "play_program",
    "save_program",
]
