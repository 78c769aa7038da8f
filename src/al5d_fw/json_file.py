"""Reports written as JSON files: one writer for every command (no numpy on its path)."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from al5d_fw.output_file import write_output


def write_json(path: os.PathLike[str] | str, data: dict[str, Any]) -> None:
    """Write a report as indented JSON (keys in insertion order) and a newline, whole or not
    at all (:func:`~al5d_fw.output_file.write_output`)."""
    write_output(Path(path), json.dumps(data, indent=2) + "\n")
