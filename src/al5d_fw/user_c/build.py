"""Compiling a user's C: the header, the compiler discovery and the flags.

``al5d-fw crosscheck`` and the C configurations (``--c``, ``c=``, ``c_sources``) share these
rules. The user's files are compiled into one shared library with

    CC -O2 -fPIC -shared -ffp-contract=off -Wall -include crosscheck.h -I<each file's dir>
       CFLAGS ... -o user.so FILES -lm

so that a definition with another signature than crosscheck.h's fails to compile, and no
multiply-add is fused (each float operation rounds, as in the port). A second library,
``crosscheck_driver.c``, holds the array loops of the batched calls. ``CC`` is the given
compiler (it may carry arguments), else ``$CC``, else ``gcc`` or ``cc`` on PATH.

:func:`build` compiles a configuration's sources once per process (same files, same bytes,
same flags and compiler: the same library) into a folder removed at exit.
"""

from __future__ import annotations

import atexit
import hashlib
import os
import re
import shlex
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Sequence
from contextlib import ExitStack
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from al5d_fw.errors import Al5dError
from al5d_fw.firmware.fixed_point import CSource

HEADER = "crosscheck.h"
DRIVER = "crosscheck_driver.c"
CFLAGS = ("-O2", "-fPIC", "-shared", "-ffp-contract=off", "-Wall")
"""Flags of every compilation: no fused multiply-add, so each float operation rounds."""
COMPILERS = ("gcc", "cc")
"""The compilers looked for on PATH when neither ``--cc`` nor ``$CC`` names one."""
COMPILE_TIMEOUT_S = 300
SUFFIX = ".dll" if sys.platform == "win32" else ".so"


_DIAGNOSTIC = re.compile(r"(^|\s)(fatal )?error:")
"""A compiler's error line (GCC, Clang: ``file:line:col: error: ...``)."""


class BuildError(Al5dError, ValueError):
    """The user's C cannot be built: no compiler, a failed compilation, a changed file."""


class NoCompilerError(BuildError):
    """No C compiler: the message names the ones looked for."""


class CompileError(BuildError):
    """A compilation failed: ``str()`` holds the command and the compiler's messages,
    :attr:`summary` one line with the first error."""

    def __init__(self, what: str, command: list[str], code: int, output: str) -> None:
        super().__init__(f"compiling {what} failed (exit {code}):\n{shlex.join(command)}\n{output}")
        lines = [line.strip() for line in output.splitlines() if line.strip()]
        first = next(
            (line for line in lines if _DIAGNOSTIC.search(line)), lines[0] if lines else ""
        )
        more = f"; {len(lines) - 1} more lines from the compiler" if len(lines) > 1 else ""
        self.summary = f"compiling {what} failed (exit {code}): {first}{more}"


def find_compiler(cc: str | None = None) -> list[str]:
    """The compiler command: ``cc`` (may carry arguments), else $CC, else gcc or cc on PATH;
    NoCompilerError naming what was looked for."""
    if cc is not None and cc.strip():
        return _named_compiler(cc, "--cc")
    env = os.environ.get("CC", "").strip()
    if env:
        return _named_compiler(env, "$CC")
    for name in COMPILERS:
        path = shutil.which(name)
        if path is not None:
            return [path]
    raise NoCompilerError(
        f"no C compiler found: looked for --cc, $CC, {' and '.join(COMPILERS)} on PATH"
    )


def _named_compiler(text: str, source: str) -> list[str]:
    argv = shlex.split(text)
    if not argv or shutil.which(argv[0]) is None:
        raise NoCompilerError(f"C compiler {text!r} ({source}) not found on PATH")
    return argv


def run_compiler(cmd: list[str], what: str) -> None:
    """Run one compiler command ``cmd`` on ``what`` (named in the errors): BuildError if it
    cannot run or times out, CompileError with its messages if it fails."""
    try:
        done = subprocess.run(
            cmd, capture_output=True, text=True, check=False, timeout=COMPILE_TIMEOUT_S
        )
    except (OSError, subprocess.TimeoutExpired) as error:
        raise BuildError(f"could not run the C compiler ({shlex.join(cmd)}): {error}") from None
    if done.returncode != 0:
        raise CompileError(what, cmd, done.returncode, (done.stderr + done.stdout).strip())


def compile_sources(
    sources: Sequence[Path], out_dir: Path, cc: str | None = None, cflags: str = ""
) -> tuple[Path, Path]:
    """Compile the user's ``sources`` (with crosscheck.h forced in) and the driver into
    ``out_dir``: the paths of (user library, driver library)."""
    for src in sources:
        if not src.is_file():
            raise BuildError(f"{src}: no such file")
    compiler = find_compiler(cc)
    package = resources.files("al5d_fw.user_c")
    with ExitStack() as stack:
        header = stack.enter_context(resources.as_file(package / HEADER))
        driver = stack.enter_context(resources.as_file(package / DRIVER))
        includes = [f"-I{d}" for d in dict.fromkeys(str(s.resolve().parent) for s in sources)]
        user_lib = out_dir / f"user{SUFFIX}"
        cmd = [*compiler, *CFLAGS, "-include", str(header), *includes, *shlex.split(cflags)]
        cmd += ["-o", str(user_lib), *(str(s) for s in sources), "-lm"]
        run_compiler(cmd, " ".join(str(s) for s in sources))
        driver_lib = out_dir / f"driver{SUFFIX}"
        run_compiler([*compiler, *CFLAGS, "-o", str(driver_lib), str(driver)], DRIVER)
    return user_lib, driver_lib


@dataclass(frozen=True)
class Library:
    """A compiled configuration: the user's library and the driver's."""

    user: Path
    driver: Path


_BUILT: dict[tuple[object, ...], Library] = {}
_FOLDER: list[Path] = []


def _build_folder() -> Path:
    """This process's folder of compiled libraries (removed at exit)."""
    if not _FOLDER:
        folder = Path(tempfile.mkdtemp(prefix="al5d-user-c-"))
        atexit.register(shutil.rmtree, folder, True)
        _FOLDER.append(folder)
    return _FOLDER[0]


def check_unchanged(sources: Sequence[CSource]) -> None:
    """BuildError if a file's bytes are no longer those the configuration hashed (the trace
    header would name code other than what ran)."""
    for source in sources:
        try:
            digest = hashlib.sha256(source.path.read_bytes()).hexdigest()
        except OSError as error:
            raise BuildError(f"{source.path}: cannot read the C file: {error.strerror}") from None
        if digest != source.sha256:
            raise BuildError(f"{source.path}: changed since it was read; run again")


def build(sources: Sequence[CSource], cflags: str = "", cc: str | None = None) -> Library:
    """The library of ``sources`` compiled with ``cflags``: compiled on the first call,
    the same files again afterwards (BuildError with the reason)."""
    check_unchanged(sources)
    compiler = tuple(find_compiler(cc))
    key = (tuple(sources), cflags, compiler)
    if key not in _BUILT:
        out = Path(tempfile.mkdtemp(dir=_build_folder()))
        user, driver = compile_sources([s.path for s in sources], out, cc, cflags)
        _BUILT[key] = Library(user, driver)
    return _BUILT[key]
