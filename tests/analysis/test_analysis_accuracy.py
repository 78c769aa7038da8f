"""``al5d-fw accuracy``: the vectorised sweep agrees with the scalar comparison, the report,
the JSON and the maps are written, bad arguments are clear errors."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from al5d_fw.analysis.accuracy import (
    CLASSES,
    AccuracySweep,
    compare,
    main,
    run_accuracy,
)
from al5d_fw.analysis.kinematic_np import VectorKinematics
from al5d_fw.analysis.reference import forward_np
from al5d_fw.analysis.sweep import parse_grid
from al5d_fw.cli import main as cli_main
from al5d_fw.firmware.common import Pose
from al5d_fw.firmware.fixed_point import KinematicsConfig
from al5d_fw.firmware.kinematic import PortKinematics

GRID_SPEC = "x=-440:440:55,y=-440:440:55,z=-350:450:50,beta=-90:90:45"
GRID = parse_grid(GRID_SPEC)


@pytest.mark.parametrize("sine", ["cmsis-cubic", "cmsis-linear"])
def test_vectorised_sweep_equals_the_scalar_comparison(sine: str) -> None:
    """Same classes, mismatches and maxima as accuracy.compare (scalar port, scalar float64)."""
    poses = GRID.poses(0, GRID.size)
    scalar = compare(
        (Pose(*map(int, p)) for p in poses),
        PortKinematics(KinematicsConfig(sine=sine)),  # type: ignore[arg-type]
    )
    sweep = AccuracySweep()
    sweep.add(VectorKinematics(KinematicsConfig(sine=sine)), 0, poses)  # type: ignore[arg-type]
    assert dict(zip(CLASSES, sweep.classes.tolist(), strict=True)) == {
        k: scalar.classes[k] for k in CLASSES
    }
    assert sweep.mismatch_count == len(scalar.mismatches) == 0
    comparable, limit = sweep.comparable.summaries(), sweep.limit.summaries()
    for j in range(4):
        assert math.isclose(comparable[f"q{j}_deg"].maximum, scalar.joint_error[j], abs_tol=1e-9)
        assert math.isclose(comparable[f"q{j}_counts"].maximum, scalar.match_error[j], abs_tol=1e-6)
        assert math.isclose(limit[f"q{j}_deg"].maximum, scalar.limit_joint_error[j], abs_tol=1e-9)
    # Euclidean end-effector error against the scalar's largest coordinate error:
    ee = comparable["end_effector_mm"].maximum
    assert scalar.round_trip_ref_error <= ee <= math.sqrt(3) * scalar.round_trip_ref_error + 1e-9


def test_worst_cases_are_real_poses_with_their_errors() -> None:
    report, _ = run_accuracy(GRID, progress=False)
    vk = VectorKinematics()
    for stats in report.comparable.values():
        assert stats.count == report.classes["comparable"]
        values = [v for _, v in stats.worst]
        assert values == sorted(values, reverse=True) and values[0] == stats.maximum
        assert stats.percentiles[0][1] <= stats.percentiles[-1][1] <= stats.maximum
    flat, value = report.comparable["end_effector_mm"].worst[0]
    pose = np.array([report.pose(flat)], dtype=np.int32)
    q = vk.inverse(pose).q
    assert math.isclose(
        float(np.linalg.norm(forward_np(q / 100)[0, :3] - pose[0, :3])), value, abs_tol=1e-9
    )


def test_cli_writes_report_json_and_maps(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out, maps = tmp_path / "report.json", tmp_path / "maps"
    argv = ["accuracy", "--grid", GRID_SPEC, "--out-json", str(out), "--maps", str(maps)]
    assert cli_main(argv) == 0
    text = capsys.readouterr()
    assert "mismatches (port vs float64 reference, reachability or reason): 0" in text.out
    assert text.err == ""  # no progress bar when stderr is not a terminal
    data = json.loads(out.read_text(encoding="utf-8"))
    assert data["poses"] == GRID.size == sum(data["classes"].values())
    assert data["config"] == "sine=cmsis-cubic,atan=lerp"
    assert sum(data["port_reasons"].values()) == GRID.size
    for j in range(4):
        assert 0 < data["comparable"][f"q{j}_deg"]["max"] < 0.1
    names = sorted(p.name for p in maps.iterdir())
    assert names == ["classes.png", "end_effector.png", "q0.png", "q1.png", "q2.png", "q3.png"]
    for path in maps.iterdir():
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_mismatches_are_found_and_fail(capsys: pytest.CaptureFixture[str]) -> None:
    """A coarse atan argument scale breaks reachability decisions: exit status 1."""
    argv = ["--grid", "x=-450:450:75,y=-450:450:75,z=-360:500:60,beta=-90:90:30"]
    assert main([*argv, "--config", "atan-bits=4"]) == 1
    assert "port reachable" in capsys.readouterr().out
    assert main(argv) == 0


def test_random_and_profiles(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--random", "3000", "--fixmath-profile", "cmsis-linear"]) == 0
    out = capsys.readouterr().out
    assert "sine=cmsis-linear,atan=lerp on 3000 joint-space samples, seed 1756" in out
    # Without interpolation the atan2 errors (up to 41 LSB) reach about 1 degree: some poses
    # the float64 solution reaches fail a joint range check in the port.
    assert (
        main(["--random", "3000", "--fixmath-profile", "cmsis-linear", "--atan-profile", "nolerp"])
        == 1
    )
    assert "reference reachable, port q" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--grid", "x=1:2"], "VALUE or START:STOP:STEP"),
        (["--random", "10", "--maps", "m"], "maps need a grid source"),
        (["--fixmath-profile", "cmsis-fast"], "choose one of cmsis-cubic, cmsis-linear"),
        (["--config", "sine-table=/no/such.txt"], "cannot read the table file"),
        (["--grid", "x=0,y=0,z=0", "--out-json", "/no/such/dir/r.json"], "/no/such/dir does not"),
    ],
)
def test_bad_arguments_are_clear_errors(
    argv: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("al5d-fw accuracy: ") and message in err
    assert "Traceback" not in err


def test_a_grid_of_one_pose() -> None:
    report, maps = run_accuracy(
        parse_grid("x=304,y=0,z=215,beta=0"), with_maps=True, progress=False
    )
    assert report.classes["comparable"] == 1 and maps is not None
    assert report.port_reasons["reachable"] == 1
