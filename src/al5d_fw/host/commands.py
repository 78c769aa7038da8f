"""``al5d-fw client URL COMMAND [ARG] ...``: one-off GUI commands from the command line.

Command words (case-insensitive) and their arguments, run in order on one connection:
``pwmon``, ``pwmoff``, ``startpos``, ``reset``, ``freeheap``, ``taskslist``, ``cyclic``,
``once``, ``pause``, ``continue``, ``speed PERCENT``, ``program FILE``, ``wait SECONDS``,
``x|y|z MM``, ``beta|alpha DEG``, ``grip MM``, ``q0..q3 DEG``. Arguments are checked (and a
program file read) before the port is opened.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, TextIO

from al5d_fw.fixmath.c_int import INT16_MAX, INT16_MIN
from al5d_fw.host.client import DEFAULT_TIMEOUT, Client, ClientError, Result
from al5d_fw.host.program_file import load_program
from al5d_fw.protocol import (
    DEFAULT_PROFILE,
    Message,
    MessageId,
    Program,
    TaskList,
    WireProfile,
    describe,
)
from al5d_fw.protocol.messages import COORDINATE_QUANTITIES

MAX_WAIT = 3600
"""The longest ``wait`` of ``al5d-fw client``, seconds."""
_UNIT_WORDS = {"length": "MM", "angle": "DEG"}
"""The argument metavar of a move command, by the quantity its coordinate carries."""

Outcome = Result | Message | None
"""What one ``al5d-fw client`` command gives: a Result, a typed reply, or None (no reply)."""


@dataclass(frozen=True)
class ClientCommand:
    """A command word of ``al5d-fw client``: its argument (metavar, or None), a help line,
    the converter of the argument text (ClientError or ValueError when invalid) and the
    action on a client."""

    name: str
    argument: str | None
    help: str
    action: Callable[..., Outcome]
    convert: Callable[[str, WireProfile], Any] | None = None


def _integer(text: str, profile: WireProfile) -> int:
    if re.fullmatch(r"[+-]?[0-9]+", text) is None:
        raise ClientError(f"{text!r} is not an integer")
    value = int(text)
    if not INT16_MIN <= value <= INT16_MAX:
        raise ClientError(f"{value} is outside the int16 range {INT16_MIN}..{INT16_MAX}")
    return value


def _percent(text: str, profile: WireProfile) -> int:
    value = _integer(text, profile)
    if not profile.speed_min <= value <= profile.speed_max:
        raise ClientError(f"{value} is outside {profile.speed_min}..{profile.speed_max} percent")
    return value


def _program(text: str, profile: WireProfile) -> Program:
    try:
        return load_program(text, profile)
    except OSError as error:
        raise ClientError(f"cannot read {text}: {error.strerror or error}") from None


def _seconds(text: str, profile: WireProfile) -> float:
    try:
        seconds = float(text)
    except ValueError:
        raise ClientError(f"{text!r} is not a number of seconds") from None
    if not 0 <= seconds <= MAX_WAIT:
        raise ClientError(f"{text} s is outside 0..{MAX_WAIT} s")
    return seconds


def _move_command(axis: MessageId, unit: str) -> ClientCommand:
    return ClientCommand(
        axis.name.lower(),
        unit,
        f"{axis.name} ({unit.lower()})",
        lambda client, value: client.move(axis, value),
        _integer,
    )


def _commands() -> dict[str, ClientCommand]:
    table = [
        ClientCommand("pwmon", None, "servos on, start position", Client.power_on),
        ClientCommand("pwmoff", None, "start position, then servos off", Client.power_off),
        ClientCommand(
            "startpos", None, "stop a run, go to the start position", Client.start_position
        ),
        ClientCommand("reset", None, "restart the board", Client.reset),
        ClientCommand("freeheap", None, "free FreeRTOS heap", Client.free_heap),
        ClientCommand("taskslist", None, "the vTaskList dump", Client.task_list),
        ClientCommand("cyclic", None, "programs repeat", Client.cyclic),
        ClientCommand("once", None, "programs run once", Client.once),
        ClientCommand("pause", None, "hold the automatic run", Client.pause),
        ClientCommand("continue", None, "resume the automatic run", Client.resume),
        ClientCommand("speed", "PERCENT", "servo speed", Client.speed, _percent),
        ClientCommand(
            "program",
            "FILE",
            "upload a program file (starts at once)",
            Client.send_program,
            _program,
        ),
        ClientCommand("wait", "SECONDS", "listen, print any LOGGER", Client.listen, _seconds),
    ]
    table += [
        _move_command(axis, _UNIT_WORDS[quantity])
        for axis, quantity in COORDINATE_QUANTITIES.items()
    ]
    return {command.name: command for command in table}


CLIENT_COMMANDS = _commands()
"""The command words of ``al5d-fw client`` by name."""
ALIASES = {"tasklist": "taskslist", "qtasklist": "taskslist", "qfreeheap": "freeheap"}
"""Other spellings accepted for a command word."""


@dataclass(frozen=True)
class Step:
    """One parsed command of ``al5d-fw client``: the command and its converted argument."""

    command: ClientCommand
    argument: Any

    def run(self, client: Client) -> Outcome:
        """Do it on ``client``."""
        if self.command.convert is None:
            return self.command.action(client)
        return self.command.action(client, self.argument)


def parse_commands(words: Sequence[str], profile: WireProfile = DEFAULT_PROFILE) -> list[Step]:
    """Command words (``pwmon x 250 q0 -30``) to steps; ClientError naming the word for an
    unknown command, a missing or bad argument (a program file is read and checked here)."""
    steps, index = [], 0
    while index < len(words):
        word = words[index].lower()
        command = CLIENT_COMMANDS.get(ALIASES.get(word, word))
        if command is None:
            known = ", ".join(sorted(CLIENT_COMMANDS))
            raise ClientError(f"unknown command {words[index]!r} (commands: {known})")
        argument: Any = None
        if command.convert is not None:
            if index + 1 >= len(words):
                raise ClientError(f"{command.name}: missing {command.argument}")
            index += 1
            try:
                argument = command.convert(words[index], profile)
            except (ClientError, ValueError) as error:
                raise ClientError(f"{command.name}: {error}") from None
        steps.append(Step(command, argument))
        index += 1
    if not steps:
        raise ClientError("no command given")
    return steps


def outcome_lines(step: Step, outcome: Outcome) -> list[str]:
    """The lines ``al5d-fw client`` prints for one step's outcome."""
    if outcome is None:
        return [f"{step.command.name}: sent (the board does not reply)"]
    if isinstance(outcome, TaskList):
        return ["TASKLIST", *outcome.text.splitlines()]
    if not isinstance(outcome, Result):
        return [describe(outcome)]
    lines = [describe(message) for message in (*outcome.replies, *outcome.log)]
    return lines or [f"{outcome.command}: no reply, no LOGGER"]


def run_client(
    url: str, words: Sequence[str], out: TextIO, timeout: float = DEFAULT_TIMEOUT
) -> int:
    """``al5d-fw client URL COMMAND...``: run the steps in order, print every reply.

    Returns 0, or 1 if the board answered any step with LOGGER. Raises ClientError (bad
    command words, port, timeout) with a message for the user.
    """
    steps = parse_commands(words)
    refused = False
    with Client(url, timeout=timeout) as client:
        for step in steps:
            outcome = step.run(client)
            refused = refused or (isinstance(outcome, Result) and not outcome.ok)
            for line in outcome_lines(step, outcome):
                print(line, file=out, flush=True)
    return 1 if refused else 0
