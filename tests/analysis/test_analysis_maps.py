"""The x-z maps of ``al5d-fw accuracy --maps``: their contents, not just PNG bytes.

On a small grid every cell's largest error, the closed-form-limit cells, the behind-the-base
cells and the mismatch marks are recomputed pose by pose, with plain Python loops, from
classify_np, the port's reasons and pose_errors, and compared with what the sweep
accumulated and what the figures draw (hatches, red crosses, image values). A coarse atan
argument scale (atan-bits=4) gives real port/reference mismatches to mark. Also: the
matplotlib and size checks that come before the sweep.
"""

from __future__ import annotations

import sys
from collections import Counter, defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from al5d_fw.analysis.accuracy import ERRORS, main, pose_errors, run_accuracy
from al5d_fw.analysis.classes import C_COMPARABLE, C_LIMIT, C_UNREACHABLE, classify_np
from al5d_fw.analysis.kinematic_np import R_Q0, VectorKinematics
from al5d_fw.analysis.maps import END_EFFECTOR, MAPPED, MAX_MAP_CELLS, XZMaps
from al5d_fw.analysis.reference import inverse_np
from al5d_fw.analysis.sweep import parse_grid
from al5d_fw.firmware.fixed_point import KinematicsConfig, parse_config

GRID = parse_grid("x=-450:450:90,y=-450:450:150,z=-360:500:86,beta=-90:90:45")
COLUMNS = [column for _, column, _ in (*MAPPED, END_EFFECTOR)]


@dataclass
class Expected:
    """Per (ix, iz) cell, from the poses directly."""

    max_error: dict[tuple[int, int], list[float]]
    limit: set[tuple[int, int]]
    behind: set[tuple[int, int]]
    mismatch: Counter[tuple[int, int]]


def expected(config: KinematicsConfig) -> Expected:
    vk = VectorKinematics(config)
    poses = GRID.poses(0, GRID.size)
    ref = inverse_np(poses, 0.0)
    cls = classify_np(ref)
    port = vk.inverse(poses, 0)
    ok = np.flatnonzero((cls == C_COMPARABLE) & port.reachable)
    errors = dict(
        zip(ok.tolist(), pose_errors(vk, poses[ok], port.q[ok], ref.joints[ok]), strict=True)
    )
    nx, _, nz, *_ = GRID.shape
    xs, zs = GRID.x.values().tolist(), GRID.z.values().tolist()
    out = Expected({}, set(), set(), Counter())
    reasons: dict[tuple[int, int], Counter[int]] = defaultdict(Counter)
    for i, pose in enumerate(poses.tolist()):
        cell = (xs.index(pose[0]), zs.index(pose[2]))
        reasons[cell][int(port.reason[i])] += 1
        if cls[i] == C_LIMIT:
            out.limit.add(cell)
        compared = cls[i] in (C_COMPARABLE, C_LIMIT)
        if (cls[i] == C_UNREACHABLE and port.reason[i] != ref.reason[i]) or (
            compared and not port.reachable[i]
        ):
            out.mismatch[cell] += 1
        if i in errors:
            old = out.max_error.get(cell, [-np.inf] * len(COLUMNS))
            out.max_error[cell] = [max(m, errors[i][c]) for m, c in zip(old, COLUMNS, strict=True)]
    for cell, count in reasons.items():
        failures = {code: n for code, n in count.items() if code != 0}
        if count[0] == 0 and failures:
            top = max(failures.values())
            if min(code for code, n in failures.items() if n == top) == R_Q0:
                out.behind.add(cell)
    assert len(reasons) == nx * nz
    return out


def cells_of(mask: np.ndarray, maps: XZMaps) -> set[tuple[int, int]]:
    """(ix, iz) of the true cells of a flat per-cell mask."""
    return {(int(c) // maps.nz, int(c) % maps.nz) for c in np.flatnonzero(mask)}


def swept(spec: str) -> tuple[XZMaps, Expected]:
    config = parse_config(spec)
    _, maps = run_accuracy(GRID, config, with_maps=True, progress=False)
    assert maps is not None
    return maps, expected(config)


@pytest.mark.parametrize("spec", ["default", "atan-bits=4"])
def test_accumulated_cells_equal_the_poses(spec: str) -> None:
    maps, want = swept(spec)
    assert (maps.nx, maps.nz) == (GRID.shape[0], GRID.shape[2])
    for cell in range(maps.nx * maps.nz):
        key = (cell // maps.nz, cell % maps.nz)
        got = maps.max_error[:, cell].tolist()
        assert got == want.max_error.get(key, [-np.inf] * len(COLUMNS)), key
    assert cells_of(maps.class_counts[C_LIMIT] > 0, maps) == want.limit
    assert cells_of(maps.behind_base(), maps) == want.behind
    assert {k: int(maps.mismatches[k[0] * maps.nz + k[1]]) for k in want.mismatch} == dict(
        want.mismatch
    )
    assert int(maps.mismatches.sum()) == sum(want.mismatch.values())
    # Not vacuous: the small grid has every kind of cell.
    assert want.max_error and want.limit and want.behind
    assert bool(want.mismatch) == (spec != "default")
    assert len(COLUMNS) == len(maps.max_error) and ERRORS[COLUMNS[-1]] == "end_effector_mm"


def _rectangles(ax: Any, hatch: str, maps: XZMaps) -> set[tuple[int, int]]:
    """(ix, iz) of the cells covered by the hatched rectangles of ``ax``."""
    x0, x1, z0, z1 = maps._extent()
    width, height = (x1 - x0) / maps.nx, (z1 - z0) / maps.nz
    cells = set()
    for patch in ax.patches:
        if patch.get_hatch() != hatch:
            continue
        first = round((patch.get_x() - x0) / width)
        row = round((patch.get_y() - z0) / height)
        cells |= {(ix, row) for ix in range(first, first + round(patch.get_width() / width))}
    return cells


def test_the_figures_mark_what_the_cells_hold() -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    maps, want = swept("atan-bits=4")
    xs, zs = GRID.x.values(), GRID.z.values()
    for row, (stem, _, unit) in enumerate((*MAPPED, END_EFFECTOR)):
        fig = maps._error_figure(plt, row, stem, unit, "test")
        ax = fig.axes[0]
        assert _rectangles(ax, "////", maps) == want.limit
        assert _rectangles(ax, "\\\\", maps) == want.behind
        crosses = [line for line in ax.lines if line.get_marker() == "x"]
        assert len(crosses) == 1 and crosses[0].get_color() == "red"
        xdata, ydata = crosses[0].get_xdata().tolist(), crosses[0].get_ydata().tolist()
        marked = set(zip(xdata, ydata, strict=True))
        assert marked == {(int(xs[ix]), int(zs[iz])) for ix, iz in want.mismatch}
        image = ax.images[0].get_array()
        for (ix, iz), values in want.max_error.items():
            assert not image.mask[iz, ix] and image[iz, ix] == values[row]
        assert int(np.count_nonzero(~np.ma.getmaskarray(image))) == len(want.max_error)
        plt.close(fig)


def test_no_crosses_without_mismatches() -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    maps, _ = swept("default")
    fig = maps._error_figure(plt, 0, "q0", "deg", "")
    assert not [line for line in fig.axes[0].lines if line.get_marker() == "x"]
    plt.close(fig)


def test_maps_without_matplotlib_fail_before_the_sweep(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setitem(sys.modules, "matplotlib", None)

    def no_sweep(*args: object, **kwargs: object) -> None:
        raise AssertionError("the sweep ran")

    monkeypatch.setattr("al5d_fw.analysis.accuracy.run_accuracy", no_sweep)
    out = tmp_path / "maps"
    assert main(["--grid", "x=0:100:50,y=0,z=0:100:50,beta=0", "--maps", str(out)]) == 2
    captured = capsys.readouterr()
    assert captured.err == (
        "al5d-fw accuracy: --maps needs matplotlib: pip install 'al5d-fw[plot]'\n"
    )
    assert captured.out == "" and not out.exists()


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--out-json", "{tmp}/no/r.json"], "--out-json {tmp}/no/r.json: the directory {tmp}/no "),
        (["--out-json", "{tmp}"], "--out-json {tmp}: is a directory"),
        (["--maps", "{tmp}/file/maps"], "--maps {tmp}/file/maps: {tmp}/file is not a directory"),
        (["--maps", "{tmp}/file"], "--maps {tmp}/file: {tmp}/file is not a directory"),
    ],
)
def test_bad_output_paths_fail_before_the_sweep(
    argv: list[str],
    message: str,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    (tmp_path / "file").write_text("x", encoding="utf-8")

    def no_sweep(*args: object, **kwargs: object) -> None:
        raise AssertionError("the sweep ran")

    monkeypatch.setattr("al5d_fw.analysis.accuracy.run_accuracy", no_sweep)
    args = [a.format(tmp=tmp_path) for a in argv]
    assert main(["--grid", "x=0:100:50,y=0,z=0:100:50,beta=0", *args]) == 2
    err = capsys.readouterr().err
    assert err.startswith("al5d-fw accuracy: " + message.format(tmp=tmp_path)), err


@pytest.mark.parametrize(
    ("grid", "message"),
    [
        (
            "x=-32768:32767:1,y=0,z=-32768:32767:1,beta=0",
            "has 4294967296 poses; accuracy takes at most 20000000",
        ),
        (
            "x=-1000:1000:1,y=0,z=-500:500:1,beta=0",
            "--maps: 2001 x values times 1001 z values are 2003001 cells, more than the "
            f"{MAX_MAP_CELLS} a map takes",
        ),
        (
            ",".join(f"{axis}=-32768:32767:1" for axis in ("x", "y", "z", "alpha", "beta")),
            "poses, more than the 1000000000000 a grid may hold",
        ),
    ],
)
def test_oversized_sweeps_are_refused_up_front(
    grid: str, message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Before: numpy MemoryError tracebacks (160 GiB of map accumulators)."""
    assert main(["--grid", grid, "--maps", str(tmp_path / "m"), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("al5d-fw accuracy: ") and message in err and "Traceback" not in err
    assert not (tmp_path / "m").exists()


def test_memory_errors_are_reported(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    def exhausted(*args: object, **kwargs: object) -> None:
        raise MemoryError

    monkeypatch.setattr("al5d_fw.analysis.accuracy.run_accuracy", exhausted)
    assert main(["--grid", "x=0,y=0,z=0"]) == 2
    assert capsys.readouterr().err == (
        "al5d-fw accuracy: out of memory: use a smaller --grid or --random\n"
    )
