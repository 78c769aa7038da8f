"""The board's one clock: virtual time in integer CPU cycles, and the one loop that moves it.

As SimPy's ``Environment``: a priority queue of events and :meth:`Clock.run`, the loop that
pops them. Nothing else moves time: ``now`` is read-only outside the loop (inside it, the
processor may end a computation no event can preempt at once, as the loop would:
:meth:`Clock.compute_undisturbed`). The kernel and the peripherals schedule events and
handle them; the kernel, as the board's :class:`Processor`, also runs task code between
events.

The one rule for events at the target cycle: ``run(until)`` runs every event due *before*
``until``; events at ``until`` itself are still pending when it returns, and ``now`` is then
``until``. Events at the same cycle run in (rank,
sequence) order: a lower rank first, then scheduling order. Ranks keep simultaneous hardware
events in their natural order (SysTick before an interrupt another peripheral raised at the
same instant). An event whose cycle has passed (held back while the processor masked
interrupts) runs late, at ``now``.

Nothing reads the wall clock.
"""

from __future__ import annotations

import heapq
import warnings
from collections.abc import Callable
from typing import Protocol

Action = Callable[[], None]


class Event:
    """One scheduled action: ``action`` runs when the clock reaches ``cycle``."""

    __slots__ = ("action", "cancelled", "cycle", "rank", "sequence")

    def __init__(self, cycle: int, rank: int, sequence: int, action: Action) -> None:
        self.cycle = cycle
        self.rank = rank
        self.sequence = sequence
        self.action = action
        self.cancelled = False

    def __repr__(self) -> str:
        return f"Event(cycle={self.cycle}, rank={self.rank}, sequence={self.sequence})"


class Processor(Protocol):
    """The one CPU the clock runs between events (the kernel's running task).

    Its code runs in zero virtual time until it computes (until the cycle its computation
    ends) or waits for the next event."""

    def resume(self, now: int) -> int | None:
        """Run the code whose time has come, until it computes or waits again: the cycle its
        computation then ends, or None while it waits."""

    def masked(self) -> bool:
        """Interrupts are held back: no event runs before the computation ends (asked only
        while the code computes: code that waits for an event cannot mask it)."""

    def take(self, event: Event, now: int, end: int | None) -> bool:
        """Run ``event``'s action at ``now``, the code preempted (its computation was due
        at ``end``); whether the code has something to do after it (False: its computation
        still ends at ``end``, or it still waits)."""

    def elapse(self, now: int, end: int) -> None:
        """Time moved to ``now`` while computing: ``end - now`` cycles are left."""


_Entry = tuple[int, int, int, Event]


class Clock:
    """Virtual time (``now``, CPU cycles), the queue of pending events and the loop."""

    def __init__(self) -> None:
        self._now = 0
        self._horizon = 0
        self._queue: list[_Entry] = []
        self._sequence = 0
        self._processor: Processor | None = None
        self.handled = 0
        """Events run so far (a diagnostic count)."""

    @property
    def now(self) -> int:
        """Virtual time, CPU cycles."""
        return self._now

    @property
    def horizon(self) -> int:
        """The ``until`` of the running (or last) :meth:`run`: no event at or after it runs
        in that call (a handler batching work ahead must stop before it)."""
        return self._horizon

    def attach(self, processor: Processor | None) -> None:
        """Run ``processor``'s code between events (None: events only)."""
        self._processor = processor

    # ------------------------------------------------------------ scheduling

    def schedule(self, cycle: int, action: Action, rank: int = 1) -> Event:
        """Queue ``action`` at ``cycle`` (not before now); returns the event (to cancel it)."""
        if cycle < self._now:
            raise ValueError(f"cannot schedule at cycle {cycle}, the clock is at {self._now}")
        sequence = self._sequence
        self._sequence = sequence + 1
        event = Event(cycle, rank, sequence, action)
        heapq.heappush(self._queue, (cycle, rank, sequence, event))
        return event

    def reschedule(self, event: Event, cycle: int) -> None:
        """Queue an event that has run (or was never queued) again, at ``cycle``."""
        if cycle < self._now:
            raise ValueError(f"cannot schedule at cycle {cycle}, the clock is at {self._now}")
        sequence = self._sequence
        self._sequence = sequence + 1
        event.cycle = cycle
        event.sequence = sequence
        event.cancelled = False
        heapq.heappush(self._queue, (cycle, event.rank, sequence, event))

    @staticmethod
    def cancel(event: Event) -> None:
        """Forget a scheduled event (it is skipped when its cycle comes)."""
        event.cancelled = True

    # ------------------------------------------------------------ queries

    def peek(self) -> Event | None:
        """The next pending event, or None when the queue is empty."""
        queue = self._queue
        while queue and queue[0][3].cancelled:
            heapq.heappop(queue)
        return queue[0][3] if queue else None

    def next_except(self, skipped: Event) -> Event | None:
        """The next pending event other than ``skipped``, or None."""
        first = self.peek()
        if first is not skipped:
            return first
        later = [entry for entry in self._queue[1:] if not entry[3].cancelled]
        return min(later)[3] if later else None

    def peek_second(self) -> Event | None:
        """Deprecated: :meth:`next_except` (``next_except(peek())``)."""
        warnings.warn(
            "Clock.peek_second() is deprecated: use Clock.next_except(event)",
            DeprecationWarning,
            stacklevel=2,
        )
        first = self.peek()
        return None if first is None else self.next_except(first)

    # ------------------------------------------------------------ the loop

    def _pop_due(self, last: int) -> Event | None:
        """The next event due by ``last`` (inclusive), removed; ``now`` moves to its cycle
        (an overdue event runs at now)."""
        queue = self._queue
        while queue and queue[0][3].cancelled:
            heapq.heappop(queue)
        if not queue or queue[0][0] > last:
            return None
        event = heapq.heappop(queue)[3]
        if event.cycle > self._now:
            self._now = event.cycle
        return event

    def pop_simultaneous(self, max_rank: int) -> Event | None:
        """The next event due at ``now`` itself with a rank up to ``max_rank``, removed, or
        None (a handler that takes that instant's other events in, as tail-chaining does)."""
        queue = self._queue
        while queue and queue[0][3].cancelled:
            heapq.heappop(queue)
        if not queue or queue[0][0] != self._now or queue[0][1] > max_rank:
            return None
        return heapq.heappop(queue)[3]

    def run(self, until: int) -> None:
        """Run every event due before ``until`` in order, and the processor's code between
        them; then ``now`` is ``until`` (events at ``until`` itself stay pending).

        After an event the processor's code resumes only when :meth:`Processor.take` says
        it has something to do (otherwise its computation still ends where it did). A
        computation that ends at ``end`` lets the events due at ``end`` run first, then
        resumes. A call starts with the processor's code, so a computation that ended
        exactly at the last call's ``until`` resumes *before* the events due then: where
        calls end matters in that one case (the scenario runner's and the board's waits
        end their calls where 1 ms steps would)."""
        if until < self._now:
            raise ValueError(f"cannot run until cycle {until}, the clock is at {self._now}")
        self._horizon = until
        processor = self._processor
        if processor is None:
            while (event := self._pop_due(until - 1)) is not None:
                self.handled += 1
                event.action()
            self._now = until
            return
        resume_code = processor.resume
        masked = processor.masked
        take = processor.take
        queue = self._queue
        heappop = heapq.heappop
        handled = 0
        resume = True
        end: int | None = None
        try:
            while True:
                if resume:
                    end = resume_code(self._now)
                last = until - 1 if end is None or end >= until else end
                while queue and queue[0][3].cancelled:
                    heappop(queue)
                if queue and queue[0][0] <= last and (end is None or not masked()):
                    event = heappop(queue)[3]
                    if event.cycle > self._now:
                        self._now = event.cycle
                    handled += 1
                    resume = take(event, self._now, end)
                elif end is not None and end < until:
                    self._now = end
                    processor.elapse(end, end)
                    resume = True
                else:
                    self._now = until
                    if end is not None:
                        processor.elapse(until, end)
                    return
        finally:
            self.handled += handled

    def compute_undisturbed(self, cycles: int) -> bool:
        """The processor, run by :meth:`run`, computes ``cycles`` > 0 from now: when no
        event is due by the computation's end and it ends before the horizon, nothing can
        preempt it. ``now`` then moves to its end at once, as the loop would have moved it
        (True); otherwise (False, and outside :meth:`run`, where ``now`` is the horizon)
        the loop runs the computation."""
        end = self._now + cycles
        if cycles <= 0 or end >= self._horizon:
            return False
        queue = self._queue
        while queue and queue[0][3].cancelled:
            heapq.heappop(queue)
        if queue and queue[0][0] <= end:
            return False
        self._now = end
        return True
