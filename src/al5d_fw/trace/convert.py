"""What the trace converters share (``vcd``, ``plot``, ``perfetto``): the output check and
the progress bar over the events read."""

from __future__ import annotations

import errno
import os
import sys
from collections.abc import Iterable, Iterator
from pathlib import Path

from al5d_fw.trace.events import TraceEvent

PROGRESS_EVERY = 4096
"""Events between two progress bar updates."""


def check_output(source: Path, out: Path) -> None:
    """OSError naming ``out`` when it cannot be written from ``source``: a directory,
    ``source`` itself, or in a directory that does not exist."""
    if out.is_dir():
        raise IsADirectoryError(errno.EISDIR, "is a directory", str(out))
    if out.exists() and source.exists() and os.path.samefile(source, out):
        raise OSError(errno.EEXIST, "is the trace itself: give another output file", str(out))
    if not out.parent.is_dir():
        raise FileNotFoundError(errno.ENOENT, "no such directory for the output", str(out))


def progress(events: Iterable[TraceEvent], enabled: bool, desc: str) -> Iterable[TraceEvent]:
    """``events``, counted on a tqdm bar ``desc`` on stderr when ``enabled`` (tqdm is
    imported only then)."""
    return _counted(events, desc) if enabled else events


def _counted(events: Iterable[TraceEvent], desc: str) -> Iterator[TraceEvent]:
    from tqdm import tqdm

    with tqdm(desc=desc, unit=" events", unit_scale=True, file=sys.stderr) as bar:
        pending = 0
        for event in events:
            yield event
            pending += 1
            if pending == PROGRESS_EVERY:
                bar.update(pending)
                pending = 0
        bar.update(pending)
