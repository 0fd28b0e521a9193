"""The robots shipped with ssvplan and loading a robot by name or path.

A robot is described by a TOML file (``[robot]`` names the URDF, base link and tip link; ``[[capsules]]``
lists the link capsules; ``[joints.<name>]`` may give ``a_max``). Shipped descriptions live in
``ssvplan/data/robots/``.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Dict, List, Optional, Tuple, Union

import numpy as np
import numpy.typing as npt

from ._core import RobotModel

__all__ = [
    "TOOL_DOWN_SEEDS_DEG",
    "RobotInfo",
    "available_robots",
    "derived_tool_away_seed",
    "derived_tool_down_seed",
    "load_robot",
    "robot_data_dir",
    "robot_description_path",
    "robot_info",
    "tool_away_seed",
    "tool_down_seed",
]

#: Elbow-up joint vectors (deg) of the shipped robots with the tool pointing down at about (0.45, 0,
#: 0.4..0.5) m in front of the base: seeds for the numeric IK of tool-down targets. Joint 1 is turned
#: towards the target by tool_down_seed().
TOOL_DOWN_SEEDS_DEG = {
    "kr6r700sixx": [0, -75, 100, 0, 65, 0],
    "ur5e": [17, -110, -80, 99, -90, -73],
    "iiwa7": [0, 15, 0, -105, 0, 60, 0],
    "irb120": [0, 32, -10, 0, 68, 0],
    "lrmate200id": [0, 19, -16, 0, -55, 180],
    "gp7": [0, 10, -36, 180, 44, 0],
}


def robot_data_dir() -> Path:
    """Directory holding the shipped robot descriptions (``<name>.toml`` and their URDFs)."""
    return Path(__file__).resolve().parent / "data" / "robots"


def available_robots() -> List[str]:
    """Names of the shipped robots, e.g. ``["kr6r700sixx"]``."""
    return sorted(p.stem for p in robot_data_dir().glob("*.toml"))


def robot_description_path(name_or_path: Union[str, "os.PathLike[str]"]) -> Path:
    """The description TOML for a shipped robot's name, or the given path if it is an existing file.

    Raises ValueError naming the known robots when neither matches.
    """
    candidate = Path(os.fspath(name_or_path))
    if candidate.is_file():
        return candidate
    shipped = robot_data_dir() / f"{os.fspath(name_or_path)}.toml"
    if shipped.is_file():
        return shipped
    raise ValueError(
        f"robot {os.fspath(name_or_path)!r}: neither a shipped robot ({', '.join(available_robots())}) "
        "nor an existing description file"
    )


def load_robot(
    name: Union[str, "os.PathLike[str]"], base_pose: Optional[npt.ArrayLike] = None
) -> RobotModel:
    """Loads a shipped robot by name (``"kr6r700sixx"``) or a description TOML by path.

    base_pose: 4x4 homogeneous matrix (world <- robot base, metres), or None for the identity.
    """
    return RobotModel.from_description(str(robot_description_path(name)), base_pose)


def joint_limits(model: RobotModel, value: Union[float, npt.ArrayLike], own: npt.ArrayLike, where: str) -> np.ndarray:
    """Per-joint limits from a scenario's or suite's `value`: a list gives every joint in its own unit; a
    number is in rad/s (rad/s^2) and applies to the revolute joints, while a prismatic joint (a linear track)
    keeps the robot's `own` limit (model.v_max from the URDF, model.a_max from the description) in m/s
    (m/s^2). Raises ValueError naming `where` and the joint when a prismatic joint has no limit of its own.

    The robot's own limit bounds both: a number is capped at it, joint by joint (3 rad/s for a robot whose
    first joints may turn 1.7 rad/s gives 1.7 there), and a list with a value above it is refused, naming
    the joint; a joint without a limit of its own (none in the URDF) takes the value as given."""
    n = model.num_joints
    own_limits = np.full(n, np.inf) if own is None else np.asarray(own, dtype=float)
    if own_limits.shape != (n,):
        own_limits = np.full(n, np.inf)
    own_limits = np.where(np.isfinite(own_limits) & (own_limits > 0.0), own_limits, np.inf)
    if np.ndim(value) != 0:
        limits = np.asarray(value, dtype=float)
        if limits.shape == (n,):
            for j in range(n):
                if limits[j] > own_limits[j]:
                    raise ValueError(f"{where}: joint '{model.joint_names[j]}' limit {limits[j]:g} is above the "
                                     f"robot's own {own_limits[j]:g} (its URDF velocity limit, or [joints] a_max "
                                     "in the description)")
        return limits
    limits = np.full(n, float(value))
    for j, kind in enumerate(model.joint_types):
        if kind != "prismatic":
            limits[j] = min(limits[j], own_limits[j])
            continue
        if not np.isfinite(own_limits[j]):
            name = model.joint_names[j]
            raise ValueError(f"{where}: joint '{name}' is prismatic (m/s, m/s^2) and a single number is for the "
                             "revolute joints: give a list with a value for every joint, or give the joint a limit "
                             f"of its own (its URDF velocity limit, [joints.{name}] a_max in the description)")
        limits[j] = own_limits[j]
    return limits


@dataclass
class RobotInfo:
    """What ``ssvplan robots`` lists about a robot."""

    name: str
    joints: int
    reach_m: float  # largest distance of the tool frame from the first joint axis over the samples
    ik_kind: str  # "opw" (closed form) or "numeric"
    title: str  # vendor and model, from the description's "Facts:" comment line (else the robot's name)
    capsules: int
    datasheet_reach_m: Optional[float] = None  # from the description's "datasheet reach N mm" comment


def joint_axis(model: RobotModel, joint: int) -> "tuple[np.ndarray, np.ndarray]":
    """A point on a joint's axis (for a revolute joint the point nearest the world origin) and its
    direction, in the world, the other joints at zero (clipped to their limits), from two FK calls."""
    q = np.clip(np.zeros(model.num_joints), model.lower, model.upper)
    lo, hi = max(model.lower[joint], -1.0), min(model.upper[joint], 1.0)
    qa, qb = q.copy(), q.copy()
    qa[joint], qb[joint] = lo, hi
    fa, fb = model.frames(qa)[joint + 1], model.frames(qb)[joint + 1]
    relative = fb[:3, :3] @ fa[:3, :3].T
    axis = np.array([relative[2, 1] - relative[1, 2], relative[0, 2] - relative[2, 0], relative[1, 0] - relative[0, 1]])
    if np.linalg.norm(axis) < 1e-9:  # a prismatic joint: its direction is the frame's motion
        axis = fb[:3, 3] - fa[:3, 3]
        return fa[:3, 3], axis / np.linalg.norm(axis)
    # The axis is the fixed line of the rotation: (I - R) c = p_b - R p_a.
    point = np.linalg.lstsq(np.eye(3) - relative, fb[:3, 3] - relative @ fa[:3, 3], rcond=None)[0]
    return point, axis / np.linalg.norm(axis)


def first_joint_axis(model: RobotModel) -> "tuple[np.ndarray, np.ndarray]":
    """A point on the first joint's axis and its direction, in the world, from two FK calls."""
    return joint_axis(model, 0)


def sampled_reach(model: RobotModel, rng: np.random.Generator, samples: int) -> float:
    """Largest distance of the tool frame from the first joint axis over `samples` joint vectors drawn
    from `rng` within the limits (infinite ranges cut to one turn). ValueError for fewer than one sample
    (no reach can be measured from none)."""
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < 1:
        raise ValueError(f"samples: must be an integer >= 1, got {samples!r}")
    point, axis = first_joint_axis(model)
    lower, upper = np.maximum(model.lower, -np.pi), np.minimum(model.upper, np.pi)
    reach = 0.0
    for q in rng.uniform(lower, upper, size=(samples, model.num_joints)):
        offset = np.asarray(model.fk(q))[:3, 3] - point
        reach = max(reach, float(np.linalg.norm(offset - (offset @ axis) * axis)))
    return reach


def robot_info(name: Union[str, "os.PathLike[str]"], samples: int = 4000, seed: int = 0) -> RobotInfo:
    """Joint count, reach over seeded random samples within the limits (infinite ranges cut to one turn),
    IK kind and title of a shipped robot or a description TOML. ValueError for samples < 1."""
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < 1:
        raise ValueError(f"samples: must be an integer >= 1, got {samples!r}")
    path = robot_description_path(name)
    model = load_robot(path)
    rng = np.random.default_rng(seed)
    reach = sampled_reach(model, rng, samples)
    title, datasheet = model.name, None
    for line in path.read_text().splitlines()[:12]:
        if line.startswith("# ") and "Facts:" in line:
            title = line[2:].split(". Facts:")[0]
        if line.startswith("# ") and "datasheet reach " in line:
            try:
                datasheet = float(line.split("datasheet reach ")[1].split(" mm")[0]) / 1000.0
            except (IndexError, ValueError):
                pass
    return RobotInfo(model.name, model.num_joints, reach, getattr(model, "ik_kind", "numeric"), title,
                     len(model.capsule_names), datasheet)


#: Tool-down seeds found by derived_tool_down_seed(), by robot (name, limits and zero-pose FK in the base
#: frame, so that two different robots of one name do not share a seed).
_DERIVED_SEEDS: Dict[Tuple[object, ...], np.ndarray] = {}


def derived_tool_down_seed(model: RobotModel, attempts: int = 300) -> np.ndarray:
    """A tool-down seed (rad) for a robot without a TOOL_DOWN_SEEDS_DEG entry: a robot brought with
    ``ssvplan fit-capsules``. The numeric IK solves for the tool pointing down at a point in front of the
    base (the shipped seeds' (0.45, 0, 0.45) m, or nearer or further by the robot's reach when that is
    out of reach) from seeded random starts; of the solutions, the one furthest inside the joint limits
    (least sum of squared offsets from the middle of each range, in half ranges) is kept. Deterministic:
    the same robot gives the same seed. Raises ValueError naming the robot if no start reaches a target.
    """
    return _derived_seed(model, away=False, attempts=attempts)


def derived_tool_away_seed(model: RobotModel, attempts: int = 300) -> np.ndarray:
    """A seed (rad) for targets with the tool pointing away from the robot's mounting plane (up in its base
    frame: down in the world for a robot mounted on the ceiling), as derived_tool_down_seed() finds a
    tool-down one: the numeric IK for the tool pointing up at a point in front of and above the base
    (0.2, 0, 0.8) times the robot's reach, or lower when that is out of reach), the solution furthest
    inside the joint limits. Deterministic; raises ValueError naming the robot if no start reaches a target.
    """
    return _derived_seed(model, away=True, attempts=attempts)


def _derived_seed(model: RobotModel, away: bool, attempts: int) -> np.ndarray:
    from .poses import pose_matrix, rpy_matrix, tool_down

    base = np.asarray(model.base_pose)
    lower = np.maximum(np.asarray(model.lower, dtype=float), -np.pi)
    upper = np.minimum(np.asarray(model.upper, dtype=float), np.pi)
    middle = 0.5 * (lower + upper)
    zero_pose = np.linalg.inv(base) @ np.asarray(model.fk(np.clip(np.zeros(model.num_joints), lower, upper)))
    key = (
        model.name,
        away,
        tuple(np.round(lower, 12)),
        tuple(np.round(upper, 12)),
        tuple(np.round(zero_pose, 9).ravel()),
    )
    if key in _DERIVED_SEEDS:
        return _DERIVED_SEEDS[key].copy()
    rng = np.random.default_rng(0)
    reach = sampled_reach(model, rng, 500)
    half_range = np.maximum(0.5 * (upper - lower), 1e-9)
    if away:
        # Up in the base frame, the tool's x axis along the base's (the sampler's rpy(0, 0, heading)).
        rotation = rpy_matrix(0.0, 0.0, 0.0)
        candidates = ([0.2 * reach, 0.0, 0.8 * reach], [0.3 * reach, 0.0, 0.6 * reach], [0.5 * reach, 0.0, 0.4 * reach])
    else:
        rotation = tool_down(np.pi)
        candidates = ([0.45, 0.0, 0.45], [0.6 * reach, 0.0, 0.45], [0.5 * reach, 0.0, 0.5 * reach])
    for local in candidates:
        target = base @ pose_matrix(np.asarray(local), rotation)
        best, best_score = None, np.inf
        for start in rng.uniform(lower, upper, size=(attempts, model.num_joints)):
            q, ok, _ = model.ik(target, start)
            if not ok:
                continue
            q = np.asarray(q, dtype=float)
            score = float(np.sum(((q - middle) / half_range) ** 2))
            if score < best_score:
                best, best_score = q, score
        if best is not None:
            _DERIVED_SEEDS[key] = best
            return best.copy()
    if away:
        raise ValueError(
            f"robot '{model.name}': no pose with the tool pointing away from the mounting plane found above the "
            f"base for a seed (tried points at {reach:.2f} m reach); the layout cannot mount it on the ceiling"
        )
    raise ValueError(
        f"robot '{model.name}': no tool-down pose found in front of the base for a seed (tried (0.45, 0, 0.45) m "
        f"and points at {reach:.2f} m reach); add a seed to ssvplan.robots.TOOL_DOWN_SEEDS_DEG[{model.name!r}]"
    )


def _turned_towards(model: RobotModel, seed: np.ndarray, local_position: npt.ArrayLike) -> np.ndarray:
    """`seed` with joint 1 turned towards local_position (m, in the base frame), clipped to the limits."""
    _, axis_world = first_joint_axis(model)
    axis = np.asarray(model.base_pose)[:3, :3].T @ axis_world
    local = np.asarray(local_position, dtype=float)
    seed = np.array(seed, dtype=float)
    seed[0] += np.sign(axis[2]) * np.arctan2(local[1], local[0])
    return np.clip(seed, model.lower, model.upper)


def tool_away_seed(model: RobotModel, local_position: npt.ArrayLike) -> np.ndarray:
    """IK seed for a target with the tool pointing away from the mounting plane at local_position (m, in
    the robot's base frame): derived_tool_away_seed() with joint 1 turned towards the target."""
    return _turned_towards(model, derived_tool_away_seed(model), local_position)


def tool_down_seed(model: RobotModel, local_position: npt.ArrayLike) -> np.ndarray:
    """IK seed for a tool-down target at local_position (m, in the robot's base frame): the robot's
    TOOL_DOWN_SEEDS_DEG entry (for a robot without one, derived_tool_down_seed()) with joint 1 turned
    towards the target, clipped to the limits."""
    seed = _table_seed(model)
    if seed is None:
        seed = derived_tool_down_seed(model)
    return _turned_towards(model, seed, local_position)


def _table_seed(model: RobotModel) -> Optional[np.ndarray]:
    """The TOOL_DOWN_SEEDS_DEG entry of the model's name, if it is one for this model: a seed per joint,
    within the limits, with the tool pointing down (within 25 degrees) in the base frame. A robot brought
    under a shipped robot's name (a description's name, fit-capsules --name) gets a derived seed instead
    of another robot's."""
    if model.name not in TOOL_DOWN_SEEDS_DEG:
        return None
    seed = np.radians(np.asarray(TOOL_DOWN_SEEDS_DEG[model.name], dtype=float))
    if seed.shape != (model.num_joints,) or np.any(seed < model.lower) or np.any(seed > model.upper):
        return None
    base = np.asarray(model.base_pose)[:3, :3]
    tool_z = base.T @ np.asarray(model.fk(seed))[:3, 2]
    return seed if tool_z[2] < -math.cos(math.radians(25.0)) else None
