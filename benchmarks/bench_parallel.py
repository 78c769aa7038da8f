"""Sweeps and scenario batches across processes (issue: a process pool by default, Dask when
given a cluster).

Targets and figures, all from one run of this file:

- ``accuracy`` on the default grid (4 736 732 poses): one process (``jobs1``) against two
  local workers, started in each round as one ``al5d-fw accuracy --jobs 2`` does
  (``jobs2_cold``: worker start-up, about 0.3 s, included) and kept open between rounds as
  a script sweeping many configurations keeps them (``jobs2_warm``). Target: two workers at
  least 1.7x the one-process rate (poses per second = 4 736 732 / median).
- ``accuracy`` on a grid four times finer (5 mm in x and y, 18.7 M poses), one process
  against two workers started for the run (``fine_grid_cold``): where the start-up is a
  small part of the run.
- The same default-grid sweep on a dask LocalCluster of two workers kept open
  (``dask_warm``) and started in each round (``dask_cold``): the Dask path's overhead
  against the process pool's.
- ``batch`` of every golden scenario: ``--jobs 1`` against ``--jobs 2``.

Run: ``python -m pytest benchmarks/bench_parallel.py --benchmark-only
--benchmark-columns=min,median,rounds``.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
from pytest_benchmark.fixture import BenchmarkFixture

from al5d_fw.analysis.accuracy import AccuracyReport, run_accuracy
from al5d_fw.analysis.sweep import DEFAULT_GRID, Grid, parse_grid
from al5d_fw.firmware.fixed_point import DEFAULT_CONFIG
from al5d_fw.parallel.backend import Backend, Parallel
from al5d_fw.parallel.dask_cluster import DaskCluster
from al5d_fw.parallel.processes import ProcessPool
from al5d_fw.parallel.run import run_tasks
from al5d_fw.parallel.task import Task
from al5d_fw.scenario.batch import OWN, Row, plan_runs, run_one

GOLDENS = sorted((Path(__file__).resolve().parents[1] / "golden").glob("*.toml"))
"""Every golden scenario (24)."""
FINE_GRID = parse_grid("x=-450:450:5,y=-450:450:5")
"""The default grid at 5 mm in x and y: 18 736 468 poses, near accuracy's limit."""
COMPARED = 438_561
"""Comparable poses of the default grid under the firmware's configuration."""


def sweep(parallel: Parallel | Backend, grid: Grid = DEFAULT_GRID) -> AccuracyReport:
    report, _ = run_accuracy(grid, DEFAULT_CONFIG, False, False, parallel)
    return report


@pytest.fixture(scope="module")
def pool() -> Iterator[ProcessPool]:
    with ProcessPool(2) as open_pool:
        sweep(open_pool)  # the workers started and their tables built
        yield open_pool


@pytest.fixture(scope="module")
def cluster() -> Iterator[DaskCluster]:
    with DaskCluster("local", 2) as open_cluster:
        sweep(open_cluster)
        yield open_cluster


def _pedantic(benchmark: BenchmarkFixture, parallel: Parallel | Backend) -> None:
    report = benchmark.pedantic(sweep, (parallel,), rounds=5, iterations=1)
    assert report.classes["comparable"] == COMPARED


def test_accuracy_jobs1(benchmark: BenchmarkFixture) -> None:
    _pedantic(benchmark, Parallel(jobs=1))


def test_accuracy_jobs2_cold(benchmark: BenchmarkFixture) -> None:
    _pedantic(benchmark, Parallel(jobs=2))


def test_accuracy_jobs2_warm(benchmark: BenchmarkFixture, pool: ProcessPool) -> None:
    _pedantic(benchmark, pool)


def test_accuracy_dask_warm(benchmark: BenchmarkFixture, cluster: DaskCluster) -> None:
    _pedantic(benchmark, cluster)


def test_accuracy_dask_cold(benchmark: BenchmarkFixture) -> None:
    _pedantic(benchmark, Parallel(jobs=2, dask="local"))


@pytest.mark.parametrize("jobs", [1, 2])
def test_accuracy_fine_grid_cold(benchmark: BenchmarkFixture, jobs: int) -> None:
    report = benchmark.pedantic(sweep, (Parallel(jobs=jobs), FINE_GRID), rounds=2, iterations=1)
    assert report.source.size == FINE_GRID.size


def _batch(jobs: int) -> list[Row]:
    runs = plan_runs(GOLDENS, (OWN,))
    tasks = [Task(run.name(), run_one, (run,)) for run in runs]
    return list(run_tasks(tasks, Parallel(jobs=jobs), progress=False))


@pytest.mark.parametrize("jobs", [1, 2])
def test_batch_all_goldens(benchmark: BenchmarkFixture, jobs: int) -> None:
    rows = benchmark.pedantic(_batch, (jobs,), rounds=3, iterations=1)
    assert [row.status for row in rows] == ["equal"] * len(GOLDENS)
