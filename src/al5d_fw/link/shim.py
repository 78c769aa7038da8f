"""Modem lines for programs on serve's pty: an LD_PRELOAD library, and ``al5d-fw launch``.

A pseudo-terminal has no modem lines: ``ioctl(TIOCMGET / TIOCMSET / TIOCMBIS / TIOCMBIC)``
fails with ENOTTY, and Mono's ``System.IO.Ports.SerialPort.Open`` gives up on it. The C
library ``shim/al5d_modem_lines.c`` (package data) wraps libc's ``ioctl``: only where the
real call fails with ENOTTY or EINVAL on a terminal does it answer those four requests
itself (DTR and RTS as the program set them, DSR, CTS and CD on); everything else passes
through. Linux only (:class:`ShimError` elsewhere, naming what to use instead).

:func:`library_path` builds it on first use, with the compiler rules of ``al5d-fw
crosscheck`` (:func:`al5d_fw.user_c.build.find_compiler`), into a per-user cache:
``${XDG_CACHE_HOME:-~/.cache}/al5d-fw/shim/<digest>/libal5d_modem_lines.so``, the digest
(16 hex digits of a SHA-256) covering the source's bytes, the compiler command and the
flags, so that another source or compiler builds anew. The library is compiled into a
temporary file in that folder and renamed into place: processes building at once all end
with a whole library.

:func:`run_launch` (``al5d-fw launch [serve options] -- PROGRAM ARGS...``) starts serve in
this process (its pty always), or attaches to a running one whose ``--link`` is given, and
runs PROGRAM with the library added to LD_PRELOAD (for PROGRAM only) and the port's name in
``AL5D_FW_PORT``; when PROGRAM exits it stops serve and returns PROGRAM's exit status.
Everything launch itself prints goes to stderr, so PROGRAM's stdout stays its own.
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import os
import shlex
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Callable, Mapping, Sequence
from importlib import resources
from pathlib import Path

from al5d_fw.errors import Al5dError
from al5d_fw.interrupt import Terminated, deferred
from al5d_fw.link.server import ServeError, ServeOptions, Server
from al5d_fw.user_c.build import find_compiler, run_compiler

SOURCE = "al5d_modem_lines.c"
LIBRARY = "libal5d_modem_lines.so"
CFLAGS = ("-O2", "-fPIC", "-shared", "-Wall")
LIBS = ("-ldl",)
DIGEST_CHARS = 16
PORT_VARIABLE = "AL5D_FW_PORT"
"""The environment variable that gives PROGRAM the port's name."""
POLL_S = 0.1
"""How often launch looks at PROGRAM and at the board thread, seconds."""
GRACE_S = 2.0
"""How long PROGRAM is given to end after a signal before the next, stronger one."""

Log = Callable[[str], None]


class ShimError(Al5dError):
    """The modem-line library cannot be used here: another system, an unwritable cache."""


class LaunchError(Al5dError):
    """``al5d-fw launch`` cannot run PROGRAM, or cannot attach with the options given."""


def check_platform() -> None:
    """ShimError, saying what to use instead, on any system but Linux."""
    if sys.platform.startswith("linux"):
        return
    instead = {
        "win32": "on Windows use a com0com pair and 'al5d-fw serve --port COMn'",
        "darwin": "on macOS a program that opens a pty needs nothing ('al5d-fw serve --link "
        "PATH'); a .NET one needs a serial pair with modem lines and 'al5d-fw serve --port'",
    }.get(
        sys.platform,
        "a program that opens a pty needs nothing ('al5d-fw serve --link PATH'); one that "
        "needs modem lines needs a serial pair that has them and 'al5d-fw serve --port'",
    )
    raise ShimError(f"the modem-line library is Linux-only (LD_PRELOAD); {instead}")


def read_source() -> bytes:
    """The C source shipped with the package."""
    return (resources.files("al5d_fw.link") / "shim" / SOURCE).read_bytes()


def cache_folder() -> Path:
    """``$XDG_CACHE_HOME/al5d-fw/shim`` (an absolute XDG_CACHE_HOME), else
    ``~/.cache/al5d-fw/shim``."""
    xdg = os.environ.get("XDG_CACHE_HOME", "")
    base = Path(xdg) if os.path.isabs(xdg) else Path.home() / ".cache"
    return base / "al5d-fw" / "shim"


def digest(source: bytes, compiler: Sequence[str]) -> str:
    """The cache folder's name for ``source`` built by ``compiler`` with :data:`CFLAGS`."""
    command = "\0".join([*compiler, *CFLAGS, *LIBS]).encode()
    return hashlib.sha256(source + b"\0\0" + command).hexdigest()[:DIGEST_CHARS]


def library_path(
    cc: str | None = None, source: bytes | None = None, log: Log | None = None
) -> Path:
    """The built library, compiled on first use (``log`` is told when it compiles) from
    ``source`` (default: the package's) with ``cc`` (else $CC, else gcc or cc on PATH).
    ShimError off Linux or for an unwritable cache; BuildError (NoCompilerError,
    CompileError) as crosscheck's."""
    check_platform()
    code = read_source() if source is None else source
    compiler = find_compiler(cc)
    folder = cache_folder() / digest(code, compiler)
    library = folder / LIBRARY
    try:
        if library.is_file():
            return library
    except OSError as error:
        raise _cache_error("read", folder, error) from None
    temporaries: list[str] = []
    try:
        try:
            folder.mkdir(parents=True, exist_ok=True)
            fd, built_c = tempfile.mkstemp(suffix=".c", prefix=".build-", dir=folder)
            os.close(fd)
            built_so = built_c.removesuffix(".c") + ".so"  # as unique; made by the compiler
            temporaries += [built_c, built_so]
            Path(built_c).write_bytes(code)
        except OSError as error:
            raise _cache_error("write", folder, error) from None
        if log is not None:
            log(f"compiling {LIBRARY} with {shlex.join(compiler)} into {folder} (once)")
        run_compiler([*compiler, *CFLAGS, "-o", built_so, built_c, *LIBS], SOURCE)
        os.replace(built_so, library)
    finally:
        for name in temporaries:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(name)
    return library


def _cache_error(what: str, folder: Path, error: OSError) -> ShimError:
    return ShimError(
        f"cannot {what} the library cache {folder}: {error.strerror or error} "
        "(set XDG_CACHE_HOME to a writable folder)"
    )


def preload_environment(environ: Mapping[str, str], library: Path) -> dict[str, str]:
    """``environ`` with ``library`` appended to LD_PRELOAD (unless already there)."""
    env = dict(environ)
    present = env.get("LD_PRELOAD", "").replace(" ", ":").split(":")
    if str(library) not in present:
        env["LD_PRELOAD"] = ":".join([*filter(None, present), str(library)])
    return env


def is_live_link(link: Path) -> bool:
    """``link`` is a symlink to a pty slave that exists (a running serve's ``--link``: its
    master is held), found without opening it (a real serial device is never touched)."""
    from al5d_fw.link.pty import is_pty_slave  # POSIX only: after check_platform

    return link.is_symlink() and is_pty_slave(os.path.realpath(link))


def _log(text: str) -> None:
    """One line of launch's on stderr."""
    print(f"al5d-fw launch: {text}", file=sys.stderr, flush=True)


def run_launch(options: ServeOptions, command: Sequence[str], cc: str | None = None) -> int:
    """Run ``command`` beside serve (started with ``options``, or attached to when
    ``options.link`` is live) with the library preloaded; PROGRAM's exit status (128 + N
    after signal N), serve's (2, 4) if the board failed or an output could not be written.
    Ctrl-C, SIGTERM and SIGHUP end PROGRAM and serve, then propagate. Everything it prints
    goes to stderr."""
    check_platform()
    if shutil.which(command[0]) is None:
        raise LaunchError(f"{command[0]}: no such program (not found, or not executable)")
    env = preload_environment(os.environ, library_path(cc, log=_log))
    link = options.link
    if link is not None and is_live_link(link):
        if dataclasses.replace(options, link=None) != ServeOptions():
            raise LaunchError(
                f"--link {link} is already served: launch attaches to it, and the other "
                "serve options cannot apply (drop them, or give a --link nothing serves)"
            )
        _log(f"attaching to the serve behind {link}")
        return _run_program(command, env, str(link), lambda: False)
    server = Server(dataclasses.replace(options, pty=True), log=_log)
    return _launch_with_server(server, command, env)


def _launch_with_server(server: Server, command: Sequence[str], env: dict[str, str]) -> int:
    started = False
    status = 0
    try:
        with deferred():  # a SIGTERM or SIGHUP is raised once the start is complete
            try:
                server.start()
            except ServeError as error:
                _log(str(error))
                return error.exit_code
            started = True
        for line in server.endpoints():
            _log(line)
        port = str(server.options.link or server.pty_path)
        status = _run_program(command, env, port, lambda: not server.running)
    finally:
        if started:
            failed = not server.running  # the board thread ended by itself
            try:
                server.stop()
            except ServeError as error:
                _log(str(error))
                status = error.exit_code if failed or status == 0 else status
            print(server.summary(), file=sys.stderr, flush=True)
    return status


def _run_program(
    command: Sequence[str], env: dict[str, str], port: str, failed: Callable[[], bool]
) -> int:
    """Run PROGRAM to its end, or until ``failed()`` (serve's board thread ended; PROGRAM is
    then ended): its exit status, 128 + N after signal N."""
    _log(f"in {command[0]}, open the port {port} (57600 baud; also in ${PORT_VARIABLE})")
    try:
        process = subprocess.Popen(list(command), env={**env, PORT_VARIABLE: port})
    except OSError as error:
        raise LaunchError(f"{command[0]}: cannot run it: {error.strerror or error}") from None
    try:
        while process.poll() is None:
            if failed():
                _log(f"the board stopped; ending {command[0]}")
                _end(process, None)
                break
            with contextlib.suppress(subprocess.TimeoutExpired):
                process.wait(POLL_S)
    except KeyboardInterrupt as interrupt:  # Ctrl-C, SIGTERM, SIGHUP
        _end(process, interrupt)
        raise
    code = process.wait()
    return code if code >= 0 else 128 - code


def _end(process: subprocess.Popen[bytes], interrupt: KeyboardInterrupt | None) -> None:
    """End PROGRAM: the stop signal launch got is passed on (a Ctrl-C reached it from the
    terminal already), then SIGTERM, then SIGKILL, :data:`GRACE_S` apart; a second Ctrl-C
    kills it at once."""
    steps: list[Callable[[], None]] = [process.terminate, process.kill]
    if isinstance(interrupt, Terminated):
        steps[0] = lambda: process.send_signal(interrupt.signum)
    elif interrupt is not None:
        steps.insert(0, lambda: None)
    try:
        for step in steps:
            if process.poll() is not None:
                return
            step()
            with contextlib.suppress(subprocess.TimeoutExpired):
                process.wait(GRACE_S)
    except KeyboardInterrupt:
        process.kill()
        process.wait()
