"""Helpers of the end-to-end board tests: a powered board, request/reply, PWM history."""

from __future__ import annotations

from dataclasses import dataclass, field

from al5d_fw.board import Board, BoardEvent, ms
from al5d_fw.firmware.common_h import FirmwareConfig
from al5d_fw.mcu import ByteReceived, ByteSent, MatchValuesTookEffect
from al5d_fw.protocol import Command, Decoded, Message, MessageId

FIG28 = (
    "SCOM\t\tR\t4\t70\t2\r\n"
    "IDLE\t\tR\t0\t41\t5\r\n"
    "LEDB\t\tB\t1\t37\t1\r\n"
    "Tmr Svc\t\tB\t5\t67\t6\r\n"
    "AUTO\t\tS\t2\t70\t4\r\n"
    "MAIN\t\tS\t3\t64\t3\r\n"
)
"""The thesis's Fig. 28 vTaskList dump, as the firmware sends it in TASKLIST."""
FRAME_CYCLES = 10 * 12_160 / 7
"""One 8N1 character at the firmware's 57 565.8 baud, CPU cycles (17 371.43)."""


@dataclass
class Recorder:
    """Every board event, with views of the PWM values, sent and received bytes."""

    events: list[BoardEvent] = field(default_factory=list)

    def __call__(self, event: BoardEvent) -> None:
        self.events.append(event)

    def matches(self) -> list[tuple[int, tuple[int, ...]]]:
        """(cycle, MR1..MR6) after every change of the effective match values."""
        history: list[tuple[int, tuple[int, ...]]] = []
        current: dict[int, int] = {}
        for event in self.events:
            if isinstance(event, MatchValuesTookEffect):
                current.update(event.values)
                history.append((event.cycle, tuple(current.get(ch, 0) for ch in range(1, 7))))
        return history

    def sent(self) -> list[ByteSent]:
        return [e for e in self.events if isinstance(e, ByteSent)]

    def received(self) -> list[ByteReceived]:
        return [e for e in self.events if isinstance(e, ByteReceived)]


def powered_board(config: FirmwareConfig | None = None) -> Board:
    """A board after power-on and PWMON, idle at the start position."""
    board = Board() if config is None else Board(config=config)
    board.send_message(Command(MessageId.PWMON))
    assert board.run_until_idle(ms(2_000))
    return board


def exchange(board: Board, message: Message | bytes, timeout: int = ms(5_000)) -> list[Decoded]:
    """Send a message (or raw bytes), run until the board is idle; the replies it caused."""
    before = len(board.replies)
    if isinstance(message, bytes):
        board.send(message)
    else:
        board.send_message(message)
    assert board.run_until_idle(timeout)
    return board.messages(before)


def target_changes(
    board: Board, duration: int, step: int = ms(1)
) -> list[tuple[int, tuple[int, ...]]]:
    """Run ``duration`` cycles sampling the servo targets every ``step``: (cycle, targets)
    at each sample that shows new targets."""
    changes: list[tuple[int, tuple[int, ...]]] = []
    last = board.state().pwm_target
    end = board.now + duration
    while board.now < end:
        board.run_for(step)
        targets = board.state().pwm_target
        if targets != last:
            changes.append((board.now, targets))
            last = targets
    return changes
