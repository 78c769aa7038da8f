"""GUI program files: one INSTR command per line, ``x,y,z,alpha,beta,grip,speed,delay``.

The format of REFERENCE.md section 10 (the GUI's "Add command", save and load): eight
comma-separated decimal integers per line, in :class:`~al5d_fw.protocol.ProgramCommand`
order and units (x, y, z mm; alpha, beta degrees; grip mm; speed percent; delay ms).

Rules (docs/client.md): every line is a command; no blank lines, no comments, no header.
Each field is an optional sign and ASCII digits, with optional spaces or tabs around it (as
C#'s ``int.Parse`` takes them). Lines end with LF or CRLF; the last line may or may not end
with one. Each field must fit int16, the speed must lie in the wire profile's speed range,
and a program has 1 to ``profile.max_commands`` (100) commands. Whether a pose is reachable
is the board's business (it skips an unreachable command with a LOGGER message), as is a
negative delay (counted as 0).
"""

from __future__ import annotations

import re
from pathlib import Path

from al5d_fw.errors import Al5dError
from al5d_fw.input_file import open_regular
from al5d_fw.protocol import DEFAULT_PROFILE, Program, ProgramCommand, WireProfile, encode_packet
from al5d_fw.protocol.messages import Field

FIELD_NAMES = tuple(field.name for field in ProgramCommand.FIELDS)
"""The eight fields of a line, in order: x, y, z, alpha, beta, grip, speed, delay."""
MAX_FILE_BYTES = 64 * 1024
""":func:`load_program` refuses larger files (100 commands take under 5 kB)."""

_INTEGER = re.compile(r"[ \t]*[+-]?[0-9]+[ \t]*")


class ProgramFileError(Al5dError, ValueError):
    """A program file that breaks the format: ``str()`` is ``source:line: reason``."""

    def __init__(self, source: str, line: int, reason: str) -> None:
        super().__init__(f"{source}:{line}: {reason}")
        self.source = source
        self.line = line
        self.reason = reason


def _split_lines(text: str) -> list[str]:
    """The lines of ``text``: LF or CRLF separated, one final line end allowed."""
    if text.endswith("\n"):
        text = text[:-1]
    return [line.removesuffix("\r") for line in text.split("\n")]


def _line_problem(line: str) -> str | None:
    """Why ``line`` cannot be a command line before its fields are read, if it cannot."""
    if not line.strip():
        return "blank line (every line must be a command)"
    if line.lstrip().startswith("#"):
        return "comment line (the GUI format has no comments)"
    if "\r" in line:
        return "carriage return inside the line"
    return None


def _field_value(field: Field, text: str, profile: WireProfile) -> int:
    """The integer of ``field``; ValueError (the reason) if it is not valid."""
    name, kind = field.name, field.type
    if _INTEGER.fullmatch(text) is None:
        raise ValueError(f"{name} {text.strip()!r} is not an integer")
    value = int(text)
    if not kind.minimum <= value <= kind.maximum:
        raise ValueError(
            f"{name} {value} is outside the {kind.name} range {kind.minimum}..{kind.maximum}"
        )
    if name == "speed" and not profile.speed_min <= value <= profile.speed_max:
        raise ValueError(
            f"speed {value} is outside {profile.speed_min}..{profile.speed_max} percent"
        )
    return value


def parse_line(line: str, profile: WireProfile = DEFAULT_PROFILE) -> ProgramCommand:
    """One command line (without its line end); ValueError with the reason if invalid."""
    problem = _line_problem(line)
    if problem is not None:
        raise ValueError(problem)
    fields = line.split(",")
    if len(fields) != len(FIELD_NAMES):
        raise ValueError(
            f"{len(fields)} fields, expected {len(FIELD_NAMES)}: {','.join(FIELD_NAMES)}"
        )
    values = [
        _field_value(field, text, profile)
        for field, text in zip(ProgramCommand.FIELDS, fields, strict=True)
    ]
    return ProgramCommand(*values)


def parse_program(
    text: str, source: str = "<program>", profile: WireProfile = DEFAULT_PROFILE
) -> Program:
    """The program in ``text`` (a whole file's content); ProgramFileError naming the line."""
    lines = _split_lines(text)
    if lines == [""]:
        raise ProgramFileError(source, 1, "empty program (no commands)")
    commands: list[ProgramCommand] = []
    for number, line in enumerate(lines, start=1):
        if number > profile.max_commands:
            raise ProgramFileError(source, number, f"more than {profile.max_commands} commands")
        try:
            commands.append(parse_line(line, profile))
        except ValueError as error:
            raise ProgramFileError(source, number, str(error)) from None
    program = Program(commands)
    try:
        encode_packet(program, profile)
    except ValueError as error:
        raise ProgramFileError(source, len(lines), str(error)) from None
    return program


def _decode(data: bytes, source: str) -> str:
    """ASCII text of a file (a leading UTF-8 byte order mark is dropped)."""
    data = data.removeprefix(b"\xef\xbb\xbf")
    bad = next((i for i, byte in enumerate(data) if byte > 0x7F), None)
    if bad is not None:
        line = data.count(b"\n", 0, bad) + 1
        raise ProgramFileError(source, line, f"byte {data[bad]:#04x} is not ASCII")
    return data.decode("ascii")


def load_program(path: Path | str, profile: WireProfile = DEFAULT_PROFILE) -> Program:
    """Read and parse a program file; ProgramFileError for its content, OSError for I/O
    (also for a file that is not a regular file: a FIFO, /dev/zero)."""
    source = str(path)
    with open_regular(path) as file:
        data = file.read(MAX_FILE_BYTES + 1)
    if len(data) > MAX_FILE_BYTES:
        raise ProgramFileError(source, 1, f"larger than {MAX_FILE_BYTES} bytes, not a program")
    return parse_program(_decode(data, source), source, profile)


def format_line(command: ProgramCommand) -> str:
    """``x,y,z,alpha,beta,grip,speed,delay`` of one command, no line end."""
    return ",".join(str(value) for value in command.values())


def format_program(program: Program, newline: str = "\n") -> str:
    """The file text of ``program``: one line per command, each ended by ``newline``."""
    if newline not in ("\n", "\r\n"):
        raise ValueError(f"newline must be LF or CRLF, not {newline!r}")
    return "".join(format_line(command) + newline for command in program.commands)


def save_program(path: Path | str, program: Program, newline: str = "\n") -> None:
    """Write ``program`` to ``path`` in the GUI format (ASCII)."""
    Path(path).write_bytes(format_program(program, newline).encode("ascii"))
