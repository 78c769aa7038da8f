"""``accuracy`` and sweep-mode ``compare`` across processes and on dask: the same reports
and maps as in one process, whatever the chunk order; a killed worker's chunk run again;
Ctrl-C, a missing extra and bad options as one line each."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from waits import reaped, wait_until

from al5d_fw.analysis.accuracy import run_accuracy
from al5d_fw.analysis.compare import run_compare
from al5d_fw.analysis.sweep import CHUNK, JointSample, parse_grid
from al5d_fw.cli import main
from al5d_fw.firmware.fixed_point import parse_config, with_c
from al5d_fw.parallel.backend import Parallel
from al5d_fw.parallel.dask_cluster import DaskCluster
from al5d_fw.parallel.processes import ProcessPool

GRID = parse_grid("x=-450:450:15,y=-450:450:15,z=-360:500:40,beta=-90:90:30")
"""4 chunks of poses, 61 x 61 x 22 x 7."""
BIG_GRID = "x=-450:450:5"
"""The default grid at 5 mm in x: 72 chunks, about 4 s a run on one core."""
TIMEOUT_S = 120
"""Wall seconds a sweep command may take (a loaded CI machine)."""


def test_the_grid_has_several_chunks() -> None:
    assert GRID.size > 3 * CHUNK


@pytest.fixture(scope="module")
def serial_accuracy() -> dict[str, object]:
    report, maps = run_accuracy(GRID, with_maps=True, progress=False)
    assert maps is not None
    return {"json": report.to_json(), "text": report.format(), "maps": maps}


def _same_maps(a: object, b: object) -> None:
    for name in ("class_counts", "reason_counts", "mismatches", "max_error"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name


@pytest.mark.parametrize("jobs", [2, 3])
def test_accuracy_on_a_pool_equals_the_serial_run(
    jobs: int, serial_accuracy: dict[str, object]
) -> None:
    report, maps = run_accuracy(GRID, with_maps=True, progress=False, parallel=Parallel(jobs))
    assert report.to_json() == serial_accuracy["json"]
    assert report.format() == serial_accuracy["text"]
    _same_maps(maps, serial_accuracy["maps"])


def test_accuracy_on_dask_equals_the_serial_run(
    dask_cluster: DaskCluster, serial_accuracy: dict[str, object]
) -> None:
    report, maps = run_accuracy(GRID, with_maps=True, progress=False, parallel=dask_cluster)
    assert report.to_json() == serial_accuracy["json"]
    _same_maps(maps, serial_accuracy["maps"])


def test_joint_samples_and_compare_equal_the_serial_run(dask_cluster: DaskCluster) -> None:
    sample = JointSample(3 * CHUNK + 17, seed=5)
    serial, _ = run_accuracy(sample, progress=False)
    pooled, _ = run_accuracy(sample, progress=False, parallel=Parallel(2))
    assert pooled.to_json() == serial.to_json()
    a, b = parse_config(""), parse_config("cmsis-linear/nolerp")
    one = run_compare(GRID, a, b, examples=7, progress=False)
    assert one.differs and one.sweep.crossings
    with ProcessPool(2) as pool:
        assert run_compare(GRID, a, b, 7, False, pool).to_json() == one.to_json()
    assert run_compare(GRID, a, b, 7, False, dask_cluster).format() == one.format()


def test_the_cli_reports_are_byte_identical_for_any_jobs(tmp_path: Path) -> None:
    outputs = []
    for jobs in ("1", "2"):
        out = tmp_path / f"jobs{jobs}.json"
        args = ["--grid", GRID.spec(), "--jobs", jobs, "--no-progress", "--out-json", str(out)]
        assert main(["accuracy", *args]) == 0
        outputs.append(out.read_bytes())
    assert outputs[0] == outputs[1]


def _cli(*args: str) -> list[str]:
    return [sys.executable, "-m", "al5d_fw", *args]


def _workers(parent: int) -> list[int]:
    """The pool workers among ``parent``'s children (python -m al5d_fw.parallel.worker)."""
    found = []
    for task in Path(f"/proc/{parent}/task").iterdir():
        try:
            pids = (task / "children").read_text().split()
        except FileNotFoundError:
            continue
        for pid in pids:
            try:
                command = Path(f"/proc/{pid}/cmdline").read_bytes()
            except FileNotFoundError:
                continue
            if b"al5d_fw.parallel.worker" in command:
                found.append(int(pid))
    return found


def _wait_for_workers(process: subprocess.Popen[str], count: int) -> list[int]:
    """The pids of ``process``'s first ``count`` pool workers, once they are there."""
    wait_until(
        lambda: process.poll() is not None or len(_workers(process.pid)) >= count,
        f"{count} workers",
    )
    assert process.poll() is None, "the sweep ended before its workers showed"
    return _workers(process.pid)[:count]


def test_a_worker_killed_mid_sweep_loses_nothing(tmp_path: Path) -> None:
    serial = tmp_path / "serial.json"
    args = ["accuracy", "--grid", BIG_GRID, "--no-progress"]
    done = subprocess.run(
        _cli(*args, "--jobs", "1", "--out-json", str(serial)), capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr
    pooled = tmp_path / "pooled.json"
    process = subprocess.Popen(
        _cli(*args, "--jobs", "2", "--out-json", str(pooled)),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    with reaped(process):
        victim = _wait_for_workers(process, 2)[0]
        time.sleep(0.3)  # at work on its first chunk
        os.kill(victim, signal.SIGKILL)
        out, err = process.communicate(timeout=TIMEOUT_S)
    assert process.returncode == 0, err
    assert "its worker crashed (SIGKILL); running it again" in err
    assert out == done.stdout
    assert pooled.read_bytes() == serial.read_bytes()


def test_ctrl_c_stops_the_sweep_and_its_workers() -> None:
    process = subprocess.Popen(
        _cli("accuracy", "--grid", BIG_GRID, "--jobs", "2", "--no-progress"),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    with reaped(process):
        workers = _wait_for_workers(process, 2)
        time.sleep(0.3)
        for pid in workers:  # Ctrl-C reaches the whole process group: the workers ignore it
            os.kill(pid, signal.SIGINT)
        os.kill(process.pid, signal.SIGINT)
        out, err = process.communicate(timeout=TIMEOUT_S)
    assert process.returncode == 130
    assert err.strip().splitlines()[-1] == "al5d-fw: interrupted"
    assert out == ""
    wait_until(
        lambda: not any(Path(f"/proc/{pid}").exists() for pid in workers), "the workers to end", 5
    )


def test_dask_without_the_extra_is_one_line_naming_it() -> None:
    code = (
        "import sys; sys.modules['distributed'] = None; from al5d_fw.cli import main; "
        "sys.exit(main(sys.argv[1:]))"
    )
    for command in ("accuracy", "compare"):
        done = subprocess.run(
            [sys.executable, "-c", code, command, "--grid", GRID.spec(), "--dask", "local"],
            capture_output=True,
            text=True,
            timeout=TIMEOUT_S,
        )
        assert done.returncode == 2
        assert done.stdout == ""
        assert done.stderr == (
            f"al5d-fw {command}: --dask needs dask and distributed: pip install 'al5d-fw[dask]'\n"
        )


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--jobs", "0"], "argument --jobs: '0' is not a whole number >= 1"),
        (["--jobs", "two"], "argument --jobs: 'two' is not a whole number >= 1"),
        (["--dask", "somewhere"], "argument --dask: 'somewhere': expected local or a scheduler"),
        (
            ["--dask", "tcp://127.0.0.1:1", "--jobs", "2"],
            "al5d-fw accuracy: --jobs does not apply to --dask tcp://127.0.0.1:1",
        ),
    ],
)
def test_bad_parallel_options_are_one_line(
    args: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    try:
        status = main(["accuracy", "--grid", "x=0", *args])
    except SystemExit as exit_:
        status = int(exit_.code or 0)
    assert status == 2
    assert message in capsys.readouterr().err


def test_an_unreachable_scheduler_is_one_line(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setattr("al5d_fw.parallel.dask_cluster.CONNECT_TIMEOUT_S", 0.5)
    assert main(["accuracy", "--grid", "x=0", "--dask", "tcp://127.0.0.1:1"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("al5d-fw accuracy: --dask tcp://127.0.0.1:1: cannot reach the scheduler")
    assert len(err.splitlines()) == 1


def test_compare_scenario_mode_refuses_parallel_options(
    capsys: pytest.CaptureFixture[str],
) -> None:
    scenario = Path(__file__).resolve().parents[2] / "golden" / "online_cartesian.toml"
    assert main(["compare", "--scenario", str(scenario), "--jobs", "2"]) == 2
    assert "--jobs and --dask apply to sweeps" in capsys.readouterr().err


def test_json_reports_name_no_back_end(tmp_path: Path) -> None:
    out = tmp_path / "r.json"
    assert main(["accuracy", "--grid", "x=0", "--no-progress", "--out-json", str(out)]) == 0
    assert "jobs" not in json.loads(out.read_text())


def test_the_users_c_in_every_worker_gives_the_serial_report() -> None:
    twin = Path(__file__).resolve().parents[1] / "c_twin"
    config = with_c(parse_config(""), (twin / "al5d_fixmath.c", twin / "al5d_kinematic.c"))
    serial, _ = run_accuracy(GRID, config, progress=False)
    pooled, _ = run_accuracy(GRID, config, progress=False, parallel=Parallel(2))
    assert pooled.to_json() == serial.to_json()
    assert serial.config.uses_c and serial.to_json()["config"].endswith("al5d_kinematic.c")
