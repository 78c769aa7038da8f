"""Deprecated alias of :mod:`al5d_fw.oracle.scenario`, the oracle's scenario format.

It re-exports the names this module held and goes in the next release. It is one of the two
places where ``rtos`` imports ``oracle``, and only for that release.
"""

from __future__ import annotations

import warnings

from al5d_fw.oracle.scenario import (
    CONFIG_KEYS,
    ScenarioError,
    Spec,
    load_scenario_file,
    scenario_config,
)

__all__ = ["CONFIG_KEYS", "ScenarioError", "Spec", "load_scenario_file", "scenario_config"]

warnings.warn(
    "al5d_fw.rtos.scenario is deprecated: import from al5d_fw.oracle.scenario",
    DeprecationWarning,
    stacklevel=2,
)
