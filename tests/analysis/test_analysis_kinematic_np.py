"""The vectorised kinematics (al5d_fw.analysis.kinematic_np) against the scalar port: inverse
and forward kinematics and angle -> PWM bit-identical on a grid, on hypothesis draws and
against the C twin; the knobs change what they say and nothing else."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from twin_build import KinematicTwin

from al5d_fw.analysis.kinematic_np import (
    PARALLEL_MIN,
    REASON_TEXT,
    VectorKinematics,
    f32_to_int32,
    tdiv,
)
from al5d_fw.analysis.reference import forward
from al5d_fw.firmware.common import JOINT_RANGES_CD, JointAngles, Pose, cd_to_bam, deg_to_bam
from al5d_fw.firmware.fixed_point import KinematicsConfig, Routines, port_routines
from al5d_fw.firmware.kinematic import (
    REASONS,
    Unreachable,
    forward_kinematics,
    inverse_kinematics,
)
from al5d_fw.firmware.pwm import CALIBRATION, match_value
from al5d_fw.fixmath import atan2_lookup
from al5d_fw.fixmath.c_int import c_div
from al5d_fw.fixmath.c_int import f32_to_int32 as scalar_f32_to_int32

PROFILES = [(s, a) for s in ("cmsis-cubic", "cmsis-linear") for a in ("lerp", "nolerp")]
IDS = [f"{s}-{a}" for s, a in PROFILES]
VK = {p: VectorKinematics(KinematicsConfig(*p)) for p in PROFILES}  # type: ignore[arg-type]


def scalar_inverse(poses: np.ndarray, prev: int, profile: Routines) -> tuple[list, list]:
    """The scalar port's answers in the vector encoding (reason code, q or zeros)."""
    reasons, qs = [], []
    for p in poses:
        q = inverse_kinematics(Pose(*(int(v) for v in p)), prev, profile)
        if isinstance(q, Unreachable):
            reasons.append(1 + REASONS.index(q.reason))
            qs.append([0] * 6)
        else:
            reasons.append(0)
            qs.append(list(q))
    return reasons, qs


def grid_poses() -> np.ndarray:
    rows = [
        (x, y, z, a, b, g)
        for x, y, z, b in itertools.product(
            range(-450, 451, 90), range(-450, 451, 90), range(-350, 500, 75), range(-90, 91, 30)
        )
        for a, g in ((0, 22),)
    ]
    rows += [(0, 0, z, 0, b, 22) for z in range(-350, 500, 25) for b in (0, 90, 120)]
    rows += [(304, 0, 215, 0, 0, g) for g in (5, 6, 7, 37, 38)]  # the grip check
    rows += [(18, 0, -30, 0, 90, 22), (38, 0, -30, 0, 90, 22), (304, 0, 215, 91, 0, 22)]
    return np.array(rows, dtype=np.int32)


GRID = grid_poses()


@pytest.mark.parametrize("profile", PROFILES, ids=IDS)
def test_inverse_identical_on_grid(profile: tuple[str, str]) -> None:
    result = VK[profile].inverse(GRID, 1234)
    reasons, qs = scalar_inverse(GRID, 1234, port_routines(KinematicsConfig(*profile)))  # type: ignore[arg-type]
    assert result.reason.tolist() == reasons
    assert result.q.tolist() == qs
    assert set(reasons) == set(range(len(REASON_TEXT))) - {7}  # q2 never fails (by design)
    assert int(np.count_nonzero(result.reachable)) > 300


@pytest.mark.parametrize("profile", PROFILES, ids=IDS)
def test_forward_and_matches_identical_on_grid_answers(profile: tuple[str, str]) -> None:
    vk = VK[profile]
    q = vk.inverse(GRID, 0).q
    q = q[vk.inverse(GRID, 0).reachable]
    scalar = port_routines(KinematicsConfig(*profile))  # type: ignore[arg-type]
    assert vk.forward(q).tolist() == [
        list(forward_kinematics(JointAngles(*map(int, row)), scalar)) for row in q
    ]
    assert vk.matches(q).tolist() == [
        [match_value(j, int(v)) for j, v in enumerate(row)] for row in q
    ]


i16 = st.integers(-32768, 32767)
any_pose = st.tuples(i16, i16, i16, i16, i16, i16)
box_pose = st.tuples(
    *(st.integers(-600, 600) for _ in range(3)),
    st.integers(-90, 90),
    st.integers(-180, 180),
    st.integers(7, 37),
)


@st.composite
def reachable_pose(draw: st.DrawFn) -> tuple[int, ...]:
    q = [draw(st.floats(lo, hi)) for lo, hi in ((-90, 90), (-180, 0), (0, 180), (-90, 90))]
    x, y, z, _, beta, _ = forward(*q, 0.0, 22.0)
    return (round(x), round(y), round(z), draw(st.integers(-90, 90)), round(beta), 22)


@pytest.mark.parametrize("profile", PROFILES, ids=IDS)
@settings(max_examples=40, deadline=None)
@given(
    poses=st.lists(st.one_of(any_pose, box_pose, reachable_pose()), min_size=1, max_size=40),
    prev=st.integers(-9000, 9000),
)
def test_inverse_identical_on_draws(
    profile: tuple[str, str], poses: list[tuple[int, ...]], prev: int
) -> None:
    arr = np.array(poses, dtype=np.int32)
    result = VK[profile].inverse(arr, prev)
    reasons, qs = scalar_inverse(arr, prev, port_routines(KinematicsConfig(*profile)))  # type: ignore[arg-type]
    assert (result.reason.tolist(), result.q.tolist()) == (reasons, qs)


joint_vector = st.tuples(
    *(st.integers(low, high) for low, high in JOINT_RANGES_CD), st.integers(7, 37)
)


@pytest.mark.parametrize("sine", ["cmsis-cubic", "cmsis-linear"])
@settings(max_examples=40, deadline=None)
@given(joints=st.lists(joint_vector, min_size=1, max_size=50))
def test_forward_identical_on_draws(sine: str, joints: list[tuple[int, ...]]) -> None:
    vk = VK[(sine, "lerp")]
    profile = port_routines(KinematicsConfig(sine=sine))  # type: ignore[arg-type]
    got = vk.forward(np.array(joints, dtype=np.int32)).tolist()
    assert got == [list(forward_kinematics(JointAngles(*q), profile)) for q in joints]


@pytest.mark.parametrize("joint", range(6))
def test_match_values_identical_exhaustive_int16(joint: int) -> None:
    values = np.arange(-32768, 32768, dtype=np.int32)
    want = [match_value(joint, int(v)) for v in values]
    vk = VK[PROFILES[0]]
    assert vk.match_values(joint, values).tolist() == want
    rows = np.zeros((values.size, 6), dtype=np.int32)
    rows[:, joint] = values
    assert vk.matches(rows)[:, joint].tolist() == want


@pytest.mark.parametrize("profile", PROFILES, ids=IDS)
def test_inverse_identical_to_c_twin(
    analysis_kin_twin: KinematicTwin, profile: tuple[str, str]
) -> None:
    rng = np.random.default_rng(7)
    poses = np.concatenate([GRID, rng.integers(-500, 501, (20_000, 6), dtype=np.int32)])
    poses[len(GRID) :, 3] = rng.integers(-95, 96, 20_000)
    poses[len(GRID) :, 5] = rng.integers(5, 40, 20_000)
    prev = rng.integers(-9000, 9001, len(poses), dtype=np.int32)
    status, q = analysis_kin_twin.inverse_n(poses, prev, *profile)
    result = VK[profile].inverse(poses, prev)
    assert np.array_equal(result.reason, status)
    assert np.array_equal(result.q, q)
    ok = status == 0
    assert np.array_equal(
        VK[profile].forward(q[ok]), analysis_kin_twin.forward_n(q[ok], profile[0])
    )


def test_threads_do_not_change_results() -> None:
    rng = np.random.default_rng(3)
    poses = rng.integers(-400, 401, (PARALLEL_MIN + 1234, 6), dtype=np.int32)
    poses[:, 3], poses[:, 5] = 0, 22
    one = VectorKinematics(workers=1).inverse(poses, 0)
    two = VectorKinematics(workers=2).inverse(poses, 0)
    assert np.array_equal(one.reason, two.reason) and np.array_equal(one.q, two.q)


def test_atan2_identical_to_fixmath() -> None:
    side = np.arange(-200, 201, dtype=np.int32)
    x, y = (a.ravel() for a in np.meshgrid(side, side))
    rng = np.random.default_rng(11)
    bx, by = rng.integers(-(2**19) + 1, 2**19, (2, 100_000), dtype=np.int32)
    x, y = np.concatenate([x, bx]), np.concatenate([y, by])
    for profile in ("lerp", "nolerp"):
        vk = VK[("cmsis-cubic", profile)]
        assert np.array_equal(vk.atan2(x, y), atan2_lookup(x, y, profile))  # type: ignore[arg-type]


def test_atan2_refuses_the_overflowing_domain() -> None:
    vk = VectorKinematics()
    with pytest.raises(ValueError, match="2\\*\\*19"):
        vk.atan2(np.array([1 << 19], dtype=np.int32), np.array([1], dtype=np.int32))


def test_integer_helpers_follow_c() -> None:
    rng = np.random.default_rng(5)
    a = rng.integers(-(2**30), 2**30, 10_000, dtype=np.int32)
    for d in (1, 90, 100, 2250):
        assert tdiv(a, d).tolist() == [c_div(int(v), d) for v in a]
    f = (rng.standard_normal(10_000) * 1e6).astype(np.float32)
    assert f32_to_int32(f).tolist() == [scalar_f32_to_int32(v) for v in f]
    with pytest.raises(ValueError, match="out-of-range"):
        f32_to_int32(np.array([3e9], dtype=np.float32))


def test_bad_inputs_are_refused_like_the_scalar() -> None:
    vk = VectorKinematics()
    with pytest.raises(ValueError, match="overflows int32"):
        vk.inverse([0, 0, 100, 0, 0, 22], 1 << 20)  # on the z axis: cd_to_bam(previous)
    with pytest.raises(ValueError, match="overflows int32"):
        inverse_kinematics(Pose(0, 0, 100, 0, 0, 22), 1 << 20)
    off_axis = np.array([[10, 0, 100, 0, 0, 22]], dtype=np.int32)  # previous q0 unused
    result = vk.inverse(off_axis, 1 << 20)
    assert (result.reason.tolist(), result.q.tolist()) == scalar_inverse(
        off_axis, 1 << 20, port_routines()
    )
    with pytest.raises(ValueError, match="outside"):
        vk.inverse([40000, 0, 0, 0, 0, 22])
    with pytest.raises(ValueError, match="shape"):
        vk.inverse(np.zeros((5, 5), dtype=np.int32))
    with pytest.raises(TypeError, match="integer"):
        vk.inverse(np.zeros((1, 6)))


# ---------------------------------------------------------------- the knobs


def test_truncating_angles_drop_the_rounding_terms() -> None:
    vk = VectorKinematics(KinematicsConfig(angles="truncate"))
    deg = np.arange(-400, 401, dtype=np.int32)
    assert vk.deg_to_bam(deg).tolist() == [c_div(d * 8192, 90) for d in range(-400, 401)]
    cd = np.arange(-40000, 40001, 7, dtype=np.int32)
    assert vk.cd_to_bam(cd).tolist() == [c_div(int(c) * 2048, 2250) for c in cd]
    bam = np.arange(-0x6000, 0x6000, 3, dtype=np.int32)
    assert vk.bam_to_cd(bam).tolist() == [(int(b) * 1125) >> 10 for b in bam]
    rounded = VectorKinematics()
    assert rounded.deg_to_bam(deg).tolist() == [deg_to_bam(int(d)) for d in deg]
    assert rounded.cd_to_bam(cd).tolist() == [cd_to_bam(int(c)) for c in cd]


@pytest.mark.parametrize(
    "config",
    [
        KinematicsConfig(angles="truncate"),
        KinematicsConfig(products="floor"),
        KinematicsConfig(atan_bits=12),
    ],
    ids=["angles", "products", "atan-bits"],
)
def test_knobs_move_joints_a_little(config: KinematicsConfig) -> None:
    base, other = VectorKinematics().inverse(GRID, 0), VectorKinematics(config).inverse(GRID, 0)
    both = base.reachable & other.reachable
    delta = np.abs(other.q[both] - base.q[both])
    assert delta.max() > 0  # the knob is wired in
    assert delta[:, :4].max() < 100  # ... and moves a joint by less than a degree


def test_nearest_pwm_rounding_is_within_half_a_count() -> None:
    vk = VectorKinematics(KinematicsConfig(pwm="nearest"))
    values = np.arange(-9000, 9001, dtype=np.int64)
    cal = CALIBRATION[0]
    m = vk.match_values(0, values).astype(np.int64)
    high = values >= cal.neutral_value
    den = np.where(high, cal.high_value, cal.low_value) - cal.neutral_value
    num = cal.neutral_match * den + (values - cal.neutral_value) * (
        np.where(high, cal.high_match, cal.low_match) - cal.neutral_match
    )
    assert np.all(2 * np.abs(m * den - num) <= np.abs(den))  # |m - ideal| <= 1/2
    assert not np.array_equal(m, VectorKinematics().match_values(0, values))
