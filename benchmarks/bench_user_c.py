"""Speed of the user's C in the loop (issue: every fixed-point configuration on the board).

Targets, both measured against the port in the same run:

- golden/pick_and_place.toml (21.8 simulated s, no trace file) with the C twin
  (tests/c_twin) as the user's C: at least half of the port's simulated s per wall s.
  ``c_twin_reused`` keeps one child process for every round (run_scenario's ``kinematics``:
  what a batch of runs pays); ``c_twin_started`` starts the child in each round, as one
  ``al5d-fw run --c`` does (the compilation is done once per process and not measured).
- ``accuracy --c`` with the twin's kinematics: at least the vectorised port's poses per
  second (``run_accuracy`` on the default grid, the child started in each round; the
  compilation, once per process, is not measured). The twin's inverse kinematics run in the
  child while this process computes the float64 reference (AccuracySweep.add).

The per-call cost on the board: one inverse kinematics through the child against the port's.
Run: ``python -m pytest benchmarks/bench_user_c.py --benchmark-only
--benchmark-columns=min,median,ops``; simulated s per wall s = 21.8 / median, poses per
second = SWEEP_GRID.size / median.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
from pytest_benchmark.fixture import BenchmarkFixture

from al5d_fw.analysis.accuracy import run_accuracy
from al5d_fw.analysis.sweep import DEFAULT_GRID
from al5d_fw.firmware.common import Pose
from al5d_fw.firmware.fixed_point import DEFAULT_CONFIG, with_c
from al5d_fw.firmware.kinematic import Kinematics, PortKinematics
from al5d_fw.scenario import load_scenario, run_scenario
from al5d_fw.user_c.runtime import open_kinematics

ROOT = Path(__file__).resolve().parents[1]
TWIN = (
    ROOT / "tests" / "c_twin" / "al5d_fixmath.c",
    ROOT / "tests" / "c_twin" / "al5d_kinematic.c",
)
PICK_AND_PLACE = load_scenario(ROOT / "golden" / "pick_and_place.toml")
C_PICK_AND_PLACE = PICK_AND_PLACE.with_math(with_c(PICK_AND_PLACE.config.math, TWIN))
SWEEP_GRID = DEFAULT_GRID
"""The default accuracy grid: 4 736 732 poses."""
POSE = Pose(250, 50, 100, 0, 0, 20)


@pytest.fixture(scope="module")
def twin() -> Iterator[Kinematics]:
    """The twin's kinematics, compiled and started once for the module."""
    kinematics = open_kinematics(C_PICK_AND_PLACE.config.math)
    yield kinematics
    kinematics.close()


def test_pick_and_place_port(benchmark: BenchmarkFixture) -> None:
    summary = benchmark(run_scenario, PICK_AND_PLACE, None)
    assert summary.replies == {"ANGLES": 2, "XYZABG": 2}


def test_pick_and_place_c_twin_reused(benchmark: BenchmarkFixture, twin: Kinematics) -> None:
    summary = benchmark(run_scenario, C_PICK_AND_PLACE, None, kinematics=twin)
    assert summary.replies == {"ANGLES": 2, "XYZABG": 2}


def test_pick_and_place_c_twin_started(benchmark: BenchmarkFixture, twin: Kinematics) -> None:
    del twin  # compiled once, outside the measurement
    summary = benchmark(run_scenario, C_PICK_AND_PLACE, None)
    assert summary.replies == {"ANGLES": 2, "XYZABG": 2}


def test_inverse_call_port(benchmark: BenchmarkFixture) -> None:
    port = PortKinematics()
    assert benchmark(port.inverse, POSE, 0) == port.inverse(POSE, 0)


def test_inverse_call_c_twin(benchmark: BenchmarkFixture, twin: Kinematics) -> None:
    assert benchmark(twin.inverse, POSE, 0) == PortKinematics().inverse(POSE, 0)


def test_accuracy_port(benchmark: BenchmarkFixture) -> None:
    report, _ = benchmark(run_accuracy, SWEEP_GRID, DEFAULT_CONFIG, False, False)
    assert report.mismatch_count == 0


def test_accuracy_c_twin(benchmark: BenchmarkFixture, twin: Kinematics) -> None:
    config = with_c(DEFAULT_CONFIG, TWIN)
    report, _ = benchmark(run_accuracy, SWEEP_GRID, config, False, False)
    assert report.mismatch_count == 0
