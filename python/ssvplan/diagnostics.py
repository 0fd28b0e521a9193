"""What the planner did in its last cycle, as typed objects: ``Planner.diagnostics`` returns a
:class:`CycleDiagnostics` with one :class:`PairDiagnostics` per robot pair and one
:class:`RobotDiagnostics` per robot.

The objects are built once per cycle, on the first access after ``step()``, ``run()`` or ``reset()``,
and then returned as they are: read them as often as you like within a cycle. They are frozen, and their
arrays are read-only. Units: metres, radians, seconds.

The dict keys of earlier versions still read: ``planner.diagnostics["pairs"][0]["clearance_m"]``. Values
read by key are those of the old dicts (statuses as strings, e.g. ``d["robots"][0]["ik_status"] ==
"converged"``); the attributes hold enums (``d.robots[0].ik_status == IkStatus.Converged``).
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import TYPE_CHECKING, Any, Dict, Iterator, Optional, Tuple

import numpy as np

if TYPE_CHECKING:
    from ._core import FilterStatus, IkStatus, PlannerStatus, RobotStatus

__all__ = ["CycleDiagnostics", "PairDiagnostics", "RobotDiagnostics"]


class _DictAccess:
    """Read access by the keys of the old diagnostics dicts: obj["key"], "key" in obj, keys(), items(),
    get(), to_dict(). Only the public dataclass fields are keys."""

    _KEYS: Tuple[str, ...] = ()

    @classmethod
    def _from_fields(cls, values: Dict[str, Any]) -> Any:
        """The object with these field values, as the bindings build it once per cycle: every field given,
        set without the dataclass __init__ (a frozen dataclass sets each field through object.__setattr__,
        which made up most of the cost)."""
        self = object.__new__(cls)
        self.__dict__.update(values)
        self.__post_init__()
        return self

    def __post_init__(self) -> None:
        pass

    def _legacy(self, key: str) -> Any:
        return getattr(self, key)

    def __getitem__(self, key: str) -> Any:
        if key not in self._KEYS:
            raise KeyError(key)
        return self._legacy(key)

    def __contains__(self, key: object) -> bool:
        return key in self._KEYS

    def __iter__(self) -> Iterator[str]:
        return iter(self._KEYS)

    def __len__(self) -> int:
        return len(self._KEYS)

    def keys(self) -> Tuple[str, ...]:
        return self._KEYS

    def items(self) -> Iterator[Tuple[str, Any]]:
        return ((key, self._legacy(key)) for key in self._KEYS)

    def values(self) -> Iterator[Any]:
        return (self._legacy(key) for key in self._KEYS)

    def get(self, key: str, default: Any = None) -> Any:
        return self._legacy(key) if key in self._KEYS else default

    def to_dict(self) -> Dict[str, Any]:
        """The old dict (nested objects as dicts too)."""
        out: Dict[str, Any] = {}
        for key, value in self.items():
            if isinstance(value, tuple) and value and isinstance(value[0], _DictAccess):
                value = [v.to_dict() for v in value]
            out[key] = value
        return out


def _read_only(*arrays: np.ndarray) -> None:
    for array in arrays:
        array.flags.writeable = False


@dataclass(frozen=True, eq=False)
class PairDiagnostics(_DictAccess):
    """One robot pair in the last cycle."""

    robots: Tuple[int, int]
    """Robot indices (a, b), a < b."""
    clearance_m: float
    """Smallest clearance over every capsule pair (negative: overlap)."""
    capsules: Tuple[Optional[str], Optional[str]]
    """Names of the capsules of a and b attaining it (None before the first cycle)."""
    conflict: bool
    """clearance (or the lookahead clearance) below activation_m."""
    activation_m: float
    """The pair's activation distance: activation_margin_m, or (the ssv mode with the guard) for a pair
    whose goals are closer than that, their clearance less 1 um, so that the two robots arrive."""
    both_modify: bool
    """The prediction made the higher-priority robot modify too."""
    predicted_clearance_m: float
    """Next cycle's clearance after yielding (inf if not predicted)."""
    lookahead_clearance_m: float
    """Clearance extrapolated lookahead_s ahead (inf without lookahead)."""
    point_a: np.ndarray
    """Closest point on a's capsule axis, world frame (3,)."""
    point_b: np.ndarray
    """Closest point on b's capsule axis, world frame (3,)."""
    direction: np.ndarray
    """Unit vector from point_b to point_a (3,)."""

    def __post_init__(self) -> None:
        _read_only(self.point_a, self.point_b, self.direction)


@dataclass(frozen=True, eq=False)
class RobotDiagnostics(_DictAccess):
    """One robot in the last cycle."""

    index: int
    """Robot index in the planner."""
    name: str
    """Robot name."""
    status: "RobotStatus"
    """What it did: moving, avoiding, waiting, braking, arrived, disabled, tracking_error or error."""
    rank: int
    """0 = highest priority this cycle."""
    yielded: bool
    """Got a via point as the lower-priority robot of a pair."""
    modified: bool
    """Its reference is a via point (yield, obstacle or both-modify)."""
    waiting: bool
    """Holds (stop_and_wait, zone border, speed override 0)."""
    holds_zone: bool
    """zone_blocking: owns the shared zone."""
    at_goal: bool
    """Rests at its goal."""
    boosted: bool
    """Ranked first because it stalled for deadlock_swap_s."""
    braking: bool
    """The guard replaced its step by full braking."""
    stalled_s: float
    """Time since it last came 2 mm closer to its goal."""
    ik_status: "IkStatus"
    """Of this cycle's via-point IK (Converged if none ran)."""
    ik_iterations: int
    """Iterations of that IK."""
    filter_status: "FilterStatus"
    """Of this cycle's filter update."""
    goal_distance_m: float
    """Tool centre point to goal position."""
    goal_blocking_m: float
    """How far its goal lies in the others' paths (0 unless priority_rule computes it)."""
    via_point: np.ndarray
    """World position of the via point when modified (3,)."""
    obstacle_clearance_m: float
    """Smallest clearance of its capsules to the static obstacles (inf without obstacles)."""
    obstacle: Optional[str]
    """Name of the obstacle attaining it (None without obstacles)."""
    obstacle_capsule: Optional[str]
    """Name of its capsule attaining it."""
    obstacle_conflict: bool
    """The ssv rule reacted to an obstacle."""
    tracking_error_rad: float
    """Largest |measured - command| over its joints (0 without measurement)."""
    ik_status_text: str = field(default="", repr=False)
    """ik_status as the C++ to_string() text (the old dict's value)."""
    filter_status_text: str = field(default="", repr=False)
    """filter_status as the C++ to_string() text (the old dict's value)."""

    def __post_init__(self) -> None:
        _read_only(self.via_point)

    def _legacy(self, key: str) -> Any:
        if key == "status":
            return str(self.status)
        if key == "ik_status":
            return self.ik_status_text
        if key == "filter_status":
            return self.filter_status_text
        return getattr(self, key)


@dataclass(frozen=True, eq=False)
class CycleDiagnostics(_DictAccess):
    """The last cycle of a Planner."""

    cycle: int
    """Cycles run since construction or reset()."""
    time_s: float
    """Simulated time at the end of the cycle."""
    status: "PlannerStatus"
    """What step() returned."""
    min_clearance_m: float
    """Smallest robot-robot clearance."""
    min_obstacle_clearance_m: float
    """Smallest robot-obstacle clearance (inf without obstacles)."""
    step_time_s: float
    """Wall-clock time the cycle took."""
    guard_evaluations: int
    """Evaluations (FK + clearances) the guard made: of time intervals, and of rest states that end a
    failing proof early."""
    pairs: Tuple[PairDiagnostics, ...]
    """One per robot pair, in the order of Planner.pairs."""
    robots: Tuple[RobotDiagnostics, ...]
    """One per robot."""

    def _legacy(self, key: str) -> Any:
        if key == "status":
            return str(self.status)
        return getattr(self, key)


def _keys(cls: type, leave_out: Tuple[str, ...] = ()) -> Tuple[str, ...]:
    return tuple(f.name for f in fields(cls) if f.name not in leave_out and not f.name.endswith("_text"))


PairDiagnostics._KEYS = _keys(PairDiagnostics)
# index and name are new attributes; the old dicts did not have them.
RobotDiagnostics._KEYS = _keys(RobotDiagnostics, ("index", "name"))
CycleDiagnostics._KEYS = _keys(CycleDiagnostics)
