"""The text trace format: a streaming writer and reader (docs/trace-format.md).

One line per event, ``<tick> <cycle> <kind> name=value ...``, after a header of
``# key: value`` lines. A value with a space, ``=``, ``"``, a character outside printable
ASCII, or no character at all is written as a JSON string literal. A path ending ``.gz`` is
written gzip-compressed (mtime 0, no file name: the bytes depend on the events only); the
reader recognises gzip by its magic bytes, whatever the name.
"""

from __future__ import annotations

import contextlib
import errno
import gzip
import json
import os
import re
import zlib
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import BinaryIO, NoReturn, Self

from al5d_fw.errors import Al5dError
from al5d_fw.input_file import open_regular
from al5d_fw.output_file import OutputFile, naming
from al5d_fw.trace.events import CYCLES_PER_TICK, FORMAT_VERSION, TICK_DIGITS, TraceEvent

MAGIC_LINE = "# al5d-fw trace"
"""The first line of every trace."""

HEADER_KEYS = ("format", "firmware", "fixmath", "scenario", "verbose")
"""The header keys, in the order they are written."""
FIRST_EVENT_LINE = 2 + len(HEADER_KEYS)
"""The line number of a trace's first event: after the first line and one per header key."""

_GZIP_MAGIC = b"\x1f\x8b"
_FLUSH_EVERY = 4096
"""Events buffered by the writer between writes to the file."""
_GZIP_LEVEL = 6
_CACHE_SIZE = 1 << 15
"""Field texts remembered by the writer and reader (values repeat: bytes, channels, ...)."""
_BLOCK_SIZE = 1 << 16
"""Bytes the reader reads at a time."""
MAX_LINE = 1 << 20
"""The longest line the reader accepts, bytes (a longer one is not a trace's)."""
_CONTROL_CHARACTER = "a control character (tab, CR, ...) in the line"
_TOO_LONG = f"a line longer than {MAX_LINE} bytes (not a trace?)"
_LINE_BYTES = bytes(range(0x20, 0x7F)) + b"\n"
"""The bytes of trace lines: printable ASCII and the newline."""

_NEEDS_QUOTE = re.compile(r"[^!#-<>-~]|^$")
"""Anything but printable ASCII other than space, '"' and '=' (or an empty value)."""
_TOKEN = re.compile(r"[A-Za-z_][A-Za-z0-9_.]*")
"""A kind or a field name."""
_HEADER_VALUE = re.compile(r"[!-~]([ -~]*[!-~])?")
"""Printable ASCII, not empty, no space at either end."""


class TraceFormatError(Al5dError, ValueError):
    """A trace file that does not follow the format; the message names the file and line."""

    def __init__(self, path: Path | str, line: int, reason: str) -> None:
        super().__init__(f"{path}: line {line}: {reason}")
        self.path = Path(path)
        self.line = line
        self.reason = reason


@dataclass(frozen=True)
class TraceHeader:
    """What a trace was recorded with: firmware text, fixmath profiles ``<sine>/<atan>``,
    scenario name, verbose level, format version."""

    firmware: str
    fixmath: str
    scenario: str
    verbose: bool
    format_version: int = FORMAT_VERSION

    def lines(self) -> list[str]:
        """The header as text lines (no newlines); ValueError for a value that cannot be one."""
        values = {
            "format": str(self.format_version),
            "firmware": self.firmware,
            "fixmath": self.fixmath,
            "scenario": self.scenario,
            "verbose": "yes" if self.verbose else "no",
        }
        for key, value in values.items():
            if not _HEADER_VALUE.fullmatch(value):
                raise ValueError(f"trace header {key}: {value!r} is not one line of ASCII text")
        return [MAGIC_LINE, *(f"# {key}: {values[key]}" for key in HEADER_KEYS)]


def _quote(value: str) -> str:
    return json.dumps(value) if _NEEDS_QUOTE.search(value) else value


def _check_token(token: str) -> None:
    if not _TOKEN.fullmatch(token):
        raise ValueError(f"{token!r} is not a kind or field name ([A-Za-z_][A-Za-z0-9_.]*)")


def fields_text(fields: tuple[tuple[str, str], ...]) -> str:
    """The `` name=value`` part of an event line (each pair with its leading space);
    ValueError for a name that is not a token."""
    for name, _ in fields:
        _check_token(name)
    return "".join([f" {name}={_quote(value)}" for name, value in fields])


def format_event(event: TraceEvent) -> str:
    """One event as its text line (without the newline)."""
    _check_token(event.kind)
    cycle = event.cycle
    return f"{cycle // CYCLES_PER_TICK} {cycle} {event.kind}{fields_text(event.fields)}"


class TraceWriter:
    """Writes a trace to ``path`` (gzip when it ends ``.gz``); a context manager.

    The events go to a temporary file in the same directory, renamed over ``path`` when the
    writer closes without error; on an exception (Ctrl-C, SIGTERM and SIGHUP included) the
    temporary file is removed and ``path`` is left as it was
    (:class:`~al5d_fw.output_file.OutputFile`); OSErrors name ``path``. With ``in_place``
    the events go to ``path`` itself (truncated first), which :meth:`flush` brings up to
    date for a reader following it; a close that fails keeps what reached it, :meth:`abort`
    removes it. Kinds and field names must be tokens
    (``[A-Za-z_][A-Za-z0-9_.]*``), cycles non-negative integers.
    """

    def __init__(self, path: Path | str, header: TraceHeader, *, in_place: bool = False) -> None:
        self.path = Path(path)
        self.header = header
        header_text = "".join(line + "\n" for line in header.lines())
        if self.path.is_dir():
            raise IsADirectoryError(errno.EISDIR, os.strerror(errno.EISDIR), str(self.path))
        self._output: OutputFile | None = None
        if in_place:
            self._raw: BinaryIO = self.path.open("wb")
        else:
            self._output = OutputFile(self.path)
            try:
                self._raw = self._output.open("wb")
            except BaseException:
                self._output.discard()
                raise
        self._out: BinaryIO | gzip.GzipFile = self._raw
        if self.path.name.endswith(".gz"):
            self._out = gzip.GzipFile(
                filename="", mode="wb", fileobj=self._raw, mtime=0, compresslevel=_GZIP_LEVEL
            )
        self._pending: list[str] = [header_text]
        self._kinds: set[str] = set()
        self._texts: dict[tuple[tuple[str, str], ...], str] = {}
        self._closed = False

    def __enter__(self) -> Self:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()

    def write(self, event: TraceEvent) -> None:
        """Append one event (buffered)."""
        if self._closed:
            raise ValueError(f"{self.path}: trace writer is closed")
        cycle, kind, fields = event.cycle, event.kind, event.fields
        if type(cycle) is not int or cycle < 0:
            raise ValueError(f"trace event cycle {cycle!r} is not a non-negative int")
        if kind not in self._kinds:
            _check_token(kind)
            self._kinds.add(kind)
        text = self._texts.get(fields)
        if text is None:
            text = fields_text(fields)
            if len(self._texts) < _CACHE_SIZE:
                self._texts[fields] = text
        pending = self._pending
        pending.append(f"{cycle // CYCLES_PER_TICK} {cycle} {kind}{text}\n")
        if len(pending) >= _FLUSH_EVERY:
            self._flush()

    def _flush(self) -> None:
        try:
            self._out.write("".join(self._pending).encode("ascii"))
        except OSError as error:  # the disk full: name the file, not the temporary one
            raise naming(error, self.path) from None
        self._pending.clear()

    def flush(self) -> None:
        """Everything written so far to the file (a gzip stream sync-flushed)."""
        self._flush()
        self._out.flush()
        if self._out is not self._raw:
            self._raw.flush()

    def close(self) -> None:
        """Finish the file and rename it to ``path`` (unless ``in_place``). On failure the
        temporary file is removed, ``path`` left as it was (``in_place``: keeps what reached
        it), and the OSError names ``path``."""
        if self._closed:
            return
        try:
            self._flush()
            if self._out is not self._raw:
                self._out.close()
            self._raw.close()
            if self._output is not None:
                self._output.commit()
        except OSError as error:
            self._discard(in_place_too=False)
            raise naming(error, self.path) from None
        except BaseException:
            self._discard(in_place_too=False)
            raise
        self._closed = True

    def abort(self) -> None:
        """Drop everything written: remove the temporary file and leave ``path`` untouched
        (``in_place``: remove ``path``)."""
        if not self._closed:
            self._discard(in_place_too=True)

    def _discard(self, in_place_too: bool) -> None:
        """Close without writing the rest and remove the temporary file (``in_place``:
        remove ``path`` only if ``in_place_too``)."""
        self._closed = True
        self._pending.clear()
        for stream in (self._out, self._raw):
            with contextlib.suppress(OSError, ValueError):
                stream.close()
        if self._output is not None:
            self._output.discard()
        elif in_place_too:
            with contextlib.suppress(OSError):
                self.path.unlink(missing_ok=True)


def _open_binary(path: Path) -> tuple[BinaryIO | gzip.GzipFile, BinaryIO]:
    """The file's (decompressed) byte stream and the raw file under it; OSError naming the
    file if it is not a regular file (a FIFO, /dev/zero: input_file.open_regular)."""
    raw = open_regular(path)
    try:
        magic = raw.read(2)
        raw.seek(0)
    except BaseException:
        raw.close()
        raise
    if magic == _GZIP_MAGIC:
        return gzip.GzipFile(fileobj=raw, mode="rb"), raw
    return raw, raw


def _line_problem(data: bytes) -> str:
    """Why the bytes of a line (with its newline, if any) are not a trace line."""
    if not data.endswith(b"\n"):
        return "no newline at the end of the line (truncated file?)"
    if not data.isascii():
        return "a byte outside ASCII"
    return _CONTROL_CHARACTER


class _LineSource:
    """The lines of a trace file; ``number``: the lines handed out so far."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.number = 0
        self.stream, self._raw = _open_binary(path)

    def error(self, reason: str) -> TraceFormatError:
        """An error at line ``number``."""
        return TraceFormatError(self.path, self.number, reason)

    def _read(self, size: int, line: bool = False) -> bytes:
        """Up to ``size`` bytes (up to the next newline if ``line``)."""
        try:
            return self.stream.readline(size) if line else self.stream.read(size)
        except (EOFError, OSError, zlib.error) as error:
            self.number += 1
            raise self.error(f"cannot read the compressed data: {error}") from None

    def next_line(self) -> str | None:
        """The next line, printable ASCII without its newline, or None at the end of the
        file (``number`` then points just past the last line)."""
        data = self._read(MAX_LINE + 1, line=True)
        self.number += 1
        if not data:
            return None
        if len(data) > MAX_LINE:
            raise self.error(_TOO_LONG)
        if data.endswith(b"\n") and data.isascii():
            line = data[:-1].decode("ascii")
            if line.isprintable():
                return line
        raise self.error(_line_problem(data))

    def chunks(self) -> Iterator[list[str]]:
        """The remaining lines, printable ASCII without their newlines, a list per block read;
        ``number`` counts the lists' lines once handed out."""
        tail = b""
        while block := self._read(_BLOCK_SIZE):
            data = tail + block
            cut = data.rfind(b"\n") + 1
            tail = data[cut:]
            lines_bytes = data[:cut]
            if lines_bytes.translate(None, _LINE_BYTES):
                self._bad_byte(lines_bytes)
            lines = lines_bytes.decode("ascii").split("\n")
            lines.pop()
            yield lines
            self.number += len(lines)
            if len(tail) > MAX_LINE:
                self.number += 1
                raise self.error(_TOO_LONG)
        if tail:
            self.number += 1
            raise self.error(_line_problem(tail))

    def _bad_byte(self, data: bytes) -> NoReturn:
        """Raise the error of the first line of ``data`` with a byte other than printable
        ASCII (and its newline)."""
        for number, line in enumerate(data.split(b"\n"), self.number + 1):
            if line.translate(None, _LINE_BYTES):
                self.number = number
                raise self.error(_line_problem(line + b"\n"))
        raise AssertionError("no bad byte found")

    def close(self) -> None:
        """Close the file."""
        self.stream.close()
        self._raw.close()


def _check_header_value(source: _LineSource, key: str, value: str) -> None:
    if key == "format" and value != str(FORMAT_VERSION):
        raise source.error(
            f"unsupported trace format {value!r} (this version reads {FORMAT_VERSION})"
        )
    if key == "verbose" and value not in ("yes", "no"):
        raise source.error(f"header verbose must be yes or no, not {value!r}")


def _parse_header(source: _LineSource) -> TraceHeader:
    first = source.next_line()
    if first != MAGIC_LINE:
        raise source.error(f"not an al5d-fw trace (the first line must be {MAGIC_LINE!r})")
    values: dict[str, str] = {}
    while len(values) < len(HEADER_KEYS):
        line = source.next_line()
        if line is None or not line.startswith("# "):
            missing = ", ".join(key for key in HEADER_KEYS if key not in values)
            raise source.error(f"header incomplete: missing {missing}")
        key, sep, value = line[2:].partition(": ")
        if not sep or key not in HEADER_KEYS:
            raise source.error(f"unknown header line {line!r}")
        if key in values:
            raise source.error(f"header key {key!r} given twice")
        _check_header_value(source, key, value)
        values[key] = value
    return TraceHeader(
        firmware=values["firmware"],
        fixmath=values["fixmath"],
        scenario=values["scenario"],
        verbose=values["verbose"] == "yes",
    )


_DECODER = json.JSONDecoder()


def _parse_quoted_fields(text: str) -> tuple[tuple[str, str], ...]:
    """The ``name=value`` part of a line with JSON string values in it."""
    fields: list[tuple[str, str]] = []
    pos, end = 0, len(text)
    while pos < end:
        eq = text.find("=", pos)
        if eq < 0:
            raise ValueError(f"{text[pos:]!r} is not name=value")
        name = text[pos:eq]
        if text.startswith('"', eq + 1):
            value, stop = _DECODER.raw_decode(text, eq + 1)
            if not isinstance(value, str):
                raise ValueError(f"field {name} is not a string")
        else:
            stop = text.find(" ", eq + 1)
            stop = end if stop < 0 else stop
            value = text[eq + 1 : stop]
            if '"' in value or "=" in value:
                raise ValueError(f"field {name}: unquoted value {value!r}")
        fields.append((name, value))
        if stop < end and text[stop] != " ":
            raise ValueError(f"field {name}: text after the value")
        pos = stop + 1
        if pos == end:
            raise ValueError("a space at the end of the line")
    return tuple(fields)


def parse_fields(text: str) -> tuple[tuple[str, str], ...]:
    """The ``name=value ...`` part of an event line to its fields; ValueError with a reason."""
    if '"' in text:
        fields = _parse_quoted_fields(text)
    else:
        pairs = [item.split("=") for item in text.split(" ")]
        for pair in pairs:
            if len(pair) != 2:
                raise ValueError(f"{'='.join(pair)!r} is not name=value")
        fields = tuple([(pair[0], pair[1]) for pair in pairs])
    for name, _ in fields:
        _check_token(name)
    return fields


def _time_problem(tick_text: str, cycle_text: str) -> str:
    if not cycle_text.isdigit():
        return f"cycle {cycle_text!r} is not a non-negative integer"
    if cycle_text != str(int(cycle_text)):
        return f"cycle {cycle_text!r} has leading zeros"
    return f"tick {tick_text!r} does not match cycle {cycle_text}"


def _backwards(cycle: int, last: int) -> str:
    return f"cycle {cycle} is before the previous event's cycle {last} (cycles never go down)"


Fields = tuple[tuple[str, str], ...]


class _Parser:
    """Event lines (printable ASCII) to events; remembers the ``kind fields`` texts seen."""

    def __init__(self) -> None:
        self._bodies: dict[str, tuple[str, Fields, str]] = {}
        self.last_cycle = 0
        """The cycle of the last line of the blocks parsed to the end (cycles never go down)."""

    def _body(self, body: str) -> tuple[str, Fields, str]:
        """``kind name=value ...`` to (kind, fields, the same in canonical form)."""
        known = self._bodies.get(body)
        if known is None:
            kind, space, text = body.partition(" ")
            _check_token(kind)
            fields = parse_fields(text) if space else ()
            known = kind, fields, kind + fields_text(fields)
            if len(self._bodies) < _CACHE_SIZE:
                self._bodies[body] = known
        return known

    def parse(self, line: str) -> TraceEvent:
        """One event line to its event; ValueError with a reason."""
        if len(line.split(" ", 2)) < 3:
            raise ValueError("an event line needs a tick, a cycle and a kind")
        (event,) = self.events([line])
        return event

    def events(self, lines: list[str]) -> Iterator[TraceEvent]:
        """The events of a block of lines, one at a time (so that each can be freed before
        the next exists); ValueError at the first bad line."""
        bodies, body_of, last, cut = self._bodies, self._body, self.last_cycle, -TICK_DIGITS
        for line in lines:
            tick_text, cycle_text, body = line.split(" ", 2)
            # The tick is the cycle without its last TICK_DIGITS digits; no leading zeros.
            # Written out in both loops: this is the reader's hot path.
            if (
                not cycle_text.isdigit()
                or tick_text != (cycle_text[:cut] or "0")
                or (cycle_text[0] == "0" and cycle_text != "0")
            ):
                raise ValueError(_time_problem(tick_text, cycle_text))
            cycle = int(cycle_text)
            if cycle < last:
                raise ValueError(_backwards(cycle, last))
            last = cycle
            kind, fields, _ = bodies.get(body) or body_of(body)
            yield TraceEvent(cycle, kind, fields)
        self.last_cycle = last

    def records(self, lines: list[str]) -> Iterator[tuple[str, str, str]]:
        """(tick text, kind, canonical line) of each line of a block; ValueError at the
        first bad line."""
        bodies, body_of, last, cut = self._bodies, self._body, self.last_cycle, -TICK_DIGITS
        for line in lines:
            tick_text, cycle_text, body = line.split(" ", 2)
            if (
                not cycle_text.isdigit()
                or tick_text != (cycle_text[:cut] or "0")
                or (cycle_text[0] == "0" and cycle_text != "0")
            ):
                raise ValueError(_time_problem(tick_text, cycle_text))
            cycle = int(cycle_text)
            if cycle < last:
                raise ValueError(_backwards(cycle, last))
            last = cycle
            kind, _, canonical = bodies.get(body) or body_of(body)
            if canonical == body:
                yield tick_text, kind, line
            else:
                yield tick_text, kind, f"{tick_text} {cycle_text} {canonical}"
        self.last_cycle = last


class TraceReader:
    """Reads a trace (plain or gzip); a context manager. ``header`` is read on opening
    (TraceFormatError if it is wrong); iterating yields the events, streaming."""

    def __init__(self, path: Path | str) -> None:
        self.path = Path(path)
        self._source = _LineSource(self.path)
        try:
            self.header = _parse_header(self._source)
        except BaseException:
            self._source.close()
            raise

    def __enter__(self) -> Self:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def close(self) -> None:
        """Close the file."""
        self._source.close()

    def __iter__(self) -> Iterator[TraceEvent]:
        parser = _Parser()
        for lines in self._source.chunks():
            try:
                yield from parser.events(lines)
            except ValueError:
                self._locate_error(parser, lines)

    def records(self) -> Iterator[tuple[str, str, str]]:
        """The events as (tick text, kind, line) with each line in canonical form (the form
        the writer gives): two lines are equal exactly when their events are. Checked like
        :meth:`__iter__`, faster (no event objects)."""
        parser = _Parser()
        for lines in self._source.chunks():
            try:
                yield from parser.records(lines)
            except ValueError:
                self._locate_error(parser, lines)

    def _locate_error(self, parser: _Parser, lines: list[str]) -> NoReturn:
        """Raise the TraceFormatError of the first bad line of a block."""
        source = self._source
        for number, line in enumerate(lines, source.number + 1):
            try:
                parser.parse(line)
            except ValueError as error:
                source.number = number
                raise source.error(str(error)) from None
        raise AssertionError("a block failed but each of its lines parses")
