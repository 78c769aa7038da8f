"""The fixed-point configuration of the kinematics: profiles, tables, rounding knobs, user C.

One value type, :class:`KinematicsConfig`, selects how the firmware's maths is computed,
everywhere: on the emulated board (the scalar port, firmware/kinematic.py and the angle ->
match conversion of firmware/pwm.py), in scenarios and goldens, and in the vectorised sweeps
(al5d_fw.analysis). Each field defaults to the firmware as built; then every result is
today's firmware, byte for byte.

- ``sine``, ``atan``: the profiles of al5d_fw.fixmath (``cmsis-cubic``/``cmsis-linear``,
  ``lerp``/``nolerp``).
- ``sine_table`` / ``atan_table``: a user's table (al5d_fw.fixmath.table_file) in place of
  the generated one; the sine table belongs to the ``sine`` profile (259 or 513 entries).
- ``angles``: ``round`` (the firmware's DECISION) or ``truncate``: the angle conversions
  deg -> bam ``(deg 8192 +- 45) / 90``, cd -> bam ``(cd 2048 +- 1125) / 2250`` and
  bam -> cd ``(bam 1125 + 512) >> 10`` without their rounding terms.
- ``products``: ``round`` or ``floor``: the rounding terms added before the shifts of the
  Q15 products (wrist point: ``+ 128``, ``+ 2^15``, ``+ 256``; forward kinematics:
  ``+ 64``, ``+ 2^14``) dropped.
- ``atan_bits``: the scale 2^bits of the float32 fractions passed to atan2Lookup for
  gamma and delta (18, Q18, in the firmware; 4..18, since 1.0 2^bits must stay < 2^19).
- ``pwm``: ``truncate`` (C division, the firmware) or ``nearest`` (half away from zero)
  for the angle -> match value division of Table 5.
- ``c_sources`` (and ``cflags``): the user's C files (al5d_fw.user_c), compiled against
  crosscheck.h; whichever of the header's routines they define replace the port's. How
  they are built and run, ``cc`` (the compiler) and ``c_timeout`` (seconds per call),
  is no part of the configuration's identity (equality, spec, trace header).

A configuration is written as a spec string (:func:`parse_config`, :meth:`~KinematicsConfig.spec`):
comma-separated ``key=value`` items with the keys of :data:`KEYS`, a ``SINE/ATAN`` shorthand
(``cmsis-linear/nolerp``) or a bare profile name (``cmsis-linear``, ``nolerp``); ``default``
or an empty string is the firmware. ``c=FILE.c+FILE2.c`` names C sources; an empty value
(``c=``, ``angles=``) puts that key back to the firmware's choice (``c=`` drops ``cflags``
too), which matters where a spec is laid over another configuration (:func:`overlay_config`,
e.g. a scenario's own).

:class:`Routines` is the scalar port's side of a configuration: the primitive routines and
constants the kinematics run on, resolved once (:func:`port_routines`).
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from functools import cache
from pathlib import Path
from typing import Literal, cast

from al5d_fw.errors import Al5dError
from al5d_fw.firmware.common import (
    bam_to_cd,
    bam_to_cd_truncated,
    cd_to_bam,
    cd_to_bam_truncated,
    deg_to_bam,
    deg_to_bam_truncated,
)
from al5d_fw.firmware.pwm import match_value, match_value_nearest
from al5d_fw.fixmath import (
    ATAN_PROFILES,
    SINE_PROFILES,
    AtanProfile,
    SineProfile,
    atan2_lookup_kernel,
    sin_q15_kernel,
    sqrt_f32_kernel,
)
from al5d_fw.fixmath.c_float import f32
from al5d_fw.fixmath.sine import QUARTER_TURN, TURN_MASK
from al5d_fw.fixmath.table_file import Table, TableKind, load_table
from al5d_fw.input_file import read_capped

AngleRounding = Literal["round", "truncate"]
ProductRounding = Literal["round", "floor"]
PwmRounding = Literal["truncate", "nearest"]

ATAN_BITS_RANGE = (4, 18)
"""Allowed atan_bits, inclusive."""

KEYS = (
    "sine",
    "atan",
    "sine-table",
    "atan-table",
    "angles",
    "products",
    "atan-bits",
    "pwm",
    "c",
    "cflags",
)
"""The keys of a spec string, in the order :meth:`KinematicsConfig.spec` writes them."""

_CHOICES: dict[str, tuple[str, ...]] = {
    "sine": SINE_PROFILES,
    "atan": ATAN_PROFILES,
    "angles": ("round", "truncate"),
    "products": ("round", "floor"),
    "pwm": ("truncate", "nearest"),
}
_FIELDS = {
    "sine": "sine",
    "atan": "atan",
    "sine-table": "sine_table",
    "atan-table": "atan_table",
    "angles": "angles",
    "products": "products",
    "atan-bits": "atan_bits",
    "pwm": "pwm",
    "c": "c_sources",
    "cflags": "cflags",
}
"""Spec key -> KinematicsConfig field."""
MAX_C_SOURCE_BYTES = 16 << 20
"""The largest C file a configuration names (bytes); larger is refused before compiling."""
DEFAULT_C_TIMEOUT_S = 10.0
"""Seconds one call into the user's C may take before it counts as an endless loop."""
C_SEPARATOR = "+"
"""Separates the files of ``c=A.c+B.c``."""


class ConfigError(Al5dError, ValueError):
    """A configuration that cannot be used (unknown key, bad value, unreadable file)."""


@dataclass(frozen=True, slots=True)
class CSource:
    """One of the user's C files: its path (absolute) and the SHA-256 of its bytes (hex)."""

    path: Path
    sha256: str

    @property
    def name(self) -> str:
        """The file name, as the trace header gives it."""
        return self.path.name


def c_source(path: Path | str, base_dir: Path | None = None) -> CSource:
    """Read a C file (relative paths from ``base_dir``, else the working directory) and hash
    it; ConfigError naming the file if it cannot be read."""
    full = Path(path)
    if base_dir is not None and not full.is_absolute():
        full = base_dir / full
    try:
        data = read_capped(full, MAX_C_SOURCE_BYTES)
    except OSError as error:
        raise ConfigError(f"{full}: cannot read the C file: {error.strerror or error}") from None
    if data is None:
        raise ConfigError(f"{full}: larger than {MAX_C_SOURCE_BYTES} bytes, not a C file")
    return CSource(full.resolve(), hashlib.sha256(data).hexdigest())


@dataclass(frozen=True, slots=True)
class KinematicsConfig:
    """One fixed-point configuration of the kinematics (see the module docstring)."""

    sine: SineProfile = "cmsis-cubic"
    atan: AtanProfile = "lerp"
    sine_table: Table | None = None
    atan_table: Table | None = None
    angles: AngleRounding = "round"
    products: ProductRounding = "round"
    atan_bits: int = 18
    pwm: PwmRounding = "truncate"
    c_sources: tuple[CSource, ...] = ()
    cflags: str = ""
    cc: str | None = field(default=None, compare=False)
    c_timeout: float = field(default=DEFAULT_C_TIMEOUT_S, compare=False)

    def __post_init__(self) -> None:
        if self.sine not in SINE_PROFILES:
            raise ConfigError(f"unknown sine profile {self.sine!r}")
        if self.atan not in ATAN_PROFILES:
            raise ConfigError(f"unknown atan profile {self.atan!r}")
        if self.sine_table is not None and self.sine_table.kind != self.sine:
            raise ConfigError(
                f"{self.sine_table.source}: a {self.sine_table.kind} table does not fit "
                f"the {self.sine} sine"
            )
        if self.atan_table is not None and self.atan_table.kind != "atan":
            raise ConfigError(f"{self.atan_table.source}: not an atan table")
        low, high = ATAN_BITS_RANGE
        if not low <= self.atan_bits <= high:
            raise ConfigError(f"atan-bits {self.atan_bits} is outside {low}..{high}")
        if self.cflags and not self.c_sources:
            raise ConfigError(f"cflags {self.cflags!r} without C sources (c=FILE.c)")
        if "," in self.cflags:
            raise ConfigError(f"cflags {self.cflags!r}: a comma cannot be written in a spec")

    @property
    def profile(self) -> str:
        """The fixmath profiles: ``<sine>/<atan>``."""
        return f"{self.sine}/{self.atan}"

    @property
    def uses_c(self) -> bool:
        """True when C sources are part of the configuration."""
        return bool(self.c_sources)

    def spec(self) -> str:
        """The spec string of this configuration (parse_config gives it back)."""
        return ",".join([f"sine={self.sine}", f"atan={self.atan}", *self._items(_path_text)])

    def label(self) -> str:
        """A short name: ``<sine>/<atan>``, then every other setting that differs from
        the firmware, files by name (``cmsis-cubic/lerp,c=atan2.c``)."""
        return ",".join([self.profile, *self._items(_name_text)])

    def describe(self) -> str:
        """What the trace header says (``# fixmath: ...``): :meth:`label`, then
        ``; <file> sha256 <hex>`` for each table and C file."""
        hashes = [f"{name} sha256 {digest}" for name, digest in self.files()]
        return "; ".join([self.label(), *hashes])

    def files(self) -> list[tuple[str, str]]:
        """(file name, SHA-256) of every table file and C source, in spec order."""
        tables = [t for t in (self.sine_table, self.atan_table) if t is not None and t.sha256]
        named = [(Path(t.source).name, t.sha256) for t in tables]
        return named + [(c.name, c.sha256) for c in self.c_sources]

    def _items(self, path_text: Callable[[str], str]) -> list[str]:
        items = []
        for key, table in (("sine-table", self.sine_table), ("atan-table", self.atan_table)):
            if table is not None:
                items.append(f"{key}={path_text(table.source)}")
        for key in ("angles", "products", "atan-bits", "pwm"):
            value = getattr(self, _FIELDS[key])
            if value != getattr(DEFAULT_CONFIG, _FIELDS[key]):
                items.append(f"{key}={value}")
        if self.c_sources:
            paths = C_SEPARATOR.join(path_text(str(c.path)) for c in self.c_sources)
            items.append(f"c={paths}")
        if self.cflags:
            items.append(f"cflags={self.cflags}")
        return items


def _path_text(path: str) -> str:
    return path


def _name_text(path: str) -> str:
    return Path(path).name


DEFAULT_CONFIG = KinematicsConfig()
"""The firmware: cubic sine, interpolating atan2Lookup, every knob at its DECISION, no C."""


def _split(spec: str) -> dict[str, str]:
    """``key=value`` items (and the ``SINE/ATAN`` shorthand) of a spec string."""
    items: dict[str, str] = {}
    for raw in spec.split(","):
        item = raw.strip()
        if not item or item == "default":
            continue
        pairs: list[tuple[str, str]]
        if item in SINE_PROFILES:
            pairs = [("sine", item)]
        elif item in ATAN_PROFILES:
            pairs = [("atan", item)]
        elif "=" not in item and "/" in item:
            sine, _, atan = item.partition("/")
            pairs = [("sine", sine), ("atan", atan)]
        elif "=" in item:
            key, _, value = item.partition("=")
            pairs = [(key.strip(), value.strip())]
        else:
            raise ConfigError(f"{item!r}: expected key=value or SINE/ATAN")
        for key, value in pairs:
            if key not in KEYS:
                raise ConfigError(f"unknown key {key!r}; use one of {', '.join(KEYS)}")
            if key in items:
                raise ConfigError(f"{key!r} is given twice")
            if value and key in _CHOICES and value not in _CHOICES[key]:
                raise ConfigError(f"{key}={value!r}: choose one of {', '.join(_CHOICES[key])}")
            items[key] = value
    return items


def named_keys(spec: str) -> frozenset[str]:
    """The keys a spec string names (ConfigError for a bad spec)."""
    return frozenset(_split(spec))


def _value(key: str, text: str, sine: SineProfile, base_dir: Path | None) -> object:
    """The field value of one spec item (an empty text: the firmware's)."""
    if not text:
        return getattr(DEFAULT_CONFIG, _FIELDS[key])
    if key == "atan-bits":
        try:
            return int(text)
        except ValueError:
            raise ConfigError(f"atan-bits={text!r} is not an integer") from None
    if key in ("sine-table", "atan-table"):
        kind: TableKind = sine if key == "sine-table" else "atan"
        path = Path(text) if base_dir is None or Path(text).is_absolute() else base_dir / text
        try:
            return load_table(path.absolute(), kind)
        except ValueError as error:
            raise ConfigError(str(error)) from error
    if key == "c":
        return tuple(c_source(part, base_dir) for part in text.split(C_SEPARATOR))
    return text


def overlay_config(
    base: KinematicsConfig, spec: str, base_dir: Path | None = None
) -> KinematicsConfig:
    """``base`` with the items a spec names (module docstring); files are read here, relative
    paths from ``base_dir`` (else the working directory). ConfigError with the reason."""
    items = _split(spec)
    sine = cast(SineProfile, items["sine"] or DEFAULT_CONFIG.sine) if "sine" in items else base.sine
    changes = {_FIELDS[key]: _value(key, text, sine, base_dir) for key, text in items.items()}
    if changes.get("c_sources") == () and "cflags" not in items:
        changes["cflags"] = ""  # no C, no flags for it
    return replace(base, **changes)  # type: ignore[arg-type]


def parse_config(spec: str, base_dir: Path | None = None) -> KinematicsConfig:
    """A configuration from a spec string, laid over the firmware's (module docstring)."""
    return overlay_config(DEFAULT_CONFIG, spec, base_dir)


def with_c(
    config: KinematicsConfig,
    sources: Sequence[Path] = (),
    cflags: str | None = None,
    *,
    cc: str | None = None,
    timeout: float | None = None,
    base_dir: Path | None = None,
) -> KinematicsConfig:
    """``config`` with the C files ``sources`` (none: unchanged), ``cflags``, the compiler
    ``cc`` and the per-call ``timeout`` (seconds; each None: unchanged), as ``--c FILE.c ...
    --cflags FLAGS --cc CC --c-timeout S`` give them. ConfigError for an unreadable file
    or a timeout that is not a positive number."""
    changes: dict[str, object] = {}
    if sources:
        changes["c_sources"] = tuple(c_source(path, base_dir) for path in sources)
    if cflags is not None:
        changes["cflags"] = cflags.strip()
    if cc is not None:
        changes["cc"] = cc
    if timeout is not None:
        if not 0 < timeout < float("inf"):
            raise ConfigError(f"C timeout {timeout:g}: must be a positive number of seconds")
        changes["c_timeout"] = timeout
    return replace(config, **changes)  # type: ignore[arg-type]


def _profile_spec(text: str) -> str:
    """``SINE[/ATAN]`` as ``sine=SINE[,atan=ATAN]``."""
    sine, slash, atan = text.partition("/")
    return f"sine={sine}" + (f",atan={atan}" if slash else "")


def parse_profile(text: str) -> tuple[SineProfile, AtanProfile]:
    """(sine, atan) of ``SINE/ATAN`` (e.g. ``cmsis-linear/nolerp``) or of ``SINE`` alone
    (atan ``lerp``); ConfigError if either part is unknown or the text names anything else."""
    config = parse_config(_profile_spec(text))
    if replace(config, sine=DEFAULT_CONFIG.sine, atan=DEFAULT_CONFIG.atan) != DEFAULT_CONFIG:
        raise ConfigError(f"{text!r} is not SINE or SINE/ATAN")
    return config.sine, config.atan


def with_profile(
    config: KinematicsConfig, sine_text: str | None, atan: str | None = None
) -> KinematicsConfig:
    """``config`` with the profiles of ``--fixmath-profile SINE[/ATAN]`` and
    ``--atan-profile ATAN`` (either None: unchanged); ConfigError if unknown."""
    if sine_text:
        sine, named_atan = parse_profile(sine_text)
        config = replace(config, sine=sine, atan=named_atan if "/" in sine_text else config.atan)
    if atan:
        if atan not in ATAN_PROFILES:
            raise ConfigError(f"atan={atan!r}: choose one of {', '.join(ATAN_PROFILES)}")
        config = replace(config, atan=atan)
    return config


@dataclass(frozen=True, slots=True)
class Routines:
    """The scalar routines and constants the kinematics run on (one configuration).

    - ``sin``, ``cos``: Q15 of a binary angle reduced to one turn (0..0x7FFF); the port's
      cosine is ``sin((u + 0x2000) & 0x7FFF)`` (eq. 21).
    - ``atan2``: atan2Lookup(x, y), binary angle 0..0x7FFF.
    - ``sqrt``: arm_sqrt_f32 of a float32: (status, float32 root), float32 values in Python
      floats (al5d_fw.fixmath.c_float).
    - ``deg_to_bam``, ``cd_to_bam``, ``bam_to_cd``: the angle conversions (knob ``angles``).
    - ``rounding``: 1 when the Q15 products are rounded (``+ 2^(k-1)`` before ``>> k``),
      0 for ``products=floor``.
    - ``atan_scale``: 2^atan_bits (a float32 value), the scale of gamma's and delta's
      fractions.
    - ``match_value``: PWM match counts of (joint, value) (knob ``pwm``).
    """

    sin: Callable[[int], int]
    cos: Callable[[int], int]
    atan2: Callable[[int, int], int]
    sqrt: Callable[[float], tuple[int, float]]
    deg_to_bam: Callable[[int], int]
    cd_to_bam: Callable[[int], int]
    bam_to_cd: Callable[[int], int]
    rounding: int
    atan_scale: float
    match_value: Callable[[int, int], int]


def cosine_of(sin: Callable[[int], int]) -> Callable[[int], int]:
    """cos(u) = sin((u + pi/2) & 0x7FFF) (thesis eq. 21) on a reduced angle u."""

    def cos(u: int) -> int:
        return sin((u + QUARTER_TURN) & TURN_MASK)

    return cos


_ANGLE_CONVERSIONS: Mapping[str, tuple[Callable[[int], int], ...]] = {
    "round": (deg_to_bam, cd_to_bam, bam_to_cd),
    "truncate": (deg_to_bam_truncated, cd_to_bam_truncated, bam_to_cd_truncated),
}


@cache
def port_routines(config: KinematicsConfig = DEFAULT_CONFIG) -> Routines:
    """The port's routines for ``config``'s profiles, tables and knobs (its C sources aside:
    al5d_fw.user_c puts the user's routines in their place). Cached per configuration."""
    sine_values = None if config.sine_table is None else config.sine_table.values
    atan_values = None if config.atan_table is None else config.atan_table.values
    sin = sin_q15_kernel(config.sine, sine_values)
    deg_to_bam_fn, cd_to_bam_fn, bam_to_cd_fn = _ANGLE_CONVERSIONS[config.angles]
    return Routines(
        sin=sin,
        cos=cosine_of(sin),
        atan2=atan2_lookup_kernel(config.atan, atan_values),
        sqrt=sqrt_f32_kernel,
        deg_to_bam=deg_to_bam_fn,
        cd_to_bam=cd_to_bam_fn,
        bam_to_cd=bam_to_cd_fn,
        rounding=1 if config.products == "round" else 0,
        atan_scale=f32(1 << config.atan_bits),
        match_value=match_value if config.pwm == "truncate" else match_value_nearest,
    )


DEFAULT_ROUTINES = port_routines()
"""The firmware's own routines."""
