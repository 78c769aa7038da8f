"""Error statistics of a sweep (maxima, percentiles, worst-case poses) and JSON reports.

Errors are collected chunk by chunk (:class:`ErrorCollector`) with the flat index of their
pose, then summarised (:func:`summarise`). Ties between equal errors go to the lower flat
index, so the worst cases are the same on every run.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

PERCENTILES = (50.0, 90.0, 99.0, 99.9)
"""Percentiles reported for every error (linear interpolation, numpy's default)."""
WORST = 5
"""Worst-case poses reported per error."""


@dataclass
class ErrorCollector:
    """Errors of several quantities (``names``) of the same poses, appended per chunk with
    the poses' flat indices; kept one contiguous row per quantity (the summaries read each
    quantity on its own)."""

    names: tuple[str, ...]
    rows: list[npt.NDArray[np.float64]] = field(default_factory=list)
    indices: list[npt.NDArray[np.int64]] = field(default_factory=list)

    def add(self, indices: npt.NDArray[np.integer], columns: npt.NDArray[np.floating]) -> None:
        """Append the errors ``columns`` (n, len(names)) of the poses at flat ``indices``."""
        values = np.asarray(columns, dtype=np.float64).reshape(-1, len(self.names))
        self.rows.append(np.ascontiguousarray(values.T))
        self.indices.append(np.asarray(indices, dtype=np.int64))

    def extend(self, later: ErrorCollector) -> None:
        """Append the errors another collector holds (of the poses after these)."""
        self.rows += later.rows
        self.indices += later.indices

    def row(self, k: int) -> npt.NDArray[np.float64]:
        """Every error of quantity ``k``, in the order added."""
        return np.concatenate([rows[k] for rows in self.rows]) if self.rows else np.zeros(0)

    def flat(self) -> npt.NDArray[np.int64]:
        """The flat indices of the errors' poses, in the order added."""
        return np.concatenate(self.indices) if self.indices else np.zeros(0, dtype=np.int64)

    def summaries(self, worst: int = WORST) -> dict[str, ErrorStats]:
        """:func:`summarise` of every quantity, by name (one quantity's errors gathered at
        a time)."""
        indices = self.flat()
        return {name: summarise(self.row(k), indices, worst) for k, name in enumerate(self.names)}


@dataclass(frozen=True)
class ErrorStats:
    """Summary of one error: count, max, mean, percentiles and the ``worst`` flat indices
    with their values (largest first)."""

    count: int
    maximum: float
    mean: float
    percentiles: tuple[tuple[float, float], ...]
    worst: tuple[tuple[int, float], ...]

    def to_json(self, pose_of: Any) -> dict[str, Any]:
        """JSON-ready dict; ``pose_of(flat index)`` gives the pose (a list) of a worst case."""
        return {
            "count": self.count,
            "max": _round(self.maximum),
            "mean": _round(self.mean),
            "percentiles": {_pct_key(p): _round(v) for p, v in self.percentiles},
            "worst": [{"pose": pose_of(i), "error": _round(v)} for i, v in self.worst],
        }


def summarise(
    values: npt.NDArray[np.float64], indices: npt.NDArray[np.int64], worst: int = WORST
) -> ErrorStats:
    """The statistics of ``values`` (zeros when empty); worst cases by flat ``indices``."""
    if values.size == 0:
        return ErrorStats(0, 0.0, 0.0, tuple((p, 0.0) for p in PERCENTILES), ())
    order = _worst(values, indices, worst)
    levels = np.percentile(values, PERCENTILES)
    return ErrorStats(
        count=int(values.size),
        maximum=float(values.max()),
        mean=float(values.mean()),
        percentiles=tuple((p, float(v)) for p, v in zip(PERCENTILES, levels, strict=True)),
        worst=tuple((int(indices[i]), float(values[i])) for i in order),
    )


def _worst(
    values: npt.NDArray[np.float64], indices: npt.NDArray[np.int64], count: int
) -> npt.NDArray[np.intp]:
    """Positions of the ``count`` largest values, largest first, ties to the lower index:
    sorted among the values at least the count-th largest (a partition, not a full sort)."""
    if 0 < count < values.size:
        threshold = np.partition(values, values.size - count)[values.size - count]
        lanes = np.flatnonzero(values >= threshold)
    else:
        lanes = np.arange(values.size)
    order: npt.NDArray[np.intp] = lanes[np.lexsort((indices[lanes], -values[lanes]))][:count]
    return order


def _pct_key(p: float) -> str:
    return f"p{p:g}".replace(".", "_")


def _round(v: float) -> float:
    return round(v, 6)


def check_output_file(path: Path, option: str) -> None:
    """ValueError unless ``path`` can be written as a file (checked before a long sweep):
    not a directory, in an existing writable directory, writable if it exists."""
    parent = path.absolute().parent
    if path.is_dir():
        raise ValueError(f"{option} {path}: is a directory")
    if not parent.is_dir():
        raise ValueError(f"{option} {path}: the directory {parent} does not exist")
    if not os.access(parent, os.W_OK | os.X_OK) or (path.exists() and not os.access(path, os.W_OK)):
        raise ValueError(f"{option} {path}: not writable")


def check_output_dir(path: Path, option: str) -> None:
    """ValueError unless ``path`` is a writable directory or can be made one (its nearest
    existing ancestor is a writable directory)."""
    existing = path.absolute()
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if not existing.is_dir():
        raise ValueError(f"{option} {path}: {existing} is not a directory")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise ValueError(f"{option} {path}: {existing} is not writable")
