"""replay.html: a self-contained 3-D replay of a run, rebuilt from ``trajectory.npz`` alone.

The page draws every robot's capsules (a cylinder and two spheres each, one colour per robot), the TCP
traces, obstacles (``obstacles_json`` in the npz, when present) and the closest capsule pair as a bar
coloured by its clearance, with play/pause, a time slider, a speed choice and the clearance curve with a
cursor. The 3-D view is MeshCat's viewer (three.js), whose JavaScript bundle is inlined together with
the data, so the file works offline from disk: open it in any browser (``file://``).

The npz keys read here (written by :func:`ssvplan.scenario.write_log`):

- ``t`` (K,) s, ``robot_names`` (R,), ``tcp`` (R, K, 3) m, ``min_clearance`` (K,) m;
- per robot: ``capsules_<name>`` float32 (K, C, 7) = [p0 xyz, p1 xyz, radius] (m, world frame) and
  ``capsule_names_<name>`` (C,);
- per robot pair: ``clearance_<A>_<B>`` (K, na, nb) m with ``..._capsules_a`` / ``..._capsules_b``;
- optional ``obstacles_json``: a JSON list of ``{name, type, ...}`` with type ``plane`` (``point_m``,
  ``normal``), ``sphere`` (``center_m``, ``radius_m``), ``capsule`` (``p0_m``, ``p1_m``, ``radius_m``) or
  ``box`` (``center_m``, ``size_m``, ``rpy_deg``: R = Rz(yaw) Ry(pitch) Rx(roll)).

Runs longer than ``max_frames`` logged cycles are subsampled uniformly for the 3-D frames (the cycle of
the smallest clearance is always kept); the clearance curve keeps up to ``max_curve_points`` points
(minimum per bin, so that no dip is lost).
"""

from __future__ import annotations

import base64
import importlib.util
import json
import math
import zipfile
from pathlib import Path
from typing import Any, Dict, List, Optional, Tuple, Union

import numpy as np

__all__ = ["ROBOT_COLOURS", "ReplayError", "meshcat_bundle_path", "replay_available", "replay_data",
           "write_replay", "write_replay_from_npz"]

# matplotlib's tab10 as in plots.py, with cyan instead of grey (grey would vanish against the background).
ROBOT_COLOURS = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#17becf"]
DEFAULT_MAX_FRAMES = 2000
DEFAULT_MAX_CURVE_POINTS = 4000
OBSTACLE_TYPES = ("plane", "sphere", "capsule", "box")


class ReplayError(ValueError):
    """A trajectory.npz (or obstacle list) the replay cannot use; the message names the key at fault."""


def meshcat_bundle_path() -> Path:
    """The viewer's JavaScript bundle (``meshcat/viewer/dist/main.min.js`` of the meshcat package).

    Found without importing meshcat, whose import pulls in zmq and IPython that the replay does not need.
    """
    spec = importlib.util.find_spec("meshcat")
    if spec is None or not spec.submodule_search_locations:
        raise RuntimeError("replay.html needs the meshcat package: pip install 'ssvplan[replay]'")
    path = Path(list(spec.submodule_search_locations)[0]) / "viewer" / "dist" / "main.min.js"
    if not path.is_file():
        raise RuntimeError(f"replay.html: the meshcat package has no viewer bundle at {path}")
    return path


def replay_available() -> bool:
    """Whether the meshcat package (the viewer's bundle) is installed."""
    try:
        meshcat_bundle_path()
    except RuntimeError:
        return False
    return True


def _b64(array: np.ndarray) -> str:
    return base64.b64encode(np.ascontiguousarray(array, dtype="<f4").tobytes()).decode("ascii")


def _frame_indices(K: int, max_frames: int, keep: int) -> np.ndarray:
    if K <= max_frames:
        return np.arange(K)
    pick = np.unique(np.linspace(0, K - 1, max_frames).round().astype(int))
    if keep not in pick:
        pick[np.argmin(np.abs(pick - keep))] = keep
        pick = np.unique(pick)
    return pick


def _curve(t: np.ndarray, values: np.ndarray, max_points: int) -> Tuple[np.ndarray, np.ndarray]:
    """At most max_points (t, value) pairs; each bin keeps its minimum so that dips survive."""
    K = len(t)
    if K <= max_points:
        return t, values
    edges = np.linspace(0, K, max_points + 1).astype(int)
    bins = [(lo, hi) for lo, hi in zip(edges[:-1], edges[1:]) if hi > lo]
    idx = np.array([lo + int(np.nanargmin(values[lo:hi])) for lo, hi in bins])
    return t[idx], values[idx]


def _closest_points(p0: np.ndarray, p1: np.ndarray, q0: np.ndarray,
                    q1: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    """Closest points of segments [p0, p1] and [q0, q1] (the closed form of Ericson, section 5.1.9)."""
    d1, d2, r = p1 - p0, q1 - q0, p0 - q0
    a, e, f = float(d1 @ d1), float(d2 @ d2), float(d2 @ r)
    eps = 1e-18
    if a <= eps and e <= eps:
        return p0.copy(), q0.copy()
    if a <= eps:
        s, t = 0.0, min(max(f / e, 0.0), 1.0)
    else:
        c = float(d1 @ r)
        if e <= eps:
            s, t = min(max(-c / a, 0.0), 1.0), 0.0
        else:
            b = float(d1 @ d2)
            denom = a * e - b * b
            s = min(max((b * f - c * e) / denom, 0.0), 1.0) if denom > eps else 0.0
            t = (b * s + f) / e
            if t < 0.0:
                s, t = min(max(-c / a, 0.0), 1.0), 0.0
            elif t > 1.0:
                s, t = min(max((b - c) / a, 0.0), 1.0), 1.0
    return p0 + s * d1, q0 + t * d2


def _check_obstacles(obstacles: Any) -> List[Dict[str, Any]]:
    if not isinstance(obstacles, list):
        raise ReplayError(f"obstacles_json: expected a JSON list, got {type(obstacles).__name__}")
    required = {"plane": ("point_m", "normal"), "sphere": ("center_m", "radius_m"),
                "capsule": ("p0_m", "p1_m", "radius_m"), "box": ("center_m", "size_m", "rpy_deg")}
    out = []
    for i, ob in enumerate(obstacles):
        where = f"obstacles_json[{i}]"
        if not isinstance(ob, dict):
            raise ReplayError(f"{where}: expected an object, got {ob!r}")
        kind = ob.get("type")
        if kind not in required:
            raise ReplayError(f"{where}.type: expected one of {', '.join(OBSTACLE_TYPES)}, got {kind!r}")
        clean: Dict[str, Any] = {"name": str(ob.get("name", f"obstacle{i}")), "type": kind}
        for key in required[kind]:
            if key not in ob:
                raise ReplayError(f"{where} ({kind}): missing field '{key}'")
            value = np.asarray(ob[key], dtype=float)
            expected_shape: Tuple[int, ...] = () if key == "radius_m" else (3,)
            if value.shape != expected_shape or not np.all(np.isfinite(value)):
                expected = "3 numbers" if expected_shape else "a number"
                raise ReplayError(f"{where}.{key}: expected {expected}, got {ob[key]!r}")
            clean[key] = value.tolist()
        if kind == "plane" and np.linalg.norm(clean["normal"]) == 0.0:
            raise ReplayError(f"{where}.normal: must not be zero")
        out.append(clean)
    return out


def _text(value: Any) -> str:
    array = np.asarray(value)
    return str(array.item() if array.shape == () else array.tolist())


def replay_data(log: Any, title: str = "", max_frames: int = DEFAULT_MAX_FRAMES,
                max_curve_points: int = DEFAULT_MAX_CURVE_POINTS) -> Dict[str, Any]:
    """The page's data (a JSON-able dict) from a trajectory.npz mapping (``np.load`` result or dict)."""
    keys = set(log.keys()) if hasattr(log, "keys") else set(log.files)

    def need(key: str) -> np.ndarray:
        if key not in keys:
            raise ReplayError(f"trajectory.npz: missing key '{key}' (a log from before the replay: "
                              "run `ssvplan run` again)")
        return np.asarray(log[key])

    t = need("t").astype(float)
    K = len(t)
    names = [str(n) for n in need("robot_names")]
    tcp = need("tcp").astype(float)
    min_clearance = need("min_clearance").astype(float)
    capsules, capsule_names = [], []
    for name in names:
        caps = need(f"capsules_{name}")
        if caps.ndim != 3 or caps.shape[0] != K or caps.shape[2] != 7:
            raise ReplayError(f"trajectory.npz: capsules_{name}: expected shape ({K}, C, 7), "
                              f"got {caps.shape}")
        capsules.append(caps.astype(np.float32))
        capsule_names.append([str(n) for n in need(f"capsule_names_{name}")])
    finite = np.where(np.isfinite(min_clearance), min_clearance, np.inf)
    k_min = int(np.argmin(finite)) if K else 0
    frames = _frame_indices(K, max_frames, k_min)

    # The closest capsule pair of each frame, over every robot pair's clearance matrix.
    pairs: List[Tuple[int, int, np.ndarray, List[int], List[int]]] = []
    for a in range(len(names)):
        for b in range(a + 1, len(names)):
            key = f"clearance_{names[a]}_{names[b]}"
            if key not in keys:
                continue
            matrix = np.asarray(log[key], dtype=float)
            idx_a = [capsule_names[a].index(str(n)) for n in need(key + "_capsules_a")]
            idx_b = [capsule_names[b].index(str(n)) for n in need(key + "_capsules_b")]
            pairs.append((a, b, matrix, idx_a, idx_b))
    closest = np.full((len(frames), 7), np.nan)
    closest_label: List[int] = []
    labels: List[str] = []
    for f, k in enumerate(frames):
        best: Optional[Tuple[float, int, int, int, int]] = None
        for a, b, matrix, idx_a, idx_b in pairs:
            m = matrix[k]
            if m.size == 0 or not np.any(np.isfinite(m)):
                continue
            x, y = np.unravel_index(int(np.nanargmin(m)), m.shape)
            if best is None or m[x, y] < best[0]:
                best = (float(m[x, y]), a, b, idx_a[x], idx_b[y])
        if best is None:
            closest_label.append(-1)
            continue
        value, a, b, ca, cb = best
        pa, pb = capsules[a][k, ca].astype(float), capsules[b][k, cb].astype(float)
        xa, xb = _closest_points(pa[0:3], pa[3:6], pb[0:3], pb[3:6])
        gap = xb - xa
        length = float(np.linalg.norm(gap))
        if value > 0.0 and length > 0.0:  # from surface to surface
            u = gap / length
            xa, xb = xa + pa[6] * u, xb - pb[6] * u
        closest[f] = [*xa, *xb, value]
        label = f"{names[a]}.{capsule_names[a][ca]} / {names[b]}.{capsule_names[b][cb]}"
        if label not in labels:
            labels.append(label)
        closest_label.append(labels.index(label))
    curve_t, curve_v = _curve(t, min_clearance, max_curve_points)
    trace_idx = _frame_indices(K, max_curve_points, k_min)
    obstacles: List[Dict[str, Any]] = []
    if "obstacles_json" in keys:
        try:
            obstacles = _check_obstacles(json.loads(_text(log["obstacles_json"])))
        except json.JSONDecodeError as error:
            raise ReplayError(f"obstacles_json: not valid JSON: {error}") from None
    return {
        "title": title,
        "t": t[frames].tolist(),
        "cycles": frames.tolist(),
        "logged_cycles": K,
        "subsampled": bool(len(frames) < K),
        "robots": [{"name": n, "colour": ROBOT_COLOURS[i % len(ROBOT_COLOURS)],
                    "capsule_names": capsule_names[i], "capsules": _b64(capsules[i][frames]),
                    "trace": _b64(tcp[i, trace_idx])}
                   for i, n in enumerate(names)],
        "closest": _b64(closest),
        "closest_label": closest_label,
        "closest_labels": labels,
        "curve_t": curve_t.tolist(),
        "curve_m": [v if math.isfinite(v) else None for v in curve_v.tolist()],
        "min_clearance_m": float(finite[k_min]) if K and math.isfinite(finite[k_min]) else None,
        "min_clearance_t": float(t[k_min]) if K else None,
        "obstacles": obstacles,
    }


def write_replay(log: Any, path: Union[str, Path], title: str = "",
                 max_frames: int = DEFAULT_MAX_FRAMES) -> Path:
    """Writes replay.html at `path` from a trajectory.npz mapping; returns the path."""
    data = replay_data(log, title=title, max_frames=max_frames)
    bundle = meshcat_bundle_path().read_text(encoding="utf-8")
    # "</" must not close the <script> element early; JSON allows the escaped form.
    payload = json.dumps(data, separators=(",", ":")).replace("</", "<\\/")
    page = (_PAGE.replace("@TITLE@", _html_escape(title or "ssvplan replay"))
            .replace("@BUNDLE@", bundle.replace("</script", "<\\/script"))
            .replace("@DATA@", payload)
            .replace("@PLAYER@", _PLAYER))
    path = Path(path)
    path.write_text(page, encoding="utf-8")
    return path


def write_replay_from_npz(out_dir: Union[str, Path], max_frames: int = DEFAULT_MAX_FRAMES) -> Path:
    """Rebuilds OUT_DIR/replay.html from OUT_DIR/trajectory.npz alone (``ssvplan replay OUT_DIR``). An
    .npz file given in place of the directory is read, and the replay written beside it."""
    out_dir = Path(out_dir)
    npz = out_dir / "trajectory.npz"
    if out_dir.suffix == ".npz" and not out_dir.is_dir():
        npz, out_dir = out_dir, out_dir.parent
    if not npz.is_file():
        raise ReplayError(f"{npz}: no such file (run `ssvplan run SCENARIO --out {out_dir}` first)")
    if not (isinstance(max_frames, int) and max_frames >= 2):
        raise ReplayError(f"max_frames: expected an integer >= 2 (the first and the last cycle), got {max_frames!r}")
    with open(npz, "rb") as stream:  # opened here: np.load leaves a file it fails on open
        if not stream.read(6).startswith((b"PK", b"\x93NUMPY")):  # np.load would call it pickled data
            raise ReplayError(f"{npz}: not a trajectory.npz written by ssvplan (not a NumPy .npz archive)")
        stream.seek(0)
        try:
            archive = np.load(stream, allow_pickle=False)
        except (OSError, ValueError, EOFError, zipfile.BadZipFile) as error:  # truncated, not an npz, pickled
            raise ReplayError(f"{npz}: not a readable trajectory.npz ({type(error).__name__}: {error})") from None
        if not hasattr(archive, "files"):  # a single .npy array, not an archive of the run's arrays
            raise ReplayError(f"{npz}: not a trajectory.npz archive (one array, no keys)")
        with archive as log:
            title = _text(log["title"]) if "title" in log.files else out_dir.name
            return write_replay(log, out_dir / "replay.html", title=title, max_frames=max_frames)


def _html_escape(text: str) -> str:
    return text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")


_PAGE = """<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>@TITLE@</title>
<style>
  html, body { margin: 0; height: 100%; overflow: hidden; font: 13px system-ui, sans-serif; }
  #meshcat-pane { position: absolute; top: 0; left: 0; right: 0; bottom: 170px; }
  #panel { position: absolute; left: 0; right: 0; bottom: 0; height: 170px; background: #f4f4f4;
           border-top: 1px solid #ccc; padding: 6px 10px; box-sizing: border-box; }
  #row { display: flex; align-items: center; gap: 10px; }
  #slider { flex: 1; }
  #curve { width: 100%; height: 110px; display: block; margin-top: 6px; cursor: pointer; }
  #legend span { display: inline-block; margin-right: 12px; }
  #legend i { display: inline-block; width: 12px; height: 12px; margin-right: 4px; vertical-align: -2px; }
  #title { position: absolute; top: 6px; left: 10px; background: rgba(255,255,255,0.8); padding: 3px 6px; }
</style>
</head>
<body>
<div id="meshcat-pane"></div>
<div id="title"></div>
<div id="panel">
  <div id="row">
    <button id="play" type="button">Play</button>
    <input id="slider" type="range" min="0" max="0" value="0" step="1" aria-label="time">
    <label>speed <select id="speed">
      <option value="0.1">0.1x</option><option value="0.25">0.25x</option><option value="0.5">0.5x</option>
      <option value="1" selected>1x</option><option value="2">2x</option><option value="4">4x</option>
    </select></label>
    <span id="time" style="min-width: 22em"></span>
  </div>
  <canvas id="curve"></canvas>
</div>
<script>@BUNDLE@</script>
<script type="application/json" id="ssvplan-data">@DATA@</script>
<script>@PLAYER@</script>
</body>
</html>
"""

# The player: builds the scene once, then moves the meshes of the current frame (no per-frame messages).
_PLAYER = r"""
(function () {
  "use strict";
  window.addEventListener("error", function (e) { console.error("ssvplan-replay error: " + e.message); });
  const data = JSON.parse(document.getElementById("ssvplan-data").textContent);
  const THREE = MeshCat.THREE;
  const pane = document.getElementById("meshcat-pane");
  const viewer = new MeshCat.Viewer(pane);
  // MeshCat sizes its canvas to the window's height; ours leaves room for the panel below it.
  const setSize = viewer.set_3d_pane_size.bind(viewer);
  viewer.set_3d_pane_size = function (w, h) {
    setSize(w === undefined ? pane.offsetWidth : w, h === undefined ? pane.offsetHeight : h);
  };
  viewer.set_3d_pane_size();
  // A neutral background, so that no robot colour blends into it.
  viewer.set_property(["Background"], "top_color", [1, 1, 1]);
  viewer.set_property(["Background"], "bottom_color", [0.78, 0.79, 0.8]);
  function f32(b64) {
    const s = atob(b64), u = new Uint8Array(s.length);
    for (let i = 0; i < s.length; i++) u[i] = s.charCodeAt(i);
    return new Float32Array(u.buffer);
  }
  const F = data.t.length;
  const Y = new THREE.Vector3(0, 1, 0);
  const cylGeom = new THREE.CylinderGeometry(1, 1, 1, 24, 1, true);
  const sphGeom = new THREE.SphereGeometry(1, 24, 16);
  function place(cyl, s0, s1, a, b, r) {
    // a cylinder of radius r from a to b and spheres of radius r at both ends
    const d = new THREE.Vector3().subVectors(b, a), len = d.length();
    cyl.position.copy(a).addScaledVector(d, 0.5);
    cyl.scale.set(r, Math.max(len, 1e-6), r);
    if (len > 1e-9) cyl.quaternion.setFromUnitVectors(Y, d.divideScalar(len));
    s0.position.copy(a); s1.position.copy(b);
    s0.scale.setScalar(r); s1.scale.setScalar(r);
    cyl.visible = len > 1e-9;
  }
  function capsuleMeshes(path, material) {
    const parts = [new THREE.Mesh(cylGeom, material), new THREE.Mesh(sphGeom, material),
                   new THREE.Mesh(sphGeom, material)];
    ["cylinder", "end0", "end1"].forEach(function (n, i) { viewer.set_object(path.concat([n]), parts[i]); });
    return parts;
  }
  // Robots
  const robots = data.robots.map(function (robot) {
    const material = new THREE.MeshLambertMaterial({color: robot.colour});
    const caps = f32(robot.capsules), C = robot.capsule_names.length;
    const meshes = robot.capsule_names.map(function (cname) {
      return capsuleMeshes(["ssvplan", "robots", robot.name, cname], material);
    });
    const trace = f32(robot.trace);
    const geom = new THREE.BufferGeometry();
    geom.setAttribute("position", new THREE.BufferAttribute(trace, 3));
    viewer.set_object(["ssvplan", "tcp traces", robot.name],
                      new THREE.Line(geom, new THREE.LineBasicMaterial({color: robot.colour})));
    return {caps: caps, C: C, meshes: meshes};
  });
  // Obstacles
  const obstacleMaterial = new THREE.MeshLambertMaterial({color: 0x9a9a9a, transparent: true, opacity: 0.6});
  const v3 = function (a) { return new THREE.Vector3(a[0], a[1], a[2]); };
  (data.obstacles || []).forEach(function (ob) {
    const path = ["ssvplan", "obstacles", ob.name];
    if (ob.type === "capsule") {
      const m = capsuleMeshes(path, obstacleMaterial);
      place(m[0], m[1], m[2], v3(ob.p0_m), v3(ob.p1_m), ob.radius_m);
      return;
    }
    let mesh;
    if (ob.type === "sphere") {
      mesh = new THREE.Mesh(sphGeom, obstacleMaterial);
      mesh.position.copy(v3(ob.center_m)); mesh.scale.setScalar(ob.radius_m);
    } else if (ob.type === "box") {
      const size = ob.size_m;
      mesh = new THREE.Mesh(new THREE.BoxGeometry(size[0], size[1], size[2]), obstacleMaterial);
      mesh.position.copy(v3(ob.center_m));
      const deg = Math.PI / 180;  // R = Rz(yaw) Ry(pitch) Rx(roll): three.js order "ZYX"
      mesh.rotation.set(ob.rpy_deg[0] * deg, ob.rpy_deg[1] * deg, ob.rpy_deg[2] * deg, "ZYX");
    } else {  // plane: a 4 m square, 2 mm thick, centred on point_m
      mesh = new THREE.Mesh(new THREE.BoxGeometry(4, 4, 0.002), obstacleMaterial);
      mesh.position.copy(v3(ob.point_m));
      mesh.quaternion.setFromUnitVectors(new THREE.Vector3(0, 0, 1), v3(ob.normal).normalize());
    }
    viewer.set_object(path, mesh);
  });
  const obstacleCount = (data.obstacles || []).length;
  // The closest pair: a thin bar coloured by clearance
  const closest = f32(data.closest);
  // Drawn over everything (when the capsules overlap, the bar is inside them); black ends mark the two
  // closest points, so that the bar stands out even where its colour is close to a robot's.
  const barMaterial = new THREE.MeshBasicMaterial({color: 0x00aa00, depthTest: false});
  const endMaterial = new THREE.MeshBasicMaterial({color: 0x000000, depthTest: false});
  const bar = capsuleMeshes(["ssvplan", "closest pair"], barMaterial);
  bar[1].material = endMaterial; bar[2].material = endMaterial;
  bar.forEach(function (m) { m.renderOrder = 1; });
  function clearanceColour(c) {  // red at contact, yellow at 50 mm, green from 100 mm
    const x = Math.min(Math.max(c / 0.1, 0), 1);
    return c <= 0 ? "rgb(220,0,0)" : "rgb(" + Math.round(255 * Math.min(1, 2 - 2 * x)) + "," +
           Math.round(200 * Math.min(1, 2 * x)) + ",0)";
  }
  // Camera: looking down at the middle of all capsules from -y, +x (the viewer is y-up: world (x, y, z) is
  // (x, z, -y) there)
  const box = new THREE.Box3();
  robots.forEach(function (r) {
    for (let i = 0; i + 6 < r.caps.length; i += 7) {
      if (!isFinite(r.caps[i + 6])) continue;  // a tool slot while no tool is held
      box.expandByPoint(new THREE.Vector3(r.caps[i], r.caps[i + 1], r.caps[i + 2]));
      box.expandByPoint(new THREE.Vector3(r.caps[i + 3], r.caps[i + 4], r.caps[i + 5]));
    }
  });
  if (!box.isEmpty()) {
    const c = box.getCenter(new THREE.Vector3()), size = box.getSize(new THREE.Vector3()).length();
    viewer.controls.target.set(c.x, c.z, -c.y);
    viewer.camera.position.set(c.x + 0.3 * size, c.z + 0.45 * size, -c.y + 0.9 * size);
    viewer.controls.update();
  }
  // Controls
  const slider = document.getElementById("slider"), play = document.getElementById("play");
  const speed = document.getElementById("speed"), label = document.getElementById("time");
  const canvas = document.getElementById("curve");
  document.getElementById("title").textContent = data.title + (data.subsampled ?
      " (" + F + " of " + data.logged_cycles + " cycles shown)" : "");
  slider.max = Math.max(F - 1, 0);
  let frame = 0, playing = false, simTime = F ? data.t[0] : 0, last = null;
  const a = new THREE.Vector3(), b = new THREE.Vector3();
  function show(f) {
    frame = Math.min(Math.max(f, 0), F - 1);
    robots.forEach(function (r) {
      const o = frame * r.C * 7;
      for (let c = 0; c < r.C; c++) {
        const k = o + 7 * c, m = r.meshes[c], held = isFinite(r.caps[k + 6]);
        m.forEach(function (mesh) { mesh.visible = held; });  // NaN: a tool slot while no tool is held
        if (!held) continue;
        a.set(r.caps[k], r.caps[k + 1], r.caps[k + 2]); b.set(r.caps[k + 3], r.caps[k + 4], r.caps[k + 5]);
        place(m[0], m[1], m[2], a, b, r.caps[k + 6]);
      }
    });
    const k = 7 * frame, value = closest[k + 6];
    const visible = data.closest_label[frame] >= 0;
    bar.forEach(function (m) { m.visible = visible; });
    let text = "t = " + data.t[frame].toFixed(3) + " s";
    if (visible) {
      a.set(closest[k], closest[k + 1], closest[k + 2]);
      b.set(closest[k + 3], closest[k + 4], closest[k + 5]);
      place(bar[0], bar[1], bar[2], a, b, 0.006);
      bar[1].scale.setScalar(0.012); bar[2].scale.setScalar(0.012);
      barMaterial.color.set(clearanceColour(value));
      text += "   clearance " + (1000 * value).toFixed(1) + " mm (" +
              data.closest_labels[data.closest_label[frame]] + ")";
    }
    label.textContent = text;
    slider.value = frame;
    viewer.set_dirty();
    drawCurve();
  }
  function drawCurve() {
    const w = canvas.clientWidth, h = canvas.clientHeight, dpr = window.devicePixelRatio || 1;
    if (canvas.width !== Math.round(w * dpr)) {
      canvas.width = Math.round(w * dpr); canvas.height = Math.round(h * dpr);
    }
    const g = canvas.getContext("2d");
    g.setTransform(dpr, 0, 0, dpr, 0, 0);
    g.clearRect(0, 0, w, h);
    const ts = data.curve_t, vs = data.curve_m;
    if (!ts.length) return;
    const t0 = ts[0], t1 = Math.max(ts[ts.length - 1], t0 + 1e-9);
    let lo = 0, hi = 0.05;
    vs.forEach(function (v) { if (v !== null) { lo = Math.min(lo, v); hi = Math.max(hi, v); } });
    hi = Math.min(hi, Math.max(0.3, lo + 0.05));
    const L = 46, X = function (t) { return L + (w - L - 6) * (t - t0) / (t1 - t0); };
    const Yp = function (v) { return 4 + (h - 18) * (1 - (Math.min(v, hi) - lo) / (hi - lo)); };
    g.fillStyle = "#333"; g.font = "11px sans-serif";
    g.fillText((1000 * hi).toFixed(0) + " mm", 2, 12); g.fillText((1000 * lo).toFixed(0) + " mm", 2, h - 14);
    g.fillText("min clearance over all pairs; t (s) from " + t0.toFixed(2) + " to " + t1.toFixed(2),
               L, h - 2);
    g.strokeStyle = "#aaa"; g.beginPath(); g.moveTo(L, Yp(0)); g.lineTo(w - 6, Yp(0)); g.stroke();
    g.strokeStyle = "#222"; g.lineWidth = 1.5; g.beginPath();
    let pen = false;
    for (let i = 0; i < ts.length; i++) {
      if (vs[i] === null) { pen = false; continue; }
      if (pen) g.lineTo(X(ts[i]), Yp(vs[i])); else g.moveTo(X(ts[i]), Yp(vs[i]));
      pen = true;
    }
    g.stroke();
    if (F) {
      g.strokeStyle = "#d00"; g.lineWidth = 1; g.beginPath();
      g.moveTo(X(data.t[frame]), 2); g.lineTo(X(data.t[frame]), h - 14); g.stroke();
    }
    canvas._x = function (px) { return t0 + (px - L) / (w - L - 6) * (t1 - t0); };
  }
  function frameAt(t) {  // the last frame at or before t
    let lo = 0, hi = F - 1;
    while (lo < hi) { const mid = (lo + hi + 1) >> 1; if (data.t[mid] <= t) lo = mid; else hi = mid - 1; }
    return lo;
  }
  function tick(now) {
    if (playing) {
      if (last !== null) simTime += (now - last) / 1000 * parseFloat(speed.value);
      last = now;
      if (simTime >= data.t[F - 1]) { simTime = data.t[F - 1]; setPlaying(false); }
      const f = frameAt(simTime);
      if (f !== frame) show(f);
    }
    requestAnimationFrame(tick);
  }
  function setPlaying(on) {
    playing = on && F > 1; last = null;
    if (playing && frame >= F - 1) { frame = 0; simTime = data.t[0]; }
    play.textContent = playing ? "Pause" : "Play";
  }
  play.addEventListener("click", function () { setPlaying(!playing); });
  slider.addEventListener("input", function () {
    show(parseInt(slider.value, 10)); simTime = data.t[frame];
  });
  canvas.addEventListener("click", function (e) {
    if (!canvas._x) return;
    show(frameAt(canvas._x(e.offsetX))); simTime = data.t[frame];
  });
  window.addEventListener("resize", drawCurve);
  window.ssvplanReplay = {frames: F, obstacles: obstacleCount, show: show,
                          play: function () { setPlaying(true); },
                          pause: function () { setPlaying(false); }, get frame() { return frame; }};
  if (F) show(0);
  requestAnimationFrame(tick);
  console.log("ssvplan-replay ready: " + data.robots.length + " robots, " + F + " frames");
})();
"""
