"""Our firmware-shaped recordings replay unchanged, fast-forwarded and stepped."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from rtos_helpers import RECORDINGS_DIR

from al5d_fw.oracle.compare import describe_difference, first_difference
from al5d_fw.oracle.replay import replay
from al5d_fw.oracle.scenario import Spec

RECORDINGS = sorted(RECORDINGS_DIR.glob("*.json"))


def test_the_firmware_shaped_recordings_exist() -> None:
    assert [path.stem for path in RECORDINGS] == ["thesis_task_set", "uart_line_rate"]


@pytest.mark.parametrize("path", RECORDINGS, ids=[p.stem for p in RECORDINGS])
@pytest.mark.parametrize("fast_forward", [True, False], ids=["fast-forward", "stepped"])
def test_recording_is_stable(path: Path, fast_forward: bool) -> None:
    data = json.loads(path.read_text(encoding="utf-8"))
    observed = replay(Spec(data["scenario"], "scenario"), fast_forward=fast_forward)
    index = first_difference(data["observed"], observed)
    assert index is None, describe_difference(data["observed"], observed, index)
