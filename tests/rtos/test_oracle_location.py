"""Where the oracle tests look for the real kernel's recordings: ``$AL5D_ORACLE_DIR``, else
``../shared/freertos-oracle`` beside the clone; a skip names the folder and the variable."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from rtos_helpers import (
    DEFAULT_ORACLE_DIR,
    ORACLE_VARIABLE,
    RECORDINGS_DIR,
    REPO_ROOT,
    oracle_dir,
)

ORACLE_TESTS = ["tests/rtos/test_rtos_oracle.py", "tests/rtos/test_heap_oracle.py"]


def test_the_variable_chooses_the_folder(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    assert ORACLE_VARIABLE == "AL5D_ORACLE_DIR"
    assert oracle_dir({}) == DEFAULT_ORACLE_DIR == REPO_ROOT.parent / "shared" / "freertos-oracle"
    assert oracle_dir({ORACLE_VARIABLE: ""}) == DEFAULT_ORACLE_DIR
    assert oracle_dir({ORACLE_VARIABLE: str(tmp_path)}) == tmp_path.resolve()
    monkeypatch.chdir(tmp_path)
    assert oracle_dir({ORACLE_VARIABLE: "oracle"}) == tmp_path.resolve() / "oracle"


def _pytest(folder: Path, *files: str) -> subprocess.CompletedProcess[str]:
    """The oracle tests in a child pytest with ``$AL5D_ORACLE_DIR`` set to ``folder``."""
    return subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-rs", "-p", "no:cacheprovider", *files],
        capture_output=True,
        text=True,
        cwd=REPO_ROOT,
        env={**os.environ, ORACLE_VARIABLE: str(folder)},
        timeout=300,
        check=False,
    )


def test_a_missing_oracle_skips_saying_where_it_looked_and_what_sets_it(tmp_path: Path) -> None:
    missing = tmp_path / "no-oracle-here"
    done = _pytest(missing, *ORACLE_TESTS)
    assert done.returncode == 0, done.stdout + done.stderr
    assert re.search(r"^7 skipped in ", done.stdout, re.MULTILINE), done.stdout
    reasons = [line for line in done.stdout.splitlines() if line.startswith("SKIPPED")]
    assert reasons, done.stdout
    for line in reasons:
        assert line.endswith(
            f"oracle recordings (*.json) not found in {missing}: set AL5D_ORACLE_DIR to the "
            "freertos-oracle folder (default: ../shared/freertos-oracle beside the clone)"
        ), line


def test_the_oracle_tests_run_on_the_folder_the_variable_names(tmp_path: Path) -> None:
    """A folder elsewhere with one recording (the model's own, in the oracle's format): the
    replay tests run on it instead of skipping."""
    source = RECORDINGS_DIR / "thesis_task_set.json"
    assert "observed" in json.loads(source.read_text(encoding="utf-8"))
    shutil.copy(source, tmp_path / source.name)
    done = _pytest(tmp_path, ORACLE_TESTS[0])
    assert done.returncode == 0, done.stdout + done.stderr
    assert re.search(r"^4 passed in ", done.stdout, re.MULTILINE), done.stdout
