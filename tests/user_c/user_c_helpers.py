"""Helpers of the user-C tests: the C twin as "the user's C", altered copies of it, kinematics
opened once per configuration."""

from __future__ import annotations

from pathlib import Path

from al5d_fw.firmware.fixed_point import KinematicsConfig, with_c
from al5d_fw.firmware.kinematic import Kinematics
from al5d_fw.user_c.runtime import open_kinematics

TWIN = Path(__file__).resolve().parents[1] / "c_twin"
FIXMATH_C = TWIN / "al5d_fixmath.c"
KINEMATIC_C = TWIN / "al5d_kinematic.c"
TWIN_SOURCES = (FIXMATH_C, KINEMATIC_C)
"""The whole twin: every routine of crosscheck.h."""


def altered_twin(directory: Path, old: str, new: str) -> Path:
    """A copy of the twin's fixmath file (with its headers) in ``directory`` with ``old``
    replaced by ``new`` (exactly once)."""
    text = FIXMATH_C.read_text(encoding="utf-8")
    assert text.count(old) == 1, old
    for header in TWIN.glob("*.h"):
        (directory / header.name).write_text(header.read_text(encoding="utf-8"), encoding="utf-8")
    out = directory / FIXMATH_C.name
    out.write_text(text.replace(old, new), encoding="utf-8")
    return out


class OpenKinematics:
    """Kinematics opened once per configuration and shared by the tests of a module."""

    def __init__(self) -> None:
        self._open: dict[KinematicsConfig, Kinematics] = {}

    def __call__(self, config: KinematicsConfig) -> Kinematics:
        if config not in self._open:
            self._open[config] = open_kinematics(config)
        return self._open[config]

    def close(self) -> None:
        for kinematics in self._open.values():
            kinematics.close()


def twin_config(
    base: KinematicsConfig, sources: tuple[Path, ...] = TWIN_SOURCES
) -> KinematicsConfig:
    """``base`` with the twin's C sources."""
    return with_c(base, sources)
