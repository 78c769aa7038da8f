"""The oracle replay's old homes, al5d_fw.rtos.replay and .scenario, warn and re-export.

Nothing else in rtos/ imports al5d_fw.oracle.
"""

from __future__ import annotations

import ast
import importlib
import re
import sys
from pathlib import Path
from types import ModuleType

import pytest

import al5d_fw.rtos
from al5d_fw.oracle import compare, ops, replay, scenario

SCENARIO_NAMES = ("CONFIG_KEYS", "ScenarioError", "Spec", "load_scenario_file", "scenario_config")
OLD_NAMES: dict[str, dict[str, ModuleType]] = {
    "al5d_fw.rtos.scenario": dict.fromkeys(SCENARIO_NAMES, scenario),
    "al5d_fw.rtos.replay": {
        **dict.fromkeys(
            ("DIAGNOSTIC_KINDS", "comparable", "describe_difference", "first_difference"), compare
        ),
        **dict.fromkeys(
            (
                "ISR_OPS",
                "ISR_OP_NAMES",
                "SELF_TASK_OPS",
                "TASK_OPS",
                "TASK_OP_NAMES",
                "TIMEOUT_OPS",
                "VARIABLE_OPS",
                "IsrOp",
                "OpGen",
                "OpResult",
                "TaskOp",
                "strip_stack_column",
            ),
            ops,
        ),
        **dict.fromkeys(
            ("ERR_COULD_NOT_ALLOCATE", "KERNEL_KINDS", "Replay", "replay", "replay_file"), replay
        ),
        **dict.fromkeys(
            ("Event", "ScenarioError", "Spec", "load_scenario_file", "scenario_config"), scenario
        ),
    },
}
"""Old module -> each public name it held -> the oracle module that holds it now."""


@pytest.mark.parametrize("old", sorted(OLD_NAMES))
def test_old_module_warns_and_gives_the_same_objects(
    old: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.delitem(sys.modules, old, raising=False)
    with pytest.deprecated_call(match=re.escape(f"{old} is deprecated")):
        module = importlib.import_module(old)
    assert sorted(module.__all__) == sorted(OLD_NAMES[old])
    for name, home in OLD_NAMES[old].items():
        assert getattr(module, name) is getattr(home, name), name


def _imported_modules(path: Path) -> set[str]:
    """The modules a source file imports."""
    modules = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            modules.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module is not None:
            modules.add(node.module)
    return modules


def test_only_the_aliases_import_the_oracle_from_rtos() -> None:
    """Dependencies point down: the kernel modules never import al5d_fw.oracle."""
    importers = {
        path.name
        for path in Path(al5d_fw.rtos.__file__).parent.glob("*.py")
        if any(module.startswith("al5d_fw.oracle") for module in _imported_modules(path))
    }
    assert importers == {"replay.py", "scenario.py"}
