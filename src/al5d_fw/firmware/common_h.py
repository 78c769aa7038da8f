"""Common.h: what every task module includes: the configuration, the hardware, one boot.

The firmware's common header declares the kernel objects and the globals the tasks share;
here :class:`Firmware` is that one boot (kernel objects, globals, hardware, configuration),
:class:`FirmwareConfig` holds every firmware DECISION in one place (the wire rules live in
:class:`~al5d_fw.protocol.WireProfile`), :class:`Hardware` the peripherals and
:class:`Tasks` the task handles. main.c's start-up (:func:`al5d_fw.firmware.main.main`)
creates them; the task modules (SerialCOM.c, RobotControl.c, pwm.c, LED.c) import them from
here, so no firmware module imports main.

Times are CPU cycles at 100 MHz (100 000 per tick) or ticks (1 ms) as each field says.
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
from al5d_fw.protocol import WireProfile
from al5d_fw.rtos.config import FreeRTOSConfig
from al5d_fw.rtos.kernel import Kernel
from al5d_fw.rtos.queue import Queue
from al5d_fw.rtos.tcb import TCB

FIG28_STACK_PROFILE: Mapping[str, int] = MappingProxyType(
    {"SCOM": 70, "IDLE": 41, "LEDB": 37, "Tmr Svc": 67, "AUTO": 70, "MAIN": 64}
)
"""Stack high-water marks (words) vTaskList reports: the thesis's Fig. 28 (REFERENCE.md 3)."""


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
