"""The robots shipped with ssvplan and loading a robot by name or path.

A robot is described by a TOML file (``[robot]`` names the URDF, base link and tip link; ``[[capsules]]``
lists the link capsules; ``[joints.<name>]`` may give ``a_max``). Shipped descriptions live in
``ssvplan/data/robots/``.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import List, Optional, Union

import numpy.typing as npt

from ._core import RobotModel

__all__ = ["available_robots", "load_robot", "robot_data_dir", "robot_description_path"]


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
