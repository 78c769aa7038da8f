"""The modem-line library (al5d_fw.link.shim) and ``al5d-fw shim`` / ``al5d-fw launch``:
on a pty TIOCMGET fails without the library and answers DSR|CTS|CD|DTR|RTS with it, DTR and
RTS follow TIOCMSET/TIOCMBIS/TIOCMBIC, everything else is the real ioctl's; the build is
cached per source and compiler; launch runs a program that really talks to the board through
the preloaded library, exits with its status and stops serve; off Linux, one line."""

from __future__ import annotations

import ctypes
import errno
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import textwrap
from pathlib import Path

import pytest
from link_helpers import TIMEOUT_S, run_unprivileged, wait_until
from waits import reaped

from al5d_fw.cli import main
from al5d_fw.link.shim import LIBRARY, ShimError, library_path, read_source
from al5d_fw.user_c.build import CompileError

pytestmark = pytest.mark.skipif(
    not sys.platform.startswith("linux"), reason="the modem-line library is Linux-only"
)

DSR, CTS, CD, DTR, RTS = 0x100, 0x020, 0x040, 0x002, 0x004
"""The TIOCM_* bits of Linux (asm-generic/termios.h)."""
ALL_ON = DSR | CTS | CD | DTR | RTS
PRELOADED = "libm.so.6"
"""A library already in LD_PRELOAD when launch starts: launch appends to it."""

PROBE = r"""
import errno, fcntl, json, os, struct, sys, tempfile, termios, time, tty

def mget(fd):
    try:
        return struct.unpack("i", fcntl.ioctl(fd, termios.TIOCMGET, struct.pack("i", 0)))[0]
    except OSError as error:
        return errno.errorcode[error.errno]

def mset(fd, request, value):
    try:
        fcntl.ioctl(fd, request, struct.pack("i", value))
    except OSError as error:
        return errno.errorcode[error.errno]
    return mget(fd)

master, slave = os.openpty()
tty.setraw(slave)
out = {"get": mget(slave)}
out["bic dtr"] = mset(slave, termios.TIOCMBIC, termios.TIOCM_DTR)
out["bis dtr"] = mset(slave, termios.TIOCMBIS, termios.TIOCM_DTR)
out["set 0"] = mset(slave, termios.TIOCMSET, 0)
out["set rts|dsr"] = mset(slave, termios.TIOCMSET, termios.TIOCM_RTS | termios.TIOCM_DSR)
read_end, write_end = os.pipe()
out["pipe"] = mget(read_end)
out["pipe set"] = mset(read_end, termios.TIOCMSET, 0)
with tempfile.TemporaryFile() as regular:
    out["file"] = mget(regular.fileno())
out["closed"] = mget(write_end + 100)
out["tcgets"] = fcntl.ioctl(slave, termios.TCGETS, bytes(64)).hex()
os.write(master, b"hello")
deadline = time.monotonic() + 10
while True:
    waiting = struct.unpack("i", fcntl.ioctl(slave, termios.FIONREAD, struct.pack("i", 0)))[0]
    if waiting == 5 or time.monotonic() > deadline:
        break
    time.sleep(0.01)
out["fionread"] = waiting
print(json.dumps(out))
"""

PROGRAM = r"""
import fcntl, json, os, struct, sys, termios
from pathlib import Path
from al5d_fw.host.client import Client

port = os.environ["AL5D_FW_PORT"]
fd = os.open(port, os.O_RDWR | os.O_NOCTTY)
try:
    lines = struct.unpack("i", fcntl.ioctl(fd, termios.TIOCMGET, struct.pack("i", 0)))[0]
except OSError as error:
    lines = error.strerror
os.close(fd)
with Client(port, timeout=10) as client:
    heap = client.free_heap().free_bytes

def mapped(pid):
    return "libal5d_modem_lines.so" in Path(f"/proc/{pid}/maps").read_text()

def preload(pid):
    for entry in Path(f"/proc/{pid}/environ").read_bytes().split(b"\0"):
        if entry.startswith(b"LD_PRELOAD="):
            return entry.decode().partition("=")[2]
    return None

report = {
    "port": port, "lines": lines, "heap": heap, "argv": sys.argv[1:],
    "preload": os.environ.get("LD_PRELOAD"), "mapped": mapped("self"),
    "launcher mapped": mapped(os.getppid()), "launcher preload": preload(os.getppid()),
}
Path(sys.argv[1]).write_text(json.dumps(report))
sys.exit(int(sys.argv[2]))
"""

SLEEPER = r"""
import os, sys, time
from pathlib import Path

try:
    Path(sys.argv[1]).write_text(str(os.getpid()))
    time.sleep(60)
except KeyboardInterrupt:
    sys.exit(3)
"""


@pytest.fixture(scope="session")
def cache(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """An XDG_CACHE_HOME with the library built in it (once per session)."""
    home = tmp_path_factory.mktemp("xdg-cache")
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("XDG_CACHE_HOME", str(home))
        library_path()
    return home


@pytest.fixture
def library(cache: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """The library (built in :func:`cache`, which this test's process then uses)."""
    monkeypatch.setenv("XDG_CACHE_HOME", str(cache))
    return library_path()


def _probe(preload: Path | None) -> dict[str, object]:
    """What :data:`PROBE` sees in a child python, with ``preload`` in LD_PRELOAD or none."""
    env = {key: value for key, value in os.environ.items() if key != "LD_PRELOAD"}
    if preload is not None:
        env["LD_PRELOAD"] = str(preload)
    done = subprocess.run(
        [sys.executable, "-c", PROBE],
        env=env,
        capture_output=True,
        text=True,
        timeout=TIMEOUT_S,
        check=True,
    )
    result: dict[str, object] = json.loads(done.stdout)
    return result


def test_without_the_library_a_pty_has_no_modem_lines() -> None:
    import fcntl
    import termios

    master, slave = os.openpty()
    try:
        with pytest.raises(OSError, match="Inappropriate ioctl for device") as info:
            fcntl.ioctl(slave, termios.TIOCMGET, bytes(4))
        assert info.value.errno == errno.ENOTTY
    finally:
        os.close(master)
        os.close(slave)
    seen = _probe(None)
    assert seen["get"] == "ENOTTY" and seen["set 0"] == "ENOTTY" and seen["bic dtr"] == "ENOTTY"


def test_with_the_library_the_pty_has_modem_lines(library: Path) -> None:
    seen = _probe(library)
    assert seen["get"] == ALL_ON == 0x166
    assert seen["bic dtr"] == ALL_ON & ~DTR
    assert seen["bis dtr"] == ALL_ON
    assert seen["set 0"] == DSR | CTS | CD
    assert seen["set rts|dsr"] == DSR | CTS | CD | RTS  # only DTR and RTS are the program's


def test_everything_else_is_the_real_ioctls(library: Path) -> None:
    real, preloaded = _probe(None), _probe(library)
    for key in ("pipe", "pipe set", "file", "closed", "tcgets", "fionread"):
        assert preloaded[key] == real[key], key
    assert real["pipe"] == real["pipe set"] == real["file"] == "ENOTTY"
    assert real["closed"] == "EBADF"
    assert real["fionread"] == 5  # the real answer to a call the real ioctl can answer


def test_the_build_is_reused(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    notes: list[str] = []
    first = library_path(log=notes.append)
    assert len(notes) == 1 and notes[0].startswith(f"compiling {LIBRARY} with ")
    assert first.name == LIBRARY and first.parent.parent == tmp_path / "al5d-fw" / "shim"
    stamp = first.stat().st_mtime_ns
    assert library_path(log=notes.append) == first
    assert len(notes) == 1 and first.stat().st_mtime_ns == stamp
    assert sorted(p.name for p in first.parent.iterdir()) == [LIBRARY]  # no temporary left
    ctypes.CDLL(str(first))


def test_another_source_or_compiler_builds_anew(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    package = library_path()
    changed = library_path(source=read_source() + b"\n/* changed */\n")
    gcc = shutil.which("gcc") or shutil.which("cc")
    assert gcc is not None
    other_compiler = library_path(cc=f"{gcc} -g")
    folders = {package.parent, changed.parent, other_compiler.parent}
    assert len(folders) == 3 and all(path.is_file() for path in (package, changed))
    assert library_path() == package


def test_a_source_that_does_not_compile_leaves_nothing(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    with pytest.raises(CompileError) as info:
        library_path(source=b"this is not C\n")
    assert info.value.summary.startswith("compiling al5d_modem_lines.c failed (exit 1): ")
    assert [path for path in tmp_path.rglob("*") if path.is_file()] == []


def test_the_cache_follows_xdg_cache_home_else_home(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    monkeypatch.delenv("XDG_CACHE_HOME", raising=False)
    default = tmp_path / "home" / ".cache" / "al5d-fw" / "shim"
    assert library_path().parent.parent == default
    monkeypatch.setenv("XDG_CACHE_HOME", "relative/cache")  # not absolute: ignored (XDG spec)
    assert library_path().parent.parent == default
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert library_path().parent.parent == tmp_path / "xdg" / "al5d-fw" / "shim"


def test_an_unwritable_cache_is_one_clear_line(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    monkeypatch.setenv("XDG_CACHE_HOME", str(blocker))
    with pytest.raises(ShimError) as info:
        library_path()
    message = str(info.value)
    assert message.startswith(f"cannot write the library cache {blocker}/al5d-fw/shim/")
    assert "Not a directory" in message and "\n" not in message


@pytest.mark.parametrize(("mode", "what"), [(0o555, "write"), (0o600, "read")])
def test_a_read_only_or_closed_cache_is_one_clear_line(mode: int, what: str) -> None:
    """Read-only (0o555): the folder cannot be made; closed (0o600): not even looked in."""
    with tempfile.TemporaryDirectory() as base:  # in /tmp: every parent open to others
        Path(base).chmod(0o755)
        cache = Path(base) / "cache"
        (cache / "al5d-fw").mkdir(parents=True)
        (cache / "al5d-fw").chmod(mode)
        env = {**os.environ, "XDG_CACHE_HOME": str(cache)}
        done = run_unprivileged("al5d_fw.link.shim", "shim", "--path", env=env)
    assert done.returncode == 2, done.stderr
    expected = f"al5d-fw shim: cannot {what} the library cache {cache}/al5d-fw/shim/"
    assert done.stderr.startswith(expected), done.stderr
    assert "Permission denied" in done.stderr and done.stderr.count("\n") == 1


def test_two_processes_building_at_once_both_get_a_whole_library(tmp_path: Path) -> None:
    script = "from al5d_fw.link.shim import library_path; print(library_path())"
    env = {**os.environ, "XDG_CACHE_HOME": str(tmp_path)}
    children = [
        subprocess.Popen([sys.executable, "-c", script], env=env, stdout=subprocess.PIPE, text=True)
        for _ in range(3)
    ]
    paths = {child.communicate(timeout=TIMEOUT_S)[0].strip() for child in children}
    assert [child.returncode for child in children] == [0, 0, 0]
    assert len(paths) == 1
    path = Path(paths.pop())
    ctypes.CDLL(str(path))
    assert sorted(p.name for p in path.parent.iterdir()) == [LIBRARY]


def test_shim_path_prints_the_library(tmp_path: Path) -> None:
    env = {**os.environ, "XDG_CACHE_HOME": str(tmp_path)}
    command = [sys.executable, "-m", "al5d_fw", "shim", "--path"]
    first = subprocess.run(command, env=env, capture_output=True, text=True, timeout=TIMEOUT_S)
    assert first.returncode == 0, first.stderr
    path = Path(first.stdout.strip())
    assert first.stdout.count("\n") == 1 and path.is_file() and path.suffix == ".so"
    assert path.is_relative_to(tmp_path)
    assert first.stderr.startswith("al5d-fw shim: compiling libal5d_modem_lines.so with ")
    again = subprocess.run(command, env=env, capture_output=True, text=True, timeout=TIMEOUT_S)
    assert again.returncode == 0 and again.stdout == first.stdout and again.stderr == ""


@pytest.mark.parametrize(
    ("platform", "instead"),
    [
        ("win32", "on Windows use a com0com pair and 'al5d-fw serve --port COMn'"),
        ("darwin", "on macOS a program that opens a pty needs nothing"),
        ("freebsd14", "a program that opens a pty needs nothing"),
    ],
)
def test_off_linux_both_commands_say_so_in_one_line(
    platform: str, instead: str, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setattr(sys, "platform", platform)
    for command in (["shim", "--path"], ["launch", "--", sys.executable, "-c", "pass"]):
        assert main(command) == 2
        err = capsys.readouterr().err
        head = f"al5d-fw {command[0]}: the modem-line library is Linux-only (LD_PRELOAD); "
        assert err.startswith(head) and instead in err and err.count("\n") == 1


# ------------------------------------------------------------ al5d-fw launch


def _launch(cache: Path, *arguments: str, new_session: bool = False) -> subprocess.Popen[str]:
    """``al5d-fw launch ARGUMENTS`` with the session's cache and LD_PRELOAD=libm already."""
    env = {**os.environ, "XDG_CACHE_HOME": str(cache), "LD_PRELOAD": PRELOADED}
    return subprocess.Popen(
        [sys.executable, "-m", "al5d_fw", "launch", *arguments],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=new_session,
    )


def _finish(process: subprocess.Popen[str]) -> tuple[str, str]:
    """Its stdout and stderr once it has ended (killed after :data:`TIMEOUT_S`)."""
    with reaped(process):
        return process.communicate(timeout=TIMEOUT_S)


def _script(tmp_path: Path, name: str, text: str) -> str:
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return str(path)


def _check_program_report(report_file: Path, port: str, library: Path) -> None:
    report = json.loads(report_file.read_text())
    assert report["port"] == port
    assert report["lines"] == ALL_ON  # the preload reached the program
    assert report["heap"] == 3008  # a FREEHEAP query answered through the pty
    assert report["argv"] == [str(report_file), "7", "--trace", "x"]
    assert report["preload"] == f"{PRELOADED}:{library}"  # appended to the one given
    assert report["mapped"] is True
    assert report["launcher mapped"] is False  # the emulator itself is not preloaded
    assert report["launcher preload"] == PRELOADED


@pytest.mark.parametrize("with_link", [False, True], ids=["pty", "link"])
def test_launch_runs_the_program_beside_serve(
    with_link: bool, cache: Path, library: Path, tmp_path: Path
) -> None:
    link = tmp_path / "ttyAL5D"
    report = tmp_path / "report.json"
    program = [sys.executable, _script(tmp_path, "program.py", PROGRAM), str(report)]
    options = ["--link", str(link)] if with_link else []
    process = _launch(cache, *options, "--speed", "5", "--", *program, "7", "--trace", "x")
    out, err = _finish(process)
    assert process.returncode == 7, err
    assert out == "" and "Traceback" not in err
    lines = err.splitlines()
    pty = next(line for line in lines if line.startswith("al5d-fw launch: pty /dev/pts/"))
    device = pty.split()[3]
    port = str(link) if with_link else device
    assert f"al5d-fw launch: in {sys.executable}, open the port {port} (57600 baud" in err
    _check_program_report(report, port, library)
    assert "host -> board: 3 bytes" in err and "pty " + device + ": 3 bytes in" in err
    assert not link.is_symlink()
    wait_until(lambda: not os.path.exists(device), "the pty to go")


def test_launch_attaches_to_a_running_serve(cache: Path, library: Path, tmp_path: Path) -> None:
    link = tmp_path / "ttyAL5D"
    serve = subprocess.Popen(
        [sys.executable, "-m", "al5d_fw", "serve", "--link", str(link), "--speed", "5"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    with reaped(serve):
        wait_until(link.is_symlink, "serve's link")
        report = tmp_path / "report.json"
        program = [sys.executable, _script(tmp_path, "program.py", PROGRAM), str(report)]
        process = _launch(cache, "--link", str(link), "--", *program, "7", "--trace", "x")
        _, err = _finish(process)
        assert process.returncode == 7, err
        assert f"al5d-fw launch: attaching to the serve behind {link}" in err
        assert "virtual time" not in err  # not launch's serve: no summary, still running
        _check_program_report(report, str(link), library)
        assert serve.poll() is None and link.is_symlink()
        serve.send_signal(signal.SIGINT)
        out, serve_err = _finish(serve)
    assert serve.returncode == 0, serve_err
    assert "host -> board: 3 bytes" in out and not link.is_symlink()


def test_attaching_takes_no_other_serve_option(
    library: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    master, slave = os.openpty()  # a live link: a pty whose master is held
    link = tmp_path / "ttyAL5D"
    link.symlink_to(os.ttyname(slave))
    try:
        status = main(["launch", "--link", str(link), "--speed", "2", "--", sys.executable])
    finally:
        os.close(master)
        os.close(slave)
    assert status == 2
    err = capsys.readouterr().err
    assert err.startswith(f"al5d-fw launch: --link {link} is already served: ")
    assert err.count("\n") == 1


@pytest.mark.parametrize(
    ("signum", "status"), [(signal.SIGTERM, 143), (signal.SIGINT, 130)], ids=["term", "int"]
)
def test_a_stop_signal_ends_program_and_serve(
    signum: int, status: int, cache: Path, tmp_path: Path
) -> None:
    link, pid_file = tmp_path / "ttyAL5D", tmp_path / "pid"
    sleeper = [sys.executable, _script(tmp_path, "sleeper.py", SLEEPER), str(pid_file)]
    process = _launch(cache, "--link", str(link), "--", *sleeper, new_session=True)
    try:
        wait_until(pid_file.exists, "the program to start")
        wait_until(lambda: pid_file.read_text() != "", "the program's pid")
        pid = int(pid_file.read_text())
        if signum == signal.SIGINT:  # Ctrl-C: the terminal signals the whole process group
            os.killpg(process.pid, signum)
        else:  # kill, systemd: the launcher alone
            process.send_signal(signum)
        _, err = _finish(process)
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
            process.communicate()
    assert process.returncode == status, err
    assert "Traceback" not in err
    assert err.rstrip().endswith("al5d-fw: interrupted" + (" (SIGTERM)" if status == 143 else ""))
    assert "virtual time" in err and not link.is_symlink()
    with pytest.raises(ProcessLookupError):
        os.kill(pid, 0)


CRASH_ON_Y = """
    int32_t twin_pwm_match(int joint, int32_t value)
    {
        if (joint == 0 && value > 1000) { volatile int *p = 0; return *p; }
        return 36500 - value * 5 / 2;
    }
"""

MOVER = r"""
import os, sys, time
from pathlib import Path
from al5d_fw.host.client import Client
from al5d_fw.protocol import Coordinate, MessageId

with Client(os.environ["AL5D_FW_PORT"], timeout=10) as client:
    client.power_on()
    Path(sys.argv[1]).write_text(str(os.getpid()))
    client.send(Coordinate(MessageId.Y, 120))
    time.sleep(60)
"""


def test_a_board_that_fails_ends_the_program(cache: Path, tmp_path: Path) -> None:
    crash = _script(tmp_path, "crash.c", CRASH_ON_Y)
    pid_file = tmp_path / "pid"
    mover = [sys.executable, _script(tmp_path, "mover.py", MOVER), str(pid_file)]
    process = _launch(cache, "--speed", "5", "--c", crash, "--", *mover)
    _, err = _finish(process)
    assert process.returncode == 4, err
    assert f"al5d-fw launch: the board stopped; ending {sys.executable}" in err
    assert "al5d-fw launch: user C: twin_pwm_match crashed (SIGSEGV)" in err
    assert "virtual time" in err and "Traceback" not in err
    with pytest.raises(ProcessLookupError):
        os.kill(int(pid_file.read_text()), 0)


def test_a_missing_program_is_one_line(library: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["launch", "--", "no-such-program-al5d", "--flag"]) == 2
    err = capsys.readouterr().err
    assert (
        err
        == "al5d-fw launch: no-such-program-al5d: no such program (not found, or not executable)\n"
    )


@pytest.mark.parametrize(
    "arguments", [[], ["--"], [sys.executable], ["--speed", "2", sys.executable]]
)
def test_launch_needs_a_dash_dash_and_a_program(
    arguments: list[str], capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit) as stop:
        main(["launch", *arguments])
    assert stop.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("usage: al5d-fw launch [serve options] -- PROGRAM [ARGS...]")
    assert "expected -- PROGRAM [ARGS...]" in err
