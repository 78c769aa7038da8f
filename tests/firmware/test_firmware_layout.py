"""The firmware's module layout: the shared header (common_h), no import cycle, and the
deprecated aliases of moved names."""

from __future__ import annotations

from pathlib import Path

import pytest

import al5d_fw.firmware
from al5d_fw.firmware import common_h, main, pwm, pwm_driver

FIRMWARE = Path(al5d_fw.firmware.__file__).parent


def test_main_reexports_the_header_names() -> None:
    for name in ("FirmwareConfig", "DEFAULT_CONFIG", "Firmware", "Hardware", "Tasks"):
        assert getattr(main, name) is getattr(common_h, name)


def test_no_type_checking_import_cycle_is_left_in_firmware() -> None:
    offenders = [p.name for p in FIRMWARE.glob("*.py") if "TYPE_CHECKING" in p.read_text()]
    assert offenders == []


def test_pwm_names_moved_to_the_driver_keep_a_deprecated_alias() -> None:
    with pytest.deprecated_call():
        assert pwm.PWM_Init is pwm_driver.PWM_Init  # type: ignore[attr-defined]
    with pytest.raises(AttributeError):
        pwm.not_a_name  # type: ignore[attr-defined]  # noqa: B018
