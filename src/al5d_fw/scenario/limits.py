"""Input limits of scenario files, checked on the text before the TOML parser sees it.

A light scan (no TOML parser) blanks strings and comments, keeping their line ends, then
finds arrays and inline tables nested deeper than :data:`MAX_NESTING` (tomllib would recurse
until Python's stack runs out) and integer values outside TOML's 64-bit range (tomllib
takes any size). The work is done by regular expressions and string methods, so even a
file at the size cap takes well under a second (about 0.2 s). At a string that does not
end the scan stops: tomllib reports the syntax error there, before it reaches anything
further on. docs/scenarios.md, "Limits".
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from itertools import accumulate

MAX_FILE_BYTES = 1024 * 1024
"""A scenario file is at most 1 MiB, bytes (the largest golden is under 6 kB; a recording
of about 16 000 short chunks fits)."""
MAX_NESTING = 32
"""Arrays and inline tables nest at most this deep (``commands = [[...]]`` is 2)."""
INT64_MIN = -(2**63)
INT64_MAX = 2**63 - 1
"""TOML's integers are 64-bit signed."""

_SKIPPED = re.compile(
    r"""(?=["'#])(?:"""
    r'"""(?:[^"\\]++|\\[\s\S]?|"(?!""))*+""""{0,2}'
    r"|'''(?:[^']++|'(?!''))*+''''{0,2}"
    r'|"(?!"")(?:[^"\\\n]++|\\.)*+"'
    r"|'(?!'')[^'\n]*+'"
    r"|#[^\n]*+"
    r"""|(?P<open>["']))"""
)
"""A string or a comment (the first character tells the scan where to look), or the quote
of a string that does not end (``open``)."""
_BRACKETS = re.compile(r"[\[\]{}]++")
_BRACKET = re.compile(r"[\[\]{}]")
_DELTA = {"[": 1, "{": 1, "]": -1, "}": -1}
_DIGITS = re.compile(r"[0-9A-Fa-f_]{16,}+")
"""Runs of 16 or more hex digits and underscores: the only bare runs that can hold an
integer beyond int64 (a sign or ``0x``/``0o`` may come before)."""
_BARE = re.compile(r"[^\s\"'#\[\]{}=,]")
"""A character of a bare run: a key, a number, a date, a boolean."""
_FIRST = re.compile(r"[ \t]*+(.?)")
_INTEGER = re.compile(
    r"[+-]?(?:0|[1-9](?:_?[0-9])*)"
    r"|0x[0-9A-Fa-f](?:_?[0-9A-Fa-f])*|0o[0-7](?:_?[0-7])*|0b[01](?:_?[01])*"
)
"""A TOML integer literal (decimal, hex, octal, binary)."""
_BASES = {"0x": 16, "0o": 8, "0b": 2}
_MAX_DIGITS = {10: 19, 16: 16, 8: 21, 2: 63}
"""Digits (leading zeros stripped) beyond which a number cannot fit int64."""
_SHOWN = 24
"""A number longer than this many characters is shortened in the message."""
_LOOK = 256
"""Characters looked at after a number for the ``=`` of a key."""


@dataclass(frozen=True)
class Problem:
    """A limit the text breaks: at 1-based ``line``, for ``reason``."""

    line: int
    reason: str


def _blanked(text: str) -> str:
    """``text`` with each string and comment replaced by its line ends, cut at a string
    that does not end (line numbers stay those of ``text``)."""
    pieces: list[str] = []
    position = 0
    for match in _SKIPPED.finditer(text):
        pieces.append(text[position : match.start()])
        if match.group("open") is not None:
            return "".join(pieces)
        pieces.append("\n" * match.group().count("\n"))
        position = match.end()
    pieces.append(text[position:])
    return "".join(pieces)


def _nesting_problem(code: str) -> Problem | None:
    """A problem at the first bracket nested deeper than MAX_NESTING. Every bracket counts
    (a table header's too: it closes on its line); a stray closing one is a syntax error
    tomllib stops at, before any nesting after it."""
    brackets = "".join(_BRACKETS.findall(code))
    if max(accumulate(map(_DELTA.__getitem__, brackets)), default=0) <= MAX_NESTING:
        return None
    depth = 0
    for match in _BRACKET.finditer(code):
        depth += _DELTA[match.group()]
        if depth > MAX_NESTING:
            line = code.count("\n", 0, match.start()) + 1
            return Problem(line, f"arrays or inline tables nested deeper than {MAX_NESTING}")
    raise AssertionError("the nesting went past the limit but no bracket did")


def _integer_value(token: str) -> int | None:
    """The value of a TOML integer literal, or None when it has too many digits to fit
    int64 (so that no huge number is ever converted)."""
    digits = token.replace("_", "")
    base = _BASES.get(digits[:2], 10)
    sign = -1 if digits.startswith("-") else 1
    body = digits[2:] if base != 10 else digits.lstrip("+-")
    body = body.lstrip("0") or "0"
    if len(body) > _MAX_DIGITS[base]:
        return None
    return sign * int(body, base)


def _out_of_range(token: str) -> bool:
    """Whether ``token`` is an integer literal outside int64."""
    if _INTEGER.fullmatch(token) is None:
        return False
    value = _integer_value(token)
    return value is None or not INT64_MIN <= value <= INT64_MAX


class _Lines:
    """Walks ``code`` forward: the line of an offset and whether it is a table header's
    (its first character ``[`` with no array or inline table open)."""

    def __init__(self, code: str) -> None:
        self.code = code
        self.number = 1
        self.start = 0
        self.depth = 0
        self._seen = 0
        self.header = self._header_line()
        """Whether the current line is a table header's."""

    def _header_line(self) -> bool:
        first = _FIRST.match(self.code, self.start)
        return self.depth <= 0 and first is not None and first.group(1) == "["

    def move(self, offset: int) -> None:
        """Go to the line of ``offset`` (at or after the current line)."""
        code, previous = self.code, self.start
        last = code.rfind("\n", self._seen, offset)
        self._seen = offset
        if last < 0:
            return
        self.number += code.count("\n", previous, last + 1)
        self.start = last + 1
        opened = code.count("[", previous, self.start) + code.count("{", previous, self.start)
        closed = code.count("]", previous, self.start) + code.count("}", previous, self.start)
        self.depth += opened - closed
        self.header = self._header_line()


def _token(code: str, start: int, end: int) -> str | None:
    """The value token of a run of digits at ``start:end`` with its sign or prefix; None
    when the run is part of a longer bare run or a key (``=`` or ``.`` after it)."""
    if code[start - 2 : start] in ("0x", "0o"):
        start -= 2
    elif code[start - 1 : start] in ("+", "-"):
        start -= 1
    if (start and _BARE.match(code, start - 1)) or _BARE.match(code, end):
        return None
    if code[end : end + _LOOK].lstrip(" \t")[:1] in ("=", "."):
        return None
    return code[start:end]


def _integer_problem(code: str) -> Problem | None:
    """A problem at the first integer value outside int64."""
    lines = _Lines(code)
    for match in _DIGITS.finditer(code):
        lines.move(match.start())
        token = _token(code, match.start(), match.end())
        if token is None or lines.header or not _out_of_range(token):
            continue
        shown = token if len(token) <= _SHOWN else f"{token[:_SHOWN]}... ({len(token)} chars)"
        reason = f"integer {shown} is outside TOML's 64-bit integers (-2^63..2^63-1)"
        return Problem(lines.number, reason)
    return None


def check_text(text: str) -> Problem | None:
    """The first limit ``text`` breaks (nesting, an integer beyond int64), None if none;
    the text's syntax is tomllib's business."""
    code = _blanked(text)
    return _nesting_problem(code) or _integer_problem(code)
