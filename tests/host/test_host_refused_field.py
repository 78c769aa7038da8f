"""A refused value stays in the firmware's stored pose (docs/client.md, "A refused value
stays"): the Client against the live board. SerialCOMTask writes each X, Y, Z, BETA, ALPHA
and GRIP value into the pose before MainControlTask checks it, and nothing takes it back
when the check fails; every later Cartesian move then carries it and is refused the same
way, until a good value for that field, a start command, a joint move, a reset or a
program replaces the pose."""

from __future__ import annotations

from collections.abc import Callable, Iterator

import pytest
from host_live import tcp_url

from al5d_fw.firmware.common import JointAngles, Pose
from al5d_fw.firmware.kinematic import REASON_GRIP, REASON_TOO_FAR, inverse_kinematics
from al5d_fw.host.client import Client, Result
from al5d_fw.host.play import play_program
from al5d_fw.host.program_file import parse_program
from al5d_fw.link.server import Server
from al5d_fw.protocol import Angles, Logger


@pytest.fixture
def arm(server: Server) -> Iterator[Client]:
    with Client(tcp_url(server), timeout=5.0) as client:
        client.power_on()
        yield client


def _angles(x: int, y: int, z: int, q0: int = 0) -> Angles:
    q = inverse_kinematics(Pose(x, y, z, 0, 0, 22), q0)
    assert isinstance(q, JointAngles), q
    return Angles(*q.to_wire())


def _refused(result: Result, reason: str) -> None:
    assert result.replies == () and result.log == (Logger(reason),), result


def test_grip_50_is_refused_and_then_every_cartesian_move_is_too(arm: Client) -> None:
    _refused(arm.grip(50), REASON_GRIP)
    for move in (arm.x, arm.y, arm.z):
        _refused(move(200), REASON_GRIP)  # each would be reachable with the grip at 22
    _refused(arm.beta(0), REASON_GRIP)
    _refused(arm.alpha(0), REASON_GRIP)
    _refused(arm.x(250), REASON_GRIP)  # still, however long after


CLEARS: dict[str, Callable[[Client], object]] = {
    "grip-22": lambda arm: arm.grip(22),
    "startpos": Client.start_position,
    "pwmon": Client.power_on,
    "pwmoff": Client.power_off,
    "reset": Client.reset,
    "joint-move": lambda arm: arm.joint(0, 0),
    "program": lambda arm: play_program(arm, parse_program("250,0,150,0,0,22,100,0\n")),
}


@pytest.mark.parametrize("clear", CLEARS.values(), ids=CLEARS.keys())
def test_what_replaces_the_refused_value(arm: Client, clear: Callable[[Client], object]) -> None:
    _refused(arm.grip(50), REASON_GRIP)
    _refused(arm.x(250), REASON_GRIP)
    result = clear(arm)
    assert not isinstance(result, Result) or result.ok, result
    moved = arm.x(250)
    assert moved.ok and moved.angles is not None and moved.angles.q5 == 22, moved


def test_a_refused_target_stays_and_the_next_moves_build_on_it(arm: Client) -> None:
    """X 9999 is out of reach and stays: Z 100 is refused for it; a good X then moves to
    the pose that holds the refused command's Z, not the Z the arm was at."""
    _refused(arm.x(9999), REASON_TOO_FAR)
    _refused(arm.z(100), REASON_TOO_FAR)
    moved = arm.x(250)
    assert moved.replies == (_angles(250, 0, 100),)
    assert moved.replies != (_angles(250, 0, 215),)
