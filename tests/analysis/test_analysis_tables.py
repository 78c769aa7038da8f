"""Table files (al5d_fw.fixmath.table_file), whole-domain lookup tables
(al5d_fw.analysis.tables) and the configurations built on them (al5d_fw.firmware.fixed_point)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from al5d_fw.analysis.kinematic_np import VectorKinematics
from al5d_fw.analysis.tables import atan_lut, sine_lut, sine_on_table
from al5d_fw.firmware.fixed_point import (
    DEFAULT_CONFIG,
    ConfigError,
    KinematicsConfig,
    named_keys,
    overlay_config,
    parse_config,
    parse_profile,
    port_routines,
    with_profile,
)
from al5d_fw.fixmath import atan2_lookup, sin_q15
from al5d_fw.fixmath.table_file import Table, TableFileError, load_table, parse_table
from al5d_fw.fixmath.tables import ATAN_LIST, SINE_CUBIC_LIST, SINE_LINEAR_LIST

FIRMWARE_TABLES = {
    "cmsis-cubic": SINE_CUBIC_LIST,
    "cmsis-linear": SINE_LINEAR_LIST,
    "atan": ATAN_LIST,
}
EVERY_INT16 = np.arange(-32768, 32768, dtype=np.int32)


@pytest.mark.parametrize("profile", ["cmsis-cubic", "cmsis-linear"])
def test_sine_on_the_firmware_table_is_fixmath_on_every_int16(profile: str) -> None:
    table = Table(profile, FIRMWARE_TABLES[profile], "firmware")  # type: ignore[arg-type]
    want = sin_q15(EVERY_INT16, profile)  # type: ignore[arg-type]
    assert np.array_equal(sine_on_table(table, EVERY_INT16), want)
    assert np.array_equal(sine_lut(profile), want[32768:])  # type: ignore[arg-type]
    assert np.array_equal(sine_lut(profile, table), want[32768:])  # type: ignore[arg-type]


@pytest.mark.parametrize("profile", ["lerp", "nolerp"])
def test_atan_on_the_firmware_table_is_fixmath(profile: str) -> None:
    table = Table("atan", ATAN_LIST, "firmware")
    assert np.array_equal(atan_lut(profile, table), atan_lut(profile))  # type: ignore[arg-type]
    t = np.arange(4096, dtype=np.int32)
    x = np.full(4096, 4096, dtype=np.int32)
    assert np.array_equal(atan_lut(profile), atan2_lookup(x, t, profile))  # type: ignore[arg-type]


def test_one_changed_cubic_entry_changes_only_its_neighbourhood() -> None:
    values = list(SINE_CUBIC_LIST)
    values[100] += 1
    changed = sine_on_table(Table("cmsis-cubic", tuple(values), "x"), EVERY_INT16)
    differs = EVERY_INT16[changed != sin_q15(EVERY_INT16)]
    # S[100] is sample a, b, c or d of the segments n = 97..100 (angles 97*128-127 ..)
    assert differs.size > 0
    assert differs.min() > 96 * 128 and differs.max() < 101 * 128


def test_parse_table_accepts_a_c_initializer(tmp_path: Path) -> None:
    body = ", ".join(str(v) for v in ATAN_LIST[:-1])
    text = f"// atan table\nstatic const uint16_t T[130] = {{ {body},\n 0x{ATAN_LIST[-1]:X} }};\n"
    path = tmp_path / "atan.txt"
    path.write_text(text, encoding="utf-8")
    assert load_table(path, "atan").values == ATAN_LIST
    numbers = "\n".join(f"{v}  # entry {k}" for k, v in enumerate(SINE_LINEAR_LIST))
    assert parse_table(numbers, "cmsis-linear").values == SINE_LINEAR_LIST


@pytest.mark.parametrize(
    ("text", "kind", "message"),
    [
        ("1 2 3", "atan", "3 values, the atan table has 130"),
        ("1 2 x3", "atan", "line 1: 'x3' is not an integer"),
        ("\n\n-1", "atan", "line 3: -1 is outside 0..65535"),
        ("40000", "cmsis-cubic", "line 1: 40000 is outside -32768..32767"),
        ("1.5", "cmsis-linear", "'1.5' is not an integer"),
    ],
)
def test_parse_table_errors(text: str, kind: str, message: str) -> None:
    with pytest.raises(TableFileError, match=message):
        parse_table(text, kind, "t.txt")  # type: ignore[arg-type]


def test_unreadable_table_files(tmp_path: Path) -> None:
    with pytest.raises(TableFileError, match="cannot read"):
        load_table(tmp_path / "missing.txt", "atan")
    binary = tmp_path / "binary.txt"
    binary.write_bytes(b"\xff\xfe\x00")
    with pytest.raises(TableFileError, match="cannot read"):
        load_table(binary, "atan")


def test_config_spec_round_trip(tmp_path: Path) -> None:
    path = tmp_path / "sine.txt"
    path.write_text(" ".join(map(str, SINE_LINEAR_LIST)), encoding="utf-8")
    spec = f"cmsis-linear/nolerp,sine-table={path},angles=truncate,atan-bits=12,pwm=nearest"
    config = parse_config(spec)
    assert config.sine == "cmsis-linear" and config.atan == "nolerp"
    assert config.sine_table is not None and config.sine_table.values == SINE_LINEAR_LIST
    assert parse_config(config.spec()) == config
    assert parse_config("default") == parse_config("") == DEFAULT_CONFIG
    assert DEFAULT_CONFIG.spec() == "sine=cmsis-cubic,atan=lerp"
    assert (
        config.label()
        == "cmsis-linear/nolerp,sine-table=sine.txt,angles=truncate,atan-bits=12,pwm=nearest"
    )
    assert config.describe() == f"{config.label()}; sine.txt sha256 {config.sine_table.sha256}"
    assert DEFAULT_CONFIG.describe() == "cmsis-cubic/lerp"
    routines = port_routines(parse_config("cmsis-linear"))
    assert [routines.sin(u) for u in range(0, 32768, 97)] == [
        sin_q15(u, "cmsis-linear") for u in range(0, 32768, 97)
    ]


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("sine=foo", "choose one of cmsis-cubic, cmsis-linear"),
        ("colour=red", "unknown key 'colour'"),
        ("atan=lerp,atan=nolerp", "given twice"),
        ("atan-bits=x", "not an integer"),
        ("atan-bits=19", "outside 4..18"),
        ("banana", "expected key=value or SINE/ATAN"),
        ("sine-table=/no/such/file", "cannot read the table file"),
    ],
)
def test_config_errors(spec: str, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        parse_config(spec)


def test_a_table_must_fit_its_profile(tmp_path: Path) -> None:
    path = tmp_path / "cubic.txt"
    path.write_text(" ".join(map(str, SINE_CUBIC_LIST)), encoding="utf-8")
    with pytest.raises(ConfigError, match="513"):
        parse_config(f"cmsis-linear,sine-table={path}")  # 259 values for the linear sine
    config = parse_config(f"sine-table={path}")
    with pytest.raises(ConfigError, match="does not fit"):
        with_profile(config, "cmsis-linear")


def test_profiles_and_overlays() -> None:
    assert parse_profile("cmsis-linear/nolerp") == ("cmsis-linear", "nolerp")
    assert parse_profile("cmsis-linear") == ("cmsis-linear", "lerp")
    with pytest.raises(ConfigError, match="not SINE or SINE/ATAN"):
        parse_profile("cmsis-linear,pwm=nearest")
    assert with_profile(DEFAULT_CONFIG, None, "nolerp").profile == "cmsis-cubic/nolerp"
    assert with_profile(DEFAULT_CONFIG, "cmsis-linear/nolerp").profile == "cmsis-linear/nolerp"
    assert named_keys("nolerp,angles=truncate") == {"atan", "angles"}
    assert named_keys("default") == frozenset()
    base = KinematicsConfig(sine="cmsis-linear", products="floor")
    assert overlay_config(base, "nolerp") == KinematicsConfig(
        "cmsis-linear", "nolerp", products="floor"
    )
    assert overlay_config(base, "products=") == KinematicsConfig(sine="cmsis-linear")
    assert overlay_config(base, "default") == base


def test_a_users_table_reaches_the_kinematics() -> None:
    values = list(ATAN_LIST)
    values[64] += 40  # 5 LSB more at atan(1/2)
    config = KinematicsConfig(atan_table=Table("atan", tuple(values), "x"))
    x = np.array([1000, 1000], dtype=np.int32)
    y = np.array([500, 10], dtype=np.int32)
    base, changed = VectorKinematics().atan2(x, y), VectorKinematics(config).atan2(x, y)
    assert (changed - base).tolist() == [5, 0]
