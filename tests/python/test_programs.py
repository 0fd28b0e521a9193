"""Robot programs and interference zones: the scenario schema and its errors, summary keys, the cell
runner through Python, and the `bench cells` verb on a tiny count."""

from __future__ import annotations

import copy
import json
import tomllib
from pathlib import Path

import numpy as np
import pytest

import ssvplan
from ssvplan.cli import main
from ssvplan.scenario import ScenarioError, scenario_from_dict

ROOT = Path(__file__).resolve().parents[2]
PICK_PLACE = ROOT / "scenarios" / "pick_place_2kr6.toml"


@pytest.fixture(scope="module")
def table():
    return tomllib.loads(PICK_PLACE.read_text())


def _error(data) -> str:
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict(data)
    return str(info.value)


def test_programs_and_zones_load(table):
    scenario = scenario_from_dict(table)
    a, b = scenario.robots
    assert a.cycles == 3 and len(a.program) == 7
    assert a.program[1]["attach"] is not None and a.program[4]["detach"]
    assert a.program[1]["dwell_s"] == pytest.approx(0.25)
    assert [z.name for z in scenario.zones] == ["exchange"]


@pytest.mark.parametrize(
    "edit, expected",
    [
        (lambda t: t["robots"][1]["program"][2].update(dwell_s=-0.5),
         "robots[1] ('B').program[2].dwell_s: must be >= 0"),
        (lambda t: t["robots"][0].update(program=[]), "robots[0] ('A').program: must not be empty"),
        (lambda t: t["robots"][0]["program"][3].update(position_m=[2.0, 0.0, 0.5]),
         "robots[0] ('A').program[3].position_m: goal out of reach"),
        (lambda t: t["robots"][1]["program"][4].update(position_m=[0.64, -0.32, 0.30]),
         "robots[1] ('B').program[4].position_m: capsule"),
        (lambda t: t["zones"][0].update(size_m=[0.3, 0.0, 0.3]), "zones[0] ('exchange').size_m: every edge length"),
        (lambda t: t["robots"][0]["program"][0].update(speed=1.5), "robots[0] ('A').program[0].speed: must be in"),
        (lambda t: t["robots"][0].update(cycles=0), "robots[0] ('A').cycles: must be >= 1"),
        (lambda t: t["robots"][0]["program"][1]["attach"].update(radius_m=0.0),
         "robots[0] ('A').program[1].attach.radius_m: must be > 0"),
        (lambda t: t["robots"][0]["program"][0].update(wait=1), "robots[0] ('A').program[0]: unknown field 'wait'"),
    ],
)
def test_bad_programs_and_zones_name_robot_entry_and_field(table, edit, expected):
    data = copy.deepcopy(table)
    edit(data)
    assert expected in _error(data)


def test_a_program_that_ends_inside_a_zone_another_robot_needs_is_refused(table):
    # B's home (where its program ends) inside a second zone that A's motions pass through: B keeps that zone
    # once done, and A then waited for it for ever (found by a blind test of hand-drawn zones).
    data = copy.deepcopy(table)
    data["zones"].append({"name": "overlap", "center_m": [0.5, 0.1, 0.6], "size_m": [0.2, 0.3, 0.6],
                          "rpy_deg": [0.0, 0.0, 30.0]})
    scenario = scenario_from_dict(data)
    with pytest.raises(ScenarioError, match=r"robots\[1\] \('B'\)\.program\[6\]\.position_m: the program ends inside "
                       r"zone 'overlap' .*robot 0 'A' need"):
        ssvplan.programs.build_cell(scenario, "interference_zones")
    ssvplan.programs.build_cell(scenario, "ssv")  # the zones are the interlock's alone
    # A zone that only the robot resting in it needs is no one's wait.
    data["zones"][-1]["center_m"] = [0.85, 0.0, 0.6]
    data["zones"][-1]["size_m"] = [0.1, 0.1, 0.3]
    ssvplan.programs.build_cell(scenario_from_dict(data), "interference_zones")


@pytest.mark.parametrize("mode", ["none", "ssv", "interference_zones"])
def test_a_workpiece_in_contact_at_its_own_pick_place_is_refused(table, mode):
    # The workpiece held from the pick on, reaching into the fixture below: it was checked only at the next
    # targets, so the robot dwelled at the pick for ever (a blind test).
    data = copy.deepcopy(table)
    data["robots"][0]["program"][1]["attach"]["p1_m"] = [0.0, 0.0, 0.5]
    with pytest.raises(ScenarioError, match=r"robots\[0\] \('A'\)\.program\[1\]\.attach: capsule 'tool' is in "
                       r"contact with obstacle '\w+'"):
        ssvplan.programs.build_cell(scenario_from_dict(data), mode)


def test_contact_message_names_the_obstacle(table):
    data = copy.deepcopy(table)
    data["robots"][1]["program"][4]["position_m"] = [0.64, -0.32, 0.30]
    assert "fixture_B" in _error(data) or "table" in _error(data)


def _short(table, cycles=1):
    data = copy.deepcopy(table)
    for robot in data["robots"]:
        robot["cycles"] = cycles
    data["duration_s"] = 15.0
    return data


def test_run_in_every_mode_summary_keys(table, tmp_path):
    scenario = scenario_from_dict(_short(table))
    runs = {mode: ssvplan.scenario.simulate(scenario, mode) for mode in ("ssv", "interference_zones", "none")}
    for mode, run in runs.items():
        summary = ssvplan.scenario.summarize(run)
        for key in ("program_completed", "cycle_times_s", "waiting_s", "throughput_per_hour", "min_clearance_m",
                    "collision", "goal_reached"):
            assert key in summary, (mode, key)
        assert summary["program_completed"] == [True, True], mode
        assert all(len(c) == 1 and c[0] > 0 for c in summary["cycle_times_s"])
        assert summary["throughput_per_hour"] > 0
        json.dumps(summary)
    # The interlock: a robot with a capsule in the zone holds it, every state of the run.
    run = runs["interference_zones"]
    zone = scenario.zones[0]
    holder = run.cell["zone_holder"][0]
    for i, robot in enumerate(scenario.robots):
        n = robot.model.num_joints
        for k in range(0, len(run.t), 5):
            segments, radii = robot.model.capsules(run.q[i, k, :n])
            inside = any(zone.clearance(s[0], s[1], float(r)).clearance <= 0.0 for s, r in zip(segments, radii))
            if inside:
                assert holder[k] == i, (robot.name, k)
    assert not ssvplan.scenario.summarize(run)["collision"]
    assert max(run.cell["zone_waiting_s"]) > 0  # someone waited for the zone
    assert not ssvplan.scenario.summarize(runs["ssv"])["collision"]


def test_attach_raises_the_task_priority(table):
    scenario = scenario_from_dict(_short(table))
    run = ssvplan.scenario.simulate(scenario, "ssv")
    target, priority = run.cell["target"][0], run.cell["task_priority"][0]
    # A holds the workpiece on its way to targets 2..4 (after the pick at 1, until the place at 4).
    assert np.all(priority[(target >= 2) & (target <= 4) & (run.cell["cell_state"][0] == 0)] == 1)
    assert np.all(priority[(target == 6) & (run.cell["cell_state"][0] == 0)] == 0)


def test_run_scenario_writes_gantt_and_npz(table, tmp_path):
    summary = ssvplan.run_scenario(PICK_PLACE, tmp_path, mode="interference_zones", replay=False)
    assert (tmp_path / "gantt.png").stat().st_size > 1000
    log = np.load(tmp_path / "trajectory.npz")
    assert log["zone_holder"].shape[0] == 1 and log["cell_state"].shape[0] == 2
    assert summary["mode"] == "interference_zones"


def test_cell_binding_rejects_bad_programs():
    model = ssvplan.load_robot("kr6r700sixx")
    q = np.radians([90, -90, 100, 0, 60, 0])
    robots = [ssvplan.PlannerRobot(model, q, q, a_max=15.0, name="A")]
    with pytest.raises(ValueError, match="dwell_s"):
        ssvplan.ProgramTarget(q, dwell_s=-1.0)
    with pytest.raises(ValueError, match="interlock"):
        ssvplan.Cell(robots, ssvplan.PlannerSettings(), programs=[ssvplan.RobotProgram([ssvplan.ProgramTarget(q)])],
                     interlock=True)


def test_bench_cells_cli_tiny(tmp_path, capsys):
    out = tmp_path / "cells"
    assert main(["bench", "cells", "--cell", "facing2", "--count", "2", "--seed", "3", "--jobs", "1", "--out",
                 str(out), "--quiet", "--no-figures", "--modes", "ssv,interference_zones,ssv_synchronized"]) == 0
    rows = (out / "cells.csv").read_text().splitlines()
    assert len(rows) == 1 + 2 * 3
    assert "throughput_per_hour" in rows[0]
    report = (out / "report.md").read_text()
    assert report.count("| ssv |") == 1 and report.count("| ssv_synchronized |") == 1
    assert main(["bench", "cells", "--count", "0", "--out", str(out), "--quiet"]) == 2


def test_leaving_the_exchange_fixture_finishes_side2_cell_24():
    """side2 cell 24 of seed 1 (the suite's sampling): robot A places on the exchange fixture, and its joint
    path up to the approach point first runs along the fixture. The ssv rule used to push it off that path
    (d_act, and the lookahead along the joint velocity) and draw it back every few cycles, so it never left
    and the cell did not finish in 40 s. The rule now reacts to an obstacle only below the clearance of the
    robot's own motion, and without lookahead: the cell finishes, as fast as without avoidance."""
    import math

    from ssvplan import cells
    from ssvplan.programs import build_cell, cell_result, run_cell

    _, scenario, _ = cells.sample_cell("side2", np.random.default_rng([1, 24]))
    steps = int(math.ceil(scenario.duration_s / scenario.cycle_time_s))
    results = {}
    for mode in ("ssv", "none"):
        cell = build_cell(scenario, mode)
        log = run_cell(cell, steps, pair_clearances=False)
        results[mode] = (cell, log, cell_result(cell, log, scenario.duration_s))
    cell, log, result = results["ssv"]
    assert cell.finished
    assert all(result["program_completed"])
    assert np.nanmin(log["min_clearance"]) >= cell.planner.settings.guard_margin_m - 1e-9
    assert np.min(log["obstacle_clearance"]) >= 0.0
    assert result["throughput_per_hour"] >= 0.9 * results["none"][2]["throughput_per_hour"]


def test_program_target_clearance_is_a_setting_of_preset_recommended():
    assert ssvplan.PlannerSettings("recommended").program_target_clearance_m == 0.05
    assert ssvplan.PlannerSettings("paper").program_target_clearance_m == 0.0
    model = ssvplan.load_robot("kr6r700sixx")
    q = np.radians([90, -90, 100, 0, 60, 0])
    robots = [ssvplan.PlannerRobot(model, q, q, a_max=15.0, name="A")]
    with pytest.raises(ValueError, match="program_target_clearance_m"):
        ssvplan.Planner(robots, ssvplan.PlannerSettings("paper", program_target_clearance_m=-1.0))


def test_bench_cells_runs_another_robot_in_cells_scaled_to_its_reach(tmp_path):
    """`bench cells --robots NAME`: the KR6's cells, every horizontal distance scaled by the robot's
    working reach (the same random draws), each robot of the cells that robot; the KR6's cells unchanged."""
    from ssvplan import cells

    kr6 = cells.sample_layout("side2", np.random.default_rng([1, 3]))
    irb = cells.sample_layout("side2", np.random.default_rng([1, 3]), "irb120")
    scale = cells.reach_scale("irb120")
    assert 0.5 < scale < 0.9  # the IRB 120 reaches 580 mm, the KR6 706 mm
    assert cells.reach_scale("kr6r700sixx") == 1.0
    assert {r["model"] for r in irb["robots"]} == {"irb120"}
    for a, b in zip(kr6["robots"], irb["robots"]):
        np.testing.assert_allclose(b["base_position_m"], np.array(a["base_position_m"]) * [scale, scale, 1.0])
    for a, b in zip(kr6["obstacles"], irb["obstacles"]):
        if "center_m" in a:
            np.testing.assert_allclose(b["center_m"], np.array(a["center_m"]) * [scale, scale, 1.0])
            assert b["size_m"][2] == a["size_m"][2]
    out = tmp_path / "cells"
    assert main(["bench", "cells", "--robots", "irb120", "--cell", "side2", "--count", "2", "--seed", "1", "--jobs",
                 "1", "--out", str(out), "--quiet", "--no-figures", "--modes", "ssv,none"]) == 0
    import csv

    rows = list(csv.DictReader((out / "cells.csv").read_text().splitlines()))
    assert len(rows) == 4 and {r["robot"] for r in rows} == {"irb120"}
    assert {(r["pedestal_m"], r["homes_turned"]) for r in rows} == {("0.0", "False")}  # standard cells
    assert all(r["collision"] == "False" for r in rows if r["mode"] == "ssv")
    assert "--robots irb120" in (out / "report.md").read_text()
    assert main(["bench", "cells", "--robots", "nosuchbot", "--count", "1", "--out", str(out), "--quiet"]) == 2


def test_a_robot_without_a_standard_cell_gets_one_on_pedestals():
    """The UR5e's shoulder is 162.5 mm over its base (its URDF's d1), the KR6's 400 mm: on the floor the
    table's targets are out of its reach, or its elbow lies over the shared fixture at home, in every
    sample (`bench cells --robots ur5e` had no cell). The fallback mounts every robot on a pedestal that
    puts its shoulder at the KR6's height, and turns the homes towards the robots' own fixtures where a
    home lies in a zone. The cells run: programs completed, the margins kept; the KR6 stays on the floor."""
    import math

    from ssvplan import cells
    from ssvplan.programs import build_cell, cell_result, run_cell

    assert cells.shoulder_height("kr6r700sixx") == pytest.approx(0.400, abs=1e-9)
    assert cells.shoulder_height("ur5e") == pytest.approx(0.1625, abs=1e-9)
    assert cells.pedestal_height("ur5e") == pytest.approx(0.24)
    assert cells.pedestal_height("kr6r700sixx") == 0.0
    kr6, _, _ = cells.sample_cell("facing2", np.random.default_rng([1, 0]))
    assert all(r["base_position_m"][2] == 0.0 for r in kr6["robots"])
    assert not any(o["name"].startswith("pedestal") for o in kr6["obstacles"])
    for kind in ("facing2", "row3"):
        table, scenario, rejected = cells.sample_cell(kind, np.random.default_rng([1, 0]), robot="ur5e")
        assert rejected >= 200  # every standard sample first
        pedestals = {o["name"]: o for o in table["obstacles"] if o["name"].startswith("pedestal")}
        assert len(pedestals) == len(table["robots"])
        for robot in table["robots"]:
            x, y, z = robot["base_position_m"]
            assert z == pytest.approx(0.24)
            box = pedestals[f"pedestal{robot['name']}"]
            assert box["center_m"][:2] == [x, y]
            assert box["center_m"][2] + box["size_m"][2] / 2 == pytest.approx(z)  # its top is the mounting
        if kind == "facing2":  # the homes face the own fixtures (a front home lies in the zone)
            assert all(r["start"]["yaw_deg"] not in (0.0, 180.0) for r in table["robots"])
        cell = build_cell(scenario, "ssv")
        log = run_cell(cell, int(math.ceil(scenario.duration_s / scenario.cycle_time_s)), pair_clearances=False)
        result = cell_result(cell, log, scenario.duration_s)
        assert all(result["program_completed"])
        assert np.nanmin(log["min_clearance"]) >= cell.planner.settings.guard_margin_m - 1e-9
        assert np.min(log["obstacle_clearance"]) >= cell.planner.settings.guard_margin_m - 1e-9
    with pytest.raises(ValueError, match="home"):
        cells.sample_layout("facing2", np.random.default_rng(0), home="behind")


def test_a_wait_for_a_robot_that_cannot_arrive_ends_gp7_side2_cell_4():
    """gp7 side2 cell 4 of seed 1 (`bench cells --robots gp7`): B circles next to an obstacle, 570 mm from
    A, and never arrives at its target; A waited at its own target for B's goal to clear, for the whole
    40 s. A robot on its way that comes no closer to its target for 1 s now counts as staying where it
    is, so A's wait is broken: both programs complete, with the margins kept.

    B circled because its lift off the exchange fixture, at the edge of its reach, follows a joint line
    that dips towards the fixture: the obstacle rule lifted the part, and as soon as it was above the
    rule's activation the way back to the joint line lowered it again, for 8.4 s each program cycle
    (10.6-11.8 s a cycle). The rule now lets go only at 1.25 times its activation, and in between the
    robot heads straight for its target's position: 4.1 s a cycle."""
    import math

    from ssvplan import cells
    from ssvplan.programs import build_cell, cell_result, run_cell

    _, scenario, _ = cells.sample_cell("side2", np.random.default_rng([1, 4]), robot="gp7")
    steps = int(math.ceil(scenario.duration_s / scenario.cycle_time_s))
    cell = build_cell(scenario, "ssv")
    log = run_cell(cell, steps, pair_clearances=False)
    result = cell_result(cell, log, scenario.duration_s)
    assert all(result["program_completed"])
    assert np.nanmin(log["min_clearance"]) >= cell.planner.settings.guard_margin_m - 1e-9
    assert np.min(log["obstacle_clearance"]) >= cell.planner.settings.guard_margin_m - 1e-9
    assert max(result["waiting_s"]) > 1.0  # the wait was broken, not avoided
    assert max(t for times in result["cycle_times_s"] for t in times) < 6.0


def _obstacle_clearance(scenario, robot: int, q, capsule: "int | None" = None) -> float:
    """The robot's moving capsules (or one; its tool as the scenario gives it) against every obstacle at q."""
    model = scenario.robots[robot].model
    segments, radii = model.capsules(q)
    fixed = model.capsule_fixed
    return min(o.clearance(s[0], s[1], float(r)).clearance for o in scenario.obstacles
               for k, (s, r, f) in enumerate(zip(segments, radii, fixed)) if not f and capsule in (None, k))


def test_a_target_the_guard_cannot_reach_is_refused_in_the_guarded_modes(table, tmp_path, capsys):
    """A's pick lowered to 3 mm above its fixture: in contact with nothing, so it loads and runs without
    the guard, but the guard lets a robot rest no closer than guard_margin_m + guard_escape_m (6 mm in
    preset recommended), so with the guard the cell would wait for it for ever: refused, naming robot,
    entry, field, capsule and obstacle."""
    from ssvplan.programs import build_cell

    scenario = scenario_from_dict(table)
    pick = table["robots"][0]["program"][1]  # attaches on arrival: the approach carries the scenario's tool
    tool = scenario.robots[0].model.capsule_names.index("tool")
    clearance = _obstacle_clearance(scenario, 0, scenario.robots[0].program[1]["q"], tool)  # to the fixture below
    data = copy.deepcopy(table)
    lowered = data["robots"][0]["program"][1]
    del lowered["attach"]  # the workpiece, longer than the tool, would reach into the fixture there
    del data["robots"][0]["program"][4]["detach"]  # and nothing is put down
    lowered["position_m"] = [pick["position_m"][0], pick["position_m"][1], pick["position_m"][2] - clearance + 0.003]
    scenario = scenario_from_dict(data)
    assert 0.0 < _obstacle_clearance(scenario, 0, scenario.robots[0].program[1]["q"]) < 0.005
    build_cell(scenario, "none")
    with pytest.raises(ScenarioError, match=r"robots\[0\] \('A'\)\.program\[1\]\.position_m: capsule '\w+' is [0-9.]+ "
                       r"mm from obstacle '\w+', closer than guard_margin_m \+ guard_escape_m \(6 mm\)"):
        build_cell(scenario, "ssv")
    # `ssvplan run --mode all` builds every mode first: the refusal comes before any mode's output.
    text = PICK_PLACE.read_text()
    assert text.count("position_m = [0.36, 0.32, 0.475]") == 1
    path = tmp_path / "lowered.toml"
    attach = "attach = { p0_m = [0.0, 0.0, 0.0], p1_m = [0.0, 0.0, 0.12], radius_m = 0.045 }\n"
    text = text.replace("position_m = [0.36, 0.32, 0.475]\nyaw_deg = 41.6\ndwell_s = 0.25\n" + attach,
                        f"position_m = {lowered['position_m']}\nyaw_deg = 41.6\ndwell_s = 0.25\n")
    place = "position_m = [0.5, 0.0, 0.475]\nyaw_deg = 0.0\ndwell_s = 0.25\n"
    assert text.count(place + "detach = true\n") == 1
    text = text.replace(place + "detach = true\n", place)
    assert attach in text and f"position_m = {lowered['position_m']}" in text
    path.write_text(text)
    assert main(["run", str(path), "--out", str(tmp_path / "out"), "--mode", "all", "--quiet"]) == 2
    assert "robots[0] ('A').program[1].position_m: capsule" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_the_logged_capsules_carry_the_workpiece_and_a_robot_without_a_tool_replays(table, tmp_path):
    """trajectory.npz (and so the replay) drew the scenario's tool all run long, not the workpiece held
    between attach and detach, and a robot without a tool capsule that picked one up broke the replay
    ('tool' is not in list); both found by a blind test."""
    from ssvplan.replay import replay_data
    from ssvplan.scenario import simulate, write_log

    data = _short(table)
    del data["robots"][1]["tool_capsule"]  # B: no tool of its own, the workpiece only
    run = simulate(scenario_from_dict(data), "ssv")
    write_log(run, tmp_path / "trajectory.npz")
    log = np.load(tmp_path / "trajectory.npz")
    tools = run.cell["tool_capsule"]  # (R, K, 7) in the flange frame
    for i, name in enumerate(("A", "B")):
        names = [str(n) for n in log[f"capsule_names_{name}"]]
        assert names[-1] == "tool"
        caps = log[f"capsules_{name}"][:, -1].astype(float)
        radius = tools[i, :, 6]
        held = np.isfinite(radius)
        assert np.array_equal(np.isfinite(caps[:, 6]), held), name
        assert np.allclose(caps[held, 6], radius[held], rtol=1e-6), name
        lengths = np.linalg.norm(caps[held, 3:6] - caps[held, 0:3], axis=1)
        assert np.allclose(lengths, np.linalg.norm(tools[i, held, 3:6] - tools[i, held, 0:3], axis=1), atol=1e-6)
        assert {round(r, 3) for r in radius[held]} >= {0.045}, name  # the workpiece was held
    assert not np.isfinite(tools[1, 0, 6])  # B starts without a tool
    # The logged clearance of the closest pair equals the distance of the logged capsules at that state.
    matrix = log["clearance_A_B"]
    k = int(np.nanargmin(np.nanmin(matrix.reshape(len(matrix), -1), axis=1)))
    x, y = np.unravel_index(int(np.nanargmin(matrix[k])), matrix[k].shape)
    index_a = [str(n) for n in log["capsule_names_A"]].index(str(log["clearance_A_B_capsules_a"][x]))
    index_b = [str(n) for n in log["capsule_names_B"]].index(str(log["clearance_A_B_capsules_b"][y]))
    a, b = log["capsules_A"][k, index_a].astype(float), log["capsules_B"][k, index_b].astype(float)
    ts = np.linspace(0.0, 1.0, 401)
    pa = a[0:3] + ts[:, None] * (a[3:6] - a[0:3])
    pb = b[0:3] + ts[:, None] * (b[3:6] - b[0:3])
    brute = np.min(np.linalg.norm(pa[:, None, :] - pb[None, :, :], axis=2)) - a[6] - b[6]
    assert abs(brute - matrix[k, x, y]) < 2e-3
    replay = replay_data(dict(log))
    assert replay["robots"][1]["capsule_names"][-1] == "tool"


def _as_joint_target(entry: dict) -> None:
    """A program entry's pose target replaced by a joint target, its yaw_deg left in place."""
    del entry["position_m"]
    entry["joints_deg"] = [0, -90, 90, 0, 45, 0]


@pytest.mark.parametrize(
    "edit, expected",
    [
        # A detach where the robot never holds anything (before the pick in the first cycle, after the
        # place in the others): it put nothing down, silently (blind test).
        (lambda t: t["robots"][0]["program"][0].update(detach=True),
         r"robots\[0\] \('A'\)\.program\[0\]\.detach: the robot holds no workpiece there"),
        (lambda t: t["robots"][1]["program"][1].pop("attach"),
         r"robots\[1\] \('B'\)\.program\[4\]\.detach: the robot holds no workpiece there"),
        # Pose options with a joint target were ignored.
        (lambda t: _as_joint_target(t["robots"][0]["program"][0]),
         r"robots\[0\] \('A'\)\.program\[0\]\.yaw_deg: only with a position_m target"),
        (lambda t: t["robots"][1].update(start={"joints_deg": [0, -90, 90, 0, 45, 0], "seed_deg": [0] * 6}),
         r"robots\[1\] \('B'\)\.start\.seed_deg: only with a position_m target"),
        # Units: milliseconds as seconds, a run shorter than a cycle, a name that splits the capsule names.
        (lambda t: t.update(cycle_time_s=4), r"cycle_time_s: 4 s is longer than a controller's cycle"),
        (lambda t: t.update(duration_s=0.001), r"duration_s: 0.001 s is shorter than one cycle"),
        (lambda t: t["robots"][0].update(name="A.1"), r"robots\[0\]\.name: 'A\.1' contains a '\.'"),
    ],
)
def test_mistakes_that_were_accepted_silently_are_refused(table, edit, expected):
    data = copy.deepcopy(table)
    edit(data)
    with pytest.raises(ScenarioError, match=expected):
        scenario_from_dict(data)
    # The pick-and-place scenario itself, whose detaches follow its attaches, loads.
    scenario_from_dict(table)


def test_settings_that_cannot_apply_or_name_the_wrong_thing_are_refused_by_their_table(table):
    """Found by a blind test of crowded cells: each was dropped silently or named what the scenario does not
    use."""
    from ssvplan.programs import build_cell

    data = copy.deepcopy(table)
    data["planner"]["interference_zones"]["guard"] = True  # the interlock runs without the guard: was ignored
    scenario = scenario_from_dict(data)
    with pytest.raises(ScenarioError, match=r"planner\.interference_zones\.guard: mode 'interference_zones' runs "
                       r"without avoidance and without the guard"):
        build_cell(scenario, "interference_zones")
    build_cell(scenario, "ssv")  # the other modes are not concerned
    # --set, for every mode, is not the mode's own table; with interference_zones the only mode run, the CLI
    # refuses it.
    build_cell(scenario_from_dict(table).with_overrides({"guard": True}), "interference_zones")
    assert main(["run", str(PICK_PLACE), "--out", "unused", "--mode", "interference_zones", "--set",
                 "guard=true"]) == 2
    data = copy.deepcopy(table)
    data["planner"]["priority_rule"] = "fixed"  # without fixed_order: the core counted indices
    with pytest.raises(ScenarioError, match=r"planner\.fixed_order: priority_rule 'fixed' needs every robot's name "
                       r"once.*\(robots: \['A', 'B'\]\), got \[\]"):
        build_cell(scenario_from_dict(data), "ssv")
    data["planner"]["fixed_order"] = ["B", "A"]
    build_cell(scenario_from_dict(data), "ssv")
    data = copy.deepcopy(table)
    data["planner"]["ssv"] = {"coordination_budget_s": 0.0}  # was reported as 'planner: ...'
    with pytest.raises(ScenarioError, match=r"planner\.ssv\.coordination_budget_s must be finite and > 0"):
        ssvplan.build_planner(scenario_from_dict(data), "ssv")


@pytest.mark.parametrize("arguments, message", [
    ({"count": 2.5}, r"^count: expected an integer, got 2\.5$"),
    ({"count": True}, r"^count: expected an integer, got True$"),
    ({"count": 0}, r"^count: must be >= 1, got 0$"),
    ({"seed": "1"}, r"^seed: expected an integer, got '1'$"),
    ({"seed": 1.0}, r"^seed: expected an integer, got 1\.0$"),
    ({"jobs": -1}, r"^jobs: must be >= 0, got -1$"),
    ({"jobs": 1.5}, r"^jobs: expected an integer, got 1\.5$"),
    ({"modes": []}, r"^modes: expected a non-empty list of modes, got \[\]$"),
    ({"modes": "ssv"}, r"^modes: expected a non-empty list of modes, got 'ssv'$"),
], ids=repr)
def test_run_cells_refuses_bad_arguments_before_it_touches_the_output(tmp_path, arguments, message):
    # The CLI checked some of these itself; run_cells, called from Python, truncated an earlier cells.csv
    # first (a non-integer count then failed in range()).
    from ssvplan.cells import run_cells
    kept = tmp_path / "cells.csv"
    kept.write_text("an earlier run\n")
    call = {"kind": "facing2", "count": 1, "seed": 1, "out": tmp_path, "jobs": 1, "modes": ["ssv"],
            "progress": False, "figures": False, **arguments}
    with pytest.raises(ValueError, match=message):
        run_cells(**call)
    assert kept.read_text() == "an earlier run\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cells.csv"]


@pytest.mark.parametrize("arguments, message", [
    ({"count": 2.5}, r"^count: expected an integer, got 2\.5$"),
    ({"seed": 1.5}, r"^seed: expected an integer, got 1\.5$"),
], ids=repr)
def test_run_suite_refuses_non_integers_before_it_writes(tmp_path, arguments, message):
    from ssvplan.bench import run_suite
    call = {"robot": "kr6r700sixx", "layout_name": "paper", "count": 2, "seed": 1, "out": tmp_path / "suite",
            "jobs": 1, "progress": False, "modes": ["ssv"], **arguments}
    with pytest.raises(ValueError, match=message):
        run_suite(**call)
    assert not (tmp_path / "suite").exists()
