#!/usr/bin/env bash
# Installs everything and runs the main job: the source paper's two-KR6 scenario in every mode, plus the
# paper's literal settings and the two-robot cell with a table, a fixture rail and a fence, writing summary.json, trajectory.npz and the figures under out/paper/.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/setup.sh"
cd "$SSVPLAN_SOURCE_ROOT"
python -m pip install -q --disable-pip-version-check --no-build-isolation .
ssvplan run scenarios/paper_kr6r700.toml --out out/paper --mode all
# The paper's literal settings: react at contact, none of our additions.
ssvplan run scenarios/paper_kr6r700.toml --out out/paper/ssv_literal --mode ssv \
  --set activation_margin_m=0 --set lookahead_s=0 --set max_via_length_m=inf --set deadlock_swap_s=0 \
  --set slide_length_m=0 --set via_turn_rad=0 --set priority_rule=task_then_goal --set guard=false
# A cell: the same robots over a table with a fixture rail, and a fence (every mode).
ssvplan run scenarios/cell_table_fence.toml --out out/cell --mode all
python - <<'PY'
import json
from pathlib import Path

rows = []
for name in ["ssv", "ssv_literal", "none", "zone_blocking", "stop_and_wait"]:
    s = json.loads((Path("out/paper") / name / "summary.json").read_text())
    rows.append((name, s))
print("\n| mode | min clearance | pair | collision | makespan | path deviation A / B | step p99 |")
print("|---|---|---|---|---|---|---|")
for name, s in rows:
    makespan = f"{s['makespan_s']:.3f} s" if s["makespan_s"] is not None else "not reached"
    dev = " / ".join(f"{1000 * d:.0f} mm" for d in s["path_deviation_m"])
    print(f"| {name} | {1000 * s['min_clearance_m']:.1f} mm | {' / '.join(s['min_clearance_pair'])} | "
          f"{'yes' if s['collision'] else 'no'} | {makespan} | {dev} | {s['step_time_us']['p99']:.1f} µs |")
print("\nFigures and logs: out/paper/<mode>/")
print("\n| cell mode | min robot clearance | min obstacle clearance | obstacle pair | collision robot / obstacle | makespan |")
print("|---|---|---|---|---|---|")
for name in ["ssv", "none", "zone_blocking", "stop_and_wait"]:
    s = json.loads((Path("out/cell") / name / "summary.json").read_text())
    makespan = f"{s['makespan_s']:.3f} s" if s["makespan_s"] is not None else "not reached"
    print(f"| {name} | {1000 * s['min_clearance_m']:.1f} mm | {1000 * s['min_obstacle_clearance_m']:.1f} mm | "
          f"{' / '.join(s['min_obstacle_clearance_pair'])} | {'yes' if s['collision'] else 'no'} / "
          f"{'yes' if s['obstacle_collision'] else 'no'} | {makespan} |")
print("\nThe baselines (none, zone_blocking, stop_and_wait) do not avoid obstacles: their robot motions, and so\n"
      "their robot clearances and makespans, are the paper scenario's above.")
print("\nFigures, logs and replays: out/cell/<mode>/")
PY
# Robot programs: two KR6 exchanging parts through a shared fixture, three program cycles, every mode
# (interference_zones: the vendors' zone interlock), with the Gantt chart of each run.
ssvplan run scenarios/pick_place_2kr6.toml --out out/pick_place --mode all --no-replay
python - <<'PY'
import json
from pathlib import Path

print("\n| pick-and-place mode | throughput | programs completed | waiting A / B | min robot clearance | "
      "min obstacle clearance | collision robot / obstacle |")
print("|---|---|---|---|---|---|---|")
for name in ["ssv", "none", "zone_blocking", "stop_and_wait", "interference_zones"]:
    s = json.loads((Path("out/pick_place") / name / "summary.json").read_text())
    done = sum(bool(c) for c in s["program_completed"])
    print(f"| {name} | {s['throughput_per_hour']:.0f} cycles/h | {done}/{len(s['program_completed'])} | "
          f"{' / '.join(f'{w:.2f} s' for w in s['waiting_s'])} | {1000 * s['min_clearance_m']:.1f} mm | "
          f"{1000 * s['min_obstacle_clearance_m']:.1f} mm | {'yes' if s['collision'] else 'no'} / "
          f"{'yes' if s['obstacle_collision'] else 'no'} |")
print("\nFigures (gantt.png among them) and logs: out/pick_place/<mode>/")
PY
