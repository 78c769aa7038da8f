"""A .pftrace read back with the perfetto package's protos (trace_processor needs a download):
its tracks, the slices, instants and counter values on each, by track name."""

from __future__ import annotations

import bisect
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

from perfetto.protos.perfetto.trace.perfetto_trace_pb2 import DebugAnnotation, Trace, TrackEvent

Args = dict[str, int | str]


@dataclass(frozen=True)
class Track:
    """A track descriptor: uuid, parent, name (a thread's name for a thread), tid (threads)
    or pid (the process), and whether it is a counter."""

    uuid: int
    parent: int
    name: str
    tid: int | None
    pid: int | None
    counter: bool
    unit: str


@dataclass(frozen=True)
class Slice:
    """A slice: begin and end (ns), name, arguments (those of its begin and end events)."""

    begin: int
    end: int
    name: str
    args: Args


@dataclass(frozen=True)
class Instant:
    """An instant: time (ns), name, arguments."""

    ts: int
    name: str
    args: Args


@dataclass
class Timeline:
    """What a .pftrace holds, by track name; ``packets``: how many."""

    tracks: dict[str, Track] = field(default_factory=dict)
    slices: dict[str, list[Slice]] = field(default_factory=lambda: defaultdict(list))
    instants: dict[str, list[Instant]] = field(default_factory=lambda: defaultdict(list))
    counters: dict[str, list[tuple[int, int]]] = field(default_factory=lambda: defaultdict(list))
    packets: int = 0

    def value_at(self, counter: str, ts: int) -> int | None:
        """The counter's value at ``ts`` (ns): its last value at or before it."""
        points = self.counters[counter]
        index = bisect.bisect_right([time for time, _ in points], ts)
        return points[index - 1][1] if index else None


def _args(annotations: list[DebugAnnotation]) -> Args:
    args: Args = {}
    for annotation in annotations:
        kind = annotation.WhichOneof("value")
        assert kind in ("int_value", "string_value"), kind
        args[annotation.name] = getattr(annotation, kind)
    return args


def read_pftrace(path: Path) -> Timeline:
    """Read ``path`` (concatenated Trace messages are one Trace); checks on the way that
    every packet is on sequence 1, every event's track was described before it, and slices
    on a track nest (begin and end in order, zero-length ones included)."""
    trace = Trace.FromString(path.read_bytes())
    timeline = Timeline()
    by_uuid: dict[int, Track] = {}
    open_slices: dict[int, list[tuple[int, str, Args]]] = defaultdict(list)
    for packet in trace.packet:
        timeline.packets += 1
        assert packet.trusted_packet_sequence_id == 1
        if packet.HasField("track_descriptor"):
            descriptor = packet.track_descriptor
            thread = descriptor.thread if descriptor.HasField("thread") else None
            process = descriptor.process if descriptor.HasField("process") else None
            name = (
                thread.thread_name
                if thread
                else (process.process_name if process else descriptor.name)
            )
            counter = descriptor.HasField("counter")
            unit = ""
            if counter:
                unit = descriptor.counter.unit_name or descriptor.counter.Unit.Name(
                    descriptor.counter.unit
                )
            track = Track(
                descriptor.uuid,
                descriptor.parent_uuid,
                name,
                thread.tid if thread else None,
                process.pid if process else None,
                counter,
                unit,
            )
            assert descriptor.uuid not in by_uuid and name not in timeline.tracks, name
            by_uuid[descriptor.uuid] = timeline.tracks[name] = track
            continue
        event = packet.track_event
        track = by_uuid[event.track_uuid]
        ts = packet.timestamp
        if event.type == TrackEvent.TYPE_SLICE_BEGIN:
            open_slices[track.uuid].append((ts, event.name, _args(list(event.debug_annotations))))
        elif event.type == TrackEvent.TYPE_SLICE_END:
            begin, name, args = open_slices[track.uuid].pop()
            assert begin <= ts
            args = {**args, **_args(list(event.debug_annotations))}
            timeline.slices[track.name].append(Slice(begin, ts, name, args))
        elif event.type == TrackEvent.TYPE_INSTANT:
            args = _args(list(event.debug_annotations))
            timeline.instants[track.name].append(Instant(ts, event.name, args))
        else:
            assert event.type == TrackEvent.TYPE_COUNTER and track.counter
            timeline.counters[track.name].append((ts, event.counter_value))
    assert not any(open_slices.values()), "slices left open"
    return timeline
