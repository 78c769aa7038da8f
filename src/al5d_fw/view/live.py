"""``serve --view``: the live board on the view page.

The board thread owns everything here except the web server: a non-verbose
:class:`~al5d_fw.trace.TraceRecorder` of its own feeds the board's events (PWM, output
enables, LED, packets, resets) into a :class:`~al5d_fw.view.model.ViewModel`, and
:meth:`LiveView.poll`, called by the board thread between steps, publishes a
:class:`~al5d_fw.view.model.ViewState` to the :class:`~al5d_fw.view.hub.Hub` at most every
:data:`PUBLISH_S` of wall time while something changed, and every :data:`HEARTBEAT_S`
otherwise. At that moment it also reads, as a debugger halted there would:

- the kernel's task table (:meth:`~al5d_fw.rtos.tasks.TaskKernel.task_table`: every task and
  its eTaskGetState; the event list a blocked task waits in), read only;
- the firmware's globals (``g.mode``, ``g.program``, ``g.cyclic``, ``g.paused``) and, in mode
  AUTO, AutModeTask's locals ``index`` and ``command`` while it is inside RunCommand (a watch
  on the task's frame).

None of this writes anything the board, its trace or its recording could see: the recorder
only listens, and the reads move no list cursor.
"""

from __future__ import annotations

import inspect
import math

from al5d_fw.board import Board
from al5d_fw.firmware.common import Mode
from al5d_fw.firmware.common_h import Firmware
from al5d_fw.firmware.robot_control import AutModeTask, RunCommand
from al5d_fw.rtos.kernel import Kernel
from al5d_fw.rtos.tcb import TCB, TaskState
from al5d_fw.trace import TraceRecorder
from al5d_fw.view import require_packages
from al5d_fw.view.hub import Hub
from al5d_fw.view.model import ProgramView, TaskRow, ViewModel

PUBLISH_S = 1 / 30
"""Shortest wall time between two published states, seconds (about 30 a second)."""
HEARTBEAT_S = 1.0
"""Longest wall time between two published states while nothing changes, seconds."""


def task_rows(kernel: Kernel) -> tuple[TaskRow, ...]:
    """Every task, in task-number order, with its state and, blocked or suspended, the event
    list it waits in (read only)."""
    rows = []
    for tcb, state in kernel.task_table():
        waits_on = None if state is TaskState.RUNNING else kernel.waiting_state(tcb)[1]
        rows.append(TaskRow(tcb.name, tcb.number, tcb.priority, state.value, waits_on))
    return tuple(rows)


def _running_command(auto: TCB) -> tuple[int, str] | None:
    """AutModeTask's command number (1..) and ``x,y,z,alpha,beta,grip,speed,delay`` while it
    is inside RunCommand, from the locals of its suspended frames; None otherwise."""
    if auto.main is None:
        return None
    body = inspect.getgeneratorlocals(auto.main).get("body")
    if not inspect.isgenerator(body) or body.gi_code is not AutModeTask.__code__:
        return None
    inner = body.gi_yieldfrom
    if not inspect.isgenerator(inner) or inner.gi_code is not RunCommand.__code__:
        return None
    watch = inspect.getgeneratorlocals(body)
    command = watch["command"]
    return int(watch["index"]), ",".join(str(value) for value in command.values())


def firmware_watch(firmware: Firmware) -> tuple[str, ProgramView]:
    """The mode and the program from the firmware's globals (and AutModeTask's frame)."""
    g = firmware.g
    running = None
    if g.mode is Mode.AUTO and firmware.tasks is not None:
        running = _running_command(firmware.tasks.AUTO)
    number, command = (None, None) if running is None else running
    program = ProgramView(len(g.program), g.cyclic, g.paused, number, command)
    return g.mode.value, program


class LiveView:
    """The view page of a live board on ``address`` (host, port; port 0: any free one).
    ViewUnavailableError without Starlette and uvicorn."""

    def __init__(self, address: tuple[str, int]) -> None:
        require_packages()
        from al5d_fw.view.server import LiveSource, ViewServer

        self.hub = Hub()
        self.model = ViewModel()
        self._source = LiveSource(self.hub)
        watchers = "the emulated board (its servo outputs, packets and task states)"
        self._server = ViewServer(self._source, address, watchers, on_loop=self.hub.bind)
        self._due = 0.0
        self._published_wall = -math.inf
        self._published: tuple[object, ...] | None = None
        self._published_version = -1

    def open(self) -> None:
        """Bind the page's port (OSError if it cannot)."""
        self._server.open()

    def attach(self, board: Board) -> None:
        """Follow ``board``'s events from now on (its state at this instant first)."""
        TraceRecorder(self.model.feed).attach(board)

    def start(self) -> None:
        """Serve the page (ViewServerError if the web server does not come up)."""
        self._server.start()

    def poll(self, board: Board, wall: float) -> None:
        """In the board thread: publish the state now if one is due (``wall``: seconds)."""
        if wall < self._due:
            return
        self._due = wall + PUBLISH_S
        tasks = task_rows(board.kernel)
        mode, program = firmware_watch(board.firmware)
        key = (self.model.version, tasks, mode, program)
        if key == self._published and wall - self._published_wall < HEARTBEAT_S:
            return
        self.hub.publish(self.model.state(board.now, tasks, mode, program))
        self._published, self._published_wall = key, wall
        self._published_version = self.model.version

    def wake_in(self, wall: float) -> float:
        """Seconds from ``wall`` until the board thread should poll again: the next publish
        slot when the board's outputs changed since the last state, else infinity."""
        if self.model.version == self._published_version:
            return math.inf
        return max(0.0, self._due - wall)

    @property
    def url(self) -> str:
        """The page's address."""
        return self._server.url

    def describe(self) -> str:
        """``view http://127.0.0.1:8123/``."""
        return f"view {self.url}"

    def exposure(self) -> str | None:
        """A warning when others can open the page."""
        return self._server.exposure()

    def report(self) -> str:
        """One summary line: states published, event streams opened."""
        return (
            f"{self.describe()}: {self.hub.published} states published, "
            f"{self._source.streams} event streams"
        )

    def close(self) -> None:
        """End the streams and the web server (the port is free afterwards)."""
        self._server.close()
