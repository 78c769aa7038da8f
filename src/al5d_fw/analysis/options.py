"""Command-line options of the analysis commands (``accuracy``, ``compare``, ``crosscheck``).

Kept apart from the commands themselves and free of numpy, so that building the ``al5d-fw``
parser stays cheap; each command's ``run(args)`` parses the spec strings and reports bad
ones as ``al5d-fw <command>: <message>`` (exit 2).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from al5d_fw.parallel.options import add_parallel_arguments
from al5d_fw.user_c.options import CONFIG_HELP, add_build_arguments, add_c_arguments

GRID_HELP = (
    "workspace grid: comma-separated AXIS=START:STOP:STEP or AXIS=VALUE, axes x, y, z (mm), "
    "alpha, beta (deg), grip (mm); unnamed axes keep the default "
    "x=-450:450:10,y=-450:450:10,z=-360:500:20,alpha=0,beta=-90:90:15,grip=22"
)
PROFILE_HELP = (
    "sine profile, or SINE/ATAN, e.g. cmsis-linear or cmsis-linear/nolerp "
    "(default cmsis-cubic/lerp; applied on top of --config)"
)


def _add_source(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--grid", metavar="SPEC", help=GRID_HELP)
    parser.add_argument(
        "--random",
        type=int,
        default=0,
        metavar="N",
        help="instead of the grid: N poses from joint angles drawn uniformly in their ranges",
    )
    parser.add_argument("--seed", type=int, default=1756, help="seed of --random (default 1756)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    add_parallel_arguments(parser.add_argument_group("parallel sweep (docs/parallel.md)"))


def add_accuracy_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``al5d-fw accuracy``."""
    _add_source(parser)
    parser.add_argument("--fixmath-profile", metavar="SINE[/ATAN]", help=PROFILE_HELP)
    parser.add_argument(
        "--atan-profile", choices=("lerp", "nolerp"), help="atan2 profile (default lerp)"
    )
    add_c_arguments(parser)
    parser.add_argument("--out-json", type=Path, metavar="FILE", help="write the JSON report here")
    parser.add_argument(
        "--maps",
        type=Path,
        metavar="DIR",
        help="write PNG error maps over the x-z plane into DIR (grid sweeps only)",
    )


def add_compare_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``al5d-fw compare``."""
    _add_source(parser)
    parser.add_argument(
        "--a", metavar="SPEC", default="default", help="configuration A; " + CONFIG_HELP
    )
    parser.add_argument(
        "--b", metavar="SPEC", default="default", help="configuration B (same form)"
    )
    parser.add_argument("--out-json", type=Path, metavar="FILE", help="write the JSON report here")
    parser.add_argument(
        "--examples", type=int, default=10, metavar="N", help="changed poses listed (default 10)"
    )
    add_build_arguments(parser.add_argument_group("the user's C (c= in a spec)"), cflags=False)
    scenario = parser.add_argument_group(
        "scenario mode", "run a scenario on the board under A and B and diff the two traces"
    )
    scenario.add_argument("--scenario", type=Path, metavar="S.toml", help="the scenario file")
    scenario.add_argument("--trace-a", type=Path, metavar="FILE", help="keep A's trace here")
    scenario.add_argument("--trace-b", type=Path, metavar="FILE", help="keep B's trace here")
    scenario.add_argument(
        "--mask",
        action="append",
        default=[],
        metavar="KIND",
        help="leave out events of KIND from the diff (repeatable, shell patterns)",
    )
    scenario.add_argument(
        "--context",
        type=int,
        default=3,
        metavar="N",
        help="matching events shown before the first difference (default 3)",
    )


def add_crosscheck_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``al5d-fw crosscheck``."""
    parser.add_argument("sources", nargs="+", type=Path, metavar="FILE.c", help="C files to check")
    parser.add_argument(
        "--cc", metavar="CC", help="C compiler command (default $CC, else gcc or cc on PATH)"
    )
    parser.add_argument(
        "--cflags", default="", metavar="FLAGS", help="extra compiler flags, e.g. --cflags -DX"
    )
    parser.add_argument(
        "--functions",
        metavar="NAMES",
        help="comma-separated subset of the header's functions to check (default all)",
    )
    parser.add_argument(
        "--fixmath-profile",
        metavar="SINE/ATAN",
        help="check the kinematics under this profile only (default all four)",
    )
    parser.add_argument(
        "--grid",
        metavar="SPEC",
        help="grid of the inverse kinematics check, the form of accuracy's --grid; default "
        "x=-450:450:25,y=-450:450:25,z=-360:500:25,alpha=0,beta=-90:90:30,grip=22; "
        "at most 20 000 000 poses",
    )
    parser.add_argument(
        "--timeout",
        type=float,
        default=60.0,
        metavar="SECONDS",
        help="time the C code of one check may run in total before it is stopped and "
        "reported as timed out (default 60)",
    )
