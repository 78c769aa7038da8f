"""Fixtures of the user-C tests: C files written on the fly, kinematics shared per module."""

from __future__ import annotations

import textwrap
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from user_c_helpers import OpenKinematics

WriteC = Callable[[str, str], Path]


@pytest.fixture
def write_c(tmp_path: Path) -> WriteC:
    """``write_c(name, text)``: a C file in tmp_path (text dedented), its path."""

    def write(name: str, text: str) -> Path:
        path = tmp_path / name
        path.write_text(textwrap.dedent(text), encoding="utf-8")
        return path

    return write


@pytest.fixture(scope="module")
def shared_kinematics() -> Iterator[OpenKinematics]:
    """Open kinematics per configuration, for the module (one child process each)."""
    opened = OpenKinematics()
    yield opened
    opened.close()
