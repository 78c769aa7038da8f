"""The hand-over from the board thread to the web server's event loop.

The board thread calls :meth:`Hub.publish` with an immutable
:class:`~al5d_fw.view.model.ViewState`; the web thread's event streams wait in
:meth:`Hub.next` for a newer one. Only the latest state is kept: a slow page skips states,
it never makes the board thread wait or memory grow. The lock guards the latest state; the
loop is woken with ``call_soon_threadsafe``.
"""

from __future__ import annotations

import asyncio
import contextlib
import threading

from al5d_fw.view.model import ViewState

Published = tuple[int, ViewState]
"""A state and its sequence number (1, 2, ...)."""


class Hub:
    """The newest published state, for any number of waiting streams."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._latest: Published | None = None
        self._closed = False
        self._loop: asyncio.AbstractEventLoop | None = None
        self._changed: asyncio.Event | None = None
        self.published = 0
        """States published so far."""

    def publish(self, state: ViewState) -> None:
        """A new state (any thread; never blocks on the web side)."""
        with self._lock:
            self.published += 1
            self._latest = (self.published, state)
            loop = self._loop
        self._wake(loop)

    def latest(self) -> Published | None:
        """The newest state, or None before the first."""
        with self._lock:
            return self._latest

    def bind(self, loop: asyncio.AbstractEventLoop) -> None:
        """Called in the web thread, on its running loop, before serving."""
        self._changed = asyncio.Event()
        with self._lock:
            self._loop = loop

    def close(self) -> None:
        """No more states: every waiting stream gets None (any thread)."""
        with self._lock:
            self._closed = True
            loop = self._loop
        self._wake(loop)

    def _wake(self, loop: asyncio.AbstractEventLoop | None) -> None:
        if loop is None:
            return
        with contextlib.suppress(RuntimeError):  # a closed loop: nobody waits any more
            loop.call_soon_threadsafe(self._notify)

    def _notify(self) -> None:
        """On the loop: wake every stream waiting on the current event, arm a new one."""
        changed, self._changed = self._changed, asyncio.Event()
        if changed is not None:
            changed.set()

    async def next(self, after: int) -> Published | None:
        """The newest state once its number is above ``after``; None once closed (on the
        loop given to :meth:`bind`)."""
        while True:
            with self._lock:
                latest, closed = self._latest, self._closed
            if closed:
                return None
            if latest is not None and latest[0] > after:
                return latest
            changed = self._changed
            assert changed is not None, "Hub.bind was not called"
            await changed.wait()
