"""The pytest plugin (issue 17), run by pytester on suites written here and on the example
suite of docs/testing.md: fixtures, markers, readable failures, golden checks and
``--al5d-force-regen``, and a served board that leaves nothing behind."""

from __future__ import annotations

import json
import os
import re
import socket
import threading
import time
from pathlib import Path

import pytest
from waits import children

pytest_plugins = ["pytester"]

DOCS = Path(__file__).resolve().parents[2] / "docs" / "testing.md"
EXAMPLE = re.compile(r"<!-- example: (\S+) -->\n```\w+\n(.*?)```\n", re.S)
NO_CACHE = ("-p", "no:cacheprovider")

MOVE_TEST = """
from al5d_fw.board import ms
from al5d_fw.protocol import Command, Coordinate, MessageId


def test_move(al5d_board, al5d_golden):
    al5d_board.send_message(Command(MessageId.PWMON))
    al5d_board.send_message(Coordinate(MessageId.X, {x}))
    al5d_board.expect_matches(MessageId.XYZABG, MessageId.ANGLES, MessageId.ANGLES)
    al5d_board.expect_idle()
    al5d_golden.check(al5d_board)


def test_still(al5d_board, al5d_golden):
    al5d_board.run_for(ms(30))
    al5d_golden.check(al5d_board)
"""


def example_files() -> dict[str, str]:
    """The files of docs/testing.md's example suite: path -> text."""
    files = {match[1]: match[2] for match in EXAMPLE.finditer(DOCS.read_text(encoding="utf-8"))}
    assert set(files) >= {"tests/test_arm.py", "tests/my_sqrt.c", "tests/power_on.toml"}
    return files


def goldens(folder: Path) -> dict[str, tuple[bytes, int]]:
    """Every file under ``folder``: name -> (bytes, mtime in ns)."""
    return {
        path.name: (path.read_bytes(), path.stat().st_mtime_ns)
        for path in sorted(folder.rglob("*"))
        if path.is_file()
    }


def test_the_documented_example_suite_passes(pytester: pytest.Pytester) -> None:
    for name, text in example_files().items():
        path = pytester.path / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
    first = pytester.runpytest_subprocess("tests", "--al5d-force-regen", *NO_CACHE)
    first.assert_outcomes(failed=2, passed=5)
    first.stdout.fnmatch_lines(
        [
            "*golden trace */tests/test_arm/x_250.trace is new: written by --al5d-force-regen*",
            "*test_the_power_on_scenario_matches_its_golden.trace is new*",
        ]
    )
    folder = pytester.path / "tests" / "test_arm"
    written = goldens(folder)
    assert sorted(written) == ["test_the_power_on_scenario_matches_its_golden.trace", "x_250.trace"]
    pytester.runpytest_subprocess("tests", *NO_CACHE).assert_outcomes(passed=7)
    pytester.runpytest_subprocess("tests", "--al5d-force-regen", *NO_CACHE).assert_outcomes(
        passed=7
    )
    assert goldens(folder) == written


def test_a_broken_expectation_fails_with_a_readable_message_and_the_diff(
    pytester: pytest.Pytester,
) -> None:
    pytester.makepyfile(
        test_broken="""
        from al5d_fw.board import ms
        from al5d_fw.protocol import Command, MessageId

        def test_wrong_pose(al5d_board):
            al5d_board.send_message(Command(MessageId.PWMON))
            al5d_board.expect_matches("XYZABG x=305 *", MessageId.ANGLES, within=ms(100))

        def test_no_such_reply(al5d_board):
            al5d_board.send_message(Command(MessageId.PWMON))
            al5d_board.wait_for_reply(MessageId.FREEHEAP, within=ms(200))
        """
    )
    result = pytester.runpytest_subprocess(*NO_CACHE)
    result.assert_outcomes(failed=2)
    result.stdout.fnmatch_lines(
        [
            ">*al5d_board.expect_matches(*",
            "E*ExpectationError: board at 47.000 ms: expected 2 messages within 100.000 ms: "
            "they differ",
            "E*--- expected",
            "E*+++ received",
            "E*-XYZABG x=305 [*]",
            "E*+XYZABG x=304 y=0 z=215 alpha=0 beta=0 grip=22",
            "E* ANGLES q0=0 q1=-90 q2=90 q3=0 q4=0 q5=22",
        ]
    )
    result.stdout.fnmatch_lines(
        [
            "E*board at 240.000 ms: no FREEHEAP within 200.000 ms",
            "E*received instead (2):",
            "E*XYZABG x=304 y=0 z=215 alpha=0 beta=0 grip=22",
        ]
    )
    assert "al5d_fw/expect.py" not in result.stdout.str(), "the helpers' frames are hidden"


def test_a_changed_run_fails_with_the_tick_by_tick_report(pytester: pytest.Pytester) -> None:
    pytester.makepyfile(test_arm=MOVE_TEST.format(x=250))
    pytester.runpytest_subprocess("--al5d-force-regen", *NO_CACHE).assert_outcomes(failed=2)
    pytester.makepyfile(test_arm=MOVE_TEST.format(x=240))
    result = pytester.runpytest_subprocess(*NO_CACHE)
    result.assert_outcomes(failed=1, passed=1)
    result.stdout.fnmatch_lines(
        [
            "*the run differs from golden trace */test_arm/test_move.trace:",
            "first difference at tick *",
            "differing events by kind:",
        ]
    )


def test_force_regen_rewrites_exactly_the_golden_that_changed_and_fails(
    pytester: pytest.Pytester,
) -> None:
    pytester.makepyfile(test_arm=MOVE_TEST.format(x=250))
    pytester.runpytest_subprocess("--al5d-force-regen", *NO_CACHE).assert_outcomes(failed=2)
    folder = pytester.path / "test_arm"
    before = goldens(folder)
    assert sorted(before) == ["test_move.trace", "test_still.trace"]
    pytester.makepyfile(test_arm=MOVE_TEST.format(x=240))
    pytester.runpytest_subprocess(*NO_CACHE).assert_outcomes(failed=1, passed=1)
    assert goldens(folder) == before, "a failing check writes nothing"
    result = pytester.runpytest_subprocess("--al5d-force-regen", *NO_CACHE)
    result.assert_outcomes(failed=1, passed=1)
    result.stdout.fnmatch_lines(
        [
            "*golden trace */test_arm/test_move.trace changed (first at tick *): written by "
            "--al5d-force-regen; review it, commit it"
        ]
    )
    after = goldens(folder)
    assert sorted(after) == sorted(before), "no other file (no temporary one) is left"
    assert after["test_still.trace"] == before["test_still.trace"], "bytes and mtime alike"
    assert after["test_move.trace"][0] != before["test_move.trace"][0]
    pytester.runpytest_subprocess(*NO_CACHE).assert_outcomes(passed=2)


def test_a_missing_golden_fails_and_nothing_is_written(pytester: pytest.Pytester) -> None:
    pytester.makepyfile(test_arm=MOVE_TEST.format(x=250))
    result = pytester.runpytest_subprocess(*NO_CACHE)
    result.assert_outcomes(failed=2)
    result.stdout.fnmatch_lines(
        ["*golden trace */test_arm/test_move.trace is missing: run pytest --al5d-force-regen*"]
    )
    assert not (pytester.path / "test_arm").exists()


def test_check_refuses_what_it_cannot_check(pytester: pytest.Pytester) -> None:
    pytester.makepyfile(
        test_checks="""
        import pytest
        from al5d_fw.board import Board

        def test_a_board_of_its_own(al5d_golden):
            with Board() as board:
                al5d_golden.check(board)

        def test_twice_the_same_name(al5d_board, al5d_golden):
            with pytest.raises(pytest.fail.Exception, match="one.trace is missing"):
                al5d_golden.check(al5d_board, name="one")
            al5d_golden.check(al5d_board, name="one")

        def test_a_broken_scenario(al5d_golden, tmp_path):
            (tmp_path / "bad.toml").write_text("[scenario\\n")
            al5d_golden.check(tmp_path / "bad.toml")
        """
    )
    result = pytester.runpytest_subprocess(*NO_CACHE)
    result.assert_outcomes(failed=3)
    result.stdout.fnmatch_lines(
        [
            "*al5d_golden.check(board) checks the board of the al5d_board fixture*",
            "*one.trace was already checked in this test: give each check a name=*",
            "*scenario */bad.toml cannot be loaded: *bad.toml:1: *",
        ]
    )
    assert "During handling" not in result.stdout.str()
    assert "al5d_fw/testing/" not in result.stdout.str(), "no traceback into the plugin"
    assert not (pytester.path / "test_checks").exists()


def test_the_marker_configures_the_board(pytester: pytest.Pytester) -> None:
    (pytester.path / "my_sqrt.c").write_text(example_files()["tests/my_sqrt.c"], encoding="utf-8")
    pytester.makepyfile(
        test_marked="""
        import pytest
        from al5d_fw.health import DEFAULT_LIMITS
        from al5d_fw.protocol import WireProfile

        pytestmark = pytest.mark.al5d(config="cmsis-linear/nolerp", verbose=True)

        def test_the_module_marker(al5d_board):
            assert (al5d_board.config.math.sine, al5d_board.config.math.atan) == (
                "cmsis-linear", "nolerp")
            assert al5d_board.now > 0 and al5d_board.idle()

        @pytest.mark.al5d(config="c=my_sqrt.c", started=False, limits="starvation=50ms",
                          profile=WireProfile(max_commands=20))
        def test_the_closest_marker_wins(al5d_board):
            assert [s.name for s in al5d_board.config.math.c_sources] == ["my_sqrt.c"]
            assert al5d_board.now == 0
            assert al5d_board.health.limits.starvation == 50 * 100_000
            assert al5d_board.profile.max_commands == 20

        @pytest.mark.al5d(confg="cmsis-linear")
        def test_a_misspelt_option(al5d_board):
            pass

        @pytest.mark.al5d(config="sine=nope")
        def test_a_bad_spec(al5d_board):
            pass

        @pytest.mark.al5d(speed=0)
        def test_a_bad_speed(al5d_served):
            pass
        """
    )
    result = pytester.runpytest_subprocess(*NO_CACHE)
    result.assert_outcomes(passed=2, errors=3)
    result.stdout.fnmatch_lines(
        [
            "*al5d-fw: @pytest.mark.al5d: unknown option confg (options: config, profile, "
            "limits, started, verbose, speed)",
            "*al5d-fw: *nope*",
            "*al5d-fw: speed= takes a positive number (1.0: real time), not 0",
        ]
    )
    assert "During handling" not in result.stdout.str()
    assert "al5d_fw/testing/" not in result.stdout.str(), "no traceback into the plugin"


def test_the_plugin_can_be_turned_off(pytester: pytest.Pytester) -> None:
    pytester.makepyfile(test_off="def test_board(al5d_board):\n    pass\n")
    result = pytester.runpytest_subprocess("-p", "no:al5d_fw", *NO_CACHE)
    result.assert_outcomes(errors=1)
    result.stdout.fnmatch_lines(["*fixture 'al5d_board' not found*"])
    pytester.runpytest_subprocess(*NO_CACHE).assert_outcomes(passed=1)


SERVED_SUITE = """
import json
import os
from pathlib import Path

import pytest
from al5d_fw.protocol import MessageId

def record(served, client, name):
    children = set()
    for task in Path("/proc/self/task").iterdir():
        children.update((task / "children").read_text().split())
    client.power_on()
    client.wait_for_reply(MessageId.ANGLES)
    Path(os.environ["AL5D_SEEN"], name).write_text(json.dumps(
        {{"tcp": served.tcp_url, "pty": served.pty_url, "children": sorted(children)}}))

def test_fails(al5d_served, al5d_client):
    record(al5d_served, al5d_client, "fails")
    assert False, "this test fails on purpose"

@pytest.mark.al5d(config="c={c}")
def test_with_users_c_fails(al5d_served, al5d_client):
    record(al5d_served, al5d_client, "users_c")
    raise RuntimeError("this one too")

def test_passes(al5d_served, al5d_client):
    record(al5d_served, al5d_client, "passes")
"""


def test_served_boards_leave_no_process_pty_link_or_port_behind(
    pytester: pytest.Pytester, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    c_file = tmp_path / "my_sqrt.c"
    c_file.write_text(example_files()["tests/my_sqrt.c"], encoding="utf-8")
    pytester.makepyfile(test_served=SERVED_SUITE.format(c=c_file))
    seen = tmp_path / "seen"
    seen.mkdir()
    monkeypatch.setenv("AL5D_SEEN", str(seen))
    threads, before = set(threading.enumerate()), children()
    result = pytester.runpytest_inprocess(*NO_CACHE)
    result.assert_outcomes(failed=2, passed=1)
    records = {path.name: json.loads(path.read_text()) for path in seen.iterdir()}
    assert sorted(records) == ["fails", "passes", "users_c"]
    assert records["users_c"]["children"], "the user's C ran in a child process"
    for record in records.values():
        assert record["pty"] is not None and not os.path.lexists(record["pty"])
        host, port = record["tcp"].removeprefix("socket://").split(":")
        with pytest.raises(ConnectionRefusedError), socket.create_connection((host, int(port))):
            pass
        with socket.create_server((host, int(port))):
            pass
    deadline = time.monotonic() + 5
    while set(threading.enumerate()) - threads and time.monotonic() < deadline:
        time.sleep(0.01)
    assert set(threading.enumerate()) - threads == set()
    assert children() == before


def test_the_plugin_serves_this_suite_too(al5d_served: object) -> None:
    """The plugin is active wherever al5d-fw is installed: here too."""
    from al5d_fw.testing.fixtures import Served

    assert isinstance(al5d_served, Served)
    assert al5d_served.urls == (al5d_served.tcp_url, al5d_served.pty_url)


def test_the_marker_is_registered(pytester: pytest.Pytester) -> None:
    result = pytester.runpytest_subprocess("--markers", *NO_CACHE)
    result.stdout.fnmatch_lines(["@pytest.mark.al5d(config=None, profile=None, *"])
