"""The emulated AL5D controller board: clock, LPC1756 peripherals, FreeRTOS and the firmware.

Virtual time is integer CPU cycles at 100 MHz (:data:`CYCLES_PER_MS` per millisecond);
nothing reads the wall clock, so the same inputs give the same outputs, byte for byte.

Example::

    board = Board()
    board.send(frame(Command(MessageId.PWMON)))
    board.run_for(ms(10))
    board.replies        # [Reply(cycle, Pose(...)), Reply(cycle, Angles(...)), ...]

- Input: :meth:`Board.send` puts host bytes on the UART3 RX line from a given cycle.
- Running: :meth:`Board.run_until` (a cycle), :meth:`Board.run_for`,
  :meth:`Board.run_until_true` (a condition, checked on a grid of ``step`` cycles),
  :meth:`Board.run_until_idle`. The waits jump from activity to activity
  (:meth:`Board.next_activity`): a grid point where nothing happened is skipped, since a
  condition on the board's state cannot have changed there.
- Queries for the board's neighbours (serve, the scenario runner): :meth:`Board.next_activity`,
  :meth:`Board.next_check`, :meth:`Board.host_backlog`, :meth:`Board.idle`.
- Output: :attr:`Board.replies` (what the MCU sent, decoded with the wire profile),
  :attr:`Board.tx_bytes` (both bounded histories, :mod:`al5d_fw.history`: the last
  ``keep_replies`` replies and ``keep_tx_bytes`` bytes are kept and every one is counted, so
  a session of hours holds constant memory; ``None`` keeps everything, and
  :meth:`Board.subscribe` sees every reply as it comes), :meth:`Board.match_values`,
  :meth:`Board.pulse_widths_us`,
  :meth:`Board.outputs_enabled`, :meth:`Board.led`, :meth:`Board.joints`, :meth:`Board.pose`,
  :meth:`Board.state`, :attr:`Board.systick` (the SysTick registers the port programmed);
  :meth:`Board.subscribe` for every event as it happens.
- Expectations for tests (:mod:`al5d_fw.expect`, in virtual time, never sleeping):
  :meth:`~al5d_fw.expect.Expecting.wait_for_reply`, ``expect_logger``, ``expect_no_logger``,
  ``expect_matches``, ``expect_idle`` (failing with :meth:`Board.busy`'s reasons) and
  :meth:`Board.expect_healthy` (the health monitors).
- :meth:`Board.reset` is the reset pin: peripherals to their reset values and the whole
  start-up again; a RESET message (ID 45) does the same from the firmware (NVIC_SystemReset).
  Virtual time goes on; host bytes already on the line keep arriving.
- The kinematics are the configuration's (``config.math``): the port, or the user's C in a
  child process (al5d_fw.user_c), which the board starts and :meth:`Board.close` ends (the
  board is a context manager). A failure of the user's C (a crash, an endless loop) ends
  the run: :class:`~al5d_fw.user_c.runtime.UserCodeError` with the routine and the cycle.
"""

from __future__ import annotations

from collections.abc import Callable, Collection, Iterable
from dataclasses import dataclass
from fractions import Fraction
from types import TracebackType
from typing import NoReturn, Self

from al5d_fw.clock import Clock, Event
from al5d_fw.expect import Expecting, check_health
from al5d_fw.firmware.common import JointAngles, Pose, SharedState
from al5d_fw.firmware.common_h import DEFAULT_CONFIG, Firmware, FirmwareConfig, Hardware
from al5d_fw.firmware.kinematic import Kinematics
from al5d_fw.firmware.main import main
from al5d_fw.firmware.serial_com import UART3_IRQHandler
from al5d_fw.health import DEFAULT_LIMITS, HealthMonitor, HealthReport, Limits
from al5d_fw.health.limits import format_ms
from al5d_fw.history import ByteHistory, History
from al5d_fw.mcu import (
    CHANNELS,
    LED_PIN,
    GpioPort,
    PinLevelChanged,
    Pwm1,
    PwmEvent,
    SysTick,
    Uart3,
    UartEvent,
)
from al5d_fw.mcu.clocking import CYCLES_PER_MS as CYCLES_PER_MS
from al5d_fw.mcu.systick import FREERTOS_CTRL
from al5d_fw.mcu.uart import LSR_TEMT, host_cycle
from al5d_fw.protocol import (
    DEFAULT_PROFILE,
    Decoded,
    Message,
    MessageId,
    PacketReceiver,
    Rejection,
    WireProfile,
    frame,
)
from al5d_fw.rtos.kernel import Kernel
from al5d_fw.rtos.trace import TraceSink
from al5d_fw.user_c.runtime import UserCodeError, open_kinematics

KEEP_REPLIES = 1_000
"""Replies (and board resets) a Board keeps by default: about 0.5 MB of task lists."""
KEEP_TX_BYTES = 65_536
"""TX bytes a Board keeps by default."""


def ms(milliseconds: int) -> int:
    """Milliseconds to CPU cycles."""
    return milliseconds * CYCLES_PER_MS


@dataclass(frozen=True)
class Reply:
    """A packet the MCU sent, complete at ``cycle`` (its closing END's stop bit)."""

    cycle: int
    message: Decoded


@dataclass(frozen=True)
class BoardReset:
    """The board restarted at ``cycle``: ``cause`` "reset pin" or "RESET message"."""

    cycle: int
    cause: str


BoardEvent = UartEvent | PwmEvent | PinLevelChanged | Reply | BoardReset
BoardObserver = Callable[[BoardEvent], None]


class SystemResetRequestError(Exception):
    """NVIC_SystemReset from firmware code: unwinds the running task to the board."""


def _nvic_system_reset() -> NoReturn:
    raise SystemResetRequestError


class Board(Expecting):
    """One emulated board. ``profile``: the wire rules; ``config``: the firmware decisions
    and its fixed-point configuration; ``trace``: an optional sink for the kernel's events;
    ``fast_forward``: the kernel counts inert ticks in batches and ends a computation no
    event can preempt at once (the same events as stepping every tick, faster). A
    configuration with C sources is compiled and started here
    (BuildError, ConfigError or UserCodeError if that fails), unless ``kinematics`` is
    given: kinematics of the same configuration already opened (al5d_fw.user_c.runtime
    .open_kinematics), which the board resets (power-on) and leaves open at :meth:`close`.
    ``strict_kernel``: the kernel also raises the configASSERTs of later FreeRTOS versions
    where V7.6.0 checks nothing (``Kernel(strict=True)``, docs/rtos.md). ``keep_replies``,
    ``keep_tx_bytes``: how many of the latest replies (and resets) and TX bytes
    :attr:`replies`, :attr:`resets` and :attr:`tx_bytes` keep (None: all); every one is
    counted (``len()``) at its absolute position.
    """

    def __init__(
        self,
        profile: WireProfile = DEFAULT_PROFILE,
        config: FirmwareConfig = DEFAULT_CONFIG,
        trace: TraceSink | None = None,
        fast_forward: bool = True,
        kinematics: Kinematics | None = None,
        health_limits: Limits = DEFAULT_LIMITS,
        strict_kernel: bool = False,
        keep_replies: int | None = KEEP_REPLIES,
        keep_tx_bytes: int | None = KEEP_TX_BYTES,
    ) -> None:
        self.profile = profile
        self.health = HealthMonitor(health_limits)
        self.config = config
        self.trace = trace
        self.fast_forward = fast_forward
        self.strict_kernel = strict_kernel
        self.clock = Clock()
        self.pwm = Pwm1(self.clock)
        self.uart = Uart3(
            self.clock,
            raise_irq=self._uart3_irq,
            host_rx=self._host_rx,
            on_overrun=self.health.uart_overrun,
        )
        self.gpio = GpioPort(self.clock)
        self.systick = SysTick(self.clock)
        self.replies = History[Reply](keep_replies, "reply")
        self.tx_bytes = ByteHistory(keep_tx_bytes, "TX byte")
        self.resets = History[BoardReset](keep_replies, "board reset")
        self._observers: list[BoardObserver] = []
        self._host_receiver = PacketReceiver(profile)
        self._irq_event: Event | None = None
        self._failure: UserCodeError | None = None
        self._owns_kinematics = kinematics is None
        if kinematics is None:
            kinematics = open_kinematics(config.math)
        elif kinematics.config != config.math:
            raise ValueError(
                f"the kinematics given are of {kinematics.config.label()}, "
                f"the board's configuration is {config.math.label()}"
            )
        else:
            kinematics.reset()
        self.kinematics = kinematics
        try:
            self.kernel, self.firmware = self._boot()
        except BaseException:
            self.close()
            raise

    def __enter__(self) -> Self:
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        value: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def close(self) -> None:
        """End what the board holds outside this process: the user's C child process
        (unless the kinematics were given)."""
        if self._owns_kinematics:
            self.kinematics.close()

    # ------------------------------------------------------------ assembly

    def _boot(self) -> tuple[Kernel, Firmware]:
        kernel = Kernel(
            self.config.kernel,
            clock=self.clock,
            trace=self.trace,
            fast_forward=self.fast_forward,
            stack_profile=self.config.stack_profile,
            setup_timer_interrupt=self._setup_systick,
            observer=self.health,
            strict=self.strict_kernel,
        )
        hardware = Hardware(self.pwm, self.uart, self.gpio, _nvic_system_reset)
        return kernel, main(kernel, hardware, self.config, self.profile, self.kinematics)

    def _restart(self, cause: str) -> None:
        """System reset: the kernel stops, every peripheral resets, start-up runs again."""
        self.kernel.end_scheduler()
        self.health.kernel_stopped(self.clock.now)
        if self._irq_event is not None:
            Clock.cancel(self._irq_event)
            self._irq_event = None
        self.pwm.reset()
        self.uart.reset()
        self.gpio.reset()
        self.systick.reset()
        event = BoardReset(self.clock.now, cause)
        self.resets.append(event)
        self._notify(event)
        self.kinematics.reset()
        self.kernel, self.firmware = self._boot()

    def _setup_systick(self) -> None:
        """vPortSetupTimerInterrupt (port.c, ARM_CM3): STRELOAD = configCPU_CLOCK_HZ /
        configTICK_RATE_HZ - 1, then STCTRL. The kernel raises the tick interrupt itself;
        the SysTick registers must agree with it."""
        period = self.config.kernel.cycles_per_tick
        self.systick.write_load(period - 1)
        self.systick.write_ctrl(FREERTOS_CTRL)
        first = self.systick.next_tick()
        if self.systick.tick_period() != period or first != self.clock.now + period:
            raise RuntimeError(
                f"SysTick ticks every {self.systick.tick_period()} cycles from {first}, "
                f"the kernel every {period} from {self.clock.now + period}"
            )

    def _uart3_irq(self) -> None:
        """The NVIC line of UART3: one pending interrupt at a time, taken at once."""
        if self._irq_event is None:
            self._irq_event = self.kernel.schedule_interrupt(self.clock.now, self._uart3_vector)

    def _uart3_vector(self) -> bool:
        self._irq_event = None
        return UART3_IRQHandler(self.firmware)

    def _host_rx(self, cycle: int, byte: int) -> None:
        """The host's end of the TX line: a byte's stop bit ended at ``cycle`` (after the
        UART observers have seen its ByteSent); complete packets become replies."""
        self.tx_bytes.append(byte)
        decoded = self._host_receiver.feed(byte)
        if decoded is not None:
            if not isinstance(decoded, Rejection) and decoded.id is MessageId.LOGGER:
                self.health.logger_sent(cycle)
            reply = Reply(cycle, decoded)
            self.replies.append(reply)
            self._notify(reply)

    def _notify(self, event: BoardEvent) -> None:
        for observer in self._observers:
            observer(event)

    # ------------------------------------------------------------ API

    @property
    def now(self) -> int:
        """Virtual time, CPU cycles since power-on."""
        return self.clock.now

    def subscribe(self, observer: BoardObserver) -> None:
        """Call ``observer`` with every UART, PWM and LED event, reply and reset, in order.

        The board listens to the peripherals from its first subscriber on: until then they
        build no events at all."""
        if not self._observers:
            self.pwm.add_observer(self._notify)
            self.gpio.add_observer(self._notify)
            self.uart.add_observer(self._notify)
        self._observers.append(observer)

    def reset(self) -> None:
        """Press the reset pin now."""
        if self._failure is not None:
            raise self._failure
        try:
            self._restart("reset pin")
        except UserCodeError as error:
            self._failure = error.at(self.clock.now)
            raise

    def send(self, data: bytes | Iterable[int], at: int | None = None) -> None:
        """Host bytes on the RX line back to back from cycle ``at`` (default: now).

        ``data``: bytes-like or ints 0..255; anything else raises TypeError / ValueError
        here (:meth:`Uart3.host_send` checks, naming ``Board.send``), before a byte is on
        the line."""
        self.uart.host_send(data, self.clock.now if at is None else at, "Board.send")

    def send_message(self, message: Message, at: int | None = None) -> None:
        """A typed message framed by the board's wire profile, as :meth:`send`."""
        self.send(frame(message, self.profile), at)

    def run_until(self, cycle: int) -> None:
        """Run until virtual time ``cycle`` (events at ``cycle`` itself have not run).

        UserCodeError (with the cycle of the call) when the user's C fails; the board then
        stays stopped: every later call raises the same error."""
        host_cycle(cycle, "Board.run_until")
        if self._failure is not None:
            raise self._failure
        try:
            while True:
                try:
                    self.kernel.run_until(cycle)
                except SystemResetRequestError:
                    self._restart("RESET message")
                else:
                    return
        except UserCodeError as error:
            self._failure = error.at(self.clock.now)
            raise

    def run_for(self, cycles: int) -> None:
        """Run ``cycles`` more CPU cycles of virtual time."""
        self.run_until(self.clock.now + cycles)

    def run_until_true(
        self, condition: Callable[[], bool], timeout: int, step: int = CYCLES_PER_MS
    ) -> bool:
        """Run until ``condition()`` holds (True) or ``timeout`` cycles have passed (False),
        checking it now and every ``step`` cycles after; the grid points where nothing
        happened (:meth:`next_check`) are skipped, so ``condition`` must depend on the
        board's state, not on time itself (use ``timeout`` for that)."""
        deadline = self.clock.now + timeout
        while not condition():
            if self.clock.now >= deadline:
                return False
            self.run_until(min(deadline, self.next_check(step)))
        return True

    def run_until_idle(self, timeout: int, step: int = CYCLES_PER_MS) -> bool:
        """Run until :meth:`idle` (True) or ``timeout`` cycles have passed (False)."""
        return self.run_until_true(self.idle, timeout, step)

    def next_activity(self) -> int | None:
        """The cycle of the board's next activity: an event (a host byte, a UART or PWM
        event, a task that wakes, a tick that does more than count) or the end of the
        running task's computation; None when nothing will ever happen. Until then the
        board's state changes only by the ticks counted and the counters read from the
        clock (PWM TC, SysTick STCURR)."""
        return self.kernel.next_activity()

    def next_check(self, step: int) -> int:
        """The first cycle of the grid ``now + k * step`` (k >= 1) where a condition checked
        every ``step`` cycles can first see a change.

        - A SysTick that does more than count: the grid point after it (its effects come
          with its handler).
        - Any other event: the grid point at or after it. Registers computed from the clock
          (a PWM latch at a cycle start) show an event due at ``now`` before it has run.
        - The end of the running computation: the grid point at or after it. A 1 ms-stepped
          wait ends a run there, and a computation that ends exactly at a run's end
          resumes before that cycle's events (clock.Clock.run): the same run ends here.
        """
        if step <= 0:
            raise ValueError(f"step must be positive, not {step}")
        now = self.clock.now
        kernel = self.kernel
        checks: list[int] = []
        tick = kernel.next_active_tick()
        if tick is not None:
            checks.append(now + ((tick - now) // step + 1) * step)
        for cycle in (kernel.next_event(), kernel.computation_end()):
            if cycle is not None:
                checks.append(now + -((now - cycle) // step) * step)
        return max(now + step, min(checks, default=now + step))

    def host_backlog(self) -> int:
        """Host bytes on the RX line, not yet received by the UART."""
        return self.uart.host_pending()

    def idle(self) -> bool:
        """Nothing left to do but the periodic tasks: no host byte on its way, xSerialReceive
        empty, SCOM, MAIN and AUTO waiting forever, the arm at its targets with no latch
        pending, and the TX line quiet (:meth:`busy` says which is not)."""
        return not self.busy()

    def busy(self) -> list[str]:
        """What keeps the board from :meth:`idle`, one text each (empty: idle)."""
        fw = self.firmware
        tasks = fw.tasks
        assert tasks is not None
        kernel, uart = self.kernel, self.uart
        checks = (
            (kernel.waits_forever(tasks.SCOM), "task SCOM is not waiting for a packet"),
            (kernel.waits_forever(tasks.MAIN), "task MAIN is not waiting for a command"),
            (kernel.waits_forever(tasks.AUTO), "task AUTO is not waiting for a program"),
            (uart.host_pending() == 0, "host bytes are on their way on the RX line"),
            (uart.rx_level() == 0, "the RX FIFO holds bytes"),
            (fw.xSerialReceive.messages_waiting_get() == 0, "xSerialReceive is not empty"),
            (fw.g.pwm_actual == fw.g.pwm_target, "the servos are moving to their targets"),
            (self.pwm.read_ler() == 0, "a PWM latch is pending"),
            (bool(uart.read_lsr() & LSR_TEMT), "the TX line is sending"),
        )
        return [text for done, text in checks if not done]

    def health_report(self) -> HealthReport:
        """The health monitors' figures and the limits crossed so far (docs/health.md)."""
        return self.health.report(self.clock.now)

    def expect_healthy(self, allow: Collection[str] = ()) -> HealthReport:
        """No health limit crossed so far, but by the monitors named in ``allow``
        (al5d_fw.health.MONITORS); ExpectationError listing the crossings otherwise."""
        __tracebackhide__ = True  # pytest shows the test's line, not this one
        return check_health(self.health_report(), self._expect_where(), allow)

    # ------------------------------------------------------------ expectations (al5d_fw.expect)

    def _expect_count(self) -> int:
        return len(self.replies)

    def _expect_since(self, position: int) -> tuple[int, list[Decoded]]:
        first = max(position, self.replies.first)
        return first, self.messages(first)

    def _expect_wait(self, condition: Callable[[], bool], within: int) -> bool:
        return self.run_until_true(condition, within)

    def _expect_quiet(self, within: int) -> list[str]:
        return [] if self.run_until_idle(within) else self.busy()

    def _expect_where(self) -> str:
        return f"board at {format_ms(self.clock.now)}"

    def messages(self, since: int | None = None) -> list[Decoded]:
        """The decoded replies without their times: those from absolute position ``since``
        on (``len(board.replies)`` earlier; DroppedError if some are no longer kept), or
        every one kept (None)."""
        replies = self.replies if since is None else self.replies[since:]
        return [reply.message for reply in replies]

    def match_values(self) -> tuple[int, ...]:
        """Effective MR1..MR6 now (PWM counts at 25 MHz)."""
        values = self.pwm.match_values()
        return tuple(values[channel] for channel in CHANNELS)

    def pulse_widths_us(self) -> tuple[Fraction, ...]:
        """Servo pulse widths now (us) from the effective match values (0 when disabled)."""
        enabled = self.pwm.enabled_mask()
        return tuple(
            self.pwm.pulse_width_us(channel) if enabled >> channel & 1 else Fraction(0)
            for channel in CHANNELS
        )

    def outputs_enabled(self) -> bool:
        """All six servo outputs enabled (PWM on)."""
        return self.pwm.enabled_mask() == sum(1 << channel for channel in CHANNELS)

    def led(self) -> bool:
        """The status LED is lit now."""
        return self.gpio.level(LED_PIN)

    def state(self) -> SharedState:
        """The firmware's global variables now (read outside the mutex: between events)."""
        return self.firmware.g

    def joints(self) -> JointAngles:
        """The commanded joint angles (centidegrees; q5 mm)."""
        return self.firmware.g.joints

    def pose(self) -> Pose:
        """The commanded Cartesian pose (mm, degrees)."""
        return self.firmware.g.pose
