"""``serve --link`` as a port name GUIs list (issue 16, item 2): a link under /dev without
permission is one clear line; the link is gone after every way serve ends; a device node,
or a symlink to anything but a pty, is never replaced (POSIX)."""

from __future__ import annotations

import contextlib
import os
import select
import signal
import socket
import stat
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from dataclasses import replace
from pathlib import Path
from typing import Any

import pytest
from link_helpers import SPEED, TIMEOUT_S, run_unprivileged, serving
from waits import reaped

from al5d_fw.link import ServeError, ServeOptions, Server

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="pseudo-terminals are POSIX")


def _pty(**changes: Any) -> ServeOptions:
    return replace(ServeOptions(pty=True, speed=SPEED), **changes)


SERVE_MODULES = (
    "al5d_fw.firmware.common_h, al5d_fw.link.command, al5d_fw.link.pty, al5d_fw.link.server, "
    "al5d_fw.user_c.options"
)
"""What serve loads before it opens its link."""


def _serve_unprivileged(*arguments: str) -> subprocess.CompletedProcess[str]:
    return run_unprivileged(SERVE_MODULES, "serve", *arguments)


def _free_dev_name() -> Path:
    """A /dev/ttyUSB name that does not exist on this machine."""
    for number in range(9, 100):
        path = Path(f"/dev/ttyUSB{number}")
        if not os.path.lexists(path):
            return path
    pytest.skip("every /dev/ttyUSB9..99 exists")


def test_a_link_in_dev_without_permission_says_root_or_a_writable_path() -> None:
    link = _free_dev_name()
    done = _serve_unprivileged("--link", str(link))
    assert done.returncode == 2, done.stderr
    assert done.stderr == (
        f"al5d-fw serve: --link {link}: permission denied: creating a link in /dev needs "
        "root (run serve with sudo, or have a udev rule make the link); a path you can "
        "write works too, e.g. --link ./ttyAL5D\n"
    )
    assert done.stdout == ""
    assert not os.path.lexists(link)
    assert not list(Path("/dev").glob(f".{link.name}.*"))  # no temporary link either


@pytest.fixture
def read_only_folder() -> Iterator[Path]:
    """A folder in /tmp that nobody may write (the pytest tmp_path is private to root)."""
    folder = Path(tempfile.mkdtemp(prefix="al5d-ro-"))
    folder.chmod(0o555)
    try:
        yield folder
    finally:
        folder.chmod(0o755)
        for path in folder.iterdir():
            path.unlink()
        folder.rmdir()


def test_a_link_in_a_folder_without_permission_names_the_folder(read_only_folder: Path) -> None:
    link = read_only_folder / "ttyAL5D"
    done = _serve_unprivileged("--link", str(link))
    assert done.returncode == 2, done.stderr
    assert done.stderr == (
        f"al5d-fw serve: --link {link}: permission denied in {read_only_folder}: give a path "
        "you can write, e.g. --link ./ttyAL5D\n"
    )
    assert list(read_only_folder.iterdir()) == []


def test_a_missing_folder_is_named(tmp_path: Path) -> None:
    link = tmp_path / "no" / "ttyAL5D"
    with pytest.raises(ServeError) as caught:
        Server(_pty(link=link)).start()
    assert str(caught.value) == f"--link {link}: no such directory {link.parent}"


def _mknod_null(path: Path) -> None:
    """A character device node with /dev/null's numbers at ``path`` (needs root)."""
    null = os.stat("/dev/null").st_rdev
    try:
        os.mknod(path, stat.S_IFCHR | 0o600, null)
    except PermissionError:
        pytest.skip("mknod needs root")


def test_a_character_device_is_never_replaced(tmp_path: Path) -> None:
    node = tmp_path / "ttyUSB0"
    _mknod_null(node)
    before = os.lstat(node)
    with pytest.raises(ServeError) as caught:
        Server(_pty(link=node)).start()
    assert str(caught.value) == (
        f"--link {node}: exists and is a character device (a real serial port?): serve "
        "replaces only an old link to a pty"
    )
    after = os.lstat(node)
    assert stat.S_ISCHR(after.st_mode) and after.st_rdev == before.st_rdev
    assert after.st_ino == before.st_ino
    assert sorted(path.name for path in tmp_path.iterdir()) == ["ttyUSB0"]


@pytest.mark.parametrize(
    ("target", "kind"),
    [
        pytest.param("/dev/null", "a character device", id="device"),
        pytest.param("node", "a character device", id="device-node-here"),
        pytest.param("file", "a file", id="file"),
        pytest.param("folder", "a directory", id="directory"),
    ],
)
def test_a_symlink_to_anything_but_a_pty_is_never_replaced(
    tmp_path: Path, target: str, kind: str
) -> None:
    """A udev-made alias (/dev/serial/by-id/..., a ttyUSB0 name) keeps pointing to its
    device; so does a link to a file or a folder."""
    (tmp_path / "file").write_text("keep me")
    (tmp_path / "folder").mkdir()
    if target == "node":
        _mknod_null(tmp_path / "node")
    aim = target if target.startswith("/") else str(tmp_path / target)
    link = tmp_path / "by-id-usb-FTDI-if00-port0"
    link.symlink_to(aim)
    with pytest.raises(ServeError) as caught:
        Server(_pty(link=link)).start()
    resolved = os.path.realpath(aim)
    assert str(caught.value) == (
        f"--link {link}: is a symlink to {kind}, {resolved}: serve replaces only an old "
        "link to a pty (choose another name)"
    )
    assert os.readlink(link) == aim
    assert not [path for path in tmp_path.iterdir() if path.name.startswith(".")]


def test_a_symlink_to_another_pty_or_to_nothing_is_replaced(tmp_path: Path) -> None:
    master, slave = os.openpty()
    try:
        old_pty = os.ttyname(slave)
        for old in (old_pty, "/dev/pts/999999", str(tmp_path / "gone")):
            link = tmp_path / "ttyAL5D"
            link.symlink_to(old)
            with serving(_pty(link=link)) as served:
                assert os.readlink(link) == served.server.pty_path != old
            assert not os.path.lexists(link)
    finally:
        os.close(master)
        os.close(slave)


def test_a_link_is_created_where_nothing_was_and_removed_at_the_stop(tmp_path: Path) -> None:
    link = tmp_path / "ttyUSB9"
    with serving(_pty(link=link)) as served:
        assert os.readlink(link) == served.server.pty_path
        assert served.server.endpoints() == [f"pty {served.server.pty_path} (link {link})"]
    assert not os.path.lexists(link)
    assert list(tmp_path.iterdir()) == []


def _first_line(process: subprocess.Popen[str]) -> str:
    assert process.stdout is not None
    ready, _, _ = select.select([process.stdout], [], [], TIMEOUT_S)
    assert ready, "serve printed nothing"
    return process.stdout.readline().strip()


@contextlib.contextmanager
def _serve(*arguments: str) -> Iterator[subprocess.Popen[str]]:
    process = subprocess.Popen(
        [sys.executable, "-m", "al5d_fw", "serve", *arguments],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    with reaped(process):
        yield process


SIGNALS = [signal.SIGINT, signal.SIGTERM, getattr(signal, "SIGHUP", signal.SIGTERM)]


@pytest.mark.parametrize("signum", SIGNALS, ids=lambda signum: signal.Signals(signum).name)
def test_the_link_is_gone_after_each_stop_signal(tmp_path: Path, signum: int) -> None:
    link = tmp_path / "ttyUSB9"
    with _serve("--link", str(link)) as process:
        line = _first_line(process)
        assert os.readlink(link) == line.split()[1]
        process.send_signal(signum)
        _, err = process.communicate(timeout=TIMEOUT_S)
    assert process.returncode == 0, err
    assert "Traceback" not in err
    assert not os.path.lexists(link)
    assert list(tmp_path.iterdir()) == []


def test_the_link_is_gone_when_the_start_fails_after_it(tmp_path: Path) -> None:
    link = tmp_path / "ttyUSB9"
    with socket.create_server(("127.0.0.1", 0)) as taken:
        port = taken.getsockname()[1]
        with _serve("--link", str(link), "--tcp", f"127.0.0.1:{port}") as process:
            _, err = process.communicate(timeout=TIMEOUT_S)
    assert process.returncode == 2
    assert err.startswith(f"al5d-fw serve: --tcp 127.0.0.1:{port}: ") and err.count("\n") == 1
    assert not os.path.lexists(link)
