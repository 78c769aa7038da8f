"""Health monitors of the emulated board (docs/health.md).

- :mod:`~al5d_fw.health.limits`: the limits and the ``--fail-on`` spec that sets them.
- :mod:`~al5d_fw.health.monitor`: :class:`HealthMonitor`, the kernel's observer and the
  board's hooks.
- :mod:`~al5d_fw.health.report`: :class:`HealthReport`, :class:`Crossing`, text and JSON.
"""

from al5d_fw.health.limits import (
    DEFAULT_LIMITS,
    MONITORS,
    HealthSpecError,
    Limits,
    parse_fail_on,
)
from al5d_fw.health.monitor import HealthMonitor
from al5d_fw.health.report import Crossing, HealthReport, TaskFigures, TimerFigures

__all__ = [
    "DEFAULT_LIMITS",
    "MONITORS",
    "Crossing",
    "HealthMonitor",
    "HealthReport",
    "HealthSpecError",
    "Limits",
    "TaskFigures",
    "TimerFigures",
    "parse_fail_on",
]
