"""The randomized multi-robot task suite: seeded tasks in a layout, every mode on the same tasks.

``ssvplan bench tasks --layout paper --count 1000 --seed 1 --out DIR`` writes ``tasks.csv`` (one row
per task and mode), ``report.md`` (the table per mode and the targets) and ``makespan.png``,
``clearance.png``. Goals are sampled in the shared workspace so that many tasks conflict, starts in the
same box but on the robot's own side of the zone-blocking zone; a task is kept only if its start and
goal configurations are collision-free among the robots (otherwise no method could solve it) and at
most one robot starts inside the zone.
"""

from __future__ import annotations

import hashlib
import math
import operator
import os
import sys
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

from . import _core
from .executors import CampaignFile, Interrupted, check_executor, check_integer, iter_results, remove_outputs
from .scenario import MODES, _check_setting_types, pose_matrix, rpy_matrix, tool_down

V_MAX = 3.0  # rad/s, as in the paper scenario
A_MAX = 15.0  # rad/s^2
CYCLE_TIME_S = 0.004
DURATION_S = 12.0
DEADLOCK_WINDOW_S = 2.0
PROGRESS_EPS_RAD = 1e-3
ENDPOINT_CLEARANCE_M = 0.05


@dataclass(frozen=True)
class Layout:
    """Robot bases, the boxes their tasks are sampled in, and the shared zone of zone_blocking: a 100 mm
    slab midway between neighbouring bases (two robots outside it are at least 100 mm apart, since the
    occupancy test inflates the zone by each capsule's radius)."""

    name: str
    bases: Tuple[Tuple[float, ...], ...]  # (x, y, yaw_deg) or (x, y, yaw_deg, z, roll_deg) per robot
    boxes: Tuple[Tuple[Tuple[float, float, float], Tuple[float, float, float]], ...]  # per robot (min, max)
    zone: Tuple[Tuple[float, float, float], Tuple[float, float, float]]
    description: str
    # Where starts are sampled, per robot (min, max); None: the goal box moved to the robot's own side of
    # the zone along x (see _start_box).
    start_boxes: Optional[Tuple[Tuple[Tuple[float, float, float], Tuple[float, float, float]], ...]] = None
    # Per robot: the tool points away from its mounting plane (a ceiling robot working below it) instead of
    # towards it (a floor robot working on a table). Empty: towards, for every robot.
    tool_away: Tuple[bool, ...] = ()
    # Per robot: a shipped robot name that replaces the suite's --robots (two robot models in one cell).
    # Empty: every robot is the suite's robot.
    models: Tuple[str, ...] = ()
    # IK tries per robot and configuration before the whole task is sampled again (1: as the first
    # layouts, whose tasks stay as they were; the crowded layouts need more, else 8 robots rarely all fit).
    ik_tries: int = 1


def _facing(spacing: float) -> Layout:
    box = ((max(spacing - 0.62, 0.15), -0.40, 0.25), (min(0.62, spacing - 0.15), 0.40, 0.65))
    return Layout(
        name=f"facing{int(round(spacing * 1000))}",
        bases=((0.0, 0.0, 0.0), (spacing, 0.0, 180.0)),
        boxes=(box, box),
        zone=((spacing / 2 - 0.05, -0.6, 0.0), (spacing / 2 + 0.05, 0.6, 1.2)),
        description=f"two robots facing each other, bases {spacing * 1000:.0f} mm apart",
    )


def _circle(n: int, radius: float, sweep_deg: float = 35.0, reach: float = 0.5) -> Layout:
    """n robots on a circle facing its centre; each sweeps across the shared middle: its start lies
    `reach` from its base turned -sweep_deg from the centre, its goal turned +sweep_deg (towards the next
    robot), so neighbours sweep towards each other."""
    bases, starts, goals = [], [], []
    for i in range(n):
        angle = 2 * math.pi * i / n
        bases.append((radius * math.cos(angle), radius * math.sin(angle), math.degrees(angle) + 180.0))
        base_xy = radius * np.array([math.cos(angle), math.sin(angle)])
        for boxes, sign in ((starts, -1.0), (goals, 1.0)):
            heading = angle + math.pi + sign * math.radians(sweep_deg)
            c = base_xy + reach * np.array([math.cos(heading), math.sin(heading)])
            boxes.append(((c[0] - 0.08, c[1] - 0.08, 0.3), (c[0] + 0.08, c[1] + 0.08, 0.6)))
    return Layout(
        name=f"circle{n}",
        bases=tuple(bases),
        boxes=tuple(goals),
        zone=((-0.1, -0.1, 0.0), (0.1, 0.1, 1.2)),
        description=f"{n} robots on a circle of radius {radius * 1000:.0f} mm facing its centre, each sweeping "
        f"{2 * sweep_deg:.0f} deg across the middle towards the next (zone_blocking: a 200 mm column "
        "at the centre)",
        start_boxes=tuple(starts),
    )


def _crowded_circle(n: int, radius: float) -> Layout:
    """n robots on a circle facing its centre, every task across the middle: each starts on its own side
    (110-350 mm from its base) and its goal lies 200 mm from the centre towards the gap to the next robot
    (+-120 mm): every path crosses the middle, where the others pass."""
    bases, starts, goals = [], [], []
    for i in range(n):
        angle = 2 * math.pi * i / n
        bases.append((radius * math.cos(angle), radius * math.sin(angle), math.degrees(angle) + 180.0))
        base_xy = radius * np.array([math.cos(angle), math.sin(angle)])
        c = base_xy + 0.23 * (-base_xy / radius)
        starts.append(((c[0] - 0.12, c[1] - 0.12, 0.3), (c[0] + 0.12, c[1] + 0.12, 0.6)))
        ahead = angle + math.pi / n
        g = 0.2 * np.array([math.cos(ahead), math.sin(ahead)])
        goals.append(((g[0] - 0.12, g[1] - 0.12, 0.3), (g[0] + 0.12, g[1] + 0.12, 0.6)))
    return Layout(
        name=f"cross{n}",
        bases=tuple(bases),
        boxes=tuple(goals),
        zone=((-0.1, -0.1, 0.0), (0.1, 0.1, 1.2)),
        description=f"{n} robots on a circle of radius {radius * 1000:.0f} mm facing its centre, each from its own "
        "side across the middle towards the gap to the next robot (zone_blocking: a 200 mm column at the centre)",
        start_boxes=tuple(starts),
        ik_tries=20,
    )


def _rows(per_row: int, spacing: float = 0.9, gap: float = 1.0) -> Layout:
    """Two facing rows of per_row robots, `spacing` apart along x, the rows `gap` apart along y; each
    robot starts on its own side of the middle line and its goal lies past it, 50-350 mm sideways (row 0
    to +x, row 1 to -x), so facing robots and their neighbours cross."""
    bases, starts, goals = [], [], []
    for row, (y, yaw, sign) in enumerate(((0.0, 90.0, 1.0), (gap, -90.0, -1.0))):
        for k in range(per_row):
            x = k * spacing
            bases.append((x, y, yaw))
            near = sorted((y + sign * 0.15, y + sign * 0.33))
            far = sorted((y + sign * (gap / 2 + 0.02), y + sign * (gap / 2 + 0.15)))
            starts.append(((x - 0.15, near[0], 0.3), (x + 0.15, near[1], 0.6)))
            # Row 0 reaches to +x, row 1 to -x: partners cross the middle side by side.
            side = (x + 0.05, x + 0.35) if row == 0 else (x - 0.35, x - 0.05)
            goals.append(((side[0], far[0], 0.3), (side[1], far[1], 0.6)))
    width = (per_row - 1) * spacing
    return Layout(
        name=f"rows{2 * per_row}",
        bases=tuple(bases),
        boxes=tuple(goals),
        zone=((-0.6, gap / 2 - 0.05, 0.0), (width + 0.6, gap / 2 + 0.05, 1.2)),
        description=f"two facing rows of {per_row} robots, {spacing * 1000:.0f} mm apart in a row, the rows "
        f"{gap * 1000:.0f} mm apart, each reaching past the middle line (zone_blocking: a 100 mm slab there)",
        start_boxes=tuple(starts),
        ik_tries=20,
    )


LAYOUTS: Dict[str, Layout] = {
    "paper": replace(
        _facing(0.9), name="paper", description="the paper's layout: two robots facing each other, 900 mm apart"
    ),
    "facing700": _facing(0.7),
    "facing900": _facing(0.9),
    "facing1100": _facing(1.1),
    "side900": Layout(
        "side900",
        bases=((0.0, 0.0, 90.0), (0.9, 0.0, 90.0)),
        # Goals in the 400 mm between the arms, where both reach. (Goals across the middle from the starts
        # would make more paths cross, but two arms side by side cannot rest crossed: such goal pairs
        # collide and are rejected.)
        boxes=(((0.25, 0.3, 0.25), (0.65, 0.6, 0.65)), ((0.25, 0.3, 0.25), (0.65, 0.6, 0.65))),
        zone=((0.40, -0.2, 0.0), (0.50, 1.0, 1.2)),
        description="two robots side by side facing +y, bases 900 mm apart",
    ),
    "row3": Layout(
        "row3",
        bases=((0.0, 0.0, 90.0), (0.9, 0.0, 90.0), (1.8, 0.0, 90.0)),
        # The outer robots reach across their middle lines towards the middle robot, which works on
        # either side.
        boxes=(
            ((0.45, 0.3, 0.25), (0.7, 0.6, 0.65)),
            ((0.3, 0.3, 0.25), (1.5, 0.6, 0.65)),
            ((1.1, 0.3, 0.25), (1.35, 0.6, 0.65)),
        ),
        zone=((0.40, -0.2, 0.0), (1.40, 1.0, 1.2)),
        description="three robots in a row facing +y, 900 mm apart (one shared zone for zone_blocking)",
    ),
    "circle3": _circle(3, 0.55),
    "circle4": _circle(4, 0.6),
    "ceiling": Layout(
        "ceiling",
        # A ceiling-mounted robot (base 1.7 m up, turned over, its tool pointing down) above a floor robot
        # (tool down), bases 0.35 m apart along x. Each starts on one side (y) and crosses to the other
        # under or over the other robot.
        bases=((0.0, 0.0, 0.0), (0.35, 0.0, 180.0, 1.7, 180.0)),
        boxes=(((0.1, 0.1, 0.35), (0.4, 0.4, 0.6)), ((0.1, -0.4, 0.5), (0.4, -0.1, 0.75))),
        zone=((-0.6, -0.6, 0.5), (0.9, 0.6, 0.6)),
        description="a ceiling-mounted robot 1.7 m up over a floor robot, 350 mm apart sideways, both tools down, "
        "crossing sides (zone_blocking: a 100 mm slab at mid height)",
        start_boxes=(((0.1, -0.4, 0.3), (0.4, -0.1, 0.45)), ((0.1, 0.1, 0.65), (0.4, 0.4, 0.85))),
        tool_away=(False, True),
    ),
    # The crowded layouts of issue #12: tasks across the shared middle.
    "cross3": _crowded_circle(3, 0.55),
    "cross4": _crowded_circle(4, 0.6),
    "models2": Layout(
        "models2",
        # A KR6 R700 facing a Yaskawa GP7 (927 mm reach), 900 mm apart: each reaches past the middle.
        bases=((0.0, 0.0, 0.0), (0.9, 0.0, 180.0)),
        boxes=(((0.45, -0.35, 0.25), (0.62, 0.35, 0.6)), ((0.2, -0.35, 0.25), (0.45, 0.35, 0.6))),
        zone=((0.40, -0.6, 0.0), (0.50, 0.6, 1.2)),
        # --robots R puts R in place of the KR6 (R = gp7: a GP7 facing the KR6).
        description="a KR6 R700 (or --robots) facing a Yaskawa GP7 (longer reach), 900 mm apart, each reaching "
        "past the middle",
        start_boxes=(((0.2, -0.3, 0.3), (0.4, 0.3, 0.6)), ((0.5, -0.3, 0.3), (0.7, 0.3, 0.6))),
        models=("kr6r700sixx", "gp7"),
        ik_tries=20,
    ),
    "rows6": _rows(3),
    "rows8": _rows(4),
}


def base_pose(x: float, y: float, yaw_deg: float, z: float = 0.0, roll_deg: float = 0.0) -> np.ndarray:
    return pose_matrix([x, y, z], rpy_matrix(math.radians(roll_deg), 0.0, math.radians(yaw_deg)))


def robot_identity(robot: str) -> str:
    """What --resume compares of --robots: a shipped name as it is; a description file by its absolute
    path and a hash of its text, so that the same file given another way resumes, and another file
    behind the same relative path does not (the URDF and meshes it names are not hashed)."""
    path = Path(robot)
    if path.is_file():
        digest = hashlib.sha256(path.read_bytes()).hexdigest()[:16]
        return f"{path.resolve()} (sha256 {digest})"
    return robot


def _models(robot: str, layout: Layout) -> List[Any]:
    from . import load_robot

    names = layout.models or (robot,) * len(layout.bases)
    if layout.models and robot != layout.models[0]:
        # --robots replaces the first model (the KR6 of models2); the second stays, unless it is the same
        # robot, which then faces the first model instead: two different models either way.
        names = (robot, layout.models[1] if robot != layout.models[1] else layout.models[0])
    return [load_robot(name, base_pose=base_pose(*b)) for name, b in zip(names, layout.bases)]


def _solve(
    model: Any, base: np.ndarray, position: np.ndarray, yaw_offset: float, tool_away: bool = False
) -> Optional[np.ndarray]:
    """IK for the tool at `position` (world) pointing at the robot's own mounting plane (down for a floor
    robot), or away from it (down for a ceiling robot), from a seed that faces the point
    (robots.tool_down_seed, robots.tool_away_seed; the KR6's ceiling seed was chosen by hand)."""
    from .robots import tool_away_seed, tool_down_seed

    local = np.linalg.inv(base) @ np.append(position, 1.0)
    heading = math.atan2(local[1], local[0])
    if tool_away:
        if model.name == "kr6r700sixx":
            seed = np.radians([-math.degrees(heading), -90.0, 90.0, 0.0, 90.0, -math.degrees(yaw_offset)])
        else:
            seed = tool_away_seed(model, local[:3])
        rotation = rpy_matrix(0.0, 0.0, heading + yaw_offset)
    else:
        seed = tool_down_seed(model, local[:3])
        if model.name == "kr6r700sixx":
            seed[5] = -yaw_offset  # the suite's KR6 seeds as measured before the robot library
        rotation = tool_down(heading + math.pi + yaw_offset)
    target = base @ pose_matrix(local[:3], rotation)
    q, ok, _ = model.ik(target, np.clip(seed, model.lower, model.upper))
    if not ok:
        return None
    return np.asarray(q)


def _endpoint_clearance(models: Sequence[Any], qs: Sequence[np.ndarray]) -> float:
    best = math.inf
    caps = [m.capsules(q) for m, q in zip(models, qs)]  # every capsule counts
    for i in range(len(models)):
        for j in range(i + 1, len(models)):
            best = min(best, _core.min_clearance(caps[i][0], caps[i][1], caps[j][0], caps[j][1]).clearance)
    return best


def _start_box(layout: Layout, i: int, lo: np.ndarray, hi: np.ndarray):
    """Starts lie on the robot's own side of the shared zone (along x), so that zone blocking is defined;
    a robot whose base is inside the zone (the middle one of row3) starts anywhere in its box."""
    base_x = layout.bases[i][0]
    zone_lo, zone_hi = layout.zone[0][0], layout.zone[1][0]
    lo, hi = lo.copy(), hi.copy()
    # Up to 0.2 m beyond the shared box towards the own base, so that narrow layouts keep room.
    if base_x < zone_lo:
        lo[0], hi[0] = lo[0] - 0.2, min(hi[0], zone_lo)
    elif base_x > zone_hi:
        lo[0], hi[0] = max(lo[0], zone_hi), hi[0] + 0.2
    return lo, hi


def _in_zone(model: Any, q: np.ndarray, zone) -> bool:
    """Whether a capsule meets the zone box inflated by its radius (as the C++ zone test)."""
    segments, radii = model.capsules(q)
    lo, hi = np.asarray(zone[0]), np.asarray(zone[1])
    for seg, r in zip(segments, radii):
        # Sample the segment densely; the zone is a baseline, a conservative test is enough.
        points = seg[0] + np.linspace(0, 1, 17)[:, None] * (seg[1] - seg[0])
        if np.any(np.all((points >= lo - r) & (points <= hi + r), axis=1)):
            return True
    return False


def sample_tasks(robot: str, layout: Layout, count: int, seed: int) -> List[Dict[str, Any]]:
    """`count` seeded tasks: start and goal joint vectors per robot."""
    rng = np.random.default_rng(seed)
    models = _models(robot, layout)
    bases = [base_pose(*b) for b in layout.bases]
    tasks: List[Dict[str, Any]] = []
    attempts = 0
    tried = {(key, i): 0 for key in ("start", "goal") for i in range(len(models))}  # IK calls, for the error
    solved = dict(tried)  # IK successes
    too_close = {"start": 0, "goal": 0}  # samples whose robots came closer than ENDPOINT_CLEARANCE_M
    in_zone = 0  # samples with more than one robot starting in the zone of zone_blocking
    while len(tasks) < count:
        attempts += 1
        if attempts > 200 * count + 1000:
            never = [f"robot {i} ({models[i].name}) {key}s" for (key, i), n in solved.items() if n == 0 < tried[key, i]]
            if never:
                why = (f": no IK solution for any sampled {', '.join(never)} (out of its reach in this layout, too far "
                       "or too close to its base)")
            else:
                failed = sum(tried.values()) - sum(solved.values())
                why = (
                    f": of {attempts - 1} samples, {failed} had a target out of the robot's reach (IK), "
                    f"{too_close['start']} starts and {too_close['goal']} goals put two robots closer than "
                    f"{1000 * ENDPOINT_CLEARANCE_M:.0f} mm, and {in_zone} started two robots in the shared zone"
                )
            raise RuntimeError(f"layout {layout.name}: could not sample {count} feasible tasks{why}")
        qs: Dict[str, List[np.ndarray]] = {"start": [], "goal": []}
        ok = True
        for key in ("start", "goal"):
            for i, model in enumerate(models):
                lo, hi = (np.asarray(v, dtype=float) for v in layout.boxes[i])
                if key == "start" and layout.start_boxes is not None:
                    lo, hi = (np.asarray(v, dtype=float) for v in layout.start_boxes[i])
                elif key == "start":
                    lo, hi = _start_box(layout, i, lo, hi)
                away = bool(layout.tool_away[i]) if layout.tool_away else False
                tried[key, i] += 1
                for _ in range(layout.ik_tries):
                    q = _solve(model, bases[i], rng.uniform(lo, hi), math.radians(rng.uniform(-60.0, 60.0)), away)
                    if q is not None:
                        break
                if q is None:
                    ok = False
                    break
                solved[key, i] += 1
                qs[key].append(q)
            if not ok:
                break
            if _endpoint_clearance(models, qs[key]) < ENDPOINT_CLEARANCE_M:
                too_close[key] += 1
                ok = False
                break
        # Zone blocking is only defined when at most one robot starts inside the shared zone.
        if ok and sum(_in_zone(m, q, layout.zone) for m, q in zip(models, qs["start"])) > 1:
            in_zone += 1
            ok = False
        if ok:
            tasks.append({"index": len(tasks), "start": qs["start"], "goal": qs["goal"]})
    return tasks


# The settings of every mode, as in scenarios/paper_kr6r700.toml; overrides (--set) go on top.
MODE_SETTINGS: Dict[str, Dict[str, Any]] = {
    "ssv": {"preset": "recommended"},
    "none": {},
    "zone_blocking": {},
    # Same brake-aware detection as ssv, so that the two differ only in how they react.
    "stop_and_wait": {"activation_margin_m": 0.05, "lookahead_s": 0.2},
}


SETTING_KEYS = tuple(
    sorted(set(_core.PlannerSettings.setting_names) - {"cycle_time_s", "mode", "zone_min", "zone_max", "fixed_order"})
)


def mode_overrides(mode: str, overrides: Dict[str, Any]) -> Dict[str, Any]:
    """The --set overrides a mode runs with: every mode's but the reference's. `none` stays the planner
    without avoidance and without the guard, since conflicts and makespan ratios are defined by it."""
    return {} if mode == "none" else dict(overrides)


def _settings(mode: str, layout: Layout, overrides: Dict[str, Any]) -> Any:
    for key in overrides:
        if key not in SETTING_KEYS:
            raise ValueError(f"--set: unknown planner setting '{key}' (known: {', '.join(SETTING_KEYS)})")
    values = {**MODE_SETTINGS[mode], **overrides}
    _check_setting_types(values)
    preset = values.pop("preset", "paper")
    return _core.PlannerSettings(
        preset, cycle_time_s=CYCLE_TIME_S, mode=mode, zone_min=layout.zone[0], zone_max=layout.zone[1], **values
    )


_WORKER_MODELS: Dict[Tuple[str, str], List[Any]] = {}


def _metrics(log: Dict[str, Any], goals: List[np.ndarray], duration_s: float,
             v_max: Optional[np.ndarray] = None, a_max: Optional[np.ndarray] = None) -> Dict[str, Any]:
    t = log["t"]
    at_goal = log["at_goal"]
    R = at_goal.shape[1]
    finished = bool(np.all(at_goal[-1]))
    goal_times = []
    for i in range(R):
        not_at = np.nonzero(~at_goal[:, i])[0]
        goal_times.append(
            float(t[not_at[-1] + 1]) if at_goal[-1, i] and not_at.size else (0.0 if at_goal[-1, i] else None)
        )
    # Deadlock: for DEADLOCK_WINDOW_S no robot that is not at its goal came closer to it.
    q = log["q"]
    distance = np.stack([np.max(np.abs(q[:, i, : len(goals[i])] - goals[i]), axis=1) for i in range(R)], axis=1)
    last_progress = np.zeros(R)
    best = distance[0].copy()
    deadlock = False
    for k in range(1, len(t)):
        improved = distance[k] < best - PROGRESS_EPS_RAD
        best = np.where(improved, distance[k], best)
        last_progress = np.where(improved | at_goal[k], t[k], last_progress)
        waiting = ~at_goal[k]
        if waiting.any() and np.all(t[k] - last_progress[waiting] >= DEADLOCK_WINDOW_S):
            deadlock = True
            break
    steps = log["step_time_s"] * 1e6
    return {
        "collision": bool(np.min(log["min_clearance"]) < 0.0),
        "min_clearance_m": float(np.min(log["min_clearance"])),
        "goals_reached": finished,
        "makespan_s": max(goal_times) if finished else math.nan,
        "deadlock": deadlock,
        "step_us_mean": float(np.mean(steps)) if steps.size else math.nan,
        "step_us_p99": float(np.percentile(steps, 99)) if steps.size else math.nan,
        "step_us_max": float(np.max(steps)) if steps.size else math.nan,
        # Against each joint's limit (v_max, a_max: (R, n), padded as the log): V_MAX and A_MAX without them.
        "max_velocity_ratio": float(np.max(np.abs(log["qd"]) / (V_MAX if v_max is None else v_max))),
        "max_acceleration_ratio": float(np.max(np.abs(log["qdd"]) / (A_MAX if a_max is None else a_max))),
        "avoiding_cycles": int(np.sum(np.any(log["modified"] | log["waiting"], axis=1))),
    }


def _coordination_metrics(stats: Dict[str, Any]) -> Dict[str, Any]:
    """How often and how long the coordination layer worked in one task (all 0 when it is off)."""
    requests = int(stats["requests"])
    return {
        "coord_requests": requests,
        "coord_goal_requests": int(stats["goal_requests"]),
        "coord_applied": int(stats["applied"]),
        "coord_discarded": int(stats["discarded"]),
        "coord_over_budget": int(stats["over_budget"]),
        "coord_compute_ms_mean": 1000.0 * stats["compute_s_total"] / requests if requests else 0.0,
        "coord_compute_ms_max": 1000.0 * stats["compute_s_max"],
        "coord_active_s": float(stats["active_s"]),
    }


def _run_task(args: Tuple[str, str, Dict[str, Any], Sequence[str], Dict[str, Any]]) -> List[Dict[str, Any]]:
    robot, layout_name, task, modes, overrides = args
    layout = LAYOUTS[layout_name]
    key = (robot, layout_name)
    if key not in _WORKER_MODELS:
        _WORKER_MODELS[key] = _models(robot, layout)
    models = _WORKER_MODELS[key]
    rows = []
    from .robots import joint_limits
    from .scenario import padded_limits

    # V_MAX and A_MAX for the revolute joints; a prismatic joint (a track) keeps the robot's own limits.
    v_max = [joint_limits(m, V_MAX, m.v_max, f"robot {m.name}: v_max") for m in models]
    a_max = [joint_limits(m, A_MAX, m.a_max, f"robot {m.name}: a_max") for m in models]
    for mode in modes:
        robots = [
            _core.PlannerRobot(
                m, task["start"][i], task["goal"][i], v_max=v_max[i], a_max=a_max[i], task_priority=0, name=f"R{i}"
            )
            for i, m in enumerate(models)
        ]
        planner = _core.Planner(robots, _settings(mode, layout, mode_overrides(mode, overrides)))
        log = planner.run(int(DURATION_S / CYCLE_TIME_S), stop_when_finished=True)
        row = {"task": task["index"], "mode": mode}
        row.update(_metrics(log, task["goal"], DURATION_S, padded_limits(v_max)[None], padded_limits(a_max)[None]))
        row.update(_coordination_metrics(planner.coordination_stats()))
        rows.append(row)
    none_rows = [r for r in rows if r["mode"] == "none"]
    conflict = bool(none_rows and none_rows[0]["min_clearance_m"] < 0.0)
    for r in rows:
        r["conflict"] = conflict
    return rows


def _check_planner(mode: str, overrides: Dict[str, Any]) -> None:
    """Builds the planner of `mode` with the overrides for two KR6 far apart: the settings' own checks and the
    planner's (which see the robots) raise ValueError here, not in the first task."""
    from . import load_robot

    layout = LAYOUTS["paper"]
    settings = _settings(mode, layout, overrides)
    models = [load_robot("kr6r700sixx", base_pose=base_pose(x, 0.0, 0.0)) for x in (0.0, 10.0)]
    robots = [_core.PlannerRobot(m, np.zeros(m.num_joints), np.zeros(m.num_joints), v_max=V_MAX, a_max=A_MAX,
                                 task_priority=0, name=f"R{i}") for i, m in enumerate(models)]
    _core.Planner(robots, settings)


def check_suite_options(count: int, modes: Sequence[str], overrides: Optional[Dict[str, Any]]) -> None:
    """Raises ValueError for a count, mode or planner override that every layout would refuse."""
    check_integer(count, "count", 1)
    for mode in modes:
        if mode not in MODES:
            raise ValueError(f"modes: unknown mode '{mode}' (known: {', '.join(MODES)})")
    overrides = dict(overrides or {})
    # Unknown keys and bad values fail here, loudly, named as the --set argument (as `ssvplan run` does).
    for mode in [m for m in dict.fromkeys(modes) if m != "none"] or ["ssv"]:
        try:
            _check_planner(mode, overrides)
        except ValueError as error:
            if not overrides or str(error).startswith("--set"):
                raise
            given = " ".join(f"{key}={value!r}" for key, value in overrides.items())
            raise ValueError(f"--set {given}: {error}") from None


def run_suite(
    robot: str,
    layout_name: str,
    count: int,
    seed: int,
    out: Path,
    jobs: Optional[int] = None,
    modes: Sequence[str] = MODES,
    overrides: Optional[Dict[str, Any]] = None,
    progress: bool = True,
    executor: str = "process",
    scheduler: Optional[str] = None,
    resume: bool = False,
) -> Dict[str, Any]:
    """Runs the suite and writes tasks.csv (streamed as tasks finish, then sorted), report.md and the
    figures. `executor` is "process" (a process pool of `jobs` workers) or "dask" (a LocalCluster of `jobs`
    workers, or the cluster at `scheduler`); both give the same tasks.csv except the wall-clock step_us_*
    and coord_compute_ms_* columns. `resume` keeps the finished tasks of an earlier run of the same
    campaign in `out`. `overrides` go to every mode but the reference `none` (see mode_overrides)."""
    if layout_name not in LAYOUTS:
        raise ValueError(f"layout: expected one of {', '.join(LAYOUTS)}, got '{layout_name}'")
    check_suite_options(count, modes, overrides)
    count = operator.index(count)
    seed = check_integer(seed, "seed")
    modes = list(dict.fromkeys(["none", *modes]))  # 'none' defines conflicts and the makespan baseline
    overrides = dict(overrides or {})
    layout = LAYOUTS[layout_name]
    jobs = (os.cpu_count() or 1) if jobs is None else jobs  # 0 is refused, not 'all cores'
    check_executor(executor, jobs, scheduler)
    out = Path(out)
    started = time.perf_counter()
    tasks = sample_tasks(robot, layout, count, seed)  # before OUT is made: a layout out of reach leaves nothing
    out.mkdir(parents=True, exist_ok=True)
    params = {
        "robot": robot_identity(robot),
        "layout": layout_name,
        "count": count,
        "seed": seed,
        "modes": modes,
        "overrides": overrides,
    }
    if overrides:  # campaigns before this key ran `none` with the overrides too: theirs do not resume
        params["reference"] = "none without --set"
    campaign = CampaignFile(out / "tasks.csv", CSV_FIELDS, params, rows_per_task=len(modes), resume=resume)
    remove_outputs(out, REPORT_FILES)  # rewritten at the end: a stop must not leave an earlier run's beside the rows
    work = [(robot, layout_name, task, modes, overrides) for task in tasks if task["index"] not in campaign.done]
    results = iter_results(_run_task, work, executor, jobs, scheduler)
    try:
        for k, result in enumerate(results):
            campaign.append(result)
            _bar(progress, k + 1, len(work), started)
    except KeyboardInterrupt:
        results.close()  # the workers end now, not after the tasks in flight
        if progress:
            sys.stderr.write("\n")
        raise Interrupted(f"interrupted: {len(campaign.done)} of {count} tasks written to {campaign.path}; "
                          "resume with the same command and --resume") from None
    finally:
        results.close()
        campaign.close()
    if progress:
        sys.stderr.write("\n")
    elapsed = time.perf_counter() - started
    rows = campaign.finish(_row_order)
    table = summarize_rows(rows, modes)
    _write_report(table, rows, out / "report.md", robot, layout, count, seed, jobs, elapsed, overrides)
    _figures(rows, modes, out)
    return {"table": table, "elapsed_s": elapsed, "tasks": len(tasks)}


def _bar(show: bool, done: int, total: int, started: float) -> None:
    if not show:
        return
    width = 30
    filled = int(width * done / total)
    rate = done / max(time.perf_counter() - started, 1e-9)
    sys.stderr.write(f"\rtasks [{'#' * filled}{'.' * (width - filled)}] {done}/{total} ({rate:.1f} tasks/s)")
    sys.stderr.flush()


# What run_suite writes beside tasks.csv and campaign.json, from the rows at the end.
REPORT_FILES = ("report.md", "makespan.png", "clearance.png")

CSV_FIELDS = [
    "task",
    "mode",
    "conflict",
    "collision",
    "min_clearance_m",
    "goals_reached",
    "makespan_s",
    "deadlock",
    "step_us_mean",
    "step_us_p99",
    "step_us_max",
    "max_velocity_ratio",
    "max_acceleration_ratio",
    "avoiding_cycles",
    "coord_requests",
    "coord_goal_requests",
    "coord_applied",
    "coord_discarded",
    "coord_over_budget",
    "coord_compute_ms_mean",
    "coord_compute_ms_max",
    "coord_active_s",
]


def _row_order(row: Dict[str, Any]) -> Tuple[int, int]:
    return (row["task"], MODES.index(row["mode"]))


def summarize_rows(rows: List[Dict[str, Any]], modes: Sequence[str]) -> Dict[str, Dict[str, float]]:
    by_task_none = {r["task"]: r for r in rows if r["mode"] == "none"}
    table = {}
    for mode in modes:
        mine = [r for r in rows if r["mode"] == mode]
        n = len(mine)
        success = [r for r in mine if r["goals_reached"] and not r["collision"]]
        ratios = [
            r["makespan_s"] / by_task_none[r["task"]]["makespan_s"]
            for r in mine
            if r["goals_reached"]
            and by_task_none[r["task"]]["goals_reached"]
            and by_task_none[r["task"]]["makespan_s"] > 0
        ]
        clearance = np.array([r["min_clearance_m"] for r in mine])
        p99 = np.array([r["step_us_p99"] for r in mine])
        table[mode] = {
            "tasks": n,
            "conflict_rate": float(np.mean([r["conflict"] for r in mine])),
            "collision_rate": float(np.mean([r["collision"] for r in mine])),
            "success_rate": len(success) / n,
            "deadlock_rate": float(np.mean([r["deadlock"] for r in mine])),
            "makespan_ratio_median": float(np.median(ratios)) if ratios else math.nan,
            "makespan_ratio_p95": float(np.percentile(ratios, 95)) if ratios else math.nan,
            "clearance_p1_m": float(np.percentile(clearance, 1)),
            "clearance_p5_m": float(np.percentile(clearance, 5)),
            "clearance_median_m": float(np.median(clearance)),
            "step_us_mean": float(np.mean([r["step_us_mean"] for r in mine])),
            "step_us_p99": float(np.percentile(p99, 99)),
            "step_us_max": float(np.max([r["step_us_max"] for r in mine])),
            "max_velocity_ratio": float(np.max([r["max_velocity_ratio"] for r in mine])),
            "max_acceleration_ratio": float(np.max([r["max_acceleration_ratio"] for r in mine])),
        }
        table[mode].update(_coordination_summary(mine))
    return table


def _coordination_summary(mine: List[Dict[str, Any]]) -> Dict[str, float]:
    """Per mode: the share of tasks in which the coordination layer was asked, requests and applied
    results per task, compute time per request (median, p95 and max over tasks' means and maxima) and
    the time a result was in force per task. Rows of older campaigns without these columns count 0."""
    requests = np.array([float(r.get("coord_requests", 0) or 0) for r in mine])
    asked = [r for r in mine if float(r.get("coord_requests", 0) or 0) > 0]
    means = np.array([float(r["coord_compute_ms_mean"]) for r in asked])
    maxima = np.array([float(r["coord_compute_ms_max"]) for r in asked])
    return {
        "coord_task_rate": float(np.mean(requests > 0)) if requests.size else 0.0,
        "coord_requests_mean": float(np.mean(requests)) if requests.size else 0.0,
        "coord_applied_mean": float(np.mean([float(r.get("coord_applied", 0) or 0) for r in mine])),
        "coord_discarded_total": float(np.sum([float(r.get("coord_discarded", 0) or 0) for r in mine])),
        "coord_over_budget_total": float(np.sum([float(r.get("coord_over_budget", 0) or 0) for r in mine])),
        "coord_compute_ms_median": float(np.median(means)) if means.size else math.nan,
        "coord_compute_ms_p95": float(np.percentile(maxima, 95)) if maxima.size else math.nan,
        "coord_compute_ms_max": float(np.max(maxima)) if maxima.size else math.nan,
        "coord_active_s_mean": float(np.mean([float(r.get("coord_active_s", 0) or 0) for r in mine])),
    }


def paired_makespans(rows: List[Dict[str, Any]], baselines: Sequence[str]) -> Dict[str, Tuple[int, int, float]]:
    """Per baseline: (conflicting tasks both ssv and it solve, conflicting tasks, median makespan ratio)."""
    by_task: Dict[int, Dict[str, Dict[str, Any]]] = {}
    for r in rows:
        by_task.setdefault(r["task"], {})[r["mode"]] = r

    def solved(r: Optional[Dict[str, Any]]) -> bool:
        return bool(r) and r["goals_reached"] and not r["collision"] and r["makespan_s"] > 0

    out = {}
    for mode in baselines:
        conflicting = [m for m in by_task.values() if "ssv" in m and mode in m and m["ssv"]["conflict"]]
        ratios = [
            m["ssv"]["makespan_s"] / m[mode]["makespan_s"] for m in conflicting if solved(m["ssv"]) and solved(m[mode])
        ]
        if ratios:
            out[mode] = (len(ratios), len(conflicting), float(np.median(ratios)))
    return out


def _write_report(
    table,
    rows,
    path: Path,
    robot: str,
    layout: Layout,
    count: int,
    seed: int,
    jobs: int,
    elapsed: float,
    overrides: Dict[str, Any],
) -> None:
    import platform

    models = _models(robot, layout)
    lines = [
        f"# Task suite: {layout.name} ({layout.description})",
        "",
        f"{count} seeded tasks (seed {seed}), robots `{'`, `'.join(dict.fromkeys(m.name for m in models))}`"
        f" (`--robots {robot}`), Ts = {CYCLE_TIME_S * 1000:.0f} ms, v_max = {V_MAX} rad/s (at most each joint's own "
        f"limit), a_max = {A_MAX} rad/s², time limit {DURATION_S} s. Settings: "
        + "; ".join(f"{m} {({**MODE_SETTINGS[m], **mode_overrides(m, overrides)}) or 'defaults'}" for m in table)
        + (". --set applies to every mode but the reference `none` (no avoidance, no guard)"
           + (", the only mode run: it changed nothing" if list(table) == ["none"] else "") if overrides else "")
        + f". Ran in {elapsed:.1f} s on {jobs} processes ({platform.processor() or platform.machine()}, "
        f"{os.cpu_count()} cores).",
        "",
        "| mode | conflict | collision | success | deadlock | makespan/none median | p95 | min clearance p1 | p5 "
        "| median | step µs mean | p99 | max |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for mode, t in table.items():
        lines.append(
            f"| {mode} | {100 * t['conflict_rate']:.1f} % | {100 * t['collision_rate']:.1f} % | "
            f"{100 * t['success_rate']:.1f} % | {100 * t['deadlock_rate']:.1f} % | "
            f"{t['makespan_ratio_median']:.3f} | {t['makespan_ratio_p95']:.3f} | "
            f"{1000 * t['clearance_p1_m']:.1f} mm | {1000 * t['clearance_p5_m']:.1f} mm | "
            f"{1000 * t['clearance_median_m']:.1f} mm | {t['step_us_mean']:.2f} | {t['step_us_p99']:.2f} | "
            f"{t['step_us_max']:.1f} |"
        )
    lines += [
        "",
        "Conflict: the task collides without avoidance (`none`). Success: every goal reached within "
        "the time limit and no capsule overlap. Deadlock: for 2 s no robot that is not at its goal came "
        "closer to it. Makespan ratios over tasks where both the mode and `none` reached the goals.",
        "",
    ]
    asked = {m: t for m, t in table.items() if t.get("coord_requests_mean", 0.0) > 0}
    if asked:
        lines += [
            "## The coordination layer",
            "",
            "| mode | tasks it was asked in | requests / task | applied / task | discarded | over budget "
            "| compute ms median | p95 | max | in force s / task |",
            "|---|---|---|---|---|---|---|---|---|---|",
        ]
        for mode, t in asked.items():
            lines.append(
                f"| {mode} | {100 * t['coord_task_rate']:.1f} % | {t['coord_requests_mean']:.2f} | "
                f"{t['coord_applied_mean']:.2f} | {t['coord_discarded_total']:.0f} | "
                f"{t['coord_over_budget_total']:.0f} | {t['coord_compute_ms_median']:.1f} | "
                f"{t['coord_compute_ms_p95']:.1f} | {t['coord_compute_ms_max']:.1f} | {t['coord_active_s_mean']:.3f} |"
            )
        lines.append("")
    paired = paired_makespans(rows, [m for m in table if m not in ("ssv", "none")])
    if "ssv" in table and paired:
        lines += [
            "## ssv against each baseline, task by task",
            "",
            "On the conflicting tasks that both ssv and the baseline solve (success), the median of "
            "ssv's makespan over the baseline's. A baseline that fails a task (a deadlock, most often "
            "a robot resting at its goal inside the zone) leaves it out of this comparison.",
            "",
            "| baseline | conflicting tasks both solve | of conflicting tasks | median ssv / baseline |",
            "|---|---|---|---|",
        ]
        for mode, (count, total, median) in paired.items():
            lines.append(f"| {mode} | {count} | {total} | {median:.3f} |")
        lines.append("")
    if "ssv" in table:
        t = table["ssv"]
        zb = table.get("zone_blocking", {}).get("makespan_ratio_median", math.nan)
        checks = [
            ("collision rate 0 %", t["collision_rate"] == 0.0, f"{100 * t['collision_rate']:.1f} %"),
            ("success ≥ 99 %", t["success_rate"] >= 0.99, f"{100 * t['success_rate']:.1f} %"),
            ("deadlock ≤ 1 %", t["deadlock_rate"] <= 0.01, f"{100 * t['deadlock_rate']:.1f} %"),
            (
                "median makespan within 15 % of none",
                t["makespan_ratio_median"] <= 1.15,
                f"{100 * (t['makespan_ratio_median'] - 1):+.1f} %",
            ),
            (
                "median makespan ≥ 25 % below zone_blocking",
                # None: zone_blocking was not run (--modes), so the target is neither met nor missed
                t["makespan_ratio_median"] <= 0.75 * zb if "zone_blocking" in table else None,
                f"{100 * (1 - t['makespan_ratio_median'] / zb):.1f} % below" if math.isfinite(zb)
                else "zone_blocking not run" if "zone_blocking" not in table else "n/a",
            ),
        ]
        lines += ["## Targets for `ssv`", "", "| target | met | measured |", "|---|---|---|"]
        lines += [f"| {name} | {'not run' if ok is None else 'yes' if ok else 'NO'} | {value} |"
                  for name, ok, value in checks]
        lines.append("")
    path.write_text("\n".join(lines) + "\n")


def _figures(rows: List[Dict[str, Any]], modes: Sequence[str], out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    by_none = {r["task"]: r for r in rows if r["mode"] == "none"}
    fig, ax = plt.subplots(figsize=(7, 4))
    data, labels = [], []
    for mode in modes:
        ratios = [
            r["makespan_s"] / by_none[r["task"]]["makespan_s"]
            for r in rows
            if r["mode"] == mode and r["goals_reached"] and by_none[r["task"]]["makespan_s"] > 0
        ]
        if ratios:
            data.append(ratios)
            labels.append(mode)
    ax.boxplot(data, showfliers=True)
    ax.set_xticks(range(1, len(labels) + 1), labels)
    ax.set_ylabel("makespan / makespan without avoidance")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "makespan.png", dpi=120)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(7, 4))
    for mode in modes:
        values = np.sort([1000 * r["min_clearance_m"] for r in rows if r["mode"] == mode])
        ax.plot(values, np.linspace(0, 1, len(values)), label=mode)
    ax.axvline(0.0, color="k", lw=0.8)
    ax.set(xlabel="minimal clearance over the task (mm)", ylabel="fraction of tasks")
    ax.legend()
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "clearance.png", dpi=120)
    plt.close(fig)
