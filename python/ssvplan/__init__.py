"""ssvplan: real-time collision avoidance between industrial manipulators sharing a workspace.

The real-time core is C++ (``ssvplan._core``); this package re-exports it and adds the scenario runner,
the evaluation tools and the command line (``ssvplan --help``). Units are SI: metres, radians, seconds.
"""

from __future__ import annotations

from ._core import (
    ClearanceResult,
    IkResult,
    IkStatus,
    NonlinearFilter,
    Planner,
    PlannerRobot,
    PlannerSettings,
    RobotModel,
    SegmentDistance,
    __version__,
    min_clearance,
    segment_distance,
)
from .robots import available_robots, load_robot, robot_data_dir, robot_description_path
from .scenario import Scenario, ScenarioError, build_planner, load_scenario, run_scenario, simulate

__all__ = [
    "ClearanceResult",
    "IkResult",
    "IkStatus",
    "NonlinearFilter",
    "Planner",
    "PlannerRobot",
    "PlannerSettings",
    "RobotModel",
    "Scenario",
    "ScenarioError",
    "SegmentDistance",
    "__version__",
    "available_robots",
    "build_planner",
    "load_robot",
    "load_scenario",
    "min_clearance",
    "robot_data_dir",
    "robot_description_path",
    "run_scenario",
    "segment_distance",
    "simulate",
]
