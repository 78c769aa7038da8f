"""PNG error maps of an accuracy sweep over the x-z plane (``al5d-fw accuracy --maps DIR``).

One cell per (x, z) grid point; each cell aggregates every y, alpha, beta and grip value of
the grid at that (x, z). Files written (matplotlib, Agg backend, imported only here):

- ``q0.png`` .. ``q3.png``, ``end_effector.png``: the largest error of the comparable poses
  in each cell (degrees; mm), colour scale from 0. Cells without comparable poses are grey;
  cells holding closed-form-limit poses (the firmware's closed form, like the float64
  one, misses the target there: obtuse delta, wrist behind the shoulder) are hatched ``//``;
  cells of targets behind the base (no reachable pose, most poses fail the q0 range
  check) are hatched ``\\``; cells with a port/reference mismatch carry a red cross.
- ``classes.png``: per cell, the best class present (comparable, closed-form limit, near a
  joint limit, near the reach limit, unreachable), behind-the-base cells hatched.

The images depend only on the sweep (no dates or random state), so reruns give the same
pixels with the same matplotlib, an optional dependency (``pip install 'al5d-fw[plot]'``;
:func:`require_matplotlib`). A map has at most :data:`MAX_MAP_CELLS` cells (its
accumulators take about 170 bytes per cell).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from al5d_fw.analysis.classes import (
    C_COMPARABLE,
    C_LIMIT,
    C_NEAR_JOINT,
    C_NEAR_REACH,
    C_UNREACHABLE,
    CLASSES,
)
from al5d_fw.analysis.kinematic_np import R_Q0, REASON_TEXT
from al5d_fw.analysis.sweep import Grid
from al5d_fw.errors import Al5dError
from al5d_fw.output_file import OutputFile

MAPPED = (("q0", 0, "deg"), ("q1", 1, "deg"), ("q2", 2, "deg"), ("q3", 3, "deg"))
END_EFFECTOR = ("end_effector", 8, "mm")
"""(file stem, column of the accuracy ERRORS, unit) of each error map."""
N_CLASSES = len(CLASSES)
CLASS_COLOURS = ("#2a9d8f", "#e9c46a", "#f4a261", "#e76f51", "#d9d9d9")
"""Colours of the classes in classes.png, in CLASSES order."""
LIMIT_LABEL = "closed form misses the target (obtuse delta, wrist behind shoulder)"
BEHIND_LABEL = "target behind the base (q0 out of range)"
MAX_MAP_CELLS = 1_000_000
"""Largest number of (x, z) cells of the maps (x values times z values of the grid):
about 170 MB of accumulators, more cells than an 800 x 600 pixel image shows."""
MATPLOTLIB_MISSING = "--maps needs matplotlib: pip install 'al5d-fw[plot]'"


class MapsUnavailableError(Al5dError, ValueError):
    """matplotlib is not installed: the maps cannot be drawn."""


def require_matplotlib() -> None:
    """MapsUnavailableError unless matplotlib can be imported."""
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        raise MapsUnavailableError(MATPLOTLIB_MISSING) from None


class XZMaps:
    """Per-(x, z) cell accumulators of one grid sweep, rendered by :meth:`render`."""

    def __init__(self, grid: Grid, poses: tuple[int, int] | None = None) -> None:
        """Empty accumulators for ``grid``, or for the cells that the poses with flat
        indices in ``poses`` (start, stop) fall in (a chunk's part, :meth:`merge` folds it
        into the whole); ValueError if the grid has more than MAX_MAP_CELLS (x, z) cells."""
        self.grid = grid
        self.nx, self.nz = grid.shape[0], grid.shape[2]
        cells = self.nx * self.nz
        if cells > MAX_MAP_CELLS:
            raise ValueError(
                f"--maps: {self.nx} x values times {self.nz} z values are {cells} cells, more "
                f"than the {MAX_MAP_CELLS} a map takes; use a coarser x or z step"
            )
        self.first, last = 0, cells
        if poses is not None:  # x is the slowest axis: the chunk's cells are x rows
            rows = grid.index(np.array([poses[0], poses[1] - 1], dtype=np.int64))[0]
            self.first, last = int(rows[0]) * self.nz, (int(rows[1]) + 1) * self.nz
        size = last - self.first
        self.class_counts = np.zeros((N_CLASSES, size), dtype=np.int64)
        self.mismatches = np.zeros(size, dtype=np.int64)
        self.reason_counts = np.zeros((len(REASON_TEXT), size), dtype=np.int64)
        self.max_error = np.full((len(MAPPED) + 1, size), -np.inf)

    def _cells(self, flat: npt.NDArray[np.int64]) -> npt.NDArray[np.intp]:
        idx = self.grid.index(flat)
        return idx[0] * self.nz + idx[2] - self.first

    def merge(self, part: XZMaps) -> None:
        """Fold in a part's accumulators (:meth:`__init__` with ``poses``)."""
        cells = slice(part.first - self.first, part.first - self.first + part.mismatches.size)
        self.class_counts[:, cells] += part.class_counts
        self.reason_counts[:, cells] += part.reason_counts
        self.mismatches[cells] += part.mismatches
        np.maximum(self.max_error[:, cells], part.max_error, out=self.max_error[:, cells])

    def add(
        self,
        start: int,
        classes: npt.NDArray[np.int8],
        port_reasons: npt.NDArray[np.int8],
        mismatch: npt.NDArray[np.bool_],
        lanes: npt.NDArray[np.intp],
        errors: npt.NDArray[np.float64],
    ) -> None:
        """Fold in one chunk: class codes, the port's reason codes and mismatch flags of every
        pose from ``start``, and the accuracy ERRORS of its comparable poses at chunk
        positions ``lanes``."""
        cells = self._cells(np.arange(start, start + len(classes), dtype=np.int64))
        self.class_counts += self._count(classes, cells, N_CLASSES)
        self.reason_counts += self._count(port_reasons, cells, len(REASON_TEXT))
        self.mismatches += np.bincount(cells[mismatch], minlength=self.mismatches.size)
        compared = cells[lanes]
        for row, (_, column, _) in enumerate((*MAPPED, END_EFFECTOR)):
            np.maximum.at(self.max_error[row], compared, errors[:, column])

    def _count(
        self, codes: npt.NDArray[np.int8], cells: npt.NDArray[np.intp], kinds: int
    ) -> npt.NDArray[np.int64]:
        """(kinds, cells) counts of the codes per cell."""
        size = self.mismatches.size
        flat = codes.astype(np.intp) * size + cells
        return np.bincount(flat, minlength=kinds * size).reshape(kinds, size)

    def _grid2d(self, values: npt.NDArray[Any]) -> npt.NDArray[Any]:
        """Cells as an image: rows z (bottom to top), columns x."""
        return values.reshape(self.nx, self.nz).T

    def render(self, directory: Path | str, title: str = "") -> list[Path]:
        """Write the PNGs into ``directory`` (created if missing); their paths, in order.
        MapsUnavailableError without matplotlib."""
        require_matplotlib()
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        out = Path(directory)
        out.mkdir(parents=True, exist_ok=True)
        paths = []
        for row, (stem, _, unit) in enumerate((*MAPPED, END_EFFECTOR)):
            fig = self._error_figure(plt, row, stem, unit, title)
            paths.append(_save(fig, out / f"{stem}.png", plt))
        paths.append(_save(self._class_figure(plt, title), out / "classes.png", plt))
        return paths

    def _extent(self) -> tuple[float, float, float, float]:
        xs, zs = self.grid.x.values(), self.grid.z.values()
        hx = self.grid.x.step / 2 if len(xs) > 1 else 0.5
        hz = self.grid.z.step / 2 if len(zs) > 1 else 0.5
        return (float(xs[0] - hx), float(xs[-1] + hx), float(zs[0] - hz), float(zs[-1] + hz))

    def _error_figure(self, plt: Any, row: int, stem: str, unit: str, title: str) -> Any:
        err = self.max_error[row]
        image = np.ma.masked_invalid(self._grid2d(np.where(np.isfinite(err), err, np.nan)))
        fig, ax = plt.subplots(figsize=(8, 6), dpi=100)
        cmap = plt.get_cmap("viridis").with_extremes(bad="0.85")
        shown = ax.imshow(
            image,
            origin="lower",
            extent=self._extent(),
            cmap=cmap,
            vmin=0.0,
            aspect="auto",
            interpolation="nearest",
        )
        fig.colorbar(shown, ax=ax, label=f"max error ({unit})")
        self._overlays(ax)
        name = "end effector" if stem == "end_effector" else stem
        ax.set_title(f"{name}: max error of comparable poses over y and beta\n{title}", fontsize=9)
        return fig

    def _overlays(self, ax: Any) -> None:
        """Hatched closed-form-limit and behind-the-base cells, red crosses on mismatch
        cells, axis labels and the legend."""
        from matplotlib.patches import Patch

        limit = self._grid2d(self.class_counts[C_LIMIT] > 0)
        self._hatch(ax, limit, "////", "black")
        self._hatch(ax, self._grid2d(self.behind_base()), "\\\\", "0.45")
        xs, zs = self.grid.x.values(), self.grid.z.values()
        iz, ix = np.nonzero(self._grid2d(self.mismatches > 0))
        if len(ix):
            ax.plot(xs[ix], zs[iz], "x", color="red", markersize=4, linestyle="none")
        ax.set_xlabel("x (mm)")
        ax.set_ylabel("z (mm)")
        handles = [
            Patch(facecolor="white", edgecolor="black", hatch="////", label=LIMIT_LABEL),
            Patch(facecolor="white", edgecolor="0.45", hatch="\\\\", label=BEHIND_LABEL),
        ]
        if len(ix):
            handles.append(Patch(facecolor="red", label="port and float64 disagree on reach"))
        ax.legend(handles=handles, loc="lower left", fontsize=7)

    def behind_base(self) -> npt.NDArray[np.bool_]:
        """Cells without a reachable pose whose commonest failure is q0 out of range."""
        failures = self.reason_counts[1:]
        commonest = np.argmax(failures, axis=0) + 1
        behind: npt.NDArray[np.bool_] = (
            (self.reason_counts[0] == 0) & (commonest == R_Q0) & (failures.sum(axis=0) > 0)
        )
        return behind

    def _hatch(self, ax: Any, mask: npt.NDArray[np.bool_], hatch: str, colour: str) -> None:
        """Hatch the cells of ``mask`` (image layout), one rectangle per run along x."""
        from matplotlib.patches import Rectangle

        x0, x1, z0, z1 = self._extent()
        width, height = (x1 - x0) / self.nx, (z1 - z0) / self.nz
        for row in range(mask.shape[0]):
            padded = np.concatenate(([False], mask[row], [False])).astype(np.int8)
            edges = np.flatnonzero(np.diff(padded))
            for first, stop in zip(edges[::2], edges[1::2], strict=True):
                corner = (x0 + first * width, z0 + row * height)
                ax.add_patch(
                    Rectangle(
                        corner,
                        (stop - first) * width,
                        height,
                        fill=False,
                        hatch=hatch,
                        edgecolor=colour,
                        linewidth=0,
                    )
                )

    def _class_figure(self, plt: Any, title: str) -> Any:
        from matplotlib.colors import ListedColormap
        from matplotlib.patches import Patch

        best = np.full(self.class_counts.shape[1], float(C_UNREACHABLE))
        for code in (C_NEAR_REACH, C_NEAR_JOINT, C_LIMIT, C_COMPARABLE):
            best[self.class_counts[code] > 0] = code
        fig, ax = plt.subplots(figsize=(8, 6), dpi=100)
        ax.imshow(
            self._grid2d(best),
            origin="lower",
            extent=self._extent(),
            aspect="auto",
            cmap=ListedColormap(CLASS_COLOURS),
            vmin=-0.5,
            vmax=N_CLASSES - 0.5,
            interpolation="nearest",
        )
        self._hatch(ax, self._grid2d(self.behind_base()), "\\\\", "0.45")
        handles = [Patch(facecolor=c, label=t) for c, t in zip(CLASS_COLOURS, CLASSES, strict=True)]
        handles.append(Patch(facecolor="white", edgecolor="0.45", hatch="\\\\", label=BEHIND_LABEL))
        ax.legend(handles=handles, loc="lower left", fontsize=7)
        ax.set_xlabel("x (mm)")
        ax.set_ylabel("z (mm)")
        ax.set_title(f"best class present over y and beta\n{title}", fontsize=9)
        return fig


def _save(fig: Any, path: Path, plt: Any) -> Path:
    """``fig`` as the PNG ``path``, whole or not at all (al5d_fw.output_file)."""
    try:
        with OutputFile(path) as output:
            fig.savefig(output.open("wb"), format="png", metadata={"Software": None})
    finally:
        plt.close(fig)
    return path
