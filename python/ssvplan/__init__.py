"""ssvplan: real-time collision avoidance between industrial manipulators sharing a workspace.

The real-time core is C++ (``ssvplan._core``); this package re-exports it and adds the scenario runner,
the evaluation tools and the command line (``ssvplan --help``). Units are SI: metres, radians, seconds.
"""

from __future__ import annotations

from ._core import (
    ClearanceResult,
    FilterStatus,
    IkResult,
    IkStatus,
    IndexOutOfRangeError,
    NonlinearFilter,
    Obstacle,
    Planner,
    PlannerRobot,
    PlannerSettings,
    PlannerStatus,
    RobotModel,
    RobotStatus,
    SegmentDistance,
    __version__,
    has_ompl,
    min_clearance,
    segment_distance,
)
from .diagnostics import CycleDiagnostics, PairDiagnostics, RobotDiagnostics
from .poses import pose_matrix, rpy_matrix, tool_down
from .robots import available_robots, load_robot, robot_data_dir, robot_description_path
from .scenario import (
    Scenario,
    ScenarioError,
    build_planner,
    load_scenario,
    run_scenario,
    simulate,
)

__all__ = [
    "ClearanceResult",
    "CycleDiagnostics",
    "FilterStatus",
    "IkResult",
    "IkStatus",
    "IndexOutOfRangeError",
    "NonlinearFilter",
    "Obstacle",
    "Planner",
    "PlannerRobot",
    "PairDiagnostics",
    "PlannerSettings",
    "PlannerStatus",
    "RobotDiagnostics",
    "RobotModel",
    "RobotStatus",
    "Scenario",
    "ScenarioError",
    "SegmentDistance",
    "__version__",
    "available_robots",
    "build_planner",
    "has_ompl",
    "load_robot",
    "load_scenario",
    "min_clearance",
    "pose_matrix",
    "robot_data_dir",
    "robot_description_path",
    "rpy_matrix",
    "run_scenario",
    "segment_distance",
    "simulate",
    "tool_down",
]

# Robot programs and the interference-zone interlock (a Planner running programs: ssvplan.programs).
from ._core import Cell, ProgramTarget, RobotProgram, motion_capsule_bounds, motion_touches_zone  # noqa: E402

__all__ += ["Cell", "ProgramTarget", "RobotProgram", "motion_capsule_bounds", "motion_touches_zone"]
