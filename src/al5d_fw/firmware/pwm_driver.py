"""pwm.c, its driver part: PWM1 through :mod:`al5d_fw.mcu` and SpeedControlTimer's callback.

:func:`PWM_Init`, :func:`PWM_SetMatch`, :func:`PWMOn` / :func:`PWMOff` (the PCR output
enables) and :func:`vSpeedControlTimerCallback`, SpeedControlTimer's callback in "Tmr Svc".
These work on the globals of :mod:`al5d_fw.firmware.common_h` (Common.h), which itself needs
pwm.c's calibration (:mod:`al5d_fw.firmware.pwm`, through the kinematics and the start
values): hence two modules for the one C file, one below Common.h and one above it.

Match values are PWM1 match register counts at 25 MHz (the cycle is MR0 = 500 000 counts,
20 ms).
"""

from __future__ import annotations

from al5d_fw.firmware.common import LedState, SpeedMode
from al5d_fw.firmware.common_h import Firmware
from al5d_fw.firmware.pwm import MR0_CYCLE, ramp_advance, ramp_steps, speed_counts
from al5d_fw.mcu import CHANNELS
from al5d_fw.mcu.pwm import MCR_MR0_RESET, TCR_COUNTER_ENABLE, TCR_COUNTER_RESET, TCR_PWM_ENABLE
from al5d_fw.rtos.calls import TaskBody
from al5d_fw.rtos.timers import Timer

PCR_OUTPUTS = 0x3F << 9
"""PWM1PCR PWMENA1..6: all six servo outputs enabled."""
LER_CHANNELS = 0x7E
"""PWM1LER bits 1..6: latch MR1..MR6 at the next cycle start."""


def PWM_SetMatch(fw: Firmware, matches: tuple[int, ...]) -> None:  # noqa: N802
    """Write MR1..MR6 (PWM counts) and their latch enables; they take effect at the next
    PWM cycle start."""
    pwm = fw.hw.pwm
    for channel, value in zip(CHANNELS, matches, strict=True):
        pwm.write_mr(channel, value)
    pwm.write_ler(LER_CHANNELS)


def PWM_Init(fw: Firmware) -> None:  # noqa: N802
    """PWM1 at 50 Hz in PWM mode (PR 0: 25 MHz counts, MR0 = 500 000 resets the counter),
    MR1..MR6 at the actual match values, outputs disabled (servos off until PWMON)."""
    pwm = fw.hw.pwm
    pwm.write_tcr(TCR_COUNTER_RESET)
    pwm.write_pr(0)
    pwm.write_mr(0, MR0_CYCLE)
    pwm.write_mcr(MCR_MR0_RESET)
    for channel, value in zip(CHANNELS, fw.g.pwm_actual, strict=True):
        pwm.write_mr(channel, value)
    pwm.write_ler(LER_CHANNELS | 1)
    pwm.write_pcr(0)
    pwm.write_tcr(TCR_COUNTER_ENABLE | TCR_PWM_ENABLE)


def PWMOn(fw: Firmware) -> None:  # noqa: N802
    """Enable the six servo outputs (the caller holds the mutex)."""
    fw.hw.pwm.write_pcr(PCR_OUTPUTS)
    fw.g.pwm_on = True


def PWMOff(fw: Firmware) -> None:  # noqa: N802
    """Disable the six servo outputs: the pins stay low, the servos go limp (mutex held)."""
    fw.hw.pwm.write_pcr(0)
    fw.g.pwm_on = False


def vSpeedControlTimerCallback(fw: Firmware, timer: Timer) -> TaskBody:  # noqa: N802
    """SpeedControlTimer, every 20 ms in "Tmr Svc" (Fig. 25, eq. 23).

    Takes the mutex with block time 0 and skips this period if another task holds it
    (REFERENCE.md 2 DECISION). On FIRSTMULTI / FIRSTSINGLE it computes the steps; until the
    arm has arrived it moves every actual match value one step toward its target and writes
    the match registers. A pending PWMOFF (armed with the start position's targets)
    switches the outputs off once the arm has arrived.
    """
    if not (yield fw.xMutex.take(0)):
        return
    g = fw.g
    if g.speed_mode is not SpeedMode.RUN:
        multi = g.speed_mode is SpeedMode.FIRSTMULTI
        g.pwm_step = ramp_steps(g.pwm_target, g.pwm_actual, speed_counts(g.speed), multi)
        g.speed_mode = SpeedMode.RUN
    if g.pwm_actual != g.pwm_target:
        g.pwm_actual = tuple(map(ramp_advance, g.pwm_actual, g.pwm_target, g.pwm_step))
        PWM_SetMatch(fw, g.pwm_actual)
    if g.pwm_off_pending and g.pwm_actual == g.pwm_target:
        PWMOff(fw)
        g.pwm_off_pending = False
        g.led = LedState.OFF
    yield fw.xMutex.give()
