"""How much of a layout's makespan can timing alone win? A coordination diagram on the paths of `none`.

    python benchmarks/time_scaling_bound.py --layout ceiling --count 300 --seed 1

For every conflicting task of the suite's sampler (`none` collides), each robot keeps the path `none`
drives (its joint trajectory alone) and may only wait on it or go on along it: a time scaling. A search
over the robots' progress along their paths (breadth first, every robot advancing by at most one sample
per step, no acceleration limit) finds the fewest steps from all starts to all goals through states
where every two robots are at least `--margin` apart, sampled every `--sample-cycles` cycles.

It reports how many conflicting tasks admit no such timing at all, and for the others the best
makespan against `none`'s. Both figures are optimistic for timing: the samples can miss a contact
between them (so fewer tasks are reported blocked than are), and stopping and starting cost nothing.
So "blocked" counts tasks that need paths other than `none`'s, at the least, and the ratio bounds from
below what any method that keeps `none`'s paths can reach (issue #12's makespan target is 1.3).

Layouts with up to three robots (the search visits up to (T / sample)^R states).
"""

from __future__ import annotations

import argparse
import itertools
from collections import deque
from typing import List, Optional, Sequence

import numpy as np

from ssvplan import _core, bench


def _paths(models: Sequence, task: dict, layout) -> Optional[List[np.ndarray]]:
    """Each robot's joint trajectory under `none` (cycle by cycle, up to its arrival), or None when `none`
    does not collide (no conflict)."""
    robots = [
        _core.PlannerRobot(m, task["start"][i], task["goal"][i], v_max=bench.V_MAX, a_max=bench.A_MAX, name=f"R{i}")
        for i, m in enumerate(models)
    ]
    planner = _core.Planner(robots, bench._settings("none", layout, {}))
    log = planner.run(int(bench.DURATION_S / bench.CYCLE_TIME_S), stop_when_finished=True)
    if np.min(log["min_clearance"]) >= 0.0:
        return None
    paths = []
    for i, model in enumerate(models):
        moving = np.nonzero(~log["at_goal"][:, i])[0]
        arrival = int(moving[-1]) + 1 if moving.size else 0
        paths.append(log["q"][: arrival + 1, i, : model.num_joints])
    return paths


def best_timing(models: Sequence, paths: Sequence[np.ndarray], margin: float, sample: int) -> Optional[float]:
    """Fewest steps through the coordination diagram over `none`'s makespan in steps; None = no timing."""
    samples = [np.unique(np.append(np.arange(0, len(p), sample), len(p) - 1)) for p in paths]
    capsules = [[m.capsules(p[k]) for k in s] for m, p, s in zip(models, paths, samples)]
    count = len(models)
    free = {}
    for a, b in itertools.combinations(range(count), 2):
        free[a, b] = np.array(
            [
                [_core.min_clearance(x[0], x[1], y[0], y[1]).clearance >= margin for y in capsules[b]]
                for x in capsules[a]
            ]
        )
    sizes = [len(s) for s in samples]

    def allowed(state) -> bool:
        return all(f[state[a], state[b]] for (a, b), f in free.items())

    start, goal = (0,) * count, tuple(n - 1 for n in sizes)
    if not allowed(start):
        return None
    moves = [m for m in itertools.product((0, 1), repeat=count) if any(m)]
    steps = {start: 0}
    queue = deque([start])
    while queue:
        state = queue.popleft()
        if state == goal:
            return steps[state] / (max(sizes) - 1)
        for move in moves:
            nxt = tuple(min(s + d, n - 1) for s, d, n in zip(state, move, sizes))
            if nxt not in steps and allowed(nxt):
                steps[nxt] = steps[state] + 1
                queue.append(nxt)
    return None


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--layout", default="ceiling", choices=sorted(bench.LAYOUTS))
    parser.add_argument("--robots", default="kr6r700sixx")
    parser.add_argument("--count", type=int, default=100)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--margin", type=float, default=0.005, help="m (default: the guard's 5 mm)")
    parser.add_argument("--sample-cycles", type=int, default=2, help="cycles between samples (default 2)")
    args = parser.parse_args()
    if args.count <= 0 or args.sample_cycles <= 0:
        raise SystemExit("--count and --sample-cycles must be > 0")
    layout = bench.LAYOUTS[args.layout]
    if len(layout.bases) > 3:
        raise SystemExit(f"--layout {args.layout}: {len(layout.bases)} robots; the search is for up to 3")
    models = bench._models(args.robots, layout)
    ratios, blocked, conflicting = [], 0, 0
    for task in bench.sample_tasks(args.robots, layout, args.count, args.seed):
        paths = _paths(models, task, layout)
        if paths is None:
            continue
        conflicting += 1
        ratio = best_timing(models, paths, args.margin, args.sample_cycles)
        if ratio is None:
            blocked += 1
        else:
            ratios.append(ratio)
    print(f"{args.layout} seed {args.seed}: {args.count} tasks, {conflicting} conflicting")
    share = 100 * blocked / max(1, conflicting)
    print(f"  no timing of none's paths keeps {1000 * args.margin:g} mm: {blocked} ({share:.1f} %)")
    if ratios:
        r = np.array(ratios)
        print(
            f"  the other {r.size}: best makespan / none median {np.median(r):.3f}, p90 {np.percentile(r, 90):.3f}, "
            f"<= 1.3 in {100 * np.mean(r <= 1.3):.1f} %"
        )


if __name__ == "__main__":
    main()
