"""ssvplan: real-time collision avoidance between industrial manipulators sharing a workspace.

The real-time core is C++ (``ssvplan._core``); this package re-exports it and adds the scenario runner,
the evaluation tools and the command line (``ssvplan --help``). Units are SI: metres, radians, seconds.
"""

from __future__ import annotations

from ._core import (
    ClearanceResult,
    NonlinearFilter,
    SegmentDistance,
    __version__,
    min_clearance,
    segment_distance,
)

__all__ = [
    "ClearanceResult",
    "NonlinearFilter",
    "SegmentDistance",
    "__version__",
    "min_clearance",
    "segment_distance",
]
