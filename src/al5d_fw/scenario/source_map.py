"""Line numbers of TOML tables and keys, for error messages (tomllib gives none for values).

A light scan of the source text, not a TOML parser: it finds table headers (``[name]``,
``[[name]]``) and the ``key =`` lines under each, skipping multi-line strings. Keys written
in ways it does not follow (inline tables, dotted keys) fall back to their table's header
line, or to line 1.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

_HEADER = re.compile(r"^\s*(\[\[?)\s*([^\[\]#]+?)\s*\]\]?\s*(?:#.*)?$")
_KEY = re.compile(r"""^\s*("[^"]*"|'[^']*'|[A-Za-z0-9_-]+)\s*[=.]""")
_MULTILINE = re.compile(r'"""|\'\'\'')


@dataclass
class _Section:
    """One table header (or the root, line 1) and the first line of each key under it."""

    name: str
    line: int
    keys: dict[str, int] = field(default_factory=dict)


def _string_state(line: str, state: str | None) -> str | None:
    """The multi-line string open after ``line`` (its quote), given the one open before."""
    for quote in _MULTILINE.findall(line):
        if state is None:
            state = quote
        elif quote == state:
            state = None
    return state


def _unquote(key: str) -> str:
    return key[1:-1] if key[:1] in "\"'" else key


class SourceMap:
    """Where tables and keys are in a TOML text: 1-based line numbers."""

    def __init__(self, text: str) -> None:
        self._sections = [_Section("", 1)]
        in_string: str | None = None
        for number, line in enumerate(text.splitlines(), start=1):
            if in_string is None:
                self._scan_line(number, line)
            in_string = _string_state(line, in_string)
        self._by_name: dict[str, list[_Section]] = {}
        for section in self._sections:
            self._by_name.setdefault(section.name, []).append(section)

    def _scan_line(self, number: int, line: str) -> None:
        header = _HEADER.match(line)
        if header is not None:
            self._sections.append(_Section(header.group(2).strip(), number))
            return
        key = _KEY.match(line)
        if key is not None:
            self._sections[-1].keys.setdefault(_unquote(key.group(1)), number)

    def _find(self, table: str, index: int) -> _Section | None:
        matches = self._by_name.get(table, [])
        return matches[index] if index < len(matches) else None

    def table_line(self, table: str, index: int = 0) -> int:
        """The header line of the ``index``-th ``[table]`` / ``[[table]]`` (else line 1)."""
        section = self._find(table, index)
        return 1 if section is None else section.line

    def key_line(self, table: str, key: str, index: int = 0) -> int:
        """The line of ``key`` in the ``index``-th ``table`` ("" = the root table), falling
        back to the header of the first ``[table.key]`` after it (also when ``table`` has no
        header of its own), then to the table's header, then to line 1."""
        section = self._find(table, index)
        if section is not None and key in section.keys:
            return section.keys[key]
        after = 0 if section is None else section.line
        name = f"{table}.{key}" if table else key
        for child in self._by_name.get(name, []):
            if child.line > after:
                return child.line
        return 1 if section is None else section.line
