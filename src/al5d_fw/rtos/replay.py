"""Deprecated alias of the oracle replay, now in :mod:`al5d_fw.oracle`; goes in the next release.

It re-exports the names this module held. It and :mod:`al5d_fw.rtos.scenario` are the only
places where ``rtos`` imports ``oracle``, and only for that release.
"""

from __future__ import annotations

import warnings

from al5d_fw.oracle.compare import (
    DIAGNOSTIC_KINDS,
    comparable,
    describe_difference,
    first_difference,
)
from al5d_fw.oracle.ops import (
    ISR_OP_NAMES,
    ISR_OPS,
    SELF_TASK_OPS,
    TASK_OP_NAMES,
    TASK_OPS,
    TIMEOUT_OPS,
    VARIABLE_OPS,
    IsrOp,
    OpGen,
    OpResult,
    TaskOp,
    strip_stack_column,
)
from al5d_fw.oracle.replay import (
    ERR_COULD_NOT_ALLOCATE,
    KERNEL_KINDS,
    Replay,
    replay,
    replay_file,
)
from al5d_fw.oracle.scenario import Event, ScenarioError, Spec, load_scenario_file, scenario_config

__all__ = [
    "DIAGNOSTIC_KINDS",
    "ERR_COULD_NOT_ALLOCATE",
    "ISR_OPS",
    "ISR_OP_NAMES",
    "KERNEL_KINDS",
    "SELF_TASK_OPS",
    "TASK_OPS",
    "TASK_OP_NAMES",
    "TIMEOUT_OPS",
    "VARIABLE_OPS",
    "Event",
    "IsrOp",
    "OpGen",
    "OpResult",
    "Replay",
    "ScenarioError",
    "Spec",
    "TaskOp",
    "comparable",
    "describe_difference",
    "first_difference",
    "load_scenario_file",
    "replay",
    "replay_file",
    "scenario_config",
    "strip_stack_column",
]

warnings.warn(
    "al5d_fw.rtos.replay is deprecated: import from al5d_fw.oracle.replay "
    "(Replay, replay, replay_file), al5d_fw.oracle.compare or al5d_fw.oracle.ops",
    DeprecationWarning,
    stacklevel=2,
)
