"""The names of crosscheck.h and the profile codes, without importing the firmware (the child
process and the command line's parser stay cheap)."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from al5d_fw.firmware.fixed_point import KinematicsConfig

NAMES = (
    "twin_init",
    "twin_sin_q15_cubic",
    "twin_cos_q15_cubic",
    "twin_sin_q15_linear",
    "twin_cos_q15_linear",
    "twin_atan2_lookup",
    "twin_atan2_lookup_nolerp",
    "twin_sqrt_f32",
    "twin_pwm_match",
    "twin_kin_inverse",
    "twin_kin_forward",
)
"""The functions of crosscheck.h."""
IK, FK = "twin_kin_inverse", "twin_kin_forward"
"""The header's kinematics: each replaces the port's (and every routine the port's calls)."""
SQRT, PWM = "twin_sqrt_f32", "twin_pwm_match"
SINE_CODES = {"cmsis-cubic": 0, "cmsis-linear": 1}
ATAN_CODES = {"lerp": 0, "nolerp": 1}
"""The profile arguments of twin_kin_inverse / twin_kin_forward (crosscheck.h)."""


def sine_names(config: KinematicsConfig) -> tuple[str, str]:
    """The header's sine and cosine of the configuration's sine profile."""
    flavour = "cubic" if config.sine == "cmsis-cubic" else "linear"
    return f"twin_sin_q15_{flavour}", f"twin_cos_q15_{flavour}"


def atan_name(config: KinematicsConfig) -> str:
    """The header's atan2Lookup of the configuration's atan profile."""
    return "twin_atan2_lookup" if config.atan == "lerp" else "twin_atan2_lookup_nolerp"


def inverse_routines(config: KinematicsConfig) -> frozenset[str]:
    """The header's routines an inverse kinematics of ``config`` may call."""
    return frozenset({*sine_names(config), atan_name(config), SQRT, IK})


def forward_routines(config: KinematicsConfig) -> frozenset[str]:
    """The header's routines a forward kinematics of ``config`` may call."""
    return frozenset({*sine_names(config), FK})
