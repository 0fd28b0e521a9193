"""The paper's two-KR6 scenario in every mode, the outputs of the runner, and scenario errors."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import numpy as np
import pytest

import ssvplan
from ssvplan.cli import main

ROOT = Path(__file__).resolve().parents[2]
PAPER = ROOT / "scenarios" / "paper_kr6r700.toml"


@pytest.fixture(scope="module")
def summaries(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    result = {}
    for mode in ssvplan.scenario.MODES:
        result[mode] = ssvplan.run_scenario(PAPER, out / mode, mode=mode, figures=(mode == "ssv"))
    result["_out"] = out
    literal = ssvplan.run_scenario(PAPER, out / "ssv_literal", mode="ssv", figures=False,
                                   overrides={"activation_margin_m": 0.0, "lookahead_s": 0.0,
                                              "max_via_length_m": float("inf"), "deadlock_swap_s": 0.0,
                                              "slide_length_m": 0.0, "via_turn_rad": 0.0,
                                              "priority_rule": "task_then_goal",
                                              "guard": False})
    result["ssv_literal"] = literal
    return result


def test_scenario_loads_with_the_papers_joint_vectors():
    scenario = ssvplan.load_scenario(PAPER)
    a, b = scenario.robots
    # The reference's IK solutions (degrees): A at P and PA, B at PB and P (elbow up, A6 = 0).
    np.testing.assert_allclose(np.degrees(a.start), [0, -75.26, 100.61, 0, 64.65, 0], atol=0.01)
    np.testing.assert_allclose(np.degrees(a.goal), [90, -75.26, 100.61, 0, 64.65, 0], atol=0.01)
    np.testing.assert_allclose(np.degrees(b.start), [-45, -75.31, 100.67, 0, 64.64, 0], atol=0.01)
    np.testing.assert_allclose(np.degrees(b.goal), [0, -75.26, 100.61, 0, 64.65, 0], atol=0.01)
    assert a.task_priority > b.task_priority


def test_none_collides(summaries):
    s = summaries["none"]
    assert s["collision"] and s["min_clearance_m"] < -0.03
    assert all(s["goal_reached"])
    assert s["min_clearance_pair"] == ["A.L4", "B.L4"]


def test_ssv_avoids_with_a_nearly_unchanged_path_for_a(summaries):
    s = summaries["ssv"]
    assert not s["collision"] and s["min_clearance_m"] >= 0.005 - 1e-9  # the scenario's guard margin
    assert all(s["goal_reached"])
    deviation_a, deviation_b = s["path_deviation_m"]
    assert deviation_a < 0.01 and deviation_b > 5 * deviation_a
    assert s["max_velocity_ratio"] <= 1.0 + 1e-12 and s["max_acceleration_ratio"] <= 1.0 + 1e-9
    assert s["makespan_s"] <= 1.1 * summaries["none"]["makespan_s"]


def test_literal_paper_settings_dip_less_than_no_avoidance(summaries):
    s = summaries["ssv_literal"]
    assert all(s["goal_reached"])
    assert summaries["none"]["min_clearance_m"] < s["min_clearance_m"]
    assert s["path_deviation_m"][0] < s["path_deviation_m"][1]


@pytest.mark.parametrize("mode", ["zone_blocking", "stop_and_wait"])
def test_baselines_are_collision_free_and_slower(summaries, mode):
    s = summaries[mode]
    assert not s["collision"] and all(s["goal_reached"])
    assert s["makespan_s"] > summaries["none"]["makespan_s"]
    assert s["makespan_s"] > summaries["ssv"]["makespan_s"]


def test_summary_keys_are_the_same_for_every_mode(summaries):
    keys = {"mode", "min_clearance_m", "min_clearance_pair", "collision", "goal_reached", "goal_time_s",
            "makespan_s", "max_velocity_ratio", "max_acceleration_ratio", "path_deviation_m", "step_time_us",
            "cycles"}
    for mode in ssvplan.scenario.MODES:
        assert keys <= set(summaries[mode])
        assert set(summaries[mode]["step_time_us"]) == {"mean", "p99", "max"}


def test_outputs_are_written(summaries):
    out = summaries["_out"] / "ssv"
    for name in ("summary.json", "trajectory.npz", "trajectory.png", "distance.png", "profiles.png", "snapshots.png"):
        assert (out / name).stat().st_size > 0
    assert json.loads((out / "summary.json").read_text())["mode"] == "ssv"
    log = np.load(out / "trajectory.npz")
    K = len(log["t"])
    assert log["q"].shape == (2, K, 6) and log["tcp"].shape == (2, K, 3)
    assert log["clearance_A_B"].shape[0] == K
    assert "L4" in list(log["clearance_A_B_capsules_a"])


def test_cli_run_writes_summary(tmp_path, capsys):
    assert main(["run", str(PAPER), "--out", str(tmp_path), "--mode", "none", "--no-figures", "--quiet"]) == 0
    assert json.loads((tmp_path / "summary.json").read_text())["collision"] is True


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "s.toml"
    path.write_text(text)
    return path


BASE = PAPER.read_text()


@pytest.mark.parametrize(
    "edit, message",
    [
        (lambda s: s.replace('model = "kr6r700sixx"', 'model = "kr99"', 1), "unknown robot or unreadable"),
        (lambda s: s.replace("cycle_time_s = 0.004", "cycle_time_s = -0.004"), "cycle_time_s: must be > 0"),
        (lambda s: s.replace("position_m = [0.0, -0.45, 0.5]", "position_m = [0.0, -1.45, 0.5]"), "goal out of reach"),
        (lambda s: s + "\n[[robots\n", "not valid TOML"),
        (lambda s: s.replace("via_gain = 1.5", "via_gains = 1.5"), "unknown setting 'via_gains'"),
        (lambda s: s.replace("a_max_rad_s2 = 15.0", "a_max_rad_s2 = -15.0", 1), "a_max_rad_s2: must be > 0"),
        (lambda s: s.replace('name = "B"', 'name = "A"'), "names must be unique"),
        (lambda s: s.replace("guard = true", 'guard = "yes"'), "planner.guard: expected true or false"),
        (lambda s: s.replace("via_gain = 1.5", 'via_gain = "1.5"'), "planner.via_gain: expected a number"),
        # An inverted zone box, refused at load, not when zone_blocking runs after the other modes.
        (lambda s: s.replace("zone_min = [0.40, -0.6, 0.0]", "zone_min = [0.60, -0.6, 0.0]"),
         r"planner.zone_min: must be <= zone_max"),
        # More cycles than a run may log (and than the C++ loop's int counts): an error, not a traceback.
        (lambda s: s.replace("duration_s = 8.0", "duration_s = 1e7"), r"duration_s: 1e\+07 s .* at most 10000000"),
        # Finite but meaningless angles: at 1e300 deg the orientation keeps no precision.
        (lambda s: s.replace("base_rpy_deg = [0.0, 0.0, 180.0]", "base_rpy_deg = [0.0, 0.0, 1e300]"),
         r"robots\[1\] \('B'\)\.base_rpy_deg: angle 1e\+300 deg is beyond \+-360000 deg"),
        (lambda s: s.replace("yaw_deg = 90.0", "yaw_deg = -4e5"),
         r"robots\[0\] \('A'\)\.goal\.yaw_deg: angle -400000 deg"),
        (lambda s: s.replace("seed_deg = [90, -75,", "seed_deg = [9e20, -75,"),
         r"robots\[0\] \('A'\)\.goal\.seed_deg: angle 9e\+20 deg"),
    ],
)
def test_bad_scenarios_name_file_and_field(tmp_path, edit, message):
    path = _write(tmp_path, edit(BASE))
    with pytest.raises(ValueError, match=message) as info:
        ssvplan.load_scenario(path)
    assert str(path) in str(info.value)


def test_missing_scenario_file(tmp_path):
    with pytest.raises(ValueError, match="cannot read the scenario file"):
        ssvplan.load_scenario(tmp_path / "missing.toml")


def test_cli_reports_errors_without_traceback(tmp_path, capsys):
    assert main(["run", str(tmp_path / "missing.toml"), "--out", str(tmp_path)]) == 2
    assert "cannot read the scenario file" in capsys.readouterr().err


def test_python_example_runs(capsys):
    import runpy

    runpy.run_path(str(ROOT / "examples" / "python_planner.py"), run_name="__main__")
    assert "closest approach" in capsys.readouterr().out


def test_a_position_target_without_seed_falls_back_to_the_robots_tool_down_seed():
    """A start given as a tool pose without seed_deg: the IK from zeros does not converge for the KR6 (its
    zero pose points the arm forward, far from elbow up), so the robot's tool-down seed is tried before the
    target is refused; an explicit seed_deg that fails is named in the error."""
    import math
    import tomllib

    from ssvplan.scenario import ScenarioError, pose_matrix, scenario_from_dict, tool_down

    table = tomllib.loads(PAPER.read_text())
    robot = table["robots"][0]
    del robot["start"]["seed_deg"]
    model = ssvplan.load_robot("kr6r700sixx")
    target = pose_matrix(robot["start"]["position_m"], tool_down(math.radians(robot["start"]["yaw_deg"])))
    assert not model.ik(target, np.zeros(6))[1]
    scenario = scenario_from_dict(table)
    start = scenario.robots[0].start
    np.testing.assert_allclose(np.asarray(scenario.robots[0].model.fk(start)), target, atol=1e-6)
    robot["start"]["seed_deg"] = [0, 0, 0, 0, 0, 0]
    with pytest.raises(ScenarioError, match=r"start: goal out of reach.*from seed_deg \[0.0, 0.0"):
        scenario_from_dict(table)


def _without_seeds(robot: dict) -> None:
    for key in ("start", "goal"):
        robot[key].pop("seed_deg", None)


def test_robots_with_different_joint_counts_run_and_write_every_output(tmp_path):
    """A six-axis KR6 beside a seven-axis iiwa7: the run's q is padded to seven joints, the limits with
    them (the padded joint rests at 0 against an infinite limit), and every figure draws each robot's own
    joints. This failed when the limits were gathered into one array."""
    import tomllib

    from ssvplan.scenario import run_scenario, scenario_from_dict, simulate

    table = tomllib.loads(PAPER.read_text())
    table["robots"][1]["model"] = "iiwa7"
    table["robots"][1]["base_position_m"] = [1.1, 0.0, 0.0]  # the larger arm, further away: the starts apart
    _without_seeds(table["robots"][1])
    scenario = scenario_from_dict(table, PAPER)
    assert [r.model.num_joints for r in scenario.robots] == [6, 7]
    run = simulate(scenario, "ssv")
    assert run.q.shape[0] == 2 and run.q.shape[2] == 7
    assert run.v_max.shape == (2, 7) and np.isinf(run.v_max[0, 6]) and run.v_max[1, 6] == 3.0
    assert np.all(run.q[0, :, 6] == 0.0)
    path = tmp_path / "mixed.toml"
    path.write_text(PAPER.read_text().replace('model = "kr6r700sixx"\nbase_position_m = [0.9',
                                              'model = "iiwa7"\nbase_position_m = [1.1', 1))
    text = path.read_text()
    b = text.index('name = "B"')
    import re

    path.write_text(text[:b] + re.sub(r", seed_deg = \[[^\]]*\]", "", text[b:]))
    summary = run_scenario(path, tmp_path / "out", mode="ssv")
    assert summary["collision"] is False and all(summary["goal_reached"])
    for name in ("summary.json", "trajectory.npz", "profiles.png", "distance.png", "snapshots.png"):
        assert (tmp_path / "out" / name).is_file(), name
    # The log says which of the padded joints are each robot's (the padding was indistinguishable from a
    # joint at 0; blind test).
    with np.load(tmp_path / "out" / "trajectory.npz") as log:
        assert log["num_joints"].tolist() == [6, 7]


def _track_robot(tmp_path: Path, a_max_rail: "float | None") -> Path:
    """The KR6 on a 1.2 m linear track (a prismatic first joint, 1 m/s in the URDF) 0.25 m up."""
    data = Path(ssvplan.__file__).parent / "data" / "robots"
    urdf = (data / "kr6r700sixx.urdf").read_text()
    urdf = urdf.replace('<link name="base_link"/>', '<link name="rail_link"/>\n  <link name="base_link"/>', 1)
    rail = ('  <joint name="rail" type="prismatic">\n    <parent link="rail_link"/>\n    <child link="base_link"/>\n'
            '    <origin xyz="0 0 0.25" rpy="0 0 0"/>\n    <axis xyz="0 1 0"/>\n'
            '    <limit lower="-0.6" upper="0.6" effort="1000" velocity="1.0"/>\n  </joint>\n')
    at = urdf.index('  <joint name="joint_a1"')
    (tmp_path / "track.urdf").write_text(urdf[:at] + rail + urdf[at:])
    description = (data / "kr6r700sixx.toml").read_text()
    for old, new in (('name = "kr6r700sixx"', 'name = "kr6_track"'),
                     ('urdf = "kr6r700sixx.urdf"', 'urdf = "track.urdf"'),
                     ('base_link = "base_link"', 'base_link = "rail_link"')):
        description = description.replace(old, new)
    if a_max_rail is not None:
        description += f"\n[joints.rail]\na_max = {a_max_rail}\n"
    (tmp_path / "track.toml").write_text(description)
    return tmp_path / "track.toml"


def test_a_number_for_v_max_and_a_max_leaves_a_prismatic_joint_at_its_own_limits(tmp_path):
    """v_max_rad_s = 3 is 3 rad/s for the arm's joints, not 3 m/s for the track it rides on: a prismatic
    joint keeps its URDF velocity limit and its description's a_max, and without an a_max of its own the
    scenario is refused, naming the field and the joint."""
    import tomllib

    from ssvplan.scenario import ScenarioError, scenario_from_dict, simulate

    model = ssvplan.load_robot(_track_robot(tmp_path, None))
    assert model.joint_types == ["prismatic"] + ["revolute"] * 6
    table = tomllib.loads(PAPER.read_text())
    table["robots"][0]["model"] = str(tmp_path / "track.toml")
    _without_seeds(table["robots"][0])
    with pytest.raises(ScenarioError, match=r"robots\[0\] \('A'\)\.a_max_rad_s2: joint 'rail' is prismatic"):
        scenario_from_dict(table)
    _track_robot(tmp_path, 4.0)
    scenario = scenario_from_dict(table)
    np.testing.assert_array_equal(scenario.robots[0].v_max, [1.0] + [3.0] * 6)
    np.testing.assert_array_equal(scenario.robots[0].a_max, [4.0] + [15.0] * 6)
    run = simulate(scenario, "ssv")
    assert np.max(np.abs(run.qd[0, :, 0])) <= 1.0 * (1 + 1e-9)
    assert np.max(np.abs(run.qd[0, :, 1:7])) <= 3.0 * (1 + 1e-9)
    # A list gives every joint in its own unit.
    table["robots"][0]["v_max_rad_s"] = [0.5] + [2.0] * 6
    np.testing.assert_array_equal(scenario_from_dict(table).robots[0].v_max, [0.5] + [2.0] * 6)


def test_a_single_robot_scenario_writes_its_figures_and_strict_json(tmp_path):
    """One robot has no robot pair: the distance figure crashed on it (IndexError, the run half written) and
    summary.json held `Infinity`, which strict JSON parsers refuse (found by blind tests)."""
    text = (ROOT / "scenarios" / "paper_kr6r700.toml").read_text()
    second = [i for i in range(len(text)) if text.startswith("[[robots]]", i)][1]
    path = tmp_path / "one.toml"
    path.write_text(text[:second])
    assert main(["run", str(path), "--out", str(tmp_path / "out"), "--mode", "ssv", "--no-replay", "--quiet"]) == 0
    raw = (tmp_path / "out" / "summary.json").read_text()
    summary = json.loads(raw, parse_constant=lambda name: pytest.fail(f"summary.json holds {name}"))
    assert summary["min_clearance_m"] is None and summary["min_clearance_pair"] is None
    assert summary["min_clearance_time_s"] is None  # was 0.0 (two blind tests)
    assert all(summary["goal_reached"])
    for figure in ("trajectory.png", "profiles.png", "snapshots.png"):
        assert (tmp_path / "out" / figure).stat().st_size > 0


_CEILING = """
name = "ceiling"
cycle_time_s = 0.004
duration_s = 5.0
[planner]
preset = "recommended"
[[robots]]
name = "CEIL"
model = "irb120"
base_position_m = [0.55, 0.45, 1.30]
base_rpy_deg = [180.0, 0.0, 0.0]
v_max_rad_s = 3.0
a_max_rad_s2 = 15.0
start = { joints_deg = [0, 0, 0, 0, 30, 0] }
goal = { position_m = [0.55, 0.30, 0.55], tool = "down", yaw_deg = 90.0 }
[[robots]]
name = "FAR"
model = "kr6r700sixx"
base_position_m = [3.0, 0.0, 0.0]
v_max_rad_s = 3.0
a_max_rad_s2 = 15.0
start = { joints_deg = [0, -75, 100, 0, 65, 0] }
goal = { joints_deg = [10, -75, 100, 0, 65, 0] }
"""


def test_a_pose_target_of_a_ceiling_arm_takes_the_closed_form_ik():
    """A tool-down pose below an arm on the ceiling: the numeric IK from zeros and from the (floor robot's)
    tool-down seed did not converge, and the loader called the pose out of reach, although the closed-form IK
    has solutions within the limits (a blind test): it now takes the one nearest to the seed."""
    scenario = ssvplan.scenario.scenario_from_dict(tomllib.loads(_CEILING))
    robot = scenario.robots[0]
    pose = np.asarray(robot.model.fk(robot.goal))
    assert np.allclose(pose[:3, 3], [0.55, 0.30, 0.55], atol=1e-9)
    assert np.allclose(pose[:3, 2], [0, 0, -1], atol=1e-9)  # tool down
    solutions = robot.model.ik_solutions(pose, np.zeros(6))
    assert np.allclose(robot.goal, solutions[0])
    # Out of reach stays an error, and says that the closed form has no solution either.
    data = tomllib.loads(_CEILING)
    data["robots"][0]["goal"]["position_m"] = [0.55, 0.30, -2.0]
    with pytest.raises(ssvplan.scenario.ScenarioError, match=r"robots\[0\] \('CEIL'\)\.goal: goal out of reach: .*"
                       r"closed-form IK has no solution within the joint limits"):
        ssvplan.scenario.scenario_from_dict(data)


def test_joints_deg_gives_a_prismatic_joint_in_metres(tmp_path):
    """joints_deg in the units a pendant shows: degrees for the arm's joints, metres for the track it rides
    on. A track position of 0.5 was read as 0.5 deg (8.7 mm), and its limits were printed in degrees (found
    by a blind test)."""
    import tomllib

    from ssvplan.scenario import ScenarioError, scenario_from_dict

    _track_robot(tmp_path, 4.0)
    table = tomllib.loads(PAPER.read_text())
    table["robots"][0]["model"] = str(tmp_path / "track.toml")
    table["robots"][0]["start"] = {"joints_deg": [0.3, 0, -75, 100, 0, 65, 0]}
    table["robots"][0]["goal"] = {"joints_rad": [-0.2, 0, -1.3, 1.7, 0, 1.1, 0]}
    robot = scenario_from_dict(table).robots[0]
    np.testing.assert_allclose(robot.start, [0.3, *np.radians([0, -75, 100, 0, 65, 0])], rtol=0, atol=1e-15)
    assert robot.goal[0] == -0.2
    table["robots"][0]["start"]["joints_deg"][0] = 50.0
    with pytest.raises(ScenarioError, match=r"robots\[0\] \('A'\)\.start: joint rail = 50\.0000 m is outside its "
                       r"limits \[-0\.6000 m, 0\.6000 m\]"):
        scenario_from_dict(table)


def test_a_pose_target_whose_first_ik_solution_is_in_contact_takes_another():
    """Without seed_deg, the solution the IK found first was kept even when it put a link into an obstacle,
    and the scenario was refused although another solution was clear (a UR5e in a ring of robots needed a
    seed_deg; found by a blind test). Now the tool-down seed's solution and the closed-form ones are tried,
    and the first clear one is taken; an explicit seed_deg is kept as given."""
    import tomllib

    from ssvplan.scenario import obstacle_contact, scenario_from_dict

    table = tomllib.loads(PAPER.read_text())
    robot = table["robots"][0]
    robot["goal"] = {"position_m": [0.40, 0.10, 0.35], "tool": "down"}
    first = scenario_from_dict(table).robots[0]
    elbow = np.asarray(first.model.capsules(first.goal)[0])[2, 1]  # the far end of L2
    post = {"name": "post", "type": "sphere", "center_m": (elbow + [0.0, 0.0, 0.25]).tolist(), "radius_m": 0.12}
    table["obstacles"] = [post]
    scenario = scenario_from_dict(table)
    obstacle = scenario.obstacles[0]
    assert "capsule 'L2' is in contact with obstacle 'post'" in obstacle_contact(first.model, first.goal, [obstacle])
    goal = scenario.robots[0].goal
    assert obstacle_contact(scenario.robots[0].model, goal, [obstacle]) is None
    np.testing.assert_allclose(scenario.robots[0].model.fk(goal)[:3, 3], [0.40, 0.10, 0.35], atol=1e-9)
    # A seed_deg that leads to the first solution keeps it (the planner's setup then names the contact).
    robot["goal"]["seed_deg"] = np.degrees(first.goal).tolist()
    np.testing.assert_allclose(scenario_from_dict(table).robots[0].goal, first.goal, rtol=0, atol=1e-12)

