"""ssvplan: real-time collision avoidance between industrial manipulators sharing a workspace.

The real-time core is C++ (``ssvplan._core``); this package re-exports it and adds the scenario runner,
the evaluation tools and the command line (``ssvplan --help``). Units are SI: metres, radians, seconds.
"""

from __future__ import annotations

from ._core import (
    ClearanceResult,
    IkResult,
    IkStatus,
    RobotModel,
    NonlinearFilter,
    SegmentDistance,
    __version__,
    min_clearance,
    segment_distance,
)
from .robots import available_robots, load_robot, robot_data_dir, robot_description_path

__all__ = [
    "ClearanceResult",
    "IkResult",
    "IkStatus",
    "RobotModel",
    "NonlinearFilter",
    "SegmentDistance",
    "__version__",
    "available_robots",
    "load_robot",
    "min_clearance",
    "robot_data_dir",
    "robot_description_path",
    "segment_distance",
]
