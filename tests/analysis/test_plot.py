"""al5d-fw plot: match values -> joint angles -> end-effector position, and the PNG."""

from __future__ import annotations

import struct
import sys
from pathlib import Path

import pytest

from al5d_fw.analysis.plot import PlotUnavailableError, end_effector, plot_trace, read_series
from al5d_fw.analysis.servo import joints_from_matches, match_to_joint
from al5d_fw.board import Board, ms
from al5d_fw.cli import main
from al5d_fw.firmware.common import CENTI, START_JOINTS, START_POSE
from al5d_fw.firmware.pwm import CALIBRATION, NEUTRAL_MATCHES, match_value
from al5d_fw.protocol import Command, Coordinate, MessageId
from al5d_fw.trace import TraceHeader, TraceRecorder, TraceWriter

HEADER = TraceHeader("al5d-fw test", "cmsis-cubic/lerp", "plot-test", verbose=False)
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"

# ---------------------------------------------------------------- recovery of the pose


def test_table_points_map_back_exactly() -> None:
    for joint, cal in enumerate(CALIBRATION):
        unit = 1 if joint == 5 else CENTI
        for value, match in (
            (cal.low_value, cal.low_match),
            (cal.neutral_value, cal.neutral_match),
            (cal.high_value, cal.high_match),
        ):
            assert match_to_joint(joint, match) == value / unit


@pytest.mark.parametrize("joint", range(6))
def test_match_to_joint_inverts_the_firmware_mapping(joint: int) -> None:
    """Within the one count that the firmware's truncating division can lose."""
    cal = CALIBRATION[joint]
    unit = 1 if joint == 5 else CENTI
    worst_slope = max(
        abs(cal.high_match - cal.neutral_match) / (cal.high_value - cal.neutral_value),
        abs(cal.low_match - cal.neutral_match) / (cal.neutral_value - cal.low_value),
    )
    for value in range(
        cal.low_value, cal.high_value + 1, max(1, (cal.high_value - cal.low_value) // 97)
    ):
        back = match_to_joint(joint, match_value(joint, value))
        assert abs(back - value / unit) <= 1 / worst_slope / unit + 1e-12


def test_start_position() -> None:
    joints = joints_from_matches(NEUTRAL_MATCHES)
    assert joints == tuple(q / (1 if n == 5 else CENTI) for n, q in enumerate(START_JOINTS))
    assert end_effector(NEUTRAL_MATCHES) == pytest.approx(
        (START_POSE.x, START_POSE.y, START_POSE.z), abs=1e-9
    )


@pytest.mark.parametrize(
    "moves",
    [
        [(MessageId.X, 250)],
        [(MessageId.X, 250), (MessageId.Y, 120)],
        [(MessageId.X, 250), (MessageId.Y, 120), (MessageId.Z, 60)],
    ],
)
def test_recovered_position_of_a_board_move(moves: list[tuple[MessageId, int]]) -> None:
    """The board's match values after a move give back its commanded pose (float reference
    against the fixed-point firmware: within 0.5 mm)."""
    board = Board()
    board.send_message(Command(MessageId.PWMON))
    for index, (message_id, value) in enumerate(moves):
        board.send_message(Coordinate(message_id, value), at=ms(100 + 3_000 * index))
    board.run_until(ms(3_000 * len(moves) + 100))
    pose = board.pose()
    assert (pose.x, pose.y, pose.z) != (START_POSE.x, START_POSE.y, START_POSE.z)
    assert end_effector(board.match_values()) == pytest.approx((pose.x, pose.y, pose.z), abs=0.5)


# ---------------------------------------------------------------- a board trace and its plot


def record(path: Path) -> Board:
    """PWMON at 100 ms, X = 250 mm at 300 ms, Y = 100 mm at 1.3 s, end at 2.5 s."""
    with TraceWriter(path, HEADER) as writer:
        recorder = TraceRecorder(writer.write)
        board = Board()
        recorder.attach(board)
        board.send_message(Command(MessageId.PWMON), at=ms(100))
        board.send_message(Coordinate(MessageId.X, 250), at=ms(300))
        board.send_message(Coordinate(MessageId.Y, 100), at=ms(1_300))
        board.run_until(ms(2_500))
    return board


@pytest.fixture(scope="module")
def board_trace(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Board]:
    path = tmp_path_factory.mktemp("plot") / "board.trace"
    return path, record(path)


def test_series_of_a_board_trace(board_trace: tuple[Path, Board]) -> None:
    path, board = board_trace
    series = read_series(path)
    assert series.cycles == sorted(set(series.cycles))
    assert series.matches[0] == NEUTRAL_MATCHES
    assert series.matches[-1] == board.match_values()
    assert len(series.cycles) > 20
    (span,) = series.disabled_spans()
    assert span[0] == 0 and ms(100) < span[1] < ms(110)
    path_points = series.path()
    assert path_points[-1] == pytest.approx((250, 100, 215), abs=0.5)


def png_size(data: bytes) -> tuple[int, int]:
    assert data[:8] == PNG_SIGNATURE
    length, chunk = struct.unpack(">I4s", data[8:16])
    assert (length, chunk) == (13, b"IHDR")
    width, height = struct.unpack(">II", data[16:24])
    return width, height


def test_plot_writes_a_png(board_trace: tuple[Path, Board], tmp_path: Path) -> None:
    path, _ = board_trace
    out = tmp_path / "board.png"
    summary = plot_trace(path, out)
    data = out.read_bytes()
    assert png_size(data) == summary.size == (1000, 800)
    assert data.endswith(b"IEND\xae\x42\x60\x82")
    assert len(data) > 20_000  # three panels of lines and text, not a blank image
    assert summary.path_points == summary.changes > 20


def test_cli_plot(
    board_trace: tuple[Path, Board], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path, _ = board_trace
    out = tmp_path / "cli.png"
    assert main(["plot", str(path), str(out)]) == 0
    assert capsys.readouterr().out.startswith(f"{out}: 1000 x 800 px")
    assert png_size(out.read_bytes()) == (1000, 800)


def test_cli_plot_bad_input(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    missing = tmp_path / "missing.trace"
    assert main(["plot", str(missing), str(tmp_path / "x.png")]) == 2
    assert capsys.readouterr().err == f"al5d-fw plot: {missing}: No such file or directory\n"
    notes = tmp_path / "notes.txt"
    notes.write_text("not a trace\n")
    assert main(["plot", str(notes), str(tmp_path / "x.png")]) == 2
    assert "not an al5d-fw trace" in capsys.readouterr().err
    empty = tmp_path / "empty.trace"
    with TraceWriter(empty, HEADER):
        pass
    assert main(["plot", str(empty), str(tmp_path / "x.png")]) == 2
    assert "no servo match values to plot" in capsys.readouterr().err
    bad = tmp_path / "bad.trace"
    bad.write_text("\n".join(HEADER.lines()) + "\n0 5 pwm ch=1 value=abc\n")
    assert main(["plot", str(bad), str(tmp_path / "x.png")]) == 2
    assert "pwm event at cycle 5: bad or missing value" in capsys.readouterr().err
    assert not list(tmp_path.glob("*.png")) and not list(tmp_path.glob(".*"))


def test_without_matplotlib(
    board_trace: tuple[Path, Board],
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    path, _ = board_trace
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    with pytest.raises(PlotUnavailableError, match=r"install al5d-fw\[plot\]"):
        plot_trace(path, tmp_path / "x.png")
    assert main(["plot", str(path), str(tmp_path / "x.png")]) == 2
    assert capsys.readouterr().err == (
        "al5d-fw plot: matplotlib is not installed: install al5d-fw[plot]\n"
    )
    assert not (tmp_path / "x.png").exists()
