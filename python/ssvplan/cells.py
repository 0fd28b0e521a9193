"""The cell suite: seeded pick-and-place cells, every mode on the same cells, and cell throughput.

``ssvplan bench cells --cell facing2 --count 300 --seed 1 --out DIR`` samples COUNT cells of a kind (robots
around a shared table with a fixture of their own per robot, a shared exchange fixture per neighbouring
pair, a fence and the floor; table, fixture positions and heights and the robot spacing randomized), gives
every robot a pick-and-place program (feed: pick at its own fixture, place on the exchange fixture; take:
pick from the exchange fixture, place at its own) repeated CYCLES times, and runs every mode on each cell.

The interference zones of mode interference_zones are derived, not drawn: for every pair of robots, every
capsule of each is bounded over every motion of its program (swept_bound over sub-boxes of the motion's
joint-space segment: the interlock's motions are time-synchronized PTP motions; the workpiece included)
and the zone is the bounding box of all intersections of the two robots' bounds. Two
capsules of different robots that touch are both inside that box, so with the interlock (at most one robot
inside a zone) the baseline is collision-free by construction; a cell in which a robot's home would lie in
a zone (that robot would keep the zone whenever it rests at home) is resampled.

A robot for which no sample of a cell is valid (the UR5e: a low shoulder) gets that cell on pedestals
instead: see sample_cell().

Writes ``cells.csv`` (one row per cell and mode), ``report.md`` (the table per mode) and figures:
``throughput.png``, ``waiting.png`` and ``gantt.png`` (one cell, every mode).
"""

from __future__ import annotations

import csv
import functools
import math
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

from . import _core
from .executors import check_integer, iter_results

CELL_MODES = ("ssv", "none", "zone_blocking", "stop_and_wait", "interference_zones", "ssv_no_lookahead",
              "ssv_no_target_clearance", "ssv_synchronized", "ssv_no_turn")
# Variants: a mode with planner overrides. ssv_no_lookahead is preset recommended without the brake-aware
# lookahead (the paper's activation): it shows what the lookahead costs near fixtures (see README);
# ssv_no_target_clearance is preset recommended without the program target clearance (robots then head
# for overlapping targets at once and ssv sorts it out, or not: see README).
# ssv_synchronized moves every joint of a motion on one time scale (the straight line in joint space, as the
# point-to-point motions of robot controllers and interference_zones do): for large robots whose
# per-joint profiles sweep a link through the table (see README).
# ssv_no_turn keeps the paper's via-point orientation (the current one) instead of turning it towards the
# goal's (via_turn_rad).
MODE_VARIANTS = {"ssv_no_lookahead": ("ssv", {"lookahead_s": 0.0}),
                 "ssv_no_target_clearance": ("ssv", {"program_target_clearance_m": 0.0}),
                 "ssv_synchronized": ("ssv", {"synchronized": True}),
                 "ssv_no_turn": ("ssv", {"via_turn_rad": 0.0})}
# What the baselines (none, zone_blocking, stop_and_wait) switch off of preset recommended: they are what a
# cell does without ssvplan. interference_zones ignores the target clearance (its zones sequence the robots).
BASELINE_OFF = {"guard": False, "program_target_clearance_m": 0.0}
CYCLES = 2
DWELL_S = 0.25
CYCLE_TIME_S = 0.004
DURATION_S = 40.0
V_MAX = 3.0
A_MAX = 15.0
TABLE_TOP_RANGE_M = (0.15, 0.30)
FIXTURE_HEIGHT_M = 0.05
TOOL = {"p0_m": [0.0, 0.0, 0.0], "p1_m": [0.0, 0.0, 0.10], "radius_m": 0.04}
WORKPIECE = {"p0_m": [0.0, 0.0, 0.0], "p1_m": [0.0, 0.0, 0.12], "radius_m": 0.045}  # covers the tool too
PICK_CLEARANCE_M = 0.06  # workpiece bottom above the fixture top at a pick or place (> d_act of preset recommended)
APPROACH_M = 0.15  # approach height above the pick height
ZONE_INFLATE_M = 0.01


@dataclass(frozen=True)
class CellKind:
    name: str
    robots: int
    description: str


CELL_KINDS = {
    "facing2": CellKind("facing2", 2, "two robots facing each other over a shared table, exchange fixture between"),
    "side2": CellKind("side2", 2, "two robots side by side at a table, exchange fixture between"),
    "row3": CellKind("row3", 3, "three robots side by side at a table, an exchange fixture between neighbours"),
}


def _base(x: float, y: float, yaw: float, z: float = 0.0) -> Dict[str, Any]:
    return {"base_position_m": [x, y, z], "base_rpy_deg": [0.0, 0.0, yaw]}


def _target(position: Sequence[float], yaw: float, **extra: Any) -> Dict[str, Any]:
    return {"position_m": [float(v) for v in position], "tool": "down", "yaw_deg": float(yaw), **extra}


#: The robot the cells were drawn for; other robots get them scaled by their reach (reach_scale()).
CELL_ROBOT = "kr6r700sixx"
#: The seed of the KR6's home pose (the suite's cells as measured before other robots were allowed).
KR6_HOME_SEED_DEG = [0, -75, 100, 0, 65, 0]


#: Height (m) of the working reach that scales a cell: about the approach height over the fixtures.
REACH_HEIGHT_M = 0.6


@functools.lru_cache(maxsize=None)
def working_reach(robot: str, mount_m: float = 0.0) -> float:
    """How far in front of its base (m) `robot` reaches with the tool pointing down at REACH_HEIGHT_M above
    the floor, its base `mount_m` above the floor: numeric IK from robots.tool_down_seed() along the base's x
    axis, a 25 mm scan from 0.25 m out, then bisection to 1 mm."""
    from .poses import pose_matrix, tool_down
    from .robots import load_robot, tool_down_seed

    model = load_robot(robot)
    height = REACH_HEIGHT_M - mount_m

    def reaches(x: float) -> bool:
        local = np.array([x, 0.0, height])
        return bool(model.ik(pose_matrix(local, tool_down(math.pi)), tool_down_seed(model, local))[1])

    # A scan first (some arms do not reach the nearest points from their seed), then bisection beyond the
    # furthest point reached.
    steps = np.arange(0.25, 3.0, 0.025)
    reached = [x for x in steps if reaches(float(x))]
    if not reached:
        raise ValueError(f"robot {robot}: cannot point its tool down anywhere 0.25-3 m in front of its base at "
                         f"{REACH_HEIGHT_M} m height; the cells need that")
    lo, hi = float(reached[-1]), float(reached[-1]) + 0.025
    while hi - lo > 1e-3:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if reaches(mid) else (lo, mid)
    return lo


@functools.lru_cache(maxsize=None)
def reach_scale(robot: str, mount_m: float = 0.0) -> float:
    """Horizontal scale of a cell for `robot` (a shipped name or a description's absolute path), its base
    `mount_m` above the floor: its working_reach() over the KR6 R700's on the floor; 1 for the KR6."""
    if robot == CELL_ROBOT and mount_m == 0.0:
        return 1.0
    return working_reach(robot, mount_m) / working_reach(CELL_ROBOT)


@functools.lru_cache(maxsize=None)
def shoulder_height(robot: str) -> float:
    """Height (m) of a robot's shoulder over its mounting plane: the point nearest the base origin on the
    axis of its first revolute joint that is horizontal (within 6 deg) in the base frame, at zero angles;
    0 for a robot without one. The KR6 R700's is 0.400 m."""
    from .robots import joint_axis, load_robot

    model = load_robot(robot)
    for j, kind in enumerate(model.joint_types):
        if kind == "prismatic":
            continue
        point, axis = joint_axis(model, j)
        if np.all(np.isfinite(axis)) and abs(axis[2]) <= 0.1:
            return float(point[2])  # a horizontal axis: every point on it has this height
    return 0.0


def pedestal_height(robot: str) -> float:
    """How high (m) sample_cell()'s fallback mounts `robot`: its shoulder at the KR6 R700's height,
    rounded up to 10 mm; 0 for a robot whose shoulder is as high or higher."""
    lift = shoulder_height(CELL_ROBOT) - shoulder_height(robot)
    return math.ceil(lift * 100.0 - 1e-9) / 100.0 if lift > 0.0 else 0.0


def _pedestal(name: str, x: float, y: float, height: float, robot: str) -> Dict[str, Any]:
    """A box under a base mounted `height` above the floor, its top the mounting plane, as wide as the
    robot's fixed capsules (RobotModel.capsule_fixed: the base, and links only joint 1 turns about
    their axis), or 0.2 m for a robot without them."""
    from .robots import load_robot

    model = load_robot(robot)
    segments, radii = model.capsules(np.clip(np.zeros(model.num_joints), model.lower, model.upper))
    fixed = np.asarray(model.capsule_fixed, dtype=bool)
    side = 0.2
    if fixed.any():
        reach = [np.max(np.hypot(s[:, 0], s[:, 1])) + r for s, r, f in zip(segments, radii, fixed) if f]
        side = 2.0 * float(max(reach))
    return {"name": name, "type": "box", "center_m": [x, y, height / 2], "size_m": [side, side, height],
            "rpy_deg": [0, 0, 0]}


def _home(robot: str, base: Dict[str, Any], x: float, y: float, heading: float, pick_z: float,
          scale: float, front: bool = True) -> Tuple[np.ndarray, List[float]]:
    """A robot's home (0.30 m, scaled, from its base towards `heading` and 0.30 m over the pick height) and
    the IK seed (deg) of it: the KR6's listed one for a home in `front` of it; otherwise
    robots.tool_down_seed(), and the home lowered in 50 mm steps to the approach height where it is out of
    that robot's reach (a low shoulder)."""
    reach = 0.30 * scale
    home = np.array([x + reach * math.cos(heading), y + reach * math.sin(heading), pick_z + 0.30])
    if robot == CELL_ROBOT and front and base["base_position_m"][2] == 0.0:
        return home, list(KR6_HOME_SEED_DEG)
    from .poses import pose_matrix, rpy_matrix, tool_down
    from .robots import load_robot, tool_down_seed

    pose = pose_matrix(base["base_position_m"], rpy_matrix(*np.radians(base["base_rpy_deg"])))
    model = load_robot(robot, base_pose=pose)
    for lift in (0.30, 0.25, 0.20, APPROACH_M):
        home[2] = pick_z + lift
        local = (np.linalg.inv(pose) @ np.append(home, 1.0))[:3]
        seed = tool_down_seed(model, local)
        if model.ik(pose_matrix(home, tool_down(heading)), seed)[1]:
            break
    return home, [float(v) for v in np.degrees(seed)]


def _scaled(obstacle: Dict[str, Any], scale: float) -> Dict[str, Any]:
    """An obstacle with its horizontal position (and a table's or fence's horizontal extent) scaled."""
    out = dict(obstacle)
    if "center_m" in out:
        c = out["center_m"]
        out["center_m"] = [scale * c[0], scale * c[1], c[2]]
    if out["name"] in ("table", "fence"):
        size = out["size_m"]
        # A fence's thickness (its smaller horizontal side) stays; fixtures keep their size.
        thin = 0 if size[0] < size[1] else 1
        out["size_m"] = [size[0] if (out["name"] == "fence" and thin == 0) else scale * size[0],
                         size[1] if (out["name"] == "fence" and thin == 1) else scale * size[1], size[2]]
    return out


def sample_layout(kind: str, rng: np.random.Generator, robot: str = CELL_ROBOT, pedestals: bool = False,
                  home: str = "front") -> Dict[str, Any]:
    """A scenario table (as tomllib would read it) of one random cell of a kind, zones not yet derived.

    Drawn for the KR6 R700; for another `robot` (a shipped name or a description's absolute path) every
    horizontal distance (bases, fixtures, table, fence, homes) is scaled by reach_scale(robot), heights
    and part sizes stay. The random draws are the same for every robot and every variant.

    Variants (sample_cell()'s fallback): `pedestals` mounts each robot pedestal_height(robot) above the
    floor on a box obstacle (the scale is then the reach from there); `home` "own_fixture" puts each home
    towards the robot's own fixture instead of straight in front of its base ("front")."""
    if home not in ("front", "own_fixture"):
        raise ValueError(f"home: expected 'front' or 'own_fixture', got {home!r}")
    k = CELL_KINDS[kind]
    mount = pedestal_height(robot) if pedestals else 0.0
    scale = reach_scale(robot, mount)
    top = float(rng.uniform(*TABLE_TOP_RANGE_M))
    bases: List[Tuple[float, float, float]] = []
    own: List[np.ndarray] = []
    shared: List[np.ndarray] = []  # shared[i]: between robot i and i + 1
    if kind == "facing2":
        d = float(rng.uniform(0.95, 1.15))
        bases = [(0.0, 0.0, 0.0), (d, 0.0, 180.0)]
        side = float(rng.uniform(0.25, 0.40))
        own = [np.array([rng.uniform(0.30, 0.42), side, 0]), np.array([d - rng.uniform(0.30, 0.42), -side, 0])]
        shared = [np.array([d / 2 + rng.uniform(-0.05, 0.05), rng.uniform(-0.08, 0.08), 0])]
        table = ([d / 2, 0.0], [d - 0.54, 1.1])  # 270 mm from each base axis
        fence_y = 0.75
    else:
        s = float(rng.uniform(0.80, 1.00))
        bases = [(0.0, i * s, 0.0) for i in range(k.robots)]
        reach = float(rng.uniform(0.40, 0.50))
        for i in range(k.robots):  # the outer robots' own fixtures lie outside the row
            outward = -0.30 if i == 0 else 0.30 if i == k.robots - 1 else 0.0
            own.append(np.array([rng.uniform(0.25, 0.35), i * s + outward, 0]))
        for i in range(k.robots - 1):
            shared.append(np.array([reach + rng.uniform(-0.04, 0.04), (i + 0.5) * s + rng.uniform(-0.05, 0.05), 0]))
        if k.robots == 3:  # the middle robot's own fixture is in front of it, further out
            own[1] = np.array([rng.uniform(0.55, 0.60), s, 0])
        width = (k.robots - 1) * s + 1.0
        table = ([0.495, (k.robots - 1) * s / 2], [0.45, width])  # from 270 mm in front of the bases
        fence_y = None
    obstacles = [{"name": "floor", "type": "plane", "point_m": [0, 0, 0], "normal": [0, 0, 1]},
                 {"name": "table", "type": "box", "center_m": [table[0][0], table[0][1], top / 2],
                  "size_m": [table[1][0], table[1][1], top], "rpy_deg": [0, 0, 0]}]
    fixtures = [*(("own", i, p) for i, p in enumerate(own)), *(("exchange", i, p) for i, p in enumerate(shared))]
    for label, i, p in fixtures:
        obstacles.append({"name": f"{label}{i}", "type": "box", "center_m": [p[0], p[1], top + FIXTURE_HEIGHT_M / 2],
                          "size_m": [0.10, 0.10, FIXTURE_HEIGHT_M], "rpy_deg": [0, 0, 0]})
    if fence_y is not None:
        obstacles.append({"name": "fence", "type": "box", "center_m": [bases[1][0] / 2, fence_y, 0.8],
                          "size_m": [2.0, 0.04, 1.6], "rpy_deg": [0, 0, 0]})
    else:
        obstacles.append({"name": "fence", "type": "box", "center_m": [-0.55, (k.robots - 1) * s / 2, 0.8],
                          "size_m": [0.04, width + 0.5, 1.6], "rpy_deg": [0, 0, 0]})
    if scale != 1.0:  # everything above was drawn for the KR6
        obstacles = [obstacles[0], *(_scaled(o, scale) for o in obstacles[1:])]
        bases = [(scale * x, scale * y, yaw) for x, y, yaw in bases]
        own = [np.array([scale * p[0], scale * p[1], p[2]]) for p in own]
        shared = [np.array([scale * p[0], scale * p[1], p[2]]) for p in shared]
    pick_z = top + FIXTURE_HEIGHT_M + PICK_CLEARANCE_M + WORKPIECE["p1_m"][2] + WORKPIECE["radius_m"]
    robots = []
    if mount > 0.0:
        obstacles += [_pedestal(f"pedestal{'ABC'[i]}", x, y, mount, robot) for i, (x, y, _) in enumerate(bases)]
    for i, (x, y, yaw) in enumerate(bases):
        heading = math.radians(yaw)
        if home == "own_fixture":
            heading = math.atan2(own[i][1] - y, own[i][0] - x)
        base = _base(x, y, yaw, mount)
        home_at, home_seed_deg = _home(robot, base, x, y, heading, pick_z, scale, home == "front")
        home_yaw = yaw if home == "front" else math.degrees(heading)

        def yaw_to(p: np.ndarray, x: float = x, y: float = y) -> float:
            return math.degrees(math.atan2(p[1] - y, p[0] - x))

        up = np.array([0, 0, APPROACH_M])
        at = np.array([0, 0, pick_z])
        feed_from = own[i] if i == 0 else shared[i - 1]  # robot 0 feeds from its own fixture, the others take
        place_at = shared[i] if i < len(shared) else own[i]
        if i == len(bases) - 1 and i > 0:
            feed_from, place_at = shared[i - 1], own[i]
        program = [
            _target(feed_from + at + up, yaw_to(feed_from)),
            _target(feed_from + at, yaw_to(feed_from), dwell_s=DWELL_S, attach=WORKPIECE),
            _target(feed_from + at + up, yaw_to(feed_from)),
            _target(place_at + at + up, yaw_to(place_at)),
            _target(place_at + at, yaw_to(place_at), dwell_s=DWELL_S, detach=True),
            _target(place_at + at + up, yaw_to(place_at)),
            _target(home_at, home_yaw),
        ]
        robots.append({"name": "ABC"[i], "model": robot, **base, "v_max_rad_s": V_MAX,
                       "a_max_rad_s2": A_MAX, "tool_capsule": TOOL,
                       "start": _target(home_at, home_yaw, seed_deg=home_seed_deg), "cycles": CYCLES,
                       "program": program})
    return {
        "name": kind,
        "description": k.description,
        "cycle_time_s": CYCLE_TIME_S,
        "duration_s": DURATION_S,
        "planner": {"preset": "recommended", "mode": "ssv", "none": dict(BASELINE_OFF),
                    "zone_blocking": dict(BASELINE_OFF), "stop_and_wait": dict(BASELINE_OFF),
                    "interference_zones": {"synchronized": True}},
        "obstacles": obstacles,
        "robots": robots,
    }


def _legs(robot: Any) -> List[Tuple[np.ndarray, np.ndarray]]:
    """Every motion of a robot's program: from the start to the first target, between targets, and from the
    last target back to the first (the next cycle)."""
    targets = [e["q"] for e in robot.program]
    legs = [(robot.start, targets[0])]
    legs += [(targets[k - 1], targets[k]) for k in range(1, len(targets))]
    legs.append((targets[-1], targets[0]))
    return legs


def motion_boxes(robot: Any, pieces: int = 16) -> Tuple[np.ndarray, np.ndarray]:
    """(lower, upper), each (boxes, 3): every capsule over every motion of the robot's program, with the
    tool and with the workpiece (whichever it carries; both are bounded). The motions of mode
    interference_zones are time-synchronized (as a vendor's PTP motion), so each stays on its joint-space
    segment and `pieces` sub-segments bound it (much tighter than the whole joint box)."""
    model = robot.model
    lows, highs = [], []
    tool = WORKPIECE
    for carried in (None, tool):
        if carried is not None:
            model.set_tool_capsule(carried["p0_m"], carried["p1_m"], carried["radius_m"])
        for a, b in _legs(robot):
            lo, hi = _core.motion_capsule_bounds(model, a, b, synchronized=True, pieces=pieces)
            lows.append(lo)
            highs.append(hi)
    model.set_tool_capsule(TOOL["p0_m"], TOOL["p1_m"], TOOL["radius_m"])
    return np.concatenate(lows), np.concatenate(highs)


def derive_zones(scenario: Any) -> List[Dict[str, Any]]:
    """One [[zones]] table per robot pair whose program motions can meet: the bounding box of every
    intersection of the two robots' capsule bounds, inflated by ZONE_INFLATE_M."""
    boxes = [motion_boxes(r) for r in scenario.robots]
    zones = []
    for a in range(len(boxes)):
        for b in range(a + 1, len(boxes)):
            lo = np.maximum(boxes[a][0][:, None, :], boxes[b][0][None, :, :])
            hi = np.minimum(boxes[a][1][:, None, :], boxes[b][1][None, :, :])
            meet = np.all(lo < hi, axis=2)
            if not meet.any():
                continue
            zlo = lo[meet].min(axis=0) - ZONE_INFLATE_M
            zhi = hi[meet].max(axis=0) + ZONE_INFLATE_M
            zones.append({"name": f"{scenario.robots[a].name}{scenario.robots[b].name}",
                          "center_m": ((zlo + zhi) / 2).tolist(), "size_m": (zhi - zlo).tolist(),
                          "rpy_deg": [0.0, 0.0, 0.0]})
    return zones


def _home_in_zone(scenario: Any) -> bool:
    for robot in scenario.robots:
        homes = [robot.start, robot.program[-1]["q"]]
        for q in homes:
            segments, radii = robot.model.capsules(q)
            for zone in scenario.zones:
                for s, r in zip(segments, radii):
                    if zone.clearance(s[0], s[1], float(r)).clearance <= 0.0:
                        return True
    return False


class _HomeInZone(Exception):
    """A sample whose home lies in a derived zone (sample_cell's own rejection)."""


def _checked_cell(table: Dict[str, Any]) -> Any:
    """The Scenario of a sampled table, its zones derived into it; raises ScenarioError or ValueError for a
    target out of reach or in contact, starts in contact, and _HomeInZone for a home inside a zone."""
    from .programs import build_cell
    from .scenario import scenario_from_dict

    scenario = scenario_from_dict(table)
    table["zones"] = derive_zones(scenario)
    zone_tables = table["zones"]
    lo = np.min([np.asarray(z["center_m"]) - np.asarray(z["size_m"]) / 2 for z in zone_tables], axis=0)
    hi = np.max([np.asarray(z["center_m"]) + np.asarray(z["size_m"]) / 2 for z in zone_tables], axis=0)
    table["planner"]["zone_min"] = lo.tolist()  # zone_blocking: the paper's single box
    table["planner"]["zone_max"] = hi.tolist()
    scenario = scenario_from_dict(table)
    if _home_in_zone(scenario):
        raise _HomeInZone("a home lies in a zone")
    # The C++ checks (starts apart, targets clear), with the guard's margin too: a start closer to an
    # obstacle than guard_margin_m passes without the guard and is refused with it.
    build_cell(scenario, "none")
    build_cell(scenario, "ssv")
    return scenario


def sample_cell(kind: str, rng: np.random.Generator, attempts: int = 200,
                robot: str = CELL_ROBOT) -> Tuple[Dict[str, Any], Any, int]:
    """(scenario table with zones, Scenario, rejected samples): targets reachable and not in contact with an
    obstacle, starts apart, no robot's home inside a derived zone.

    The standard cell first: robots on the floor, homes in front of their bases. A robot none of whose
    `attempts` samples is valid (the UR5e: its low shoulder leaves the table's targets out of reach, and
    its elbow over the shared fixture at home) gets a fallback over the next `attempts` samples of the same
    generator: every robot on a pedestal that puts its shoulder at the KR6's height (pedestal_height(),
    the cell scaled by the reach from there), and where a home lies in a zone, the same sample again with
    the homes towards the robots' own fixtures. A robot with a valid standard sample keeps it, so the
    standard cells of every such robot are those of earlier releases."""
    import collections

    from .scenario import ScenarioError

    rejected = 0
    reasons: "collections.Counter[str]" = collections.Counter()
    for pedestals in (False, True):
        for _ in range(attempts):
            state = rng.bit_generator.state
            table = sample_layout(kind, rng, robot, pedestals=pedestals)
            try:
                try:
                    return table, _checked_cell(table), rejected
                except _HomeInZone:
                    if not pedestals:
                        raise
                    rng.bit_generator.state = state  # the same draws, the homes turned
                    table = sample_layout(kind, rng, robot, pedestals=True, home="own_fixture")
                    return table, _checked_cell(table), rejected
            except (ScenarioError, ValueError, _HomeInZone) as error:
                rejected += 1
                reasons[_reason(str(error))] += 1
    robot_text = "" if robot == CELL_ROBOT else f" for robot {robot}"
    common = "; ".join(f"{n} x {reason}" for reason, n in reasons.most_common(2))
    height = pedestal_height(robot)
    fallback = f"on {1000 * height:.0f} mm pedestals, " if height > 0.0 else ""
    raise RuntimeError(f"{kind}: no valid cell in {attempts} samples{robot_text}, nor in {attempts} more {fallback}"
                       f"with the homes towards the own fixtures where in a zone (most often: {common})")


def _reason(message: str) -> str:
    """A rejection message without its numbers, so that alike rejections count together."""
    import re

    return re.sub(r"\[[^\]]*\]|-?\d+(\.\d+)?(e-?\d+)?", "#", message)[:160]


def _metrics(scenario: Any, mode: str) -> Dict[str, Any]:
    from .programs import build_cell, cell_result, run_cell

    started = time.perf_counter()
    if mode in MODE_VARIANTS:
        base, overrides = MODE_VARIANTS[mode]
        cell = build_cell(scenario.with_overrides(overrides), base)
    else:
        cell = build_cell(scenario, mode)
    log = run_cell(cell, int(math.ceil(scenario.duration_s / scenario.cycle_time_s)), pair_clearances=False)
    result = cell_result(cell, log, scenario.duration_s)
    completed = [c for c in result["program_completed"] if c is not None]
    return {
        "mode": mode,
        "throughput_per_hour": result["throughput_per_hour"],
        "collision": bool(np.nanmin(log["min_clearance"]) < 0.0),
        "obstacle_collision": bool(np.min(log["obstacle_clearance"]) < 0.0),
        "min_clearance_m": float(np.nanmin(log["min_clearance"])),
        "min_obstacle_clearance_m": float(np.min(log["obstacle_clearance"])),
        "programs_completed": int(sum(completed)),
        "programs": len(completed),
        "cycles_completed": int(sum(result["cycles_completed"])),
        "waiting_s": float(np.mean(result["waiting_s"])),
        "zone_waiting_s": float(np.mean(result["zone_waiting_s"])),
        "sim_time_s": float(log["t"][-1]),
        "wall_s": time.perf_counter() - started,
    }


def _run_cell(args: Tuple[str, int, int, Sequence[str], str]) -> List[Dict[str, Any]]:
    kind, seed, index, modes, robot = args
    rng = np.random.default_rng([seed, index])
    table, scenario, rejected = sample_cell(kind, rng, robot=robot)
    rows = []
    for mode in modes:
        row = {"cell": index, "kind": kind, "seed": seed, "robots": len(scenario.robots), "zones": len(scenario.zones),
               "rejected": rejected, "robot": scenario.robots[0].model.name,
               "pedestal_m": table["robots"][0]["base_position_m"][2],
               "homes_turned": any(r["start"]["yaw_deg"] != r["base_rpy_deg"][2] for r in table["robots"])}
        row.update(_metrics(scenario, mode))
        rows.append(row)
    return rows


CSV_FIELDS = ["cell", "kind", "seed", "robots", "zones", "rejected", "mode", "throughput_per_hour", "collision",
              "obstacle_collision", "min_clearance_m", "min_obstacle_clearance_m", "programs_completed", "programs",
              "cycles_completed", "waiting_s", "zone_waiting_s", "sim_time_s", "wall_s", "robot", "pedestal_m",
              "homes_turned"]


def summarize_rows(rows: List[Dict[str, Any]], modes: Sequence[str]) -> Dict[str, Dict[str, Any]]:
    table = {}
    for mode in modes:
        r = [x for x in rows if x["mode"] == mode]
        if not r:
            continue
        programs = sum(int(x["programs"]) for x in r)
        table[mode] = {
            "cells": len(r),
            "collisions": sum(bool(x["collision"]) for x in r),
            "obstacle_collisions": sum(bool(x["obstacle_collision"]) for x in r),
            "programs_completed_pct": 100.0 * sum(int(x["programs_completed"]) for x in r) / max(programs, 1),
            "throughput_median": float(np.median([float(x["throughput_per_hour"]) for x in r])),
            "waiting_median_s": float(np.median([float(x["waiting_s"]) for x in r])),
            "min_clearance_mm": 1000 * min(float(x["min_clearance_m"]) for x in r),
            "min_obstacle_clearance_mm": 1000 * min(float(x["min_obstacle_clearance_m"]) for x in r),
        }
    return table


def _bar(show: bool, done: int, total: int, started: float) -> None:
    if not show:
        return
    width = 30
    filled = int(width * done / max(total, 1))
    rate = done / max(time.perf_counter() - started, 1e-9)
    sys.stderr.write(f"\rcells [{'#' * filled}{'.' * (width - filled)}] {done}/{total} ({rate:.2f} cells/s)")
    sys.stderr.flush()


def write_report(table: Dict[str, Dict[str, Any]], kind: str, count: int, seed: int, out: Path,
                 elapsed_s: float, figures: bool = True, robot: str = CELL_ROBOT, pedestal_cells: int = 0,
                 turned_cells: int = 0) -> str:
    robots = "" if robot == CELL_ROBOT else f" --robots {robot}"
    scale = "" if robot == CELL_ROBOT else f", horizontal distances scaled by the reach ({reach_scale(robot):.3f})"
    if pedestal_cells:
        height = pedestal_height(robot)
        scale += (f"; {pedestal_cells} of {count} cells on {1000 * height:.0f} mm pedestals, scaled "
                  f"{reach_scale(robot, height):.3f} (no valid cell on the floor: see sample_cell)")
    if turned_cells:
        scale += f"; in {turned_cells} of {count} cells the homes face the own fixtures (see sample_cell)"
    lines = [f"# Cell suite: {kind} ({CELL_KINDS[kind].description})", "",
             f"`ssvplan bench cells --cell {kind} --count {count} --seed {seed}{robots}`: {count} cells, "
             f"{CYCLES} program cycles per robot, every mode on the same cells{scale} ({elapsed_s:.0f} s).", "",
             "| mode | cells | robot-robot collisions | robot-obstacle collisions | programs completed | "
             "median throughput (cycles/h) | median waiting per robot (s) | min clearance (mm) | "
             "min obstacle clearance (mm) |",
             "|---|---|---|---|---|---|---|---|---|"]
    for mode, r in table.items():
        lines.append(f"| {mode} | {r['cells']} | {r['collisions']} | {r['obstacle_collisions']} | "
                     f"{r['programs_completed_pct']:.1f} % | {r['throughput_median']:.0f} | "
                     f"{r['waiting_median_s']:.2f} | {r['min_clearance_mm']:.1f} | "
                     f"{r['min_obstacle_clearance_mm']:.1f} |")
    if "ssv" in table and "interference_zones" in table:
        gain = table["ssv"]["throughput_median"] / max(table["interference_zones"]["throughput_median"], 1e-9) - 1
        lines += ["", f"ssv median throughput vs interference_zones: {100 * gain:+.1f} %"]
    if "ssv" in table and "none" in table:
        gap = table["ssv"]["throughput_median"] / max(table["none"]["throughput_median"], 1e-9) - 1
        lines += [f"ssv median throughput vs none: {100 * gap:+.1f} %"]
    if figures:  # with --no-figures there are none to link
        lines += ["", "![throughput](throughput.png) ![waiting](waiting.png)", "", "![gantt](gantt.png)", ""]
    else:
        lines += [""]
    text = "\n".join(lines)
    (out / "report.md").write_text(text)
    return text


def gantt_cell(kind: str, seed: int, modes: Sequence[str], out: Path, robot: str = CELL_ROBOT) -> None:
    """gantt.png: cell 0 of the suite in every mode, one panel per mode."""
    from .cell_plots import gantt_axes
    from .plots import _figure
    from .programs import simulate_cell

    _, scenario, _ = sample_cell(kind, np.random.default_rng([seed, 0]), robot=robot)
    runs = []
    for mode in modes:
        base, overrides = MODE_VARIANTS.get(mode, (mode, {}))
        run = simulate_cell(scenario.with_overrides(overrides), base)
        run.mode = mode
        runs.append(run)
    rows = len(scenario.robots) + len(scenario.zones)
    fig = _figure((11, len(runs) * (0.8 + 0.4 * rows)))
    for k, run in enumerate(runs):
        ax = fig.add_subplot(len(runs), 1, k + 1)
        gantt_axes(ax, run.t, [r.name for r in scenario.robots], run.cell["cell_state"], run.cell["planner_waiting"],
                   run.cell["zone_names"], run.cell["zone_holder"],
                   f"{kind} cell 0, {run.mode}: {run.cell['throughput_per_hour']:.0f} cycles/h")
        ax.set_xlim(0, max(r.t[-1] for r in runs))
    fig.tight_layout()
    fig.savefig(out / "gantt.png", dpi=110)


def cell_robot(robot: "str | os.PathLike[str]") -> str:
    """The robot argument of the suite as its workers read it: a shipped name, or a description's absolute
    path. Raises ValueError naming it when it is neither."""
    from .robots import available_robots, robot_description_path

    name = os.fspath(robot)
    if name in available_robots():
        return name
    return str(robot_description_path(name).resolve())


def run_cells(kind: str, count: int, seed: int, out: Path, jobs: Optional[int] = None,
              modes: Sequence[str] = CELL_MODES, progress: bool = True, figures: bool = True,
              robot: "str | os.PathLike[str]" = CELL_ROBOT) -> Dict[str, Any]:
    """The suite: COUNT cells of a kind, every mode on each; writes cells.csv, report.md and the figures.
    `robot` (a shipped name or a description TOML) runs every robot of the cells; see sample_layout()."""
    robot = cell_robot(robot)
    if kind not in CELL_KINDS:
        raise ValueError(f"cell: expected one of {', '.join(CELL_KINDS)}, got '{kind}'")
    if isinstance(modes, str) or len(modes) == 0:
        raise ValueError(f"modes: expected a non-empty list of modes, got {modes!r}")
    for mode in modes:
        if mode not in CELL_MODES:
            raise ValueError(f"modes: unknown mode '{mode}' (known: {', '.join(CELL_MODES)})")
    modes = list(dict.fromkeys(modes))  # a mode given twice runs once, as in run_suite and the CLI
    # Every argument is checked before OUT is touched: an earlier run's cells.csv is not truncated for nothing.
    count = check_integer(count, "count", 1)
    seed = check_integer(seed, "seed")
    jobs = check_integer(jobs, "jobs", 0) if jobs is not None else None  # 0 and None: every core
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    jobs = jobs or os.cpu_count() or 1
    started = time.perf_counter()
    rows: List[Dict[str, Any]] = []
    work = [(kind, seed, i, tuple(modes), robot) for i in range(count)]
    with open(out / "cells.csv", "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=CSV_FIELDS)
        writer.writeheader()
        for done, result in enumerate(iter_results(_run_cell, work, executor="process", jobs=jobs), start=1):
            for row in result:
                writer.writerow(row)
            handle.flush()
            rows.extend(result)
            _bar(progress, done, count, started)
    if progress:
        sys.stderr.write("\n")
    rows.sort(key=lambda r: (r["cell"], list(modes).index(r["mode"])))
    with open(out / "cells.csv", "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=CSV_FIELDS)
        writer.writeheader()
        writer.writerows(rows)
    elapsed = time.perf_counter() - started
    table = summarize_rows(rows, modes)
    if figures:
        from .cell_plots import suite_figures

        suite_figures(rows, modes, out)
        gantt_cell(kind, seed, modes, out, robot)
    pedestal_cells = len({r["cell"] for r in rows if float(r["pedestal_m"]) > 0.0})
    turned_cells = len({r["cell"] for r in rows if str(r["homes_turned"]) == "True"})
    report = write_report(table, kind, count, seed, out, elapsed, figures, robot, pedestal_cells, turned_cells)
    return {"table": table, "elapsed_s": elapsed, "cells": count, "report": report}
