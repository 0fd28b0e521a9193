"""Robot programs and interference zones in scenarios: their schema, the cell simulation and its metrics.

Inside a ``[[robots]]`` table::

    cycles = 3                      # the program runs this many times
    [[robots.program]]              # one table per target, in order
    position_m = [x, y, z]          # or joints_deg / joints_rad; tool = "down", yaw_deg, seed_deg as for goal
    dwell_s = 0.3                   # rest at the target (s)
    attach = { p0_m = [0, 0, 0], p1_m = [0, 0, 0.15], radius_m = 0.04 }   # pick: workpiece in the tool frame
    detach = true                   # place: the tool capsule comes back
    task_priority = 1               # after the dwell (default: +1 while a workpiece is held)
    speed = 0.5                     # speed override (0, 1] of the motion to this target

and at the top level::

    [[zones]]                       # interference zones (oriented boxes) of mode interference_zones
    name = "exchange"
    center_m = [x, y, z]
    size_m = [x, y, z]
    rpy_deg = [0, 0, 0]

A robot without a program keeps its ``goal``. Mode ``interference_zones`` is the vendors' interlock: no
avoidance (mode none, no guard), every motion requests the zones it can touch and waits until they are
granted. The other modes run the same programs with their own avoidance and ignore the zones.
"""

from __future__ import annotations

import math
import re
from typing import Any, Callable, Dict, List, Optional, Sequence

import numpy as np

from . import _core

INTERFERENCE_ZONES = "interference_zones"
ZONE_KEYS = ("name", "center_m", "size_m", "rpy_deg")
_ENTRY_KEYS = ("joints_deg", "joints_rad", "position_m", "tool", "yaw_deg", "seed_deg", "dwell_s", "attach", "detach",
               "task_priority", "speed")
_TARGET_FIELDS = ("joints_deg", "joints_rad", "position_m", "tool", "yaw_deg", "seed_deg")
CELL_STATES = ("moving", "dwelling", "waiting_for_zone", "done", "no_program", "waiting_for_target")


def parse_zones(tables: Any) -> "tuple[List[Any], List[Dict[str, Any]]]":
    """[[zones]] tables -> Obstacle.box shapes (and the tables, JSON-ready)."""
    from .scenario import (
        MAX_ANGLE_DEG,
        ScenarioError,
        _check_angles,
        _edges,
        _known_keys,
        _metres,
        _vector,
        named_tables,
        rpy_matrix,
    )

    out: List[Any] = []
    raw: List[Dict[str, Any]] = []
    for table, name, where in named_tables(tables, "zones", "zone"):
        _known_keys(table, ZONE_KEYS, where)
        for key in ("center_m", "size_m"):
            if key not in table:
                raise ScenarioError(f"{where}: missing required field '{key}'")
        center = _metres(table["center_m"], f"{where}.center_m")
        size = _edges(table["size_m"], f"{where}.size_m")
        if np.any(size <= 0):
            raise ScenarioError(f"{where}.size_m: every edge length must be > 0, got {size.tolist()}")
        rpy = _vector(table.get("rpy_deg", [0, 0, 0]), f"{where}.rpy_deg", 3)
        _check_angles(rpy, f"{where}.rpy_deg", MAX_ANGLE_DEG, "deg")
        out.append(_core.Obstacle.box(center, size, rpy_matrix(*np.radians(rpy)), name=name))
        raw.append({"name": name, "type": "box", "center_m": center.tolist(), "size_m": size.tolist(),
                    "rpy_deg": rpy.tolist()})
    return out, raw


def parse_program(table: Dict[str, Any], model: Any, where: str, start: np.ndarray,
                  obstacles: Sequence[Any]) -> "tuple[Optional[List[Dict[str, Any]]], int]":
    """A robot's ``program`` and ``cycles`` -> (entries, cycles); entries None without a program. Every
    error is a ScenarioError naming the robot, the entry and the field."""
    from .scenario import (
        ScenarioError,
        _check_coordinates,
        _integer,
        _joint_target,
        _known_keys,
        _metres,
        _number,
        _table,
        obstacle_contact,
    )

    cycles = 1
    if "cycles" in table:
        cycles = _integer(table["cycles"], f"{where}.cycles")
        if cycles < 1:
            raise ScenarioError(f"{where}.cycles: must be >= 1, got {cycles}")
    if "program" not in table:
        if "cycles" in table:
            raise ScenarioError(f"{where}.cycles: needs a program ([[robots.program]])")
        return None, 1
    program = table["program"]
    if not isinstance(program, list) or not program:
        raise ScenarioError(f"{where}.program: must not be empty (one [[robots.program]] table per target)")
    entries: List[Dict[str, Any]] = []
    seed = np.asarray(start, dtype=float)
    for k, raw in enumerate(program):
        at = f"{where}.program[{k}]"
        entry_table = _table(raw, at)
        _known_keys(entry_table, _ENTRY_KEYS, at)
        target = {key: entry_table[key] for key in _TARGET_FIELDS if key in entry_table}
        field = next((key for key in ("joints_deg", "joints_rad", "position_m") if key in target), None)
        if field is None:
            raise ScenarioError(f"{at}: a target is required: joints_deg, joints_rad or position_m")
        try:
            q = _joint_target(target, model, at, seed, obstacles)
        except ScenarioError as error:
            message = str(error)
            if message.startswith(f"{at}: "):  # name the field of the target
                message = f"{at}.{field}: {message[len(at) + 2:]}"
            raise ScenarioError(message) from None
        seed = q
        dwell = _number(entry_table.get("dwell_s", 0.0), f"{at}.dwell_s", non_negative=True)
        speed = _number(entry_table.get("speed", 1.0), f"{at}.speed")
        if not 0.0 < speed <= 1.0:
            raise ScenarioError(f"{at}.speed: must be in (0, 1], got {speed}")
        attach = None
        if "attach" in entry_table:
            a = _table(entry_table["attach"], f"{at}.attach")
            _known_keys(a, ("p0_m", "p1_m", "radius_m"), f"{at}.attach")
            for key in ("p0_m", "p1_m", "radius_m"):
                if key not in a:
                    raise ScenarioError(f"{at}.attach: missing required field '{key}'")
            attach = (_metres(a["p0_m"], f"{at}.attach.p0_m"), _metres(a["p1_m"], f"{at}.attach.p1_m"),
                      _number(a["radius_m"], f"{at}.attach.radius_m", positive=True))
            _check_coordinates(attach[2], f"{at}.attach.radius_m")
        detach = entry_table.get("detach", False)
        if not isinstance(detach, bool):
            raise ScenarioError(f"{at}.detach: expected true or false, got {detach!r}")
        if detach and attach is not None:
            raise ScenarioError(f"{at}.detach: an entry either attaches or detaches")
        priority = None
        if "task_priority" in entry_table:
            priority = _integer(entry_table["task_priority"], f"{at}.task_priority")
        contact = obstacle_contact(model, q, obstacles)
        if contact is not None:
            raise ScenarioError(f"{at}.{field}: {contact}")
        entries.append({"q": q, "dwell_s": dwell, "attach": attach, "detach": detach, "task_priority": priority,
                        "speed": speed})
    # A detach that never has a workpiece to put down: none is held there in the first cycle, nor (with
    # cycles > 1) in the cycles after, which start from the last entry's state.
    held, empty_detach = False, [True] * len(entries)
    for _ in range(2 if cycles > 1 else 1):
        for k, e in enumerate(entries):
            if e["detach"]:
                empty_detach[k] = empty_detach[k] and not held
                held = False
            elif e["attach"] is not None:
                held = True
    k = next((k for k, e in enumerate(entries) if e["detach"] and empty_detach[k]), None)
    if k is not None:
        raise ScenarioError(f"{where}.program[{k}].detach: the robot holds no workpiece there (no attach = {{ p0_m, "
                            "p1_m, radius_m } before it, in any cycle), so there is nothing to detach")
    return entries, cycles


def cell_modes(scenario: Any) -> List[str]:
    """Every mode a scenario runs in with `--mode all`: the planner modes, and with zones the interlock."""
    from .scenario import MODES

    return [*MODES, INTERFERENCE_ZONES] if scenario.zones else list(MODES)


def is_cell(scenario: Any) -> bool:
    """Programs or zones: the scenario runs on a Cell."""
    return bool(scenario.zones) or any(r.program is not None for r in scenario.robots)


def build_cell(scenario: Any, mode: Optional[str] = None) -> Any:
    """The C++ Cell (a Planner running the programs) for the scenario in a mode."""
    from .scenario import ScenarioError, _check_setting_types, fixed_order_indices

    mode = mode or scenario.settings()["mode"]
    if mode == INTERFERENCE_ZONES and not scenario.zones:
        raise ScenarioError(f"{scenario.path or 'scenario'}: mode 'interference_zones' needs [[zones]] tables (the "
                            "interlocked regions); without them nothing is interlocked and the robots would run as in "
                            "'none'")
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
    robots, programs = [], []
    for r in scenario.robots:
        goal = r.goal if r.program is None else r.start
        robots.append(_core.PlannerRobot(r.model, r.start, goal, v_max=r.v_max, a_max=r.a_max,
                                         task_priority=r.task_priority, name=r.name))
        targets = [] if r.program is None else [
            _core.ProgramTarget(e["q"], dwell_s=e["dwell_s"], attach=e["attach"], detach=e["detach"],
                                task_priority=e["task_priority"], speed=e["speed"]) for e in r.program]
        programs.append(_core.RobotProgram(targets, r.cycles))
    try:
        return _core.Cell(robots, settings, scenario.obstacles, programs=programs, zones=scenario.zones,
                          interlock=mode == INTERFERENCE_ZONES)
    except ValueError as error:
        message = str(error)
        match = re.match(r"robot (\d+) '([^']*)' program\[(\d+)\]\.(\w+)(.*)", message)
        if match:
            # The core names the entry's joints; the scenario gave them as joints_deg, position_m, ... The
            # entry's other fields (attach, dwell_s, speed) keep their names.
            i, name, k, field, rest = match.groups()
            if field == "joints":
                field = _target_field(scenario, int(i), int(k))
            message = f"robots[{i}] ('{name}').program[{k}].{field}{rest}"
        where = f"{scenario.path}: " if scenario.path is not None else ""
        raise ScenarioError(f"{where}{message}") from None


def _target_field(scenario: Any, robot: int, entry: int) -> str:
    fields = scenario.robots[robot].program_fields
    return fields[entry] if fields and entry < len(fields) else "joints"


_STATE_KEYS = {"t", "q", "qd", "qdd", "tcp", "min_clearance", "at_goal", "obstacle_clearance", "obstacle_pair",
               "cell_state", "target", "task_priority", "zone_holder"}


def run_cell(cell: Any, max_cycles: int, progress: Optional[Callable[[float], None]] = None,
             pair_clearances: bool = True) -> Dict[str, Any]:
    """Runs the cell until every program is done or max_cycles, in chunks (for progress); the log."""
    chunk = max(1, max_cycles // 20) if progress is not None else max_cycles
    logs: List[Dict[str, Any]] = []
    done = 0
    while done < max_cycles:
        count = min(chunk, max_cycles - done)
        log = cell.run(count, stop_when_finished=True, pair_clearances=pair_clearances)
        if logs:  # the first state of a later chunk repeats the last state of the previous one
            log = {k: (v[1:] if k in _STATE_KEYS else v) for k, v in log.items()}
            log["pair_clearances"] = [m[1:] for m in log["pair_clearances"]]
        logs.append(log)
        done += len(log["status"])
        if progress is not None:
            progress(done / max_cycles)
        if len(log["status"]) < count or cell.finished:
            break
    out = {key: np.concatenate([log[key] for log in logs]) for key in logs[0] if key != "pair_clearances"}
    out["pair_clearances"] = [np.concatenate([log["pair_clearances"][p] for log in logs])
                              for p in range(len(logs[0]["pair_clearances"]))]
    return out


def cell_result(cell: Any, log: Dict[str, Any], duration_s: float) -> Dict[str, Any]:
    """What a cell run achieved: per robot program_completed, cycle_times_s, waiting_s, zone_waiting_s,
    cycles_completed; for the cell throughput_per_hour (program cycles of every robot per hour: over the time
    until the last program ended, or the whole run when one did not)."""
    R = cell.robot_count
    ends = [list(cell.cycle_end_times_s(i)) for i in range(R)]
    has = [cell.has_program(i) for i in range(R)]
    completed = [bool(cell.program_completed(i)) if has[i] else None for i in range(R)]
    cycles = sum(len(e) for e in ends)
    finished = all(c for c in completed if c is not None)
    last = max((e[-1] for e in ends if e), default=0.0)
    horizon = last if finished and last > 0 else max(float(log["t"][-1]), duration_s)
    return {
        "has_program": has,
        "program_completed": completed,
        "cycles_completed": [len(e) for e in ends],
        "cycle_end_times_s": ends,
        "cycle_times_s": [np.diff([0.0, *e]).tolist() for e in ends],
        "waiting_s": [float(cell.waiting_s(i)) for i in range(R)],
        "zone_waiting_s": [float(cell.zone_waiting_s(i)) for i in range(R)],
        "throughput_per_hour": 3600.0 * cycles / horizon if horizon > 0 else 0.0,
        "zone_names": [],
    }


def simulate_cell(scenario: Any, mode: Optional[str] = None, progress: Optional[Callable[[float], None]] = None,
                  snapshot_count: int = 6) -> Any:
    """simulate() for a scenario with programs or zones: the same Run, with `cell` holding the programs'
    outcome and the per-state cell log (cell_state, target, task_priority, zone_holder)."""
    from .scenario import Run, padded_limits

    mode = mode or scenario.settings()["mode"]
    values = dict(scenario.settings(mode))
    cell = build_cell(scenario, mode)
    planner = cell.planner
    R = planner.robot_count
    max_cycles = int(math.ceil(scenario.duration_s / scenario.cycle_time_s))
    log = run_cell(cell, max_cycles, progress)
    if np.any(log["status"] == _core.PlannerStatus.invalid_input):
        raise RuntimeError("planner step failed (invalid input: non-finite state)")
    t = log["t"]
    names = planner.robot_names
    events: List[tuple] = []
    for flag in ("yielded", "modified", "waiting", "braking"):
        column_all = log[flag]
        for i in range(R):
            column = column_all[:, i].astype(int)
            for k in np.nonzero(np.diff(np.concatenate([[0], column])))[0]:
                events.append((float(t[k]), names[i], flag if column[k] else f"end {flag}"))
    for i in range(R):
        state = log["cell_state"][:, i]
        for k in np.nonzero(np.diff(state))[0] + 1:
            events.append((float(t[k]), names[i], CELL_STATES[int(state[k])]))
    events.sort()
    q = np.transpose(log["q"], (1, 0, 2))
    K = len(t)
    pick = np.unique(np.linspace(0, K - 1, snapshot_count).round().astype(int))
    snapshots = {int(k): [tuple(scenario.robots[i].model.capsules(q[i, k, : scenario.robots[i].model.num_joints]))
                          for i in range(R)] for k in pick}
    pair_capsules = []
    for a, b in planner.pairs:
        na = log["pair_clearances"][len(pair_capsules)].shape[1]
        nb = log["pair_clearances"][len(pair_capsules)].shape[2]
        pair_capsules.append((_slot_names(planner.model(a), na), _slot_names(planner.model(b), nb)))
    result = cell_result(cell, log, scenario.duration_s)
    result["zone_names"] = [z.name for z in scenario.zones]
    result["cell_state"] = log["cell_state"].T
    result["target"] = log["target"].T
    result["task_priority"] = log["task_priority"].T
    result["zone_holder"] = log["zone_holder"].T
    result["tool_capsule"] = np.transpose(log["tool_capsule"], (1, 0, 2))  # (R, K, 7), the flange frame
    held = log["waiting"] | log["braking"]  # per cycle; state k + 1 ends cycle k
    result["planner_waiting"] = np.vstack([np.zeros((1, R), dtype=bool), held]).T
    values["mode"] = mode
    return Run(
        scenario=scenario,
        mode=mode,
        settings={**values, **planner.settings.to_dict(), "mode": mode},  # what the preset gave, too
        t=t,
        q=q,
        qd=np.transpose(log["qd"], (1, 0, 2)),
        qdd=np.transpose(log["qdd"], (1, 0, 2)),
        tcp=np.transpose(log["tcp"], (1, 0, 2)),
        pair_clearance=log["pair_clearances"],
        pair_capsules=pair_capsules,
        min_clearance=log["min_clearance"],
        obstacle_clearance=log["obstacle_clearance"].T,
        obstacle_pair=np.transpose(log["obstacle_pair"], (1, 0, 2)),
        at_goal=log["at_goal"].T,
        events=events,
        step_time_s=log["step_time_s"],
        snapshots=snapshots,
        v_max=padded_limits([planner.v_max(i) for i in range(R)]),
        a_max=padded_limits([planner.a_max(i) for i in range(R)]),
        cell=result,
    )


def _slot_names(model: Any, count: int) -> List[str]:
    """Capsule names of the cell log's slots: the link capsules, then the tool slot."""
    names = list(model.capsule_names)
    links = names[:-1] if len(names) == count else names
    return [*links[: count - 1], "tool"][:count]


def cell_summary(run: Any) -> Dict[str, Any]:
    """The summary.json keys of a cell run: per robot program_completed, cycle_times_s, waiting_s (and
    zone_waiting_s, cycles_completed), and throughput_per_hour for the cell."""
    cell = run.cell
    robots = [r.name for r in run.scenario.robots]
    return {
        "throughput_per_hour": cell["throughput_per_hour"],
        "programs": {
            name: {
                "program_completed": cell["program_completed"][i],
                "cycles_completed": cell["cycles_completed"][i],
                "cycle_times_s": cell["cycle_times_s"][i],
                "waiting_s": cell["waiting_s"][i],
                "zone_waiting_s": cell["zone_waiting_s"][i],
            }
            for i, name in enumerate(robots)
        },
        "program_completed": cell["program_completed"],
        "cycle_times_s": cell["cycle_times_s"],
        "waiting_s": cell["waiting_s"],
        "zones": cell["zone_names"],
    }


def cell_arrays(run: Any) -> Dict[str, np.ndarray]:
    """trajectory.npz additions of a cell run: cell_state and target (robots, K), zone_holder (zones, K),
    cell_states (the state names) and zone_names."""
    cell = run.cell
    return {
        "cell_state": cell["cell_state"],
        "cell_target": cell["target"],
        "cell_task_priority": cell["task_priority"],
        "zone_holder": cell["zone_holder"],
        "zone_names": np.array(cell["zone_names"], dtype=str),
        "cell_states": np.array(CELL_STATES),
    }
