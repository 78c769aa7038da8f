"""The user's C inside the emulated firmware: the C twin, used as "the user's C" for every
routine it has, reproduces every golden event for event (and the trace header names it); a
changed rounding in the C's atan2Lookup changes exactly what the same change made in the
port changes; the routines the C does not define come from the port; a reset gives the C's
static variables their power-on values again."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from user_c_helpers import (
    FIXMATH_C,
    TWIN_SOURCES,
    OpenKinematics,
    altered_twin,
    twin_config,
)

from al5d_fw.analysis.kinematic_np import VectorKinematics
from al5d_fw.board import Board, ms
from al5d_fw.firmware.common import START_POSE, JointAngles
from al5d_fw.firmware.common_h import DEFAULT_CONFIG
from al5d_fw.firmware.fixed_point import overlay_config, parse_config, with_c
from al5d_fw.firmware.kinematic import PortKinematics
from al5d_fw.fixmath.tables import ATAN_LIST
from al5d_fw.protocol import Command, MessageId
from al5d_fw.scenario import load_scenario, run_scenario
from al5d_fw.scenario.bless import golden_trace
from al5d_fw.trace import TraceReader, diff_traces, pwm_changes
from al5d_fw.user_c.runtime import CKinematics

GOLDEN = Path(__file__).resolve().parents[2] / "golden"
SCENARIOS = sorted(GOLDEN.glob("*.toml"))
PICK_AND_PLACE = GOLDEN / "pick_and_place.toml"
HEADER_LINES = 6


def split_trace(path: Path) -> tuple[list[bytes], bytes]:
    """(header lines, the event lines' bytes) of a plain trace."""
    lines = path.read_bytes().splitlines(keepends=True)
    return lines[:HEADER_LINES], b"".join(lines[HEADER_LINES:])


def assert_same_events_c_header(golden: Path, fresh: Path, describe: str) -> None:
    """Every event byte for byte; the header the same but for its fixmath line."""
    golden_header, golden_events = split_trace(golden)
    fresh_header, fresh_events = split_trace(fresh)
    assert fresh_events == golden_events
    differing = [
        i for i, (a, b) in enumerate(zip(golden_header, fresh_header, strict=True)) if a != b
    ]
    assert differing == [3]
    assert fresh_header[3] == f"# fixmath: {describe}\n".encode("ascii")


def test_there_are_23_goldens() -> None:
    assert len(SCENARIOS) == 23


@pytest.mark.parametrize("path", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_the_c_twin_reproduces_every_golden(
    path: Path, tmp_path: Path, shared_kinematics: OpenKinematics
) -> None:
    scenario = load_scenario(path)
    math = twin_config(scenario.config.math)
    kinematics = shared_kinematics(math)
    assert isinstance(kinematics, CKinematics)
    before = sum(kinematics.calls.values())
    fresh = tmp_path / "twin.trace"
    run_scenario(scenario.with_math(math), fresh, kinematics=kinematics)
    assert_same_events_c_header(golden_trace(path), fresh, math.describe())
    assert sum(kinematics.calls.values()) > before  # the firmware called the C


@pytest.mark.parametrize(
    "name", ["pick_and_place", "online_cartesian", "online_joints", "fixmath_linear_nolerp"]
)
def test_the_twins_maths_alone_under_the_ports_kinematics(
    name: str, tmp_path: Path, shared_kinematics: OpenKinematics
) -> None:
    """al5d_fixmath.c only: the port's kinematics call the C's sine, cosine, atan2Lookup and
    square root (al5d_fw.user_c.worker), the match conversion is the port's."""
    path = GOLDEN / f"{name}.toml"
    scenario = load_scenario(path)
    math = twin_config(scenario.config.math, (FIXMATH_C,))
    kinematics = shared_kinematics(math)
    assert isinstance(kinematics, CKinematics)
    fresh = tmp_path / "fixmath.trace"
    run_scenario(scenario.with_math(math), fresh, kinematics=kinematics)
    assert_same_events_c_header(golden_trace(path), fresh, math.describe())
    assert kinematics.calls["inverse"] > 0 and kinematics.calls["matches"] == 0


ROUNDED_ATAN = ("(v >> 3));", "((v + 4) >> 3));")
"""atan2Lookup's final step rounded to nearest instead of truncated."""


def test_a_changed_atan2_rounding_shows_in_the_diff(tmp_path: Path) -> None:
    """The C change equals the port with every atan table entry 4 larger ((v + 4) >> 3 ==
    (T + 4)... >> 3): both traces are the same, and the diff against the golden reports the
    changed match values."""
    changed = altered_twin(tmp_path, *ROUNDED_ATAN)
    scenario = load_scenario(PICK_AND_PLACE)
    c_trace, port_trace = tmp_path / "c.trace", tmp_path / "port.trace"
    run_scenario(scenario.with_math(with_c(scenario.config.math, [changed])), c_trace)
    table = tmp_path / "atan_plus4.txt"
    table.write_text(" ".join(str(v + 4) for v in ATAN_LIST), encoding="utf-8")
    port = overlay_config(scenario.config.math, f"atan-table={table}")
    run_scenario(scenario.with_math(port), port_trace)
    assert split_trace(c_trace)[1] == split_trace(port_trace)[1]
    result = diff_traces(golden_trace(PICK_AND_PLACE), c_trace)
    assert not result.equal
    assert "the fixed-point configurations differ" in result.report
    assert set(result.counts) == {"pwm"}
    changes = pwm_changes(golden_trace(PICK_AND_PLACE), c_trace)
    assert changes[5] == changes[6] == (0, 0)  # wrist rotation and gripper: no atan
    assert sum(n for n, _ in changes.values()) > 0


def test_the_header_names_the_files_and_their_hashes(tmp_path: Path) -> None:
    scenario = load_scenario(PICK_AND_PLACE)
    math = twin_config(scenario.config.math)
    out = tmp_path / "t.trace"
    run_scenario(scenario.with_math(math), out)
    with TraceReader(out) as reader:
        fixmath = reader.header.fixmath
    spec, *hashes = fixmath.split("; ")
    assert spec == "cmsis-cubic/lerp,c=al5d_fixmath.c+al5d_kinematic.c"
    assert [h.split(" sha256 ")[0] for h in hashes] == [p.name for p in TWIN_SOURCES]
    assert [h.split(" sha256 ")[1] for h in hashes] == [c.sha256 for c in math.c_sources]


FIRST_SIX_PLUS_ONE = """
    static int calls; /* zero at power-on */
    int32_t twin_pwm_match(int joint, int32_t value)
    {
        static const int32_t cal[6][6] = {
            {-9000, 59000, 0, 36500, 9000, 14000}, {-18000, 57500, -9000, 37000, 0, 16500},
            {0, 16500, 9000, 37500, 18000, 58500}, {-9000, 61000, 0, 39000, 9000, 17000},
            {-9000, 15500, 0, 37000, 9000, 58500}, {7, 61000, 22, 39500, 37, 18000}};
        const int32_t *c = cal[joint];
        int32_t end_v = value >= c[2] ? c[4] : c[0], end_m = value >= c[2] ? c[5] : c[1];
        calls++;
        return c[3] + (value - c[2]) * (end_m - c[3]) / (end_v - c[2]) + (calls <= 6);
    }
"""
"""Table 5's conversion, one count high for the first six calls after power-on."""
PORT = PortKinematics()
START_Q = PORT.inverse(START_POSE, 0)
assert isinstance(START_Q, JointAngles)
START_MATCHES = PORT.matches(START_Q)
"""The port's match values of the start position (MAIN's first targets)."""


def test_a_reset_gives_the_c_its_power_on_statics(write_c: Callable[[str, str], Path]) -> None:
    source = write_c("first_six.c", FIRST_SIX_PLUS_ONE)
    math = with_c(DEFAULT_CONFIG.math, [source])
    with Board(config=dataclasses.replace(DEFAULT_CONFIG, math=math)) as board:
        board.run_for(ms(50))  # MAIN's start position: the first six conversions
        first = tuple(m + 1 for m in START_MATCHES)
        assert board.state().pwm_target == first
        board.send_message(Command(MessageId.PWMON))
        assert board.run_until_idle(ms(3000))
        assert board.state().pwm_target == START_MATCHES  # calls 7..12
        board.reset()
        board.run_for(ms(50))
        assert board.state().pwm_target == first  # the statics started again
        assert len(board.resets) == 1


def test_a_given_kinematics_is_reset_by_a_new_board(write_c: Callable[[str, str], Path]) -> None:
    """One child process for many boards (run_scenario's ``kinematics``): each board starts
    the C from power-on."""
    source = write_c("first_six.c", FIRST_SIX_PLUS_ONE)
    config = dataclasses.replace(DEFAULT_CONFIG, math=with_c(DEFAULT_CONFIG.math, [source]))
    board = Board(config=config)
    try:
        for _ in range(2):
            with Board(config=config, kinematics=board.kinematics) as other:
                other.run_for(ms(50))
                assert other.state().pwm_target == tuple(m + 1 for m in START_MATCHES)
        with pytest.raises(ValueError, match="the kinematics given are of"):
            Board(kinematics=board.kinematics)
    finally:
        board.close()


def test_the_vectorised_port_calls_the_same_c() -> None:
    """VectorKinematics with the twin (every routine, or the maths only) equals the port."""
    grid = np.array(
        [
            (x, y, z, 0, b, 22)
            for x in range(-400, 401, 80)
            for y in (-200, 0, 150)
            for z in range(-300, 450, 75)
            for b in (-90, 0, 45)
        ],
        dtype=np.int32,
    )
    joints = np.array([(q, -9000 + q, 9000, 0, 0, 22) for q in range(-9000, 9001, 900)], np.int32)
    for spec in ("default", "cmsis-linear/nolerp"):
        port = VectorKinematics(parse_config(spec))
        want = port.inverse(grid, 0)
        for sources in (TWIN_SOURCES, (FIXMATH_C,)):
            with VectorKinematics(with_c(parse_config(spec), sources)) as c:
                got = c.inverse(grid, 0)
                assert got.reason.tolist() == want.reason.tolist()
                assert got.q.tolist() == want.q.tolist()
                assert c.forward(joints).tolist() == port.forward(joints).tolist()
                assert c.matches(want.q).tolist() == port.matches(want.q).tolist()
