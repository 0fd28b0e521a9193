"""Python Planner: references, yielding, priorities, the run() log, and clear errors."""

from __future__ import annotations

import math

import numpy as np
import pytest

import ssvplan

FORWARD = np.radians([0, -30, 30, 0, 0, 0])
ASIDE = np.radians([60, -30, 30, 0, 0, 0])


def base(x: float, y: float, yaw_deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(yaw_deg)), math.sin(math.radians(yaw_deg))
    pose = np.eye(4)
    pose[:2, :2] = [[c, -s], [s, c]]
    pose[:2, 3] = [x, y]
    return pose


# Bases 1.54 m apart, offset 0.1 m: the forearms start a few centimetres apart, inside D_ACT (a start in
# contact is refused).
HEAD_ON = (1.54, 0.1, 180)
D_ACT = 0.1


def robots(b_pose, priorities=(1, 0), goal_a=ASIDE, goal_b=ASIDE, start_a=FORWARD, start_b=FORWARD):
    a = ssvplan.load_robot("kr6r700sixx", base_pose=base(0, 0, 0))
    b = ssvplan.load_robot("kr6r700sixx", base_pose=b_pose)
    return [
        ssvplan.PlannerRobot(a, start_a, goal_a, v_max=3.0, a_max=15.0, task_priority=priorities[0], name="A"),
        ssvplan.PlannerRobot(b, start_b, goal_b, v_max=3.0, a_max=15.0, task_priority=priorities[1], name="B"),
    ]


def test_no_conflict_references_are_the_goals():
    planner = ssvplan.Planner(robots(base(4.0, 0, 180)))
    for _ in range(10):
        assert planner.step() == "ok"
        for i in range(2):
            np.testing.assert_array_equal(planner.reference(i), planner.goal(i))
    assert not planner.diagnostics["pairs"][0]["conflict"]


def test_head_on_conflict_lower_priority_yields_along_tau():
    planner = ssvplan.Planner(robots(base(*HEAD_ON)),
                              ssvplan.PlannerSettings(predict_both_modify=False, activation_margin_m=D_ACT))
    planner.update_kinematics()
    tcp_b = planner.tool_pose(1)[:3, 3]
    assert planner.step() == "avoiding"
    d = planner.diagnostics
    pair = d["pairs"][0]
    assert pair["conflict"] and 0 < pair["clearance_m"] < D_ACT
    assert d["robots"][1]["yielded"] and not d["robots"][0]["modified"]
    assert planner.robot_status(1) == "avoiding" and planner.robot_status(0) == "moving"
    tau_b = -pair["direction"]
    expected = tcp_b + 1.5 * abs(D_ACT - pair["clearance_m"]) * tau_b
    np.testing.assert_allclose(d["robots"][1]["via_point"], expected, atol=1e-12)
    np.testing.assert_allclose(planner.model(1).fk(planner.reference(1))[:3, 3], expected, atol=1e-6)
    assert pair["capsules"][0] in planner.model(0).capsule_names


def test_fixed_order_overrides_the_workpiece_rule():
    settings = ssvplan.PlannerSettings(priority_rule="fixed", fixed_order=[1, 0], predict_both_modify=False,
                                       activation_margin_m=D_ACT)
    planner = ssvplan.Planner(robots(base(*HEAD_ON)), settings)
    planner.step()
    assert planner.diagnostics["robots"][0]["yielded"]
    assert planner.diagnostics["robots"][1]["rank"] == 0


def test_run_log_shapes_and_limits():
    planner = ssvplan.Planner(robots(base(*HEAD_ON)), ssvplan.PlannerSettings(lookahead_s=0.2,
                                                                               activation_margin_m=D_ACT))
    log = planner.run(400)
    K = len(log["t"])
    assert log["q"].shape == (K, 2, 6) and log["tcp"].shape == (K, 2, 3)
    assert log["at_goal"].shape == (K, 2)
    assert len(log["status"]) == K - 1 and log["yielded"].shape == (K - 1, 2)
    assert np.all(np.abs(log["qd"]) <= 3.0 + 1e-12)
    assert np.all(np.abs(log["qdd"]) <= 15.0 + 1e-9)
    assert log["pair_clearances"][0].shape[0] == K
    np.testing.assert_allclose(log["min_clearance"], log["pair_clearances"][0].min(axis=(1, 2)))
    # The initial conflict is resolved: the robots end farther apart than they started.
    assert log["min_clearance"][-1] > log["min_clearance"][0] > 0.0
    assert log["obstacle_clearance"].shape == (K, 2) and np.all(np.isinf(log["obstacle_clearance"]))
    assert log["robot_status"].shape == (K - 1, 2)


def test_run_log_has_every_cycles_guard_evaluations():
    # The log's per-cycle guard evaluations are the cycle diagnostics' count, cycle by cycle: run() of one
    # planner against step() and diagnostics of a second one, same robots and settings.
    settings = ssvplan.PlannerSettings(preset="recommended", activation_margin_m=D_ACT)
    log = ssvplan.Planner(robots(base(*HEAD_ON)), settings).run(300)
    stepped = ssvplan.Planner(robots(base(*HEAD_ON)), settings)
    counts = []
    for _ in range(len(log["status"])):
        stepped.step()
        counts.append(stepped.diagnostics["guard_evaluations"])
    assert log["guard_evaluations"].shape == (len(log["status"]),)
    assert log["guard_evaluations"].dtype.kind == "i"
    np.testing.assert_array_equal(log["guard_evaluations"], counts)
    assert log["guard_evaluations"].max() > 0  # the head-on start makes the guard work


def test_three_robots():
    rs = robots(base(*HEAD_ON))
    c = ssvplan.load_robot("kr6r700sixx", base_pose=base(0.0, 5.0, 0))
    rs.append(ssvplan.PlannerRobot(c, FORWARD, ASIDE, v_max=3.0, a_max=15.0, name="C"))
    planner = ssvplan.Planner(rs, ssvplan.PlannerSettings(activation_margin_m=D_ACT))
    assert planner.pairs == [(0, 1), (0, 2), (1, 2)]
    planner.step()
    pairs = planner.diagnostics["pairs"]
    assert pairs[0]["conflict"] and not pairs[1]["conflict"] and not pairs[2]["conflict"]


def test_guard_stops_robots_sent_straight_at_each_other():
    # Mode none drives both robots to their goals through each other; the guard brakes in time and keeps
    # guard_margin_m at every logged state. Starts apart: B's arm swings into A's path.
    start_b, goal_b = np.radians([-60, -30, 30, 0, 0, 0]), np.radians([15, -30, 30, 0, 0, 0])

    def run(guard: bool):
        planner = ssvplan.Planner(robots(base(1.4, 0.5, 180), start_b=start_b, goal_b=goal_b, start_a=FORWARD,
                                         goal_a=FORWARD),
                                  ssvplan.PlannerSettings(mode="none", guard=guard, guard_margin_m=0.01))
        return planner.run(500)

    assert run(False)["min_clearance"].min() < 0.0
    log = run(True)
    assert log["min_clearance"].min() >= 0.01 - 1e-9
    assert log["braking"].shape == log["modified"].shape and log["braking"].any()
    assert np.all(np.abs(log["qdd"]) <= 15.0 + 1e-9)


def test_goal_blocking_rule_ranks_the_robot_in_the_way_last():
    # A rests at its goal in B's path: the paper's rule ranks A first (it is at its goal), the blocking
    # rule ranks B first.
    start_b, goal_b = np.radians([-60, -30, 30, 0, 0, 0]), np.radians([15, -30, 30, 0, 0, 0])
    ranks = {}
    for rule in ("task_then_goal", "task_then_blocking"):
        settings = ssvplan.PlannerSettings(priority_rule=rule, activation_margin_m=0.05)
        assert settings.priority_rule == rule
        planner = ssvplan.Planner(robots(base(1.4, 0.5, 180), priorities=(0, 0), start_a=FORWARD, goal_a=FORWARD,
                                         start_b=start_b, goal_b=goal_b), settings)
        planner.step()
        ranks[rule] = [r["rank"] for r in planner.diagnostics["robots"]]
        if rule == "task_then_blocking":
            assert planner.diagnostics["robots"][0]["goal_blocking_m"] > 0.05
    assert ranks == {"task_then_goal": [0, 1], "task_then_blocking": [1, 0]}


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda: ssvplan.PlannerSettings(mode="fastest"), "mode: expected one of"),
        (lambda: ssvplan.PlannerSettings(priority_rule="loudest"), "priority_rule: expected"),
        (lambda: ssvplan.Planner(robots(base(4, 0, 180)), ssvplan.PlannerSettings(cycle_time_s=-0.004)),
         "cycle_time_s must be finite and > 0"),
        (lambda: ssvplan.Planner(robots(base(4, 0, 180)), ssvplan.PlannerSettings(lookahead_s=math.nan)),
         "lookahead_s"),
        (lambda: ssvplan.Planner(robots(base(4, 0, 180), goal_b=np.radians([0, 0, 0, 0, 170, 0]))),
         "robot 1 'B': goal\\[4\\]"),
        (lambda: ssvplan.PlannerRobot(ssvplan.load_robot("kr6r700sixx"), np.zeros(5), ASIDE), "start: expected 6"),
        (lambda: ssvplan.PlannerRobot(ssvplan.load_robot("kr6r700sixx"), FORWARD, [np.nan] * 6), "goal: contains NaN"),
        (lambda: ssvplan.Planner([]), "at least one robot"),
        (lambda: ssvplan.Planner(robots(base(4, 0, 180)), ssvplan.PlannerSettings(guard_margin_m=-1.0)),
         "guard_margin_m must be finite and >= 0"),
    ],
)
def test_bad_configuration_raises_value_error(make, message):
    with pytest.raises(ValueError, match=message):
        make()


def test_a_live_goal_at_an_obstacle_raises_naming_capsule_and_obstacle():
    # A table under robot A's tool: lowering the shoulder puts the tool into it. set_goal refuses such a
    # goal (ValueError naming the capsule and the obstacle, the goal unchanged), and takes a clear one.
    table = ssvplan.Obstacle.box([0.55, 0.0, 0.1], [0.3, 0.6, 0.2], name="table")
    for preset in ("recommended", "paper"):
        planner = ssvplan.Planner(robots(base(4.0, 0, 180)), ssvplan.PlannerSettings(preset), [table])
        before = np.array(planner.goal(0))
        into_table = None
        for shoulder in np.arange(-30.0, 90.0, 0.5):
            q = np.radians([0, shoulder, 30, 0, 60, 0])
            try:
                planner.set_goal(0, q)
            except ValueError as error:
                into_table = q
                message = str(error)
                break
            planner.set_goal(0, before)
        assert into_table is not None, preset
        assert "obstacle 'table'" in message and "goal unchanged" in message, message
        assert "capsule '" in message and "robot 0" in message, message
        assert np.array_equal(planner.goal(0), before)
        # The same goal as a tool pose: its IK solution is refused the same way.
        pose = ssvplan.load_robot("kr6r700sixx", base_pose=base(0, 0, 0)).fk(into_table)
        with pytest.raises(ValueError, match="obstacle 'table'") as raised:
            planner.set_goal(0, pose)
        assert "goal unchanged" in str(raised.value)
        assert np.array_equal(planner.goal(0), before)
        planner.set_goal(0, planner.position(0))  # holding where the command is: always taken


def test_reset_restores_the_construction_time_goals_and_tools():
    """reset() kept a goal set live, although it documents the construction-time goals (a blind test of the
    controller's cycle); its tools, priorities and overrides it restored already."""
    table = ssvplan.Obstacle.box([0.55, 0.0, 0.1], [0.3, 0.6, 0.2], name="table")
    planner = ssvplan.Planner(robots(base(4.0, 0, 180)), ssvplan.PlannerSettings("recommended"), [table])
    built = [np.array(planner.goal(i)) for i in range(2)]
    planner.run(400)
    reference = [np.array(planner.position(i)) for i in range(2)]
    planner.reset()
    live = np.array(planner.position(1)) + np.radians([10, 0, 0, 0, 0, 0])
    planner.set_goal(1, live)
    planner.set_tool_capsule(0, [0, 0, 0], [0, 0, 0.05], 0.02)
    planner.run(400)
    assert np.allclose(planner.position(1), live)
    planner.reset()
    for i in range(2):
        assert np.array_equal(planner.goal(i), built[i])
    planner.run(400)
    for i in range(2):  # the same run as before the live changes, bit for bit
        assert np.array_equal(planner.position(i), reference[i]), i


# Five KR6 on a pentagon, each heading across the ring (a crowded cell of a blind test, seed 0): robot
# name, base position (m), base yaw (deg), start and goal (deg).
_RING5 = [
    ("A", [0.5800, 0.0000, 0.0000], 180,
     [0.6316, -101.9839, 102.2237, 0.0000, 89.7602, -180.0000],
     [-19.8643, -60.4759, 98.0242, 0.0000, 52.4516, -180.0000]),
    ("B", [0.1792, 0.5516, 0.0000], 252,
     [18.2844, -94.9492, 85.9666, 0.0000, 98.9826, -180.0000],
     [-41.5121, -99.4197, 99.8813, 0.0000, 89.5384, -180.0000]),
    ("C", [-0.4692, 0.3409, 0.0000], 324,
     [23.8149, -75.0006, 112.7326, 0.0000, 52.2681, -180.0000],
     [-27.2444, -73.6783, 76.0899, 0.0000, 87.5884, -180.0000]),
    ("D", [-0.4692, -0.3409, 0.0000], 396,
     [17.5128, -104.8869, 111.0519, 0.0000, 83.8350, -180.0000],
     [35.7612, -104.1773, 94.8310, 0.0000, 99.3462, -180.0000]),
    ("E", [0.1792, -0.5516, 0.0000], 468,
     [13.5911, -88.8190, 106.1649, 0.0000, 72.6541, -180.0000],
     [1.4109, -63.5151, 65.4165, 0.0000, 88.0986, -180.0000]),
]


def test_a_floor_under_the_robots_does_not_keep_yielding_robots_from_moving_down():
    """A KR6's link 1 (its base column) stays 40 mm above the floor whatever the arm does. The ssv rule
    removes the part of a yielding robot's via point that points into an obstacle the robot is near, and
    read "near" on the closest capsule, link 1: no robot on a floor could yield downwards, and this ring
    took 1.99 s with a floor against 0.96 s without. It now reads the capsules the tool's displacement
    moves (every arm capsule stays over 250 mm above the floor here): the same motion with and without."""
    from ssvplan.scenario import scenario_from_dict

    def makespan(floor: bool) -> float:
        data = {"name": "ring5", "cycle_time_s": 0.004, "duration_s": 6.0,
                "planner": {"preset": "recommended", "mode": "ssv"},
                "robots": [{"name": n, "model": "kr6r700sixx", "base_position_m": base, "base_rpy_deg": [0, 0, yaw],
                            "v_max_rad_s": 3.0, "a_max_rad_s2": 15.0, "start": {"joints_deg": start},
                            "goal": {"joints_deg": goal}} for n, base, yaw, start, goal in _RING5]}
        if floor:
            data["obstacles"] = [{"name": "floor", "type": "plane", "point_m": [0, 0, 0], "normal": [0, 0, 1]}]
        planner = ssvplan.build_planner(scenario_from_dict(data))
        log = planner.run(1500)
        assert log["status"][-1] == ssvplan.PlannerStatus.finished
        assert log["min_clearance"].min() >= planner.settings.guard_margin_m - 1e-9
        if floor:
            assert log["obstacle_clearance"].min() >= planner.settings.guard_margin_m - 1e-9
        return len(log["status"]) * 0.004

    without = makespan(False)
    assert without < 1.5
    assert makespan(True) == pytest.approx(without, rel=0.02)


_ELBOW_UP = np.radians([0, -75.26, 100.61, 0, 64.65, 0])  # README's first example: tool down, 450 mm out


def _facing_pair(goal_deg: float, start_a_deg: float = 60.0, start_b_deg: float = -30.0):
    a = ssvplan.load_robot("kr6r700sixx")
    b = ssvplan.load_robot("kr6r700sixx", base_pose=base(0.9, 0, 180))
    turn = lambda deg: _ELBOW_UP + np.radians([deg, 0, 0, 0, 0, 0])  # noqa: E731
    return [ssvplan.PlannerRobot(a, turn(start_a_deg), turn(goal_deg), v_max=3.0, a_max=15.0, task_priority=1,
                                 name="A"),
            ssvplan.PlannerRobot(b, turn(start_b_deg), turn(goal_deg), v_max=3.0, a_max=15.0, name="B")]


@pytest.mark.parametrize("goal_deg", [11.6, 12.0, 13.0])
def test_two_goals_closer_than_the_activation_are_both_reached(goal_deg):
    # Both turned by the same angle the two tools end 27, 33 and 49 mm apart, under d_act (50 mm): the ssv
    # rule pushed the robots apart below d_act also at their goals, and they hovered there for ever
    # (status avoiding after 3000 cycles). Such a pair now reacts below its goals' clearance.
    planner = ssvplan.Planner(_facing_pair(goal_deg), ssvplan.PlannerSettings("recommended"))
    settings = planner.settings
    closest = math.inf
    for _ in range(1500):
        status = planner.step()
        closest = min(closest, planner.diagnostics.pairs[0].clearance_m)
        if status == ssvplan.PlannerStatus.finished:
            break
    assert status == ssvplan.PlannerStatus.finished
    # A cycle's clearances are of the state it starts from: the next cycle's are at the goals.
    assert planner.step() == ssvplan.PlannerStatus.finished
    at_goals = planner.diagnostics.pairs[0].clearance_m
    assert settings.guard_margin_m < at_goals < settings.activation_margin_m
    assert closest >= at_goals - 1e-9  # approached from afar: never closer than where they end
    assert not planner.diagnostics.pairs[0].conflict
    assert planner.diagnostics.pairs[0].activation_m == pytest.approx(at_goals - 1e-6, abs=1e-9)
    # The same goals set live (a program's next targets), from starts far apart: the same.
    planner = ssvplan.Planner(_facing_pair(60.0, 60.0, -30.0), ssvplan.PlannerSettings("recommended"))
    for i in range(2):
        planner.set_goal(i, _ELBOW_UP + np.radians([goal_deg, 0, 0, 0, 0, 0]))
    for _ in range(1500):
        if planner.step() == ssvplan.PlannerStatus.finished:
            break
    assert planner.step() == ssvplan.PlannerStatus.finished
    assert planner.diagnostics.pairs[0].clearance_m == pytest.approx(at_goals, abs=1e-12)


@pytest.mark.parametrize("goal_deg", [0.0, 10.0])
def test_goals_that_overlap_or_nearly_keep_the_activation_distance(goal_deg):
    # Goals in contact (0 deg) have no clearance to arrive at, and goals 2.3 mm apart (10 deg) are under
    # the guard's rest margin (6 mm), which it would never let the robots reach: a construction with them
    # is refused, a live goal is not. The pair keeps d_act, and the rule keeps the robots apart as before
    # (with the goals' 2.3 mm as its activation it never reacted, and the guard alone held A 6 mm off B).
    planner = ssvplan.Planner(_facing_pair(12.0), ssvplan.PlannerSettings("recommended"))
    for i in range(2):
        planner.set_goal(i, _ELBOW_UP + np.radians([goal_deg, 0, 0, 0, 0, 0]))
    closest = math.inf
    for _ in range(600):
        status = planner.step()
        closest = min(closest, planner.diagnostics.pairs[0].clearance_m)
    assert status != ssvplan.PlannerStatus.finished
    assert planner.diagnostics.pairs[0].activation_m == planner.settings.activation_margin_m
    assert closest >= planner.settings.activation_margin_m - 0.02  # kept well apart, not just by the guard


def test_without_the_guard_every_pair_keeps_the_activation_distance():
    # The paper's preset has no guard to keep a margin on the way: the rule's own d_act stays.
    planner = ssvplan.Planner(_facing_pair(12.0), ssvplan.PlannerSettings("recommended", guard=False))
    planner.step()
    assert planner.diagnostics.pairs[0].activation_m == planner.settings.activation_margin_m


def test_a_tool_change_moves_the_pairs_activation_with_the_goals():
    # B's new tool brings the goals 1.4 mm closer (tool against A's wrist instead of the two forearms):
    # with the activation of the goals without the tool, the pair would be in conflict at its goals.
    planner = ssvplan.Planner(_facing_pair(12.0), ssvplan.PlannerSettings("recommended"))
    planner.set_tool_capsule(1, [0, 0, 0], [0, 0.1, 0.1], 0.05)
    for _ in range(1500):
        if planner.step() == ssvplan.PlannerStatus.finished:
            break
    assert planner.step() == ssvplan.PlannerStatus.finished
    pair = planner.diagnostics.pairs[0]
    assert pair.capsules == ("L5", "tool") and 0.03 < pair.clearance_m < 0.033
    assert not pair.conflict
