"""The shipped robot library against its published kinematic tables and datasheet dimensions.

Each robot's forward kinematics is compared with an FK written here from the published table (standard
DH for UR5e and LBR iiwa, the OPW parameters of Brandstötter et al. 2014 for the ortho-parallel arms),
its tool position at zero with the published value, and its reach with the datasheet. The capsules must
enclose the meshes the library script makes from the same facts and cover the kinematic skeleton.
"""

from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path

import numpy as np
import pytest

import ssvplan

ROOT = Path(__file__).resolve().parents[2]
PI = math.pi

# ---- Published tables, written out again here (not imported from the library script).

# Standard DH rows (d, a, alpha) in metres / radians.
DH = {
    # Universal Robots, "Parameters for calculations of kinematics and dynamics" (FAQ 45257).
    "ur5e": [
        (0.1625, 0, PI / 2),
        (0, -0.425, 0),
        (0, -0.3922, 0),
        (0.1333, 0, PI / 2),
        (0.0997, 0, -PI / 2),
        (0.0996, 0, 0),
    ],
    # KUKA LBR iiwa 7 R800 datasheet: 340 / 400 / 400 / 126 mm.
    "iiwa7": [
        (0.340, 0, -PI / 2),
        (0, 0, PI / 2),
        (0.400, 0, PI / 2),
        (0, 0, -PI / 2),
        (0.400, 0, -PI / 2),
        (0, 0, PI / 2),
        (0.126, 0, 0),
    ],
}

# OPW parameters (a1, a2, b, c1, c2, c3, c4) in metres, joint offsets (deg) and sign corrections, as in
# the vendors' public OPW parameter files.
OPW = {
    "kr6r700sixx": ((0.025, -0.035, 0, 0.400, 0.315, 0.365, 0.080), (0, -90, 0, 0, 0, 0), (-1, 1, 1, -1, 1, -1)),
    "irb120": ((0.0, -0.070, 0, 0.290, 0.270, 0.302, 0.072), (0, 0, -90, 0, 0, 0), (1, 1, 1, 1, 1, 1)),
    "lrmate200id": ((0.050, -0.035, 0, 0.330, 0.330, 0.335, 0.080), (0, 0, -90, 0, 0, 180), (1, 1, -1, -1, -1, -1)),
    "gp7": ((0.040, -0.040, 0, 0.330, 0.445, 0.440, 0.080), (0, 0, -90, 0, 0, 180), (1, 1, -1, -1, -1, -1)),
}

# Tool flange position at q = 0 (m), from the tables above worked out by hand, and datasheet reach (m).
TCP_AT_ZERO = {
    "ur5e": (-0.8172, -0.2329, 0.0628),  # (a2 + a3, -(d4 + d6), d1 - d5)
    "iiwa7": (0.0, 0.0, 1.266),  # d1 + d3 + d5 + d7, arm upright
    "irb120": (0.374, 0.0, 0.630),  # (c3 + c4, 0, c1 + c2 - a2)
    "lrmate200id": (0.465, 0.0, 0.695),  # (a1 + c3 + c4, 0, c1 + c2 - a2)
    "gp7": (0.560, 0.0, 0.815),
    "kr6r700sixx": (0.785, 0.0, 0.435),
}
REACH_M = {"ur5e": 0.850, "iiwa7": 0.800, "irb120": 0.580, "lrmate200id": 0.717, "gp7": 0.927}
JOINTS = {"ur5e": 6, "iiwa7": 7, "irb120": 6, "lrmate200id": 6, "gp7": 6}
VENDORS = {"ur5e": "Universal Robots", "iiwa7": "KUKA", "irb120": "ABB", "lrmate200id": "FANUC", "gp7": "Yaskawa"}
# Joint ranges (deg) from the datasheets.
RANGES_DEG = {
    "ur5e": [(-360, 360)] * 6,
    "iiwa7": [(-170, 170), (-120, 120), (-170, 170), (-120, 120), (-170, 170), (-120, 120), (-175, 175)],
    "irb120": [(-165, 165), (-110, 110), (-110, 70), (-160, 160), (-120, 120), (-400, 400)],
    "lrmate200id": [(-170, 170), (-100, 145), (-140.43, 280), (-190, 190), (-125, 125), (-360, 360)],
    "gp7": [(-170, 170), (-65, 145), (-70, 190), (-190, 190), (-135, 135), (-360, 360)],
}
NEW_ROBOTS = sorted(JOINTS)


def dh_fk(rows, q):
    t = np.eye(4)
    for (d, a, alpha), theta in zip(rows, q):
        ct, st, ca, sa = math.cos(theta), math.sin(theta), math.cos(alpha), math.sin(alpha)
        t = t @ np.array(
            [[ct, -st * ca, st * sa, a * ct], [st, ct * ca, -ct * sa, a * st], [0, sa, ca, d], [0, 0, 0, 1]]
        )
    return t


def _rz(t):
    return np.array([[math.cos(t), -math.sin(t), 0], [math.sin(t), math.cos(t), 0], [0, 0, 1]])


def _ry(t):
    return np.array([[math.cos(t), 0, math.sin(t)], [0, 1, 0], [-math.sin(t), 0, math.cos(t)]])


def opw_fk(params, q_robot):
    """Tool position and rotation of an OPW arm (Brandstötter, Angerer, Hofbaur 2014)."""
    (a1, a2, b, c1, c2, c3, c4), offsets, signs = params
    q = [s * qi - math.radians(o) for s, qi, o in zip(signs, q_robot, offsets)]
    psi3, k = math.atan2(a2, c3), math.hypot(a2, c3)
    cx1 = c2 * math.sin(q[1]) + k * math.sin(q[1] + q[2] + psi3) + a1
    cz1 = c2 * math.cos(q[1]) + k * math.cos(q[1] + q[2] + psi3)
    centre = _rz(q[0]) @ np.array([cx1, b, cz1]) + np.array([0, 0, c1])
    rotation = _rz(q[0]) @ _ry(q[1] + q[2]) @ _rz(q[3]) @ _ry(q[4]) @ _rz(q[5])
    return centre + c4 * rotation[:, 2], rotation


def _random_q(model, rng, count):
    lo = np.maximum(model.lower, -2 * PI)
    hi = np.minimum(model.upper, 2 * PI)
    return rng.uniform(lo, hi, size=(count, model.num_joints))


@pytest.mark.parametrize("name", sorted(DH))
def test_fk_matches_the_published_dh_table(name):
    model = ssvplan.load_robot(name)
    for q in _random_q(model, np.random.default_rng(1), 300):
        np.testing.assert_allclose(model.fk(q), dh_fk(DH[name], q), atol=1e-12)


@pytest.mark.parametrize("name", sorted(OPW))
def test_fk_matches_the_published_opw_parameters(name):
    """Position exactly; orientation up to the fixed rotation between the OPW and the tool0 frame."""
    model = ssvplan.load_robot(name)
    offset = None
    for q in _random_q(model, np.random.default_rng(2), 300):
        pose = model.fk(q)
        position, rotation = opw_fk(OPW[name], q)
        np.testing.assert_allclose(pose[:3, 3], position, atol=1e-12)
        relative = rotation.T @ pose[:3, :3]
        if offset is None:
            offset = relative
        np.testing.assert_allclose(relative, offset, atol=1e-12)


@pytest.mark.parametrize("name", sorted(TCP_AT_ZERO))
def test_tool_position_at_zero_is_the_published_one(name):
    model = ssvplan.load_robot(name)
    np.testing.assert_allclose(model.fk(np.zeros(model.num_joints))[:3, 3], TCP_AT_ZERO[name], atol=1e-9)


@pytest.mark.parametrize("name", NEW_ROBOTS)
def test_joints_ranges_and_reach_match_the_datasheet(name):
    model = ssvplan.load_robot(name)
    assert model.num_joints == JOINTS[name]
    np.testing.assert_allclose(np.degrees(model.lower), [r[0] for r in RANGES_DEG[name]], atol=0.01)
    np.testing.assert_allclose(np.degrees(model.upper), [r[1] for r in RANGES_DEG[name]], atol=0.01)
    assert (model.v_max > 0).all() and np.isfinite(model.v_max).all()
    # Datasheet reach: the wrist centre's largest distance from axis 1 (OPW arms), shoulder to wrist
    # (iiwa), the flange's distance from axis 1 with the arm stretched out (UR5e, q = 0).
    rng = np.random.default_rng(3)
    q = _random_q(model, rng, 4000)
    if name in OPW:
        q[:, 1:3] = (
            np.array(
                np.meshgrid(
                    np.linspace(model.lower[1], model.upper[1], 80), np.linspace(model.lower[2], model.upper[2], 50)
                )
            )
            .reshape(2, -1)
            .T[:4000]
        )
        reach = max(np.hypot(*model.frames(qi)[5][:2, 3]) for qi in q)
    elif name == "iiwa7":
        reach = max(np.linalg.norm(model.frames(qi)[6][:3, 3] - model.frames(qi)[2][:3, 3]) for qi in q)
    else:
        reach = np.hypot(*model.fk(np.zeros(6))[:2, 3])
    print(f"{name}: reach {1000 * reach:.1f} mm, datasheet {1000 * REACH_M[name]:.0f} mm")
    assert abs(reach - REACH_M[name]) < 0.002


def _library_script():
    spec = importlib.util.spec_from_file_location("make_robot_library", ROOT / "scripts" / "make_robot_library.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def library_meshes(tmp_path_factory):
    import trimesh

    script = _library_script()
    mesh_dir = tmp_path_factory.mktemp("meshes")
    out = {}
    for name in NEW_ROBOTS:
        paths = script.write_meshes(script.ROBOTS[name], mesh_dir)
        out[name] = {link: np.asarray(trimesh.load(p, force="mesh").vertices) for link, p in paths.items()}
    return script, out


def _segment_distance(points, a, b):
    d = b - a
    t = np.clip((points - a) @ d / max(float(d @ d), 1e-300), 0.0, 1.0)
    return np.linalg.norm(points - (a + t[:, None] * d), axis=1)


@pytest.mark.parametrize("name", NEW_ROBOTS)
def test_capsules_enclose_the_link_meshes_and_every_capsule_is_checked(name, library_meshes):
    pytest.importorskip("trimesh")
    _, meshes = library_meshes
    model = ssvplan.load_robot(name)
    assert model.capsule_checked.all()
    text = (ssvplan.robot_data_dir() / f"{name}.toml").read_text()
    assert "checked =" not in text and "Facts:" in text and VENDORS[name] in text
    q = np.zeros(model.num_joints)
    segments, radii = model.capsules(q)
    frames = dict(zip([model.base_link] + [f"link_{i + 1}" for i in range(model.num_joints)], model.frames(q)))
    for link, vertices in meshes[name].items():
        world = vertices @ frames[link][:3, :3].T + frames[link][:3, 3]
        indices = [i for i, n in enumerate(model.capsule_names) if n == link or n in (link + "_a", link + "_b")]
        assert indices, link
        excess = np.min([_segment_distance(world, *segments[i]) - radii[i] for i in indices], axis=0)
        assert excess.max() <= 1e-9, (link, excess.max())


@pytest.mark.parametrize("name", NEW_ROBOTS)
def test_capsules_cover_the_kinematic_skeleton(name):
    """Points on the segments between successive joint origins (the datasheet's link lengths) lie at
    least 25 mm deep inside the robot's capsules, in random configurations."""
    model = ssvplan.load_robot(name)
    for q in _random_q(model, np.random.default_rng(4), 30):
        origins = np.vstack([f[:3, 3] for f in model.frames(q)] + [model.fk(q)[:3, 3]])
        segments, radii = model.capsules(q)
        for a, b in zip(origins[:-1], origins[1:]):
            points = a + np.linspace(0, 1, 11)[:, None] * (b - a)
            depth = np.max([r - _segment_distance(points, *s) for s, r in zip(segments, radii)], axis=0)
            assert depth.min() >= 0.025, (name, depth.min())


def test_base_footprints_are_covered():
    """The datasheet footprints: UR5e 149 mm diameter, IRB 120 180 x 180 mm."""
    ur = ssvplan.load_robot("ur5e")
    angles = np.linspace(0, 2 * PI, 64, endpoint=False)
    rim = np.column_stack([0.0745 * np.cos(angles), 0.0745 * np.sin(angles), np.zeros_like(angles)])
    segments, radii = ur.capsules(np.zeros(6))
    assert (_segment_distance(rim, *segments[0]) <= radii[0]).all()
    abb = ssvplan.load_robot("irb120")
    corners = np.array([[x, y, 0.0] for x in (-0.09, 0.09) for y in (-0.09, 0.09)])
    segments, radii = abb.capsules(np.zeros(6))
    assert (_segment_distance(corners, *segments[0]) <= radii[0] + 1e-12).all()


def test_library_has_five_new_robots_of_at_least_three_vendors():
    names = set(ssvplan.available_robots())
    assert set(NEW_ROBOTS) <= names
    assert len(set(VENDORS.values())) >= 3
    assert max(JOINTS.values()) == 7


def test_shipped_capsules_are_the_fit_of_the_regenerated_meshes(tmp_path):
    """Regenerating one robot with the script gives the shipped capsules (to 0.1 mm)."""
    pytest.importorskip("trimesh")
    script = _library_script()
    script.main(["--robots", "irb120", "--out-dir", str(tmp_path), "--mesh-dir", str(tmp_path / "m"), "--quiet"])
    ours = ssvplan.load_robot(tmp_path / "irb120.toml")
    shipped = ssvplan.load_robot("irb120")
    q = np.zeros(6)
    np.testing.assert_allclose(ours.capsules(q)[0], shipped.capsules(q)[0], atol=1e-4)
    np.testing.assert_allclose(ours.capsules(q)[1], shipped.capsules(q)[1], atol=1e-4)


def test_first_joint_axis_of_the_kr6():
    from ssvplan.robots import first_joint_axis

    point, axis = first_joint_axis(ssvplan.load_robot("kr6r700sixx"))
    np.testing.assert_allclose(point[:2], 0.0, atol=1e-12)
    np.testing.assert_allclose(abs(axis), [0, 0, 1], atol=1e-12)


def test_robots_command_lists_every_robot(capsys):
    from ssvplan import cli
    from ssvplan.robots import robot_info

    assert cli.main(["robots", "--samples", "500"]) == 0
    text = capsys.readouterr().out
    for name in ssvplan.available_robots():
        assert name in text
    for name in NEW_ROBOTS:
        info = robot_info(name, samples=2000)
        assert info.joints == JOINTS[name]
        assert info.datasheet_reach_m == pytest.approx(REACH_M[name])
        # The tool frame reaches beyond the datasheet's wrist centre, by at most the wrist and flange.
        assert REACH_M[name] - 0.01 <= info.reach_m <= REACH_M[name] + 0.2
        assert info.ik_kind in ("opw", "numeric")


@pytest.mark.parametrize("samples", [0, -3, 2.5, True])
def test_robot_info_without_samples_is_refused(samples):
    """robot_info(samples=0) answered a reach of 0.0 m, measured from no sample at all."""
    from ssvplan.robots import robot_info, sampled_reach

    with pytest.raises(ValueError, match="samples"):
        robot_info("kr6r700sixx", samples=samples)
    with pytest.raises(ValueError, match="samples"):
        sampled_reach(ssvplan.load_robot("kr6r700sixx"), np.random.default_rng(0), samples)


@pytest.mark.parametrize("name", sorted(["kr6r700sixx"] + NEW_ROBOTS))
def test_tool_down_seeds_lead_the_ik_to_tool_down_targets(name):
    """The seed the task suite needs per robot: IK from it reaches tool-down targets around the robot."""
    from ssvplan.scenario import pose_matrix, rpy_matrix

    yaw = 0.7
    model = ssvplan.load_robot(name, base_pose=pose_matrix([0.9, 0.1, 0.0], rpy_matrix(0, 0, yaw)))
    _assert_seeds_reach_tool_down_targets(model, yaw, name)


def _assert_seeds_reach_tool_down_targets(model, yaw: float, name: str) -> None:
    """IK from tool_down_seed reaches tool-down targets 0.42 m out, 0.4 m up, at four headings round the
    robot's base (turned by yaw)."""
    from ssvplan.robots import tool_down_seed
    from ssvplan.scenario import pose_matrix, tool_down

    base = model.base_pose
    for angle_deg in (-60, 0, 45, 90):
        a = math.radians(angle_deg)
        local = np.array([0.42 * math.cos(a), 0.42 * math.sin(a), 0.4])
        world = (base @ np.append(local, 1.0))[:3]
        q, ok, _ = model.ik(pose_matrix(world, tool_down(yaw + a + PI)), tool_down_seed(model, local))
        assert ok, (name, angle_deg)
        assert model.fk(q)[2, 2] == pytest.approx(-1.0, abs=1e-9)


def _renamed_copy(name: str, directory: Path) -> Path:
    """A shipped robot's description and URDF under a new robot name: a robot brought by a user, which
    TOOL_DOWN_SEEDS_DEG does not know."""
    import re
    import shutil

    from ssvplan.robots import robot_data_dir

    text = (robot_data_dir() / f"{name}.toml").read_text()
    text = re.sub(rf'name = "{name}"', f'name = "brought_{name}"', text, count=1)
    urdf = re.search(r'urdf = "([^"]+)"', text).group(1)
    shutil.copy(robot_data_dir() / urdf, directory / urdf)
    path = directory / f"brought_{name}.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("name", sorted(["kr6r700sixx"] + NEW_ROBOTS))
def test_a_robot_without_a_listed_seed_gets_one_that_reaches_tool_down_targets(name, tmp_path):
    """`bench tasks --robots my.toml` with a robot of the user's own: the derived seed (numeric IK from
    seeded random starts, the solution furthest inside the limits) leads the IK to the same targets as
    the listed seeds, and the same seed every time."""
    from ssvplan.robots import TOOL_DOWN_SEEDS_DEG, derived_tool_down_seed
    from ssvplan.scenario import pose_matrix, rpy_matrix

    yaw = 0.7
    model = ssvplan.load_robot(_renamed_copy(name, tmp_path), base_pose=pose_matrix([0.9, 0.1, 0.0],
                                                                                     rpy_matrix(0, 0, yaw)))
    assert model.name not in TOOL_DOWN_SEEDS_DEG
    seed = derived_tool_down_seed(model)
    assert np.all(seed >= model.lower) and np.all(seed <= model.upper)
    _assert_seeds_reach_tool_down_targets(model, yaw, name)
    # The same robot again, at another base: the same seed (joint space, cached by the robot, not its base).
    again = ssvplan.load_robot(_renamed_copy(name, tmp_path))
    np.testing.assert_array_equal(derived_tool_down_seed(again), seed)


def test_the_task_suite_runs_with_a_robot_of_the_users_own(tmp_path):
    from ssvplan.bench import run_suite

    path = _renamed_copy("irb120", tmp_path)
    result = run_suite(str(path), "paper", count=6, seed=3, out=tmp_path / "suite", jobs=1, modes=("ssv",),
                       progress=False)
    assert result is not None
    rows = (tmp_path / "suite" / "tasks.csv").read_text().splitlines()
    assert len(rows) == 1 + 6 * 2  # header, then ssv and none per task


def test_a_robot_whose_tool_cannot_point_down_in_front_is_named(tmp_path):
    import re

    from ssvplan.robots import derived_tool_down_seed

    path = _renamed_copy("irb120", tmp_path)
    urdf = tmp_path / re.search(r'urdf = "([^"]+)"', path.read_text()).group(1)
    # Every joint held to a sliver of its range about zero: no tool-down pose anywhere in front.
    urdf.write_text(re.sub(r'lower="[^"]*" upper="[^"]*"', 'lower="0" upper="0.001"', urdf.read_text()))
    model = ssvplan.load_robot(path)
    assert np.all(np.asarray(model.upper) <= 0.001)
    with pytest.raises(ValueError, match="brought_irb120.*TOOL_DOWN_SEEDS_DEG"):
        derived_tool_down_seed(model, attempts=5)


@pytest.mark.parametrize("name", sorted(["kr6r700sixx"] + NEW_ROBOTS))
def test_every_shipped_robot_stands_on_a_floor_plane(name):
    """A robot mounted on the floor (z = 0) with the floor as an obstacle: the capsules whose shape cannot
    change with the joints (the base, irb120's, ur5e's and iiwa7's first-link capsule along joint 1's
    axis, whose end hemisphere reaches below the mounting plane, and iiwa7's link_2 sphere, centred where
    joints 1 and 2 cross) are not checked against it; every other
    capsule is, and the robot moving about keeps the guard's margin to the floor."""
    from ssvplan.robots import joint_limits, tool_down_seed
    from ssvplan.scenario import pose_matrix, tool_down

    model = ssvplan.load_robot(name)
    floor = ssvplan.Obstacle.plane([0.0, 0.0, 0.0], [0.0, 0.0, 1.0], name="floor")
    qs = []
    for angle in (0.0, 1.2):
        local = np.array([0.42 * math.cos(angle), 0.42 * math.sin(angle), 0.35])
        q, ok, _ = model.ik(pose_matrix(local, tool_down(angle + PI)), tool_down_seed(model, local))
        assert ok
        qs.append(np.asarray(q))
    # The planner refuses limits above the robot's own (iiwa7's first joints turn at most 1.71 rad/s):
    # capped as a scenario caps a number.
    v_max = joint_limits(model, 2.0, model.v_max, "v_max")
    a_max = joint_limits(model, 10.0, model.a_max, "a_max")
    robot = ssvplan.PlannerRobot(model, qs[0], qs[1], v_max=v_max, a_max=a_max, name="R")
    planner = ssvplan.Planner([robot], ssvplan.PlannerSettings.preset("recommended"), obstacles=[floor])
    log = planner.run(600, stop_when_finished=True)
    assert planner.robot_status(0) == "arrived"
    assert float(np.min(log["obstacle_clearance"])) >= 0.005 - 1e-12
    # Only the robot's own capsules that never move are left out: the others come near the floor.
    names = list(model.capsule_names)
    # On joint 1's axis; iiwa7's link_2 is a sphere where joint 1's and joint 2's axes cross.
    on_axis = {"irb120": ["link_1"], "ur5e": ["link_1"], "iiwa7": ["link_1", "link_2"]}.get(name, [])
    left_out = ["base"] if name == "kr6r700sixx" else [names[0], *on_axis]
    assert [names[k] for k in np.nonzero(model.capsule_fixed)[0]] == left_out
    closest = {names[int(c)] for c in np.asarray(log["obstacle_pair"])[:, 0, 0]}
    assert closest and not closest & set(left_out), closest


@pytest.mark.parametrize("name", ["ur5e", "gp7"])
def test_the_ceiling_layout_mounts_any_robot_that_reaches_its_boxes(name):
    """The ceiling layout with a robot other than the KR6 (its ceiling seed is derived, not listed): the
    ceiling robot's tool points down in the world at every start and goal, the floor robot's too, and the
    positions lie in the layout's boxes."""
    from ssvplan.bench import LAYOUTS, base_pose, sample_tasks

    layout = LAYOUTS["ceiling"]
    tasks = sample_tasks(name, layout, count=4, seed=2)
    models = [ssvplan.load_robot(name, base_pose=base_pose(*b)) for b in layout.bases]
    for task in tasks:
        for key in ("start", "goal"):
            for i, (model, q) in enumerate(zip(models, task[key])):
                tool = np.asarray(model.fk(q))
                assert tool[:3, 2] @ [0.0, 0.0, -1.0] > 1.0 - 1e-6, (name, key, i)
                boxes = layout.start_boxes if key == "start" else layout.boxes
                lo, hi = (np.asarray(v) for v in boxes[i])
                assert np.all(tool[:3, 3] >= lo - 1e-6) and np.all(tool[:3, 3] <= hi + 1e-6), (name, key, i)


def test_a_robot_that_cannot_reach_the_ceiling_layouts_boxes_is_named():
    from ssvplan.bench import LAYOUTS, sample_tasks

    # The IRB 120 (580 mm) hung 1.7 m up does not reach the goals 0.95-1.2 m below its base.
    with pytest.raises(RuntimeError, match=r"no IK solution for any sampled robot 1 \(irb120\) goals"):
        sample_tasks("irb120", LAYOUTS["ceiling"], count=2, seed=1)


def test_a_layout_whose_tasks_never_fit_says_why():
    """Every goal of both robots in one small box between them: each robot reaches it, but never both
    50 mm apart. The error counts the samples by what failed instead of only saying it could not sample."""
    import dataclasses

    from ssvplan.bench import LAYOUTS, sample_tasks

    box = ((0.44, -0.01, 0.40), (0.46, 0.01, 0.42))
    layout = dataclasses.replace(LAYOUTS["paper"], boxes=(box, box))
    with pytest.raises(RuntimeError, match=r"of 1200 samples, .* goals put two robots closer than 50 mm"):
        sample_tasks("kr6r700sixx", layout, count=1, seed=1)
