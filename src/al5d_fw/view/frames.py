"""``al5d-fw view TRACE``: a recorded trace as frames for the player page.

The trace is streamed once through a :class:`~al5d_fw.view.model.ViewModel` (with the task
states of a verbose trace) and sampled on a grid of :data:`FRAME_CYCLES` (one PWM period,
20 ms of virtual time): the frame at grid cycle g is the state after every event at or before
g. A frame is kept only where something the page shows changed since the one before, so an
idle stretch costs nothing; the page shows at time t the last frame at or before t and asks
for frames by window (:meth:`TraceFrames.window`), so a long trace is never one response.
Every packet is kept with its frame (the newest :data:`~al5d_fw.view.model.PACKETS_KEPT`).

A malformed event of a kind the view reads is a
:class:`~al5d_fw.trace.TraceFormatError` naming its line, as the reader's own errors are.
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass, field
from pathlib import Path

from al5d_fw.mcu.clocking import CCLK_HZ
from al5d_fw.trace import TraceFormatError, TraceHeader, TraceReader
from al5d_fw.trace.format import FIRST_EVENT_LINE
from al5d_fw.view.model import PacketRow, ViewModel, ViewState

FRAME_CYCLES = 2_000_000
"""The frame grid: one PWM period (MR0 = 500 000 counts, 20 ms), cycles."""
MAX_WINDOW_CYCLES = 20 * CCLK_HZ
"""The longest window one request gets: 20 s of virtual time, cycles."""


@dataclass
class TraceFrames:
    """The frames of the trace ``path``: ``states`` at ``cycles`` (ascending), the grid from
    ``start`` to ``end`` (cycles, multiples of ``frame_cycles``)."""

    path: Path
    header: TraceHeader
    frame_cycles: int
    start: int = 0
    end: int = 0
    cycles: list[int] = field(default_factory=list)
    states: list[ViewState] = field(default_factory=list)

    def at(self, cycle: int) -> ViewState | None:
        """The frame the page shows at ``cycle``: the last one at or before it."""
        index = bisect.bisect_right(self.cycles, cycle) - 1
        return self.states[index] if index >= 0 else None

    def window(self, start: int, stop: int) -> tuple[list[ViewState], list[PacketRow]]:
        """The frames that cover ``start`` .. ``stop`` (cycles; at most
        :data:`MAX_WINDOW_CYCLES`): the one shown at ``start``, then those after it before
        ``stop``; and every packet they carry, in order."""
        stop = min(stop, start + MAX_WINDOW_CYCLES)
        first = max(0, bisect.bisect_right(self.cycles, start) - 1)
        last = bisect.bisect_left(self.cycles, stop)
        states = self.states[first : max(first + 1, last)] if self.states else []
        packets = {row.seq: row for state in states for row in state.packets}
        return states, [packets[seq] for seq in sorted(packets)]


def read_frames(path: Path | str, frame_cycles: int = FRAME_CYCLES) -> TraceFrames:
    """Stream the trace at ``path`` into frames. TraceFormatError for a bad trace (the
    reader's, or a malformed field of an event the view reads), OSError for the file."""
    with TraceReader(path) as reader:
        frames = TraceFrames(reader.path, reader.header, frame_cycles)
        model = ViewModel(tasks=reader.header.verbose)
        grid: int | None = None
        shown = -1
        line = FIRST_EVENT_LINE - 1
        for line, event in enumerate(reader, FIRST_EVENT_LINE):
            if grid is None:
                grid = frames.start = event.cycle // frame_cycles * frame_cycles
            if event.cycle > grid:
                shown = _keep(frames, model, grid, shown)
                grid = -(-event.cycle // frame_cycles) * frame_cycles
            try:
                model.feed(event)
            except ValueError as error:
                raise TraceFormatError(reader.path, line, str(error)) from None
        if grid is None:
            raise TraceFormatError(reader.path, line + 1, "no events (nothing to show)")
        _keep(frames, model, grid, shown)
        frames.end = grid
    return frames


def _keep(frames: TraceFrames, model: ViewModel, cycle: int, shown: int) -> int:
    """A frame at ``cycle`` if the model changed since version ``shown``; its version."""
    if model.version != shown:
        frames.cycles.append(cycle)
        frames.states.append(model.state(cycle))
    return model.version
