"""Pose sources for workspace sweeps: Cartesian grids and seeded joint-space samples.

A source hands out (n, 6) int32 XYZABG poses (int16 mm and degrees, the wire's values) by
flat index, so a sweep runs chunk by chunk in flat memory, one task per chunk
(:func:`chunk_tasks`, run by al5d_fw.parallel in this process or in workers), and gives
the same poses in the same order on every run.

Grid spec (``--grid``): comma-separated ``AXIS=START:STOP:STEP`` (STOP included when the
steps land on it) or ``AXIS=VALUE``, axes ``x``, ``y``, ``z`` (mm), ``alpha``, ``beta``
(degrees), ``grip`` (mm); axes not named keep their :data:`DEFAULT_GRID` range. The flat
order is row-major over x, y, z, alpha, beta, grip (grip fastest). A grid holds at most
:data:`MAX_GRID_POSES` poses (the commands that keep per-pose data have lower limits).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from functools import lru_cache
from typing import Any, Protocol, TypeVar

import numpy as np
import numpy.typing as npt

from al5d_fw.analysis.reference import JOINT_RANGES_DEG, forward_np
from al5d_fw.errors import Al5dError
from al5d_fw.parallel.task import Task

R = TypeVar("R")

Int32Array = npt.NDArray[np.int32]

AXES = ("x", "y", "z", "alpha", "beta", "grip")
"""Grid axes, in the XYZABG order of the poses."""
CHUNK = 1 << 17
"""Poses per sweep chunk (about 3 MB of poses; the temporaries stay in tens of MB)."""
INT16 = (-32768, 32767)
MAX_GRID_POSES = 10**12
"""Largest grid of any sweep: flat indices stay far inside int64, and at a few million
poses per second a larger sweep would run for days."""


class GridError(Al5dError, ValueError):
    """A grid spec that cannot be used; the message says which item and why."""


@dataclass(frozen=True, slots=True)
class Axis:
    """Values start, start + step, ... up to stop (inclusive), all int16."""

    start: int
    stop: int
    step: int = 1

    def values(self) -> Int32Array:
        """The axis values in increasing order."""
        return np.arange(self.start, self.stop + 1, self.step, dtype=np.int32)

    def spec(self) -> str:
        """``START:STOP:STEP``, or ``VALUE`` for a single value."""
        return (
            str(self.start) if self.start == self.stop else f"{self.start}:{self.stop}:{self.step}"
        )


@dataclass(frozen=True, slots=True)
class Grid:
    """A Cartesian grid of poses: one :class:`Axis` per XYZABG field."""

    x: Axis
    y: Axis
    z: Axis
    alpha: Axis
    beta: Axis
    grip: Axis

    @property
    def axes(self) -> tuple[Axis, ...]:
        """The six axes in XYZABG order."""
        return (self.x, self.y, self.z, self.alpha, self.beta, self.grip)

    @property
    def shape(self) -> tuple[int, ...]:
        """Values per axis."""
        return tuple(len(axis.values()) for axis in self.axes)

    @property
    def size(self) -> int:
        """Number of poses (an exact Python int, however large)."""
        return math.prod(self.shape)

    def spec(self) -> str:
        """The grid spec string of this grid (parse_grid gives it back)."""
        return ",".join(f"{name}={axis.spec()}" for name, axis in zip(AXES, self.axes, strict=True))

    def describe(self) -> str:
        """For reports: the spec."""
        return f"grid {self.spec()}"

    def index(self, flat: npt.NDArray[np.int64]) -> tuple[npt.NDArray[np.intp], ...]:
        """Per-axis indices of flat pose indices."""
        return np.unravel_index(flat, self.shape)

    def poses(self, start: int, stop: int) -> Int32Array:
        """The poses with flat indices start..stop - 1, (n, 6) int32."""
        idx = self.index(np.arange(start, stop, dtype=np.int64))
        out = np.empty((stop - start, 6), dtype=np.int32)
        for k, axis in enumerate(self.axes):
            out[:, k] = axis.values()[idx[k]]
        return out


DEFAULT_GRID = Grid(
    x=Axis(-450, 450, 10),
    y=Axis(-450, 450, 10),
    z=Axis(-360, 500, 20),
    alpha=Axis(0, 0),
    beta=Axis(-90, 90, 15),
    grip=Axis(22, 22),
)
"""The default workspace sweep: 91 x 91 x 44 x 13 = 4 736 732 poses, alpha 0, grip 22 mm."""


def _axis(name: str, text: str) -> Axis:
    parts = text.split(":")
    try:
        numbers = [int(part) for part in parts]
    except ValueError:
        raise GridError(f"{name}={text!r}: expected VALUE or START:STOP:STEP integers") from None
    if len(numbers) == 1:
        numbers = [numbers[0], numbers[0], 1]
    if len(numbers) != 3:
        raise GridError(f"{name}={text!r}: expected VALUE or START:STOP:STEP")
    start, stop, step = numbers
    if step <= 0:
        raise GridError(f"{name}={text!r}: the step must be positive")
    if stop < start:
        raise GridError(f"{name}={text!r}: STOP is below START")
    if not (INT16[0] <= start and stop <= INT16[1]):
        raise GridError(f"{name}={text!r}: values must fit int16 (-32768..32767)")
    return Axis(start, stop, step)


def parse_grid(spec: str, base: Grid = DEFAULT_GRID) -> Grid:
    """A grid from a spec (module docstring); axes not named keep ``base``'s."""
    changes: dict[str, Axis] = {}
    for raw in spec.split(","):
        item = raw.strip()
        if not item:
            continue
        name, eq, text = item.partition("=")
        name = name.strip()
        if not eq or name not in AXES:
            raise GridError(
                f"{item!r}: expected AXIS=START:STOP:STEP with AXIS one of {', '.join(AXES)}"
            )
        if name in changes:
            raise GridError(f"axis {name!r} is given twice")
        changes[name] = _axis(name, text.strip())
    grid = replace(base, **changes)
    if grid.size > MAX_GRID_POSES:
        raise GridError(
            f"{grid.spec()}: {grid.size} poses, more than the {MAX_GRID_POSES} a grid may hold"
        )
    return grid


class PoseSource(Protocol):
    """Where a sweep's poses come from."""

    @property
    def size(self) -> int: ...

    def poses(self, start: int, stop: int) -> Int32Array: ...

    def describe(self) -> str: ...


@dataclass(frozen=True)
class JointSample:
    """``count`` poses near the forward image of joint angles drawn uniformly in their
    ranges (q0..q3; alpha 0, grip 22 mm): x, y, z, beta the float64 forward kinematics
    rounded to integers. numpy's PCG64 seeded with ``seed``: the same poses every run."""

    count: int
    seed: int = 1756

    @property
    def size(self) -> int:
        """Number of poses."""
        return self.count

    def describe(self) -> str:
        """For reports."""
        return f"{self.count} joint-space samples, seed {self.seed}"

    def poses(self, start: int, stop: int) -> Int32Array:
        """Poses start..stop - 1 of the sample (each chunk drawn from its own seeded stream)."""
        out = np.empty((stop - start, 6), dtype=np.int32)
        for first in range(start - start % CHUNK, stop, CHUNK):
            block = self._block(first // CHUNK)
            lo, hi = max(start, first), min(stop, first + CHUNK)
            out[lo - start : hi - start] = block[lo - first : hi - first]
        return out

    def _block(self, number: int) -> Int32Array:
        return _joint_block(self.seed, min(CHUNK, self.count - number * CHUNK), number)


@lru_cache(maxsize=4)
def _joint_block(seed: int, n: int, number: int) -> Int32Array:
    """Block ``number`` (CHUNK poses, n in the last) of a joint sample: its own PCG64 stream
    seeded with (seed, number). Cached: a report looks up single poses."""
    rng = np.random.default_rng([seed, number])
    q = np.zeros((n, 6))
    for k, (low, high) in enumerate(JOINT_RANGES_DEG[:4]):
        q[:, k] = rng.uniform(low, high, n)
    q[:, 5] = 22.0
    pose = forward_np(q)
    pose[:, 3] = 0.0
    block = np.rint(pose).astype(np.int32)
    block.setflags(write=False)
    return block


def source_from_options(grid: str | None, random: int, seed: int) -> PoseSource:
    """The pose source of the ``--grid`` / ``--random N --seed S`` options (GridError if bad)."""
    if random < 0:
        raise GridError(f"--random {random}: the sample size must be positive")
    if random and grid:
        raise GridError("--grid and --random exclude each other")
    return JointSample(random, seed) if random else parse_grid(grid or "")


def chunk_tasks(
    source: PoseSource, fn: Callable[..., R], args: tuple[Any, ...], chunk: int = CHUNK
) -> list[Task[R]]:
    """One task per chunk of ``source``: ``fn(*args, source, start, stop)``, named by its
    place (``chunk 3 of 37 (poses 262144..393215)``), sized in poses."""
    bounds = [(start, min(start + chunk, source.size)) for start in range(0, source.size, chunk)]
    return [
        Task(
            f"chunk {number} of {len(bounds)} (poses {start}..{stop - 1})",
            fn,
            (*args, source, start, stop),
            stop - start,
        )
        for number, (start, stop) in enumerate(bounds, 1)
    ]
