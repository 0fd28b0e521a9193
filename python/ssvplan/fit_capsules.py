"""Capsules fitted to a URDF's link geometry, written as a robot description that ``load_robot`` reads.

For every link of the chain base -> tip, the points of its collision geometry (its visual geometry if it
has no collision element) are gathered in the link frame: mesh vertices (STL, OBJ, DAE through trimesh,
with the element's origin and scale) and URDF primitives. A primitive is replaced by a polytope that
contains it (a box by its corners, a cylinder by circumscribed polygons, a sphere by a circumscribed
icosphere), so enclosing the points encloses the primitive.

The capsule of a link is the enclosing capsule of close to minimal volume: Nelder-Mead over the axis
direction, the axis position and the radius, started from the principal axes of the points; for a
given axis and radius the segment's extent is exact. With ``max_per_link=2`` a link may get two
capsules (an L-shaped link) when that lowers the volume markedly. Every vertex is checked against the
written (rounded) capsules.

Needs the optional extra ``fit``: ``pip install 'ssvplan[fit]'`` (trimesh, scipy, pycollada for DAE).
"""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, List, Mapping, Optional, Sequence, Tuple

import numpy as np

__all__ = [
    "FittedCapsule",
    "LinkFit",
    "LinkGeometry",
    "RobotFit",
    "UrdfLinks",
    "capsule_volume",
    "fit_capsule",
    "fit_link",
    "fit_urdf",
    "format_table",
    "points_to_segment_distance",
    "read_urdf_links",
    "write_description",
]

#: The description loader keeps one of its kMaxCapsules = 16 places for the tool capsule.
MAX_LINK_CAPSULES = 15
#: Two capsules replace one only if their volumes sum to less than this share of the single capsule's.
SPLIT_GAIN = 0.8
#: Written coordinates and radii are rounded to this grid (metres); radii are rounded up after rounding
#: the end points, so the written capsule still encloses every point.
ROUND_M = 1e-5
_CIRCLE_SIDES = 32
#: With two capsules per link, the faces are cut to edges no longer than the link's extent / this; faces
#: that straddle the two capsules are then sampled 8 times finer.
SURFACE_DIVISIONS = 40.0


# ----------------------------------------------------------------------------------------------------
# Geometry


def capsule_volume(radius: float, length: float) -> float:
    """Volume of a capsule (m^3): a cylinder of the segment's length plus a sphere."""
    return math.pi * radius * radius * length + 4.0 / 3.0 * math.pi * radius**3


def points_to_segment_distance(points: np.ndarray, p0: np.ndarray, p1: np.ndarray) -> np.ndarray:
    """Distance (m) of each row of points (n, 3) to the segment p0-p1."""
    d = p1 - p0
    dd = float(d @ d)
    if dd <= 0.0:
        return np.linalg.norm(points - p0, axis=1)
    t = np.clip((points - p0) @ d / dd, 0.0, 1.0)
    return np.linalg.norm(points - (p0 + t[:, None] * d), axis=1)


@dataclass
class FittedCapsule:
    """One capsule in a link frame: segment p0-p1 and radius (metres)."""

    p0: np.ndarray
    p1: np.ndarray
    radius: float

    @property
    def length(self) -> float:
        return float(np.linalg.norm(self.p1 - self.p0))

    @property
    def volume(self) -> float:
        return capsule_volume(self.radius, self.length)

    def excess(self, points: np.ndarray) -> np.ndarray:
        """Distance of each point beyond the capsule's surface (m); <= 0 means enclosed."""
        return points_to_segment_distance(points, self.p0, self.p1) - self.radius


def _perpendicular_basis(d: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    helper = np.array([1.0, 0.0, 0.0]) if abs(d[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = np.cross(d, helper)
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(d, e1)


def _capsule_on_axis(points: np.ndarray, c: np.ndarray, d: np.ndarray, extra_radius: float) -> FittedCapsule:
    """The shortest enclosing capsule whose axis is the line c + t d, with radius max rho + extra_radius."""
    rel = points - c
    s = rel @ d
    rho2 = np.einsum("ij,ij->i", rel, rel) - s * s
    rho2 = np.maximum(rho2, 0.0)
    r = math.sqrt(float(rho2.max())) + max(extra_radius, 0.0)
    h = np.sqrt(np.maximum(r * r - rho2, 0.0))
    hi = float(np.max(s - h))
    lo = float(np.min(s + h))
    if hi < lo:  # a sphere on the axis suffices
        lo = hi = 0.5 * (hi + lo)
    return FittedCapsule(c + lo * d, c + hi * d, r)


def _principal_axes(points: np.ndarray) -> np.ndarray:
    centred = points - points.mean(axis=0)
    _, _, vt = np.linalg.svd(centred, full_matrices=False)
    axes = list(vt)
    while len(axes) < 3:  # fewer points than dimensions
        axes.append(np.cross(axes[-1], [0.0, 0.0, 1.0]) if len(axes) else np.array([1.0, 0.0, 0.0]))
    return np.array(axes[:3])


def fit_capsule(points: np.ndarray, restarts: int = 2, quick: bool = False) -> FittedCapsule:
    """Enclosing capsule of close to minimal volume for points (n, 3), in their frame.

    Starts from each principal axis, optimises axis direction, axis position and radius with
    Nelder-Mead, restarting from the best so far; returns the best capsule found. quick: one short run
    from the major axis (used to rank candidate splits).
    """
    from scipy.optimize import minimize

    points = np.asarray(points, dtype=float)
    if points.ndim != 2 or points.shape[1] != 3 or len(points) == 0:
        raise ValueError(f"fit_capsule: expected an (n, 3) array of points with n > 0, got shape {points.shape}")
    if len(points) == 1:
        return FittedCapsule(points[0].copy(), points[0].copy(), 0.0)
    points = _hull_vertices(points)
    centre = points.mean(axis=0)
    scale = float(np.max(np.linalg.norm(points - centre, axis=1))) or 1.0

    best: Optional[FittedCapsule] = None

    def run(d0: np.ndarray, c0: np.ndarray, w0: float) -> FittedCapsule:
        d0 = d0 / np.linalg.norm(d0)
        e1, e2 = _perpendicular_basis(d0)

        def unpack(x: np.ndarray) -> Tuple[np.ndarray, np.ndarray, float]:
            d = d0 + x[0] * e1 + x[1] * e2
            d /= np.linalg.norm(d)
            return c0 + scale * (x[2] * e1 + x[3] * e2), d, scale * x[4] * x[4]

        def volume(x: np.ndarray) -> float:
            c, d, extra = unpack(x)
            return _capsule_on_axis(points, c, d, extra).volume / scale**3

        x0 = np.array([0.0, 0.0, 0.0, 0.0, math.sqrt(max(w0, 0.0))])
        simplex = np.vstack([x0] + [x0 + step for step in np.diag([0.15, 0.15, 0.1, 0.1, 0.15])])
        result = minimize(
            volume,
            x0,
            method="Nelder-Mead",
            options={"initial_simplex": simplex, "xatol": 1e-6, "fatol": 1e-9, "maxfev": 300 if quick else 2000},
        )
        c, d, extra = unpack(result.x)
        return _capsule_on_axis(points, c, d, extra)

    directions = list(_principal_axes(points))[: 1 if quick else 3]
    for d in directions:
        for w0 in (0.0,) if quick else (0.0, 0.3):
            candidate = run(d, centre, w0)
            if best is None or candidate.volume < best.volume:
                best = candidate
    assert best is not None
    for _ in range(0 if quick else restarts):
        axis = best.p1 - best.p0
        d = axis / np.linalg.norm(axis) if np.linalg.norm(axis) > 1e-12 else directions[0]
        candidate = run(d, 0.5 * (best.p0 + best.p1), 0.0)
        if candidate.volume < best.volume - 1e-15:
            best = candidate
        else:
            break
    return best


def _hull_vertices(points: np.ndarray) -> np.ndarray:
    """The convex hull's vertices (a capsule is convex: enclosing them encloses all points)."""
    if len(points) < 5:
        return points
    try:
        from scipy.spatial import ConvexHull

        return points[ConvexHull(points).vertices]
    except Exception:  # flat or degenerate point sets: keep them all
        return np.unique(points, axis=0)


def hull_volume(points: np.ndarray) -> float:
    """Volume of the points' convex hull (m^3), 0 for flat sets."""
    try:
        from scipy.spatial import ConvexHull

        return float(ConvexHull(points).volume)
    except Exception:
        return 0.0


def _round_capsule(capsule: FittedCapsule, points: np.ndarray) -> FittedCapsule:
    """Rounds the end points to ROUND_M and the radius up, so that the capsule still encloses points."""
    p0 = np.round(capsule.p0 / ROUND_M) * ROUND_M
    p1 = np.round(capsule.p1 / ROUND_M) * ROUND_M
    needed = float(points_to_segment_distance(points, p0, p1).max()) if len(points) else 0.0
    radius = math.ceil(max(needed, capsule.radius) / ROUND_M - 1e-9) * ROUND_M
    if radius < needed:  # floating-point corner case of the ceiling
        radius += ROUND_M
    return FittedCapsule(p0 + 0.0, p1 + 0.0, radius)


def _densify(vertices: np.ndarray, faces: Optional[np.ndarray], max_edge: float) -> np.ndarray:
    """Vertices plus points on the faces, no farther apart than max_edge (for the two-capsule split)."""
    if faces is None or len(faces) == 0 or max_edge <= 0.0:
        return vertices
    import trimesh

    try:
        dense, _ = trimesh.remesh.subdivide_to_size(vertices, faces, max_edge=max_edge, max_iter=16)
    except Exception:
        return vertices
    return np.vstack([vertices, dense])


def _fit_two(points: np.ndarray) -> Tuple[FittedCapsule, FittedCapsule]:
    """Two capsules whose union encloses points: the best of many plane splits, then reassignment."""
    axes: List[np.ndarray] = []
    for axis in list(_principal_axes(points)) + list(np.eye(3)):
        if all(abs(float(axis @ other)) < 0.98 for other in axes):
            axes.append(axis)
    best: Optional[Tuple[float, FittedCapsule, FittedCapsule]] = None
    for axis in axes:
        proj = points @ axis
        lo, hi = float(proj.min()), float(proj.max())
        for q in np.linspace(0.1, 0.9, 9):
            cut = lo + q * (hi - lo)
            left, right = points[proj <= cut], points[proj > cut]
            if len(left) < 2 or len(right) < 2:
                continue
            a, b = fit_capsule(left, quick=True), fit_capsule(right, quick=True)
            total = a.volume + b.volume
            if best is None or total < best[0]:
                best = (total, a, b)
    if best is None:
        c = fit_capsule(points)
        return c, FittedCapsule(c.p0.copy(), c.p0.copy(), 0.0)
    _, a, b = best
    # Reassign every point to the capsule it sticks out of least, refit, while the total shrinks.
    for _ in range(4):
        in_a = a.excess(points) - b.excess(points) <= 0.0
        if in_a.sum() < 2 or (~in_a).sum() < 2:
            break
        a2, b2 = fit_capsule(points[in_a]), fit_capsule(points[~in_a])
        if a2.volume + b2.volume >= a.volume + b.volume - 1e-15:
            break
        a, b = a2, b2
    return a, b


# ----------------------------------------------------------------------------------------------------
# URDF


@dataclass
class LinkGeometry:
    """The points of one link's geometry in its frame, and where they come from."""

    link: str
    points: np.ndarray  # (n, 3): mesh vertices and the primitives' enclosing polytope vertices
    parts: List[Tuple[np.ndarray, Optional[np.ndarray]]] = field(default_factory=list)  # (vertices, faces)
    sources: List[str] = field(default_factory=list)  # e.g. "collision[0] mesh meshes/link_2.stl"
    hull_volume: float = 0.0

    def fine_parts(self, divisions: float) -> List[Tuple[np.ndarray, np.ndarray]]:
        """The mesh parts subdivided so that no edge is longer than the link's extent / divisions."""
        import trimesh

        extent = float(np.ptp(self.points, axis=0).max()) if len(self.points) > 1 else 0.0
        out = []
        for v, f in self.parts:
            if f is None or len(f) == 0 or extent <= 0.0:
                continue
            try:
                out.append(trimesh.remesh.subdivide_to_size(v, f, max_edge=extent / divisions, max_iter=16))
            except Exception:
                out.append((v, f))
        return out

    def surface_points(self, divisions: float) -> np.ndarray:
        """points plus points on the mesh faces, no farther apart than the link's extent / divisions."""
        extent = float(np.ptp(self.points, axis=0).max()) if len(self.points) > 1 else 0.0
        dense = [_densify(v, f, extent / divisions) if f is not None else v for v, f in self.parts]
        return np.vstack([self.points] + dense)


@dataclass
class UrdfLinks:
    """The chain of a URDF and the geometry of its links."""

    urdf: Path
    robot_name: str
    base_link: str
    tip_link: str
    chain_links: List[str]
    geometry: Dict[str, LinkGeometry]
    skipped: List[str]  # links of the chain without geometry
    off_chain: List[str] = field(default_factory=list)  # links with geometry outside the chain (ignored)
    tip_note: str = ""  # how the tip link was chosen among several leaves (empty: given, or the only leaf)


def _floats(text: Optional[str], count: int, where: str, default: Sequence[float]) -> np.ndarray:
    if text is None:
        return np.array(default, dtype=float)
    try:
        values = [float(v) for v in text.split()]
    except ValueError:
        raise ValueError(f"{where}: expected {count} numbers, got {text!r}") from None
    if len(values) != count or not all(math.isfinite(v) for v in values):
        raise ValueError(f"{where}: expected {count} finite numbers, got {text!r}")
    return np.array(values)


def _rpy_matrix(rpy: np.ndarray) -> np.ndarray:
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def _origin(element: ET.Element, where: str) -> np.ndarray:
    pose = np.eye(4)
    origin = element.find("origin")
    if origin is not None:
        pose[:3, 3] = _floats(origin.get("xyz"), 3, where + ".origin.xyz", (0, 0, 0))
        pose[:3, :3] = _rpy_matrix(_floats(origin.get("rpy"), 3, where + ".origin.rpy", (0, 0, 0)))
    return pose


def _positive(element: ET.Element, attribute: str, where: str) -> float:
    text = element.get(attribute)
    if text is None:
        raise ValueError(f"{where}: missing attribute '{attribute}'")
    value = float(_floats(text, 1, f"{where}.{attribute}", (0,))[0])
    if not value > 0.0:
        raise ValueError(f"{where}.{attribute}: must be > 0, got {text!r}")
    return value


def _cylinder_points(radius: float, length: float) -> np.ndarray:
    angles = np.arange(_CIRCLE_SIDES) * 2.0 * math.pi / _CIRCLE_SIDES
    r = radius / math.cos(math.pi / _CIRCLE_SIDES)  # circumscribed polygon: it contains the circle
    ring = np.stack([r * np.cos(angles), r * np.sin(angles)], axis=1)
    return np.vstack([np.column_stack([ring, np.full(len(ring), z)]) for z in (-length / 2, length / 2)])


def _sphere_points(radius: float) -> np.ndarray:
    import trimesh

    ico = trimesh.creation.icosphere(subdivisions=2, radius=1.0)
    inradius = float(np.min(np.einsum("ij,ij->i", ico.face_normals, ico.vertices[ico.faces[:, 0]])))
    return ico.vertices * (radius / inradius)


def _resolve_mesh(filename: str, urdf: Path, package_paths: Mapping[str, Path], where: str) -> Path:
    if filename.startswith("package://"):
        package, _, rest = filename[len("package://") :].partition("/")
        if package not in package_paths:
            known = ", ".join(sorted(package_paths)) or "none given"
            raise ValueError(
                f"{where}.filename: '{filename}' needs --package-path {package}=DIR (package paths: {known})"
            )
        path = Path(package_paths[package]) / rest
    elif filename.startswith("file://"):
        path = Path(filename[len("file://") :])
    else:
        path = Path(filename)
        if not path.is_absolute():
            path = urdf.parent / path
    if not path.is_file():
        raise ValueError(f"{where}.filename: mesh file '{path}' not found")
    return path


def _load_mesh(path: Path, where: str) -> Tuple[np.ndarray, Optional[np.ndarray]]:
    import warnings

    import trimesh

    try:
        with warnings.catch_warnings():  # numpy warns on the garbage numbers of a broken file
            warnings.simplefilter("ignore")
            loaded = trimesh.load(str(path), force="mesh")
            vertices = np.asarray(getattr(loaded, "vertices", np.zeros((0, 3))), dtype=float).reshape(-1, 3)
            # trimesh drops the faces of a NaN or infinite vertex when it processes a mesh: read the file as
            # written too, so that such a vertex is an error and not a silently smaller link.
            raw = trimesh.load(str(path), force="mesh", process=False)
            finite = bool(np.isfinite(np.asarray(getattr(raw, "vertices", np.zeros((0, 3))), dtype=float)).all())
            faces = np.asarray(getattr(loaded, "faces", np.zeros((0, 3))), dtype=np.int64).reshape(-1, 3)
    except BaseException as error:  # trimesh raises many types (and numpy errors) on bad files
        if isinstance(error, (KeyboardInterrupt, SystemExit)):
            raise
        hint = ""
        if path.suffix.lower() == ".dae":
            try:
                import collada  # noqa: F401
            except ImportError:
                hint = " (trimesh reads DAE with pycollada: pip install pycollada)"
        raise ValueError(f"{path}: cannot read the mesh of {where}: {type(error).__name__}: {error}{hint}") from None
    if len(vertices) == 0:
        raise ValueError(f"{path}: the mesh of {where} has no vertices (unreadable or empty file)")
    if not finite or not np.isfinite(vertices).all():
        raise ValueError(f"{path}: the mesh of {where} has NaN or infinite vertices")
    if len(faces) and (faces.min() < 0 or faces.max() >= len(vertices)):
        faces = None
    return vertices, faces


def _link_geometry(link: ET.Element, urdf: Path, package_paths: Mapping[str, Path]) -> Optional[LinkGeometry]:
    name = link.get("name", "")
    elements = link.findall("collision")
    kind = "collision"
    if not elements:
        elements, kind = link.findall("visual"), "visual"
    if not elements:
        return None
    points: List[np.ndarray] = []
    parts: List[Tuple[np.ndarray, Optional[np.ndarray]]] = []
    sources: List[str] = []
    for i, element in enumerate(elements):
        where = f"{urdf}: link '{name}' {kind}[{i}]"
        pose = _origin(element, where)
        geometry = element.find("geometry")
        if geometry is None or len(geometry) == 0:
            raise ValueError(f"{where}: missing <geometry>")
        shape = geometry[0]
        gwhere = f"{where}.geometry.{shape.tag}"
        faces = None
        if shape.tag == "box":
            size = _floats(shape.get("size"), 3, gwhere + ".size", (0, 0, 0))
            if not (size > 0).all():
                raise ValueError(f"{gwhere}.size: every side must be > 0, got {shape.get('size')!r}")
            local = np.array([[sx, sy, sz] for sx in (-0.5, 0.5) for sy in (-0.5, 0.5) for sz in (-0.5, 0.5)]) * size
            sources.append(f"{kind}[{i}] box {' '.join(f'{v:g}' for v in size)}")
        elif shape.tag == "cylinder":
            radius, length = _positive(shape, "radius", gwhere), _positive(shape, "length", gwhere)
            local = _cylinder_points(radius, length)
            sources.append(f"{kind}[{i}] cylinder r={radius:g} l={length:g}")
        elif shape.tag == "sphere":
            radius = _positive(shape, "radius", gwhere)
            local = _sphere_points(radius)
            sources.append(f"{kind}[{i}] sphere r={radius:g}")
        elif shape.tag == "mesh":
            filename = shape.get("filename")
            if not filename:
                raise ValueError(f"{gwhere}: missing attribute 'filename'")
            path = _resolve_mesh(filename, urdf, package_paths, gwhere)
            scale = _floats(shape.get("scale"), 3, gwhere + ".scale", (1, 1, 1))
            local, faces = _load_mesh(path, f"link '{name}' {kind}[{i}]")
            local = local * scale
            sources.append(f"{kind}[{i}] mesh {filename}")
        else:
            raise ValueError(f"{gwhere}: unknown geometry (expected box, cylinder, sphere or mesh)")
        world = local @ pose[:3, :3].T + pose[:3, 3]
        points.append(world)
        parts.append((world, faces))
    all_points = np.vstack(points)
    return LinkGeometry(name, all_points, parts, sources, hull_volume(all_points))


def read_urdf_links(
    urdf: "os.PathLike[str] | str",
    base_link: Optional[str] = None,
    tip_link: Optional[str] = None,
    package_paths: Optional[Mapping[str, "os.PathLike[str] | str"]] = None,
) -> UrdfLinks:
    """Reads the chain base_link -> tip_link of a URDF file and the geometry of its links.

    base_link defaults to the root link, tip_link to the leaf below the most movable joints (the only
    leaf, or, beside frames hung on fixed joints such as ROS-Industrial's `base`, the arm's tip); a tie
    is an error. Raises ValueError naming the file and the field at fault.
    """
    urdf = Path(os.fspath(urdf))
    paths = {name: Path(os.fspath(p)) for name, p in (package_paths or {}).items()}
    if not urdf.is_file():
        raise ValueError(f"{urdf}: URDF file not found")
    try:
        root = ET.parse(str(urdf)).getroot()
    except ET.ParseError as error:
        raise ValueError(f"{urdf}: malformed URDF: {error}") from None
    except (OSError, UnicodeDecodeError, ValueError) as error:
        raise ValueError(f"{urdf}: cannot read the URDF: {error}") from None
    if any(element.tag.startswith("{http://www.ros.org/wiki/xacro}") or element.tag.startswith("{http://wiki.ros.org/xacro}")
           for element in root.iter()):
        raise ValueError(
            f"{urdf}: a xacro file (it has xacro: elements): expand it to a URDF first, e.g. "
            f"'xacro {urdf.name} -o {urdf.stem}.urdf' in a ROS environment"
        )
    if root.tag != "robot":
        raise ValueError(f"{urdf}: root element is <{root.tag}>, expected <robot>")
    links = {}
    for element in root.findall("link"):
        name = element.get("name")
        if not name:
            raise ValueError(f"{urdf}: a <link> has no name")
        if name in links:
            raise ValueError(f"{urdf}: link '{name}' defined twice")
        links[name] = element
    if not links:
        raise ValueError(f"{urdf}: no <link> elements")
    parent_of: Dict[str, str] = {}
    children: Dict[str, List[str]] = {name: [] for name in links}
    joint_type: Dict[str, str] = {}  # type of the joint above each child link
    for joint in root.findall("joint"):
        jname = joint.get("name", "?")
        parent, child = joint.find("parent"), joint.find("child")
        if parent is None or child is None or not parent.get("link") or not child.get("link"):
            raise ValueError(f"{urdf}: joint '{jname}': missing <parent link=...> or <child link=...>")
        p, c = parent.get("link"), child.get("link")
        for role, link in (("parent", p), ("child", c)):
            if link not in links:
                raise ValueError(f"{urdf}: joint '{jname}'.{role}: unknown link '{link}'")
        if c in parent_of:
            raise ValueError(f"{urdf}: joint '{jname}'.child: link '{c}' has two parent joints")
        parent_of[c] = p
        joint_type[c] = joint.get("type", "")
        children[p].append(c)
    roots = [name for name in links if name not in parent_of]
    if len(roots) > 1:
        # --base-link would fit one tree, but the description would name a URDF that load_robot refuses.
        raise ValueError(f"{urdf}: {len(roots)} root links ({', '.join(roots)}): a URDF has one root (urdfdom, which "
                         "load_robot reads it with, refuses more); join them with a fixed joint")
    if base_link is None:
        if len(roots) != 1:
            raise ValueError(f"{urdf}: {len(roots)} root links ({', '.join(roots)}): give --base-link")
        base_link = roots[0]
    elif base_link not in links:
        raise ValueError(f"{urdf}: base link '{base_link}' not found (links: {', '.join(links)})")
    tip_note = ""
    if tip_link is None:
        # Each leaf with the number of movable joints above it: frames hung on fixed joints (ROS-Industrial's
        # `base` beside `base_link`, a camera or a flange frame) are leaves too, below fewer movable joints.
        leaves: List[Tuple[str, int]] = []
        stack = [(base_link, 0)]
        while stack:
            link, movable = stack.pop()
            if children[link]:
                stack.extend((c, movable + (joint_type[c] != "fixed")) for c in children[link])
            else:
                leaves.append((link, movable))
        most = max(movable for _, movable in leaves)
        deepest = [link for link, movable in leaves if movable == most]
        if len(deepest) != 1:
            names = ", ".join(f"{link} ({movable} movable joints)" for link, movable in sorted(leaves))
            raise ValueError(f"{urdf}: {len(leaves)} leaf links below '{base_link}' ({names}): give --tip-link")
        tip_link = deepest[0]
        if len(leaves) > 1:
            others = ", ".join(sorted(link for link, _ in leaves if link != tip_link))
            tip_note = (
                f"tip link '{tip_link}': the leaf below the most movable joints ({most}); "
                f"other leaves: {others} (--tip-link picks another)"
            )
    elif tip_link not in links:
        raise ValueError(f"{urdf}: tip link '{tip_link}' not found (links: {', '.join(links)})")
    chain = [tip_link]
    seen = {tip_link}
    while chain[-1] != base_link:
        parent = parent_of.get(chain[-1])
        if parent is None:
            raise ValueError(f"{urdf}: tip link '{tip_link}' is not below base link '{base_link}'")
        if parent in seen:
            raise ValueError(f"{urdf}: link '{parent}' is part of a loop")
        seen.add(parent)
        chain.append(parent)
    chain.reverse()
    geometry: Dict[str, LinkGeometry] = {}
    skipped: List[str] = []
    for name in chain:
        found = _link_geometry(links[name], urdf, paths)
        if found is None:
            skipped.append(name)
        else:
            geometry[name] = found
    off_chain = [
        name
        for name, element in links.items()
        if name not in seen and (element.find("collision") is not None or element.find("visual") is not None)
    ]
    return UrdfLinks(
        urdf, root.get("name", urdf.stem), base_link, tip_link, chain, geometry, skipped, off_chain, tip_note
    )


# ----------------------------------------------------------------------------------------------------
# Fitting a robot


@dataclass
class LinkFit:
    """The capsules of one link and the enclosure check of the written (rounded) values."""

    geometry: LinkGeometry
    capsules: List[FittedCapsule]
    single_volume: float  # volume of the best single capsule, for the two-capsule decision
    max_excess_m: float  # largest distance of a checked point beyond the union; <= 0: all enclosed
    checked_points: int

    @property
    def volume(self) -> float:
        return sum(c.volume for c in self.capsules)

    @property
    def enclosed(self) -> bool:
        return self.max_excess_m <= 1e-12


@dataclass
class RobotFit:
    links: UrdfLinks
    fits: List[LinkFit]

    @property
    def all_enclosed(self) -> bool:
        return all(f.enclosed for f in self.fits)


def _straddling_samples(
    parts: List[Tuple[np.ndarray, np.ndarray]], pair: List[FittedCapsule], steps: int = 8
) -> np.ndarray:
    """Barycentric grid points of the faces whose corners do not all lie in one capsule of pair."""
    grid = np.array([(i, j, steps - i - j) for i in range(steps + 1) for j in range(steps + 1 - i)]) / steps
    out = [np.zeros((0, 3))]
    for v, f in parts:
        inside = [c.excess(v) <= 0.0 for c in pair]
        covered = np.zeros(len(f), dtype=bool)
        for mask in inside:
            covered |= mask[f].all(axis=1)
        bad = f[~covered]
        if len(bad):
            tri = v[bad]  # (k, 3 corners, 3)
            out.append(np.einsum("gc,kcx->kgx", grid, tri).reshape(-1, 3))
    return np.vstack(out)


def fit_link(geometry: LinkGeometry, max_per_link: int = 1) -> LinkFit:
    """Fits one or (max_per_link = 2) two capsules to a link's points and checks the rounded result."""
    if max_per_link not in (1, 2):
        raise ValueError(f"max_per_link: expected 1 or 2, got {max_per_link}")
    single = _round_capsule(fit_capsule(geometry.points), geometry.points)
    capsules = [single]
    check = geometry.points
    if max_per_link == 2 and len(geometry.points) >= 4:
        # Two capsules are not convex together: fit to points on the faces too, then grow them to enclose
        # a finer sampling of the faces (the vertices alone would leave faces between them uncovered).
        a, b = _fit_two(geometry.surface_points(25.0))
        fine_parts = geometry.fine_parts(SURFACE_DIVISIONS)
        fine = np.vstack([geometry.points] + [v for v, _ in fine_parts])
        pair = [a, b]
        for _ in range(3):
            # A face whose corners all lie in one capsule lies in it (a capsule is convex); the faces split
            # between the two are sampled densely, and the capsules grow to enclose every sample.
            fine = np.vstack([fine, _straddling_samples(fine_parts, pair)])
            in_a = pair[0].excess(fine) - pair[1].excess(fine) <= 0.0
            pair = [_round_capsule(pair[0], fine[in_a]), _round_capsule(pair[1], fine[~in_a])]
        if sum(c.volume for c in pair) < SPLIT_GAIN * single.volume:
            capsules, check = pair, fine
    excess = np.min(np.stack([c.excess(check) for c in capsules]), axis=0)
    return LinkFit(geometry, capsules, single.volume, float(excess.max()), len(check))


def fit_urdf(
    urdf: "os.PathLike[str] | str",
    base_link: Optional[str] = None,
    tip_link: Optional[str] = None,
    package_paths: Optional[Mapping[str, "os.PathLike[str] | str"]] = None,
    max_per_link: int = 1,
) -> RobotFit:
    """Reads a URDF and fits the capsules of every link of its chain that has geometry."""
    links = read_urdf_links(urdf, base_link, tip_link, package_paths)
    if not links.geometry:
        raise ValueError(
            f"{links.urdf}: no link of the chain '{links.base_link}' -> '{links.tip_link}' has "
            "collision or visual geometry"
        )
    fits = [fit_link(links.geometry[name], max_per_link) for name in links.chain_links if name in links.geometry]
    count = sum(len(f.capsules) for f in fits)
    if count > MAX_LINK_CAPSULES:
        raise ValueError(
            f"{links.urdf}: {count} capsules, more than the loader's {MAX_LINK_CAPSULES} (use --max-per-link 1)"
        )
    return RobotFit(links, fits)


def capsule_names(fit: RobotFit) -> List[List[str]]:
    names = []
    for f in fit.fits:
        base = f.geometry.link
        names.append([base] if len(f.capsules) == 1 else [f"{base}_{k}" for k in "ab"[: len(f.capsules)]])
    return names


def format_table(fit: RobotFit) -> str:
    """Per capsule: volume / convex-hull volume of its link, radius, length, and the enclosure check."""
    lines = [f"{'capsule':<18} {'link':<14} {'vol/hull':>8} {'radius mm':>9} {'length mm':>9}  check", "-" * 78]
    for f, names in zip(fit.fits, capsule_names(fit)):
        hull = f.geometry.hull_volume
        ratio = f"{f.volume / hull:8.2f}" if hull > 0 else "     n/a"
        verdict = (
            f"all {f.checked_points} points enclosed (max {1000 * f.max_excess_m:+.3f} mm)"
            if f.enclosed
            else f"NOT ENCLOSED: a point {1000 * f.max_excess_m:.3f} mm outside"
        )
        for k, (name, c) in enumerate(zip(names, f.capsules)):
            lines.append(
                f"{name:<18} {f.geometry.link:<14} {ratio if k == 0 else '':>8} {1000 * c.radius:9.1f} "
                f"{1000 * c.length:9.1f}  {verdict if k == 0 else ''}"
            )
    if fit.links.tip_note:
        lines.append(fit.links.tip_note)
    lines.append(f"skipped (no geometry): {', '.join(fit.links.skipped) or '-'}")
    if fit.links.off_chain:
        lines.append(
            f"not in the chain '{fit.links.base_link}' -> '{fit.links.tip_link}' (no capsules): "
            f"{', '.join(fit.links.off_chain)}"
        )
    return "\n".join(lines)


def _vec(v: np.ndarray) -> str:
    return "[" + ", ".join(f"{x + 0.0:.5f}" for x in v) + "]"


def write_description(
    fit: RobotFit,
    out: "os.PathLike[str] | str",
    name: Optional[str] = None,
    header: Sequence[str] = (),
    link_notes: Optional[Mapping[str, str]] = None,
) -> Path:
    """Writes a robot description TOML (the format of ``load_robot``) next to nothing else.

    The URDF path is written relative to the TOML's directory. header: extra comment lines at the top;
    link_notes: a comment per link name (e.g. where its sizes come from).
    """
    out = Path(os.fspath(out))
    if not fit.all_enclosed:
        bad = [f.geometry.link for f in fit.fits if not f.enclosed]
        raise ValueError(f"{out}: capsules of {', '.join(bad)} do not enclose their points; not written")
    out.parent.mkdir(parents=True, exist_ok=True)
    urdf_rel = os.path.relpath(fit.links.urdf.resolve(), out.parent.resolve())
    robot_name = name or fit.links.robot_name
    lines = [
        f"# ssvplan robot description: {robot_name}.",
        f"# Capsules written by `ssvplan fit-capsules` from {Path(urdf_rel).name}: each is the enclosing capsule",
        "# of close to minimal volume of its link's geometry, checked against every vertex.",
        "# SI units: metres; capsule end points are in the frame of their link.",
    ]
    lines += [f"# {h}" if h else "#" for h in header]
    lines += [
        "",
        "[robot]",
        f'name = "{robot_name}"',
        f'urdf = "{Path(urdf_rel).as_posix()}"   # relative to this file',
        f'base_link = "{fit.links.base_link}"',
        f'tip_link = "{fit.links.tip_link}"',
    ]
    notes = dict(link_notes or {})
    for f, names in zip(fit.fits, capsule_names(fit)):
        hull = f.geometry.hull_volume
        lines.append("")
        lines.append(f"# {f.geometry.link}: fitted to {'; '.join(f.geometry.sources)}.")
        if f.geometry.link in notes:
            for note_line in notes[f.geometry.link].splitlines():
                lines.append(f"# {note_line}")
        ratio = f"{f.volume / hull:.2f}" if hull > 0 else "n/a"
        lines.append(
            f"# volume / convex hull {ratio}; all {f.checked_points} points enclosed "
            f"(max {1000 * f.max_excess_m:+.3f} mm)."
        )
        for cname, c in zip(names, f.capsules):
            lines += [
                "[[capsules]]",
                f'name = "{cname}"',
                f'link = "{f.geometry.link}"',
                f"p0 = {_vec(c.p0)}",
                f"p1 = {_vec(c.p1)}",
                f"radius = {c.radius:.5f}",
            ]
    # What load_robot refuses (a joint without limits, a zero axis, lower > upper...) is refused here,
    # before anything is written: the file is loaded under a temporary name first, beside `out` so that
    # the relative URDF path resolves. This file also runs on its own, without the compiled part
    # (scripts/make_robot_library.py): then there is nothing to load it with.
    try:
        from ssvplan import load_robot
    except ImportError:
        out.write_text("\n".join(lines) + "\n")
        return out
    trial = out.with_name(f".{out.name}.{os.getpid()}.tmp.toml")
    trial.write_text("\n".join(lines) + "\n")
    try:
        load_robot(str(trial))
    except (ValueError, RuntimeError, OSError) as error:
        trial.unlink(missing_ok=True)
        raise ValueError(f"{fit.links.urdf}: the robot of the fitted description does not load "
                         f"({str(error).replace(str(trial), str(out))}); {out} not written") from None
    os.replace(trial, out)
    return out
