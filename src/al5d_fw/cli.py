"""The ``al5d-fw`` command: a thin argparse front end, every command is a library call."""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

from al5d_fw import __version__
from al5d_fw.failures import COMMAND_FAILURES, EXIT_HEALTH, EXIT_INTERRUPTED, failure_of, fields
from al5d_fw.failures import EXIT_ERROR as EXIT_ERROR

if TYPE_CHECKING:
    from al5d_fw.link.server import ServeOptions

Handler = Callable[[argparse.Namespace], int]


def _fixmath(args: argparse.Namespace) -> int:
    from al5d_fw.fixmath.selfcheck import print_report, run_checks

    if not args.check:
        print("al5d-fw fixmath: nothing to do (use --check)", file=sys.stderr)
        return 2
    rows = run_checks()
    print_report(rows, sys.stdout)
    return 0 if all(row.mismatches == 0 for row in rows) else 1


def _add_fixmath(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser("fixmath", help="self-checks of the fixed-point routines")
    p.add_argument(
        "--check",
        action="store_true",
        help="check every routine and profile against its definition and print a table",
    )
    p.set_defaults(handler=_fixmath)


def _add_rtos_replay(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    from pathlib import Path

    def rtos_replay(args: argparse.Namespace) -> int:
        from al5d_fw.oracle.replay import replay_file

        return replay_file(
            args.scenario,
            out=args.out,
            compare=args.compare,
            with_diagnostics=not args.no_diagnostics,
            fast_forward=not args.stepped,
            strict=args.strict_kernel,
        )

    p = sub.add_parser("rtos-replay", help="replay a FreeRTOS oracle scenario on the kernel model")
    p.add_argument("scenario", type=Path, help="scenario or recording (JSON)")
    p.add_argument("--out", type=Path, help="write the observed events as a recording here")
    p.add_argument(
        "--compare",
        action="store_true",
        help="compare with the file's recorded events: 'identical' (exit 0) or the first "
        "difference (exit 1)",
    )
    p.add_argument(
        "--no-diagnostics",
        action="store_true",
        help="leave the inherit/disinherit/deleted/resched events out of the comparison",
    )
    p.add_argument("--stepped", action="store_true", help="step every tick (no fast-forward)")
    p.add_argument(
        "--strict-kernel",
        action="store_true",
        help="stop on misuse FreeRTOS 7.6.0 lets pass (docs/rtos.md, as built vs strict)",
    )
    p.set_defaults(handler=rtos_replay)


def _add_vcd(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    from pathlib import Path

    def milliseconds(text: str) -> int:
        if not text.isdigit():
            raise argparse.ArgumentTypeError(f"{text!r} is not a whole number of milliseconds")
        return int(text)

    def vcd(args: argparse.Namespace) -> int:
        from al5d_fw.board import ms
        from al5d_fw.trace.vcd import VcdOptions, export_vcd

        options = VcdOptions(
            pulses=not args.no_pulses,
            buses=args.buses,
            logic=args.logic,
            until_cycle=None if args.until_ms is None else ms(args.until_ms),
            progress=sys.stderr.isatty(),
        )
        summary = export_vcd(args.trace, args.out, options)
        signals = ", ".join(summary.signals)
        print(f"{args.out}: {summary.events} events, {summary.end_us} us; signals: {signals}")
        return 0

    p = sub.add_parser(
        "vcd", help="convert a trace to a VCD file (GTKWave, PulseView); see docs/viewing.md"
    )
    p.add_argument("trace", type=Path, help="trace file (plain or gzip)")
    p.add_argument("out", type=Path, help="VCD file to write (timescale 1 us)")
    kind = p.add_mutually_exclusive_group()
    kind.add_argument(
        "--buses", action="store_true", help="add the match values MR0..MR6 as integer signals"
    )
    kind.add_argument(
        "--logic",
        action="store_true",
        help="1-bit signals only, the UART as line levels (for PulseView 0.4 / libsigrok 0.5)",
    )
    p.add_argument(
        "--no-pulses", action="store_true", help="leave out the pwm1..pwm6 pulse signals"
    )
    p.add_argument(
        "--until-ms",
        type=milliseconds,
        metavar="MS",
        help="run the pulses on to this virtual time (ms) when the trace ends earlier",
    )
    p.set_defaults(handler=vcd)


def _add_plot(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    from pathlib import Path

    def plot(args: argparse.Namespace) -> int:
        from al5d_fw.analysis.plot import plot_trace

        summary = plot_trace(args.trace, args.out)
        width, height = summary.size
        print(f"{args.out}: {width} x {height} px, {summary.path_points} path points")
        return 0

    p = sub.add_parser(
        "plot",
        help="draw a trace's pulse widths and end-effector path as a PNG (needs al5d-fw[plot])",
    )
    p.add_argument("trace", type=Path, help="trace file (plain or gzip)")
    p.add_argument("out", type=Path, help="PNG file to write")
    p.set_defaults(handler=plot)


def _add_perfetto(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    from pathlib import Path

    def perfetto(args: argparse.Namespace) -> int:
        from al5d_fw.trace.perfetto import export_perfetto

        summary = export_perfetto(args.trace, args.out, progress=sys.stderr.isatty())
        print(
            f"{args.out}: {summary.events} events, {summary.tracks} tracks "
            f"({len(summary.tasks)} tasks), {summary.slices} slices, {summary.instants} "
            f"instants, {summary.counter_values} counter values"
        )
        if not summary.tasks:
            print(
                "al5d-fw perfetto: no task tracks: they need a verbose trace "
                "(al5d-fw run SCENARIO --verbose)",
                file=sys.stderr,
            )
        return 0

    p = sub.add_parser(
        "perfetto",
        help="convert a trace to a Perfetto trace (ui.perfetto.dev; needs al5d-fw[perfetto])",
    )
    p.add_argument("trace", type=Path, help="trace file (plain or gzip)")
    p.add_argument("out", type=Path, help="Perfetto trace to write (.pftrace)")
    p.set_defaults(handler=perfetto)


def _add_run(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    from pathlib import Path

    from al5d_fw.user_c.options import add_c_arguments

    def run(args: argparse.Namespace) -> int:
        import time

        from al5d_fw.health import parse_fail_on
        from al5d_fw.json_file import write_json
        from al5d_fw.mcu.clocking import CCLK_HZ
        from al5d_fw.scenario import DEMO_SCENARIO, load_scenario, run_scenario
        from al5d_fw.user_c.options import math_from_args

        fail_on = parse_fail_on(args.fail_on) if args.fail_on is not None else {}
        scenario = load_scenario(DEMO_SCENARIO if args.scenario is None else args.scenario)
        scenario = scenario.with_fixmath(args.fixmath_profile, args.atan_profile)
        scenario = scenario.with_math(math_from_args(args, scenario.config.math))
        started = time.perf_counter()
        summary = run_scenario(
            scenario,
            args.trace,
            verbose=args.verbose,
            progress=not args.quiet,
            fail_on=fail_on,
            strict_kernel=args.strict_kernel,
        )
        wall = time.perf_counter() - started
        if not args.quiet:
            print("\n".join(summary.lines()))
            speed = summary.end_cycle / CCLK_HZ / max(wall, 1e-9)
            print(f"wall time: {wall:.2f} s ({speed:.0f} x real time)")
        if args.health_json is not None:
            write_json(args.health_json, summary.health.to_json(summary.fail_on))
        failures = summary.failures()
        for crossing in failures:
            print(f"al5d-fw run: health: {crossing.line()}", file=sys.stderr)
        return EXIT_HEALTH if failures else 0

    p = sub.add_parser(
        "run", help="run a scenario (TOML) headless and write its trace; see docs/scenarios.md"
    )
    p.add_argument(
        "scenario", type=Path, nargs="?", help="scenario file (default: the built-in demo)"
    )
    p.add_argument("--trace", type=Path, metavar="OUT", help="write the trace here (.gz: gzip)")
    p.add_argument("--verbose", action="store_true", help="add the kernel events to the trace")
    p.add_argument(
        "--fixmath-profile",
        choices=("cmsis-cubic", "cmsis-linear"),
        help="sine profile of the kinematics (default: the scenario's, else cmsis-cubic)",
    )
    p.add_argument(
        "--atan-profile",
        choices=("lerp", "nolerp"),
        help="atan2 profile of the kinematics (default: the scenario's, else lerp)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar, no summary")
    p.add_argument(
        "--fail-on",
        metavar="SPEC",
        help="exit with status 5 when a health monitor crosses its limit, e.g. "
        "starvation=100ms,overrun,queue-drop,timer-miss,logger-flood=10/s (docs/health.md)",
    )
    p.add_argument(
        "--health-json", type=Path, metavar="FILE", help="write the health report as JSON here"
    )
    p.add_argument(
        "--strict-kernel",
        action="store_true",
        help="stop on kernel misuse that FreeRTOS 7.6.0 lets pass (a mutex given by a task "
        "that does not hold it, blocking with the scheduler suspended)",
    )
    add_c_arguments(p)
    p.set_defaults(handler=run)


def _add_bless(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    from pathlib import Path

    from al5d_fw.user_c.options import add_c_arguments

    def bless(args: argparse.Namespace) -> int:
        from al5d_fw.firmware.fixed_point import KinematicsConfig
        from al5d_fw.scenario.bless import bless as bless_one
        from al5d_fw.user_c.options import math_from_args

        def configure(own: KinematicsConfig) -> KinematicsConfig:
            return math_from_args(args, own)

        overrides = args.config or args.c_sources or args.cflags
        found = sorted(Path("golden").glob("*.toml")) if args.all else []
        paths = list(dict.fromkeys([*args.scenarios, *found]))
        if not paths:
            where = "no golden/*.toml here" if args.all else "no SCENARIO given"
            print(f"al5d-fw bless: nothing to bless ({where}; see --help)", file=sys.stderr)
            return 2
        status = 0
        for path in paths:
            try:
                result = bless_one(path, configure if overrides else None)
            except Exception as error:  # reported; the other scenarios are still blessed
                failed = report_failure(error, args)
                if failed is None:
                    raise
                status = max(status, failed)
            else:
                print(f"{path}: {result.describe()}")
        return status

    p = sub.add_parser("bless", help="run scenarios and (re)write their golden traces beside them")
    p.add_argument("scenarios", type=Path, nargs="*", metavar="SCENARIO", help="scenario files")
    p.add_argument(
        "--all", action="store_true", help="also every golden/*.toml under the current directory"
    )
    add_c_arguments(p)
    p.set_defaults(handler=bless)


def _add_batch(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    from pathlib import Path

    from al5d_fw.parallel.options import add_parallel_arguments
    from al5d_fw.user_c.options import add_build_arguments

    def batch(args: argparse.Namespace) -> int:
        from al5d_fw.scenario.batch import run

        return run(args)

    p = sub.add_parser(
        "batch",
        help="run scenarios (and a matrix of configurations) in parallel against their "
        "goldens; see docs/batch.md",
        epilog="Exit status 0 when every run equals its golden, 1 when some differ and none "
        "failed, else the largest of the failed runs' 2 (bad input, no golden), 3 (the "
        "emulated firmware stopped), 4 (the user's C failed); 6 when a worker was lost twice.",
    )
    p.add_argument("scenarios", type=Path, nargs="*", metavar="SCENARIO", help="scenario files")
    p.add_argument(
        "--all", action="store_true", help="also every golden/*.toml under the current directory"
    )
    p.add_argument(
        "--matrix",
        action="append",
        default=[],
        metavar="KEY=V1,V2,...",
        help="run each scenario under every value (repeatable; values add up). The one key: "
        "config, a fixed-point spec as for run --config, laid over the scenario's own "
        "configuration ('default' keeps it; KEY= puts a key back to the firmware's). "
        "A list holding a ';' is split on ';' instead of ',', for specs with commas: "
        "'config=sine=cmsis-linear,atan=nolerp;default' (one such spec alone: end it with ';')",
    )
    add_parallel_arguments(p)
    p.add_argument("--json", type=Path, metavar="FILE", help="write the JSON report here")
    p.add_argument(
        "--traces",
        type=Path,
        metavar="DIR",
        help="keep each run's trace in DIR as <stem>.<configuration>.trace",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    add_build_arguments(p.add_argument_group("the user's C (c= in a spec)"), cflags=False)
    p.set_defaults(handler=batch)


def _address(text: str) -> tuple[str, int]:
    """An ``[HOST:]PORT`` option (host 127.0.0.1 unless given, port 0: any free one)."""
    from al5d_fw.link.command import parse_address

    try:
        return parse_address(text)
    except ValueError as error:
        raise argparse.ArgumentTypeError(str(error)) from None


def _speed(text: str) -> float:
    """A ``--speed FACTOR`` option (virtual seconds per wall second, > 0)."""
    from al5d_fw.link.command import parse_speed

    try:
        return parse_speed(text)
    except ValueError as error:
        raise argparse.ArgumentTypeError(str(error)) from None


def _add_serve_arguments(p: argparse.ArgumentParser, link_help: str) -> None:
    """serve's options (endpoints, pacing, outputs, the view, the configuration): serve's
    and launch's."""
    from pathlib import Path

    from al5d_fw.user_c.options import add_c_arguments

    p.add_argument(
        "--pty", action="store_true", help="make a pty (the default when no other endpoint)"
    )
    p.add_argument("--link", type=Path, metavar="PATH", help=link_help)
    p.add_argument("--tcp", type=_address, metavar="[HOST:]PORT", help="raw TCP server")
    p.add_argument("--rfc2217", type=_address, metavar="[HOST:]PORT", help="RFC 2217 server")
    p.add_argument(
        "--port", metavar="URL", help="use this serial port (device or pyserial URL) as the line"
    )
    p.add_argument(
        "--speed",
        type=_speed,
        default=1.0,
        metavar="FACTOR",
        help="virtual seconds per wall second (default 1.0)",
    )
    p.add_argument("--trace", type=Path, metavar="OUT", help="write the live trace (.gz: gzip)")
    p.add_argument("--verbose", action="store_true", help="add the kernel events to the trace")
    p.add_argument(
        "--record",
        type=Path,
        metavar="SCENARIO.toml",
        help="write the host traffic on exit as a scenario for al5d-fw run",
    )
    p.add_argument(
        "--view",
        type=_address,
        metavar="[HOST:]PORT",
        help="serve a live view of the arm in the browser (needs al5d-fw[view]; docs/viewing.md)",
    )
    add_c_arguments(p)


def _serve_options(args: argparse.Namespace) -> ServeOptions:
    """The ServeOptions of :func:`_add_serve_arguments`' arguments."""
    import dataclasses

    from al5d_fw.firmware.common_h import DEFAULT_CONFIG
    from al5d_fw.link.server import ServeOptions
    from al5d_fw.user_c.options import math_from_args

    math = math_from_args(args, DEFAULT_CONFIG.math)
    others = args.tcp is not None or args.rfc2217 is not None or args.port is not None
    return ServeOptions(
        pty=args.pty or args.link is not None or not others,
        link=args.link,
        tcp=args.tcp,
        rfc2217=args.rfc2217,
        port=args.port,
        speed=args.speed,
        trace=args.trace,
        verbose=args.verbose,
        record=args.record,
        config=dataclasses.replace(DEFAULT_CONFIG, math=math),
        view=args.view,
    )


def _add_serve(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    def serve(args: argparse.Namespace) -> int:
        from al5d_fw.link.command import run_serve

        return run_serve(_serve_options(args))

    p = sub.add_parser(
        "serve",
        help="the board live as a serial device (pty, TCP, RFC 2217, a serial port); "
        "see docs/serve.md",
    )
    _add_serve_arguments(
        p,
        "symlink to the pty, removed on exit (an old link to a pty or to nothing is "
        "replaced; anything else is refused)",
    )
    p.set_defaults(handler=serve)


def _add_shim(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    def shim(args: argparse.Namespace) -> int:
        from al5d_fw.link.shim import library_path

        if not args.path:
            print("al5d-fw shim: nothing to do (use --path)", file=sys.stderr)
            return 2

        def progress(text: str) -> None:
            print(f"al5d-fw shim: {text}", file=sys.stderr, flush=True)

        print(library_path(args.cc, log=progress))
        return 0

    p = sub.add_parser(
        "shim",
        help="the LD_PRELOAD library that gives serve's pty modem lines (Mono); Linux only; "
        "see docs/serve.md",
    )
    p.add_argument(
        "--path", action="store_true", help="print the library's path (built on first use)"
    )
    p.add_argument(
        "--cc", metavar="CC", help="C compiler command (default $CC, else gcc or cc on PATH)"
    )
    p.set_defaults(handler=shim)


def _add_launch(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    def launch(args: argparse.Namespace) -> int:
        from al5d_fw.link.shim import check_platform, run_launch

        if args.program[:1] != ["--"] or len(args.program) < 2:
            p.error("expected -- PROGRAM [ARGS...] after the serve options")
        check_platform()
        return run_launch(_serve_options(args), args.program[1:], cc=args.cc)

    p = sub.add_parser(
        "launch",
        usage="%(prog)s [serve options] -- PROGRAM [ARGS...]",
        help="run a program with the modem-line library preloaded, beside serve (Mono on "
        "Linux); see docs/serve.md",
        epilog="serve starts with a pty (or, given the --link of a running serve, launch "
        "attaches to it) and stops when PROGRAM exits; the exit status is PROGRAM's. "
        "Linux only.",
    )
    _add_serve_arguments(
        p, "symlink to the pty, removed on exit; a running serve's link: attach to it"
    )
    p.add_argument(
        "program",
        nargs=argparse.REMAINDER,
        metavar="-- PROGRAM [ARGS...]",
        help="after --: the program to run and its arguments (the port is in $AL5D_FW_PORT)",
    )
    p.set_defaults(handler=launch)


def _add_view(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    from pathlib import Path

    def view(args: argparse.Namespace) -> int:
        from al5d_fw.view.command import run_view

        return run_view(args.trace, args.view)

    p = sub.add_parser(
        "view",
        help="play a trace in the browser: the arm, outputs, packets, tasks (needs al5d-fw[view])",
        epilog="Ctrl-C stops (exit status 0); a bad trace is one line and exit status 2.",
    )
    p.add_argument("trace", type=Path, help="trace file (plain or gzip)")
    p.add_argument(
        "--view",
        type=_address,
        default=("127.0.0.1", 0),
        metavar="[HOST:]PORT",
        help="where the page is served (default 127.0.0.1, any free port)",
    )
    p.set_defaults(handler=view)


def _add_client(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    def seconds(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            value = -1.0
        if not 0 < value <= 3600:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number of seconds in (0, 3600]")
        return value

    def client(args: argparse.Namespace) -> int:
        from al5d_fw.host.commands import run_client

        return run_client(args.url, args.words, sys.stdout, timeout=args.timeout)

    p = sub.add_parser(
        "client",
        help="send GUI commands to a board (device, socket://, rfc2217://); see docs/client.md",
        epilog="COMMAND words, run in order: pwmon, pwmoff, startpos, reset, freeheap, "
        "taskslist, cyclic, once, pause, continue, speed PERCENT, program FILE, "
        "wait SECONDS, x|y|z MM, beta|alpha DEG, grip MM, q0|q1|q2|q3 DEG. "
        "Exit status 0, 1 if the board answered LOGGER, 2 on an error.",
    )
    p.add_argument("--timeout", type=seconds, default=2.0, help="reply timeout, s (default 2)")
    p.add_argument("url", metavar="URL", help="serial device or pyserial URL")
    p.add_argument("words", nargs=argparse.REMAINDER, metavar="COMMAND [ARG]", help="commands")
    p.set_defaults(handler=client)


def _add_play(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    def positive(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            value = 0.0
        if not 0 < value < float("inf"):
            raise argparse.ArgumentTypeError(f"{text!r} is not a positive number")
        return value

    def count(text: str) -> int:
        if not text.isdigit() or int(text) < 1:
            raise argparse.ArgumentTypeError(f"{text!r} is not a whole number >= 1")
        return int(text)

    def play(args: argparse.Namespace) -> int:
        from al5d_fw.host.play import run_play

        if args.passes is not None and not args.cyclic:
            print("al5d-fw play: --passes needs --cyclic", file=sys.stderr)
            return 2
        return run_play(
            args.url,
            args.program,
            args.cyclic,
            args.passes,
            args.speed,
            args.timeout,
            power_on=args.power_on,
        )

    p = sub.add_parser(
        "play", help="upload a program file, start it and follow it to the end; see docs/client.md"
    )
    p.add_argument("url", metavar="URL", help="serial device or pyserial URL")
    p.add_argument("program", metavar="PROGRAM.txt", help="x,y,z,alpha,beta,grip,speed,delay lines")
    p.add_argument("--cyclic", action="store_true", help="repeat the program (until Ctrl-C)")
    p.add_argument("--passes", type=count, metavar="N", help="with --cyclic: stop after N passes")
    p.add_argument(
        "--speed",
        type=positive,
        default=1.0,
        metavar="FACTOR",
        help="the server's pacing, virtual s per wall s (default 1.0; a real board: 1.0)",
    )
    p.add_argument("--timeout", type=positive, default=2.0, help="reply timeout, s (default 2)")
    p.add_argument(
        "--power-on",
        action="store_true",
        help="send PWMON first and wait for its replies (the servo outputs on; without it, "
        "a warning: the board cannot be asked whether they are on)",
    )
    p.set_defaults(handler=play)


def _add_diff(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    from pathlib import Path

    def lines(text: str) -> int:
        if not text.isdigit():
            raise argparse.ArgumentTypeError(f"{text!r} is not a whole number >= 0")
        return int(text)

    def diff(args: argparse.Namespace) -> int:
        from al5d_fw.trace.diff import diff_traces

        result = diff_traces(args.a, args.b, args.mask, args.mask_field, args.context)
        print(result.report)
        return 0 if result.equal else 1

    p = sub.add_parser(
        "diff",
        help="compare two traces tick by tick; see docs/trace-format.md",
        epilog="Exit status 0 when equal, 1 when they differ, 2 on an error.",
    )
    p.add_argument("a", type=Path, metavar="A", help="trace file (plain or gzip), e.g. the golden")
    p.add_argument("b", type=Path, metavar="B", help="trace file to compare with A")
    p.add_argument(
        "--mask",
        action="append",
        default=[],
        metavar="KIND",
        help="leave out events of KIND (repeatable; shell patterns, e.g. 'k.*', 'packet')",
    )
    p.add_argument(
        "--mask-field",
        action="append",
        default=[],
        metavar="FIELD",
        help="remove a field before comparing: KIND.FIELD or FIELD of any kind (repeatable)",
    )
    p.add_argument(
        "--context",
        type=lines,
        default=3,
        metavar="N",
        help="matching events shown before the first difference (default 3)",
    )
    p.set_defaults(handler=diff)


def _add_analysis(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """``accuracy``, ``compare`` and ``crosscheck``: arguments from
    al5d_fw.analysis.options, the work in ``al5d_fw.analysis.<command>.run(args)``."""
    import importlib

    from al5d_fw.analysis import options

    commands = (
        (
            "accuracy",
            options.add_accuracy_arguments,
            "sweep the workspace: fixed-point kinematics against float64; see docs/fixed-point.md",
            "Exit status 0, 1 when the port and the reference disagree on reachability, "
            "2 on an error.",
        ),
        (
            "compare",
            options.add_compare_arguments,
            "A/B of two kinematics configurations over a sweep, or of a scenario's traces",
            "Exit status 0 when nothing differs, 1 when something does, 2 on an error.",
        ),
        (
            "crosscheck",
            options.add_crosscheck_arguments,
            "compile C sources against crosscheck.h and compare them with the port; "
            "see docs/crosscheck.md",
            "Exit status 0 when all match, 1 on a mismatch, a missing function, a crash or a "
            "timeout, "
            "2 when the sources do not compile or on an error.",
        ),
    )
    for name, add_arguments, help_text, epilog in commands:

        def handler(args: argparse.Namespace, module: str = f"al5d_fw.analysis.{name}") -> int:
            run: Handler = importlib.import_module(module).run
            return run(args)

        p = sub.add_parser(name, help=help_text, epilog=epilog)
        add_arguments(p)
        p.set_defaults(handler=handler)


def build_parser() -> argparse.ArgumentParser:
    """The full argument parser with every subcommand."""
    parser = argparse.ArgumentParser(
        prog="al5d-fw",
        description="Bit-exact emulator of the Lynxmotion AL5D controller firmware.",
    )
    parser.add_argument("--version", action="version", version=f"al5d-fw {__version__}")
    sub = parser.add_subparsers(title="commands", metavar="COMMAND", dest="command")
    _add_fixmath(sub)
    _add_rtos_replay(sub)
    _add_vcd(sub)
    _add_plot(sub)
    _add_perfetto(sub)
    _add_run(sub)
    _add_bless(sub)
    _add_batch(sub)
    _add_serve(sub)
    _add_shim(sub)
    _add_launch(sub)
    _add_view(sub)
    _add_client(sub)
    _add_play(sub)
    _add_diff(sub)
    _add_analysis(sub)
    return parser


def report_failure(error: BaseException, args: argparse.Namespace) -> int | None:
    """Report ``error`` of the command ``args`` ran as :data:`FAILURES` says: its line on
    stderr, and its exit status returned; None (nothing printed) for an error not listed."""
    failure = failure_of(error, COMMAND_FAILURES.get(args.command))
    if failure is None:
        return None
    text, status = failure
    if isinstance(error, KeyboardInterrupt):  # Ctrl-C, SIGTERM, SIGHUP: 128 + the signal
        from al5d_fw.interrupt import exit_status

        status = exit_status(error)
    if isinstance(error, BrokenPipeError):
        # The reader of stdout went away (``al5d-fw ... | head``): stop quietly, and keep
        # the interpreter's final flush from failing again (Python docs, signal module).
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    if text:
        output = getattr(args, "out", None) or "stdout"
        print(text.format_map(fields(error, f"al5d-fw {args.command}", output)), file=sys.stderr)
    return status


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script; returns the process exit code."""
    from al5d_fw.interrupt import stop_signals

    with stop_signals():  # SIGTERM and SIGHUP stop the command as Ctrl-C does, from here on
        try:
            args = _parse(argv)
        except KeyboardInterrupt as interrupt:  # while the arguments' modules load
            return report_failure(interrupt, argparse.Namespace(command="")) or EXIT_INTERRUPTED
        handler: Handler | None = getattr(args, "handler", None)
        if handler is None:
            build_parser().print_help(sys.stderr)
            return 2
        try:
            return handler(args)
        except BaseException as error:
            status = report_failure(error, args)
            if status is None:
                raise
            return status


def _parse(argv: Sequence[str] | None) -> argparse.Namespace:
    from al5d_fw.user_c.options import join_option_values

    parser = build_parser()
    return parser.parse_args(join_option_values(sys.argv[1:] if argv is None else argv))
