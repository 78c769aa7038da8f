"""The GUI-equivalent client against the live paced board (Server) over real endpoints."""

from __future__ import annotations

import re
import socket
import threading
from collections.abc import Iterator
from pathlib import Path

import pytest
from host_live import quiet, started, tcp_url
from host_proxy import NoisyProxy

from al5d_fw.firmware.common import JointAngles, Pose
from al5d_fw.firmware.kinematic import (
    REASON_GRIP,
    Unreachable,
    forward_kinematics,
    inverse_kinematics,
)
from al5d_fw.host.client import (
    Client,
    ClientPortError,
    ClientTimeout,
    Result,
    parse_task_list,
)
from al5d_fw.host.play import auto_waits
from al5d_fw.host.program_file import parse_program
from al5d_fw.link.server import ServeOptions, Server
from al5d_fw.link.tcp import BUSY_MESSAGE
from al5d_fw.port_url import BUSY_PREFIX, check_url
from al5d_fw.protocol import (
    Angles,
    Command,
    Coordinate,
    FreeHeap,
    Logger,
    MessageId,
    RejectReason,
    Speed,
    TaskList,
    describe,
    frame,
)
from al5d_fw.protocol import Pose as XyzAbg

START_XYZABG = XyzAbg(304, 0, 215, 0, 0, 22)
START_ANGLES = Angles(0, -90, 90, 0, 0, 22)


@pytest.fixture
def client(server: Server) -> Iterator[Client]:
    with Client(tcp_url(server), timeout=5.0) as opened:
        yield opened


def ik_joints(x: int, y: int, z: int, previous_q0: int = 0) -> JointAngles:
    q = inverse_kinematics(Pose(x, y, z, 0, 0, 22), previous_q0)
    assert isinstance(q, JointAngles)
    return q


def ik_angles(x: int, y: int, z: int, previous_q0: int = 0) -> Angles:
    return Angles(*ik_joints(x, y, z, previous_q0).to_wire())


def test_power_on_replies_with_the_start_position(client: Client) -> None:
    result = client.power_on()
    assert result == Result("PWMON", (START_XYZABG, START_ANGLES), ())
    assert result.ok and result.pose == START_XYZABG and result.angles == START_ANGLES
    assert client.last_angles == START_ANGLES and client.last_pose == START_XYZABG


def test_cartesian_and_joint_moves_decode_the_replies(client: Client) -> None:
    client.power_on()
    assert client.x(250).replies == (ik_angles(250, 0, 215),)
    z = client.z(150)
    assert z.command == "Z 150" and z.angles == ik_angles(250, 0, 150)
    q0 = client.joint(0, -30)
    expected = forward_kinematics(ik_joints(250, 0, 150)._replace(q0=-3000))
    assert q0.command == "Q0 -30" and q0.replies == (XyzAbg(*expected.to_wire()),)
    assert client.last_pose == q0.pose and client.last_angles == z.angles


def test_unreachable_target_answers_logger(client: Client) -> None:
    client.power_on()
    result = client.x(2000)
    assert not result.ok and result.angles is None
    assert len(result.log) == 1 and client.log == list(result.log)
    reason = inverse_kinematics(Pose(2000, 0, 215, 0, 0, 22), 0)
    assert isinstance(reason, Unreachable) and result.log[0] == Logger(reason.reason)


def test_alpha_and_grip_have_no_reply_unless_refused(client: Client) -> None:
    client.power_on()
    assert client.alpha(10) == Result("ALPHA 10")
    refused = client.grip(50)
    assert refused.command == "GRIP 50" and refused.log == (Logger(REASON_GRIP),)
    assert client.log == list(refused.log)


def test_queries(client: Client) -> None:
    assert client.free_heap() == FreeHeap(3008)
    listing = client.task_list()
    assert isinstance(listing, TaskList)
    rows = parse_task_list(listing.text)
    assert [row.name for row in rows] == ["SCOM", "IDLE", "LEDB", "Tmr Svc", "AUTO", "MAIN"]
    assert rows[0].state == "R" and rows[0].priority == 4 and rows[0].number == 2


def test_speed_is_checked_before_sending(client: Client) -> None:
    with pytest.raises(ValueError, match=r"SPEED 0 outside 1\.\.100"):
        client.speed(0)
    assert client.bytes_sent == 0
    client.speed(60)
    assert client.bytes_sent == len(frame(Speed(60)))


def test_reset_replies_with_the_start_up_pose(client: Client) -> None:
    client.power_on()
    client.x(250)
    result = client.reset()
    assert result.replies == (START_XYZABG, START_ANGLES)


def test_replies_nobody_waited_for_are_kept_aside(client: Client) -> None:
    client.send(Command(MessageId.PWMON))
    assert client.free_heap() == FreeHeap(3008)
    assert client.listen(0.2) == Result("listen 0.2 s")
    assert client.unsolicited == [START_XYZABG, START_ANGLES]


def test_a_crc_error_in_a_reply_is_answered_with_sendagain(server: Server) -> None:
    # ANGLES after X: END, ID, data...: byte 2 is the first data byte.
    assert server.tcp_address is not None
    with (
        NoisyProxy(server.tcp_address, flip_to_host={2}) as proxy,
        Client(proxy.url, timeout=5.0) as client,
    ):
        result = client.x(250)
        assert result.replies == (ik_angles(250, 0, 215),)
        assert [r.reason for r in client.rejections] == [RejectReason.CRC_MISMATCH]
    sendagain = frame(Command(MessageId.SENDAGAIN))
    assert bytes(proxy.to_board) == frame(Coordinate(MessageId.X, 250)) + sendagain
    assert bytes(proxy.to_host) == frame(ik_angles(250, 0, 215)) * 2


def test_sendagain_from_the_board_repeats_the_last_packet(server: Server) -> None:
    request = frame(Coordinate(MessageId.X, 250))
    assert server.tcp_address is not None
    with (
        NoisyProxy(server.tcp_address, flip_to_board={2}) as proxy,
        Client(proxy.url, timeout=5.0) as client,
    ):
        result = client.x(250)
        assert result.replies == (ik_angles(250, 0, 215),)
    assert bytes(proxy.to_board) == request * 2
    assert bytes(proxy.to_host) == frame(Command(MessageId.SENDAGAIN)) + frame(result.replies[0])
    assert client.bytes_sent == 2 * len(request)


def test_resends_are_bounded_then_the_wait_times_out(server: Server) -> None:
    length = len(frame(ik_angles(250, 0, 215)))
    flips = {2 + n * length for n in range(4)}
    assert server.tcp_address is not None
    with (
        NoisyProxy(server.tcp_address, flip_to_host=flips) as proxy,
        Client(proxy.url, timeout=1.0, max_resends=3) as client,
    ):
        with pytest.raises(ClientTimeout, match=r"^X 250: no ANGLES or LOGGER"):
            client.x(250)
        assert len(client.rejections) == 4
    assert bytes(proxy.to_board).count(frame(Command(MessageId.SENDAGAIN))) == 3


@pytest.mark.filterwarnings("ignore:set(Daemon|Name)\\(\\) is deprecated:DeprecationWarning")
@pytest.mark.parametrize("endpoint", ["pty", "tcp", "rfc2217"])
def test_every_endpoint(endpoint: str) -> None:
    """The same GUI flow over a pty (device path), socket:// and rfc2217://."""
    where = ("127.0.0.1", 0)
    options = ServeOptions(
        pty=endpoint == "pty",
        tcp=where if endpoint == "tcp" else None,
        rfc2217=where if endpoint == "rfc2217" else None,
    )
    with quiet(options) as server:
        started(server)
        if server.pty_path is not None:
            url = server.pty_path
        elif server.rfc2217_address is not None:
            url = f"rfc2217://127.0.0.1:{server.rfc2217_address[1]}"
        else:
            url = tcp_url(server)
        with Client(url, timeout=5.0) as client:
            assert client.power_on().replies == (START_XYZABG, START_ANGLES)
            assert client.y(120).angles == ik_angles(304, 120, 215)
            assert client.free_heap() == FreeHeap(3008)
            assert client.power_off().replies == (START_XYZABG, START_ANGLES)
            assert client.unsolicited == [] and client.log == []


@pytest.fixture
def silent_url() -> Iterator[str]:
    """A TCP server that accepts and never answers."""
    server = socket.create_server(("127.0.0.1", 0))
    accepted: list[socket.socket] = []
    thread = threading.Thread(target=lambda: accepted.append(server.accept()[0]), daemon=True)
    thread.start()
    yield f"socket://127.0.0.1:{server.getsockname()[1]}"
    thread.join(1)
    for conn in accepted:
        conn.close()
    server.close()


def test_timeout_names_the_command_and_what_was_awaited(silent_url: str) -> None:
    with Client(silent_url, timeout=0.2) as client, pytest.raises(ClientTimeout) as caught:
        client.power_on()
    error = caught.value
    assert str(error) == (
        "PWMON: no XYZABG then ANGLES or LOGGER from the board within 0.2 s (received nothing)"
    )
    assert (error.command, error.awaited, error.timeout) == (
        "PWMON",
        "XYZABG then ANGLES or LOGGER",
        0.2,
    )
    assert isinstance(error, TimeoutError)


def test_query_timeout(silent_url: str) -> None:
    with (
        Client(silent_url, timeout=0.1) as client,
        pytest.raises(ClientTimeout, match=r"^QFREEHEAP: no FREEHEAP from the board"),
    ):
        client.free_heap()


def _closed_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


@pytest.mark.parametrize(
    "url",
    [f"socket://127.0.0.1:{_closed_port()}", "nosuchscheme://x", "/nonexistent/ttyAL5D"],
    ids=["refused", "scheme", "device"],
)
def test_a_port_that_cannot_be_opened(url: str) -> None:
    with pytest.raises(ClientPortError, match=rf"^cannot open {url}: "):
        Client(url)


def test_a_closed_client_is_a_port_error(server: Server) -> None:
    with Client(tcp_url(server), timeout=5.0) as client:
        client.power_on()
    with pytest.raises(ClientPortError, match=r"not open"):
        client.free_heap()


def test_a_dropped_connection_is_a_port_error() -> None:
    server = socket.create_server(("127.0.0.1", 0))
    url = f"socket://127.0.0.1:{server.getsockname()[1]}"
    with Client(url, timeout=2.0) as client:
        server.accept()[0].close()
        with pytest.raises(ClientPortError) as caught:
            client.power_on()
    server.close()
    assert str(caught.value) == f"{url}: read failed: socket disconnected"  # said once


def test_describe() -> None:
    assert describe(START_ANGLES) == "ANGLES q0=0 q1=-90 q2=90 q3=0 q4=0 q5=22"
    assert describe(Logger('say "hi"')) == 'LOGGER "say \\"hi\\""'
    assert describe(Command(MessageId.PWMON)) == "PWMON"
    assert describe(FreeHeap(3008)) == "FREEHEAP free_bytes=3008"


def test_parse_task_list_refuses_other_text() -> None:
    with pytest.raises(ValueError, match="not a vTaskList row"):
        parse_task_list("hello\r\n")


@pytest.mark.parametrize(
    ("url", "problem"),
    [
        ("rfc2217://bad", "expected rfc2217://HOST:PORT (no PORT)"),
        ("socket://localhost:abc", "expected socket://HOST:PORT (PORT must be a number 1..65535)"),
        ("socket://localhost", "expected socket://HOST:PORT (no PORT)"),
        ("socket://:5000", "expected socket://HOST:PORT (no HOST)"),
        ("RFC2217://localhost:0", "expected rfc2217://HOST:PORT (PORT must be a number 1..65535)"),
        ("socket://localhost:65536", "expected socket://HOST:PORT (PORT must be a number"),
    ],
)
def test_a_malformed_network_url_is_refused_before_opening(url: str, problem: str) -> None:
    with pytest.raises(
        ClientPortError, match=rf"^cannot open {re.escape(url)}: {re.escape(problem)}"
    ):
        Client(url)


@pytest.mark.parametrize(
    "url", ["socket://127.0.0.1:5000", "rfc2217://[::1]:2217?logging=debug", "/dev/ttyUSB0", "COM5"]
)
def test_other_urls_pass_the_check(url: str) -> None:
    check_url(url)


@pytest.mark.filterwarnings("ignore:set(Daemon|Name)\\(\\) is deprecated:DeprecationWarning")
@pytest.mark.parametrize("endpoint", ["tcp", "rfc2217"])
def test_a_busy_server_is_a_port_error_with_its_line(endpoint: str) -> None:
    where = ("127.0.0.1", 0)
    options = ServeOptions(pty=False, tcp=where, rfc2217=where)
    with quiet(options) as server:
        started(server)
        address = server.tcp_address if endpoint == "tcp" else server.rfc2217_address
        assert address is not None
        url = f"{'socket' if endpoint == 'tcp' else endpoint}://127.0.0.1:{address[1]}"
        with Client(url, timeout=5.0) as first:
            with Client(url, timeout=5.0) as second, pytest.raises(ClientPortError) as caught:
                second.free_heap()
            assert first.free_heap() == FreeHeap(3008)
    assert BUSY_MESSAGE.startswith(BUSY_PREFIX)
    assert str(caught.value) == f"{url}: {BUSY_MESSAGE.decode().strip()}"


PAUSABLE = parse_program("250,0,150,0,0,22,100,100\n304,0,215,0,0,22,100,100\n")
"""Two commands, about 0.45 s of virtual time in all."""


def test_pause_holds_the_run_and_resume_ends_it() -> None:
    options = ServeOptions(pty=False, tcp=("127.0.0.1", 0), speed=4.0)
    with quiet(options) as server, Client(tcp_url(started(server)), timeout=5.0) as client:
        client.once()
        client.send_program(PAUSABLE)
        client.pause()
        client.listen(0.5)  # 2 s of virtual time: far more than the whole run
        assert not auto_waits(client)  # held, not ended
        client.resume()
        client.listen(0.5)
        assert auto_waits(client)  # the run went on and ended
        assert client.log == []


def test_pause_and_continue_command_words(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from al5d_fw.cli import main

    program = tmp_path / "p.txt"
    program.write_text("250,0,150,0,0,22,100,100\n304,0,215,0,0,22,100,100\n")
    words = ["once", "program", str(program), "pause", "wait", "0.5", "taskslist"]
    words += ["continue", "wait", "0.5", "taskslist"]
    with quiet(ServeOptions(pty=False, tcp=("127.0.0.1", 0), speed=4.0)) as server:
        assert main(["client", "--timeout", "5", tcp_url(started(server)), *words]) == 0
    out = capsys.readouterr().out
    assert "pause: sent (the board does not reply)" in out
    assert "continue: sent (the board does not reply)" in out
    auto = [line.split("\t")[2] for line in out.splitlines() if line.startswith("AUTO\t")]
    assert auto == ["B", "S"]  # held by the pause, then the run's end
