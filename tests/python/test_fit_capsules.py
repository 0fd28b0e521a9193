"""ssvplan fit-capsules: enclosure of every vertex, volume against a brute-force search, URDF handling.

The meshes are made here with trimesh (boxes, cylinders, L-shapes, with transforms). The reference is a
brute force written independently of the fitter: a grid over axis directions, axis positions and radii,
with the exact segment extent for each.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

trimesh = pytest.importorskip("trimesh")
pytest.importorskip("scipy")

import ssvplan  # noqa: E402
from ssvplan import cli  # noqa: E402
from ssvplan.fit_capsules import fit_capsule, fit_link, fit_urdf, read_urdf_links, write_description  # noqa: E402

tf = trimesh.transformations


def _volume_for_direction(p: np.ndarray, d: np.ndarray, n_offsets: int, n_radii: int, span: float = 1.0) -> float:
    """Smallest enclosing-capsule volume with axis direction d over a grid of axis positions (across the
    projection's bounding box, shrunk by span) and radii, each with its exact segment extent."""
    helper = np.array([1.0, 0, 0]) if abs(d[0]) < 0.9 else np.array([0, 1.0, 0])
    e1 = np.cross(d, helper)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(d, e1)
    u, v, s = p @ e1, p @ e2, p @ d
    mu, mv = 0.5 * (u.min() + u.max()), 0.5 * (v.min() + v.max())
    cu = mu + span * np.linspace(u.min() - mu, u.max() - mu, n_offsets)
    cv = mv + span * np.linspace(v.min() - mv, v.max() - mv, n_offsets)
    cu, cv = (g.ravel() for g in np.meshgrid(cu, cv))
    rho = np.hypot(u[None, :] - cu[:, None], v[None, :] - cv[:, None])  # (offsets, points)
    r = rho.max(axis=1)[:, None] * (1.0 + np.linspace(0.0, 1.5, n_radii) ** 2)[None, :]  # (offsets, radii)
    h = np.sqrt(np.maximum(r[:, :, None] ** 2 - rho[:, None, :] ** 2, 0.0))
    length = np.maximum((s - h).max(axis=2) - (s + h).min(axis=2), 0.0)
    return float((math.pi * r * r * length + 4.0 / 3.0 * math.pi * r**3).min())


def brute_force_capsule_volume(points: np.ndarray, n_dirs: int = 1000) -> float:
    """Smallest enclosing-capsule volume over a grid of axis directions (Fibonacci hemisphere plus the
    coordinate axes), then finer grids of directions and axis positions around the best five."""
    from scipy.spatial import ConvexHull

    p = points[ConvexHull(points).vertices]
    k = np.arange(n_dirs) + 0.5
    z = k / n_dirs  # hemisphere: an axis and its opposite are the same capsule
    phi = math.pi * (1 + 5**0.5) * k
    dirs = np.column_stack([np.sqrt(1 - z * z) * np.cos(phi), np.sqrt(1 - z * z) * np.sin(phi), z])
    dirs = np.vstack([dirs, np.eye(3)])
    coarse = np.array([_volume_for_direction(p, d, 9, 30) for d in dirs])
    best = float(coarse.min())
    step = math.sqrt(2 * math.pi / n_dirs)  # spacing of the coarse grid (rad)
    for d in dirs[np.argsort(coarse)[:5]]:
        helper = np.array([1.0, 0, 0]) if abs(d[0]) < 0.9 else np.array([0, 1.0, 0])
        e1 = np.cross(d, helper)
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(d, e1)
        for a in np.linspace(-step, step, 9):
            for b in np.linspace(-step, step, 9):
                fine = d + a * e1 + b * e2
                best = min(best, _volume_for_direction(p, fine / np.linalg.norm(fine), 13, 40, span=0.5))
    return best


def _box(size, transform=None):
    return trimesh.creation.box(extents=size, transform=transform)


def _l_shape(transform=None):
    arm_a = _box([0.40, 0.08, 0.08], tf.translation_matrix([0.20, 0, 0]))
    arm_b = _box([0.08, 0.08, 0.30], tf.translation_matrix([0.36, 0, 0.19]))
    mesh = trimesh.util.concatenate([arm_a, arm_b])
    if transform is not None:
        mesh.apply_transform(transform)
    return mesh, (arm_a, arm_b)


POSE = tf.concatenate_matrices(tf.translation_matrix([0.1, -0.2, 0.3]), tf.euler_matrix(0.4, -0.7, 1.1))

SHAPES = {
    "box": lambda: _box([0.10, 0.20, 0.50]),
    "box_posed": lambda: _box([0.06, 0.12, 0.30], POSE),
    "cube": lambda: _box([0.2, 0.2, 0.2]),
    "cylinder": lambda: trimesh.creation.cylinder(radius=0.05, height=0.40, sections=32),
    "cylinder_posed": lambda: trimesh.creation.cylinder(radius=0.08, height=0.25, sections=32, transform=POSE),
    "flat_cylinder": lambda: trimesh.creation.cylinder(radius=0.12, height=0.05, sections=32),
    "l_shape": lambda: _l_shape()[0],
    "l_shape_posed": lambda: _l_shape(POSE)[0],
}


@pytest.mark.parametrize("name", sorted(SHAPES))
def test_single_capsule_encloses_and_is_near_the_brute_force_optimum(name):
    mesh = SHAPES[name]()
    capsule = fit_capsule(mesh.vertices)
    assert capsule.excess(mesh.vertices).max() <= 1e-12
    reference = brute_force_capsule_volume(mesh.vertices)
    ratio = capsule.volume / reference
    print(f"{name}: fitted {capsule.volume * 1e6:.1f} cm^3, brute force {reference * 1e6:.1f} cm^3, ratio {ratio:.3f}")
    assert ratio <= 1.15


def _geometry(mesh):
    from ssvplan.fit_capsules import LinkGeometry

    vertices = np.asarray(mesh.vertices)
    return LinkGeometry("l", vertices, [(vertices, np.asarray(mesh.faces))], [], float(mesh.convex_hull.volume))


@pytest.mark.parametrize("posed", [False, True])
def test_two_capsules_for_an_l_shape(posed):
    mesh, arms = _l_shape(POSE if posed else None)
    if posed:
        arms = [arm.copy().apply_transform(POSE) for arm in arms]
    fit = fit_link(_geometry(mesh), max_per_link=2)
    assert len(fit.capsules) == 2
    assert fit.enclosed
    assert np.min([c.excess(mesh.vertices) for c in fit.capsules], axis=0).max() <= 0.0
    # Random surface samples (not only the vertices) lie in one of the two capsules, up to a residual far
    # below the 1 mm the capsules are rounded to (faces are checked at a spacing of extent / 120).
    samples = trimesh.sample.sample_surface(mesh, 20000, seed=1)[0]
    excess = np.min([c.excess(samples) for c in fit.capsules], axis=0)
    print(f"L-shape: largest excess of a random surface sample {excess.max() * 1e3:+.4f} mm")
    assert excess.max() <= 1e-6
    single = fit_link(_geometry(mesh), max_per_link=1)
    reference = sum(brute_force_capsule_volume(arm.vertices) for arm in arms)
    print(
        f"L-shape: two capsules {fit.volume * 1e6:.1f} cm^3, one {single.volume * 1e6:.1f} cm^3, "
        f"brute force per arm {reference * 1e6:.1f} cm^3, ratio {fit.volume / reference:.3f}"
    )
    assert fit.volume < 0.5 * single.volume
    assert fit.volume <= 1.15 * reference


def test_a_straight_link_keeps_one_capsule():
    mesh = trimesh.creation.cylinder(radius=0.05, height=0.40, sections=48)
    fit = fit_link(_geometry(mesh), max_per_link=2)
    assert len(fit.capsules) == 1


# ---- URDF


URDF = """<?xml version="1.0"?>
<robot name="testbot">
  <link name="base_link">
    <collision><origin xyz="0 0 0.05"/><geometry><cylinder radius="0.1" length="0.1"/></geometry></collision>
  </link>
  <link name="link_1">
    <collision><origin xyz="0 0 0.1" rpy="0.3 0 0"/><geometry><box size="0.08 0.1 0.2"/></geometry></collision>
    <collision><origin xyz="0 0 0.2"/><geometry><sphere radius="0.06"/></geometry></collision>
  </link>
  <link name="link_2">
    <collision><origin xyz="0.01 0 0" rpy="0 1.5707963 0"/>
      <geometry><mesh filename="package://testbot/meshes/arm.stl" scale="1 1 1"/></geometry></collision>
  </link>
  <link name="link_3">
    <visual><geometry><mesh filename="meshes/elbow.obj"/></geometry></visual>
  </link>
  <link name="tool0"/>
  <joint name="j1" type="revolute"><parent link="base_link"/><child link="link_1"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="0" velocity="2"/></joint>
  <joint name="j2" type="revolute"><parent link="link_1"/><child link="link_2"/>
    <origin xyz="0 0 0.25"/><axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="0" velocity="2"/></joint>
  <joint name="j3" type="revolute"><parent link="link_2"/><child link="link_3"/>
    <origin xyz="0.3 0 0" rpy="0 0 0.5"/><axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="0" velocity="2"/></joint>
  <joint name="j4" type="fixed"><parent link="link_3"/><child link="tool0"/><origin xyz="0.1 0 0"/></joint>
</robot>
"""


@pytest.fixture()
def robot_dir(tmp_path: Path) -> Path:
    meshes = tmp_path / "pkg" / "meshes"
    meshes.mkdir(parents=True)
    trimesh.creation.cylinder(radius=0.04, height=0.3, sections=24).export(meshes / "arm.stl")
    (tmp_path / "meshes").mkdir()
    _l_shape(tf.scale_matrix(0.3))[0].export(tmp_path / "meshes" / "elbow.obj")
    (tmp_path / "robot.urdf").write_text(URDF)
    return tmp_path


def _expected_link_points(robot_dir: Path) -> dict:
    """The link points computed independently of the fitter (primitives by dense sampling)."""
    out = {}
    cyl = trimesh.creation.cylinder(radius=0.1, height=0.1, sections=256)
    out["base_link"] = cyl.vertices + [0, 0, 0.05]
    box = _box(
        [0.08, 0.1, 0.2], tf.concatenate_matrices(tf.translation_matrix([0, 0, 0.1]), tf.euler_matrix(0.3, 0, 0))
    )
    sphere = trimesh.creation.icosphere(subdivisions=4, radius=0.06)
    out["link_1"] = np.vstack([box.vertices, sphere.vertices + [0, 0, 0.2]])
    arm = trimesh.load(robot_dir / "pkg" / "meshes" / "arm.stl", force="mesh")
    arm.apply_transform(tf.concatenate_matrices(tf.translation_matrix([0.01, 0, 0]), tf.euler_matrix(0, 1.5707963, 0)))
    out["link_2"] = arm.vertices
    out["link_3"] = trimesh.load(robot_dir / "meshes" / "elbow.obj", force="mesh").vertices
    return out


@pytest.mark.parametrize("max_per_link", [1, 2])
def test_fit_urdf_writes_a_description_whose_capsules_enclose_every_link(robot_dir, max_per_link):
    fit = fit_urdf(robot_dir / "robot.urdf", package_paths={"testbot": robot_dir / "pkg"}, max_per_link=max_per_link)
    assert fit.links.base_link == "base_link" and fit.links.tip_link == "tool0"
    assert fit.links.skipped == ["tool0"]
    out = write_description(fit, robot_dir / "desc" / "testbot.toml")
    model = ssvplan.load_robot(out)
    assert model.capsule_checked.all()
    expected = _expected_link_points(robot_dir)
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = rng.uniform(model.lower, model.upper)
        frames = {name: f for name, f in zip([model.base_link] + model.link_names, model.frames(q))}
        segments, radii = model.capsules(q)
        for link, local in expected.items():
            world = local @ frames[link][:3, :3].T + frames[link][:3, 3]
            indices = [i for i, n in enumerate(model.capsule_names) if n == link or n.startswith(link + "_")]
            assert indices, link
            dist = np.min(
                [np.linalg.norm(world - _closest(world, *segments[i]), axis=1) - radii[i] for i in indices], axis=0
            )
            assert dist.max() <= 1e-9, (link, dist.max())


def _closest(points, a, b):
    d = b - a
    t = np.clip((points - a) @ d / max(float(d @ d), 1e-300), 0.0, 1.0)
    return a + t[:, None] * d


def test_cli_prints_the_table_and_the_check(robot_dir, capsys):
    out = robot_dir / "cli.toml"
    code = cli.main(
        [
            "fit-capsules",
            str(robot_dir / "robot.urdf"),
            "--out",
            str(out),
            "--package-path",
            f"testbot={robot_dir / 'pkg'}",
            "--tip-link",
            "tool0",
        ]
    )
    text = capsys.readouterr().out
    assert code == 0
    assert "vol/hull" in text and "radius mm" in text and "length mm" in text
    assert text.count("points enclosed") == 4
    assert ssvplan.load_robot(out).num_joints == 3


@pytest.mark.parametrize(
    "change, expected",
    [
        (lambda d: (d / "pkg" / "meshes" / "arm.stl").unlink(), "arm.stl' not found"),
        (lambda d: (d / "pkg" / "meshes" / "arm.stl").write_bytes(b"solid x\nfacet nonsense\n" * 3), "arm.stl"),
        (lambda d: (d / "meshes" / "elbow.obj").write_text("v 1 2\nf 1 2 3\n"), "elbow.obj"),
        # trimesh drops a face with a NaN vertex: the link was fitted without it, silently (blind test).
        (lambda d: (d / "meshes" / "elbow.obj").write_text("v 0 0 0\nv nan 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 3 4\n"),
         "elbow.obj: the mesh of .* has NaN or infinite vertices"),
        (lambda d: (d / "pkg" / "meshes" / "arm.stl").write_text(
            "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex inf 0 0\nvertex 0 1 0\nendloop\n"
            "endfacet\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 0 1 0\nvertex 0 0 1\nendloop\n"
            "endfacet\nendsolid x\n"), "arm.stl: the mesh of .* has NaN or infinite vertices"),
        (lambda d: (d / "robot.urdf").write_text(URDF.replace('radius="0.06"', 'radius="-1"')), "sphere.radius"),
        (lambda d: (d / "robot.urdf").write_text(URDF.replace('size="0.08 0.1 0.2"', 'size="0.08 x"')), "box.size"),
        (
            lambda d: (d / "robot.urdf").write_text(URDF.replace('<parent link="link_2"/>', '<parent link="nope"/>')),
            "unknown link 'nope'",
        ),
        (lambda d: (d / "robot.urdf").write_text(URDF[:300]), "malformed URDF"),
        # Two trees: --base-link fitted one, into a description naming a URDF that load_robot refuses.
        (lambda d: (d / "robot.urdf").write_text(URDF.replace("</robot>", '<link name="stray"/></robot>')),
         "2 root links .*: a URDF has one root .* join them with a fixed joint"),
        (
            lambda d: (d / "robot.urdf").write_text(
                URDF.replace("<robot ", '<robot xmlns:xacro="http://www.ros.org/wiki/xacro" ', 1).replace(
                    "</robot>", '<xacro:property name="r" value="0.1"/></robot>'
                )
            ),
            "a xacro file .* expand it to a URDF first",
        ),
    ],
)
def test_bad_input_is_a_value_error_naming_the_file_and_field(robot_dir, change, expected):
    change(robot_dir)
    with pytest.raises(ValueError, match=expected.replace("(", r"\(")) as info:
        fit_urdf(robot_dir / "robot.urdf", package_paths={"testbot": robot_dir / "pkg"})
    assert str(robot_dir) in str(info.value)


def test_dae_meshes_are_read(robot_dir):
    pytest.importorskip("collada")
    urdf = robot_dir / "robot.urdf"
    box = _box([0.05, 0.1, 0.3], tf.translation_matrix([0.2, 0, 0]))
    data = box.export(file_type="dae")
    (robot_dir / "meshes" / "elbow.dae").write_bytes(data if isinstance(data, bytes) else data.encode())
    urdf.write_text(URDF.replace("meshes/elbow.obj", "meshes/elbow.dae"))
    fit = fit_urdf(urdf, package_paths={"testbot": robot_dir / "pkg"})
    link_3 = next(f for f in fit.fits if f.geometry.link == "link_3")
    assert link_3.enclosed and len(link_3.geometry.points) == 8
    assert link_3.capsules[0].excess(box.vertices).max() <= 0.0


def test_links_outside_the_chain_are_reported(robot_dir, capsys):
    fit = fit_urdf(robot_dir / "robot.urdf", tip_link="link_2", package_paths={"testbot": robot_dir / "pkg"})
    assert [f.geometry.link for f in fit.fits] == ["base_link", "link_1", "link_2"]
    assert fit.links.off_chain == ["link_3"]
    from ssvplan.fit_capsules import format_table

    assert "(no capsules): link_3" in format_table(fit)


def test_missing_package_path_and_unknown_links_are_named(robot_dir):
    with pytest.raises(ValueError, match="--package-path testbot=DIR"):
        read_urdf_links(robot_dir / "robot.urdf")
    with pytest.raises(ValueError, match="tip link 'flange' not found"):
        read_urdf_links(robot_dir / "robot.urdf", tip_link="flange", package_paths={"testbot": robot_dir / "pkg"})
    with pytest.raises(ValueError, match="URDF file not found"):
        read_urdf_links(robot_dir / "missing.urdf")


def test_cli_reports_bad_input_without_a_traceback(robot_dir, capsys):
    code = cli.main(["fit-capsules", str(robot_dir / "robot.urdf"), "--out", str(robot_dir / "x.toml")])
    err = capsys.readouterr().err
    assert code != 0
    assert err.startswith("ssvplan: error:") and "package-path" in err and "Traceback" not in err


def test_frames_on_fixed_joints_do_not_hide_the_arms_tip(robot_dir, capsys):
    """ROS-Industrial URDFs hang a `base` frame on base_link by a fixed joint: a second leaf. The tip is
    the leaf below the most movable joints, and the table says so; a tie stays an error."""
    urdf = robot_dir / "robot.urdf"
    frame = (
        '  <link name="base"/>\n'
        '  <joint name="base_link-base" type="fixed"><parent link="base_link"/><child link="base"/></joint>\n'
        "</robot>"
    )
    urdf.write_text(URDF.replace("</robot>", frame))
    fit = fit_urdf(urdf, package_paths={"testbot": robot_dir / "pkg"})
    assert fit.links.tip_link == "tool0" and fit.links.chain_links[-1] == "tool0"
    from ssvplan.fit_capsules import format_table

    assert "tip link 'tool0': the leaf below the most movable joints (3); other leaves: base" in format_table(fit)
    # A second leaf below as many movable joints (a finger beside tool0): no guess.
    finger = (
        '  <link name="finger"/>\n'
        '  <joint name="jf" type="prismatic"><parent link="link_2"/><child link="finger"/>\n'
        '    <axis xyz="1 0 0"/><limit lower="0" upper="0.04" effort="0" velocity="1"/></joint>\n'
        "</robot>"
    )
    urdf.write_text(URDF.replace("</robot>", finger))
    with pytest.raises(ValueError, match=r"2 leaf links below 'base_link' \(finger \(3 movable joints\), tool0 \(3"):
        read_urdf_links(urdf, package_paths={"testbot": robot_dir / "pkg"})
    assert read_urdf_links(urdf, tip_link="tool0", package_paths={"testbot": robot_dir / "pkg"}).tip_note == ""


def test_a_urdf_the_loader_refuses_is_refused_before_anything_is_written(robot_dir, capsys):
    """A joint whose lower limit lies above its upper one: the fit itself works, the description it would
    write does not load. fit-capsules says why, with status 2, and writes nothing."""
    urdf = robot_dir / "robot.urdf"
    urdf.write_text(URDF.replace('lower="-2" upper="2" effort="0" velocity="2"/></joint>\n  <joint name="j3"',
                                 'lower="2" upper="-2" effort="0" velocity="2"/></joint>\n  <joint name="j3"'))
    out = robot_dir / "bad.toml"
    code = cli.main(["fit-capsules", str(urdf), "--out", str(out), "--package-path", f"testbot={robot_dir / 'pkg'}"])
    err = capsys.readouterr().err
    assert code == 2
    assert "does not load" in err and "'j2'" in err and "not written" in err, err
    assert not out.exists() and not list(robot_dir.glob(".bad.toml*"))
