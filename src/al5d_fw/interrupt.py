"""SIGTERM and SIGHUP stop a command as Ctrl-C does.

While :func:`stop_signals` is active (``al5d-fw`` holds it around every command), SIGTERM
and SIGHUP raise :class:`Terminated` in the main thread. It is a KeyboardInterrupt, so what
Ctrl-C does happens: an output being written is removed (:mod:`al5d_fw.output_file`), the
old file left as it was; ``serve`` shuts down and writes its outputs whole. The exit status
is 128 + the signal's number (:func:`exit_status`): 130 for SIGINT, 143 for SIGTERM, 129 for
SIGHUP.

- A signal its parent set to be ignored (``nohup``) stays ignored, and a handler someone else
  installed stays installed.
- Only the first SIGTERM or SIGHUP raises; later ones are ignored, so that the cleanup runs to
  its end (SIGKILL still ends the process at once).
- :func:`deferred` holds them back over a stretch that must not be cut (serve's start: the
  endpoints and the trace come up together); one that came meanwhile is raised at its end.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator
from types import FrameType

STOP_SIGNALS = ("SIGTERM", "SIGHUP")
"""The signals turned into :class:`Terminated` (those the platform has)."""


class Terminated(KeyboardInterrupt):
    """A stop signal (SIGTERM, SIGHUP) arrived; ``signum`` is its number."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum

    @property
    def name(self) -> str:
        """``SIGTERM``, ``SIGHUP``."""
        try:
            return signal.Signals(self.signum).name
        except ValueError:
            return f"signal {self.signum}"

    def __str__(self) -> str:
        return self.name


def exit_status(interrupt: KeyboardInterrupt) -> int:
    """The exit status after ``interrupt``: 128 + its signal (130 for Ctrl-C, 143 SIGTERM,
    129 SIGHUP)."""
    return 128 + (interrupt.signum if isinstance(interrupt, Terminated) else signal.SIGINT)


class _State:
    """The installed handler's state: the first signal, whether it was raised, deferral."""

    def __init__(self) -> None:
        self.signum: int | None = None
        self.raised = False
        self.deferring = 0

    def handle(self, signum: int, frame: FrameType | None) -> None:
        if self.signum is not None:
            return  # only the first one stops; the cleanup it started goes on
        self.signum = signum
        if not self.deferring:
            self.raise_pending()

    def raise_pending(self) -> None:
        if self.signum is not None and not self.raised:
            self.raised = True
            raise Terminated(self.signum)


_active: _State | None = None


@contextlib.contextmanager
def stop_signals() -> Iterator[None]:
    """SIGTERM and SIGHUP raise :class:`Terminated` meanwhile (in the main thread, for the
    signals left at their default action). Nested: the outer one holds."""
    global _active
    if _active is not None or threading.current_thread() is not threading.main_thread():
        yield
        return
    state = _State()
    previous = {}
    for name in STOP_SIGNALS:
        number = getattr(signal, name, None)
        if number is not None and signal.getsignal(number) is signal.SIG_DFL:
            previous[number] = signal.signal(number, state.handle)
    _active = state
    try:
        yield
    finally:
        for number, handler in previous.items():
            signal.signal(number, handler)
        _active = None


@contextlib.contextmanager
def deferred() -> Iterator[None]:
    """A stop signal meanwhile is raised only at the end (as :class:`Terminated`)."""
    state = _active
    if state is None:
        yield
        return
    state.deferring += 1
    try:
        yield
    finally:
        state.deferring -= 1
    if not state.deferring:
        state.raise_pending()
