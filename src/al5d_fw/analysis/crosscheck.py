"""Check C sources against the Python port: ``al5d-fw crosscheck FILE.c ... [--cc CC]``.

For developers who hold C sources of the firmware's routines: the given files are compiled
with the system C compiler into a shared library, with the documented header
``crosscheck.h`` (package data of al5d_fw.user_c, whose compile rules these are;
docs/crosscheck.md) forced in, so a function with another signature fails to compile. The
functions of the header found in the library are called through ctypes, in C loops
(``crosscheck_driver.c``, a second library that receives them as function pointers), and
compared with the port bit for bit:

- the four sines and cosines: every int16 input (65 536 each);
- the two atan2Lookup variants: a dense square around 0, the axes and diagonals, and
  seeded draws over the whole domain |x|, |y| < 2^19;
- arm_sqrt_f32: seeded draws over all float32 bit patterns and the special values
  (status and output bits);
- the PWM match value: every int16 value of each of the six joints;
- the inverse kinematics: a workspace grid (``--grid``), the z axis with several previous
  q0, and seeded int16 poses, under each fixmath profile (``--fixmath-profile`` for one);
- the forward kinematics: a grid and seeded draws of joint vectors inside the ranges.

The user's library is loaded and called only in a child process
(:mod:`al5d_fw.user_c.worker`, ``python -m`` of its own): a check whose C
code crashes (e.g. SIGSEGV) or runs longer than ``--timeout`` seconds in total is reported
as ``<function>: crashed (SIGSEGV)`` or ``<function>: timed out after N s``, and the next
check gets a new child. The kinematics grid is sent in chunks (flat memory) and may hold at
most :data:`MAX_CROSSCHECK_POSES` poses.

Reported per function: inputs checked, mismatches, the first :data:`EXAMPLES` mismatching
inputs (in the order above) with both outputs; functions of the header that the files do
not define are listed as missing. Exit status 0 when every selected function is present and
matches, 1 on any mismatch, crash, timeout or missing function, 2 when the sources do not
compile or load, or on bad arguments.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np
import numpy.typing as npt

from al5d_fw.analysis.kinematic_np import REASON_TEXT, VectorKinematics
from al5d_fw.analysis.sweep import CHUNK, Axis, Grid, parse_grid
from al5d_fw.errors import Al5dError
from al5d_fw.firmware.common import JOINT_RANGES_CD
from al5d_fw.firmware.fixed_point import DEFAULT_CONFIG, KinematicsConfig, parse_profile
from al5d_fw.fixmath import (
    ATAN_PROFILES,
    SINE_PROFILES,
    AtanProfile,
    SineProfile,
    atan2_lookup,
    cos_q15,
    sin_q15,
    sqrt_f32,
)
from al5d_fw.fixmath.atan2 import SAFE_LIMIT
from al5d_fw.user_c.build import Library, compile_sources
from al5d_fw.user_c.child import STARTUP_TIMEOUT_S, ChildProcess
from al5d_fw.user_c.names import ATAN_CODES, SINE_CODES
from al5d_fw.user_c.runtime import UserCodeError

DEFAULT_TIMEOUT_S = 60.0
"""Seconds the user's C code of one check may run in total (``--timeout``); the default
inputs take well under one second of it."""
EXAMPLES = 5
"""Mismatching inputs listed per check."""
MAX_CROSSCHECK_POSES = 20_000_000
"""Largest ``--grid`` of the inverse kinematics check (60 times the default; each of the
four profiles then takes tens of seconds of C and of port time)."""

DEFAULT_GRID = Grid(
    x=Axis(-450, 450, 25),
    y=Axis(-450, 450, 25),
    z=Axis(-360, 500, 25),
    alpha=Axis(0, 0),
    beta=Axis(-90, 90, 30),
    grip=Axis(22, 22),
)
"""The default kinematics grid: 37 x 37 x 35 x 7 = 335 405 poses."""
SEED = 2014
"""Seed of every random draw (numpy PCG64): the same inputs on every run."""
RANDOM_INPUTS = 200_000
"""Seeded draws per random part of a check."""

I16 = npt.NDArray[np.int16]
I32 = npt.NDArray[np.int32]


class CheckFailedError(Al5dError, RuntimeError):
    """The user's code crashed or ran out of time; the message says which (``crashed
    (SIGSEGV)``, ``timed out after 60 s``)."""


class InitFailedError(CheckFailedError):
    """The user's twin_init() crashed or ran out of time."""


@dataclass(frozen=True)
class Outcome:
    """One function (or function and profile): inputs checked, mismatches, the first
    EXAMPLES of them; or the ``failure`` (crash, timeout) that ended the check."""

    name: str
    inputs: int
    mismatches: int
    examples: tuple[str, ...] = ()
    failure: str | None = None

    @property
    def first(self) -> str | None:
        """The first mismatching input with both outputs, None if there is none."""
        return self.examples[0] if self.examples else None

    @property
    def ok(self) -> bool:
        """True when the check ran to the end and nothing mismatched."""
        return self.failure is None and self.mismatches == 0


@dataclass(frozen=True)
class Report:
    """Outcomes of the present functions and the names of the missing ones."""

    outcomes: tuple[Outcome, ...]
    missing: tuple[str, ...]

    @property
    def ok(self) -> bool:
        """True when every selected function is present and matches."""
        return not self.missing and all(o.ok for o in self.outcomes)

    def format(self) -> str:
        """The table printed by ``al5d-fw crosscheck``: one row per check, further
        mismatching inputs on the lines below it, a failed check as ``<name>: <failure>``."""
        width = max([len(o.name) for o in self.outcomes] + [8])
        indent = " " * (width + 25)
        lines = [f"{'function':<{width}}  {'inputs':>9}  {'mismatches':>10}  first mismatches"]
        for o in self.outcomes:
            if o.failure is not None:
                lines.append(f"{o.name}: {o.failure}")
                continue
            lines.append(f"{o.name:<{width}}  {o.inputs:>9}  {o.mismatches:>10}  {o.first or '-'}")
            lines += [indent + example for example in o.examples[1:]]
        if self.missing:
            lines.append(f"missing (not defined by the files): {', '.join(self.missing)}")
        if self.ok:
            lines.append(f"all {len(self.outcomes)} checks passed")
        else:
            lines.append("FAILED: " + self._failures())
        return "\n".join(lines) + "\n"

    def _failures(self) -> str:
        mismatching = sum(o.failure is None and o.mismatches > 0 for o in self.outcomes)
        broken = sum(o.failure is not None for o in self.outcomes)
        return (
            f"{mismatching} checks mismatch, {broken} crashed or timed out, "
            f"{len(self.missing)} functions missing"
        )


# ---------------------------------------------------------------- the child process


class Worker:
    """The child process that loads the user's library and runs the C loops
    (:class:`~al5d_fw.user_c.child.ChildProcess`); after a crash or a timeout the next
    :meth:`begin` starts a new one. A context manager: leaving it ends the child.

    Each check calls :meth:`begin` (a fresh budget of ``timeout`` seconds), then the loops
    (:meth:`trig` ... :meth:`pwm`, the worker's Driver methods), which raise CheckFailedError
    when the child dies or the budget runs out.
    """

    def __init__(self, library: Library, timeout: float = DEFAULT_TIMEOUT_S):
        self.library = library
        self.timeout = timeout
        self.present: frozenset[str] = frozenset()
        self._child: ChildProcess | None = None
        self._budget = timeout

    def __enter__(self) -> Worker:
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        value: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def has(self, name: str) -> bool:
        """True when the user's library defines ``name`` (after :meth:`begin`)."""
        return name in self.present

    def begin(self) -> None:
        """Start a check: a new budget, and a child if there is none (BuildError if a
        library does not load, InitFailedError if twin_init crashes or times out)."""
        self._budget = self.timeout
        if self._child is not None and self._child.running:
            return
        child = ChildProcess(self.library, DEFAULT_CONFIG)
        try:
            self.present = child.start(max(self.timeout, STARTUP_TIMEOUT_S))
        except UserCodeError as error:
            raise CheckFailedError(self._failure(error)) from None
        self._child = child
        if self.has("twin_init"):
            try:
                self._call("init")
            except CheckFailedError as error:
                raise InitFailedError(str(error)) from None
            self._budget = self.timeout

    def _failure(self, error: UserCodeError) -> str:
        if error.kind == "timeout":
            return f"timed out after {self.timeout:g} s"
        return error.problem

    def _call(self, method: str, *args: Any) -> Any:
        """One request within the remaining budget; CheckFailedError if the C fails."""
        if self._child is None:
            raise CheckFailedError("the child process is gone")
        started = time.monotonic()
        try:
            value = self._child.call(method, *args, timeout=max(self._budget, 0.0))
        except UserCodeError as error:
            raise CheckFailedError(self._failure(error)) from None
        self._budget -= time.monotonic() - started
        return value

    def close(self) -> None:
        """End the child."""
        if self._child is not None:
            self._child.close()
        self._child = None

    def trig(self, name: str, x: I16) -> I16:
        """The sine or cosine ``name`` on int16 angles."""
        out: I16 = self._call("trig", name, x)
        return out

    def atan2(self, name: str, x: I32, y: I32) -> npt.NDArray[np.uint16]:
        """The atan2Lookup variant ``name`` on (x, y) pairs."""
        out: npt.NDArray[np.uint16] = self._call("atan2", name, x, y)
        return out

    def sqrt(self, v: npt.NDArray[np.float32]) -> tuple[I32, npt.NDArray[np.float32]]:
        """twin_sqrt_f32 on float32 inputs: (status, output)."""
        out: tuple[I32, npt.NDArray[np.float32]] = self._call("sqrt", v)
        return out

    def inverse(self, poses: I32, prev: I32, sine: int, atan: int) -> tuple[I32, I32]:
        """twin_kin_inverse on (n, 6) poses and their previous q0: (status, q)."""
        out: tuple[I32, I32] = self._call("inverse", poses, prev, sine, atan)
        return out

    def forward(self, q: I32, sine: int) -> I32:
        """twin_kin_forward on (n, 6) joint vectors."""
        out: I32 = self._call("forward", q, sine)
        return out

    def pwm(self, joint: int, values: I32) -> I32:
        """twin_pwm_match of ``joint`` on its values."""
        out: I32 = self._call("pwm", joint, values)
        return out


# ---------------------------------------------------------------- inputs


def _rng(part: int) -> np.random.Generator:
    return np.random.default_rng([SEED, part])


def atan2_inputs() -> tuple[I32, I32]:
    """(x, y) for atan2Lookup: the square -300..300, axes and diagonals to 2^19 - 1, and
    seeded draws over the domain and over small magnitudes."""
    side = np.arange(-300, 301, dtype=np.int32)
    gx, gy = (a.ravel() for a in np.meshgrid(side, side, indexing="ij"))
    edge = np.array([1, 2, 1000, 4095, 4096, 65535, SAFE_LIMIT - 1], dtype=np.int32)
    signed = np.concatenate((edge, -edge))
    zeros = np.zeros_like(signed)
    ax = np.concatenate((signed, zeros, signed, signed))
    ay = np.concatenate((zeros, signed, signed, -signed))
    rng = _rng(1)
    big = rng.integers(-(SAFE_LIMIT - 1), SAFE_LIMIT, (2, RANDOM_INPUTS), dtype=np.int32)
    small = rng.integers(-4096, 4097, (2, RANDOM_INPUTS), dtype=np.int32)
    return np.concatenate((gx, ax, big[0], small[0])), np.concatenate((gy, ay, big[1], small[1]))


def sqrt_inputs() -> npt.NDArray[np.float32]:
    """Float32 inputs: special values, then seeded draws over every bit pattern."""
    special = np.array(
        [
            0.0,
            -0.0,
            1.0,
            -1.0,
            2.0,
            0.25,
            1e-45,
            1.17549435e-38,
            3.4028235e38,
            np.inf,
            -np.inf,
            np.nan,
        ],
        dtype=np.float32,
    )
    bits = _rng(2).integers(0, 1 << 32, RANDOM_INPUTS * 5, dtype=np.uint64).astype(np.uint32)
    return np.concatenate((special, bits.view(np.float32)))


def inverse_blocks(grid: Grid, chunk: int = CHUNK) -> Iterator[tuple[I32, I32]]:
    """(poses, previous q0) in blocks: the grid in chunks of ``chunk`` poses (previous
    q0 = 0), the z axis under five previous q0, and seeded int16 poses (alpha, grip and
    previous q0 drawn as well). The grid is never built whole."""
    for start in range(0, grid.size, chunk):
        stop = min(start + chunk, grid.size)
        yield grid.poses(start, stop), np.zeros(stop - start, dtype=np.int32)
    yield _z_axis_block()
    yield _random_pose_block()


def _z_axis_block() -> tuple[I32, I32]:
    poses, prev = [], []
    z = np.arange(-360, 501, 10, dtype=np.int32)
    for q0 in (-9000, -1234, 0, 4500, 9000):
        for beta in (-90, 0, 45, 90, 120):
            axis = np.zeros((len(z), 6), dtype=np.int32)
            axis[:, 2], axis[:, 4], axis[:, 5] = z, beta, 22
            poses.append(axis)
            prev.append(np.full(len(z), q0, dtype=np.int32))
    return np.concatenate(poses), np.concatenate(prev)


def _random_pose_block() -> tuple[I32, I32]:
    rng = _rng(3)
    wide = rng.integers(-32768, 32768, (RANDOM_INPUTS, 6), dtype=np.int32)
    box = rng.integers(-600, 601, (RANDOM_INPUTS, 6), dtype=np.int32)
    box[:, 3] = rng.integers(-100, 101, RANDOM_INPUTS)
    box[:, 4] = rng.integers(-180, 181, RANDOM_INPUTS)
    box[:, 5] = rng.integers(0, 45, RANDOM_INPUTS)
    prev = rng.integers(-9000, 9001, (2, RANDOM_INPUTS), dtype=np.int32).ravel()
    return np.concatenate((wide, box)), prev


def forward_inputs() -> I32:
    """Joint vectors inside the ranges: a grid (every 6 degrees, q3 every 9) and draws."""
    axes = [np.arange(low, high + 1, 600) for low, high in JOINT_RANGES_CD[:3]]
    axes.append(np.arange(-9000, 9001, 900))
    mesh = [a.ravel() for a in np.meshgrid(*axes, indexing="ij")]
    grid = np.zeros((mesh[0].size, 6), dtype=np.int32)
    for k in range(4):
        grid[:, k] = mesh[k]
    grid[:, 5] = 22
    rng = _rng(4)
    drawn = np.zeros((RANDOM_INPUTS, 6), dtype=np.int32)
    for k, (low, high) in enumerate(JOINT_RANGES_CD):
        drawn[:, k] = rng.integers(low, high + 1, RANDOM_INPUTS)
    drawn[:, 5] = rng.integers(7, 38, RANDOM_INPUTS)
    return np.ascontiguousarray(np.concatenate((grid, drawn)))


# ---------------------------------------------------------------- comparisons


@dataclass
class _Tally:
    """Counts of one check, folded in block by block: inputs, mismatches, the first
    EXAMPLES mismatching inputs described."""

    name: str
    inputs: int = 0
    mismatches: int = 0
    examples: list[str] = field(default_factory=list)

    def add(
        self, c_out: npt.NDArray[Any], port_out: npt.NDArray[Any], describe: Callable[[int], str]
    ) -> None:
        """Compare (n, k) or (n,) arrays row by row; ``describe(i)`` for a mismatch at row i."""
        bad = np.flatnonzero((c_out != port_out).reshape(len(c_out), -1).any(axis=1))
        self.inputs += len(c_out)
        self.mismatches += int(bad.size)
        room = max(EXAMPLES - len(self.examples), 0)
        self.examples += [describe(int(i)) for i in bad[:room]]

    def outcome(self) -> Outcome:
        """The Outcome of the check so far."""
        return Outcome(self.name, self.inputs, self.mismatches, tuple(self.examples))


def _check_trig(drv: Worker, name: str) -> Outcome:
    _, kind, _, flavour = name.split("_")
    profile: SineProfile = "cmsis-cubic" if flavour == "cubic" else "cmsis-linear"
    x = np.arange(-32768, 32768, dtype=np.int16)
    c_out = drv.trig(name, x)
    port = (sin_q15 if kind == "sin" else cos_q15)(x, profile)
    tally = _Tally(name)
    tally.add(c_out, port, lambda i: f"x={int(x[i])}: C {int(c_out[i])}, port {int(port[i])}")
    return tally.outcome()


def _check_atan2(drv: Worker, name: str) -> Outcome:
    profile: AtanProfile = "nolerp" if name.endswith("nolerp") else "lerp"
    x, y = atan2_inputs()
    c_out = drv.atan2(name, x, y)
    port = atan2_lookup(x, y, profile)
    tally = _Tally(name)
    tally.add(
        c_out,
        port,
        lambda i: f"x={int(x[i])}, y={int(y[i])}: C {int(c_out[i])}, port {int(port[i])}",
    )
    return tally.outcome()


def _check_sqrt(drv: Worker, name: str) -> Outcome:
    v = sqrt_inputs()
    c_status, c_out = drv.sqrt(v)
    p_status, p_out = sqrt_f32(v)
    c_rows = np.stack([c_status, c_out.view(np.int32)], axis=1)
    p_rows = np.stack([p_status, p_out.view(np.int32)], axis=1)

    def describe(i: int) -> str:
        return (
            f"in={v[i]!r} (0x{v[i : i + 1].view(np.uint32)[0]:08x}): C ({int(c_status[i])}, "
            f"{c_out[i]!r}), port ({int(p_status[i])}, {p_out[i]!r})"
        )

    tally = _Tally(name)
    tally.add(c_rows, p_rows, describe)
    return tally.outcome()


def _check_pwm(drv: Worker, name: str) -> Outcome:
    vk = VectorKinematics()
    values = np.arange(-32768, 32768, dtype=np.int32)
    tally = _Tally(name)
    for joint in range(6):
        c_out = drv.pwm(joint, values)
        port = vk.match_values(joint, values)

        def describe(i: int, joint: int = joint, c_out: I32 = c_out, port: I32 = port) -> str:
            return f"joint={joint}, value={int(values[i])}: C {int(c_out[i])}, port {int(port[i])}"

        tally.add(c_out, port, describe)
    return tally.outcome()


def _inverse_side(row: I32) -> str:
    """One side's answer to an inverse kinematics input: the joints or the status."""
    code = int(row[0])
    if code == 0:
        return f"q={tuple(int(v) for v in row[1:])}"
    text = REASON_TEXT[code] if 0 < code < len(REASON_TEXT) else "unknown status"
    return f"status {code} ({text})"


def _inverse_outcome(drv: Worker, grid: Grid, sine: SineProfile, atan: AtanProfile) -> Outcome:
    vk = VectorKinematics(KinematicsConfig(sine, atan))
    tally = _Tally(f"twin_kin_inverse {sine}/{atan}")
    for poses, prev in inverse_blocks(grid):
        status, q = drv.inverse(poses, prev, SINE_CODES[sine], ATAN_CODES[atan])
        port = vk.inverse(poses, prev)
        c_q = np.where((status == 0)[:, None], q, 0)
        c_rows = np.concatenate((status[:, None], c_q), axis=1)
        p_rows = np.concatenate((port.reason[:, None].astype(np.int32), port.q), axis=1)

        def describe(
            i: int, poses: I32 = poses, prev: I32 = prev, c_rows: I32 = c_rows, p_rows: I32 = p_rows
        ) -> str:
            pose = tuple(int(v) for v in poses[i])
            return (
                f"pose={pose}, prev_q0={int(prev[i])}: "
                f"C {_inverse_side(c_rows[i])}, port {_inverse_side(p_rows[i])}"
            )

        tally.add(c_rows, p_rows, describe)
    return tally.outcome()


def _forward_outcome(drv: Worker, sine: SineProfile) -> Outcome:
    q = forward_inputs()
    c_out = drv.forward(q, SINE_CODES[sine])
    port = VectorKinematics(KinematicsConfig(sine)).forward(q)

    def describe(i: int) -> str:
        return (
            f"q={tuple(int(v) for v in q[i])}: C {tuple(int(v) for v in c_out[i])}, "
            f"port {tuple(int(v) for v in port[i])}"
        )

    tally = _Tally(f"twin_kin_forward {sine}")
    tally.add(c_out, port, describe)
    return tally.outcome()


SIMPLE_CHECKS: dict[str, Callable[[Worker, str], Outcome]] = {
    "twin_sin_q15_cubic": _check_trig,
    "twin_cos_q15_cubic": _check_trig,
    "twin_sin_q15_linear": _check_trig,
    "twin_cos_q15_linear": _check_trig,
    "twin_atan2_lookup": _check_atan2,
    "twin_atan2_lookup_nolerp": _check_atan2,
    "twin_sqrt_f32": _check_sqrt,
    "twin_pwm_match": _check_pwm,
}
FUNCTIONS = (*SIMPLE_CHECKS, "twin_kin_inverse", "twin_kin_forward")
"""The header's functions that are checked, in report order (twin_init is optional)."""


def _simple_check(drv: Worker, check: Callable[[Worker, str], Outcome], name: str) -> Outcome:
    return check(drv, name)


def _checks(
    name: str, profiles: Sequence[tuple[SineProfile, AtanProfile]], grid: Grid
) -> list[tuple[str, Callable[[Worker], Outcome]]]:
    """The checks of one function: (outcome name, check), one per profile for the kinematics."""
    if name in SIMPLE_CHECKS:
        return [(name, partial(_simple_check, check=SIMPLE_CHECKS[name], name=name))]
    if name == "twin_kin_inverse":
        return [
            (f"{name} {s}/{a}", partial(_inverse_outcome, grid=grid, sine=s, atan=a))
            for s, a in profiles
        ]
    sines = dict.fromkeys(s for s, _ in profiles)
    return [(f"{name} {s}", partial(_forward_outcome, sine=s)) for s in sines]


def _run_check(drv: Worker, name: str, check: Callable[[Worker], Outcome]) -> Outcome:
    """One check under a fresh time budget; a crash or timeout becomes its failure."""
    try:
        drv.begin()
        return check(drv)
    except InitFailedError as failure:  # in a new child, after a crash or timeout
        return Outcome(name, 0, 0, failure=f"{failure} in twin_init")
    except CheckFailedError as failure:
        return Outcome(name, 0, 0, failure=str(failure))


def check_grid(grid: Grid) -> None:
    """ValueError if ``grid`` has more than MAX_CROSSCHECK_POSES poses."""
    if grid.size > MAX_CROSSCHECK_POSES:
        raise ValueError(
            f"--grid {grid.spec()} has {grid.size} poses; crosscheck takes at most "
            f"{MAX_CROSSCHECK_POSES} (docs/crosscheck.md)"
        )


def crosscheck(
    drv: Worker,
    functions: Sequence[str] = FUNCTIONS,
    profiles: Sequence[tuple[SineProfile, AtanProfile]] | None = None,
    grid: Grid = DEFAULT_GRID,
) -> Report:
    """Check the selected ``functions`` of the worker's library; the kinematics under every
    (sine, atan) of ``profiles`` (default all four). CrosscheckError if it does not load,
    ValueError if the grid is too large."""
    check_grid(grid)
    if profiles is None:
        profiles = [(s, a) for s in SINE_PROFILES for a in ATAN_PROFILES]
    try:
        drv.begin()
    except CheckFailedError as failure:
        return Report((Outcome("twin_init", 0, 0, failure=str(failure)),), ())
    missing = tuple(name for name in functions if not drv.has(name))
    outcomes = [
        _run_check(drv, label, check)
        for name in functions
        if name not in missing
        for label, check in _checks(name, profiles, grid)
    ]
    return Report(tuple(outcomes), missing)


def check_sources(
    sources: Sequence[Path],
    cc: str | None = None,
    cflags: str = "",
    functions: Sequence[str] = FUNCTIONS,
    profiles: Sequence[tuple[SineProfile, AtanProfile]] | None = None,
    grid: Grid = DEFAULT_GRID,
    timeout: float = DEFAULT_TIMEOUT_S,
) -> Report:
    """Compile ``sources`` and check them in a child process, each check's C code within
    ``timeout`` seconds; BuildError if they cannot be built or loaded."""
    check_grid(grid)
    with tempfile.TemporaryDirectory(prefix="al5d-crosscheck-") as tmp:
        user_lib, driver_lib = compile_sources(sources, Path(tmp), cc, cflags)
        with Worker(Library(user_lib, driver_lib), timeout) as drv:
            return crosscheck(drv, functions, profiles, grid)


def _selected(text: str | None) -> tuple[str, ...]:
    if not text:
        return FUNCTIONS
    names = tuple(dict.fromkeys(n.strip() for n in text.split(",") if n.strip()))
    unknown = [n for n in names if n not in FUNCTIONS]
    if unknown or not names:
        raise ValueError(
            f"--functions: unknown {', '.join(unknown) or '(none given)'}; "
            f"the header has {', '.join(FUNCTIONS)}"
        )
    return names


def _timeout(seconds: float) -> float:
    if not 0 < seconds < float("inf"):
        raise ValueError(f"--timeout {seconds:g}: must be a positive number of seconds")
    return seconds


def run(args: argparse.Namespace) -> int:
    """``al5d-fw crosscheck`` (options: al5d_fw.analysis.options)."""
    try:
        functions = _selected(args.functions)
        profiles = [parse_profile(args.fixmath_profile)] if args.fixmath_profile else None
        grid = parse_grid(args.grid or "", DEFAULT_GRID)
        timeout = _timeout(args.timeout)
        report = check_sources(
            args.sources, args.cc, args.cflags, functions, profiles, grid, timeout
        )
    except ValueError as error:  # BuildError, ConfigError, bad arguments
        print(f"al5d-fw crosscheck: {error}", file=sys.stderr)
        return 2
    except MemoryError:
        print("al5d-fw crosscheck: out of memory: use a smaller --grid", file=sys.stderr)
        return 2
    sys.stdout.write(report.format())
    return 0 if report.ok else 1
