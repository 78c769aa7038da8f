"""A pseudo-terminal endpoint (POSIX only: import this module only where a pty is made).

The slave is put in raw mode at 57600 8N1, and the server keeps a slave descriptor open for
its whole life: clients may open, close and reopen the device any number of times, and the
master never sees the hang-up (EIO) of a slave nobody holds (handled anyway: it only means
a short pause). ``--link`` makes a symlink to the slave, removed on close if it still
points to this pty (:meth:`PtyEndpoint.close`: Ctrl-C, SIGTERM, SIGHUP, a failed start, the
end of serve; only SIGKILL leaves it, and the next ``--link`` there replaces it).

What may be at the ``--link`` path already (:func:`link_problem`):

- nothing: the link is created (``symlink(2)``, which never replaces anything);
- a symlink whose target is gone (a serve that was killed) or a pty slave (``/dev/pts/N``,
  ``/dev/ttysN``): replaced atomically (a new link beside it, renamed over it);
- anything else is refused and left as it is: a device node (a real serial port), a
  symlink to one (a udev-made ``/dev/serial/by-id/...`` or ``/dev/ttyUSB0`` alias: taking
  its name would hide the device), to a regular file or a directory; a file, a directory.

Creating a name in ``/dev`` needs root (or a udev rule, or ``sudo``): without permission the
error says so, and that a path one can write (``--link ./ttyAL5D``) works as well. A GUI
that lists only ``/dev/ttyS*``, ``/dev/ttyUSB*`` and ``/dev/ttyACM*`` (Mono's
``SerialPort.GetPortNames``) sees ``--link /dev/ttyUSB9``.

Board bytes are written to the master without blocking. A pty cannot tell whether anybody
has the slave open, so what the board sends while no client reads stays in the kernel's tty
buffer (about 20 KB on Linux, some 3.5 s at line rate; docs/serve.md gives the measurement)
and reaches the next reader unless it flushes its input on opening, as pyserial does; once
that buffer is full, further bytes are discarded and counted.

The termios settings a client applies to the slave are polled every :data:`POLL_S`: speed,
CSIZE, PARENB/PARODD (CMSPAR where it exists) and CSTOPB.
"""

from __future__ import annotations

import contextlib
import errno
import os
import re
import select
import stat
import termios
import threading
import time
import tty
from pathlib import Path

from al5d_fw.errors import Al5dError
from al5d_fw.link.endpoint import (
    BOARD_LINE,
    POLL_S,
    Endpoint,
    Inbox,
    LineChange,
    LineSettings,
    start_thread,
)

READ_BYTES = 4096
EIO_PAUSE_S = 0.05
"""Pause after a master read fails with EIO (no slave open), seconds."""

_SPEEDS = {
    getattr(termios, f"B{rate}"): rate
    for rate in (
        50, 75, 110, 134, 150, 200, 300, 600, 1200, 1800, 2400, 4800, 9600, 19200, 38400,
        57600, 115200, 230400, 460800, 500000, 576000, 921600, 1000000, 1152000, 1500000,
        2000000, 2500000, 3000000, 3500000, 4000000,
    )
    if hasattr(termios, f"B{rate}")
}  # fmt: skip
_SIZES = {termios.CS5: 5, termios.CS6: 6, termios.CS7: 7, termios.CS8: 8}
_CMSPAR = getattr(termios, "CMSPAR", 0)
_CFLAG, _ISPEED, _OSPEED = 2, 4, 5


class LinkError(Al5dError, OSError):
    """The ``--link`` path cannot be used (the message says why, on one line)."""


PTY_SLAVE = re.compile(r"/dev/pts/\d+|/dev/ttys\d+")
"""The names ``openpty`` gives pty slaves: ``/dev/pts/N`` (Linux, the BSDs), ``/dev/ttysN``
(macOS)."""


def is_pty_slave(path: str) -> bool:
    """``path`` (resolved) is a character device named as a pty slave."""
    try:
        mode = os.stat(path).st_mode
    except OSError:
        return False
    return stat.S_ISCHR(mode) and PTY_SLAVE.fullmatch(path) is not None


def _kind(mode: int) -> str:
    """What a file of ``mode`` is, in words."""
    kinds = (
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
        (stat.S_ISDIR, "a directory"),
        (stat.S_ISFIFO, "a FIFO"),
        (stat.S_ISSOCK, "a socket"),
    )
    return next((name for test, name in kinds if test(mode)), "a file")


def link_problem(link: Path) -> str | None:
    """Why serve must not replace what is at ``link`` (None: nothing is there, or a symlink
    to a pty slave or to nothing, which may be replaced)."""
    try:
        mode = os.lstat(link).st_mode
    except FileNotFoundError:
        return None
    if not stat.S_ISLNK(mode):
        what = _kind(mode)
        hint = " (a real serial port?)" if stat.S_ISCHR(mode) else ""
        return f"exists and is {what}{hint}: serve replaces only an old link to a pty"
    target = os.path.realpath(link)
    try:
        target_mode = os.stat(target).st_mode
    except OSError:
        return None  # a dangling link: a serve that was killed left it
    if is_pty_slave(target):
        return None
    return (
        f"is a symlink to {_kind(target_mode)}, {target}: serve replaces only an old link "
        "to a pty (choose another name)"
    )


def permission_text(link: Path) -> str:
    """The one line for a ``--link`` that may not be created for lack of permission."""
    folder = Path(os.path.abspath(link)).parent
    if folder == Path("/dev") or Path("/dev") in folder.parents:
        return (
            f"permission denied: creating a link in {folder} needs root (run serve with sudo, "
            "or have a udev rule make the link); a path you can write works too, e.g. "
            "--link ./ttyAL5D"
        )
    return f"permission denied in {folder}: give a path you can write, e.g. --link ./ttyAL5D"


def line_settings(attrs: list[object]) -> LineSettings:
    """The line settings a ``termios.tcgetattr`` list describes (speed 0 for unknown codes)."""
    cflag = attrs[_CFLAG]
    ospeed = attrs[_OSPEED]
    assert isinstance(cflag, int) and isinstance(ospeed, int)
    odd = bool(cflag & termios.PARODD)
    parity = "N"
    if cflag & termios.PARENB and cflag & _CMSPAR:
        parity = "M" if odd else "S"
    elif cflag & termios.PARENB:
        parity = "O" if odd else "E"
    stopbits = 2 if cflag & termios.CSTOPB else 1
    return LineSettings(_SPEEDS.get(ospeed, 0), _SIZES[cflag & termios.CSIZE], parity, stopbits)


def _configure_slave(fd: int) -> None:
    """Raw mode, 57600 baud, 8N1, receiver on, modem lines ignored."""
    tty.setraw(fd)
    attrs = termios.tcgetattr(fd)
    cflag = attrs[_CFLAG] & ~(termios.CSIZE | termios.PARENB | termios.CSTOPB | _CMSPAR)
    attrs[_CFLAG] = cflag | termios.CS8 | termios.CREAD | termios.CLOCAL
    attrs[_ISPEED] = attrs[_OSPEED] = termios.B57600
    termios.tcsetattr(fd, termios.TCSANOW, attrs)


class PtyEndpoint(Endpoint):
    """A pseudo-terminal; ``path`` is the slave device once open."""

    kind = "pty"

    def __init__(self, inbox: Inbox, link: Path | None = None) -> None:
        super().__init__(inbox)
        self.link = link
        self.path: str | None = None
        self._master = -1
        self._slave = -1
        self._linked = False
        self._reader: threading.Thread | None = None

    def open(self) -> None:
        """Create the pty (and the link); start the reader."""
        master, slave = os.openpty()
        self._master, self._slave = master, slave
        _configure_slave(slave)
        os.set_blocking(master, False)
        self.path = os.ttyname(slave)
        if self.link is not None:
            self._make_link(self.link, self.path)
        self._reader = start_thread(self._read_loop, "pty reader")

    def _make_link(self, link: Path, target: str) -> None:
        """The symlink ``link`` -> ``target``; LinkError (one line) if it may not be made.

        A new name is created by ``symlink(2)`` itself, which fails rather than replace
        anything that appeared meanwhile. An old link (:func:`link_problem`: to a pty or to
        nothing) is replaced through a temporary link renamed over it, so the name never
        disappears; only in the moment between the look and the rename could something
        else take its place."""
        try:
            os.symlink(target, link)
        except FileExistsError:
            problem = link_problem(link)
            if problem is not None:
                raise LinkError(problem) from None
            self._replace_link(link, target)
        except OSError as error:
            raise LinkError(_link_error_text(link, error)) from error
        self._linked = True

    def _replace_link(self, link: Path, target: str) -> None:
        temporary = link.with_name(f".{link.name}.{os.getpid()}.tmp")
        with contextlib.suppress(FileNotFoundError):
            temporary.unlink()
        try:
            os.symlink(target, temporary)
            os.replace(temporary, link)
        except OSError as error:
            with contextlib.suppress(OSError):
                temporary.unlink()
            raise LinkError(_link_error_text(link, error)) from error

    def describe(self) -> str:
        """``pty /dev/pts/4`` (and its link)."""
        text = f"pty {self.path}"
        return f"{text} (link {self.link})" if self._linked else text

    def option(self) -> str:
        """``--link PATH`` or ``--pty``."""
        return "--pty" if self.link is None else f"--link {self.link}"

    def _read_loop(self) -> None:
        last = BOARD_LINE
        while not self._closed.is_set():
            last = self._poll_line(last)
            try:
                ready, _, _ = select.select([self._master], [], [], POLL_S)
                data = os.read(self._master, READ_BYTES) if ready else b""
            except BlockingIOError:
                continue
            except OSError as error:
                if self._closed.is_set() or error.errno not in (errno.EIO, errno.EINTR):
                    return
                time.sleep(EIO_PAUSE_S)
                continue
            if not self.feed(data):
                return

    def _poll_line(self, last: LineSettings) -> LineSettings:
        try:
            line = line_settings(termios.tcgetattr(self._slave))
        except (termios.error, OSError):
            return last
        if line != last:
            self.inbox.put_control(LineChange(self.kind, line))
        return line

    def write(self, data: bytes) -> None:
        """Into the pty; what the kernel buffer cannot take is discarded (counted)."""
        try:
            written = os.write(self._master, data)
        except (BlockingIOError, OSError):
            written = 0
        self.bytes_out += written
        self.discarded += len(data) - written

    def close(self) -> None:
        """Stop the reader, remove the link, close both descriptors."""
        self._closed.set()
        if self._reader is not None:
            self._reader.join(2 * POLL_S + EIO_PAUSE_S)
        if self._linked and self.link is not None:
            self._remove_link(self.link)
        for fd in (self._master, self._slave):
            if fd >= 0:
                with contextlib.suppress(OSError):
                    os.close(fd)
        self._master = self._slave = -1

    def _remove_link(self, link: Path) -> None:
        with contextlib.suppress(OSError):
            if link.is_symlink() and os.readlink(link) == self.path:
                link.unlink()
        self._linked = False


def _link_error_text(link: Path, error: OSError) -> str:
    """Why the link could not be made, on one line."""
    if error.errno in (errno.EACCES, errno.EPERM):
        return permission_text(link)
    if error.errno == errno.ENOENT:
        return f"no such directory {Path(os.path.abspath(link)).parent}"
    return error.strerror or str(error)
