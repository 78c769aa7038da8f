"""The package's root exception, and the command line's one table of error messages and
exit statuses (al5d_fw.failures.FAILURES), command by command."""

from __future__ import annotations

import argparse
import importlib
import inspect
import pkgutil
import warnings
from collections.abc import Callable
from pathlib import Path

import pytest

import al5d_fw
from al5d_fw import cli, failures
from al5d_fw.cli import main
from al5d_fw.errors import Al5dError
from al5d_fw.host.client import ClientError, ClientTimeout
from al5d_fw.rtos.calls import KernelAssertError, ZeroTimeLoopError
from al5d_fw.rtos.heap import HeapAssertError
from al5d_fw.scenario.format import ScenarioError
from al5d_fw.trace.format import TraceFormatError
from al5d_fw.user_c.build import CompileError
from al5d_fw.user_c.runtime import UserCodeError

OUTSIDE_THE_ROOT = {"al5d_fw.board.SystemResetRequestError", "al5d_fw.interrupt.Terminated"}
"""Exceptions that are no errors: NVIC_SystemReset unwinds the running task to the board,
which catches it; an ``except Al5dError`` in between must not swallow a reset. SIGTERM and
SIGHUP are a KeyboardInterrupt (Terminated), which no ``except Exception`` may swallow."""


def _name(cls: type) -> str:
    return f"{cls.__module__}.{cls.__qualname__}"


def _package_exceptions() -> list[type[BaseException]]:
    """The public exception classes defined in al5d_fw's modules (``__main__`` left out: it
    runs the command line)."""
    found: list[type[BaseException]] = []
    for info in pkgutil.walk_packages(al5d_fw.__path__, "al5d_fw."):
        if info.name.endswith(".__main__"):
            continue
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)  # the modules kept as aliases
            module = importlib.import_module(info.name)
        for name, value in vars(module).items():
            if (
                inspect.isclass(value)
                and issubclass(value, BaseException)
                and value.__module__ == module.__name__
                and not name.startswith("_")
            ):
                found.append(value)
    return found


def test_every_public_exception_of_the_package_derives_from_the_root() -> None:
    classes = _package_exceptions()
    assert len(classes) >= 30
    outside = sorted(_name(c) for c in classes if not issubclass(c, Al5dError))
    assert outside == sorted(OUTSIDE_THE_ROOT)


def test_the_root_comes_first_among_the_bases() -> None:
    """The command line maps an error by its MRO: the package's class before the builtin's."""
    late = [
        _name(c)
        for c in _package_exceptions()
        if Al5dError in c.__bases__ and c.__bases__[0] is not Al5dError
    ]
    assert late == []


def test_the_builtin_bases_stay() -> None:
    assert issubclass(ScenarioError, ValueError)
    assert issubclass(CompileError, ValueError)
    assert issubclass(KernelAssertError, AssertionError)
    assert issubclass(ClientTimeout, TimeoutError)
    assert issubclass(UserCodeError, RuntimeError)


def test_the_table_names_existing_classes_and_commands() -> None:
    parser = cli.build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    commands = set(sub.choices)
    assert set(failures.COMMAND_FAILURES) <= commands
    tables = [failures.FAILURES, *failures.COMMAND_FAILURES.values()]
    for name in {name for table in tables for name in table}:
        module, _, qualname = name.rpartition(".")
        cls = getattr(importlib.import_module(module), qualname)
        assert inspect.isclass(cls) and issubclass(cls, BaseException), name
        assert _name(cls) == name


def _raising(error: BaseException) -> Callable[..., object]:
    def fail(*args: object, **kwargs: object) -> object:
        raise error

    return fail


def _compile_error() -> CompileError:
    output = "a.c:1:9: error: expected ';'\n    1 | int x\n"
    return CompileError("a.c", ["cc", "a.c"], 1, output)


DIFF_FAILURES: list[tuple[BaseException, int, str]] = [
    (ScenarioError("s.toml", 3, "bad value"), 2, "al5d-fw diff: s.toml:3: bad value"),
    (
        TraceFormatError("t.trace", 1, "not a trace"),
        2,
        "al5d-fw diff: t.trace: line 1: not a trace",
    ),
    (ClientError("the board is gone"), 2, "al5d-fw diff: the board is gone"),
    (
        ClientTimeout("QTASKLIST", "TASKLIST", 0.2, ()),
        2,
        "al5d-fw diff: QTASKLIST: no TASKLIST from the board within 0.2 s (received nothing)",
    ),
    (
        _compile_error(),
        2,
        "al5d-fw diff: compiling a.c failed (exit 1): a.c:1:9: error: "
        "expected ';'; 1 more lines from the compiler",
    ),
    (ValueError("first line\nsecond line"), 2, "al5d-fw diff: first line"),
    (
        FileNotFoundError(2, "No such file or directory", "t.trace"),
        2,
        "al5d-fw diff: t.trace: No such file or directory",
    ),
    (OSError("the disk is on fire"), 2, "al5d-fw diff: the disk is on fire"),
    (
        UserCodeError("twin_sin", "crashed (SIGSEGV)", "", "crashed").at(150_000),
        4,
        "al5d-fw diff: user C: twin_sin crashed (SIGSEGV), at cycle 150000 (1.5 ms)",
    ),
    (
        KernelAssertError("xQueueSend: no queue"),
        3,
        "al5d-fw: the emulated firmware stopped: xQueueSend: no queue",
    ),
    (ZeroTimeLoopError("task A loops"), 3, "al5d-fw: the emulated firmware stopped: task A loops"),
    (
        HeapAssertError("vPortFree(0x10): freed"),
        3,
        "al5d-fw: the emulated firmware stopped: vPortFree(0x10): freed",
    ),
    (KeyboardInterrupt(), 130, "al5d-fw: interrupted"),
]
"""(error raised by the command's library call, exit status, its line on stderr)."""


@pytest.mark.parametrize(
    ("error", "status", "line"), DIFF_FAILURES, ids=[type(e).__name__ for e, _, _ in DIFF_FAILURES]
)
def test_an_error_of_each_kind_is_one_line_with_its_exit_status(
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
    error: BaseException,
    status: int,
    line: str,
) -> None:
    monkeypatch.setattr("al5d_fw.trace.diff.diff_traces", _raising(error))
    assert main(["diff", "a.trace", "b.trace"]) == status
    assert capsys.readouterr() == ("", line + "\n")


def test_an_error_not_in_the_table_is_a_bug_and_keeps_its_traceback(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setattr("al5d_fw.trace.diff.diff_traces", _raising(RuntimeError("a bug")))
    with pytest.raises(RuntimeError, match="a bug"):
        main(["diff", "a.trace", "b.trace"])
    assert capsys.readouterr() == ("", "")


@pytest.mark.parametrize(
    ("error", "argv_tail", "line"),
    [
        (
            KernelAssertError("xTaskCreate: priority 12"),
            [],
            "configASSERT: xTaskCreate: priority 12",
        ),
        (ZeroTimeLoopError("task 'A' loops"), [], "task 'A' loops"),
        (
            IsADirectoryError(21, "Is a directory", "out"),
            ["--out", "out"],
            "cannot write out: Is a directory",
        ),
        (
            OSError(28, "No space left on device"),
            [],
            "cannot write stdout: No space left on device",
        ),
    ],
)
def test_rtos_replay_reports_the_kernel_faults_as_the_scenario_s(
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
    error: BaseException,
    argv_tail: list[str],
    line: str,
) -> None:
    monkeypatch.setattr("al5d_fw.oracle.replay.replay_file", _raising(error))
    assert main(["rtos-replay", "s.json", *argv_tail]) == 2
    assert capsys.readouterr() == ("", f"al5d-fw rtos-replay: {line}\n")


def test_bless_reports_each_failure_and_blesses_the_others(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    class Blessed:
        def describe(self) -> str:
            return "unchanged"

    def bless(path: Path, configure: object) -> Blessed:
        if path.name == "bad.toml":
            raise ScenarioError(str(path), 4, "unknown key 'speed'")
        if path.name == "stuck.toml":
            raise ZeroTimeLoopError("task AUTO loops")
        return Blessed()

    monkeypatch.setattr("al5d_fw.scenario.bless.bless", bless)
    assert main(["bless", "bad.toml", "good.toml", "stuck.toml"]) == 3
    assert capsys.readouterr() == (
        "good.toml: unchanged\n",
        "al5d-fw bless: bad.toml:4: unknown key 'speed'\n"
        "al5d-fw: the emulated firmware stopped: task AUTO loops\n",
    )
