"""The vectorised float64 reference and classes, and the pose sources of the sweeps."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from al5d_fw.analysis.classes import CLASSES, classify, classify_np
from al5d_fw.analysis.reference import forward, forward_np, inverse, inverse_np
from al5d_fw.analysis.sweep import (
    CHUNK,
    DEFAULT_GRID,
    Axis,
    GridError,
    JointSample,
    chunk_tasks,
    parse_grid,
    source_from_options,
)
from al5d_fw.firmware.kinematic import REASONS

POSES = np.array(
    [
        (x, y, z, 0, b, g)
        for x, y, z, b in itertools.product(
            range(-450, 451, 60), range(-450, 451, 60), range(-360, 501, 40), range(-90, 91, 45)
        )
        for g in (22,)
    ]
    + [(0, 0, z, 0, b, 22) for z in range(-360, 501, 20) for b in (0, 90, 120)]
    + [(304, 0, 215, 0, 0, 5), (18, 0, -30, 0, 90, 22)],
    dtype=np.float64,
)


def test_reference_arrays_match_the_scalar_reference() -> None:
    ref = inverse_np(POSES, 12.5)
    classes = classify_np(ref)
    for i, pose in enumerate(POSES):
        s = inverse(*pose, 12.5)
        assert ref.reason[i] == (0 if s.reason is None else 1 + REASONS.index(s.reason))
        assert CLASSES[classes[i]] == classify(s)
        if s.joints is None:
            assert np.isnan(ref.joints[i]).all()
        else:
            assert np.allclose(ref.joints[i], s.joints, rtol=0, atol=1e-9)
            assert math.isclose(ref.joint_margin[i], s.joint_margin, abs_tol=1e-9)
        assert math.isclose(ref.reach_margin[i], s.reach_margin, abs_tol=1e-9)
        assert (ref.obtuse_delta[i], ref.behind_shoulder[i]) == (s.obtuse_delta, s.behind_shoulder)
    assert set(classes.tolist()) == set(range(len(CLASSES)))  # every class is exercised


@settings(max_examples=50, deadline=None)
@given(st.lists(st.tuples(*(st.floats(-180, 180) for _ in range(5)), st.floats(7, 37)), min_size=1))
def test_forward_np_matches_forward(joints: list[tuple[float, ...]]) -> None:
    got = forward_np(np.array(joints))
    for row, q in zip(got, joints, strict=True):
        assert np.allclose(row, forward(*q), rtol=0, atol=1e-9)


def test_grid_spec_and_order() -> None:
    grid = parse_grid("x=0:20:10, beta=5")
    assert grid.x == Axis(0, 20, 10) and grid.beta == Axis(5, 5)
    assert grid.y == DEFAULT_GRID.y
    assert parse_grid(grid.spec()) == grid
    small = parse_grid("x=1:2:1,y=3,z=4:6:2,alpha=0,beta=7:8:1,grip=22")
    assert small.size == 8
    assert small.poses(0, small.size).tolist() == [
        [x, 3, z, 0, b, 22] for x in (1, 2) for z in (4, 6) for b in (7, 8)
    ]
    assert small.poses(3, 5).tolist() == small.poses(0, 8)[3:5].tolist()
    assert parse_grid("x=0:25:10").x.values().tolist() == [0, 10, 20]
    assert DEFAULT_GRID.size == 4_736_732


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("q=1", "AXIS one of x, y, z"),
        ("x", "expected AXIS=START"),
        ("x=1:2", "VALUE or START:STOP:STEP"),
        ("x=a:b:c", "integers"),
        ("x=0:10:0", "step must be positive"),
        ("x=10:0:1", "STOP is below START"),
        ("x=0:40000:1", "fit int16"),
        ("x=1,x=2", "given twice"),
        ("x=-32768:32767:1,y=-32768:32767:1,z=-360:500:1", "more than the 1000000000000 a grid"),
    ],
)
def test_grid_errors(spec: str, message: str) -> None:
    with pytest.raises(GridError, match=message):
        parse_grid(spec)


def test_the_size_of_a_huge_grid_is_exact() -> None:
    """The size is a Python int: numpy's int64 product wrapped 2**96 to 0 (a grid of
    every int16 on all six axes swept nothing)."""
    full = Axis(-32768, 32767)
    huge = DEFAULT_GRID.__class__(full, full, full, full, full, full)
    assert huge.size == 2**96
    assert parse_grid("x=-32768:32767:1,y=-32768:32767:1,z=0,beta=0").size == 2**32


def test_source_options() -> None:
    assert source_from_options(None, 5, 1).size == 5
    with pytest.raises(GridError, match="exclude"):
        source_from_options("x=1", 5, 1)
    with pytest.raises(GridError, match="positive"):
        source_from_options(None, -1, 1)


def test_joint_sample_is_seeded_and_chunk_independent() -> None:
    sample = JointSample(CHUNK + 100, seed=3)
    whole = sample.poses(0, sample.size)
    assert np.array_equal(whole, JointSample(CHUNK + 100, seed=3).poses(0, sample.size))
    assert np.array_equal(sample.poses(CHUNK - 5, CHUNK + 7), whole[CHUNK - 5 : CHUNK + 7])
    assert not np.array_equal(JointSample(100, seed=4).poses(0, 100), whole[:100])
    assert set(whole[:, 3].tolist()) == {0} and set(whole[:, 5].tolist()) == {22}
    tasks = chunk_tasks(sample, JointSample.poses, (), chunk=1000)
    assert [task.args[1] for task in tasks] == list(range(0, sample.size, 1000))
    assert sum(task.size for task in tasks) == sample.size
    assert tasks[-1].name == f"chunk {len(tasks)} of {len(tasks)} (poses 131000..{sample.size - 1})"
    assert np.array_equal(np.concatenate([task.fn(*task.args) for task in tasks]), whole)
