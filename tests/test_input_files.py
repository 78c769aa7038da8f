"""Issue 19: every file a scenario or a command names is read as scenarios are: a regular
file only (never /dev/zero or a FIFO, which would fill memory or block), under a size cap,
refused with one message naming the file."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest

from al5d_fw.firmware.fixed_point import MAX_C_SOURCE_BYTES, ConfigError, c_source
from al5d_fw.fixmath.table_file import MAX_TABLE_BYTES, TableFileError, load_table
from al5d_fw.oracle.scenario import MAX_RECORDING_BYTES, ScenarioError, load_scenario_file

READERS: dict[str, tuple[Callable[[Path], object], type[Exception], int]] = {
    "C source": (c_source, ConfigError, MAX_C_SOURCE_BYTES),
    "table file": (lambda path: load_table(path, "atan"), TableFileError, MAX_TABLE_BYTES),
    "rtos-replay recording": (load_scenario_file, ScenarioError, MAX_RECORDING_BYTES),
}


@pytest.mark.parametrize("reader", READERS)
def test_a_character_device_is_refused_unread(reader: str) -> None:
    read, error, _ = READERS[reader]
    with pytest.raises(error, match=r"/dev/zero: .*not a regular file \(a character device\)"):
        read(Path("/dev/zero"))


@pytest.mark.parametrize("reader", READERS)
def test_a_fifo_is_refused_without_blocking(
    reader: str, fed_fifo: Callable[[str, bytes], Path]
) -> None:
    read, error, _ = READERS[reader]
    fifo = fed_fifo("input", b"opened\n")
    with pytest.raises(error, match=r"not a regular file \(a FIFO\)"):
        read(fifo)


@pytest.mark.parametrize("reader", READERS)
def test_a_file_over_the_cap_is_refused(reader: str, tmp_path: Path) -> None:
    read, error, cap = READERS[reader]
    big = tmp_path / "big"
    with big.open("wb") as file:  # sparse: no disk space used
        file.truncate(cap + 1)
    with pytest.raises(error, match=rf"{big}: larger than {cap} bytes"):
        read(big)
