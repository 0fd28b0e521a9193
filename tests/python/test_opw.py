"""Closed-form IK from Python: ik_kind of every shipped robot, ik_solutions round trips (FK of every row is
the pose, the original q is among the rows, rows within limits and nearest the seed first), unreachable
poses, the [ik.opw] table, and a ValueError naming the culprit for bad input."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import ssvplan

TEST_DATA = Path(__file__).resolve().parents[1] / "data"
ROBOTS = ssvplan.available_robots()


def pose_matrix(position, rotation):
    pose = np.eye(4)
    pose[:3, :3] = rotation
    pose[:3, 3] = position
    return pose


def rpy_matrix(roll, pitch, yaw):
    """Rz(yaw) Ry(pitch) Rx(roll)."""
    def axis(i, a):
        r = np.eye(3)
        j, k = (i + 1) % 3, (i + 2) % 3
        r[j, j] = r[k, k] = math.cos(a)
        r[j, k], r[k, j] = -math.sin(a), math.sin(a)
        return r
    return axis(2, yaw) @ axis(1, pitch) @ axis(0, roll)


def random_q(robot, rng):
    lo = np.where(np.isfinite(robot.lower), robot.lower, -math.pi)
    hi = np.where(np.isfinite(robot.upper), robot.upper, math.pi)
    return rng.uniform(lo, hi)


def rotation_angle(a, b):
    c = (np.trace(a[:3, :3] @ b[:3, :3].T) - 1.0) / 2.0
    return math.acos(max(-1.0, min(1.0, c)))


def same_modulo_turns(a, b, tol=1e-7):
    d = np.remainder(np.asarray(a) - np.asarray(b) + math.pi, 2 * math.pi) - math.pi
    return np.abs(d).max() < tol


def test_kinds_of_the_known_robots():
    assert ssvplan.load_robot("kr6r700sixx").ik_kind == "opw"
    assert ssvplan.load_robot(TEST_DATA / "arm7.toml").ik_kind == "numeric"
    assert ssvplan.load_robot(TEST_DATA / "arm7.toml").opw_parameters is None
    p = ssvplan.load_robot("kr6r700sixx").opw_parameters
    assert p["a1_m"] == pytest.approx(0.025) and p["c4_m"] == pytest.approx(0.080)
    assert p["sign_corrections"] == [-1, 1, 1, -1, 1, -1]


@pytest.mark.parametrize("name", ROBOTS)
def test_ik_solutions_round_trip_on_every_shipped_robot(name):
    robot = ssvplan.load_robot(name, base_pose=pose_matrix([0.3, -0.2, 0.1], rpy_matrix(0.1, 0.2, 0.3)))
    assert robot.ik_kind in ("opw", "numeric")
    if robot.ik_kind == "numeric":
        with pytest.raises(ValueError, match="ik_kind 'numeric'"):
            robot.ik_solutions(robot.fk(np.zeros(robot.num_joints)))
        return
    rng = np.random.default_rng(1)
    for _ in range(300):
        q = random_q(robot, rng)
        seed = random_q(robot, rng)
        pose = robot.fk(q)
        solutions = robot.ik_solutions(pose, seed)
        assert solutions.ndim == 2 and solutions.shape[1] == robot.num_joints and solutions.shape[0] >= 1
        assert np.all(solutions >= robot.lower) and np.all(solutions <= robot.upper)
        distances = np.linalg.norm(solutions - seed, axis=1)
        assert np.all(np.diff(distances) >= 0.0), "not nearest to the seed first"
        for row in solutions:
            f = robot.fk(row)
            assert np.linalg.norm(f[:3, 3] - pose[:3, 3]) < 1e-10
            assert rotation_angle(f, pose) < 1e-7  # acos of the trace: only ~1e-8 resolution
        assert any(same_modulo_turns(row, q) for row in solutions), f"q = {q} not among the solutions"


def test_seed_defaults_to_zero_and_the_nearest_solution_comes_first():
    robot = ssvplan.load_robot("kr6r700sixx")
    q = np.radians([10, -75, 100, 5, 60, 20])
    solutions = robot.ik_solutions(robot.fk(q))
    assert np.allclose(solutions[0], q, atol=1e-9)  # the elbow-up configuration is the one nearest zero
    assert np.allclose(robot.ik_solutions(robot.fk(q), seed=q)[0], q, atol=1e-9)


def test_unreachable_pose_gives_no_rows():
    robot = ssvplan.load_robot("kr6r700sixx")
    far = pose_matrix([3.0, 0.0, 0.4], np.eye(3))
    solutions = robot.ik_solutions(far)
    assert solutions.shape == (0, 6) and solutions.dtype == np.float64


def test_bad_arguments_raise_value_error_naming_them():
    robot = ssvplan.load_robot("kr6r700sixx")
    with pytest.raises(ValueError, match="pose"):
        robot.ik_solutions(np.eye(3))
    with pytest.raises(ValueError, match="pose"):
        robot.ik_solutions(None)
    with pytest.raises(ValueError, match="seed"):
        robot.ik_solutions(np.eye(4), seed=np.zeros(5))


def test_new_ik_status_values_are_bound():
    assert int(ssvplan.IkStatus.ErrorUnreachable) == -2
    assert int(ssvplan.IkStatus.ErrorOutsideLimits) == -3


KR6_TABLE = """[robot]
urdf = "{urdf}"
base_link = "base_link"
tip_link = "tool0"

[[capsules]]
name = "arm"
link = "link_2"
p0 = [0, 0, 0]
p1 = [0.3, 0, 0]
radius = 0.05

[ik.opw]
a1_m = 0.025
a2_m = -0.035
b_m = 0.0
c1_m = 0.400
c2_m = {c2}
c3_m = 0.365
c4_m = 0.080
offsets_rad = [0.0, -1.5707963267948966, 0.0, 0.0, 0.0, 0.0]
sign_corrections = [-1, 1, 1, -1, 1, -1]
"""


def test_an_ik_opw_table_is_checked_against_the_chain(tmp_path):
    urdf = ssvplan.robot_data_dir() / "kr6r700sixx.urdf"
    good = tmp_path / "good.toml"
    good.write_text(KR6_TABLE.format(urdf=urdf.as_posix(), c2="0.315"))
    robot = ssvplan.RobotModel.from_description(good)
    assert robot.ik_kind == "opw"
    q = np.radians([20, -60, 90, 10, 40, 30])
    assert any(same_modulo_turns(row, q) for row in robot.ik_solutions(robot.fk(q)))
    bad = tmp_path / "bad.toml"
    bad.write_text(KR6_TABLE.format(urdf=urdf.as_posix(), c2="0.320"))
    with pytest.raises(ValueError, match=r"bad\.toml: ik\.opw\.c2_m: 0\.32 does not match the chain"):
        ssvplan.RobotModel.from_description(bad)
