"""Input the loaders and bindings must refuse or bound (found by feeding them inputs nobody had tried):
joint limits above the robot's own, seeds of another robot under a shipped name, the interlock mode
without zones, too long joint vectors, an a_max the filter cannot keep exact."""
from __future__ import annotations

import copy
import re
import tomllib
from pathlib import Path

import numpy as np
import pytest

import ssvplan
from ssvplan import _core, bench, programs, robots
from ssvplan.robots import joint_limits
from ssvplan.scenario import ScenarioError, scenario_from_dict

ROOT = Path(__file__).resolve().parents[2]


def test_a_number_is_capped_at_each_joints_own_limit_and_a_list_above_it_is_refused():
    iiwa = ssvplan.load_robot("iiwa7")  # joints 1 and 2 turn at most 1.71 rad/s
    limits = joint_limits(iiwa, 3.0, iiwa.v_max, "robots[0].v_max_rad_s")
    np.testing.assert_allclose(limits, np.minimum(3.0, iiwa.v_max))
    assert limits[0] < 3.0 and limits[-1] == 3.0
    with pytest.raises(ValueError, match=r"robots\[0\].v_max_rad_s: joint 'joint_a1' limit 3 is above"):
        joint_limits(iiwa, [3.0] * 7, iiwa.v_max, "robots[0].v_max_rad_s")
    kr6 = ssvplan.load_robot("kr6r700sixx")  # every joint above 3 rad/s: unchanged
    np.testing.assert_array_equal(joint_limits(kr6, 3.0, kr6.v_max, "x"), np.full(6, 3.0))


def test_a_scenario_list_above_the_urdf_limit_names_robot_and_joint():
    data = tomllib.loads((ROOT / "scenarios" / "paper_kr6r700.toml").read_text())
    bad = copy.deepcopy(data)
    bad["robots"][0]["v_max_rad_s"] = [3.0, 3.0, 3.0, 3.0, 3.0, 20.0]  # A6 turns at most 10.7 rad/s
    with pytest.raises(ScenarioError, match=r"v_max_rad_s: joint '.*6' limit 20 is above"):
        scenario_from_dict(bad, ROOT / "scenarios" / "paper_kr6r700.toml")


def test_a_shipped_name_on_another_robot_gets_no_seed_of_the_shipped_one(monkeypatch):
    iiwa = ssvplan.load_robot("iiwa7")
    assert robots._table_seed(iiwa) is not None  # its own entry: 7 values, tool down
    monkeypatch.setitem(robots.TOOL_DOWN_SEEDS_DEG, "iiwa7", robots.TOOL_DOWN_SEEDS_DEG["kr6r700sixx"])
    assert robots._table_seed(iiwa) is None  # 6 values for 7 joints: derived instead
    seed = robots.tool_down_seed(iiwa, [0.45, 0.0, 0.45])
    assert seed.shape == (7,)
    monkeypatch.setitem(robots.TOOL_DOWN_SEEDS_DEG, "iiwa7", [0, 0, 0, 0, 0, 0, 0])  # the tool points up
    assert robots._table_seed(iiwa) is None


def test_models2_takes_the_robot_of_robots_in_place_of_the_kr6():
    layout = bench.LAYOUTS["models2"]
    assert [m.name for m in bench._models("kr6r700sixx", layout)] == ["kr6r700sixx", "gp7"]
    assert [m.name for m in bench._models("irb120", layout)] == ["irb120", "gp7"]
    assert [m.name for m in bench._models("gp7", layout)] == ["gp7", "kr6r700sixx"]


def test_the_interlock_mode_needs_zones_and_is_not_a_planner_setting(tmp_path):
    path = ROOT / "scenarios" / "paper_kr6r700.toml"
    with pytest.raises(ScenarioError, match=r"paper_kr6r700.toml: mode 'interference_zones' needs \[\[zones\]\]"):
        ssvplan.run_scenario(path, tmp_path / "iz", mode="interference_zones", figures=False)
    with pytest.raises(ScenarioError, match=r"--mode interference_zones"):
        ssvplan.run_scenario(path, tmp_path / "set", figures=False, overrides={"mode": "interference_zones"})
    assert not (tmp_path / "iz" / "summary.json").exists()


def test_the_summary_gives_the_activation_margin_the_preset_set(tmp_path):
    summary = ssvplan.run_scenario(ROOT / "scenarios" / "paper_kr6r700.toml", tmp_path, figures=False)
    assert summary["activation_margin_m"] == _core.PlannerSettings("recommended").activation_margin_m == 0.05


def test_a_program_target_with_too_many_joints_is_a_value_error():
    # It used to write past the joint vector's storage first (an abort from about 32 values).
    for n in (13, 100):
        with pytest.raises(ValueError, match=rf"joints: too many values \({n}, at most 12\)"):
            _core.ProgramTarget(np.zeros(n))


def test_limits_the_filter_cannot_keep_exact_are_refused():
    model = ssvplan.load_robot("kr6r700sixx")
    q = np.radians([0, -90, 90, 0, 0, 0])
    for a_max, ok in ((1e6, True), (1e12, False)):
        robot = _core.PlannerRobot(model, q, q, v_max=np.full(6, 3.0), a_max=np.full(6, a_max), name="A")
        if ok:
            _core.Planner([robot], _core.PlannerSettings())
        else:
            with pytest.raises(ValueError, match=r"a_max\[0\] = 1e\+12 with v_max\[0\] = 3 is beyond what the filter "
                               r"keeps exact"):
                _core.Planner([robot], _core.PlannerSettings())
    # A tiny v_max is named with a_max (it was blamed on a_max alone), and in a scenario by its fields.
    table = tomllib.loads((Path(__file__).resolve().parents[2] / "scenarios" / "paper_kr6r700.toml").read_text())
    table["robots"][1]["v_max_rad_s"] = 1e-300
    with pytest.raises(ScenarioError, match=r"robots\[1\] \('B'\): a_max_rad_s2\[0\] = 15 with v_max_rad_s\[0\] = "
                       r"1e-300 is beyond what the filter keeps exact.*v_max too small or a_max too large"):
        ssvplan.build_planner(scenario_from_dict(table))
    with pytest.raises(ValueError, match="zone_precompute_max_cycles must be >= 1"):
        robot = _core.PlannerRobot(model, q, q, v_max=np.full(6, 3.0), a_max=np.full(6, 15.0), name="A")
        _core.Planner([robot], _core.PlannerSettings(zone_precompute_max_cycles=0))


def test_replay_of_a_truncated_or_foreign_npz_names_the_file(tmp_path):
    from ssvplan.replay import ReplayError, write_replay_from_npz

    (tmp_path / "trajectory.npz").write_bytes(b"PK\x03\x04 truncated")
    with pytest.raises(ReplayError, match=r"trajectory.npz: not a readable trajectory.npz \(BadZipFile"):
        write_replay_from_npz(tmp_path)
    np.save(tmp_path / "one.npy", np.zeros(3))
    (tmp_path / "one.npy").rename(tmp_path / "trajectory.npz")
    with pytest.raises(ReplayError, match="not a trajectory.npz archive"):
        write_replay_from_npz(tmp_path)
    with pytest.raises(ReplayError, match="max_frames: expected an integer >= 2"):
        write_replay_from_npz(tmp_path, max_frames=0)
    assert not (tmp_path / "replay.html").exists()


def test_layout_all_runs_every_layout_the_robot_can_serve_and_lists_the_others(tmp_path, capsys):
    from ssvplan.cli import main

    code = main(["bench", "tasks", "--robots", "irb120", "--layout", "all", "--count", "1", "--seed", "11",
                 "--modes", "ssv", "--jobs", "1", "--out", str(tmp_path), "--quiet"])
    assert code == 2  # not every layout ran
    skipped = (tmp_path / "skipped.txt").read_text()
    assert skipped.startswith("row3: ") and "ceiling: " in skipped and "out of its reach" in skipped
    ran = {p.parent.name for p in tmp_path.glob("*/tasks.csv")}
    assert ran == set(bench.LAYOUTS) - {"row3", "ceiling"}
    assert not (tmp_path / "row3").exists()  # nothing is made for a layout out of reach
    assert "layout ceiling skipped" in capsys.readouterr().err
    code = main(["bench", "tasks", "--layout", "all", "--set", "foo=1", "--out", str(tmp_path / "x"), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("unknown planner setting 'foo'") == 1  # refused once, up front
    assert not (tmp_path / "x").exists()


def test_resume_compares_the_robot_a_description_file_names(tmp_path, monkeypatch):
    description = tmp_path / "bot.toml"
    description.write_text("# a robot description\n")  # only its text counts
    monkeypatch.chdir(tmp_path)
    assert bench.robot_identity("bot.toml") == bench.robot_identity(str(description))  # the same file
    before = bench.robot_identity("bot.toml")
    description.write_text(description.read_text() + "# changed\n")
    assert bench.robot_identity("bot.toml") != before  # another file behind the same name
    assert bench.robot_identity("kr6r700sixx") == "kr6r700sixx"  # a shipped name as it is


def test_a_scenario_nested_too_deeply_is_a_scenario_error(tmp_path):
    # tomllib parses nested arrays recursively: a RecursionError escaped before.
    path = tmp_path / "deep.toml"
    path.write_text("cycle_time_s = " + "[" * 5000 + "]" * 5000 + "\n")
    with pytest.raises(ScenarioError, match=r"deep.toml: .*nested too deeply"):
        ssvplan.load_scenario(path)


def test_an_int_beyond_the_float_range_is_a_value_error_naming_the_setting():
    # pybind's cast failed with a RuntimeError that named nothing.
    with pytest.raises(ValueError, match=r"cycle_time_s: expected a number within the range of a float"):
        _core.PlannerSettings(cycle_time_s=10**400)
    model = ssvplan.load_robot("kr6r700sixx")
    q = np.radians([0, -90, 90, 0, 0, 0])
    with pytest.raises(ValueError, match=r"v_max: expected a number within the range of a float"):
        _core.PlannerRobot(model, q, q, v_max=10**400, name="A")


def test_an_obstacle_beyond_the_coordinate_bound_is_refused_at_setup():
    # Beyond kMaxCoordinate (2^101 m, about 2.5e30) the distance queries could overflow: a collision read as far.
    model = ssvplan.load_robot("kr6r700sixx")
    q = np.radians([0, -90, 90, 0, 0, 0])
    robot = _core.PlannerRobot(model, q, q, v_max=np.full(6, 3.0), a_max=np.full(6, 15.0), name="A")
    far = _core.Obstacle.sphere([1e31, 0.0, 0.0], 0.1, name="far")
    with pytest.raises(ValueError, match=r"obstacle 0 'far' .*beyond 2\^101 m"):
        _core.Planner([robot], _core.PlannerSettings(), obstacles=[far])
    _core.Planner([robot], _core.PlannerSettings(), obstacles=[_core.Obstacle.sphere([1.0, 0, 0], 0.1, name="near")])


def test_an_index_out_of_range_is_a_value_error_and_an_index_error_naming_the_range():
    scenario = ssvplan.load_scenario(ROOT / "scenarios" / "pick_place_2kr6.toml")
    planner = ssvplan.build_planner(scenario)
    for call in (lambda: planner.position(2), lambda: planner.position(-1), lambda: planner.pair_clearances(1)):
        with pytest.raises(ssvplan.IndexOutOfRangeError) as raised:
            call()
        assert isinstance(raised.value, ValueError) and isinstance(raised.value, IndexError)
    with pytest.raises(ValueError, match=r"robot: index 2 out of range \(planner has 2 robots\)"):
        planner.position(2)
    with pytest.raises(ValueError, match=r"pair: index 1 out of range \(planner has 1 pairs\)"):
        planner.pair_clearances(1)
    cell = programs.build_cell(scenario)
    with pytest.raises(ValueError, match=r"zone: index 7 out of range \(cell has \d+ zones\)"):
        cell.zone_holder(7)
    with pytest.raises(IndexError, match=r"robot: expected 0..1, got 3"):
        cell.zones_held(3)
    # A program target out of range was an empty list: no zone, read as "this motion needs none".
    count = cell.target_count(0)
    assert count == len(scenario.robots[0].program) > 0
    cell.motion_zones(0, count - 1)
    for target in (count, -1):
        with pytest.raises(ssvplan.IndexOutOfRangeError, match=rf"target: index {target} out of range \(robot 0 has "
                           rf"{count} program targets\)"):
            cell.motion_zones(0, target)


def _first_program_entry_with(data, key):
    return next(e for r in data["robots"] for e in r.get("program", []) if key in e)


@pytest.mark.parametrize("scenario, field, edit", [
    ("paper_kr6r700.toml", r"robots\[0\] \('A'\)\.tool_capsule\.p0_m",
     lambda d: d["robots"][0].__setitem__("tool_capsule", {"p0_m": [2.6e30, 0, 0], "p1_m": [0, 0, 0.1],
                                                           "radius_m": 0.04})),
    ("paper_kr6r700.toml", r"robots\[0\] \('A'\)\.tool_capsule\.radius_m",
     lambda d: d["robots"][0].__setitem__("tool_capsule", {"p0_m": [0, 0, 0], "p1_m": [0, 0, 0.1],
                                                           "radius_m": 2.6e30})),
    ("paper_kr6r700.toml", r"robots\[0\] \('A'\)\.base_position_m",
     lambda d: d["robots"][0].__setitem__("base_position_m", [0, -2.6e30, 0])),
    ("pick_place_2kr6.toml", r"program\[\d+\]\.attach\.p1_m",
     lambda d: _first_program_entry_with(d, "attach")["attach"].__setitem__("p1_m", [0, 0, 2.6e30])),
    ("pick_place_2kr6.toml", r"zones\[0\] \('exchange'\)\.center_m",
     lambda d: d["zones"][0].__setitem__("center_m", [2.6e30, 0, 0])),
    ("cell_table_fence.toml", r"obstacles\[\d+\] \('[^']*'\)\.\w+_m",
     lambda d: next(o for o in d["obstacles"] if o["type"] == "box").__setitem__("center_m", [0, 0, 2.6e30])),
    # An edge: half of it is bounded, as the core bounds a box's half extents (2.6e30 loads, 5.1e30 not).
    ("cell_table_fence.toml", r"obstacles\[\d+\] \('[^']*'\)\.size_m: half the edge",
     lambda d: next(o for o in d["obstacles"] if o["type"] == "box").__setitem__("size_m", [1, 5.1e30, 1])),
    ("pick_place_2kr6.toml", r"zones\[0\] \('exchange'\)\.size_m: half the edge",
     lambda d: d["zones"][0].__setitem__("size_m", [5.1e30, 0.2, 0.2])),
])
def test_a_coordinate_beyond_the_cores_bound_is_a_scenario_error_naming_the_field(scenario, field, edit):
    """The C++ core refuses |x| >= 2^101 m (kMaxCoordinate); the loader names the field first (a tool
    capsule beyond it was a bare ValueError, found by scripts/fuzz_scenarios.py; a base position was
    blamed on the model, a workpiece on the entry's target, a zone's centre on its rotation)."""
    path = ROOT / "scenarios" / scenario
    data = tomllib.loads(path.read_text())
    edit(data)
    with pytest.raises(ScenarioError, match=field + r"[: ].* beyond 2\^101 m"):
        scenario_from_dict(data, path)


def test_a_description_whose_urdf_cannot_be_opened_names_the_description_and_the_field(tmp_path):
    """Found by scripts/fuzz_loaders.py --seed 4242: the error named only the URDF path."""
    text = (ssvplan.robot_data_dir() / "kr6r700sixx.toml").read_text()
    for urdf in ("__tool__", "../nope.urdf"):
        path = tmp_path / "robot.toml"
        path.write_text(re.sub(r'(?m)^urdf = .*$', f'urdf = "{urdf}"', text))
        with pytest.raises(ValueError, match=r"robot\.toml: robot\.urdf: URDF '.*': cannot open file"):
            ssvplan.load_robot(path)


def test_set_takes_a_key_as_the_scenario_table_writes_it():
    """`--set planner.guard_margin_m=0.01` (as in the file's [planner] table) was 'unknown planner setting'."""
    from ssvplan.cli import _overrides

    assert _overrides(["planner.guard_margin_m=0.01", "lookahead_s = 0"]) == {"guard_margin_m": 0.01,
                                                                              "lookahead_s": 0}
    with pytest.raises(ValueError, match=r"--set: expected KEY=VALUE"):
        _overrides(["planner.guard_margin_m"])


def test_a_setup_error_only_an_override_causes_is_named_as_the_overrides(tmp_path, capsys):
    from ssvplan.cli import main

    paper = ROOT / "scenarios" / "paper_kr6r700.toml"
    assert main(["run", str(paper), "--set", "guard_margin_m=-1", "--out", str(tmp_path / "a"), "--quiet"]) == 2
    assert "--set guard_margin_m=-1: planner: guard_margin_m must be finite and >= 0" in capsys.readouterr().err
    # The file's own error stays the file's; an override may fix it.
    bad = tmp_path / "bad.toml"
    bad.write_text(paper.read_text().replace("[planner]\n", "[planner]\nguard_margin_m = -1\n", 1)
                   .replace("duration_s = 8.0", "duration_s = 0.1", 1))
    assert main(["run", str(bad), "--out", str(tmp_path / "b"), "--quiet"]) == 2
    assert "bad.toml: planner: guard_margin_m must be" in capsys.readouterr().err
    assert main(["run", str(bad), "--set", "guard_margin_m=0.005", "--out", str(tmp_path / "c"), "--quiet",
                 "--no-figures", "--no-replay"]) == 0
    # An override that fixes the file's error but makes another: that one is the override's.
    assert main(["run", str(bad), "--set", "guard_margin_m=0.005", "--set", "lookahead_s=-3", "--out",
                 str(tmp_path / "d"), "--quiet"]) == 2
    assert "--set guard_margin_m=0.005 lookahead_s=-3: planner: lookahead_s must be" in capsys.readouterr().err
