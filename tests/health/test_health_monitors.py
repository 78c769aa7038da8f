"""Each health monitor trips on a case made to trip it, at the time and on the subject it
names; a healthy board stays quiet; the figures add up (docs/health.md)."""

from __future__ import annotations

from pathlib import Path

import pytest

from al5d_fw.board import Board, ms
from al5d_fw.health import DEFAULT_LIMITS, Crossing, HealthMonitor, Limits, parse_fail_on
from al5d_fw.mcu import ByteReceived
from al5d_fw.protocol import (
    Command,
    Coordinate,
    Logger,
    MessageId,
    Program,
    ProgramCommand,
)
from al5d_fw.rtos.calls import TaskBody
from al5d_fw.rtos.config import PORT_MAX_DELAY, FreeRTOSConfig
from al5d_fw.rtos.kernel import Kernel
from al5d_fw.scenario import load_scenario, run_scenario

GOLDEN = Path(__file__).resolve().parents[2] / "golden"
HERE = ProgramCommand(304, 0, 215, 0, 0, 22, 50, 0)
"""The start pose with delay 0: a move time of 0, AutModeTask's vTaskDelay(0)."""
TASKS = ("LEDB", "SCOM", "MAIN", "AUTO", "IDLE", "Tmr Svc")
"""The tasks in creation order (main.c's four, then vTaskStartScheduler's two)."""
FAR = ProgramCommand(900, 0, 0, 0, 0, 22, 50, 0)
"""Out of reach: skipped with a LOGGER and no delay."""


def _board(limits: Limits = DEFAULT_LIMITS) -> Board:
    board = Board(health_limits=limits)
    board.send_message(Command(MessageId.PWMON))
    assert board.run_until_idle(ms(2_000))
    return board


def _cyclic(board: Board, command: ProgramCommand, run_ms: int) -> None:
    board.send_message(Command(MessageId.CYCLIC))
    board.run_for(ms(10))
    board.send_message(Program([command]))
    board.run_for(ms(run_ms))


def _crossed(crossings: tuple[Crossing, ...]) -> dict[tuple[str, str], Crossing]:
    return {(crossing.monitor, crossing.subject): crossing for crossing in crossings}


def test_a_healthy_board_stays_quiet_and_every_cycle_is_some_task_s() -> None:
    board = _board()
    for value in (250, 200, 280):
        board.send_message(Coordinate(MessageId.X, value))
        assert board.run_until_idle(ms(3_000))
    board.send_message(Command(MessageId.QTASKLIST))
    board.run_for(ms(500))
    report = board.health_report()
    assert report.crossings == ()
    # one task runs at every cycle: the CPU figures add up to the time since the start
    assert sum(task.cpu_cycles for task in report.tasks) == report.elapsed == board.now
    assert tuple(task.name for task in report.tasks) == TASKS
    assert report.task("IDLE").cpu_cycles > 0.95 * report.elapsed
    assert {task.name: task.stack_high_water for task in report.tasks} == {
        "SCOM": 70, "IDLE": 41, "LEDB": 37, "Tmr Svc": 67, "AUTO": 70, "MAIN": 64
    }  # fmt: skip
    assert report.min_free_heap == 3008 - 200  # vTaskList: 6 x 32 bytes, a block header
    assert report.queue_drops == () and report.uart_overruns == 0


def test_starvation_trips_at_the_limit_and_names_the_task() -> None:
    board = _board(Limits(starvation=ms(250)))
    _cyclic(board, HERE, 1_000)
    report = board.health_report()
    crossed = _crossed(report.crossings)
    assert set(crossed) == {("starvation", "task IDLE"), ("starvation", "task LEDB")}
    ledb = report.task("LEDB")
    # LEDB became ready at a wake-up and never ran again: crossed exactly 250 ms later
    assert ledb.longest_ready_start % ms(250) == ms(11)  # its wake-ups: 250 ms apart
    assert crossed["starvation", "task LEDB"].cycle == ledb.longest_ready_start + ms(250)
    assert ledb.longest_ready_cycles == board.now - ledb.longest_ready_start
    assert crossed["starvation", "task LEDB"].limit == "250.000 ms"
    assert report.task("AUTO").cpu_cycles > 0.9 * (board.now - ledb.longest_ready_start)


def test_a_stretch_under_the_limit_does_not_trip() -> None:
    board = _board(Limits(starvation=ms(2_000)))
    _cyclic(board, HERE, 1_000)
    report = board.health_report()
    assert report.crossings == ()
    assert report.task("LEDB").longest_ready_cycles > ms(700)


def test_stepped_and_fast_forwarded_runs_report_the_same() -> None:
    reports = []
    for fast_forward in (True, False):
        board = Board(fast_forward=fast_forward)
        board.send_message(Command(MessageId.PWMON))
        board.run_for(ms(100))
        _cyclic(board, HERE, 400)
        reports.append(board.health_report())
    assert reports[0] == reports[1]
    assert len(reports[0].crossings) == 2


def test_logger_flood_trips_at_the_message_over_the_rate() -> None:
    board = _board(Limits(logger_flood=10))
    before = len(board.replies)
    _cyclic(board, FAR, 500)
    loggers = [r.cycle for r in board.replies[before:] if isinstance(r.message, Logger)]
    report = board.health_report()
    flood = _crossed(report.crossings)["logger-flood", "LOGGER"]
    assert flood.cycle == loggers[10]  # the 11th within one second
    assert flood.text == "11 LOGGER messages within 1 s" and flood.limit == "10/s"
    assert report.loggers == len(loggers) == report.logger_peak  # all within 0.5 s
    quiet = _board(Limits(logger_flood=len(loggers)))
    _cyclic(quiet, FAR, 500)
    assert ("logger-flood", "LOGGER") not in _crossed(quiet.health_report().crossings)


def test_uart_overrun_trips_on_the_first_lost_byte() -> None:
    board = Board()
    board.uart.write_ier(0)  # no receive interrupt: nothing drains the 16-byte FIFO
    lost: list[int] = []
    board.subscribe(
        lambda e: lost.append(e.cycle) if isinstance(e, ByteReceived) and e.overrun else None
    )
    board.send(bytes(20), at=ms(1))
    board.run_for(ms(10))
    report = board.health_report()
    assert report.uart_overruns == len(lost) == 4
    (overrun,) = report.crossings
    assert (overrun.monitor, overrun.subject, overrun.cycle) == ("overrun", "UART3", lost[0])
    assert overrun.text == "1 received byte lost (RX FIFO full)"
    tolerant = Board(health_limits=Limits(overrun=4))
    tolerant.uart.write_ier(0)
    tolerant.send(bytes(20), at=ms(1))
    tolerant.run_for(ms(10))
    assert tolerant.health_report().crossings == ()


def test_timer_skipped_while_the_mutex_is_held() -> None:
    """golden/power_on_off: MAIN holds the mutex while it sends ANGLES, and the
    SpeedControlTimer firing at 160 ms finds it taken (docs/firmware.md decision 20)."""
    scenario = load_scenario(GOLDEN / "power_on_off.toml")
    summary = run_scenario(scenario, None, fail_on=parse_fail_on("timer-miss"))
    report = summary.health
    (timer,) = report.timers
    assert (timer.name, timer.period, timer.skipped, timer.late) == ("SpeedControlTimer", 20, 1, 0)
    assert timer.expired == summary.end_cycle // ms(20)
    (miss,) = summary.failures()
    assert (miss.monitor, miss.subject, miss.cycle) == (
        "timer-miss",
        "timer SpeedControlTimer",
        ms(160),
    )
    assert miss.text == "callback skipped: xMutex was held"
    assert run_scenario(scenario, None).failures() == []  # timer misses: no default limit


def _kernel(monitor: HealthMonitor) -> Kernel:
    return Kernel(FreeRTOSConfig(), observer=monitor)


def test_a_timer_run_late_under_a_suspended_scheduler() -> None:
    """A task suspends the scheduler across two expiries: the ticks are pended, and the
    timer service runs the callbacks late when they are replayed."""
    monitor = HealthMonitor(Limits(timer_miss=1))
    kernel = _kernel(monitor)
    ticks = kernel.config.cycles_per_tick
    runs: list[int] = []  # the tick counts of the callbacks
    timer = kernel.timer_create("T", 5, True, lambda t: runs.append(kernel.tick_count))
    assert timer is not None

    def task() -> TaskBody:
        yield kernel.timers.start(timer)
        yield kernel.delay(2)
        kernel.suspend_all()
        yield kernel.compute(12 * ticks)
        yield kernel.resume_all()
        yield kernel.delay(PORT_MAX_DELAY - 1)

    kernel.create_task(task, "A", 128, 1)
    kernel.start_scheduler()
    kernel.run_until(30 * ticks)
    (figures,) = monitor.report(kernel.clock.now).timers
    # expiries 5 and 10 come while the scheduler is suspended (ticks 2..14): both run at 14
    assert figures.late == 2 and figures.skipped == 0 and runs[:3] == [14, 14, 15]
    (late,) = monitor.crossings
    assert (late.monitor, late.subject) == ("timer-miss", "timer T")
    assert late.cycle == 14 * ticks and late.text == "callback ran 4 ticks late"


def test_queue_drops_count_items_not_semaphore_gives() -> None:
    monitor = HealthMonitor()
    kernel = _kernel(monitor)
    rx = kernel.queue_create(2, 1, "rx")
    sem = kernel.semaphore_create_binary("sem", available=True)
    assert rx is not None and sem is not None

    def isr() -> bool:
        for byte in b"abc":
            rx.send_from_isr(bytes((byte,)))
        sem.give_from_isr()
        return False

    def idle_task() -> TaskBody:
        yield kernel.delay(PORT_MAX_DELAY - 1)

    kernel.create_task(idle_task, "A", 128, 1)
    kernel.schedule_interrupt(123_456, isr)
    kernel.start_scheduler()
    kernel.run_until(ms(2))
    assert monitor.queue_drops == {"rx": 1}
    (drop,) = monitor.crossings
    assert (drop.monitor, drop.subject, drop.cycle) == ("queue-drop", "queue rx", 123_456)
    assert drop.text == "1 item dropped (sent while the queue was full)"


def test_stack_and_heap_limits() -> None:
    report = Board(health_limits=Limits(stack=40, heap=3_100)).health_report()
    assert [(c.monitor, c.subject, c.cycle) for c in report.crossings] == [
        ("stack", "task LEDB", 0),
        ("heap", "heap", 0),
    ]
    assert report.crossings[0].text == "stack high-water mark 37 words"
    assert report.crossings[1].text == "3008 bytes free"  # the first allocation under 3100


def test_figures_go_on_across_a_reset() -> None:
    board = _board()
    board.run_for(ms(300))
    board.reset()
    board.run_for(ms(700))
    report = board.health_report()
    assert tuple(task.name for task in report.tasks) == TASKS
    assert sum(task.cpu_cycles for task in report.tasks) == report.elapsed == board.now
    assert report.crossings == ()


@pytest.mark.parametrize("fast_forward", [True, False])
def test_monitors_do_not_change_what_the_firmware_does(fast_forward: bool) -> None:
    """The same run with the monitors' limits all off and all tight: the same bytes out."""
    outputs = []
    for limits in (Limits(None, None, None, None, None), Limits(1, 0, 0, 0, 0, 1_000, 4_000)):
        board = Board(health_limits=limits, fast_forward=fast_forward)
        board.send_message(Command(MessageId.PWMON))
        board.run_for(ms(50))
        _cyclic(board, FAR, 200)
        outputs.append((bytes(board.tx_bytes), board.match_values(), board.now))
    assert outputs[0] == outputs[1]
