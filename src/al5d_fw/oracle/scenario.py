"""The oracle's scenario and recording format (freertos-oracle/README.md section 1).

A recording is ``{"scenario", "observed"}``: a scenario and the events observed when it ran.
A scenario is JSON data; :class:`Spec` wraps one JSON object and reads typed fields with
errors that say where (``tasks[2].ops[0]: 'timeout' must be ...``). Malformed input raises
:class:`ScenarioError`, never a Python traceback at the command line.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from al5d_fw.errors import Al5dError
from al5d_fw.input_file import read_capped
from al5d_fw.rtos.config import PORT_MAX_DELAY, FreeRTOSConfig

Event = dict[str, Any]
"""One observed event: ``ev``, ``tick``, ``task`` and the kind's fields."""

MAX_RECORDING_BYTES = 16 << 20
"""The largest recording or scenario read (bytes); the shipped recordings are under 10 KB."""

CONFIG_KEYS = {
    "heap": "heap",
    "total_heap_size": "total_heap_size",
    "max_task_name_len": "max_task_name_len",
    "max_priorities": "max_priorities",
    "minimal_stack_words": "minimal_stack_words",
    "timer_queue_len": "timer_queue_len",
    "timer_task_priority": "timer_task_priority",
    "timer_task_stack_words": "timer_task_stack_words",
    "time_slicing": "use_time_slicing",
}
"""Scenario config key -> FreeRTOSConfig field."""


class ScenarioError(Al5dError, ValueError):
    """A scenario file that does not follow the format."""


class Spec:
    """One JSON object of a scenario, with the path used in error messages."""

    def __init__(self, data: object, where: str) -> None:
        if not isinstance(data, dict):
            raise ScenarioError(f"{where}: expected an object, got {data!r}")
        self.data: dict[str, Any] = data
        self.where = where

    def has(self, key: str) -> bool:
        """True if the field is present (and not null)."""
        return self.data.get(key) is not None

    def integer(
        self, key: str, default: int | None = None, low: int | None = None, high: int | None = None
    ) -> int:
        """An integer field (required unless ``default`` is given), in ``low..high`` if given."""
        value = self.data.get(key, default)
        if type(value) is not int:
            raise ScenarioError(f"{self.where}: {key!r} must be an integer, got {value!r}")
        if (low is not None and value < low) or (high is not None and value > high):
            bounds = f"{low}..{high}" if high is not None else f"at least {low}"
            raise ScenarioError(f"{self.where}: {key!r} must be {bounds}, got {value}")
        return value

    def tick_value(self, key: str) -> int:
        """A required tick count (portTickType: 0..0xFFFFFFFF)."""
        return self.integer(key, low=0, high=PORT_MAX_DELAY)

    def ticks(self, key: str) -> int:
        """A timeout in ticks: an integer or "portMAX_DELAY"; missing means 0."""
        value = self.data.get(key, 0)
        if value == "portMAX_DELAY":
            return PORT_MAX_DELAY
        if type(value) is not int or not 0 <= value <= PORT_MAX_DELAY:
            raise ScenarioError(f"{self.where}: {key!r} must be ticks or 'portMAX_DELAY'")
        return value

    def string(self, key: str, default: str | None = None) -> str:
        """A string field."""
        value = self.data.get(key, default)
        if not isinstance(value, str):
            raise ScenarioError(f"{self.where}: {key!r} must be a string, got {value!r}")
        return value

    def flag(self, key: str, default: bool) -> bool:
        """A boolean field."""
        value = self.data.get(key, default)
        if not isinstance(value, bool):
            raise ScenarioError(f"{self.where}: {key!r} must be true or false, got {value!r}")
        return value

    def specs(self, key: str) -> list[Spec]:
        """A list of objects (missing means empty)."""
        value = self.data.get(key, [])
        if not isinstance(value, list):
            raise ScenarioError(f"{self.where}: {key!r} must be a list")
        return [Spec(item, f"{self.where}.{key}[{index}]") for index, item in enumerate(value)]

    def optional_str(self, key: str) -> str | None:
        """A string field that may be missing or null."""
        return self.string(key) if self.has(key) else None


def load_scenario_file(path: Path) -> tuple[Spec, list[Event] | None]:
    """Read a recording or a bare scenario: (scenario, recorded events or None)."""
    try:
        raw = read_capped(path, MAX_RECORDING_BYTES)
        if raw is None:
            raise ScenarioError(f"{path}: larger than {MAX_RECORDING_BYTES} bytes, not a recording")
        data = json.loads(raw.decode("utf-8"))
    except OSError as error:
        raise ScenarioError(f"{path}: {error.strerror}") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as error:
        raise ScenarioError(f"{path}: not valid JSON ({error})") from None
    if isinstance(data, dict) and "scenario" in data:
        observed = data.get("observed")
        if observed is not None and not (
            isinstance(observed, list) and all(isinstance(e, dict) for e in observed)
        ):
            raise ScenarioError(f"{path}: 'observed' must be a list of events")
        return Spec(data["scenario"], "scenario"), observed
    return Spec(data, "scenario"), None


def scenario_config(scenario: Spec) -> FreeRTOSConfig:
    """The FreeRTOSConfig a scenario's ``config`` object asks for."""
    config = Spec(scenario.data.get("config", {}), "scenario.config")
    fields: dict[str, Any] = {}
    for key in config.data:
        if key not in CONFIG_KEYS:
            raise ScenarioError(f"scenario.config: unknown key {key!r}")
        fields[CONFIG_KEYS[key]] = (
            config.flag(key, True) if key == "time_slicing" else (config.integer(key))
        )
    try:
        return FreeRTOSConfig(**fields)
    except ValueError as error:
        raise ScenarioError(f"scenario.config: {error}") from None
