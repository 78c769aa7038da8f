"""Trace -> Perfetto trace (protobuf ``.pftrace``): an RTOS timeline for ui.perfetto.dev.

docs/viewing.md describes the tracks and the rules that derive them. Every track belongs to
one process, ``AL5D board`` (pid 1):

- a thread track per RTOS task (tid = its task number from ``k.create``), with back-to-back
  slices of its states: ``Running``, ``Ready``, ``Blocked on <object>`` (``, timeout`` when
  it has one), ``Blocked (delay)``, ``Suspended``; a ``Deleted`` instant ends it. Kernel calls
  (``k.op``) and priority inheritance are instants inside them;
- slice tracks: one per interrupt handler (``UART3 IRQ``), the timer service's callbacks
  (``Tmr Svc callbacks``), each mutex's holder (``xMutex held by``);
- instant tracks: ``SysTick`` (ticks that asked for a context switch), ``Kernel``,
  ``UART RX`` / ``UART TX`` (bytes), ``Packets rx`` / ``Packets tx`` (decoded messages, their
  fields as arguments), ``Host``, ``Board`` (resets), ``Health``, ``PWM counter``;
- counter tracks: each queue's depth, each mutex's holder (task number, 0 free), free heap
  (bytes), ``MR0`` .. ``MR6`` (PWM counts), the PWM output enable mask, the LED.

Time: trace cycle ``c`` (100 MHz) is Perfetto timestamp ``10 * c`` ns, exactly. Track uuids
count up from 1 in the order the tracks first appear: the same trace gives the same bytes.
The protos are the ``perfetto`` package's (the ``perfetto`` extra), imported only when a
conversion runs. Every packet is built by them, but each different one only once: its bytes
are reused with the timestamp's bytes in front (protobuf reads a message's fields in any
order), and the packets are written as the ``packet`` fields of one Trace message.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass
from operator import itemgetter
from pathlib import Path
from typing import TYPE_CHECKING, BinaryIO

from al5d_fw.errors import Al5dError
from al5d_fw.output_file import OutputFile
from al5d_fw.trace.convert import check_output
from al5d_fw.trace.convert import progress as progress_bar
from al5d_fw.trace.events import TraceEvent, field_integer
from al5d_fw.trace.format import FIRST_EVENT_LINE, TraceReader

if TYPE_CHECKING:
    from perfetto.protos.perfetto.trace.perfetto_trace_pb2 import TracePacket, TrackEvent

NS_PER_CYCLE = 10
"""Perfetto timestamps are ns; a CPU cycle at 100 MHz is 10 ns."""
PROCESS_NAME = "AL5D board"
PID = 1
"""The process every track belongs to; task tracks are its threads, tid = task number."""
SEQUENCE_ID = 1
"""The one trusted packet sequence of the file."""
ISR_TRACKS = {"Board._uart3_vector": "UART3 IRQ"}
"""Track names of the interrupt handlers (``k.isr name=``); any other is ``IRQ <name>``."""
RUNNING, READY, SUSPENDED, DELETED = "Running", "Ready", "Suspended", "Deleted"
QUEUE_SENDS = frozenset(
    {"xQueueSendToBack", "xQueueSendToFront", "xQueueSendToBackFromISR", "xQueueSendToFrontFromISR"}
)
"""Calls that add one item to a queue when they pass."""
QUEUE_RECEIVES = frozenset({"xQueueReceive", "xQueueReceiveFromISR"})
"""Calls that remove one item from a queue when they pass (xQueuePeek removes none)."""
QUEUE_OVERWRITE = "xQueueOverwrite"
"""Leaves a length-1 queue holding one item."""
NO_TASK = -1
"""The mutex holder's value when the taker is no task (``task=none``, start-up code)."""

_TASK_KINDS = frozenset({"task", "kernel_task"})
_INTEGER = re.compile(r"-?[0-9]{1,18}")
"""A field shown as an integer argument (18 digits always fit an int64)."""
_CHANNELS = frozenset(str(register) for register in range(7))
_BATCH = 4096
"""Events between two writes of the packets built."""
_LENGTH_DELIMITED = 2
"""The protobuf wire type of a message field."""
_FRAMES = 1 << 10
"""Packet sizes (bytes) whose framing is computed beforehand: all but long texts."""
_CACHE_SIZE = 1 << 15
"""Serialized events remembered for reuse (most repeat: the same slice, call or byte)."""
_DESCRIPTIONS = {
    "SysTick": "SysTick interrupts that asked for a context switch (k.tick)",
    "Kernel": "scheduler start, PendSV without a switch, kernel calls before the scheduler",
    "Tmr Svc callbacks": "timer callbacks run by the timer service task (k.timer .. k.timer_exit)",
    "UART RX": "bytes received on UART3, at the end of their stop bit",
    "UART TX": "bytes sent on UART3, at the end of their stop bit",
    "Packets rx": "packets from the host, decoded by the wire profile",
    "Packets tx": "packets from the board, decoded by the wire profile",
    "Host": "scenario and link actions",
    "Board": "board resets",
    "Health": "health monitors crossing their limits, at the crossing",
    "PWM counter": "PWM1 counter start, stop, reset, PWM mode on and off",
}


class PerfettoExportError(Al5dError, ValueError):
    """A trace that cannot be converted; the message names the file and the line."""


class PerfettoUnavailableError(Al5dError, RuntimeError):
    """The perfetto package (or protobuf) is not installed."""


@dataclass(frozen=True)
class PerfettoSummary:
    """What :func:`export_perfetto` wrote: events read, tracks (the process included),
    slices, instants and counter values, the tasks (in order of creation)."""

    events: int
    tracks: int
    slices: int
    instants: int
    counter_values: int
    tasks: tuple[str, ...]


@dataclass(frozen=True, slots=True)
class _Task:
    """A task's thread track and its tid (task number)."""

    track: int
    tid: int


Args = tuple[tuple[str, str], ...]
"""An event's arguments (debug annotations): (name, value text) pairs."""


def _varint(value: int) -> bytes:
    """``value`` (not negative) as a protobuf base-128 varint."""
    if value < 0x80:
        return bytes((value,))
    out = bytearray()
    while value > 0x7F:
        out.append(value & 0x7F | 0x80)
        value >>= 7
    out.append(value)
    return bytes(out)


def _fields(*names: str) -> Callable[[TraceEvent], tuple[str, ...]]:
    """A reader of fields by name: ``_fields("from", "to")(event)`` is ``(from, to)`` of
    ``event``, ValueError naming a missing one."""
    getter = itemgetter(*names)
    get: Callable[[dict[str, str]], tuple[str, ...]] = (
        getter if len(names) > 1 else lambda fields: (getter(fields),)
    )

    def read(event: TraceEvent) -> tuple[str, ...]:
        try:
            return get(dict(event.fields))
        except KeyError as missing:
            raise ValueError(f"{event.kind} event without field {missing.args[0]}") from None

    return read


_CREATE = _fields("kind", "name", "free_heap")
_NUMBER = _fields("number")
_RET = _fields("ret")
_TASK = _fields("task")
_SWITCH = _fields("from", "to")
_STATE = _fields("subject", "state", "on", "wake_tick")
_OP = _fields("task", "call", "object", "result")
_INHERIT = _fields("task", "holder", "base", "to")
_DISINHERIT = _fields("holder", "from", "to")
_NAME = _fields("name")
_ISR_EXIT = _fields("name", "yield")
_FREE_HEAP = _fields("free_heap")
_PWM = _fields("ch", "value")
_MASK = _fields("mask")
_PWM_COUNTER = _fields("action", "tc")
_LEVEL = _fields("level")
_RX = _fields("byte", "overrun")
_TX = _fields("byte")
_PACKET = _fields("dir", "name")
_ACTION = _fields("action")
_CAUSE = _fields("cause")
_HEALTH = _fields("monitor", "subject", "crossed", "limit", "what")


def _passed(result: str) -> bool:
    """A ``k.op`` result is pdPASS (1), alone or first of a tuple (``1,0xC0``)."""
    return result == "1" or result.startswith("1,")


def _blocked_name(on: str, wake_tick: str) -> str:
    """A Blocked slice's name from ``k.state on= wake_tick=``."""
    if on != "none":
        timeout = ", timeout" if wake_tick != "none" else ""
        return f"Blocked on {on.partition('.')[0]}{timeout}"
    return "Blocked (delay)" if wake_tick != "none" else "Blocked"


def _import_protos() -> None:
    """PerfettoUnavailableError unless the perfetto protos (and protobuf) can be imported."""
    try:
        from perfetto.protos.perfetto.trace import perfetto_trace_pb2  # noqa: F401
    except ImportError:
        raise PerfettoUnavailableError(
            "the perfetto package is not installed: install al5d-fw[perfetto]"
        ) from None


class _Timeline:
    """The tracks and their packets; feed events in order to :attr:`handlers`, write the
    packets built so far with :meth:`flush`, finish with :meth:`close`."""

    def __init__(self, stream: BinaryIO) -> None:
        from perfetto.protos.perfetto.trace.perfetto_trace_pb2 import (
            CounterDescriptor,
            Trace,
            TracePacket,
            TrackEvent,
        )

        self._stream = stream
        self._out: list[bytes] = []
        """The packets not written yet: framing, timestamp and body of each."""
        self._packet_tag = _varint(Trace.PACKET_FIELD_NUMBER << 3 | _LENGTH_DELIMITED)
        self._frames = [self._packet_tag + _varint(size) for size in range(_FRAMES)]
        """The tag and length that frame a packet of each size below _FRAMES bytes."""
        self._new_packet = TracePacket
        self._bodies: dict[tuple[object, ...], bytes] = {}
        """The serialized TracePacket (without timestamp) of each event written so far."""
        self._stamp_cycle = -1
        self._stamp = b""
        """The serialized timestamp of the last cycle written."""
        self._begin_type = TrackEvent.TYPE_SLICE_BEGIN
        self._end_type = TrackEvent.TYPE_SLICE_END
        self._instant_type = TrackEvent.TYPE_INSTANT
        self._counter_type = TrackEvent.TYPE_COUNTER
        self._bytes_unit = CounterDescriptor.UNIT_SIZE_BYTES
        self.tracks = 0
        self.slices = self.instants = self.counter_values = 0
        self.last_cycle = 0
        self._named: dict[str, int] = {}
        self._counters: dict[str, int] = {}
        self._open: dict[int, str] = {}
        """Track uuid -> the name of its open slice."""
        self._values: dict[int, int] = {}
        """Counter track uuid -> its last value."""
        self.tasks: dict[str, _Task] = {}
        self._queues: dict[str, int] = {}
        """Queue name -> its depth counter track."""
        self._mutexes: dict[str, tuple[int, int]] = {}
        """Mutex name -> (holder counter track, held slice track)."""
        self._isrs: list[int] = []
        """The tracks of the interrupt handlers running, innermost last."""
        self._scheduler_running = False
        packet = self._descriptor()
        process = packet.track_descriptor.process
        process.pid = PID
        process.process_name = PROCESS_NAME
        self._describe(packet)
        self.handlers: dict[str, Callable[[TraceEvent], None]] = {
            "k.switch": self._switch,
            "k.state": self._state,
            "k.op": self._op,
            "k.isr": self._isr,
            "k.isr_exit": self._isr_exit,
            "k.tick": self._tick,
            "k.timer": self._timer,
            "k.timer_exit": self._timer_exit,
            "k.heap": self._heap,
            "k.create": self._create,
            "k.start": self._start,
            "k.inherit": self._inherit,
            "k.disinherit": self._disinherit,
            "k.resched": self._resched,
            "pwm": self._pwm,
            "pwm_enable": self._pwm_enable,
            "pwm_counter": self._pwm_counter,
            "led": self._led,
            "rx": self._rx,
            "tx": self._tx,
            "packet": self._packet,
            "host": self._host,
            "reset": self._reset,
            "health": self._health,
        }
        """What each kind draws; other kinds (``k.deleted``: its ``k.state`` draws it) draw
        nothing."""

    # ------------------------------------------------------------ packets

    def flush(self) -> None:
        """Write the packets built so far (they are fields of one Trace message)."""
        if self._out:
            self._stream.write(b"".join(self._out))
            self._out.clear()

    def _put(self, cycle: int | None, body: bytes) -> None:
        """A TracePacket of serialized fields ``body`` and timestamp ``cycle`` (None: none):
        the protos' bytes of the timestamp, then ``body``, framed as a ``packet`` field of
        a Trace (a message's fields may come in any order and in pieces)."""
        if cycle is None:
            stamp = b""
        elif cycle == self._stamp_cycle:
            stamp = self._stamp
        else:
            self._stamp_cycle = cycle
            packet = self._new_packet(timestamp=cycle * NS_PER_CYCLE)
            stamp = self._stamp = packet.SerializeToString()
        size = len(stamp) + len(body)
        frames = self._frames
        frame = frames[size] if size < len(frames) else self._packet_tag + _varint(size)
        self._out += (frame, stamp, body)

    def _descriptor(self) -> TracePacket:
        """A new track's descriptor packet: its uuid set, and its parent unless it is the
        process (the first track); write it with :meth:`_describe`."""
        self.tracks += 1
        packet = self._new_packet(trusted_packet_sequence_id=SEQUENCE_ID)
        descriptor = packet.track_descriptor
        descriptor.uuid = self.tracks
        if self.tracks > 1:
            descriptor.parent_uuid = 1
        return packet

    def _describe(self, packet: TracePacket) -> int:
        """Write a track's descriptor packet; the track's uuid."""
        self._put(None, packet.SerializeToString())
        return packet.track_descriptor.uuid

    def _track(self, name: str) -> int:
        """The slice or instant track ``name``, made on first use."""
        track = self._named.get(name)
        if track is None:
            packet = self._descriptor()
            packet.track_descriptor.name = name
            description = _DESCRIPTIONS.get(name)
            if description is not None:
                packet.track_descriptor.description = description
            track = self._named[name] = self._describe(packet)
        return track

    def _counter(self, name: str, unit: str) -> int:
        """The counter track ``name`` (``unit``: its unit's name; bytes for the heap)."""
        track = self._counters.get(name)
        if track is None:
            packet = self._descriptor()
            descriptor = packet.track_descriptor
            descriptor.name = name
            if unit == "bytes":
                descriptor.counter.unit = self._bytes_unit
            else:
                descriptor.counter.unit_name = unit
            track = self._counters[name] = self._describe(packet)
        return track

    def _event(
        self,
        cycle: int,
        kind: TrackEvent.Type,
        track: int,
        name: str | None = None,
        value: int | None = None,
        args: Args = (),
    ) -> None:
        """A TrackEvent packet: ``kind`` on ``track`` at ``cycle``, with its ``name``,
        counter ``value`` and arguments ``args`` (integers, int64, as integers: the rest
        as text). Built by the protos once for each different event, then reused."""
        key = (kind, track, name, value, args)
        body = self._bodies.get(key)
        if body is None:
            packet = self._new_packet(trusted_packet_sequence_id=SEQUENCE_ID)
            event = packet.track_event
            event.type = kind
            event.track_uuid = track
            if name is not None:
                event.name = name
            if value is not None:
                event.counter_value = value
            for field, text in args:
                annotation = event.debug_annotations.add()
                annotation.name = field
                if _INTEGER.fullmatch(text):
                    annotation.int_value = int(text)
                else:
                    annotation.string_value = text
            body = packet.SerializeToString()
            if len(self._bodies) < _CACHE_SIZE:
                self._bodies[key] = body
        self._put(cycle, body)

    def _begin(self, cycle: int, track: int, name: str, args: Args = ()) -> None:
        """Slice ``name`` (arguments ``args``) begins on ``track`` at ``cycle``, ending the
        one open there; nothing if the open one is ``name`` already."""
        current = self._open.get(track)
        if current == name:
            return
        if current is not None:
            self._event(cycle, self._end_type, track)
        self._event(cycle, self._begin_type, track, name, args=args)
        self._open[track] = name
        self.slices += 1

    def _end(self, cycle: int, track: int, args: Args = ()) -> None:
        """End the slice open on ``track``, adding ``args`` to it (nothing if none is)."""
        if self._open.pop(track, None) is not None:
            self._event(cycle, self._end_type, track, args=args)

    def _instant(self, cycle: int, track: int, name: str, args: Args = ()) -> None:
        self._event(cycle, self._instant_type, track, name, args=args)
        self.instants += 1

    def _count(self, cycle: int, track: int, value: int) -> None:
        """Counter ``track`` takes ``value`` at ``cycle`` (written only when it changes)."""
        if self._values.get(track) != value:
            self._values[track] = value
            self._event(cycle, self._counter_type, track, value=value)
            self.counter_values += 1

    def close(self) -> None:
        """End every open slice at the last event's cycle and write what is left."""
        for track in list(self._open):
            self._end(self.last_cycle, track)
        self.flush()

    # ------------------------------------------------------------ tasks

    def _task(self, name: str) -> _Task:
        task = self.tasks.get(name)
        if task is None:
            raise ValueError(f"task {name!r} was never created (no k.create)")
        return task

    def _context(self, task: str) -> int:
        """Where a kernel call shows: the innermost interrupt handler running, else the
        calling task, else (start-up code) the Kernel track."""
        if self._isrs:
            return self._isrs[-1]
        caller = self.tasks.get(task)
        if caller is None or not self._scheduler_running:
            return self._track("Kernel")
        return caller.track

    def _create(self, event: TraceEvent) -> None:
        kind, name, free_heap = _CREATE(event)
        cycle = event.cycle
        if kind in _TASK_KINDS:
            (number,) = _NUMBER(event)
            task = self.tasks.get(name)
            if task is None:
                packet = self._descriptor()
                thread = packet.track_descriptor.thread
                thread.pid = PID
                thread.tid = field_integer(event.kind, "number", number)
                thread.thread_name = name
                task = self.tasks[name] = _Task(self._describe(packet), thread.tid)
            self._begin(cycle, task.track, READY)
        elif _RET(event) == ("1",):
            if kind == "queue":
                self._queues[name] = self._counter(f"{name} depth", "items")
                self._count(cycle, self._queues[name], 0)
            elif kind == "mutex":
                holder = self._counter(f"{name} holder", "task number")
                self._mutexes[name] = holder, self._track(f"{name} held by")
                self._count(cycle, holder, 0)
        free = field_integer(event.kind, "free_heap", free_heap)
        self._count(cycle, self._counter("Free heap", "bytes"), free)

    def _start(self, event: TraceEvent) -> None:
        (task,) = _TASK(event)
        self._scheduler_running = True
        self._instant(event.cycle, self._track("Kernel"), "scheduler started")
        self._begin(event.cycle, self._task(task).track, RUNNING)
        self._heap(event)

    def _switch(self, event: TraceEvent) -> None:
        source, target = _SWITCH(event)
        previous = self._task(source).track
        if self._open.get(previous) == RUNNING:  # no k.state before: preempted
            self._begin(event.cycle, previous, READY)
        self._begin(event.cycle, self._task(target).track, RUNNING)

    def _state(self, event: TraceEvent) -> None:
        subject, state, on, wake_tick = _STATE(event)
        task = self.tasks.get(subject)
        if task is None:  # a new task, not running: its k.create follows at once
            return
        cycle = event.cycle
        if state == "ready":
            self._begin(cycle, task.track, READY)
        elif state == "suspended":
            self._begin(cycle, task.track, SUSPENDED)
        elif state == "blocked":
            waits = (("on", on), ("wake_tick", wake_tick))
            args = tuple(item for item in waits if item[1] != "none")
            self._begin(cycle, task.track, _blocked_name(on, wake_tick), args)
        elif state == "deleted":
            self._end(cycle, task.track)
            self._instant(cycle, task.track, DELETED)
        else:
            raise ValueError(f"k.state state={state!r} is not ready/blocked/suspended/deleted")

    def _op(self, event: TraceEvent) -> None:
        task, call, target, result = _OP(event)
        cycle = event.cycle
        if _passed(result):
            depth = self._queues.get(target)
            if depth is not None:
                if call in QUEUE_SENDS:
                    self._count(cycle, depth, self._values[depth] + 1)
                elif call in QUEUE_RECEIVES:
                    self._count(cycle, depth, self._values[depth] - 1)
                elif call == QUEUE_OVERWRITE:
                    self._count(cycle, depth, 1)
            mutex = self._mutexes.get(target)
            if mutex is not None:
                self._mutex(cycle, mutex, call, task)
        self._instant(cycle, self._context(task), call, (("object", target), ("result", result)))

    def _mutex(self, cycle: int, tracks: tuple[int, int], call: str, task: str) -> None:
        """A passed xSemaphoreTake / xSemaphoreGive on a mutex: its holder changes."""
        holder, held = tracks
        if call == "xSemaphoreTake":
            taker = self.tasks.get(task)
            self._count(cycle, holder, NO_TASK if taker is None else taker.tid)
            self._begin(cycle, held, task)
        elif call == "xSemaphoreGive":
            self._count(cycle, holder, 0)
            self._end(cycle, held)

    def _inherit(self, event: TraceEvent) -> None:
        task, holder, base, to = _INHERIT(event)
        args = (("by", task), ("base", base), ("to", to))
        self._instant(event.cycle, self._context(holder), "priority inherited", args)

    def _disinherit(self, event: TraceEvent) -> None:
        holder, before, to = _DISINHERIT(event)
        args = (("from", before), ("to", to))
        self._instant(event.cycle, self._context(holder), "priority disinherited", args)

    def _resched(self, event: TraceEvent) -> None:
        self._instant(event.cycle, self._track("Kernel"), "PendSV, no switch")

    # ------------------------------------------------------------ interrupts, timers, heap

    def _isr(self, event: TraceEvent) -> None:
        (name,) = _NAME(event)
        track = self._track(ISR_TRACKS.get(name) or f"IRQ {name}")
        self._begin(event.cycle, track, name)
        self._isrs.append(track)

    def _isr_exit(self, event: TraceEvent) -> None:
        name, requested = _ISR_EXIT(event)
        track = self._track(ISR_TRACKS.get(name) or f"IRQ {name}")
        self._end(event.cycle, track, (("yield", requested),))
        if track in self._isrs:
            self._isrs.remove(track)

    def _tick(self, event: TraceEvent) -> None:
        self._instant(event.cycle, self._track("SysTick"), "context switch requested")

    def _timer(self, event: TraceEvent) -> None:
        (name,) = _NAME(event)
        self._begin(event.cycle, self._track("Tmr Svc callbacks"), name)

    def _timer_exit(self, event: TraceEvent) -> None:
        self._end(event.cycle, self._track("Tmr Svc callbacks"))

    def _heap(self, event: TraceEvent) -> None:
        (free_heap,) = _FREE_HEAP(event)
        track = self._counter("Free heap", "bytes")
        self._count(event.cycle, track, field_integer(event.kind, "free_heap", free_heap))

    # ------------------------------------------------------------ the board

    def _pwm(self, event: TraceEvent) -> None:
        channel, value = _PWM(event)
        if channel not in _CHANNELS:
            raise ValueError(f"pwm ch={channel!r} is not a match register 0..6")
        track = self._counter(f"MR{channel}", "PWM counts")
        self._count(event.cycle, track, field_integer(event.kind, "value", value))

    def _pwm_enable(self, event: TraceEvent) -> None:
        (mask,) = _MASK(event)
        track = self._counter("PWM enable mask", "bit n: channel n")
        self._count(event.cycle, track, field_integer(event.kind, "mask", mask))

    def _pwm_counter(self, event: TraceEvent) -> None:
        action, tc = _PWM_COUNTER(event)
        self._instant(event.cycle, self._track("PWM counter"), action, (("tc", tc),))

    def _led(self, event: TraceEvent) -> None:
        (level,) = _LEVEL(event)
        track = self._counter("LED", "level")
        self._count(event.cycle, track, field_integer(event.kind, "level", level))

    def _rx(self, event: TraceEvent) -> None:
        byte, overrun = _RX(event)
        name = f"{byte} overrun" if overrun == "1" else byte
        self._instant(event.cycle, self._track("UART RX"), name)

    def _tx(self, event: TraceEvent) -> None:
        (byte,) = _TX(event)
        self._instant(event.cycle, self._track("UART TX"), byte)

    def _packet(self, event: TraceEvent) -> None:
        direction, name = _PACKET(event)
        args = tuple(item for item in event.fields if item[0] not in ("dir", "name"))
        self._instant(event.cycle, self._track(f"Packets {direction}"), name, args)

    def _host(self, event: TraceEvent) -> None:
        (action,) = _ACTION(event)
        self._instant(event.cycle, self._track("Host"), action)

    def _reset(self, event: TraceEvent) -> None:
        """The board restarts: every slice ends, queues are empty and mutexes free; the
        start-up that follows creates the same tasks again, on their tracks."""
        (cause,) = _CAUSE(event)
        cycle = event.cycle
        for track in list(self._open):
            self._end(cycle, track)
        self._isrs.clear()
        self._scheduler_running = False
        for depth in self._queues.values():
            self._count(cycle, depth, 0)
        for holder, _ in self._mutexes.values():
            self._count(cycle, holder, 0)
        self._instant(cycle, self._track("Board"), f"reset ({cause})")

    def _health(self, event: TraceEvent) -> None:
        monitor, subject, crossed, limit, what = _HEALTH(event)
        track = self._track("Health")
        args = (("crossed", crossed), ("limit", limit), ("what", what))
        cycle = field_integer(event.kind, "crossed", crossed)
        self._instant(cycle, track, f"{monitor}: {subject}", args)


def _write(reader: TraceReader, stream: BinaryIO, progress: bool) -> PerfettoSummary:
    """Stream the events of ``reader`` into Perfetto packets on ``stream``."""
    timeline = _Timeline(stream)
    handlers = timeline.handlers
    count = 0
    event: TraceEvent | None = None
    for event in progress_bar(reader, progress, "perfetto"):
        count += 1
        handler = handlers.get(event.kind)
        if handler is not None:
            try:
                handler(event)
            except ValueError as error:
                line = FIRST_EVENT_LINE - 1 + count
                raise PerfettoExportError(f"{reader.path}: line {line}: {error}") from None
        if not count % _BATCH:
            timeline.flush()
    if event is not None:
        timeline.last_cycle = event.cycle
    timeline.close()
    return PerfettoSummary(
        count,
        timeline.tracks,
        timeline.slices,
        timeline.instants,
        timeline.counter_values,
        tuple(timeline.tasks),
    )


def export_perfetto(trace: Path | str, out: Path | str, progress: bool = False) -> PerfettoSummary:
    """Convert the trace file ``trace`` to the Perfetto trace ``out``, streaming (flat
    memory); ``progress``: a tqdm bar on stderr.

    ``out`` is written to a temporary file beside it and renamed on success; on any error
    it is left as it was. Raises PerfettoUnavailableError without the perfetto package,
    TraceFormatError or PerfettoExportError for a bad trace, OSError for a file that cannot
    be read or written."""
    _import_protos()
    trace, out = Path(trace), Path(out)
    with TraceReader(trace) as reader:
        check_output(trace, out)
        with OutputFile(out) as output:
            summary = _write(reader, output.open("wb"), progress)
    return summary
