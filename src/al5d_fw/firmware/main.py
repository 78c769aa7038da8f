"""main.c: the firmware's start-up (thesis Fig. 21) and the task set.

:func:`main` is the reset handler's C ``main()``: system init, the mutex, the semaphores and
the queue, the heap calibration allocation, PWM, LED and UART init, the tasks LEDB, SCOM,
MAIN, AUTO (task numbers 1..4 of Fig. 28), SpeedControlTimer, then the scheduler (IDLE 5,
Tmr Svc 6). The types it creates, :class:`FirmwareConfig` (every firmware DECISION),
:class:`Hardware`, :class:`Tasks` and :class:`Firmware`, are Common.h's
(:mod:`al5d_fw.firmware.common_h`), imported here for main() and for the users of this module.

Times are CPU cycles at 100 MHz (100 000 per tick) or ticks (1 ms) as each field says.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TypeVar

from al5d_fw.errors import Al5dError
from al5d_fw.firmware.common_h import DEFAULT_CONFIG, Firmware, FirmwareConfig, Hardware, Tasks
from al5d_fw.firmware.kinematic import Kinematics, PortKinematics
from al5d_fw.firmware.led import LED_Init, LEDTask
from al5d_fw.firmware.pwm_driver import PWM_Init, vSpeedControlTimerCallback
from al5d_fw.firmware.robot_control import AutModeTask, MainControlTask
from al5d_fw.firmware.serial_com import SerialCOMTask, UART_Init
from al5d_fw.protocol import DEFAULT_PROFILE, WireProfile
from al5d_fw.rtos.calls import TaskBody
from al5d_fw.rtos.kernel import Kernel
from al5d_fw.rtos.tcb import TCB

__all__ = [
    "DEFAULT_CONFIG",
    "Firmware",
    "FirmwareConfig",
    "FirmwareStartError",
    "Hardware",
    "Tasks",
    "main",
]


class FirmwareStartError(Al5dError, RuntimeError):
    """An object or task could not be created at start-up (the heap is too small)."""


HandleT = TypeVar("HandleT")


def _created(what: str, handle: HandleT | None) -> HandleT:
    if handle is None:
        raise FirmwareStartError(f"{what}: out of FreeRTOS heap")
    return handle


def main(
    kernel: Kernel,
    hw: Hardware,
    config: FirmwareConfig = DEFAULT_CONFIG,
    profile: WireProfile = DEFAULT_PROFILE,
    kinematics: Kinematics | None = None,
) -> Firmware:
    """Start-up in the order of Fig. 21, ending with vTaskStartScheduler; the firmware.

    ``kinematics``: the linked kinematics (default: the port on ``config.math``, which must
    then name no C sources: the board opens those, al5d_fw.user_c). Takes no virtual time:
    the first task runs at the cycle the kernel's clock shows.
    """
    if kinematics is None:
        if config.math.uses_c:
            raise ValueError("a C configuration needs its kinematics opened (al5d_fw.user_c)")
        kinematics = PortKinematics(config.math)
    objects = (
        _created("xMutex", kernel.mutex_create("xMutex")),
        _created("SemaphoreCOM", kernel.semaphore_create_binary("SemaphoreCOM")),
        _created("SemaphoreStartAut", kernel.semaphore_create_binary("SemaphoreStartAut")),
        _created(
            "xSerialReceive", kernel.queue_create(config.serial_queue_length, 1, "xSerialReceive")
        ),
    )
    if config.heap_calibration_bytes:
        _created("calibration", kernel.heap.malloc(config.heap_calibration_bytes))
    fw = Firmware(kernel, hw, config, profile, objects, kinematics)
    PWM_Init(fw)
    LED_Init(fw)
    UART_Init(fw)

    def task(body: Callable[[Firmware], TaskBody], name: str, words: int, prio: int) -> TCB:
        return _created(name, kernel.create_task(lambda: body(fw), name, words, prio))

    fw.tasks = Tasks(
        LEDB=task(LEDTask, "LEDB", 64, 1),
        SCOM=task(SerialCOMTask, "SCOM", 256, 4),
        MAIN=task(MainControlTask, "MAIN", 128, 3),
        AUTO=task(AutModeTask, "AUTO", 128, 2),
    )
    timer = _created(
        "SpeedControlTimer",
        kernel.timer_create(
            "SpeedControlTimer",
            config.speed_timer_period,
            True,
            lambda timer: vSpeedControlTimerCallback(fw, timer),
        ),
    )
    kernel.run_call(kernel.timers.start(timer, 0))
    if not kernel.start_scheduler():
        raise FirmwareStartError("vTaskStartScheduler: out of FreeRTOS heap")
    return fw
