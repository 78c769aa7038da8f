"""Expectations on what a board or a client received, worded like the keywords test writers
know (Renode's ``Wait For Line On Uart``, ``Should Not Be In Log``).

:class:`Expecting` gives :class:`~al5d_fw.board.Board` (virtual time: it runs the board,
never sleeps) and :class:`~al5d_fw.host.client.Client` (wall clock: it reads the port) the
same helpers:

- :meth:`~Expecting.wait_for_reply`: the next message of an ID;
- :meth:`~Expecting.expect_logger`: the next LOGGER whose text contains a text;
- :meth:`~Expecting.expect_no_logger`: no LOGGER during a time;
- :meth:`~Expecting.expect_matches`: the next messages, one pattern each, in order;
- :meth:`~Expecting.expect_idle`: the board idle (a client: the line quiet);
- :meth:`~Expecting.mark`: forget what came so far.

Each looks at the messages received after the *cursor*: those the previous expectation did
not consume (:meth:`~Expecting.mark` moves it to now). A helper that finds what it waits
for moves the cursor past it; one that fails raises :class:`ExpectationError` (an
AssertionError, so pytest shows its message) saying what was awaited, for how long, and what
came instead. ``within`` is CPU cycles of virtual time (``ms(500)``); a client waits as long
on the wall clock (a board behind ``serve`` at speed 1 runs in real time).

A pattern (:data:`Pattern`) is a MessageId (any message of that ID), a typed message (equal
to it) or a text matched with shell wildcards against the message's line
(:func:`~al5d_fw.protocol.describe`: ``"ANGLES q0=0 *"``, ``'LOGGER "out of reach*"'``).
"""

from __future__ import annotations

import difflib
from abc import ABC, abstractmethod
from collections.abc import Callable, Collection, Sequence
from fnmatch import fnmatchcase

from al5d_fw.errors import Al5dError
from al5d_fw.health import HealthReport
from al5d_fw.health.limits import format_ms
from al5d_fw.mcu.clocking import CYCLES_PER_MS
from al5d_fw.protocol import Decoded, Logger, Message, MessageId, Rejection, describe

DEFAULT_WITHIN = 1000 * CYCLES_PER_MS
"""How long a helper waits unless told (1 s of virtual time), CPU cycles."""

Pattern = MessageId | Message | str
"""What one expected message looks like (module docstring)."""

Predicate = Callable[[Decoded], bool]


class ExpectationError(Al5dError, AssertionError):
    """An expectation on a board or a client did not hold; the message says what was
    awaited and what came."""


def pattern_text(pattern: Pattern) -> str:
    """The pattern as a line: a text itself, an ID as ``NAME*``, a message as its line."""
    if isinstance(pattern, str):
        return pattern
    if isinstance(pattern, MessageId):
        return f"{pattern.name}*"
    return describe(pattern)


def matches(pattern: Pattern, message: Decoded) -> bool:
    """Whether ``message`` is of ``pattern`` (module docstring)."""
    if isinstance(pattern, str):
        return fnmatchcase(describe(message), pattern)
    if isinstance(pattern, MessageId):
        return not isinstance(message, Rejection) and message.id is pattern
    return message == pattern


def _check_pattern(pattern: object) -> Pattern:
    if isinstance(pattern, MessageId | str | Message):
        return pattern
    raise TypeError(
        f"a pattern is a MessageId, a typed message or a text, not {type(pattern).__name__}"
    )


def _check_within(within: int) -> int:
    if isinstance(within, bool) or not isinstance(within, int) or within < 0:
        raise ValueError(f"within must be CPU cycles >= 0 (e.g. ms(500)), not {within!r}")
    return within


def _listing(title: str, messages: Sequence[Decoded]) -> list[str]:
    if not messages:
        return [f"{title}: nothing"]
    return [f"{title} ({len(messages)}):", *(f"  {describe(m)}" for m in messages)]


def match_diff(patterns: Sequence[Pattern], received: Sequence[Decoded]) -> list[str]:
    """A unified diff of the expected lines against the received ones; where a message
    matches its pattern the received line stands on both sides, so only misfits show."""
    lines = [describe(message) for message in received]
    expected = [
        lines[index]
        if index < len(received) and matches(pattern, received[index])
        else pattern_text(pattern)
        for index, pattern in enumerate(patterns)
    ]
    context = max(len(expected), len(lines))
    return list(
        difflib.unified_diff(expected, lines, "expected", "received", n=context, lineterm="")
    )


def check_health(report: HealthReport, where: str, allow: Collection[str] = ()) -> HealthReport:
    """``report`` if no monitor but those in ``allow`` crossed a limit, else
    ExpectationError (``where: N health limit(s) crossed``, each, then the whole report)."""
    __tracebackhide__ = True  # pytest shows the test's line, not this one
    crossed = [crossing for crossing in report.crossings if crossing.monitor not in allow]
    if not crossed:
        return report
    lines = [
        f"{where}: {len(crossed)} health limit(s) crossed:",
        *(f"  {crossing.line()}" for crossing in crossed),
        *report.lines(),
    ]
    raise ExpectationError("\n".join(lines))


class Expecting(ABC):
    """The expectation helpers over a stream of received messages (module docstring)."""

    _expect_cursor = 0

    @abstractmethod
    def _expect_count(self) -> int:
        """Messages received since the start (the absolute position after the last)."""

    @abstractmethod
    def _expect_since(self, position: int) -> tuple[int, list[Decoded]]:
        """The messages from absolute ``position`` on, and the position of the first: the
        oldest kept, if ``position`` was dropped."""

    @abstractmethod
    def _expect_wait(self, condition: Callable[[], bool], within: int) -> bool:
        """Wait up to ``within`` cycles for ``condition()``; whether it came true."""

    @abstractmethod
    def _expect_quiet(self, within: int) -> list[str]:
        """Wait up to ``within`` cycles for the other side to go idle; what keeps it busy
        (empty: it is idle)."""

    @abstractmethod
    def _expect_where(self) -> str:
        """Who and when, for a failure (``board at 40.000 ms``)."""

    def mark(self) -> int:
        """Forget what came so far: expectations look only at what comes from now on.
        Returns the new cursor (messages received since the start)."""
        self._expect_cursor = self._expect_count()
        return self._expect_cursor

    def _fail(self, lines: Sequence[str]) -> ExpectationError:
        return ExpectationError("\n".join((f"{self._expect_where()}: {lines[0]}", *lines[1:])))

    def _await(self, predicate: Predicate, awaited: str, within: int) -> Decoded:
        """The first message after the cursor of ``predicate``, waiting up to ``within``;
        the cursor moves past it."""
        __tracebackhide__ = True  # pytest shows the test's line, not this one
        within = _check_within(within)
        start = self._expect_cursor
        found: list[tuple[int, Decoded]] = []
        scanned = start

        def came() -> bool:
            nonlocal scanned
            first, messages = self._expect_since(scanned)
            for position, message in enumerate(messages, first):
                if predicate(message):
                    found.append((position, message))
                    return True
            scanned = first + len(messages)
            return False

        if not self._expect_wait(came, within):
            shown = self._expect_since(start)[1]
            raise self._fail(
                [f"no {awaited} within {format_ms(within)}", *_listing("received instead", shown)]
            )
        position, message = found[0]
        self._expect_cursor = position + 1
        return message

    def wait_for_reply(self, message_id: MessageId, within: int = DEFAULT_WITHIN) -> Message:
        """The next message of ``message_id`` (within ``within`` cycles); the ones before it
        are passed over."""
        __tracebackhide__ = True  # pytest shows the test's line, not this one
        if not isinstance(message_id, MessageId):
            raise TypeError(f"message_id must be a MessageId, not {type(message_id).__name__}")
        reply = self._await(lambda m: matches(message_id, m), message_id.name, within)
        assert not isinstance(reply, Rejection)
        return reply

    def expect_logger(self, text: str, within: int = DEFAULT_WITHIN) -> Logger:
        """The next LOGGER whose text contains ``text`` (within ``within`` cycles)."""
        __tracebackhide__ = True  # pytest shows the test's line, not this one
        if not isinstance(text, str):
            raise TypeError(f"text must be a str, not {type(text).__name__}")
        awaited = f"LOGGER containing {text!r}"
        reply = self._await(lambda m: isinstance(m, Logger) and text in m.text, awaited, within)
        assert isinstance(reply, Logger)
        return reply

    def expect_no_logger(self, within: int = DEFAULT_WITHIN) -> None:
        """No LOGGER comes during ``within`` cycles (from the cursor on); the cursor moves to
        the end of that time."""
        __tracebackhide__ = True  # pytest shows the test's line, not this one
        within = _check_within(within)
        start = self._expect_cursor
        self._expect_wait(lambda: False, within)
        received = self._expect_since(start)[1]
        loggers = [message for message in received if isinstance(message, Logger)]
        if loggers:
            raise self._fail(
                [f"LOGGER within {format_ms(within)}, none expected", *_listing("LOGGER", loggers)]
            )
        self.mark()

    def expect_matches(self, *patterns: Pattern, within: int = DEFAULT_WITHIN) -> list[Decoded]:
        """The next ``len(patterns)`` messages match the patterns in order (waiting up to
        ``within`` cycles for that many to come); the cursor moves past them. A failure
        shows the unified diff of expected against received lines."""
        __tracebackhide__ = True  # pytest shows the test's line, not this one
        checked = [_check_pattern(pattern) for pattern in patterns]
        if not checked:
            raise ValueError("expect_matches needs at least one pattern")
        within = _check_within(within)
        start = self._expect_cursor
        wanted = start + len(checked)
        self._expect_wait(lambda: self._expect_count() >= wanted, within)
        first, since = self._expect_since(start)
        received = since[: len(checked)]
        complete = first == start and len(received) == len(checked)
        if complete and all(map(matches, checked, received)):
            self._expect_cursor = wanted
            return received
        got = f"{len(received)} came" if len(received) < len(checked) else "they differ"
        if first != start:
            got = f"{first - start} of them are no longer kept"
        head = f"expected {len(checked)} messages within {format_ms(within)}: {got}"
        raise self._fail([head, *match_diff(checked, received)])

    def expect_idle(self, within: int = DEFAULT_WITHIN) -> None:
        """Idle within ``within`` cycles: a board with nothing left to do but its periodic
        tasks (:meth:`~al5d_fw.board.Board.idle`), a client's line quiet. The cursor stays."""
        __tracebackhide__ = True  # pytest shows the test's line, not this one
        busy = self._expect_quiet(_check_within(within))
        if busy:
            raise self._fail([f"not idle within {format_ms(within)}:", *(f"  {b}" for b in busy)])
