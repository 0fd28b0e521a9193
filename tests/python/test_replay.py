"""replay.html: the capsule log it is drawn from, its data, and the page in a real (headless) browser."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from headless_chromium import Chromium

import ssvplan
from ssvplan import replay
from ssvplan.cli import main

ROOT = Path(__file__).resolve().parents[2]
PAPER = ROOT / "scenarios" / "paper_kr6r700.toml"
READY = "ssvplan-replay ready"


@pytest.fixture(scope="module")
def paper_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("replay") / "ssv"
    ssvplan.run_scenario(PAPER, out, mode="ssv", figures=False, replay=True)
    return out


def _obstacles():
    return [
        {"name": "floor", "type": "plane", "point_m": [0, 0, 0], "normal": [0, 0, 1]},
        {"name": "ball", "type": "sphere", "center_m": [0.45, 0.5, 0.4], "radius_m": 0.08},
        {"name": "post", "type": "capsule", "p0_m": [0.45, -0.6, 0], "p1_m": [0.45, -0.6, 0.8],
         "radius_m": 0.05},
        {"name": "table", "type": "box", "center_m": [0.45, 0.0, 0.1], "size_m": [0.3, 0.6, 0.2],
         "rpy_deg": [0, 0, 30]},
    ]


def test_npz_holds_every_capsule_as_the_planner_saw_it(paper_run):
    # Independent check: clearances recomputed from the logged float32 capsules with segment_distance
    # match the planner's own per-pair clearance matrices (which cover the checked capsules only).
    log = np.load(paper_run / "trajectory.npz")
    scenario = ssvplan.load_scenario(PAPER)
    K = len(log["t"])
    for robot in scenario.robots:
        caps = log[f"capsules_{robot.name}"]
        assert caps.dtype == np.float32 and caps.shape == (K, len(robot.model.capsule_names), 7)
        assert list(log[f"capsule_names_{robot.name}"]) == list(robot.model.capsule_names)
    assert "tool" in list(log["capsule_names_A"])  # A holds the workpiece: its tool capsule is logged too
    names_a = list(log["capsule_names_A"])
    names_b = list(log["capsule_names_B"])
    rows = [names_a.index(n) for n in log["clearance_A_B_capsules_a"]]
    cols = [names_b.index(n) for n in log["clearance_A_B_capsules_b"]]
    matrix = log["clearance_A_B"]
    worst = 0.0
    for k in range(0, K, 7):
        for x, i in enumerate(rows):
            for y, j in enumerate(cols):
                a, b = log["capsules_A"][k, i].astype(float), log["capsules_B"][k, j].astype(float)
                d = ssvplan.segment_distance(a[:3], a[3:6], b[:3], b[3:6]).distance - a[6] - b[6]
                worst = max(worst, abs(d - matrix[k, x, y]))
    assert worst < 1e-5  # float32 positions of ~1 m


def test_closest_points_agree_with_segment_distance():
    rng = np.random.default_rng(3)
    for _ in range(2000):
        p0, p1, q0, q1 = rng.normal(size=(4, 3)) * rng.choice([1e-3, 1.0], size=(4, 1))
        if rng.random() < 0.2:  # parallel and degenerate cases
            q1 = q0 + (p1 - p0) * rng.choice([0.0, 1.0, -2.0])
        xa, xb = replay._closest_points(p0, p1, q0, q1)
        reference = ssvplan.segment_distance(p0, p1, q0, q1).distance
        assert np.linalg.norm(xb - xa) == pytest.approx(reference, abs=1e-12)


def _synthetic_log(K=5000, robots=("A", "B")):
    """A made-up log: each robot one capsule sliding along x, so the clearance is known in closed form."""
    t = np.arange(K) * 0.004
    log = {"t": t, "robot_names": np.array(robots), "tcp": np.zeros((len(robots), K, 3))}
    for i, name in enumerate(robots):
        caps = np.zeros((K, 1, 7), dtype=np.float32)
        caps[:, 0, 0] = caps[:, 0, 3] = i * (0.5 + 0.4 * np.cos(t))  # x of both ends
        caps[:, 0, 5] = 0.5
        caps[:, 0, 6] = 0.05
        log[f"capsules_{name}"] = caps
        log[f"capsule_names_{name}"] = np.array(["L1"])
    gap = 0.5 + 0.4 * np.cos(t) - 0.1
    log["clearance_A_B"] = gap[:, None, None]
    log["clearance_A_B_capsules_a"] = np.array(["L1"])
    log["clearance_A_B_capsules_b"] = np.array(["L1"])
    log["min_clearance"] = gap
    return log


def test_long_runs_are_subsampled_and_keep_the_closest_cycle():
    log = _synthetic_log()
    data = replay.replay_data(log, max_frames=500)
    assert data["subsampled"] and len(data["t"]) <= 500 and data["logged_cycles"] == 5000
    k_min = int(np.argmin(log["min_clearance"]))
    assert k_min in data["cycles"]
    assert data["min_clearance_m"] == pytest.approx(log["min_clearance"].min())
    assert min(v for v in data["curve_m"] if v is not None) == pytest.approx(log["min_clearance"].min())
    closest = np.frombuffer(__import__("base64").b64decode(data["closest"]), dtype="<f4").reshape(-1, 7)
    # The bar runs from surface to surface: its length is the clearance.
    lengths = np.linalg.norm(closest[:, 3:6] - closest[:, 0:3], axis=1)
    np.testing.assert_allclose(lengths, closest[:, 6], atol=1e-5)
    np.testing.assert_allclose(closest[:, 6], log["min_clearance"][data["cycles"]], atol=1e-6)


def test_obstacles_are_checked_and_named():
    log = _synthetic_log(K=10)
    log["obstacles_json"] = np.array(json.dumps(_obstacles()))
    data = replay.replay_data(log)
    assert [o["type"] for o in data["obstacles"]] == ["plane", "sphere", "capsule", "box"]
    log["obstacles_json"] = np.array(json.dumps([{"name": "t", "type": "box", "center_m": [0, 0, 0],
                                                   "size_m": [1, 1]}]))
    with pytest.raises(replay.ReplayError, match=r"obstacles_json\[0\]\.size_m"):
        replay.replay_data(log)
    log["obstacles_json"] = np.array(json.dumps([{"type": "cone"}]))
    with pytest.raises(replay.ReplayError, match=r"obstacles_json\[0\]\.type"):
        replay.replay_data(log)


def test_cli_replay_rebuilds_from_the_npz_alone(paper_run, tmp_path, capsys):
    copy = tmp_path / "copy"
    copy.mkdir()
    (copy / "trajectory.npz").write_bytes((paper_run / "trajectory.npz").read_bytes())
    assert main(["replay", str(copy)]) == 0
    page = (copy / "replay.html").read_text()
    assert READY in page and "MeshCat" in page
    assert main(["replay", str(tmp_path / "nothing")]) == 2
    assert "trajectory.npz: no such file" in capsys.readouterr().err
    # The file itself, as a user may pass it: the replay is written beside it.
    (copy / "replay.html").unlink()
    assert main(["replay", str(copy / "trajectory.npz"), "--quiet"]) == 0
    assert READY in (copy / "replay.html").read_text()
    assert main(["replay", str(tmp_path / "nothing" / "trajectory.npz")]) == 2
    assert f"{tmp_path / 'nothing' / 'trajectory.npz'}: no such file (run" in capsys.readouterr().err


def test_no_replay_skips_the_file(tmp_path):
    assert main(["run", str(PAPER), "--out", str(tmp_path), "--mode", "none", "--no-figures", "--no-replay",
                 "--quiet"]) == 0
    assert (tmp_path / "trajectory.npz").is_file() and not (tmp_path / "replay.html").exists()


def _colour_pixels(png: Path, colour_hex: str) -> int:
    """Pixels whose colour is the robot colour under some shading (same RGB direction, not too dark)."""
    from PIL import Image

    image = np.asarray(Image.open(png).convert("RGB"), dtype=float).reshape(-1, 3)
    base = np.array([int(colour_hex[i:i + 2], 16) for i in (1, 3, 5)], dtype=float)
    norm = np.linalg.norm(image, axis=1)
    cosine = image @ base / np.maximum(norm, 1e-9) / np.linalg.norm(base)
    return int(np.sum((cosine > 0.995) & (norm > 0.3 * np.linalg.norm(base))))


def _assert_only_local(browser: Chromium) -> None:
    assert browser.requests, "no request recorded"
    assert all(u.startswith(("file:", "data:", "blob:")) for u in browser.requests), browser.requests


def test_replay_in_headless_chromium(paper_run, tmp_path):
    page = paper_run / "replay.html"
    with Chromium(width=1200, height=800) as browser:
        browser.open(page, ready_text=READY)
        frames = browser.evaluate("new Promise(r => requestAnimationFrame(() => requestAnimationFrame("
                                  "() => r(ssvplanReplay.frames))))")
        shot = browser.screenshot(tmp_path / "replay.png")
        # Playback moves on; the slider jumps.
        moved = browser.evaluate("new Promise(r => { ssvplanReplay.play(); setTimeout(() => "
                                 "{ ssvplanReplay.pause(); r(ssvplanReplay.frame); }, 1500); })")
        jumped = browser.evaluate("(() => { const s = document.getElementById('slider'); s.value = 100; "
                                  "s.dispatchEvent(new Event('input')); return ssvplanReplay.frame; })()")
        errors = browser.errors()
        _assert_only_local(browser)
    assert errors == []
    assert frames == len(np.load(paper_run / "trajectory.npz")["t"])
    assert moved > 0 and jumped == 100
    for colour in replay.ROBOT_COLOURS[:2]:
        assert _colour_pixels(shot, colour) > 2000, colour
    # The colours of robots that are not there are not drawn: the check tells colours apart.
    assert _colour_pixels(shot, replay.ROBOT_COLOURS[2]) < 200


def test_obstacles_and_eight_robots_in_headless_chromium(tmp_path):
    names = tuple("ABCDEFGH")
    log = _synthetic_log(K=50, robots=names)
    for i, name in enumerate(names):  # spread the capsules on a circle
        caps = log[f"capsules_{name}"]
        angle = 2 * np.pi * i / len(names)
        caps[:, 0, 0:3] = [1.0 * np.cos(angle), 1.0 * np.sin(angle), 0.0]
        caps[:, 0, 3:6] = [1.0 * np.cos(angle), 1.0 * np.sin(angle), 0.8]
        caps[:, 0, 6] = 0.12
    log["obstacles_json"] = np.array(json.dumps(_obstacles()))
    page = replay.write_replay(log, tmp_path / "replay.html", title="eight")
    with Chromium(width=1000, height=700) as browser:
        browser.open(page, ready_text=READY)
        count = browser.evaluate("new Promise(r => requestAnimationFrame(() => r(ssvplanReplay.obstacles)))")
        # The page turns boxes with three.js's Euler order "ZYX": it must be R = Rz(yaw) Ry(pitch) Rx(roll).
        rpy = [0.3, -0.7, 1.9]
        rotation = browser.evaluate(f"new MeshCat.THREE.Matrix4().makeRotationFromEuler("
                                    f"new MeshCat.THREE.Euler({rpy[0]}, {rpy[1]}, {rpy[2]}, 'ZYX')).elements")
        shot = browser.screenshot(tmp_path / "eight.png")
        errors = browser.errors()
        _assert_only_local(browser)
    assert errors == [] and count == 4
    column_major = np.array(rotation).reshape(4, 4).T[:3, :3]
    np.testing.assert_allclose(column_major, ssvplan.scenario.rpy_matrix(*rpy), atol=1e-12)
    assert '"ZYX")' in replay._PLAYER  # the page turns boxes with the order checked above
    for colour in replay.ROBOT_COLOURS:
        assert _colour_pixels(shot, colour) > 300, colour


def test_an_empty_tool_slot_is_hidden_in_headless_chromium(tmp_path):
    """A cell's tool slot is NaN while a robot holds no tool: the page hides it, and the camera's box leaves
    it out (a NaN in the box turned the whole view blank)."""
    log = _synthetic_log(K=50)
    for name in ("A", "B"):
        caps = log[f"capsules_{name}"]
        tool = np.full((len(caps), 1, 7), np.nan, dtype=np.float32)
        tool[25:, 0] = caps[25:, 0] + np.array([0, 0, 0.5, 0, 0, 0.6, 0.0], dtype=np.float32)  # held from 25 on
        log[f"capsules_{name}"] = np.concatenate([caps, tool], axis=1)
        log[f"capsule_names_{name}"] = np.array(["L1", "tool"])
    page = replay.write_replay(log, tmp_path / "replay.html", title="tool slot")
    with Chromium(width=1000, height=700) as browser:
        browser.open(page, ready_text=READY)
        shown = browser.evaluate("new Promise(r => requestAnimationFrame(() => r(ssvplanReplay.frame)))")
        shot = browser.screenshot(tmp_path / "empty.png")
        errors = browser.errors()
    assert errors == [] and shown == 0
    for colour in replay.ROBOT_COLOURS[:2]:
        assert _colour_pixels(shot, colour) > 300, colour
