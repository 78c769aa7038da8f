"""serve warns when a TCP or RFC 2217 endpoint is reachable from other machines (issue 19,
F2): bound to all interfaces (0.0.0.0, ::) or to any other non-loopback address, judged by
the bound socket's address; at the start on stderr and again in the summary. Loopback
endpoints (127.0.0.0/8, ::1, a host name that resolves to them) give no warning."""

from __future__ import annotations

import os
import select
import signal
import socket
import subprocess
import sys
from dataclasses import replace

import pytest
from link_helpers import TIMEOUT_S, serving, tcp_options
from waits import reaped

from al5d_fw.link.tcp import is_loopback

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="SIGINT to a child: POSIX")

NO_AUTH = {"tcp": "raw TCP has no authentication", "rfc2217": "RFC 2217 has no authentication"}


def _has_ipv6() -> bool:
    if not socket.has_ipv6:
        return False
    try:
        with socket.socket(socket.AF_INET6, socket.SOCK_STREAM) as probe:
            probe.bind(("::1", 0))
    except OSError:
        return False
    return True


def _serve_until_sigint(*arguments: str) -> tuple[list[str], str, str]:
    """Run ``al5d-fw serve ARGUMENTS``, wait for its endpoint lines, stop it with SIGINT;
    (the endpoint lines, stdout after them (the summary), stderr until the endpoint lines)."""
    command = [sys.executable, "-m", "al5d_fw", "serve", "--speed", "5", *arguments]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    count = sum(argument.startswith("--") and argument != "--speed" for argument in arguments)
    with reaped(process):
        assert process.stdout is not None
        ready, _, _ = select.select([process.stdout], [], [], TIMEOUT_S)
        assert ready, "serve printed no endpoint"
        # the endpoint lines come in one write: after the first, the rest are buffered
        endpoints = [process.stdout.readline().strip() for _ in range(count)]
        assert process.stderr is not None
        at_start = _available(process.stderr.fileno())
        process.send_signal(signal.SIGINT)
        out, err = process.communicate(timeout=TIMEOUT_S)
    assert process.returncode == 0, err
    return endpoints, out, at_start


def _available(fd: int) -> str:
    """What the pipe ``fd`` holds now (without waiting for more)."""
    data = b""
    while select.select([fd], [], [], 0)[0] and (chunk := os.read(fd, 65536)):
        data += chunk
    return data.decode()


def _warnings_at_start(err: str) -> list[str]:
    """The exposure warnings serve gave on stderr before it printed its endpoints."""
    return [
        line
        for line in err.splitlines()
        if line.startswith("al5d-fw serve: warning: ") and "listens on " in line
    ]


def _exposure_lines(text: str) -> list[str]:
    return [line for line in text.splitlines() if "listens on " in line]


def test_all_interfaces_over_ipv4_warn_at_the_start_and_in_the_summary() -> None:
    endpoints, out, err = _serve_until_sigint("--tcp", "0.0.0.0:0", "--rfc2217", "0.0.0.0:0")
    assert [line.split()[1].rsplit(":", 1)[0] for line in endpoints] == ["0.0.0.0", "0.0.0.0"]
    at_start = _warnings_at_start(err)
    assert len(at_start) == 2, err
    in_summary = _exposure_lines(out)
    assert [f"al5d-fw serve: {line}" for line in in_summary] == at_start
    for endpoint, line in zip(endpoints, in_summary, strict=True):
        kind = endpoint.split()[0]
        assert line.startswith(f"warning: {endpoint} listens on all network interfaces: ")
        assert "anyone who can reach this machine can connect and drive the emulated board" in line
        assert NO_AUTH[kind] in line


@pytest.mark.skipif(not _has_ipv6(), reason="no IPv6 on this machine")
def test_all_interfaces_over_ipv6_warn_too() -> None:
    endpoints, out, err = _serve_until_sigint("--tcp", "[::]:0")
    assert endpoints[0].startswith("tcp [::]:")
    (at_start,) = _warnings_at_start(err)
    (in_summary,) = _exposure_lines(out)
    assert at_start == f"al5d-fw serve: {in_summary}"
    assert in_summary.startswith(f"warning: {endpoints[0]} listens on all network interfaces")
    assert NO_AUTH["tcp"] in in_summary


def test_loopback_gives_no_warning() -> None:
    _, out, err = _serve_until_sigint("--tcp", "127.0.0.1:0", "--rfc2217", "localhost:0")
    assert "listens on" not in err and "listens on" not in out
    assert "warning: tcp" not in out and "warning: rfc2217" not in out


@pytest.mark.parametrize("host", ["127.0.0.1", "localhost", "::1"])
def test_loopback_endpoints_in_process_give_no_warning(host: str) -> None:
    if ":" in host and not _has_ipv6():
        pytest.skip("no IPv6 on this machine")
    options = tcp_options(tcp=(host, 0), rfc2217=(host, 0))
    with serving(options) as served:
        assert not any("listens on" in line for line in served.log)
    assert "listens on" not in served.server.summary()


def test_a_non_loopback_address_of_this_machine_warns_in_process() -> None:
    """The address the socket is bound to decides: this machine's own network address, if
    it has one, is reachable from elsewhere."""
    try:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
            probe.connect(("192.0.2.1", 9))  # no packet is sent; picks the outgoing address
            own = probe.getsockname()[0]
    except OSError:
        pytest.skip("no IPv4 network address on this machine")
    if is_loopback(own):
        pytest.skip("no IPv4 network address on this machine")
    with serving(replace(tcp_options(), tcp=(own, 0))) as served:
        (line,) = [line for line in served.log if "listens on" in line]
    assert f"listens on the network address {own}: " in line and NO_AUTH["tcp"] in line
    assert line in served.server.summary().splitlines()


@pytest.mark.parametrize(
    ("host", "loopback"),
    [
        ("127.0.0.1", True),
        ("127.1.2.3", True),
        ("::1", True),
        ("::ffff:127.0.0.1", True),
        ("0.0.0.0", False),
        ("::", False),
        ("192.168.1.20", False),
        ("::ffff:10.0.0.1", False),
        ("fe80::1%lo", False),
        ("not-an-address", False),
    ],
)
def test_is_loopback(host: str, loopback: bool) -> None:
    assert is_loopback(host) is loopback
