"""Figures of cell runs: the Gantt chart of one run (who moves, dwells, waits, holds a zone) and the suite's
throughput and waiting time per mode. Agg canvases only: the caller's matplotlib backend is not changed."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any, Dict, List, Sequence

import numpy as np

from .plots import COLORS, _figure

if TYPE_CHECKING:
    from .scenario import Run

_STATE_COLORS = {"moving": "tab:green", "dwelling": "tab:blue", "waiting_for_zone": "tab:red",
                 "waiting_for_target": "tab:purple", "done": "0.85", "held": "tab:orange"}


def _spans(values: np.ndarray) -> List[tuple]:
    """(start index, end index, value) of every run of equal values."""
    if values.size == 0:
        return []
    change = np.nonzero(np.diff(values))[0] + 1
    starts = np.concatenate([[0], change])
    ends = np.concatenate([change, [values.size]])
    return [(int(a), int(b), values[a]) for a, b in zip(starts, ends)]


def gantt_axes(ax: Any, t: np.ndarray, robots: Sequence[str], cell_state: np.ndarray, planner_waiting: np.ndarray,
               zone_names: Sequence[str], zone_holder: np.ndarray, title: str) -> None:
    """One row per robot (moving / dwelling / waiting for a zone / waiting for a clear target / held by the
    planner / done) and one per zone (coloured by its holder)."""
    from .programs import CELL_STATES

    rows = []
    dt = float(t[1] - t[0]) if t.size > 1 else 0.004
    for i, name in enumerate(robots):
        y = len(rows)
        rows.append(name)
        for a, b, value in _spans(cell_state[i]):
            state = CELL_STATES[int(value)]
            if state == "no_program":
                continue
            ax.broken_barh([(t[a], t[min(b, t.size - 1)] - t[a] + dt)], (y - 0.35, 0.7),
                           color=_STATE_COLORS.get(state, "0.5"), linewidth=0)
        if planner_waiting.size:
            for a, b, value in _spans(planner_waiting[i].astype(int)):
                if value:
                    ax.broken_barh([(t[a], t[min(b, t.size - 1)] - t[a] + dt)], (y - 0.12, 0.24), color="black",
                                   linewidth=0)
    for z, name in enumerate(zone_names):
        y = len(rows)
        rows.append(f"zone {name}")
        for a, b, value in _spans(zone_holder[z]):
            if value >= 0:
                ax.broken_barh([(t[a], t[min(b, t.size - 1)] - t[a] + dt)], (y - 0.35, 0.7),
                               color=COLORS[int(value) % len(COLORS)], linewidth=0)
                ax.text(0.5 * (t[a] + t[min(b, t.size - 1)]), y, robots[int(value)], ha="center", va="center",
                        fontsize=6)
    ax.set_yticks(range(len(rows)))
    ax.set_yticklabels(rows)
    ax.invert_yaxis()
    ax.set_xlabel("t [s]")
    ax.set_title(title, fontsize=9)
    from matplotlib.patches import Patch

    handles = [Patch(color=c, label=s.replace("_", " ")) for s, c in _STATE_COLORS.items() if s != "held"]
    handles.append(Patch(color="black", label="held by the planner"))
    # Beside the axes, not over them: inside, the legend hid the end of the bars (the last cycles and
    # "done").
    ax.legend(handles=handles, fontsize=7, loc="upper left", bbox_to_anchor=(1.005, 1.0), frameon=False)


def gantt(run: "Run", path: Path) -> None:
    """gantt.png of a cell run."""
    cell = run.cell
    fig = _figure((10, 1.2 + 0.5 * (len(run.scenario.robots) + len(cell["zone_names"]))))
    ax = fig.add_subplot(1, 1, 1)
    gantt_axes(ax, run.t, [r.name for r in run.scenario.robots], cell["cell_state"], cell["planner_waiting"],
               cell["zone_names"],
               cell["zone_holder"], f"{run.scenario.name} ({run.mode}): throughput "
               f"{cell['throughput_per_hour']:.0f} cycles/h")
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def suite_figures(rows: List[Dict[str, Any]], modes: Sequence[str], out: Path) -> None:
    """throughput.png and waiting.png: per mode, the distribution over the suite's cells."""
    for key, label, name in (("throughput_per_hour", "program cycles per hour (cell)", "throughput.png"),
                             ("waiting_s", "waiting time per robot [s]", "waiting.png")):
        fig = _figure((7, 3.5))
        ax = fig.add_subplot(1, 1, 1)
        data = [[float(r[key]) for r in rows if r["mode"] == m and r[key] == r[key]] for m in modes]
        ax.boxplot([d if d else [np.nan] for d in data], showfliers=True)
        ax.set_xticks(range(1, len(modes) + 1))
        ax.set_xticklabels(modes, fontsize=8)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        fig.tight_layout()
        fig.savefig(out / name, dpi=120)
