"""The fixed-point configuration options of the commands: ``--config SPEC``, ``--c FILE.c
...``, ``--cc CC``, ``--cflags FLAGS``, ``--c-timeout SECONDS``.

Building the parser imports nothing but argparse; :func:`math_from_args` reads the files.
``--cflags -DX`` (a value that starts with a dash) works: the command line's entry point
joins ``--cflags`` and its value before argparse sees them (:func:`join_option_values`).
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from al5d_fw.firmware.fixed_point import KinematicsConfig

CONFIG_HELP = (
    "fixed-point configuration: comma-separated KEY=VALUE (sine, atan, sine-table=FILE, "
    "atan-table=FILE, angles=round|truncate, products=round|floor, atan-bits=4..18, "
    "pwm=truncate|nearest, c=FILE.c+FILE2.c, cflags=FLAGS) or SINE/ATAN; 'default' is "
    "the firmware"
)
VALUE_OPTIONS = ("--cflags",)
"""Options whose value may start with a dash (compiler flags)."""


def join_option_values(argv: Sequence[str]) -> list[str]:
    """``--cflags VALUE`` as ``--cflags=VALUE``, so that argparse takes a VALUE such as
    ``-DX`` or ``'-O1 -DX'`` instead of refusing it as an unknown option."""
    out: list[str] = []
    tokens = iter(argv)
    for token in tokens:
        if token == "--":
            out += [token, *tokens]
            break
        if token in VALUE_OPTIONS:
            value = next(tokens, None)
            out.append(token if value is None else f"{token}={value}")
        else:
            out.append(token)
    return out


def _seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = -1.0
    if not 0 < value < float("inf"):
        raise argparse.ArgumentTypeError(f"{text!r} is not a positive number of seconds")
    return value


def add_c_arguments(parser: argparse.ArgumentParser, config: bool = True) -> None:
    """``--c``, ``--cc``, ``--cflags``, ``--c-timeout`` (and ``--config`` if ``config``)."""
    group = parser.add_argument_group(
        "fixed-point configuration", "what the kinematics run on (docs/fixed-point-changes.md)"
    )
    if config:
        group.add_argument("--config", metavar="SPEC", help=CONFIG_HELP)
    group.add_argument(
        "--c",
        dest="c_sources",
        nargs="+",
        type=Path,
        default=[],
        metavar="FILE.c",
        help="the user's C: files compiled against crosscheck.h; the routines they define "
        "replace the port's (docs/crosscheck.md)",
    )
    add_build_arguments(group)


def add_build_arguments(group: argparse._ActionsContainer, cflags: bool = True) -> None:
    """``--cc``, ``--cflags`` (if ``cflags``) and ``--c-timeout``: how the user's C is
    built and run."""
    group.add_argument(
        "--cc", metavar="CC", help="C compiler command (default $CC, else gcc or cc on PATH)"
    )
    if cflags:
        group.add_argument(
            "--cflags",
            metavar="FLAGS",
            help="extra compiler flags, e.g. --cflags -DX or '-O1 -DX'",
        )
    group.add_argument(
        "--c-timeout",
        type=_seconds,
        metavar="SECONDS",
        help="time one call into the user's C may take before the run stops (default 10)",
    )


def math_from_args(args: argparse.Namespace, base: KinematicsConfig) -> KinematicsConfig:
    """``base`` with ``--config`` laid over it, then ``--c``, ``--cflags``, ``--cc`` and
    ``--c-timeout`` (ConfigError for a bad spec or file)."""
    from al5d_fw.firmware.fixed_point import ConfigError, overlay_config, with_c

    for path in args.c_sources or ():
        if path.suffix == ".toml":
            raise ConfigError(
                f"--c takes C files, and {path} looks like a scenario: put it before --c"
            )
    math = overlay_config(base, getattr(args, "config", None) or "")
    return with_c(math, args.c_sources or (), args.cflags, cc=args.cc, timeout=args.c_timeout)
