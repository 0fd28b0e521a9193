"""Rings of KR6 whose goals come closer than the activation distance: do they finish?

Each sample puts N KR6 R700 sixx on a circle (radius 0.75-0.95 m) facing its centre, with random
tool-down start and goal poses (joint 1 turned by up to +-60 / +-50 degrees, joints 2 and 3 by a few
degrees), and keeps it when the planner accepts it (`recommended`, guard on) and at least one pair of
goals is 6-50 mm apart (inside d_act, outside the guard's margin). Every kept ring runs for at most
2500 cycles of 4 ms. Printed: how many finished, the median time of those that did, and the closest
any two robots came.

    PYTHONPATH=python python benchmarks/close_goal_rings.py --robots 5 --rings 30 --seed 2

(with the package installed, drop PYTHONPATH.) The suites of `ssvplan bench` do not sample such goals.
"""
from __future__ import annotations

import argparse
import json
import math

import numpy as np

import ssvplan

ELBOW_UP = np.radians([0, -75.26, 100.61, 0, 64.65, 0])  # README's first example: tool down, 450 mm out


def base(x: float, y: float, yaw_deg: float) -> np.ndarray:
    return ssvplan.pose_matrix([x, y, 0.0], ssvplan.rpy_matrix(0.0, 0.0, math.radians(yaw_deg)))


def goal_clearances(models, goals) -> list:
    """Every pair's clearance with each robot at its goal (the first cycle of a planner resting there)."""
    resting = ssvplan.Planner([ssvplan.PlannerRobot(m, g, g, v_max=3.0, a_max=15.0, name=f"R{k}")
                               for k, (m, g) in enumerate(zip(models, goals))],
                              ssvplan.PlannerSettings("paper"))
    resting.step()
    return [pair.clearance_m for pair in resting.diagnostics.pairs]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--robots", type=int, default=5)
    parser.add_argument("--rings", type=int, default=30)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--max-cycles", type=int, default=2500)
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    n = args.robots
    runs, sampled = [], 0
    while len(runs) < args.rings and sampled < 100 * args.rings:
        sampled += 1
        radius = rng.uniform(0.75, 0.95)
        models = [ssvplan.load_robot("kr6r700sixx", base_pose=base(radius * math.cos(2 * math.pi * k / n),
                                                                   radius * math.sin(2 * math.pi * k / n),
                                                                   180 + 360 * k / n)) for k in range(n)]
        starts = [ELBOW_UP + np.radians([rng.uniform(-60, 60), rng.uniform(-15, 5), rng.uniform(-10, 10), 0, 0, 0])
                  for _ in range(n)]
        goals = [ELBOW_UP + np.radians([rng.uniform(-50, 50), rng.uniform(-10, 15), rng.uniform(-10, 10), 0, 0, 0])
                 for _ in range(n)]
        try:
            planner = ssvplan.Planner([ssvplan.PlannerRobot(m, s, g, v_max=3.0, a_max=15.0, name=f"R{k}")
                                       for k, (m, s, g) in enumerate(zip(models, starts, goals))],
                                      ssvplan.PlannerSettings("recommended"))
        except ValueError:  # starts or goals in contact, or out of the guard's reach
            continue
        at_goals = goal_clearances(models, goals)
        if not any(0.006 < c < 0.05 for c in at_goals):
            continue
        closest = math.inf
        status = None
        cycles = 0
        while cycles < args.max_cycles and status != ssvplan.PlannerStatus.finished:
            status = planner.step()
            cycles += 1
            closest = min(closest, planner.diagnostics.min_clearance_m)
        runs.append({"finished": status == ssvplan.PlannerStatus.finished, "time_s": cycles * 0.004,
                     "closest_mm": 1000 * closest, "closest_goals_mm": 1000 * min(at_goals)})
    finished = [r for r in runs if r["finished"]]
    print(json.dumps({
        "robots": n, "rings": len(runs), "sampled": sampled, "finished": len(finished),
        "median_time_s": round(float(np.median([r["time_s"] for r in finished])), 3) if finished else None,
        "closest_mm": round(min(r["closest_mm"] for r in runs), 2) if runs else None,
        "closest_goals_mm": round(min(r["closest_goals_mm"] for r in runs), 2) if runs else None,
    }))


if __name__ == "__main__":
    main()
