"""Speed of the vectorised kinematics and the sweeps (issue 7: fixed-point change analysis).

Target: at least 1 000 000 inverse-kinematics poses per second on the 2-core development
machine. The benchmarks run 1 000 000 poses per call (``BENCH_POSES``); the figure is
poses / median time. Run:
``python -m pytest benchmarks/bench_analysis.py --benchmark-columns=min,median,ops``.
"""

from __future__ import annotations

import numpy as np
import pytest
from pytest_benchmark.fixture import BenchmarkFixture

from al5d_fw.analysis.accuracy import AccuracySweep
from al5d_fw.analysis.kinematic_np import VectorKinematics
from al5d_fw.analysis.sweep import CHUNK, DEFAULT_GRID
from al5d_fw.firmware.common import JOINT_RANGES_CD
from al5d_fw.firmware.fixed_point import KinematicsConfig

BENCH_POSES = 1_000_000
RNG = np.random.default_rng(1756)


def _joints(n: int) -> np.ndarray:
    q = np.zeros((n, 6), dtype=np.int32)
    for k, (low, high) in enumerate(JOINT_RANGES_CD[:4]):
        q[:, k] = RNG.integers(low, high + 1, n)
    q[:, 5] = 22
    return q


JOINTS = _joints(BENCH_POSES)
REACHABLE_POSES = VectorKinematics().forward(JOINTS)
"""Poses from joint angles inside their ranges: about 70 % reachable, the rest fail late."""
GRID_POSES = DEFAULT_GRID.poses(2_000_000, 2_000_000 + BENCH_POSES)
"""A slab of the default accuracy grid: mostly out of reach (early exits)."""


@pytest.mark.parametrize("workers", [1, 2])
def test_inverse_reachable_poses(benchmark: BenchmarkFixture, workers: int) -> None:
    vk = VectorKinematics(workers=workers)
    result = benchmark(vk.inverse, REACHABLE_POSES, 0)
    assert np.count_nonzero(result.reachable) > BENCH_POSES // 2


@pytest.mark.parametrize(
    "config",
    [KinematicsConfig(), KinematicsConfig("cmsis-linear", "nolerp")],
    ids=["cubic-lerp", "linear-nolerp"],
)
def test_inverse_grid_poses(benchmark: BenchmarkFixture, config: KinematicsConfig) -> None:
    result = benchmark(VectorKinematics(config).inverse, GRID_POSES, 0)
    assert result.reason.shape == (BENCH_POSES,)


def test_forward(benchmark: BenchmarkFixture) -> None:
    assert benchmark(VectorKinematics().forward, JOINTS).shape == (BENCH_POSES, 6)


def test_angles_to_pwm(benchmark: BenchmarkFixture) -> None:
    assert benchmark(VectorKinematics().matches, JOINTS).shape == (BENCH_POSES, 6)


def test_accuracy_sweep_chunk(benchmark: BenchmarkFixture) -> None:
    """One chunk of ``al5d-fw accuracy``: port, float64 reference, classes and errors."""
    poses = DEFAULT_GRID.poses(2_000_000, 2_000_000 + CHUNK)

    def one_chunk() -> AccuracySweep:
        sweep = AccuracySweep()
        sweep.add(VectorKinematics(), 0, poses)
        return sweep

    assert int(benchmark(one_chunk).classes.sum()) == CHUNK
