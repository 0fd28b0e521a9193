"""Figures of a run: the paper's Fig. 7-10 for any scenario, written as PNG files.

Each figure is a ``matplotlib.figure.Figure`` drawn on its own Agg canvas: importing this module or
plotting never selects or changes the caller's matplotlib backend, and opens no window.
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import TYPE_CHECKING, List, Optional

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

if TYPE_CHECKING:
    from .scenario import Run

COLORS = ["tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown", "tab:pink", "tab:gray"]


def _figure(figsize: "tuple[float, float]") -> Figure:
    """A figure on its own Agg canvas (no pyplot, no global backend)."""
    fig = Figure(figsize=figsize)
    FigureCanvasAgg(fig)
    return fig


def _names(run: "Run") -> List[str]:
    return [r.name for r in run.scenario.robots]


def trajectory(run: "Run", reference: Optional["Run"], path: Path) -> None:
    """TCP paths (top view and side view); the no-avoidance paths dashed (paper Fig. 8)."""
    fig = _figure((11, 4.8))
    axes = fig.subplots(1, 2)
    for i, name in enumerate(_names(run)):
        c = COLORS[i % len(COLORS)]
        p = run.tcp[i] * 1000
        for ax, (u, v) in zip(axes, [(0, 1), (0, 2)]):
            ax.plot(p[:, u], p[:, v], color=c, lw=2, label=f"{name} ({run.mode})")
            if reference is not None and reference is not run:
                r = reference.tcp[i] * 1000
                ax.plot(r[:, u], r[:, v], color=c, lw=1, ls="--", label=f"{name} (no avoidance)")
            ax.plot(p[0, u], p[0, v], "o", color=c)
            ax.plot(p[-1, u], p[-1, v], "s", color=c)
    for ax, (u, v) in zip(axes, [(0, 1), (0, 2)]):
        _obstacles_2d(ax, run, u, v)
    axes[0].set(xlabel="x (mm)", ylabel="y (mm)", title="TCP paths, top view (obstacles grey)", aspect="equal")
    axes[1].set(xlabel="x (mm)", ylabel="z (mm)", title="TCP paths, side view")
    axes[0].legend(fontsize=8)
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.suptitle(f"{run.scenario.name}: TCP trajectories (circle: start, square: end)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def _box_corners(table: dict) -> np.ndarray:
    from .poses import rpy_matrix

    half = 0.5 * np.asarray(table["size_m"])
    signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float)
    rotation = rpy_matrix(*np.radians(table.get("rpy_deg", [0, 0, 0])))
    return np.asarray(table["center_m"]) + (signs * half) @ rotation.T


_BOX_EDGES = [(0, 1), (0, 2), (1, 3), (2, 3), (4, 5), (4, 6), (5, 7), (6, 7), (0, 4), (1, 5), (2, 6), (3, 7)]


def _obstacles_2d(ax, run: "Run", u: int, v: int) -> None:
    """Obstacle outlines (grey) in a view of world axes u, v (mm); planes are left out."""
    for table in run.scenario.obstacle_tables:
        kind = table["type"]
        if kind == "box":
            corners = _box_corners(table) * 1000
            for a, b in _BOX_EDGES:
                ax.plot(corners[[a, b], u], corners[[a, b], v], color="0.55", lw=0.8)
        elif kind in ("sphere", "capsule"):
            p0 = np.asarray(table.get("p0_m", table.get("center_m"))) * 1000
            p1 = np.asarray(table.get("p1_m", table.get("center_m"))) * 1000
            ax.plot([p0[u], p1[u]], [p0[v], p1[v]], color="0.55", lw=max(1.0, 0.25 * table["radius_m"] * 1000),
                    solid_capstyle="round", alpha=0.6)
        else:
            continue
        ax.annotate(table["name"], xy=(np.mean([p for p in ax.lines[-1].get_xdata()]),
                                       np.mean([p for p in ax.lines[-1].get_ydata()])), fontsize=7, color="0.4")


def _obstacles_3d(ax, run: "Run") -> None:
    for table in run.scenario.obstacle_tables:
        kind = table["type"]
        if kind == "box":
            corners = _box_corners(table)
            for a, b in _BOX_EDGES:
                ax.plot(*corners[[a, b]].T, color="0.5", lw=0.8)
        elif kind in ("sphere", "capsule"):
            p0 = np.asarray(table.get("p0_m", table.get("center_m")))
            p1 = np.asarray(table.get("p1_m", table.get("center_m")))
            ax.plot(*np.stack([p0, p1]).T, color="0.5", lw=max(1.0, 60 * table["radius_m"]), alpha=0.6,
                    solid_capstyle="round")


def _capsule_index(names: List[str], wanted: str) -> Optional[int]:
    return names.index(wanted) if wanted in names else None


def distance(run: "Run", path: Path, links=("L4", "L5")) -> None:
    """Clearance vs time for link4/link5 of robot A against link4/link5 of robot B (paper Fig. 9), for the
    first robot pair; every other checked capsule pair of that robot pair is drawn thin and grey."""
    names = _names(run)
    matrix = run.pair_clearance[0] * 1000  # (K, na, nb) mm
    caps_a, caps_b = run.pair_capsules[0]
    fig = _figure((10, 6.5))
    axes = fig.subplots(2, 2, sharex=True)
    d_act = 1000 * float(run.settings.get("activation_margin_m", 0.0))
    names_a, names_b = list(links), list(links)
    if not all(name in list(caps_a) and name in list(caps_b) for name in links):
        # Another robot than the paper's: the two capsules of each robot that come closest in the run.
        with warnings.catch_warnings():  # a tool slot that stays empty is all NaN
            warnings.simplefilter("ignore", RuntimeWarning)
            lowest = np.nanmin(matrix, axis=0)
        order = np.dstack(np.unravel_index(np.argsort(np.nan_to_num(lowest, nan=np.inf), axis=None), lowest.shape))[0]
        names_a = list(dict.fromkeys(str(caps_a[i]) for i, _ in order))[:2]
        names_b = list(dict.fromkeys(str(caps_b[j]) for _, j in order))[:2]
        names_a += names_a[:1] * (2 - len(names_a))
        names_b += names_b[:1] * (2 - len(names_b))
    link_pairs = [(a, b) for a in names_a for b in names_b]
    for ax, (la, lb) in zip(axes.flat, link_pairs):
        ia, ib = _capsule_index(list(caps_a), la), _capsule_index(list(caps_b), lb)
        if ia is None or ib is None:
            ax.set_title(f"{names[0]}.{la} / {names[1]}.{lb}: not in the model")
            continue
        values = matrix[:, ia, ib]
        ax.plot(run.t, values, lw=2, color="tab:blue")
        ax.axhline(0.0, color="tab:red", lw=1, label="contact (clearance 0)")
        if d_act > 0:
            ax.axhline(d_act, color="tab:green", lw=1, ls="--", label=f"d_act = {d_act:.0f} mm")
        k = int(np.nanargmin(values))
        ax.annotate(f"min {values[k]:.1f} mm", (run.t[k], values[k]), textcoords="offset points", xytext=(8, 8))
        ax.set_title(f"{names[0]}.{la} vs {names[1]}.{lb}")
        ax.set_ylabel("clearance (mm)")
        ax.grid(alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("time (s)")
    # The first panel with curves (a pair named for the KR6 may not be in another robot's model).
    labelled = [ax for ax in axes.flat if ax.get_legend_handles_labels()[0]]
    if labelled:
        labelled[0].legend(fontsize=8)
    fig.suptitle(f"{run.scenario.name} [{run.mode}]: capsule clearances")
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def profiles(run: "Run", path: Path) -> None:
    """Joint velocities and accelerations vs time with their limits (paper Fig. 10)."""
    names = _names(run)
    R = run.q.shape[0]
    fig = _figure((6 * R, 6.5))
    axes = fig.subplots(2, R, sharex=True, squeeze=False)
    for i in range(R):
        joints = run.scenario.robots[i].model.num_joints  # q is padded to the most joints of any robot
        colors = []
        for j in range(joints):
            (line,) = axes[0, i].plot(run.t, run.qd[i, :, j], lw=1.2, label=f"joint {j + 1}")
            axes[1, i].plot(run.t, run.qdd[i, :, j], lw=1.0, color=line.get_color())
            colors.append(line.get_color())
        for row, limit, unit in ((0, run.v_max[i], "rad/s"), (1, run.a_max[i], "rad/s²")):
            values = np.asarray(limit[:joints], dtype=float)
            # Each joint's own limit (a joint capped below the rest, as an iiwa7's joint 1, was drawn at the
            # largest), in the joint's colour; one black pair when they are all the same.
            same = bool(np.all(values == values[0]))
            for j in range(1 if same else joints):
                for sign in (1.0, -1.0):
                    axes[row, i].axhline(sign * values[j], color="k" if same else colors[j], ls="--", lw=0.8)
            axes[row, i].set_ylabel(("velocity" if row == 0 else "acceleration") + f" ({unit})")
            axes[row, i].grid(alpha=0.3)
        axes[0, i].set_title(f"robot {names[i]}")
        axes[1, i].set_xlabel("time (s)")
        axes[0, i].legend(fontsize=7, ncol=2)  # each robot its own joints (a 7-joint arm beside a 6-joint one)
    fig.suptitle(f"{run.scenario.name} [{run.mode}]: joint profiles (dashed: each joint's limits)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def snapshots(run: "Run", path: Path) -> None:
    """The capsule robots in 3-D at a few instants (paper Fig. 7); line width follows the radius."""
    items = sorted(run.snapshots.items())
    cols = min(3, len(items))
    rows = int(np.ceil(len(items) / cols))
    fig = _figure((4.6 * cols, 4.2 * rows))
    names = _names(run)
    for k, (index, robots) in enumerate(items):
        ax = fig.add_subplot(rows, cols, k + 1, projection="3d")
        for i, (segments, radii) in enumerate(robots):
            c = COLORS[i % len(COLORS)]
            for seg, r in zip(segments, radii):
                ax.plot(seg[:, 0], seg[:, 1], seg[:, 2], color=c, lw=max(1.0, 60 * r), alpha=0.55,
                        solid_capstyle="round")
            ax.plot([], [], color=c, lw=4, label=names[i])
        _obstacles_3d(ax, run)
        ax.set(xlim=(-0.3, 1.2), ylim=(-0.75, 0.75), zlim=(0.0, 1.1), title=f"t = {run.t[index]:.2f} s")
        ax.set_box_aspect((1.5, 1.5, 1.1))
        ax.view_init(elev=25, azim=-60)
        if k == 0:
            ax.legend(fontsize=8)
    fig.suptitle(f"{run.scenario.name} [{run.mode}]: capsule models")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
