"""The view's server side without a browser: the update rate while the arm moves and when it
rests, the page and its assets (nothing from the internet), a clean stop (streams end, the
port is free, no thread left), the view changes nothing on the board, exposure warnings,
and the command line's one-line errors."""

from __future__ import annotations

import dataclasses
import json
import re
import signal
import socket
import subprocess
import sys
import threading
import time
import urllib.error
import urllib.request
from pathlib import Path
from typing import Any

import pytest
from view_helpers import GOLDEN, ROOT, TIMEOUT_S, EventStream, wait_until
from waits import reaped

from al5d_fw.cli import main
from al5d_fw.host.client import Client
from al5d_fw.link import ServeOptions, Server
from al5d_fw.trace import diff_traces
from al5d_fw.view.server import ASSETS, read_assets

SVG_NAMESPACE = "http://www.w3.org/2000/svg"
"""The one URL in the assets: an XML namespace name (createElementNS), never fetched."""


def _server(**options: Any) -> Server:
    base = ServeOptions(pty=False, tcp=("127.0.0.1", 0), view=("127.0.0.1", 0))
    return Server(dataclasses.replace(base, **options), log=lambda text: None)


def _view_address(server: Server) -> tuple[str, int]:
    assert server.view_url is not None
    host, port = server.view_url.removeprefix("http://").rstrip("/").rsplit(":", 1)
    return host, int(port)


def _get(url: str) -> tuple[int, str, bytes]:
    try:
        with urllib.request.urlopen(url, timeout=TIMEOUT_S) as response:
            return response.status, response.headers["Content-Type"], response.read()
    except urllib.error.HTTPError as error:
        return error.code, error.headers["Content-Type"], error.read()


def test_the_stream_runs_at_30_a_second_while_the_arm_moves_and_rests_when_it_does() -> None:
    with _server(speed=1.0) as server:
        assert server.tcp_address is not None
        stream = EventStream(_view_address(server))
        with Client(f"socket://127.0.0.1:{server.tcp_address[1]}", timeout=10) as arm:
            assert arm.power_on().ok
            arm.speed(5)  # GRIP 7 -> 37 mm at 5 %: about 6 s of motion
            time.sleep(0.3)
            assert arm.grip(37).ok
            start = time.monotonic() + 0.3
            time.sleep(1.4)
            moving = stream.count(start, start + 1.0)
            arm.speed(100)
            assert arm.grip(22).ok
            latest = stream.messages[-1]["frame"]
            wait_until(
                lambda: stream.messages[-1]["frame"]["q"][5] == pytest.approx(22, abs=0.01),
                "the gripper to arrive",
            )
            time.sleep(0.2)
            rest = time.monotonic()
            time.sleep(2.05)
            resting = stream.count(rest, rest + 2.0)
    assert 20 <= moving <= 35, f"{moving} updates in a second of motion"
    assert 1 <= resting <= 3, f"{resting} updates in 2 s of rest (heartbeat 1 s)"
    assert latest["driven"] == [True] * 6 and latest["period"] == 500_000
    assert stream.closed.wait(TIMEOUT_S) and stream.ended


def test_the_page_and_its_assets_are_served_and_fetch_nothing_from_outside() -> None:
    assets = read_assets()
    assert set(assets) == set(ASSETS)
    for name, data in assets.items():
        urls = set(re.findall(rb"[a-z][a-z0-9+.-]*://[^\s\"'`)]*", data))
        assert urls <= {SVG_NAMESPACE.encode()}, (name, urls)
        assert b"@import" not in data and b"//cdn" not in data
    html = assets["index.html"].decode()
    assert re.findall(r'(?:src|href)="([^"]+)"', html) == [
        "data:,",
        "static/view.css",
        "static/view.js",
    ]
    with _server() as server:
        assert server.view_url is not None
        url = server.view_url
        status, kind, body = _get(url)
        assert (status, kind, body) == (200, ASSETS["index.html"], assets["index.html"])
        for name in ("view.js", "view.css"):
            assert _get(url + "static/" + name) == (200, ASSETS[name], assets[name])
        assert _get(url + "static/index.html")[0] == 404
        assert _get(url + "static/../view.py")[0] == 404
        assert json.loads(_get(url + "api/info")[2]) == {"kind": "live"}
        wait_until(lambda: _get(url + "api/state")[0] == 200, "a first state")
        state = json.loads(_get(url + "api/state")[2])
        assert state["frame"]["mode"] == "STARTPOS" and len(state["frame"]["tasks"]) == 6


def test_the_stop_ends_the_streams_frees_the_port_and_leaves_no_thread() -> None:
    before = set(threading.enumerate())
    server = _server()
    server.start()
    address = _view_address(server)
    streams = [EventStream(address), EventStream(address)]
    wait_until(lambda: all(stream.messages for stream in streams), "both streams to start")
    started = time.monotonic()
    server.stop()
    assert time.monotonic() - started < 2.0
    for stream in streams:
        assert stream.closed.wait(TIMEOUT_S) and stream.ended
    with pytest.raises(ConnectionRefusedError):
        socket.create_connection(address, timeout=1).close()
    socket.create_server(address).close()  # the port is free again
    wait_until(lambda: set(threading.enumerate()) <= before, "the server's threads to end")
    assert "view http://127.0.0.1:" in server.summary()
    assert "2 event streams" in server.summary()


def test_the_view_changes_nothing_on_the_board(tmp_path: Path) -> None:
    """A session with the page attached replays headless (no view) event for event."""
    live, record = tmp_path / "live.trace", tmp_path / "session.toml"
    with _server(speed=5.0, trace=live, record=record) as server:
        assert server.tcp_address is not None
        stream = EventStream(_view_address(server))
        with Client(f"socket://127.0.0.1:{server.tcp_address[1]}", timeout=10) as arm:
            assert arm.power_on().ok
            assert arm.x(220).ok and arm.grip(30).ok and arm.joint(0, -20).ok
            arm.task_list()
            time.sleep(0.5)
    assert len(stream.messages) >= 3  # the page was attached and read the board
    replay = tmp_path / "replay.trace"
    assert main(["run", "--quiet", str(record), "--trace", str(replay)]) == 0
    assert diff_traces(live, replay, ["host"], [], 3).equal


@pytest.mark.parametrize(
    ("host", "where"),
    [("127.0.0.1", None), ("0.0.0.0", "all network interfaces")],
)
def test_a_page_others_can_open_gets_a_warning(host: str, where: str | None) -> None:
    logs: list[str] = []
    options = ServeOptions(pty=False, tcp=("127.0.0.1", 0), view=(host, 0))
    with Server(options, log=logs.append) as server:
        warnings = [line for line in logs if line.startswith("warning: view")]
    if where is None:
        assert warnings == []
    else:
        assert len(warnings) == 1 and f"listens on {where}" in warnings[0]
        assert "watch the emulated board" in warnings[0] and "no authentication" in warnings[0]
        assert warnings[0].removeprefix("warning: ") in server.summary()


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        (["serve", "--tcp", "0", "--view", "nope"], "expected [HOST:]PORT"),
        (["serve", "--tcp", "0", "--view", "localhost:70000"], "PORT 0..65535"),
        (["view", str(GOLDEN / "pick_and_place.trace"), "--view", "x:y"], "expected [HOST:]PORT"),
        (["view"], "the following arguments are required: trace"),
    ],
)
def test_bad_arguments_exit_2(
    arguments: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit) as stop:
        main(arguments)
    assert stop.value.code == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_a_busy_view_port_is_one_line_and_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    with socket.create_server(("127.0.0.1", 0)) as busy:
        port = busy.getsockname()[1]
        trace = tmp_path / "live.trace"
        serve = ["serve", "--tcp", "0", "--view", str(port), "--trace", str(trace)]
        assert main(serve) == 2
        view = ["view", str(GOLDEN / "pick_and_place.trace"), "--view", str(port)]
        assert main(view) == 2
    serve_line, view_line = capsys.readouterr().err.splitlines()
    assert serve_line.startswith(f"al5d-fw serve: --view 127.0.0.1:{port}: Address already in use")
    assert view_line.startswith(f"al5d-fw view: --view 127.0.0.1:{port}: Address already in use")
    assert not trace.exists()


def _bad(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def test_bad_traces_are_one_line_and_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    golden = (GOLDEN / "pick_and_place.trace").read_text().splitlines()
    header = "".join(line + "\n" for line in golden[:6])
    cases = {
        _bad(tmp_path, "nottrace.txt", "hello\n"): "line 1: not an al5d-fw trace",
        _bad(tmp_path, "backwards.trace", header + "0 5 led level=1\n0 4 led level=0\n"): (
            "line 8: cycle 4 is before the previous"
        ),
        _bad(tmp_path, "badvalue.trace", header + "0 0 led level=1\n0 0 pwm ch=1 value=x\n"): (
            "line 8: pwm value='x' is not an integer"
        ),
        _bad(tmp_path, "empty.trace", header): "line 7: no events (nothing to show)",
        tmp_path / "missing.trace": "No such file or directory",
    }
    for path, reason in cases.items():
        assert main(["view", str(path)]) == 2
        lines = capsys.readouterr().err.splitlines()
        assert len(lines) == 1, lines
        assert lines[0].startswith(f"al5d-fw view: {path}: ") and reason in lines[0], lines


BLOCKED = """
import sys
for name in ("starlette", "uvicorn"):
    sys.modules[name] = None
from al5d_fw.cli import main
sys.exit(main(sys.argv[1:]))
"""


@pytest.mark.parametrize(
    "arguments",
    [["view", str(GOLDEN / "pick_and_place.trace")], ["serve", "--tcp", "0", "--view", "0"]],
)
def test_without_starlette_and_uvicorn_the_view_is_one_line_and_exit_2(
    arguments: list[str],
) -> None:
    done = subprocess.run(
        [sys.executable, "-c", BLOCKED, *arguments],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=TIMEOUT_S,
        check=False,
    )
    assert done.returncode == 2
    command = arguments[0]
    assert done.stderr.splitlines() == [
        f"al5d-fw {command}: the view page needs Starlette and uvicorn (starlette is not "
        "installed): install al5d-fw[view]"
    ]


def test_serve_with_a_view_stops_cleanly_on_sigterm() -> None:
    command = [sys.executable, "-m", "al5d_fw", "serve", "--tcp", "0", "--view", "0"]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    with reaped(process):
        assert process.stdout is not None
        lines = [process.stdout.readline().strip() for _ in range(2)]
        assert lines[0].startswith("tcp 127.0.0.1:")
        assert re.fullmatch(r"view http://127\.0\.0\.1:\d+/", lines[1]), lines
        url = lines[1].split()[1]
        assert _get(url)[0] == 200
        process.send_signal(signal.SIGTERM)
        out, err = process.communicate(timeout=TIMEOUT_S)
    assert process.returncode == 0, err
    assert "Traceback" not in err
    assert f"{lines[1]}: " in out and "states published" in out
    with pytest.raises(urllib.error.URLError):
        _get(url)
