"""Reports written as JSON files: one writer for every command (no numpy on its path)."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any


def write_json(path: os.PathLike[str] | str, data: dict[str, Any]) -> None:
    """Write a report as indented JSON (keys in insertion order) and a newline."""
    Path(path).write_text(json.dumps(data, indent=2) + "\n", encoding="utf-8")
