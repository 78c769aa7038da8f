"""Board and kernel events to trace events, in the order they happen.

``recorder = TraceRecorder(writer.write, verbose=True)``, then
``board = Board(trace=recorder.kernel_sink)`` and ``recorder.attach(board)`` (which first
records the board's state at that instant, see :meth:`TraceRecorder.snapshot`). Received bytes
that entered the RX FIFO are also fed through a :class:`PacketReceiver` of the wire profile,
so each complete host packet gets a ``packet dir=rx`` annotation right after its last ``rx``
event; board replies give ``packet dir=tx`` right after their last ``tx`` event.
"""

from __future__ import annotations

import dataclasses
from collections import Counter
from collections.abc import Callable

from al5d_fw.board import Board, BoardEvent, BoardReset, Reply
from al5d_fw.health import Crossing
from al5d_fw.mcu import LED_PIN, LED_PORT, PinLevelChanged
from al5d_fw.mcu.pwm import (
    TCR_COUNTER_ENABLE,
    TCR_COUNTER_RESET,
    TCR_PWM_ENABLE,
    CounterReset,
    CounterStarted,
    CounterStopped,
    MatchValuesTookEffect,
    OutputsEnabledChanged,
    PwmModeChanged,
)
from al5d_fw.mcu.uart import ByteReceived, ByteSent
from al5d_fw.protocol import (
    DEFAULT_PROFILE,
    Decoded,
    PacketReceiver,
    ProgramCommand,
    Rejection,
    WireProfile,
)
from al5d_fw.rtos.trace import TraceEvent as KernelEvent
from al5d_fw.rtos.trace import TraceSink
from al5d_fw.trace.events import TraceEvent

EventSink = Callable[[TraceEvent], None]
Fields = tuple[tuple[str, str], ...]

_HEX = tuple(f"0x{byte:02X}" for byte in range(256))
_FLAG = ("0", "1")
_RESET_CAUSES = {"reset pin": "pin", "RESET message": "message"}


def value_text(value: object) -> str:
    """A field value as trace text: bool 1/0, None ``none``, bytes ``0x`` + hex digits, a
    tuple or list its items' texts joined by commas, anything else ``str()``."""
    if isinstance(value, bool):
        return _FLAG[value]
    if value is None:
        return "none"
    if isinstance(value, bytes):
        return "0x" + value.hex().upper()
    if isinstance(value, tuple | list):
        return ",".join(value_text(item) for item in value)
    return str(value)


def _command_text(command: ProgramCommand) -> str:
    return ",".join(str(value) for value in command.values())


def message_fields(message: Decoded) -> Fields:
    """``name=<MessageId name>`` then the message's fields in message order; a Rejection is
    ``name=bad reason=<reason> text=<text> raw_id=<0xHH|none>``; an INSTR program is
    ``commands=<n>`` then ``cmd1=x,y,z,alpha,beta,grip,speed,delay`` ... (comma-separated)."""
    if isinstance(message, Rejection):
        raw_id = "none" if message.raw_id is None else _HEX[message.raw_id]
        reason = message.reason.name.lower()
        return (("name", "bad"), ("reason", reason), ("text", message.text), ("raw_id", raw_id))
    fields: list[tuple[str, str]] = [("name", message.id.name)]
    for field in dataclasses.fields(message):
        if field.name == "id":
            continue
        value = getattr(message, field.name)
        if field.name == "commands":
            fields.append(("commands", str(len(value))))
            fields.extend(
                (f"cmd{index}", _command_text(command)) for index, command in enumerate(value, 1)
            )
        else:
            fields.append((field.name, value_text(value)))
    return tuple(fields)


class TraceRecorder:
    """Turns the events of one board (and, when ``verbose``, of its kernel) into
    :class:`TraceEvent` objects passed to ``sink`` in order; ``counts`` per kind."""

    def __init__(
        self,
        sink: EventSink,
        verbose: bool = False,
        profile: WireProfile = DEFAULT_PROFILE,
    ) -> None:
        self.sink = sink
        self.verbose = verbose
        self.profile = profile
        self.counts: Counter[str] = Counter()
        self.kernel_sink: TraceSink | None = self._kernel_event if verbose else None
        self._receiver = PacketReceiver(profile)

    def _emit(self, cycle: int, kind: str, fields: Fields) -> None:
        self.counts[kind] += 1
        self.sink(TraceEvent(cycle, kind, fields))

    def attach(self, board: Board) -> None:
        """Record ``board``'s state now (:meth:`snapshot`), then subscribe to its events and
        to its health monitors' crossings (a ``health`` line when a limit is crossed)."""
        self.snapshot(board)
        board.subscribe(self._board_event)
        board.health.listeners.append(lambda crossing: self.health(board.now, crossing))

    def health(self, cycle: int, crossing: Crossing) -> None:
        """A ``health`` line: the monitors saw ``crossing`` at ``cycle`` (the limit itself
        was crossed at the line's ``crossed`` cycle, at or before it)."""
        self._emit(cycle, "health", crossing.fields())

    def snapshot(self, board: Board) -> None:
        """The state a subscriber cannot see change before it subscribes (the start-up code
        runs when the Board is built), as events at ``board.now``: ``pwm`` for MR0..MR6,
        ``pwm_counter`` pwm_on (PWM mode) and start/reset (counting / held in reset),
        ``pwm_enable`` and ``led``."""
        now, pwm = board.now, board.pwm
        for channel, value in sorted(pwm.match_values().items()):
            self._emit(now, "pwm", (("ch", str(channel)), ("value", str(value))))
        tcr = pwm.read_tcr()
        if tcr & TCR_PWM_ENABLE:
            self._emit(now, "pwm_counter", (("action", "pwm_on"), ("tc", "0")))
        if tcr & TCR_COUNTER_RESET:
            self._emit(now, "pwm_counter", (("action", "reset"), ("tc", "0")))
        elif tcr & TCR_COUNTER_ENABLE:
            self._emit(now, "pwm_counter", (("action", "start"), ("tc", str(pwm.read_tc()))))
        self._emit(now, "pwm_enable", (("mask", f"0x{pwm.enabled_mask():02X}"),))
        self._emit(now, "led", (("level", _FLAG[board.led()]),))

    def host_action(self, cycle: int, text: str) -> None:
        """A ``host`` annotation: a scenario action (``text``) happened at ``cycle``."""
        self._emit(cycle, "host", (("action", text),))

    def _board_event(self, event: BoardEvent) -> None:
        if isinstance(event, ByteReceived):
            self._received(event)
        elif isinstance(event, ByteSent):
            self._emit(event.cycle, "tx", (("byte", _HEX[event.byte]),))
        elif isinstance(event, MatchValuesTookEffect):
            for channel in sorted(event.values):
                value = str(event.values[channel])
                self._emit(event.cycle, "pwm", (("ch", str(channel)), ("value", value)))
        elif isinstance(event, OutputsEnabledChanged):
            self._emit(event.cycle, "pwm_enable", (("mask", f"0x{event.mask:02X}"),))
        elif isinstance(event, CounterStarted | CounterStopped | CounterReset | PwmModeChanged):
            self._counter(event)
        elif isinstance(event, PinLevelChanged):
            if (event.port, event.pin) == (LED_PORT, LED_PIN):
                self._emit(event.cycle, "led", (("level", _FLAG[event.level]),))
        elif isinstance(event, Reply):
            self._emit(event.cycle, "packet", (("dir", "tx"), *message_fields(event.message)))
        elif isinstance(event, BoardReset):
            self._reset(event)

    def _received(self, event: ByteReceived) -> None:
        self._emit(
            event.cycle, "rx", (("byte", _HEX[event.byte]), ("overrun", _FLAG[event.overrun]))
        )
        if event.overrun:
            return
        decoded = self._receiver.feed(event.byte)
        if decoded is not None:
            self._emit(event.cycle, "packet", (("dir", "rx"), *message_fields(decoded)))

    def _counter(
        self, event: CounterStarted | CounterStopped | CounterReset | PwmModeChanged
    ) -> None:
        if isinstance(event, CounterStarted):
            action, tc = "start", event.tc
        elif isinstance(event, CounterStopped):
            action, tc = "stop", event.tc
        elif isinstance(event, CounterReset):
            action, tc = "reset", 0
        else:
            action, tc = ("pwm_on" if event.enabled else "pwm_off"), 0
        self._emit(event.cycle, "pwm_counter", (("action", action), ("tc", str(tc))))

    def _reset(self, event: BoardReset) -> None:
        self._receiver = PacketReceiver(self.profile)
        cause = _RESET_CAUSES.get(event.cause, event.cause)
        self._emit(event.cycle, "reset", (("cause", cause),))

    def _kernel_event(self, event: KernelEvent) -> None:
        if event.kind == "tick":
            if event.data["switch_requested"]:
                self._emit(event.cycle, "k.tick", (("task", value_text(event.task)),))
            return
        fields = [("task", value_text(event.task))]
        fields.extend((key, value_text(value)) for key, value in event.data.items())
        self._emit(event.cycle, "k." + event.kind, tuple(fields))
