"""Scenarios: TOML files describing robots, tasks and planner settings, and the runner that simulates them.

A scenario file (see ``scenarios/paper_kr6r700.toml``)::

    name = "..."
    cycle_time_s = 0.004        # Ts
    duration_s = 10.0           # the simulation stops here if the goals are not reached
    [planner]                   # defaults for every mode; [planner.<mode>] tables override per mode
    preset = "paper"            # or "recommended": everything beyond the paper the suite shows best
    mode = "ssv"                # ssv | none | zone_blocking | stop_and_wait
    activation_margin_m = 0.0   # d_act
    via_gain = 1.5              # k
    lookahead_s = 0.0           # beyond the paper: brake-aware activation
    max_via_length_m = inf      # cap of l
    deadlock_swap_s = 0.0       # priority swap after this long without progress
    slide_length_m = 0.0        # via point also moves this far across tau, towards the goal
    via_turn_rad = 0.0          # via point turns the tool this far towards the goal orientation
    guard = false               # guaranteed separation: only states every robot can brake from
    guard_margin_m = 0.005      # clearance the guard keeps (below activation_margin_m)
    synchronized = false
    priority_rule = "task_then_goal"   # "task_then_blocking", or "fixed" with fixed_order = ["A", "B"]
    zone_min = [x, y, z]        # shared zone (zone_blocking), metres, world frame
    zone_max = [x, y, z]
    tracking_tolerance_rad = 0.0  # the controller's cycle: real joints within this of the command
    latency_cycles = 0
    [[obstacles]]               # static shapes every mode's guard and the ssv rule see
    name = "table"
    type = "box"                # plane: point_m + normal; sphere: center_m + radius_m;
    center_m = [x, y, z]        # capsule: p0_m + p1_m + radius_m; box: center_m + size_m + rpy_deg
    size_m = [x, y, z]
    rpy_deg = [0, 0, 0]
    [[robots]]
    name = "A"
    model = "kr6r700sixx"       # a shipped robot, or a path to a robot description TOML
    base_position_m = [0, 0, 0]
    base_rpy_deg = [0, 0, 0]
    v_max_rad_s = 3.0           # a number for the revolute joints (a prismatic joint, e.g. a track, keeps
    a_max_rad_s2 = 15.0         # its own limits, in m/s and m/s^2) or a list for every joint;
                                # default: the model's (URDF velocity, description a_max)
    task_priority = 1
    tool_capsule = { p0_m = [0, 0, 0], p1_m = [0, 0, 0.1], radius_m = 0.04 }   # tool frame
    start = { joints_deg = [...] }   # or { joints_rad = [...] } or a pose:
    goal = { position_m = [x, y, z], tool = "down", yaw_deg = 0, seed_deg = [...] }
    cycles = 3                       # instead of a goal, a program (see ssvplan.programs):
    [[robots.program]]               # targets in order, each with dwell_s, attach/detach, task_priority, speed
    [[zones]]                        # interference zones of mode interference_zones (see ssvplan.programs)

Simulation assumes ideal tracking (measured = commanded); the controller's cycle with measured states
is Planner.step(measured=...).
"""

from __future__ import annotations

import math
import re
import time
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Dict, Iterator, List, Optional, Sequence

import numpy as np

from . import _core
from .poses import pose_matrix, rpy_matrix, tool_down

MODES = ("ssv", "none", "zone_blocking", "stop_and_wait")
# Planner keys of a scenario come from the bound settings (one source of truth); the scenario gives
# cycle_time_s at its top level, and `preset` names the settings the others override.
_PLANNER_KEYS = (set(_core.PlannerSettings.setting_names) - {"cycle_time_s"}) | {"preset"}
_OBSTACLE_KEYS = {
    "plane": ("point_m", "normal"),
    "sphere": ("center_m", "radius_m"),
    "capsule": ("p0_m", "p1_m", "radius_m"),
    "box": ("center_m", "size_m", "rpy_deg"),
}


#: Longest cycle_time_s a scenario may give: a robot controller's cycle is 0.4-12 ms, and a value above this
#: is a unit mistake (milliseconds written as seconds).
MAX_CYCLE_TIME_S = 0.1
#: Most cycles one scenario run may take (duration_s / cycle_time_s): 11.1 h at 4 ms. The run keeps every
#: cycle's state in its log (about 0.5 kB a cycle for two robots), and the C++ loop counts cycles in an int.
MAX_SCENARIO_CYCLES = 10_000_000

_SCENARIO_KEYS = ("name", "description", "cycle_time_s", "duration_s", "planner", "obstacles", "robots", "zones")
_ROBOT_KEYS = ("name", "model", "base_position_m", "base_rpy_deg", "v_max_rad_s", "a_max_rad_s2", "task_priority",
               "tool_capsule", "start", "goal", "cycles", "program")
# Programs and interference zones (ssvplan.programs): the interlock is one more mode, on top of none.
INTERFERENCE_ZONES = "interference_zones"
_TARGET_KEYS = ("joints_deg", "joints_rad", "position_m", "tool", "yaw_deg", "seed_deg")


class ScenarioError(ValueError):
    """A scenario file that cannot be used; the message names the file and the field."""


@dataclass
class RobotSpec:
    name: str
    model: Any  # ssvplan.RobotModel
    start: np.ndarray
    goal: np.ndarray
    v_max: np.ndarray
    a_max: np.ndarray
    task_priority: int = 0
    program: Optional[List[Dict[str, Any]]] = None  # ssvplan.programs.parse_program entries; None: the goal
    cycles: int = 1
    program_fields: List[str] = field(default_factory=list)  # per entry: the target's key, for error messages


@dataclass
class Scenario:
    name: str
    path: Optional[Path]
    description: str
    cycle_time_s: float
    duration_s: float
    robots: List[RobotSpec]
    planner: Dict[str, Any]
    planner_by_mode: Dict[str, Dict[str, Any]] = field(default_factory=dict)
    obstacles: List[Any] = field(default_factory=list)          # ssvplan.Obstacle
    obstacle_tables: List[Dict[str, Any]] = field(default_factory=list)  # as read, for the logs
    zones: List[Any] = field(default_factory=list)  # ssvplan.Obstacle boxes: [[zones]]
    zone_tables: List[Dict[str, Any]] = field(default_factory=list)
    overrides: Dict[str, Any] = field(default_factory=dict)  # with_overrides(): what --set gave, for every mode

    def with_overrides(self, overrides: Dict[str, Any]) -> "Scenario":
        """A copy whose planner settings are `overrides` on top, for every mode."""
        from dataclasses import replace as dc_replace

        for key in overrides:
            if key not in _PLANNER_KEYS:
                raise ScenarioError(f"unknown planner setting '{key}' (known: {', '.join(sorted(_PLANNER_KEYS))})")
        if "mode" in overrides and overrides["mode"] not in MODES:
            hint = " (the vendors' interlock is a run mode: --mode interference_zones)" \
                if overrides["mode"] == INTERFERENCE_ZONES else ""
            raise ScenarioError(f"mode: expected one of {', '.join(MODES)}, got {overrides['mode']!r}{hint}")
        by_mode = {mode: {**table, **overrides} for mode, table in self.planner_by_mode.items()}
        return dc_replace(self, planner={**self.planner, **overrides}, planner_by_mode=by_mode,
                          overrides={**self.overrides, **overrides})

    def settings(self, mode: Optional[str] = None) -> Dict[str, Any]:
        """Planner settings for a mode: the [planner] table with [planner.<mode>] on top."""
        values = dict(self.planner)
        mode = mode or values.get("mode", "ssv")
        if mode == INTERFERENCE_ZONES:  # the vendors' interlock: no avoidance (none) and no guard
            own = self.planner_by_mode.get(mode, {})
            for key, off in (("guard", False), ("mode", "none")):
                if key in own and own[key] != off and self.overrides.get(key) != own[key]:
                    # Asked for in the mode's own table, it was dropped silently (--set, for every mode, is
                    # not: the CLI refuses it when interference_zones is the only mode run).
                    raise ScenarioError(
                        f"planner.{mode}.{key}: mode 'interference_zones' runs without avoidance and without the "
                        f"guard (the zones alone sequence the robots), so {key} = {own[key]!r} cannot apply to it")
            values.update(self.planner_by_mode.get("none", {}))
            values.update(self.planner_by_mode.get(mode, {}))
            values.update(mode="none", guard=False)
            return values
        if mode not in MODES:
            raise ScenarioError(f"mode: expected one of {', '.join(MODES)}, got '{mode}'")
        values.update(self.planner_by_mode.get(mode, {}))
        values["mode"] = mode
        return values


def _require(table: Dict[str, Any], key: str, where: str) -> Any:
    if key not in table:
        raise ScenarioError(f"{where}: missing required field '{key}'")
    return table[key]


def _table(value: Any, where: str) -> Dict[str, Any]:
    if not isinstance(value, dict):
        raise ScenarioError(f"{where}: expected a table, got {value!r}")
    return value


def _known_keys(table: Dict[str, Any], known: Sequence[str], where: str) -> None:
    for key in table:
        if key not in known:
            raise ScenarioError(f"{where}: unknown field '{key}' (known: {', '.join(sorted(known))})")


def _string(value: Any, where: str) -> str:
    if not isinstance(value, str) or not value:
        raise ScenarioError(f"{where}: expected a non-empty string, got {value!r}")
    return value


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _number(value: Any, where: str, positive: bool = False, non_negative: bool = False) -> float:
    if not _is_number(value):
        raise ScenarioError(f"{where}: expected a finite number, got {value!r}")
    try:
        number = float(value)
    except OverflowError:
        raise ScenarioError(f"{where}: expected a finite number, got {value!r}") from None
    if not math.isfinite(number):
        raise ScenarioError(f"{where}: expected a finite number, got {value!r}")
    if positive and number <= 0:
        raise ScenarioError(f"{where}: must be > 0, got {value}")
    if non_negative and number < 0:
        raise ScenarioError(f"{where}: must be >= 0, got {value}")
    return number


def _integer(value: Any, where: str) -> int:
    # The planner stores C++ ints.
    if isinstance(value, bool) or not isinstance(value, int) or not -(2**31) <= value < 2**31:
        raise ScenarioError(f"{where}: expected an integer, got {value!r}")
    return value


def _vector(value: Any, where: str, length: Optional[int] = None) -> np.ndarray:
    expected = f"{length} numbers" if length is not None else "a list of numbers"
    if not isinstance(value, (list, tuple)) or not all(_is_number(v) for v in value):
        raise ScenarioError(f"{where}: expected {expected}, got {value!r}")
    if length is not None and len(value) != length:
        raise ScenarioError(f"{where}: expected {expected}, got {value!r}")
    try:
        array = np.asarray(value, dtype=float)
    except OverflowError:
        raise ScenarioError(f"{where}: contains NaN or infinite values") from None
    if array.ndim != 1:
        raise ScenarioError(f"{where}: expected {expected}, got {value!r}")
    if not np.all(np.isfinite(array)):
        raise ScenarioError(f"{where}: contains NaN or infinite values")
    return array


# An angle this large keeps no precision in its orientation (its spacing passes 1e-12 rad near 6e3 rad).
MAX_ANGLE_DEG = 360000.0
# The C++ core's bound on every coordinate and radius (kMaxCoordinate in capsule.hpp): beyond it the
# distance queries could overflow, so the core refuses it; the loader names the field first.
MAX_COORDINATE_M = 2.0**101


def _metres(value: Any, where: str, length: Optional[int] = 3) -> np.ndarray:
    """A vector of metres (_vector) within MAX_COORDINATE_M of the origin in every coordinate."""
    array = _vector(value, where, length)
    _check_coordinates(array, where)
    return array


def _check_coordinates(values: Any, where: str) -> None:
    big = np.nonzero(np.abs(np.atleast_1d(np.asarray(values, dtype=float))) >= MAX_COORDINATE_M)[0]
    if big.size:
        raise ScenarioError(f"{where}: {np.atleast_1d(values)[big[0]]:g} m is beyond 2^101 m (about 2.5e30), the "
                            "bound of every coordinate and radius")


def _edges(value: Any, where: str) -> np.ndarray:
    """A box's edge lengths (m): half of each within MAX_COORDINATE_M, as the core bounds a box's half
    extents."""
    size = _vector(value, where, 3)
    big = np.nonzero(np.abs(size) / 2 >= MAX_COORDINATE_M)[0]
    if big.size:
        raise ScenarioError(f"{where}: half the edge {size[big[0]]:g} m is beyond 2^101 m (about 2.5e30), the "
                            "bound of every coordinate and radius")
    return size


def _angles_deg(value: Any, where: str, length: Optional[int] = None) -> np.ndarray:
    """Angles given in degrees, returned in radians; each within +-MAX_ANGLE_DEG (1000 turns)."""
    degrees = _vector(value, where, length)
    _check_angles(degrees, where, MAX_ANGLE_DEG, "deg")
    return np.radians(degrees)


def _check_angles(values: np.ndarray, where: str, bound: float, unit: str) -> None:
    big = np.nonzero(np.abs(values) > bound)[0]
    if big.size:
        raise ScenarioError(
            f"{where}: angle {float(values[int(big[0])]):g} {unit} is beyond +-{bound:g} {unit} (1000 turns), where an "
            "orientation keeps no precision"
        )


def _limits(value: Any, where: str, model: Any, own: Any, fallback: np.ndarray) -> np.ndarray:
    """A robot's v_max_rad_s or a_max_rad_s2: the fallback when not given; a number for the revolute joints,
    capped at the model's `own` limit (a prismatic joint keeps that limit, see robots.joint_limits); a list
    for every joint, none above the model's own."""
    n = model.num_joints
    if value is None:
        limits = np.asarray(fallback, dtype=float)
        missing = [model.joint_names[j] for j in range(min(n, limits.size)) if not np.isfinite(limits[j])]
        if missing:
            raise ScenarioError(f"{where}: not given, and joint '{missing[0]}' of model '{model.name}' has no limit of "
                                "its own (no or a zero URDF velocity limit, no a_max in the description): give "
                                f"{where.rsplit('.', 1)[-1]} (a number for the revolute joints, or a list)")
        return limits
    if _is_number(value):
        from .robots import joint_limits

        try:
            return joint_limits(model, _number(value, where, positive=True), own, where)
        except ValueError as error:
            raise ScenarioError(str(error)) from None
    array = _vector(value, where, n)
    if np.any(array <= 0):
        raise ScenarioError(f"{where}: every value must be > 0")
    from .robots import joint_limits

    try:
        return joint_limits(model, array, own, where)  # refuses a value above the robot's own limit
    except ValueError as error:
        raise ScenarioError(str(error)) from None


def _joints_deg(value: Any, model: Any, where: str) -> np.ndarray:
    """A joint vector in the units a pendant shows (joints_deg, seed_deg): degrees for a revolute joint,
    metres for a prismatic one (a track); returned in radians and metres."""
    values = _vector(value, where, model.num_joints)
    prismatic = np.array([kind == "prismatic" for kind in model.joint_types], dtype=bool)
    _check_angles(np.where(prismatic, 0.0, values), where, MAX_ANGLE_DEG, "deg")
    _check_coordinates(np.where(prismatic, values, 0.0), where)
    return np.where(prismatic, values, np.radians(values))


def _joint_text(model: Any, j: int, value: float) -> str:
    """A joint's value with its unit: degrees for a revolute joint, metres for a prismatic one."""
    if model.joint_types[j] == "prismatic":
        return f"{value:.4f} m"
    return f"{math.degrees(value):.2f} deg"


def obstacle_contact(model: Any, q: np.ndarray, obstacles: Sequence[Any]) -> Optional[str]:
    """The first moving capsule of `model` at q in contact with an obstacle ("capsule 'c' is in contact with
    obstacle 'o' (clearance -3.0 mm)"), or None. Fixed capsules rest on the robot's mounting
    (RobotModel.capsule_fixed, as the planner reads them)."""
    if not obstacles:
        return None
    segments, radii = model.capsules(q)
    segments, radii = np.asarray(segments), np.asarray(radii)
    moving = np.nonzero(~np.asarray(model.capsule_fixed, dtype=bool))[0]
    names = list(model.capsule_names)
    for obstacle in obstacles:
        for c in moving:
            clearance = obstacle.clearance(segments[c, 0], segments[c, 1], float(radii[c])).clearance
            if clearance < 0.0:
                return (f"capsule '{names[c]}' is in contact with obstacle '{obstacle.name}' "
                        f"(clearance {1000 * clearance:.1f} mm)")
    return None


def _within_limits(model: Any, q: np.ndarray) -> bool:
    return bool(np.all(q >= np.asarray(model.lower) - 1e-9) and np.all(q <= np.asarray(model.upper) + 1e-9))


def _joint_target(spec: Any, model: Any, where: str, seed_default: np.ndarray,
                  obstacles: Sequence[Any] = ()) -> np.ndarray:
    """A joint vector from {joints_deg|joints_rad} or from a tool pose solved by IK. Without seed_deg, a
    pose whose first IK solution puts a capsule in contact with one of `obstacles` takes the first other
    solution found that does not (the tool-down seed's, then the closed-form solutions nearest the seed)."""
    if not isinstance(spec, dict):
        raise ScenarioError(f"{where}: expected a table such as {{ joints_deg = [...] }} or {{ position_m = [...] }}")
    _known_keys(spec, _TARGET_KEYS, where)
    if sum(key in spec for key in ("joints_deg", "joints_rad", "position_m")) > 1:
        raise ScenarioError(f"{where}: give one of joints_deg, joints_rad or position_m")
    if "position_m" not in spec:
        extra = next((key for key in ("tool", "yaw_deg", "seed_deg") if key in spec), None)
        if extra is not None:
            raise ScenarioError(f"{where}.{extra}: only with a position_m target (a joint target is exact: it would "
                                "be ignored)")
    n = model.num_joints
    if "joints_deg" in spec:
        q = _joints_deg(spec["joints_deg"], model, f"{where}.joints_deg")
    elif "joints_rad" in spec:
        q = _vector(spec["joints_rad"], f"{where}.joints_rad", n)
        _check_angles(q, f"{where}.joints_rad", math.radians(MAX_ANGLE_DEG), "rad")
    elif "position_m" in spec:
        position = _metres(spec["position_m"], f"{where}.position_m")
        tool = spec.get("tool", "down")
        if not isinstance(tool, str) or tool != "down":
            raise ScenarioError(f"{where}.tool: only 'down' is supported, got {tool!r}")
        yaw_deg = _number(spec.get("yaw_deg", 0.0), f"{where}.yaw_deg")
        _check_angles(np.array([yaw_deg]), f"{where}.yaw_deg", MAX_ANGLE_DEG, "deg")
        yaw = math.radians(yaw_deg)
        if "seed_deg" in spec:
            seed = _joints_deg(spec["seed_deg"], model, f"{where}.seed_deg")
        else:
            seed = seed_default
        target = pose_matrix(position, tool_down(yaw))
        q, ok, residual = model.ik(target, seed)
        retry = None
        if "seed_deg" not in spec and (not ok or obstacle_contact(model, q, obstacles) is not None):
            # The default seed (zeros, or the previous target) failed or ended in contact: the robot's
            # elbow-up tool-down seed turned towards the point, which any robot has (robots.tool_down_seed).
            from .robots import tool_down_seed

            local = np.linalg.inv(np.asarray(model.base_pose)) @ np.append(position, 1.0)
            try:
                retry = tool_down_seed(model, local[:3])
            except ValueError:
                retry = None
        if retry is not None and not ok:
            q, ok, residual = model.ik(target, retry)
        elif retry is not None:
            q_retry, ok_retry, _ = model.ik(target, retry)
            if ok_retry and _within_limits(model, q_retry) and obstacle_contact(model, q_retry, obstacles) is None:
                q = q_retry
        if "seed_deg" not in spec and model.ik_kind == "opw" and (
                not ok or obstacle_contact(model, q, obstacles) is not None):
            # The numeric IK started where no descent leads (an arm on a ceiling or a wall, whose tool-down
            # seed is a floor robot's), or its solution is in contact: the closed-form solution within the
            # limits nearest to the seed, the first one clear of the obstacles if any is.
            solutions = [np.asarray(row, dtype=float) for row in model.ik_solutions(target, seed)]
            clear = [row for row in solutions if obstacle_contact(model, row, obstacles) is None]
            if clear or (solutions and not ok):
                q, ok = (clear or solutions)[0], True
        if not ok:
            hint = ""
            if "seed_deg" in spec:
                hint = (f" from seed_deg {np.round(np.degrees(seed), 1).tolist()} (without seed_deg the robot's "
                        "tool-down seed is tried too)")
            elif model.ik_kind == "opw":
                hint = ", and the closed-form IK has no solution within the joint limits"
            raise ScenarioError(
                f"{where}: goal out of reach: IK of position {position.tolist()} m (tool down, yaw "
                f"{math.degrees(yaw):.1f} deg) did not converge{hint} (residual {residual})"
            )
    else:
        raise ScenarioError(f"{where}: expected joints_deg, joints_rad or position_m")
    lower, upper = np.asarray(model.lower), np.asarray(model.upper)
    bad = np.nonzero((q < lower - 1e-9) | (q > upper + 1e-9))[0]
    if bad.size:
        j = int(bad[0])
        raise ScenarioError(
            f"{where}: joint {model.joint_names[j]} = {_joint_text(model, j, q[j])} is outside its limits "
            f"[{_joint_text(model, j, lower[j])}, {_joint_text(model, j, upper[j])}]"
        )
    return np.asarray(q, dtype=float)


def load_scenario(path: "str | Path") -> Scenario:
    """Reads and checks a scenario TOML file; ScenarioError (a ValueError) names the file and field."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as error:
        raise ScenarioError(f"{path}: cannot read the scenario file ({error.strerror})") from None
    except UnicodeDecodeError as error:
        raise ScenarioError(f"{path}: not valid TOML: not UTF-8 text ({error.reason} at byte {error.start})") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise ScenarioError(f"{path}: not valid TOML: {error}") from None
    except RecursionError:  # tomllib parses nested arrays and inline tables recursively
        raise ScenarioError(f"{path}: not valid as a scenario: arrays or tables nested too deeply") from None
    return scenario_from_dict(data, path)


def scenario_from_dict(data: Dict[str, Any], path: "Optional[str | Path]" = None) -> Scenario:
    """A scenario from the tables of a parsed scenario file (``tomllib.load``): every value's type and range
    is checked, and a ScenarioError (a ValueError) names the field (and `path`, which also anchors relative
    robot description paths)."""
    from . import load_robot

    path = Path(path) if path is not None else None
    try:
        return _scenario_from_dict(_table(data, "scenario"), path, load_robot)
    except ScenarioError as error:
        if path is None:
            raise
        raise ScenarioError(f"{path}: {error}") from None


def _scenario_from_dict(data: Dict[str, Any], path: Optional[Path], load_robot: Callable[..., Any]) -> Scenario:
    _known_keys(data, _SCENARIO_KEYS, "scenario")
    cycle_time_s = _number(_require(data, "cycle_time_s", "scenario"), "cycle_time_s", positive=True)
    if cycle_time_s > MAX_CYCLE_TIME_S:
        raise ScenarioError(f"cycle_time_s: {cycle_time_s:g} s is longer than a controller's cycle (at most "
                            f"{MAX_CYCLE_TIME_S:g} s); it is in seconds: 0.004 for 4 ms")
    duration_s = _number(data.get("duration_s", 20.0), "duration_s", positive=True)
    if duration_s < cycle_time_s:
        raise ScenarioError(f"duration_s: {duration_s:g} s is shorter than one cycle (cycle_time_s {cycle_time_s:g} s)")
    cycles = math.ceil(duration_s / cycle_time_s)
    if cycles > MAX_SCENARIO_CYCLES:
        raise ScenarioError(
            f"duration_s: {duration_s:g} s at cycle_time_s {cycle_time_s:g} s is {cycles} cycles; at most "
            f"{MAX_SCENARIO_CYCLES} (the run logs every cycle)"
        )
    name = _string(data.get("name", path.stem if path else "scenario"), "name")
    description = data.get("description", "")
    if not isinstance(description, str):
        raise ScenarioError(f"description: expected a string, got {description!r}")
    planner_table = dict(_table(data.get("planner", {}), "planner"))
    by_mode = {}
    for mode in (*MODES, INTERFERENCE_ZONES):
        if isinstance(planner_table.get(mode), dict):
            by_mode[mode] = planner_table.pop(mode)
    for where, table in [("planner", planner_table), *((f"planner.{m}", t) for m, t in by_mode.items())]:
        for key in table:
            if key not in _PLANNER_KEYS:
                raise ScenarioError(f"{where}: unknown setting '{key}' (known: {', '.join(sorted(_PLANNER_KEYS))})")
    for table in [planner_table, *by_mode.values()]:
        _check_setting_types(table)
    for where, table in [("planner", planner_table), *((f"planner.{m}", t) for m, t in by_mode.items())]:
        # The zone box is checked here for every mode: the planner checks it only when zone_blocking runs,
        # which `--mode all` reaches after the other modes' runs.
        low = {**planner_table, **table}.get("zone_min")
        high = {**planner_table, **table}.get("zone_max")
        if low is not None and high is not None and not np.all(np.asarray(low, float) <= np.asarray(high, float)):
            raise ScenarioError(
                f"{where}.zone_min: must be <= zone_max on every axis, got {list(low)} and {list(high)}"
            )
    obstacles, obstacle_tables = _obstacles(data.get("obstacles", []))
    robots_table = _require(data, "robots", "scenario")
    if not isinstance(robots_table, list) or not robots_table:
        raise ScenarioError("robots: expected at least one [[robots]] table")
    robots = []
    for index, table in enumerate(robots_table):
        where = f"robots[{index}]"
        table = _table(table, where)
        _known_keys(table, _ROBOT_KEYS, where)
        robot_name = _string(table.get("name", f"robot{index}"), f"{where}.name")
        if "." in robot_name:
            raise ScenarioError(f"{where}.name: {robot_name!r} contains a '.', which separates a robot's name from its "
                                "capsule's in the summaries (\"A.link_2\")")
        where = f"robots[{index}] ('{robot_name}')"
        model_name = _string(_require(table, "model", where), f"{where}.model")
        position = _metres(table.get("base_position_m", [0, 0, 0]), f"{where}.base_position_m")
        rpy = _angles_deg(table.get("base_rpy_deg", [0, 0, 0]), f"{where}.base_rpy_deg", 3)
        base_pose = pose_matrix(position, rpy_matrix(*rpy))
        model_path = model_name
        if path is not None and ("/" in model_name or model_name.endswith(".toml")):
            model_path = str((path.parent / model_name).resolve())
        try:
            model = load_robot(model_path, base_pose=base_pose)
        except (ValueError, RuntimeError, OSError) as error:
            raise ScenarioError(
                f"{where}.model: unknown robot or unreadable description '{model_name}': {error}") from None
        tool = table.get("tool_capsule")
        if tool is not None:
            tool = _table(tool, f"{where}.tool_capsule")
            _known_keys(tool, ("p0_m", "p1_m", "radius_m"), f"{where}.tool_capsule")
            p0 = _metres(_require(tool, "p0_m", f"{where}.tool_capsule"), f"{where}.tool_capsule.p0_m")
            p1 = _metres(_require(tool, "p1_m", f"{where}.tool_capsule"), f"{where}.tool_capsule.p1_m")
            radius = _number(_require(tool, "radius_m", f"{where}.tool_capsule"), f"{where}.tool_capsule.radius_m",
                             non_negative=True)
            _check_coordinates(radius, f"{where}.tool_capsule.radius_m")
            model.set_tool_capsule(p0, p1, radius)
        n = model.num_joints
        v_max = _limits(table.get("v_max_rad_s"), f"{where}.v_max_rad_s", model, model.v_max, model.v_max)
        a_fallback = np.full(n, np.inf) if model.a_max is None else model.a_max
        a_max = _limits(table.get("a_max_rad_s2"), f"{where}.a_max_rad_s2", model, model.a_max, a_fallback)
        if not np.all(np.isfinite(a_max)):
            raise ScenarioError(f"{where}.a_max_rad_s2: required (the URDF has no acceleration limits)")
        seed = np.zeros(n)
        start = _joint_target(_require(table, "start", where), model, f"{where}.start", seed, obstacles)
        from .programs import parse_program

        program, cycles = parse_program(table, model, where, start, obstacles)
        if program is None:
            goal = _joint_target(_require(table, "goal", where), model, f"{where}.goal", start, obstacles)
        else:
            if "goal" in table:
                raise ScenarioError(f"{where}.goal: a robot with a program has no goal")
            goal = start
        priority = _integer(table.get("task_priority", 0), f"{where}.task_priority")
        fields = [next((k for k in ("joints_deg", "joints_rad", "position_m") if k in e), "joints")
                  for e in table.get("program", [])] if program is not None else []
        robots.append(RobotSpec(robot_name, model, start, goal, v_max, a_max, priority, program, cycles, fields))
    names = [r.name for r in robots]
    if len(set(names)) != len(names):
        raise ScenarioError(f"robots: names must be unique, got {names}")
    from .programs import parse_zones

    zones, zone_tables = parse_zones(data.get("zones", []))
    return Scenario(
        name=name,
        path=path,
        description=description,
        cycle_time_s=cycle_time_s,
        duration_s=duration_s,
        robots=robots,
        planner=planner_table,
        planner_by_mode=by_mode,
        obstacles=obstacles,
        obstacle_tables=obstacle_tables,
        zones=zones,
        zone_tables=zone_tables,
    )


def named_tables(tables: Any, section: str, default_name: str) -> Iterator["tuple[Dict[str, Any], str, str]"]:
    """Each table of a [[section]] list as (table, name, where): names non-empty strings, each used once
    (default_name + index when absent); `where` names the table in messages, "section[i] ('name')"."""
    if not isinstance(tables, list):
        raise ScenarioError(f"{section}: expected a list of [[{section}]] tables")
    names = set()
    for index, table in enumerate(tables):
        where = f"{section}[{index}]"
        if not isinstance(table, dict):
            raise ScenarioError(f"{where}: expected a table")
        name = table.get("name", f"{default_name}{index}")
        if not isinstance(name, str) or not name:
            raise ScenarioError(f"{where}.name: expected a non-empty string, got {name!r}")
        where = f"{section}[{index}] ('{name}')"
        if name in names:
            raise ScenarioError(f"{where}.name: used twice")
        names.add(name)
        yield table, name, where


def _obstacles(tables: Any) -> "tuple[List[Any], List[Dict[str, Any]]]":
    """[[obstacles]] tables -> ssvplan.Obstacle objects (and the tables, JSON-ready)."""
    out: List[Any] = []
    raw: List[Dict[str, Any]] = []
    for table, name, where in named_tables(tables, "obstacles", "obstacle"):
        kind = _require(table, "type", where)
        if not isinstance(kind, str) or kind not in _OBSTACLE_KEYS:
            raise ScenarioError(f"{where}.type: expected one of {', '.join(_OBSTACLE_KEYS)}, got {kind!r}")
        allowed = {"name", "type", *_OBSTACLE_KEYS[kind]}
        for key in table:
            if key not in allowed:
                known = ", ".join(sorted(allowed))
                raise ScenarioError(f"{where}: unknown field '{key}' for type '{kind}' (known: {known})")
        entry: Dict[str, Any] = {"name": name, "type": kind}
        try:
            if kind == "plane":
                point = _metres(_require(table, "point_m", where), f"{where}.point_m")
                normal = _vector(_require(table, "normal", where), f"{where}.normal", 3)
                if not np.linalg.norm(normal) > 1e-12:
                    raise ScenarioError(f"{where}.normal: must not be the zero vector")
                out.append(_core.Obstacle.plane(point, normal, name=name))
                entry.update(point_m=point.tolist(), normal=(normal / np.linalg.norm(normal)).tolist())
            elif kind == "sphere":
                center = _metres(_require(table, "center_m", where), f"{where}.center_m")
                radius = _number(_require(table, "radius_m", where), f"{where}.radius_m", non_negative=True)
                _check_coordinates(radius, f"{where}.radius_m")
                out.append(_core.Obstacle.sphere(center, radius, name=name))
                entry.update(center_m=center.tolist(), radius_m=radius)
            elif kind == "capsule":
                p0 = _metres(_require(table, "p0_m", where), f"{where}.p0_m")
                p1 = _metres(_require(table, "p1_m", where), f"{where}.p1_m")
                radius = _number(_require(table, "radius_m", where), f"{where}.radius_m", non_negative=True)
                _check_coordinates(radius, f"{where}.radius_m")
                out.append(_core.Obstacle.capsule(p0, p1, radius, name=name))
                entry.update(p0_m=p0.tolist(), p1_m=p1.tolist(), radius_m=radius)
            else:
                center = _metres(_require(table, "center_m", where), f"{where}.center_m")
                size = _edges(_require(table, "size_m", where), f"{where}.size_m")
                if np.any(size <= 0):
                    raise ScenarioError(f"{where}.size_m: every edge length must be > 0, got {size.tolist()}")
                rpy = _vector(table.get("rpy_deg", [0, 0, 0]), f"{where}.rpy_deg", 3)
                _check_angles(rpy, f"{where}.rpy_deg", MAX_ANGLE_DEG, "deg")
                out.append(_core.Obstacle.box(center, size, rpy_matrix(*np.radians(rpy)), name=name))
                entry.update(center_m=center.tolist(), size_m=size.tolist(), rpy_deg=rpy.tolist())
        except ValueError as error:
            if isinstance(error, ScenarioError):
                raise
            raise ScenarioError(f"{where}: {error}") from None
        raw.append(entry)
    return out, raw


def _check_setting_types(values: Dict[str, Any]) -> None:
    """A planner setting of the wrong type or an unknown preset is a ScenarioError naming it: each value
    is tried on the bound PlannerSettings, whose setters check types (one source of truth)."""
    for key, value in values.items():
        if key == "fixed_order":
            if not (isinstance(value, (list, tuple)) and all(isinstance(v, str) for v in value)):
                raise ScenarioError(f"planner.fixed_order: expected a list of robot names, got {value!r}")
            continue
        if key == "preset":
            presets = _core.PlannerSettings.preset_names()
            if not isinstance(value, str) or value not in presets:
                raise ScenarioError(f"planner.preset: expected one of {presets}, got {value!r}")
            continue
        if isinstance(value, (list, tuple)) and not all(_is_number(v) for v in value):
            raise ScenarioError(f"planner.{key}: expected a list of numbers, got {value!r}")
        try:
            _core.PlannerSettings(**{key: value})
        except ValueError as error:
            raise ScenarioError(f"planner.{error}") from None


def check_modes(scenario: Scenario, modes: Sequence[Optional[str]]) -> None:
    """Builds the planner (or cell) of every mode once, so that a mode whose setup refuses the scenario
    (e.g. a target the guard could never reach, which only the guarded modes refuse) raises its
    ScenarioError before any mode runs."""
    from .programs import build_cell, is_cell

    for mode in modes:
        (build_cell if is_cell(scenario) or mode == INTERFERENCE_ZONES else build_planner)(scenario, mode)


def fixed_order_indices(values: Dict[str, Any], names: List[str]) -> List[int]:
    """planner.fixed_order (robot names) as robot indices; with priority_rule "fixed" every robot's name
    once (the core's message counted indices, which the scenario does not use)."""
    fixed = values.get("fixed_order", [])
    try:
        order = [names.index(name) for name in fixed]
    except ValueError:
        raise ScenarioError(f"planner.fixed_order: unknown robot name in {fixed} (robots: {names})") from None
    if values.get("priority_rule") == "fixed" and sorted(order) != list(range(len(names))):
        raise ScenarioError(f"planner.fixed_order: priority_rule 'fixed' needs every robot's name once, highest "
                            f"priority first (robots: {names}), got {fixed}")
    return order


def build_planner(scenario: Scenario, mode: Optional[str] = None) -> "_core.Planner":
    """The C++ Planner for the scenario in a mode (default: the scenario's)."""
    values = scenario.settings(mode)
    _check_setting_types(values)
    names = [r.name for r in scenario.robots]
    fixed_order = fixed_order_indices(values, names)
    kwargs = {k: v for k, v in values.items() if k not in ("fixed_order", "preset")}
    try:
        settings = _core.PlannerSettings(values.get("preset", "paper"), cycle_time_s=scenario.cycle_time_s,
                                         fixed_order=fixed_order, **kwargs)
    except ValueError as error:
        raise ScenarioError(f"planner.{error}") from None
    robots = [
        _core.PlannerRobot(r.model, r.start, r.goal, v_max=r.v_max, a_max=r.a_max, task_priority=r.task_priority,
                           name=r.name)
        for r in scenario.robots
    ]
    try:
        return _core.Planner(robots, settings, obstacles=scenario.obstacles)
    except ValueError as error:
        where = f"{scenario.path}: " if scenario.path is not None else ""
        raise ScenarioError(f"{where}{_scenario_fields(str(error), scenario, values['mode'])}") from None


def _scenario_fields(message: str, scenario: Optional[Scenario] = None, mode: Optional[str] = None) -> str:
    """A planner setup message in the scenario's names: "robot 0 'A': a_max[2] = ..." names the robot's
    table and its fields, "robots[0] ('A'): a_max_rad_s2[2] = ..."; "planner: KEY ..." names
    [planner.<mode>] where that table (not --set) gave KEY."""
    setting = re.match(r"planner: (\w+)(.*)", message, re.S)
    if setting is not None and scenario is not None and mode is not None:
        key = setting.group(1)
        if key in scenario.planner_by_mode.get(mode, {}) and key not in scenario.overrides:
            return f"planner.{mode}.{key}{setting.group(2)}"
    match = re.match(r"robot (\d+) '([^']*)': (.*)", message, re.S)
    if match is None:
        return message
    rest = re.sub(r"\bv_max\[", "v_max_rad_s[", match.group(3))
    rest = re.sub(r"\ba_max\[", "a_max_rad_s2[", rest)
    return f"robots[{match.group(1)}] ('{match.group(2)}'): {rest}"


@dataclass
class Run:
    """The log of one simulated run."""

    scenario: Scenario
    mode: str
    settings: Dict[str, Any]
    t: np.ndarray                  # (K,) s
    q: np.ndarray                  # (R, K, n) rad
    qd: np.ndarray
    qdd: np.ndarray
    tcp: np.ndarray                # (R, K, 3) m
    pair_clearance: List[np.ndarray]   # per robot pair: (K, na, nb) m
    pair_capsules: List[tuple]         # per robot pair: (names of a's capsules, names of b's)
    min_clearance: np.ndarray          # (K,) m, over all pairs
    obstacle_clearance: np.ndarray     # (R, K) m, per robot over its moving capsules and the obstacles
    obstacle_pair: np.ndarray          # (R, K, 2) capsule index, obstacle index (-1 without obstacles)
    at_goal: np.ndarray                # (R, K) bool
    events: List[tuple]                # (t, robot, event)
    step_time_s: np.ndarray            # (K,)
    snapshots: Dict[int, List[tuple]]  # cycle index -> per robot (segments, radii)
    v_max: np.ndarray                  # (R, n)
    a_max: np.ndarray
    cell: Optional[Dict[str, Any]] = None  # programs and zones: ssvplan.programs.cell_result and the cell log


def simulate(scenario: Scenario, mode: Optional[str] = None, progress: Optional[Callable[[float], None]] = None,
             snapshot_count: int = 6) -> Run:
    """Runs the planner until every robot rests at its goal or duration_s is over (the loop runs in C++,
    in chunks so that progress can be shown). Scenarios with programs or zones run on a Cell."""
    from .programs import is_cell, simulate_cell

    if is_cell(scenario) or mode == INTERFERENCE_ZONES:
        return simulate_cell(scenario, mode, progress, snapshot_count)
    planner = build_planner(scenario, mode)
    values = scenario.settings(mode)
    R = planner.robot_count
    max_cycles = int(math.ceil(scenario.duration_s / scenario.cycle_time_s))
    chunk = max(1, max_cycles // 20) if progress is not None else max_cycles
    logs = []
    done = 0
    while done < max_cycles:
        count = min(chunk, max_cycles - done)
        log = planner.run(count, stop_when_finished=True)
        if logs:  # the first state of a later chunk repeats the last state of the previous one
            log = {k: (v[1:] if _is_state_array(k) else v) for k, v in log.items()}
            log["pair_clearances"] = [m[1:] for m in log["pair_clearances"]]
        logs.append(log)
        done += len(log["status"])
        if progress is not None:
            progress(done / max_cycles)
        if len(log["status"]) < count or (len(log["status"]) and log["status"][-1] == _FINISHED):
            break
    if any(np.any(log["status"] == _INVALID) for log in logs):
        raise RuntimeError("planner step failed (invalid input: non-finite state)")

    def cat(key: str) -> np.ndarray:
        return np.concatenate([log[key] for log in logs])

    t = cat("t")
    pair_clearance = [np.concatenate([log["pair_clearances"][p] for log in logs]) for p in range(planner.pair_count)]
    names = planner.robot_names
    events: List[tuple] = []
    for flag in ("yielded", "modified", "waiting", "braking"):
        values_flag = cat(flag)
        for i in range(R):
            column = values_flag[:, i].astype(int)
            changes = np.nonzero(np.diff(np.concatenate([[0], column])))[0]
            for k in changes:
                events.append((float(t[k]), names[i], flag if column[k] else f"end {flag}"))
    events.sort()
    q = np.transpose(cat("q"), (1, 0, 2))
    K = len(t)
    pick = np.unique(np.linspace(0, K - 1, snapshot_count).round().astype(int))
    snapshots = {}
    for k in pick:
        snapshots[int(k)] = [tuple(scenario.robots[i].model.capsules(q[i, k, : scenario.robots[i].model.num_joints]))
                             for i in range(R)]
    return Run(
        scenario=scenario,
        mode=values["mode"],
        settings={**values, **planner.settings.to_dict()},  # what the preset gave, too
        t=t,
        q=q,
        qd=np.transpose(cat("qd"), (1, 0, 2)),
        qdd=np.transpose(cat("qdd"), (1, 0, 2)),
        tcp=np.transpose(cat("tcp"), (1, 0, 2)),
        pair_clearance=pair_clearance,
        pair_capsules=[(planner.capsule_names(a), planner.capsule_names(b)) for a, b in planner.pairs],
        min_clearance=cat("min_clearance"),
        obstacle_clearance=cat("obstacle_clearance").T,
        obstacle_pair=np.transpose(cat("obstacle_pair"), (1, 0, 2)),
        at_goal=cat("at_goal").T,
        events=events,
        step_time_s=cat("step_time_s"),
        snapshots=snapshots,
        v_max=padded_limits([planner.v_max(i) for i in range(R)]),
        a_max=padded_limits([planner.a_max(i) for i in range(R)]),
    )


def padded_limits(limits: Sequence[Any]) -> np.ndarray:
    """Per-robot joint limits as one (R, n) array, n the most joints of any robot (as the run's q): a robot
    with fewer joints is padded with inf (its padded joints rest at 0, and 0 / inf is 0 in the limit ratios)."""
    n = max(len(v) for v in limits)
    out = np.full((len(limits), n), np.inf)
    for i, v in enumerate(limits):
        out[i, : len(v)] = v
    return out


_FINISHED = _core.PlannerStatus.finished
_INVALID = _core.PlannerStatus.invalid_input
_STATE_KEYS = {"t", "q", "qd", "qdd", "tcp", "min_clearance", "at_goal", "obstacle_clearance", "obstacle_pair"}


def _is_state_array(key: str) -> bool:
    """Arrays with one row per state (the first row of a later chunk repeats the last of the previous)."""
    return key in _STATE_KEYS


def _polyline_distance(points: np.ndarray, path: np.ndarray) -> np.ndarray:
    """Distance of each point to the polyline `path` (both (K, 3))."""
    if len(path) == 1:
        return np.linalg.norm(points - path[0], axis=1)
    a, b = path[:-1], path[1:]
    d = b - a
    dd = np.maximum((d * d).sum(axis=1), 1e-300)
    out = np.empty(len(points))
    for k, p in enumerate(points):
        s = np.clip(((p - a) * d).sum(axis=1) / dd, 0.0, 1.0)
        out[k] = np.min(np.linalg.norm(a + s[:, None] * d - p, axis=1))
    return out


def summarize(run: Run, reference: Optional[Run] = None) -> Dict[str, Any]:
    """summary.json content; `reference` is the no-avoidance run for path_deviation_m."""
    R = run.q.shape[0]
    goal_time = []
    for i in range(R):
        flags = run.at_goal[i]
        # Reached = at the goal from some sample to the end of the run.
        if flags[-1]:
            not_at = np.nonzero(~flags)[0]
            first = int(not_at[-1] + 1) if not_at.size else 0
            goal_time.append(float(run.t[first]))
        else:
            goal_time.append(None)
    reached = [g is not None for g in goal_time]
    min_index = int(np.nanargmin(run.min_clearance))
    best_pair, best_value = None, math.inf
    for p, matrix in enumerate(run.pair_clearance):
        k = matrix[min_index]
        if k.size and np.nanmin(k) < best_value:  # nan: a cell's empty tool slot
            x, y = np.unravel_index(np.nanargmin(k), k.shape)
            names_a, names_b = run.pair_capsules[p]
            best_pair = [f"{run.scenario.robots[_pair_robots(R)[p][0]].name}.{names_a[x]}",
                         f"{run.scenario.robots[_pair_robots(R)[p][1]].name}.{names_b[y]}"]
            best_value = float(np.nanmin(k))
    vel_ratio = float(np.max(np.abs(run.qd) / run.v_max[:, None, :]))
    acc_ratio = float(np.max(np.abs(run.qdd) / run.a_max[:, None, :]))
    deviation = [0.0] * R
    if reference is not None:
        deviation = [float(np.max(_polyline_distance(run.tcp[i], reference.tcp[i]))) for i in range(R)]
    steps = run.step_time_s[np.isfinite(run.step_time_s)] * 1e6
    obstacle_min, obstacle_pair = None, None
    if run.scenario.obstacles and run.obstacle_clearance.size:
        i, k = np.unravel_index(int(np.argmin(run.obstacle_clearance)), run.obstacle_clearance.shape)
        obstacle_min = float(run.obstacle_clearance[i, k])
        capsule, obstacle = (int(v) for v in run.obstacle_pair[i, k])
        robot = run.scenario.robots[int(i)]
        obstacle_pair = [f"{robot.name}.{robot.model.capsule_names[capsule]}", run.scenario.obstacles[obstacle].name]
    summary = {
        "scenario": run.scenario.name,
        "mode": run.mode,
        "min_clearance_m": float(np.nanmin(run.min_clearance)),
        # None with no robot pair (one robot: the clearance is +inf, written null, and has no time).
        "min_clearance_time_s": float(run.t[min_index]) if np.isfinite(run.min_clearance[min_index]) else None,
        "min_clearance_pair": best_pair,
        "collision": bool(np.nanmin(run.min_clearance) < 0.0),
        "min_obstacle_clearance_m": obstacle_min,
        "min_obstacle_clearance_pair": obstacle_pair,
        "obstacle_collision": bool(obstacle_min is not None and obstacle_min < 0.0),
        "goal_reached": reached,
        "goal_time_s": goal_time,
        "makespan_s": max(goal_time) if all(reached) else None,
        "max_velocity_ratio": vel_ratio,
        "max_acceleration_ratio": acc_ratio,
        "path_deviation_m": deviation,
        "step_time_us": {
            "mean": float(np.mean(steps)) if steps.size else None,
            "p99": float(np.percentile(steps, 99)) if steps.size else None,
            "max": float(np.max(steps)) if steps.size else None,
        },
        "cycles": int(len(run.t) - 1),
        "cycle_time_s": run.scenario.cycle_time_s,
        "activation_margin_m": float(run.settings.get("activation_margin_m", 0.0)),
        "robots": [r.name for r in run.scenario.robots],
        "events": len(run.events),
    }
    if run.cell is not None:
        from .programs import cell_summary

        summary.update(cell_summary(run))
    return summary


def _pair_robots(R: int) -> List[tuple]:
    return [(a, b) for a in range(R) for b in range(a + 1, R)]


def write_log(run: Run, path: Path) -> None:
    """trajectory.npz: t, q, qd, qdd, tcp, per-pair capsule clearances, robot-obstacle clearances, events,
    the obstacles as JSON (obstacles_json, the scenario's [[obstacles]] tables), and per robot the
    world-frame capsules of every cycle (see capsule_log) from which the replay is drawn."""
    import json

    arrays: Dict[str, Any] = {
        "t": run.t,
        "q": run.q,
        "qd": run.qd,
        "qdd": run.qdd,
        "tcp": run.tcp,
        "min_clearance": run.min_clearance,
        "step_time_s": run.step_time_s,
        "robot_names": np.array([r.name for r in run.scenario.robots]),
        # q, qd, qdd are padded with zeros to the most joints of any robot: each robot's own count.
        "num_joints": np.array([r.model.num_joints for r in run.scenario.robots], dtype=np.int64),
        "event_time_s": np.array([e[0] for e in run.events], dtype=float),
        "event_robot": np.array([e[1] for e in run.events], dtype=str),
        "event": np.array([e[2] for e in run.events], dtype=str),
        "obstacle_clearance": run.obstacle_clearance,
        "obstacles_json": np.array(json.dumps(run.scenario.obstacle_tables)),
    }
    for p, (a, b) in enumerate(_pair_robots(run.q.shape[0])):
        na, nb = run.pair_capsules[p]
        key = f"clearance_{run.scenario.robots[a].name}_{run.scenario.robots[b].name}"
        arrays[key] = run.pair_clearance[p]
        arrays[key + "_capsules_a"] = np.array(na)
        arrays[key + "_capsules_b"] = np.array(nb)
    arrays["title"] = np.array(f"{run.scenario.name} ({run.mode})")
    arrays.update(capsule_log(run))
    if run.cell is not None:
        from .programs import cell_arrays

        arrays.update(cell_arrays(run))
    np.savez_compressed(path, **arrays)


def capsule_log(run: Run) -> Dict[str, np.ndarray]:
    """Per robot, every capsule (tool included) at every logged cycle, for the replay:
    ``capsules_<name>`` float32 (K, C, 7) = [p0 xyz, p1 xyz, radius] in metres, world frame, and
    ``capsule_names_<name>`` (C,). In a cell the tool slot is the tool held at that state (a workpiece
    between attach and detach); NaN while a robot that has a tool slot holds none."""
    arrays: Dict[str, np.ndarray] = {}
    K = len(run.t)
    tools = run.cell.get("tool_capsule") if run.cell is not None else None  # (R, K, 7) flange frame
    for i, robot in enumerate(run.scenario.robots):
        model = robot.model
        n = model.num_joints
        names = list(model.capsule_names)
        has_tool = bool(names) and names[-1] == "tool"  # the core names the tool capsule 'tool'
        links = len(names) - 1 if has_tool else len(names)
        held = tools[i] if tools is not None else None
        if held is not None and not has_tool:
            names.append("tool")  # the cell log's tool slot (NaN while none is held), as in its pair matrices
        out = np.full((K, len(names), 7), np.nan, dtype=np.float32)
        for k in range(K):
            q = run.q[i, k, :n]
            segments, radii = model.capsules(q)
            out[k, :links, 0:6] = np.asarray(segments)[:links].reshape(links, 6)
            out[k, :links, 6] = radii[:links]
            if held is None:
                if links < len(names):
                    out[k, links, 0:6] = np.asarray(segments)[links].reshape(6)
                    out[k, links, 6] = radii[links]
            elif links < len(names) and np.isfinite(held[k, 6]):
                pose = model.fk(q)
                out[k, links, 0:3] = pose[:3, :3] @ held[k, 0:3] + pose[:3, 3]
                out[k, links, 3:6] = pose[:3, :3] @ held[k, 3:6] + pose[:3, 3]
                out[k, links, 6] = held[k, 6]
        arrays[f"capsules_{robot.name}"] = out
        arrays[f"capsule_names_{robot.name}"] = np.array(names)
    return arrays


def json_safe(value: Any) -> Any:
    """`value` with every infinite or NaN float as None (null): JSON has no such numbers, and strict
    parsers refuse Python's `Infinity` (a single robot's `min_clearance_m`, for instance, has no pair)."""
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    return value


def run_scenario(path: "str | Path", out: "str | Path", mode: Optional[str] = None, figures: bool = True,
                 progress: bool = False, overrides: Optional[Dict[str, Any]] = None,
                 replay: Optional[bool] = None) -> Dict[str, Any]:
    """Simulates one scenario in one mode (and without avoidance, for reference) and writes
    summary.json, trajectory.npz, the figures and replay.html into `out`. Returns the summary.

    `replay`: True writes replay.html (it needs the optional meshcat package, ``ssvplan[replay]``), False
    skips it, None writes it when meshcat is installed and otherwise says on stderr that it skipped it."""
    import json

    scenario = load_scenario(path)
    if overrides:
        scenario = scenario.with_overrides(overrides)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    bar = _Progress(f"{scenario.name} [{mode or scenario.settings()['mode']}]") if progress else None
    started = time.perf_counter()
    run = simulate(scenario, mode, progress=bar)
    reference = run if run.mode == "none" else simulate(scenario, "none")
    if bar:
        bar.done(time.perf_counter() - started)
    summary = summarize(run, reference)
    (out / "summary.json").write_text(json.dumps(json_safe(summary), indent=2, allow_nan=False) + "\n")
    write_log(run, out / "trajectory.npz")
    if figures:
        from . import plots

        plots.trajectory(run, reference, out / "trajectory.png")
        if run.pair_clearance:  # a robot pair to draw (one robot alone has none)
            plots.distance(run, out / "distance.png")
        plots.profiles(run, out / "profiles.png")
        plots.snapshots(run, out / "snapshots.png")
        if run.cell is not None:
            from .cell_plots import gantt

            gantt(run, out / "gantt.png")
    if replay is not False:
        from .replay import replay_available, write_replay_from_npz

        if replay or replay_available():
            write_replay_from_npz(out)
        else:
            import sys

            sys.stderr.write(f"{out}: replay.html skipped: it needs meshcat (pip install 'ssvplan[replay]')\n")
    return summary


class _Progress:
    """A run's progress on stderr, as a tqdm bar fed with the fractions simulate() reports."""

    def __init__(self, label: str) -> None:
        import sys

        from tqdm import tqdm

        self._bar = tqdm(total=1.0, desc=label, file=sys.stderr, leave=True, dynamic_ncols=True,
                         bar_format="{desc} |{bar}| {percentage:5.1f}% [{elapsed}]{postfix}")

    def __call__(self, fraction: float) -> None:
        self._bar.n = min(max(fraction, 0.0), 1.0)
        self._bar.refresh()

    def done(self, seconds: float) -> None:
        self._bar.n = 1.0
        self._bar.set_postfix_str(f"done in {seconds:.2f} s", refresh=False)
        self._bar.close()
