"""Robot model from Python: FK against an independent numpy product of transforms, the paper's scenario
points, IK round trips, capsules, and a ValueError naming the culprit for every bad input."""

from __future__ import annotations

import gc
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import ssvplan

TEST_DATA = Path(__file__).resolve().parents[1] / "data"


# ---- independent reference: homogeneous transforms straight from the joint tables


def trans(x: float, y: float, z: float) -> np.ndarray:
    t = np.eye(4)
    t[:3, 3] = (x, y, z)
    return t


def rot(axis, angle: float) -> np.ndarray:
    """Rodrigues' formula."""
    k = np.asarray(axis, dtype=float)
    k = k / np.linalg.norm(k)
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    t = np.eye(4)
    t[:3, :3] = np.eye(3) + math.sin(angle) * kx + (1 - math.cos(angle)) * kx @ kx
    return t


def rpy(r: float, p: float, y: float) -> np.ndarray:
    return rot((0, 0, 1), y) @ rot((0, 1, 0), p) @ rot((1, 0, 0), r)


def slide(axis, d: float) -> np.ndarray:
    a = np.asarray(axis, dtype=float)
    return trans(*(d * a / np.linalg.norm(a)))


# KR 6 R700 sixx joint table (mm -> m): origin, axis
KR6_TABLE = [
    ((0, 0, 0.400), (0, 0, -1)),
    ((0.025, 0, 0), (0, 1, 0)),
    ((0.315, 0, 0), (0, 1, 0)),
    ((0, 0, 0.035), (-1, 0, 0)),
    ((0.365, 0, 0), (0, 1, 0)),
    ((0.080, 0, 0), (-1, 0, 0)),
]
KR6_LIMITS_DEG = [(-170, 170), (-190, 45), (-120, 156), (-185, 185), (-120, 120), (-350, 350)]
KR6_VMAX_DEG = [360, 300, 360, 381, 388, 615]


def kr6_reference(q, base=None):
    """(link frames [link_1..link_6], tool0) in the world (base: 4x4, default identity)."""
    base = np.eye(4) if base is None else base
    t = base.copy()
    links = []
    for (origin, axis), qi in zip(KR6_TABLE, q):
        t = t @ trans(*origin) @ rot(axis, qi)
        links.append(t)
    return links, t @ rpy(0, math.pi / 2, 0)


def arm7_reference(q):
    return (
        trans(0, 0, 0.3) @ rpy(0, 0, 0.2) @ rot((0, 0, 1), q[0])
        @ trans(0.05, 0, 0.1) @ rpy(0.1, 0, 0) @ rot((0, 1, 0), q[1])
        @ trans(0.2, 0, 0) @ rpy(0, 0.3, 0) @ slide((1, 0, 0), q[2])
        @ trans(0.1, 0.02, 0) @ rpy(0.5, -0.2, 0.1)
        @ trans(0.05, 0, 0.02) @ rot((1, 1, 0), q[3])
        @ trans(0.15, 0, 0) @ rpy(0, 0, -0.4) @ rot((0, 1, 0), q[4])
        @ trans(0, 0.05, 0.1) @ rot((0, 0, -1), q[5])
        @ trans(0.08, 0, 0) @ rot((1, 0, 0), q[6])
        @ trans(0, 0, 0.12) @ rpy(3.0, 0.1, -0.2)
    )


def random_q(robot, rng):
    lo = np.where(np.isfinite(robot.lower), robot.lower, -math.pi)
    hi = np.where(np.isfinite(robot.upper), robot.upper, math.pi)
    return rng.uniform(lo, hi)


def rotation_angle(a, b) -> float:
    """Angle of a b^T via atan2 (acos of the trace alone loses half the digits near zero)."""
    r = a[:3, :3] @ b[:3, :3].T
    s = 0.5 * np.linalg.norm([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    c = 0.5 * (np.trace(r) - 1.0)
    return math.atan2(s, c)


@pytest.fixture(scope="module")
def kr6():
    return ssvplan.load_robot("kr6r700sixx")


def arm7_capsules():
    return [
        {"name": "upper", "link": "l2", "p0": [0, 0, 0], "p1": [0.2, 0, 0], "radius": 0.06},
        {"name": "wrist", "link": "l6", "p0": (0, 0, 0), "p1": np.array([0.08, 0, 0.12]), "radius": 0.04,
         "checked": False},
    ]


# ---- loading and properties


def test_shipped_robot_files_are_installed_with_the_package():
    data = ssvplan.robot_data_dir()
    assert data.parent.parent == Path(ssvplan.__file__).resolve().parent
    assert (data / "kr6r700sixx.urdf").is_file() and (data / "kr6r700sixx.toml").is_file()
    assert "kr6r700sixx" in ssvplan.available_robots()


def test_kr6_properties(kr6):
    assert kr6.num_joints == 6
    assert kr6.joint_names == [f"joint_a{i}" for i in range(1, 7)]
    np.testing.assert_allclose(kr6.lower, np.radians([lo for lo, _ in KR6_LIMITS_DEG]), rtol=0, atol=1e-15)
    np.testing.assert_allclose(kr6.upper, np.radians([hi for _, hi in KR6_LIMITS_DEG]), rtol=0, atol=1e-15)
    np.testing.assert_allclose(kr6.v_max, np.radians(KR6_VMAX_DEG), rtol=1e-15)
    assert kr6.a_max is None
    assert kr6.capsule_names == ["base", "L1", "L2", "L3", "L4", "L5"]
    assert kr6.capsule_checked.tolist() == [True] * 6  # every capsule counts (base and L1 from the datasheet)
    np.testing.assert_array_equal(kr6.base_pose, np.eye(4))
    assert kr6.tip_link == "tool0" and kr6.base_link == "base_link"


# ---- forward kinematics


def test_kr6_fk_matches_the_joint_table_on_random_q(kr6):
    rng = np.random.default_rng(1234)
    for _ in range(500):
        q = random_q(kr6, rng)
        links, tool = kr6_reference(q)
        pose = kr6.fk(q)
        assert np.abs(pose[:3, 3] - tool[:3, 3]).max() < 1e-12
        assert np.abs(pose[:3, :3] - tool[:3, :3]).max() < 1e-12
        frames = kr6.frames(q)
        assert frames.shape == (7, 4, 4)
        np.testing.assert_array_equal(frames[0], np.eye(4))
        for j in range(6):
            assert np.abs(frames[j + 1] - links[j]).max() < 1e-12


def test_kr6_flange_at_q0(kr6):
    np.testing.assert_allclose(kr6.fk(np.zeros(6))[:3, 3] * 1000, [785, 0, 435], rtol=0, atol=1e-12)


def b_base():
    t = rot((0, 0, 1), math.pi)
    t[:3, 3] = (0.9, 0, 0)
    return t


@pytest.mark.parametrize(
    "robot_b, q_deg, point_mm",
    [
        (False, (0, -75.26, 100.61, 0, 64.65, 0), (450, 0, 500)),
        (False, (90, -75.26, 100.61, 0, 64.65, 0), (0, -450, 500)),
        (False, (90, -75.26, 100.61, 0, 64.65, 90), (0, -450, 500)),
        (True, (-45, -75.31, 100.67, 0, 64.64, 0), (582, -318, 500)),
        (True, (0, -75.26, 100.61, 0, 64.65, 0), (450, 0, 500)),
        (True, (0, -75.26, 100.61, 0, 64.65, 45), (450, 0, 500)),
    ],
)
def test_paper_scenario_points(robot_b, q_deg, point_mm):
    robot = ssvplan.load_robot("kr6r700sixx", base_pose=b_base() if robot_b else None)
    pose = robot.fk(np.radians(q_deg))
    # The table's angles are rounded to 0.01 deg: a few tenths of a millimetre at most.
    assert np.linalg.norm(pose[:3, 3] * 1000 - np.array(point_mm)) < 0.5
    assert math.degrees(math.acos(min(1.0, -pose[2, 2]))) < 0.02  # tool z points down


def test_capsules_follow_the_links(kr6):
    q = np.radians([20, -60, 80, 30, 40, 10])
    segments, radii = kr6.capsules(q)
    assert segments.shape == (6, 2, 3) and radii.shape == (6,)
    np.testing.assert_allclose(radii[2:], [0.132, 0.093, 0.077, 0.052])
    links, tool = kr6_reference(q)
    np.testing.assert_allclose(segments[2], [links[1][:3, 3], links[2][:3, 3]], atol=1e-12)  # L2
    np.testing.assert_allclose(segments[4], [links[3][:3, 3], links[4][:3, 3]], atol=1e-12)  # L4
    np.testing.assert_allclose(segments[5, 1], tool[:3, 3], atol=1e-12)  # L5 ends at the flange


def test_tool_capsule_is_checked_and_listed_last():
    robot = ssvplan.load_robot("kr6r700sixx")
    robot.set_tool_capsule([0, 0, 0], [0, 0, 0.1], 0.04)
    assert robot.capsule_names[-1] == "tool" and robot.capsule_checked[-1]
    q = np.radians([10, -50, 70, 20, 30, 40])
    segments, radii = robot.capsules(q)
    tool = robot.fk(q)
    np.testing.assert_allclose(segments[-1, 1], tool[:3, 3] + 0.1 * tool[:3, 2], atol=1e-12)
    assert radii[-1] == 0.04
    robot.clear_tool_capsule()
    assert len(robot.capsule_names) == 6


def test_base_pose_moves_the_robot_rigidly():
    base = rpy(0.1, 0.2, 3.0)
    base[:3, 3] = (0.9, 0.1, -0.2)
    a = ssvplan.load_robot("kr6r700sixx")
    b = ssvplan.load_robot("kr6r700sixx", base_pose=base)
    q = np.radians([30, -40, 50, 60, 70, 80])
    np.testing.assert_allclose(b.fk(q), base @ a.fk(q), atol=1e-14)
    np.testing.assert_allclose(b.base_pose, base, atol=0)


def test_seven_joint_arm_from_urdf_with_capsule_dicts():
    robot = ssvplan.RobotModel.from_urdf(TEST_DATA / "arm7.urdf", "base", "tcp", capsules=arm7_capsules())
    assert robot.num_joints == 7
    assert robot.joint_names == [f"j{i}" for i in range(1, 8)]
    assert math.isinf(robot.lower[3]) and math.isinf(robot.upper[3])  # continuous
    assert robot.lower[2] == 0.0 and robot.upper[2] == 0.25  # prismatic, metres
    assert robot.capsule_checked.tolist() == [True, False]
    rng = np.random.default_rng(5)
    for _ in range(300):
        q = random_q(robot, rng)
        assert np.abs(robot.fk(q) - arm7_reference(q)).max() < 1e-12


def test_capsules_from_a_toml_path():
    robot = ssvplan.RobotModel.from_urdf(str(TEST_DATA / "arm7.urdf"), "base", "tcp",
                                         capsules=TEST_DATA / "arm7.toml")
    assert robot.capsule_names == ["upper", "slide", "wrist"]
    assert robot.capsule_checked.tolist() == [True, False, True]
    segments, radii = robot.capsules(np.zeros(7))
    np.testing.assert_allclose(radii, [0.06, 0.05, 0.04])


def test_seven_joint_arm_from_xml_text_and_description():
    xml = (TEST_DATA / "arm7.urdf").read_text()
    from_text = ssvplan.RobotModel.from_urdf(xml, "base", "tcp")
    described = ssvplan.RobotModel.from_description(TEST_DATA / "arm7.toml")
    q = np.linspace(0.05, 0.2, 7)
    np.testing.assert_allclose(from_text.fk(q), described.fk(q), atol=0)
    a_max = described.a_max
    assert a_max is not None and a_max[0] == 12.5 and a_max[2] == 2.0 and math.isinf(a_max[1])
    assert described.capsule_names == ["upper", "slide", "wrist"]
    assert ssvplan.load_robot(TEST_DATA / "arm7.toml").num_joints == 7


# ---- inverse kinematics


def test_ik_round_trip_on_a_thousand_random_poses(kr6):
    rng = np.random.default_rng(2024)
    failures = []
    for k in range(1000):
        q_true = random_q(kr6, rng)
        target = kr6.fk(q_true)
        seed = q_true + rng.uniform(-0.2, 0.2, 6)
        q, ok, residual = kr6.ik(target, seed)
        assert np.all(q >= kr6.lower) and np.all(q <= kr6.upper)
        if not ok:
            failures.append((k, residual))
            continue
        reached = kr6.fk(q)
        assert np.linalg.norm(reached[:3, 3] - target[:3, 3]) < 1e-9
        assert rotation_angle(reached, target) < 1e-9
        assert residual[0] < 1e-9 and residual[1] < 1e-9
    print(f"IK: {1000 - len(failures)} / 1000 converged; failures: {failures}")
    assert len(failures) <= 5


def test_ik_hold_orientation_and_position_only(kr6):
    seed = np.radians([10, -70, 95, 0, 60, 5])
    start = kr6.fk(seed)
    # A2/A3 moved and A5 compensating keeps the orientation (A4 = 0): a reachable held-orientation target.
    q_goal = seed + np.array([0, 0.05, -0.03, 0, -0.02, 0])
    target = kr6.fk(q_goal)
    assert rotation_angle(target, start) < 1e-12
    junk = target.copy()
    junk[:3, :3] = rot((1, 0, 0), 1.0)[:3, :3]
    q, ok, residual = kr6.ik(junk, seed, hold_orientation=True)
    assert ok
    np.testing.assert_allclose(kr6.fk(q)[:3, 3], target[:3, 3], atol=1e-9)
    assert rotation_angle(kr6.fk(q), start) < 1e-9
    q, ok, _ = kr6.ik(junk, seed, position_only=True)
    assert ok
    np.testing.assert_allclose(kr6.fk(q)[:3, 3], target[:3, 3], atol=1e-9)


def test_ik_failure_is_reported_not_raised(kr6):
    far = np.eye(4)
    far[:3, 3] = (3.0, 0, 0.4)
    q, ok, residual = kr6.ik(far, np.zeros(6), max_iterations=50)
    assert not ok and residual[0] > 1.0
    assert np.all(q >= kr6.lower) and np.all(q <= kr6.upper)
    _, result = kr6.ik_detailed(far, np.zeros(6), max_iterations=50)
    assert result.status in (ssvplan.IkStatus.NotConverged, ssvplan.IkStatus.JointLimits)
    assert result.iterations <= 50


# ---- errors: ValueError naming the culprit

TWO_LINKS = """<robot name="r"><link name="a"/><link name="b"/>
<joint name="j" type="{type}"><parent link="a"/><child link="b"/><origin xyz="{xyz}" rpy="0 0 0"/>
<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>"""
KR6_URDF = ssvplan.robot_data_dir() / "kr6r700sixx.urdf"


@pytest.mark.parametrize(
    "call, fragment",
    [
        (lambda: ssvplan.RobotModel.from_urdf("<robot name='x'><link name='a'>", "a", "a"), "malformed URDF"),
        (lambda: ssvplan.RobotModel.from_urdf(KR6_URDF, "nope", "tool0"), "base link 'nope' not found"),
        (lambda: ssvplan.RobotModel.from_urdf(KR6_URDF, "base_link", "tool9"), "tip link 'tool9' not found"),
        (lambda: ssvplan.RobotModel.from_urdf(KR6_URDF, "link_3", "link_1"), "is not below base link 'link_3'"),
        (lambda: ssvplan.RobotModel.from_urdf(TWO_LINKS.format(type="floating", xyz="0 0 1"), "a", "b"),
         "unsupported joint type 'floating'"),
        (lambda: ssvplan.RobotModel.from_urdf(TWO_LINKS.format(type="planar", xyz="0 0 1"), "a", "b"),
         "unsupported joint type 'planar'"),
        (lambda: ssvplan.RobotModel.from_urdf(TWO_LINKS.format(type="revolute", xyz="nan 0 0"), "a", "b"),
         "<urdf string>"),
        (lambda: ssvplan.RobotModel.from_urdf(KR6_URDF, "base_link", "tool0",
                                              capsules=[{"name": "c", "link": "link_9", "p0": [0, 0, 0],
                                                         "p1": [1, 0, 0], "radius": 0.1}]),
         "unknown link 'link_9'"),
        (lambda: ssvplan.RobotModel.from_urdf(KR6_URDF, "base_link", "tool0",
                                              capsules=[{"name": "c", "link": "link_2", "p0": [0, 0, 0],
                                                         "p1": [1, 0, 0], "radius": -0.1}]),
         "negative radius"),
        (lambda: ssvplan.RobotModel.from_urdf(KR6_URDF, "base_link", "tool0",
                                              capsules=[{"name": "c", "link": "link_2", "p0": [0, 0, 0],
                                                         "p1": [1, float("nan"), 0], "radius": 0.1}]),
         "capsules[0].p1"),
        (lambda: ssvplan.RobotModel.from_urdf(KR6_URDF, "base_link", "tool0",
                                              capsules=[{"name": "c", "link": "link_2", "p0": [0, 0, 0]}]),
         "missing key 'p1'"),
        (lambda: ssvplan.RobotModel.from_urdf("/no/such.urdf", "a", "b"), "cannot open"),
        (lambda: ssvplan.load_robot("kr7"), "kr6r700sixx"),
        (lambda: ssvplan.load_robot("kr6r700sixx", base_pose=np.full((4, 4), np.nan)), "base_pose"),
        (lambda: ssvplan.load_robot("kr6r700sixx", base_pose=np.eye(3)), "base_pose: expected shape (4, 4)"),
        (lambda: ssvplan.load_robot("kr6r700sixx", base_pose=2 * np.eye(4)), "base_pose"),
    ],
)
def test_load_errors_raise_value_error(call, fragment):
    with pytest.raises(ValueError) as info:
        call()
    assert fragment in str(info.value)


def test_bad_description_file_names_file_and_field(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(
        f'[robot]\nurdf = "{KR6_URDF}"\nbase_link = "base_link"\ntip_link = "tool0"\n'
        '[[capsules]]\nname = "c"\nlink = "link_2"\np0 = [0, 0, 0]\np1 = [0.3, 0, 0]\nradius = nan\n'
    )
    with pytest.raises(ValueError, match=r"bad\.toml: capsules\[0\]\.radius: NaN"):
        ssvplan.RobotModel.from_description(path)


def test_per_cycle_argument_errors(kr6):
    with pytest.raises(ValueError, match=r"q: expected 6 joint values, got 5"):
        kr6.fk(np.zeros(5))
    with pytest.raises(ValueError, match=r"q: contains NaN"):
        kr6.capsules([0, 0, float("nan"), 0, 0, 0])
    with pytest.raises(ValueError, match=r"q_seed: expected 6"):
        kr6.ik(np.eye(4), np.zeros(7))
    with pytest.raises(ValueError, match=r"pose: expected shape \(4, 4\)"):
        kr6.ik(np.eye(3), np.zeros(6))
    with pytest.raises(ValueError, match=r"radius"):
        kr6.set_tool_capsule([0, 0, 0], [0, 0, 0.1], -1.0)
    with pytest.raises(ValueError, match=r"p1: expected shape \(3,\)"):
        kr6.set_tool_capsule([0, 0, 0], [0, 0], 0.1)


def test_model_owns_what_it_depends_on():
    fk = ssvplan.load_robot("kr6r700sixx").fk  # the bound method keeps the only reference
    gc.collect()
    np.testing.assert_allclose(fk(np.zeros(6))[:3, 3], [0.785, 0, 0.435], atol=1e-15)
    robot = ssvplan.RobotModel.from_urdf((TEST_DATA / "arm7.urdf").read_text(), "base", "tcp")
    segments, radii = robot.capsules(np.zeros(7))
    del robot
    gc.collect()
    assert segments.shape == (0, 2, 3) and radii.shape == (0,)


_LOOP_URDF = """<?xml version="1.0"?>
<robot name="loop">
  <link name="a"/>
  <link name="b"><collision><geometry><sphere radius="0.1"/></geometry></collision></link>
  <link name="c"><collision><geometry><sphere radius="0.1"/></geometry></collision></link>
  <joint name="j0" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="j1" type="revolute"><parent link="b"/><child link="c"/><origin xyz="0 0 0.3"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="c"/><child link="b"/><origin xyz="0 0 0.3"/><axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
</robot>
"""


@pytest.mark.parametrize("urdf, tip, message", [
    # Two parent joints of one link (urdfdom kept one of them: the robot loaded as if the other were not there).
    (_LOOP_URDF, "c", r"joint 'j2'\.child: link 'b' has two parent joints \('j0' and 'j2'\)"),
    # A loop with no second parent: b -> c -> b, beside the root a (the walk up from the tip never ended and
    # its memory grew without bound, found by a blind test).
    (_LOOP_URDF.replace('<joint name="j0" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/>\n'
                        '    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>\n', ""),
     "c", r"the links above tip link 'c' form a loop through link 'c'"),
])
def test_a_urdf_whose_links_loop_is_refused_naming_the_joint(tmp_path, urdf, tip, message):
    path = tmp_path / "loop.urdf"
    path.write_text(urdf)
    code = ("import ssvplan, sys\n"
            f"try:\n    ssvplan.RobotModel.from_urdf({str(path)!r}, 'a', {tip!r})\n"
            "except ValueError as e:\n    print(e)\n    sys.exit(0)\nsys.exit(3)\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stdout + done.stderr
    assert str(path) in done.stdout and re.search(message, done.stdout), done.stdout
