"""Common.h: what every task module includes: the configuration, the hardware, one boot.

The firmware's common header declares the kernel objects and the globals the tasks share;
here :class:`Firmware` is that one boot (kernel objects, globals, hardware, configuration),
:class:`FirmwareConfig` holds every firmware DECISION in one place (the wire rules live in
:class:`~al5d_fw.protocol.WireProfile`), :class:`Hardware` the peripherals and
:class:`Tasks` the task handles. main.c's start-up (:func:`al5d_fw.firmware.main.main`)
creates them; the task modules (SerialCOM.c, RobotControl.c, pwm.c, LED.c) import them from
here, so no firmware module imports main.

Times are CPU cycles at 100 MHz (100 000 per tick) or ticks (1 ms) as each field says.
A configuration the firmware cannot run is refused at construction (:data:`CONFIG_BOUNDS`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import NoReturn

from al5d_fw.firmware.common import START_JOINTS, START_POSE, Pose, SharedState
from al5d_fw.firmware.fixed_point import DEFAULT_CONFIG as DEFAULT_MATH
from al5d_fw.firmware.fixed_point import KinematicsConfig
from al5d_fw.firmware.kinematic import Kinematics
from al5d_fw.firmware.pwm import NEUTRAL_MATCHES
from al5d_fw.mcu import GpioPort, Pwm1, Uart3
from al5d_fw.mcu.uart import FIFO_DEPTH
from al5d_fw.protocol import WireProfile
from al5d_fw.protocol.profile import SPEED_RANGE
from al5d_fw.rtos.config import PORT_MAX_DELAY, FreeRTOSConfig
from al5d_fw.rtos.kernel import Kernel
from al5d_fw.rtos.queue import Queue
from al5d_fw.rtos.tcb import TCB

FIG28_STACK_PROFILE: Mapping[str, int] = MappingProxyType(
    {"SCOM": 70, "IDLE": 41, "LEDB": 37, "Tmr Svc": 67, "AUTO": 70, "MAIN": 64}
)
"""Stack high-water marks (words) vTaskList reports: the thesis's Fig. 28 (REFERENCE.md 3)."""


@dataclass(frozen=True)
class Bounds:
    """The values of one integer FirmwareConfig field the firmware can run: ``low``..``high``
    inclusive (``high`` None: no upper limit); ``what`` says what the field is, with its
    unit, and ``high_text`` names the upper limit in a message (default: the number)."""

    low: int
    high: int | None
    what: str
    high_text: str = ""

    def allowed(self) -> str:
        """``"1..16"`` or ``"at least 1"``."""
        return f"at least {self.low}" if self.high is None else f"{self.low}..{self.high}"

    def check(self, name: str, value: object) -> None:
        """Raise TypeError for a non-int, ValueError naming the field, the value and the
        allowed range for one outside it."""
        if isinstance(value, bool) or not isinstance(value, int):
            raise TypeError(f"FirmwareConfig.{name} must be an int, not {type(value).__name__}")
        rule = f"{self.what} must be {self.allowed()}"
        if value < self.low:
            raise ValueError(f"FirmwareConfig.{name} = {value} is below {self.low}: {rule}")
        if self.high is not None and value > self.high:
            limit = self.high_text or str(self.high)
            raise ValueError(f"FirmwareConfig.{name} {value} exceeds {limit}: {rule}")


_TICKS = (1, PORT_MAX_DELAY)
CONFIG_BOUNDS: Mapping[str, Bounds] = MappingProxyType(
    {
        "heap_calibration_bytes": Bounds(0, None, "the calibration allocation in bytes"),
        "serial_queue_length": Bounds(1, None, "the length of xSerialReceive in items"),
        "start_speed": Bounds(*SPEED_RANGE, "the start speed in percent"),
        "speed_timer_period": Bounds(*_TICKS, "SpeedControlTimer's period in ticks"),
        "led_period": Bounds(*_TICKS, "LEDTask's wake-up period in ticks"),
        "pause_poll": Bounds(*_TICKS, "a paused AutModeTask's polling period in ticks"),
        "ik_cycles": Bounds(0, None, "a CPU cost in cycles"),
        "fk_cycles": Bounds(0, None, "a CPU cost in cycles"),
        "angles_to_pwm_cycles": Bounds(0, None, "a CPU cost in cycles"),
        "uart_poll_cycles": Bounds(1, None, "the CPU cost of one busy-wait turn on THRE in cycles"),
        "uart_tx_chunk": Bounds(
            1, FIFO_DEPTH, "the bytes written per THRE", f"the {FIFO_DEPTH}-byte TX FIFO"
        ),
    }
)
"""What each integer FirmwareConfig field allows, and why: the start speed as the wire
profile's speeds (MoveTicks divides by it; a negative one ramps away from the target); the
periods are TickType_t counts (a timer period of 0 fails xTimerCreate's configASSERT, a delay
of 0 never blocks, so the task spins without time passing); a zero-cycle busy-wait turn
spins too; a queue of no items fails xQueueCreate; a TX chunk of 0 stops UARTSend, one
larger than the TX FIFO loses bytes; negative sizes and costs mean nothing. The start speed
against the profile's range is checked where both meet (the scenario format): the
configuration does not know the profile."""


@dataclass(frozen=True)
class FirmwareConfig:
    """Every firmware DECISION (docs/firmware.md lists them with their reasons).

    - ``kernel``: FreeRTOSConfig.h; ``stack_profile``: task name -> high-water mark (words).
    - ``heap_calibration_bytes``: the start-up allocation calibrated to Fig. 28's 3008 bytes
      (FREERTOS.md DECISION; 0 shows the bare figure, 3832).
    - ``serial_queue_length``: xSerialReceive items (1 byte each).
    - ``math``: the fixed-point configuration of the kinematics (profiles, tables, knobs,
      the user's C: al5d_fw.firmware.fixed_point).
    - ``start_pose``: the start position (REFERENCE.md 4); ``start_speed``: percent.
    - ``speed_timer_period``: SpeedControlTimer period, ticks; ``led_period``: LEDTask
      wake-up period, ticks; ``pause_poll``: how often a paused AutModeTask looks again, ticks.
    - ``ik_cycles``, ``fk_cycles``, ``angles_to_pwm_cycles``: CPU cost (Table 4: 105, 36 and
      28 us) of one inverse kinematics, one forward kinematics and one angles -> match values
      conversion of all six joints.
    - ``uart_poll_cycles``: CPU cost of one turn of the busy-wait loop on U3LSR.THRE while a
      reply is written (shorter than one character time, so the line never pauses).
    - ``uart_tx_chunk``: bytes written to U3THR per THRE (the TX FIFO depth).

    Each integer field must lie in its :data:`CONFIG_BOUNDS` (ValueError naming the field,
    the value and the range): start_speed 1..INT32_MAX percent, the three periods
    1..0xFFFFFFFF ticks, serial_queue_length and uart_poll_cycles at least 1, uart_tx_chunk
    1..16 bytes, heap_calibration_bytes and the three CPU costs at least 0.
    """

    kernel: FreeRTOSConfig = field(default_factory=FreeRTOSConfig)
    stack_profile: Mapping[str, int] = field(default_factory=lambda: FIG28_STACK_PROFILE)
    heap_calibration_bytes: int = 816
    serial_queue_length: int = 32
    math: KinematicsConfig = DEFAULT_MATH
    start_pose: Pose = START_POSE
    start_speed: int = 30
    speed_timer_period: int = 20
    led_period: int = 250
    pause_poll: int = 20
    ik_cycles: int = 10_500
    fk_cycles: int = 3_600
    angles_to_pwm_cycles: int = 2_800
    uart_poll_cycles: int = 16_000
    uart_tx_chunk: int = 16

    def __post_init__(self) -> None:
        if not isinstance(self.kernel, FreeRTOSConfig):
            kind = type(self.kernel).__name__
            raise TypeError(f"FirmwareConfig.kernel must be a FreeRTOSConfig, not {kind}")
        for name, bounds in CONFIG_BOUNDS.items():
            bounds.check(name, getattr(self, name))


DEFAULT_CONFIG = FirmwareConfig()
"""The emulator's firmware defaults."""


@dataclass(frozen=True)
class Hardware:
    """The peripherals the firmware drives, and NVIC_SystemReset (which never returns)."""

    pwm: Pwm1
    uart: Uart3
    gpio: GpioPort
    system_reset: Callable[[], NoReturn]


@dataclass
class Tasks:
    """The task handles xTaskCreate gives back (pxCreatedTask)."""

    LEDB: TCB
    SCOM: TCB
    MAIN: TCB
    AUTO: TCB


class Firmware:
    """One boot of the firmware: configuration, hardware, kernel objects and the globals.

    The attributes keep the C names: ``xMutex``, ``SemaphoreCOM``, ``SemaphoreStartAut``,
    ``xSerialReceive``; ``g`` is :class:`SharedState`; ``tasks`` the task handles;
    ``kinematics`` is kinematic.c and pwm.c's angle -> match conversion as linked: the port
    on ``config.math``, or the user's C (al5d_fw.user_c).
    """

    def __init__(
        self,
        kernel: Kernel,
        hw: Hardware,
        config: FirmwareConfig,
        profile: WireProfile,
        objects: tuple[Queue, Queue, Queue, Queue],
        kinematics: Kinematics,
    ) -> None:
        self.kernel = kernel
        self.hw = hw
        self.config = config
        self.profile = profile
        self.kinematics = kinematics
        self.xMutex, self.SemaphoreCOM, self.SemaphoreStartAut, self.xSerialReceive = objects
        self.g = SharedState(
            pose=config.start_pose,
            joints=START_JOINTS,
            joint_request=START_JOINTS,
            speed=config.start_speed,
            pwm_target=NEUTRAL_MATCHES,
            pwm_actual=NEUTRAL_MATCHES,
        )
        self.tasks: Tasks | None = None
