"""What every command reports for an error: its line on stderr and its exit status.

The table (:data:`FAILURES`) names exception classes by ``module.QualName`` and imports
none of them, so that the command line stays cheap to start; :func:`failure_of` finds an
error's entry along its MRO. Used by :mod:`al5d_fw.cli` for a command's error and by
:mod:`al5d_fw.scenario.batch` for each run's.
"""

from __future__ import annotations

from collections.abc import Mapping

EXIT_ERROR = 2
"""Exit status for bad input: arguments, files, scenarios, a port or a board that fails."""
EXIT_FIRMWARE = 3
"""Exit status when the emulated firmware itself stopped (a fault no input reaches)."""
EXIT_USER_C = 4
"""Exit status when the user's C failed during a run (crashed, exited, endless loop)."""
EXIT_HEALTH = 5
"""Exit status of ``run --fail-on`` when a health monitor crossed its limit."""
EXIT_WORKER = 6
"""Exit status when a parallel run's worker was lost twice on the same task (al5d_fw.parallel)."""
EXIT_INTERRUPTED = 130
"""Exit status after Ctrl-C (128 + SIGINT); after SIGTERM 143, after SIGHUP 129 (128 + the
signal, :func:`al5d_fw.interrupt.exit_status`)."""
EXIT_BROKEN_PIPE = 141
"""Exit status when the reader of stdout went away (128 + SIGPIPE)."""

Failure = tuple[str, int]
"""How a command reports an error: the format of its line on stderr (empty: none) and the
exit status."""

_STOPPED = "al5d-fw: the emulated firmware stopped: {error}"
FAILURES: dict[str, Failure] = {
    "al5d_fw.interrupt.Terminated": ("al5d-fw: interrupted ({error})", EXIT_INTERRUPTED),
    "builtins.KeyboardInterrupt": ("al5d-fw: interrupted", EXIT_INTERRUPTED),
    "builtins.BrokenPipeError": ("", EXIT_BROKEN_PIPE),
    "al5d_fw.rtos.calls.KernelAssertError": (_STOPPED, EXIT_FIRMWARE),
    "al5d_fw.rtos.calls.ZeroTimeLoopError": (_STOPPED, EXIT_FIRMWARE),
    "al5d_fw.rtos.calls.SchedulerNotRunningError": (_STOPPED, EXIT_FIRMWARE),
    "al5d_fw.rtos.heap.HeapAssertError": (_STOPPED, EXIT_FIRMWARE),
    "al5d_fw.user_c.runtime.UserCodeError": ("{command}: {error}", EXIT_USER_C),
    "al5d_fw.parallel.task.WorkerLostError": ("{command}: {error}", EXIT_WORKER),
    "al5d_fw.errors.Al5dError": ("{command}: {error}", EXIT_ERROR),
    "builtins.ValueError": ("{command}: {error}", EXIT_ERROR),
    "builtins.OSError": ("{command}: {reason}", EXIT_ERROR),
}
"""What every command reports for an error, by class (``module.QualName``); an error takes
the entry of the first class in its MRO that has one, and one not listed is a bug (its
traceback shows). Names, not classes: this module imports none of those modules (each
command imports only what it uses, for start-up time). The format's fields: ``command``
(``al5d-fw NAME``), ``error`` (the message, its first line), ``reason`` (an OSError's
``file: strerror``), ``strerror``, ``output`` (the command's OUT, else stdout)."""

COMMAND_FAILURES: dict[str, dict[str, Failure]] = {
    "rtos-replay": {  # the kernel's faults come from the scenario; OSErrors from writing
        "al5d_fw.rtos.calls.KernelAssertError": ("{command}: configASSERT: {error}", EXIT_ERROR),
        "al5d_fw.rtos.heap.HeapAssertError": ("{command}: configASSERT: {error}", EXIT_ERROR),
        "al5d_fw.rtos.calls.ZeroTimeLoopError": ("{command}: {error}", EXIT_ERROR),
        "builtins.OSError": ("{command}: cannot write {output}: {strerror}", EXIT_ERROR),
    },
}
"""A command's own entries: for the same class they come before :data:`FAILURES`'."""


def one_line(error: BaseException) -> str:
    """An error's message on one line (a failed compilation's: its first error)."""
    text = getattr(error, "summary", None) or str(error)
    return text.splitlines()[0] if text else type(error).__name__


def fields(error: BaseException, command: str, output: str = "stdout") -> dict[str, object]:
    """The fields of a :data:`FAILURES` format for ``error`` of ``command`` (``al5d-fw
    NAME``) writing ``output``."""
    found: dict[str, object] = {"command": command, "error": one_line(error), "output": output}
    if isinstance(error, OSError):
        where = f"{error.filename}: " if error.filename else ""
        found["reason"] = f"{where}{error.strerror or error}"
        found["strerror"] = error.strerror
    return found


def message(error: BaseException) -> tuple[str, int] | None:
    """An error's line without the command's name, and its exit status (a batch run's
    error: ``the emulated firmware stopped: ...``); None for an error not listed."""
    failure = failure_of(error)
    if failure is None:
        return None
    text, status = failure
    line = text.format_map(fields(error, "al5d-fw")).removeprefix("al5d-fw: ")
    return line, status


def failure_of(error: BaseException, own: Mapping[str, Failure] | None = None) -> Failure | None:
    """The entry of the first class in ``error``'s MRO that ``own`` (a command's) or
    :data:`FAILURES` has; None for an error not listed (a bug)."""
    for cls in type(error).__mro__:
        name = f"{cls.__module__}.{cls.__qualname__}"
        failure = (own or {}).get(name) or FAILURES.get(name)
        if failure is not None:
            return failure
    return None
