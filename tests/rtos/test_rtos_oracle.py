"""Issue 8: every real-kernel recording replays identically on the model."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from rtos_helpers import ORACLE_DIR, ORACLE_FILES, ORACLE_SKIP

from al5d_fw.oracle.compare import describe_difference, first_difference
from al5d_fw.oracle.replay import replay
from al5d_fw.oracle.scenario import Spec

RECORDINGS = ORACLE_FILES


def _load(path: Path) -> tuple[Spec, list[dict[str, object]]]:
    data = json.loads(path.read_text(encoding="utf-8"))
    return Spec(data["scenario"], "scenario"), data["observed"]


@pytest.mark.skipif(not ORACLE_DIR.is_dir(), reason=ORACLE_SKIP)
def test_oracle_folder_holds_recordings() -> None:
    assert RECORDINGS, f"no *.json recordings in {ORACLE_DIR}"


@pytest.mark.skipif(not ORACLE_DIR.is_dir(), reason=ORACLE_SKIP)
@pytest.mark.parametrize("path", RECORDINGS, ids=[p.stem for p in RECORDINGS])
@pytest.mark.parametrize("fast_forward", [True, False], ids=["fast-forward", "stepped"])
def test_recording_replays_identically(path: Path, fast_forward: bool) -> None:
    scenario, recorded = _load(path)
    observed = replay(scenario, fast_forward=fast_forward)
    index = first_difference(recorded, observed)
    assert index is None, describe_difference(recorded, observed, index)


@pytest.mark.skipif(not ORACLE_DIR.is_dir(), reason=ORACLE_SKIP)
@pytest.mark.parametrize("path", RECORDINGS, ids=[p.stem for p in RECORDINGS])
def test_recording_matches_without_diagnostics(path: Path) -> None:
    scenario, recorded = _load(path)
    observed = replay(scenario)
    assert first_difference(recorded, observed, with_diagnostics=False) is None
