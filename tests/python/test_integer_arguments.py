"""Integer arguments beyond the C++ int: an index out of range is an IndexOutOfRangeError and any other
integer a ValueError, each naming the argument (pybind11's int caster raised a TypeError, "incompatible
function arguments", that named nothing). What the bindings accepted before, they still accept."""
from __future__ import annotations

import re
from decimal import Decimal
from fractions import Fraction

import numpy as np
import pytest

import ssvplan
from ssvplan import _core

# Python ints just beyond 32 bits and far beyond 64, and numpy integers of 64 bits.
BIG = [2**70, -2**70, 2**31, -2**31 - 1, np.int64(2**40), np.int64(-2**62), np.uint64(2**64 - 1)]

ELBOW_UP = np.radians([0, -75.26, 100.61, 0, 64.65, 0])  # README's first example
ZONE = _core.Obstacle.box([0.45, 0.45, 0.3], [0.2, 0.2, 0.2], name="exchange")


def _turn(a1_deg: float) -> np.ndarray:
    return ELBOW_UP + np.radians([a1_deg, 0, 0, 0, 0, 0])


@pytest.fixture(scope="module")
def model():
    return ssvplan.load_robot("kr6r700sixx")


def _robots(model):
    b = ssvplan.load_robot("kr6r700sixx", base_pose=ssvplan.pose_matrix([0.9, 0, 0], ssvplan.rpy_matrix(0, 0, np.pi)))
    return [ssvplan.PlannerRobot(model, _turn(0), _turn(90), v_max=3.0, a_max=15.0, task_priority=1, name="A"),
            ssvplan.PlannerRobot(b, _turn(-45), _turn(0), v_max=3.0, a_max=15.0, name="B")]


@pytest.fixture(scope="module")
def planner(model):
    planner = ssvplan.Planner(_robots(model), ssvplan.PlannerSettings("recommended", cycle_time_s=0.004))
    planner.step()
    return planner


@pytest.fixture(scope="module")
def cell(model):
    programs = [ssvplan.RobotProgram([ssvplan.ProgramTarget(_turn(90)), ssvplan.ProgramTarget(_turn(0))]),
                ssvplan.RobotProgram()]
    return ssvplan.Cell(_robots(model), ssvplan.PlannerSettings(), programs=programs, zones=[ZONE])


# Every binding that takes an integer: (argument name, whether it is an index, the call with value v).
PLANNER_ROBOT_METHODS = ["a_max", "acceleration", "capsule_names", "capsules", "checked_capsule_names", "enabled",
                         "goal", "model", "position", "reference", "robot_status", "speed_override", "task_priority",
                         "tool_pose", "v_max", "velocity"]
CELL_ROBOT_METHODS = ["cycle_end_times_s", "cycles_completed", "has_program", "program_completed", "state",
                      "target_count", "target_index", "waiting_s", "zone_waiting_s", "zones_held"]
PLANNER_CALLS = {
    **{name: ("robot", lambda p, v, name=name: getattr(p, name)(v)) for name in PLANNER_ROBOT_METHODS},
    "set_enabled": ("robot", lambda p, v: p.set_enabled(v, True)),
    "set_goal": ("robot", lambda p, v: p.set_goal(v, _turn(0))),
    "set_speed_override": ("robot", lambda p, v: p.set_speed_override(v, 0.5)),
    "set_task_priority(robot)": ("robot", lambda p, v: p.set_task_priority(v, 0)),
    "set_tool_capsule": ("robot", lambda p, v: p.set_tool_capsule(v, [0, 0, 0], [0, 0, 0.1], 0.02)),
    "pair_clearances": ("pair", lambda p, v: p.pair_clearances(v)),
    "set_task_priority(priority)": ("priority", lambda p, v: p.set_task_priority(0, v)),
    "run": ("max_cycles", lambda p, v: p.run(v)),
}
CELL_CALLS = {
    **{name: ("robot", lambda c, v, name=name: getattr(c, name)(v)) for name in CELL_ROBOT_METHODS},
    "motion_zones(robot)": ("robot", lambda c, v: c.motion_zones(v, 0)),
    "motion_zones(target)": ("target", lambda c, v: c.motion_zones(0, v)),
    "zone_holder": ("zone", lambda c, v: c.zone_holder(v)),
    "run": ("max_cycles", lambda c, v: c.run(v)),
}
MODEL_CALLS = {
    "PlannerRobot": ("task_priority", lambda m, v: _core.PlannerRobot(m, _turn(0), _turn(0), task_priority=v)),
    "ik": ("max_iterations", lambda m, v: m.ik(m.fk(ELBOW_UP), ELBOW_UP, max_iterations=v)),
    "ik_detailed": ("max_iterations", lambda m, v: m.ik_detailed(m.fk(ELBOW_UP), ELBOW_UP, max_iterations=v)),
    "RobotProgram": ("cycles", lambda m, v: _core.RobotProgram([], cycles=v)),
    "ProgramTarget": ("task_priority", lambda m, v: _core.ProgramTarget(ELBOW_UP, task_priority=v)),
    "motion_touches_zone": ("max_evaluations",
                            lambda m, v: _core.motion_touches_zone(m, ELBOW_UP, _turn(10), ZONE, max_evaluations=v)),
    "motion_capsule_bounds": ("pieces", lambda m, v: _core.motion_capsule_bounds(m, ELBOW_UP, _turn(10), pieces=v)),
    # Already a ValueError naming the setting before IntArg (the settings check their values themselves).
    "PlannerSettings": ("latency_cycles", lambda m, v: _core.PlannerSettings(latency_cycles=v)),
}
INDICES = {"robot", "pair", "target", "zone"}


def _cases(owner, calls):
    return [pytest.param(owner, argument, call, id=f"{owner}.{name}") for name, (argument, call) in calls.items()]


CASES = _cases("planner", PLANNER_CALLS) + _cases("cell", CELL_CALLS) + _cases("model", MODEL_CALLS)


@pytest.mark.parametrize("value", BIG, ids=lambda v: f"{type(v).__name__}({v})")
@pytest.mark.parametrize("owner, argument, call", CASES)
def test_an_integer_beyond_32_bits_names_the_argument(request, owner, argument, call, value):
    with pytest.raises(ValueError) as raised:
        call(request.getfixturevalue(owner), value)
    message = str(raised.value)
    assert isinstance(raised.value, ssvplan.IndexOutOfRangeError) == (argument in INDICES), message
    assert message.startswith(f"{argument}: "), message
    if owner == "model" and argument == "latency_cycles":
        return  # the settings' own message: repr(value)
    assert re.search(rf"(?<![\d-]){int(value)}(?!\d)", message), message
    if argument not in INDICES:
        assert f"{argument}: expected an integer of 32 bits, got {int(value)}" == message


def test_the_index_messages_give_the_range(planner, cell):
    with pytest.raises(ssvplan.IndexOutOfRangeError, match=r"^robot: index 1180591620717411303424 out of range "
                       r"\(planner has 2 robots\)$"):
        planner.position(2**70)
    with pytest.raises(ssvplan.IndexOutOfRangeError, match=r"^pair: index -1180591620717411303424 out of range "
                       r"\(planner has 1 pairs\)$"):
        planner.pair_clearances(-2**70)
    with pytest.raises(ssvplan.IndexOutOfRangeError, match=r"^robot: expected 0\.\.1, got 2147483648$"):
        cell.state(2**31)
    with pytest.raises(ssvplan.IndexOutOfRangeError, match=r"^target: index 1099511627776 out of range \(robot 0 "
                       r"has 2 program targets\)$"):
        cell.motion_zones(0, np.int64(2**40))
    with pytest.raises(ssvplan.IndexOutOfRangeError, match=r"^zone: index -2147483649 out of range \(cell has 1 "
                       r"zones\)$"):
        cell.zone_holder(-2**31 - 1)


def test_an_integer_beyond_the_digit_limit_of_str_is_still_named(planner):
    with pytest.raises(ValueError, match=r"^priority: expected an integer of 32 bits, got an integer of 16610 "
                       r"bits$"):
        planner.set_task_priority(0, 10**5000)


def test_indices_and_integers_within_range_behave_as_before(planner, cell, model):
    for index in (2, 5, -1, np.int64(-1)):
        with pytest.raises(ssvplan.IndexOutOfRangeError, match=rf"^robot: index {int(index)} out of range "
                           r"\(planner has 2 robots\)$"):
            planner.position(index)
    with pytest.raises(ssvplan.IndexOutOfRangeError, match=r"^robot: expected 0\.\.1, got -1$"):
        cell.state(-1)
    # numpy integers, bools and objects with __index__ load as the int caster loaded them.
    np.testing.assert_array_equal(planner.position(np.int64(1)), planner.position(1))
    np.testing.assert_array_equal(planner.position(np.uint8(1)), planner.position(1))
    np.testing.assert_array_equal(planner.position(True), planner.position(1))
    assert cell.state(np.int32(0)) == cell.state(0)
    priority = planner.task_priority(1)
    try:
        for value in (2**31 - 1, -2**31, np.int64(7)):
            planner.set_task_priority(1, value)
            assert planner.task_priority(1) == value
    finally:
        planner.set_task_priority(1, priority)
    assert _core.PlannerRobot(model, ELBOW_UP, ELBOW_UP, task_priority=np.int16(3)).task_priority == 3
    assert _core.ProgramTarget(ELBOW_UP, task_priority=np.int64(2)).task_priority == 2
    assert _core.RobotProgram([], cycles=np.int64(2)).cycles == 2
    with pytest.raises(ValueError, match=r"^max_cycles: must be >= 0"):
        planner.run(-1)


@pytest.mark.parametrize("value", [1.0, 1.5, "1", None, [1]], ids=repr)
def test_a_non_integer_is_still_a_type_error(planner, cell, value):
    for call in (lambda: planner.position(value), lambda: planner.set_task_priority(0, value),
                 lambda: cell.zone_holder(value), lambda: _core.RobotProgram([], cycles=value)):
        with pytest.raises(TypeError, match="incompatible (function|constructor) arguments"):
            call()


def test_a_program_target_priority_that_is_no_integer_is_a_value_error():
    # ProgramTarget takes None or an integer; anything else was pybind11's RuntimeError naming nothing.
    for value in ("high", 1.5):
        expected = rf"^task_priority: expected an integer or None, got {re.escape(repr(value))}$"
        with pytest.raises(ValueError, match=expected):
            _core.ProgramTarget(ELBOW_UP, task_priority=value)


def test_settings_take_numpy_scalars_and_refuse_booleans():
    # Every other binding takes numpy integers; the settings refused them ("expected an integer, got
    # np.int64(3)"), and numpy floats of other widths than 64 bits as numbers.
    settings = ssvplan.PlannerSettings("recommended", latency_cycles=np.int64(3), cycle_time_s=np.float32(0.004))
    assert settings.latency_cycles == 3
    assert settings.cycle_time_s == pytest.approx(0.004)
    settings.latency_cycles = np.uint8(2)
    settings.guard_margin_m = np.int64(0)
    assert (settings.latency_cycles, settings.guard_margin_m) == (2, 0.0)
    for value in (True, np.True_, 1.5, np.float64(2.0), "3", None):
        with pytest.raises(ValueError, match=r"^latency_cycles: expected an integer, got "):
            ssvplan.PlannerSettings("recommended", latency_cycles=value)
    for value in (True, np.False_, "0.004", 1j, np.complex64(1), np.timedelta64(3), Decimal("0.004"),
                  Fraction(1, 250), np.zeros(1), np.array(0.004), None):
        with pytest.raises(ValueError, match=r"^cycle_time_s: expected a number, got "):
            ssvplan.PlannerSettings("recommended", cycle_time_s=value)
    with pytest.raises(ValueError, match=r"^latency_cycles: expected an integer, got "):
        ssvplan.PlannerSettings("recommended", latency_cycles=np.array(3))
    # One number or one per joint: a numpy scalar is the one number.
    settings.tracking_tolerance_rad = np.float32(0.25)
    assert settings.tracking_tolerance_rad == 0.25
    with pytest.raises(ValueError, match=r"^tracking_tolerance_rad: expected a number, got "):
        settings.tracking_tolerance_rad = np.True_
    with pytest.raises(ValueError, match=r"^latency_cycles: expected an integer of 32 bits, got "):
        ssvplan.PlannerSettings("recommended", latency_cycles=np.int64(2**40))


def test_numpy_scalars_for_joint_limits_and_no_truncated_floats(model):
    # One number for every joint (it was read as a joint vector: "expected shape (n,), got ()").
    robots = _robots(model)
    robots[0] = _core.PlannerRobot(model, _turn(0), _turn(90), v_max=np.float32(2.5), a_max=np.int64(10), name="A")
    planner = ssvplan.Planner(robots, ssvplan.PlannerSettings("recommended"))
    fastest = 0.0
    for _ in range(300):
        planner.step()
        fastest = max(fastest, float(np.abs(planner.velocity(0)).max()))
    assert 2.4 < fastest <= 2.5 + 1e-9  # the 90 degree turn reaches the limit given as a float32
    with pytest.raises(ValueError, match=r"^v_max: expected a number, got "):
        _core.PlannerRobot(model, ELBOW_UP, ELBOW_UP, v_max=np.True_)
    # pybind11's int conversion truncated what has __int__ and no __index__: 2.5 as a float32 gave 2.
    for value in (np.float32(2.5), np.float64(2.0), Decimal(2), Fraction(5, 2)):
        with pytest.raises(TypeError, match="incompatible (function|constructor) arguments"):
            _core.PlannerRobot(model, ELBOW_UP, ELBOW_UP, task_priority=value)


def test_a_program_target_attach_that_is_malformed_is_a_value_error():
    # A list for the tuple, and a radius that is no number, were pybind11 RuntimeErrors naming nothing.
    target = _core.ProgramTarget(ELBOW_UP, attach=[[0, 0, 0], [0, 0, 0.1], 0.03])
    assert target.attach
    for attach, expected in (("abc", r"^attach: expected \(p0, p1, radius\)"),
                             (([0, 0, 0], [0, 0, 0.1]), r"^attach: expected \(p0, p1, radius\)"),
                             (5, r"^attach: expected \(p0, p1, radius\)"),
                             (b"abc", r"^attach: expected \(p0, p1, radius\)"),
                             (([0, 0, 0], [0, 0, 0.1], "thick"), r"^attach: radius must be a number, got 'thick'"),
                             (([0, 0, 0], [0, 0, 0.1], True), r"^attach: radius must be a number, got True"),
                             (([0, 0, 0], [0, 0, 0.1], -1.0), r"^attach: radius must be > 0")):
        with pytest.raises(ValueError, match=expected):
            _core.ProgramTarget(ELBOW_UP, attach=attach)
