"""Traces: the event model, the streaming text format, the recorder and the tick-by-tick diff.

See docs/trace-format.md for the format. The VCD export (al5d_fw.trace.vcd: VcdExportError,
VcdOptions, VcdSummary, export_vcd) is imported when one of its names is first asked for,
so that reading and writing traces never imports pyvcd.
"""

from typing import TYPE_CHECKING

from al5d_fw.trace.diff import DiffResult, diff_traces, pwm_changes
from al5d_fw.trace.events import (
    ANNOTATION_KINDS,
    BOARD_KINDS,
    FORMAT_VERSION,
    KINDS,
    VERBOSE_KINDS,
    TraceEvent,
)
from al5d_fw.trace.format import TraceFormatError, TraceHeader, TraceReader, TraceWriter
from al5d_fw.trace.recorder import TraceRecorder

if TYPE_CHECKING:
    from al5d_fw.trace.vcd import VcdExportError, VcdOptions, VcdSummary, export_vcd

__all__ = [
    "ANNOTATION_KINDS",
    "BOARD_KINDS",
    "FORMAT_VERSION",
    "KINDS",
    "VERBOSE_KINDS",
    "DiffResult",
    "TraceEvent",
    "TraceFormatError",
    "TraceHeader",
    "TraceReader",
    "TraceRecorder",
    "TraceWriter",
    "VcdExportError",
    "VcdOptions",
    "VcdSummary",
    "diff_traces",
    "export_vcd",
    "pwm_changes",
]

_VCD_NAMES = frozenset({"VcdExportError", "VcdOptions", "VcdSummary", "export_vcd"})


def __getattr__(name: str) -> object:
    """The VCD export's names, from al5d_fw.trace.vcd (and pyvcd) when first asked for."""
    if name in _VCD_NAMES:
        from al5d_fw.trace import vcd

        return getattr(vcd, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
