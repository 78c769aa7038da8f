"""``al5d-fw serve --c``: the user's C behind a real TCP endpoint answers as the port does;
C that crashes mid-session ends serve with exit status 4, keeps no trace, and the recording
(which names the configuration) replays the crash."""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import pytest
from user_c_helpers import TWIN_SOURCES

from al5d_fw.board import Board, ms
from al5d_fw.cli import main
from al5d_fw.firmware.common_h import DEFAULT_CONFIG
from al5d_fw.firmware.fixed_point import with_c
from al5d_fw.host.client import Client
from al5d_fw.link import ServeOptions, Server
from al5d_fw.link.server import ServeError
from al5d_fw.protocol import Command, Coordinate, MessageId, frame
from al5d_fw.scenario import load_scenario
from al5d_fw.trace import TraceReader

WriteC = Callable[[str, str], Path]
TIMEOUT_S = 20.0


def c_options(sources: Sequence[Path], **changes: object) -> ServeOptions:
    """TCP only, any free port, at 5x real time, the C configuration ``sources``."""
    config = dataclasses.replace(DEFAULT_CONFIG, math=with_c(DEFAULT_CONFIG.math, sources))
    options = ServeOptions(pty=False, tcp=("127.0.0.1", 0), speed=5.0, config=config)
    return dataclasses.replace(options, **changes)  # type: ignore[arg-type]


def url(server: Server) -> str:
    """The server's TCP URL, once the power-on replies (sent at cycle 0, to nobody) are past."""
    deadline = time.monotonic() + TIMEOUT_S
    while server.stats().cycle < ms(100):
        assert time.monotonic() < deadline, "the board did not boot"
        time.sleep(0.01)
    assert server.tcp_address is not None
    host, port = server.tcp_address
    return f"socket://{host}:{port}"


def port_answer(value: int) -> tuple[int, ...]:
    """The ANGLES a headless port board sends for PWMON, then X ``value``."""
    board = Board()
    board.send_message(Command(MessageId.PWMON))
    assert board.run_until_idle(ms(3000))
    board.send_message(Coordinate(MessageId.X, value))
    assert board.run_until_idle(ms(3000))
    return board.messages()[-1].values()  # type: ignore[union-attr]


def test_serve_answers_with_the_users_c(tmp_path: Path) -> None:
    trace = tmp_path / "live.trace"
    with (
        Server(c_options(TWIN_SOURCES, trace=trace), log=lambda _: None) as server,
        Client(url(server), timeout=TIMEOUT_S) as client,
    ):
        client.power_on()
        angles = client.x(250).angles
    assert angles is not None and angles.values() == port_answer(250)
    with TraceReader(trace) as reader:
        assert ",c=al5d_fixmath.c+al5d_kinematic.c; " in reader.header.fixmath


CRASH_ON_Q0 = """
    int32_t twin_pwm_match(int joint, int32_t value)
    {
        if (joint == 0 && value > 1000) { volatile int *p = 0; return *p; }
        return 36500 - value * 5 / 2;
    }
"""


def test_c_that_crashes_mid_session_ends_serve(
    tmp_path: Path, write_c: WriteC, capsys: pytest.CaptureFixture[str]
) -> None:
    source = write_c("crash_on_q0.c", CRASH_ON_Q0)
    trace, record = tmp_path / "live.trace", tmp_path / "session.toml"
    options = c_options([source], trace=trace, record=record)
    log: list[str] = []
    server = Server(options, log=log.append)
    server.start()
    try:
        with Client(url(server), timeout=TIMEOUT_S) as client:
            client.power_on()
            client.send(Coordinate(MessageId.Y, 120))
            deadline = time.monotonic() + TIMEOUT_S
            while server.running and time.monotonic() < deadline:
                time.sleep(0.01)
        assert not server.running
    finally:
        with pytest.raises(ServeError) as info:
            server.stop()
    assert info.value.exit_code == 4
    message = str(info.value)
    assert message.startswith("user C: twin_pwm_match crashed (SIGSEGV), called by the angle ")
    assert message.endswith(f"(no trace kept; the recording {record} replays it)")
    assert any(line.startswith("error: user C: twin_pwm_match crashed") for line in log)
    assert not trace.exists()
    assert f'config = "sine=cmsis-cubic,atan=lerp,c={source}"' in record.read_text("utf-8")
    assert load_scenario(record).config.math == options.config.math
    assert main(["run", str(record), "--quiet"]) == 4
    err = capsys.readouterr().err
    assert err.startswith("al5d-fw run: user C: twin_pwm_match crashed (SIGSEGV)")
    assert frame(Coordinate(MessageId.Y, 120)).hex(" ") in record.read_text("utf-8")
