"""Command line of ssvplan: ``ssvplan demo`` and, as they land, ``run`` and ``bench``."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any, Optional, Sequence

import numpy as np

from . import __version__, min_clearance, segment_distance


def _seed(text: str) -> int:
    """--seed: a non-negative integer (numpy's generators take no negative seeds)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {value}")
    return value


def _out_dir(text: str) -> Path:
    """--out as a directory, or ValueError naming the flag when it (or a folder above it) is a file."""
    path = Path(text)
    for place in (path, *path.parents):
        if place.exists():
            if not place.is_dir():
                raise ValueError(f"--out: '{place}' is a file, not a directory")
            break
    return path


def _demo(args: argparse.Namespace) -> int:
    """Distance queries on two capsule 'arms' crossing each other, written as JSON."""
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    arm_a = np.array([[[0.0, 0.0, 0.4], [0.6, 0.0, 0.5]], [[0.6, 0.0, 0.5], [0.9, 0.1, 0.4]]])
    arm_b = np.array([[[0.9, 0.0, 0.4], [0.5, 0.05, 0.55]], [[0.5, 0.05, 0.55], [0.2, 0.3, 0.5]]])
    radii_a = np.array([0.08, 0.05])
    radii_b = np.array([0.08, 0.05])
    result = min_clearance(arm_a, radii_a, arm_b, radii_b)
    seg = segment_distance(arm_a[0, 0], arm_a[0, 1], arm_b[0, 0], arm_b[0, 1])
    summary = {
        "version": __version__,
        "min_clearance_m": result.clearance,
        "min_clearance_pair": list(result.pair),
        "direction": result.direction.tolist(),
        "first_links_distance_m": seg.distance,
    }
    (out / "demo.json").write_text(json.dumps(summary, indent=2) + "\n")
    print(json.dumps(summary, indent=2))
    return 0


def _overrides(items: Sequence[str]) -> dict:
    """--set KEY=VALUE planner overrides; VALUE is read as TOML (numbers, true/false, "strings", lists).
    KEY may be written as in the scenario file's table, planner.KEY."""
    import tomllib

    out = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ValueError(f"--set: expected KEY=VALUE, got '{item}'")
        key = key.strip().removeprefix("planner.")
        try:
            out[key.strip()] = tomllib.loads(f"v = {value.strip()}")["v"]
        except tomllib.TOMLDecodeError:
            out[key.strip()] = value.strip()
        except RecursionError:
            raise ValueError(f"--set {key.strip()}: the value is nested too deeply") from None
    return out


def _file_error(scenario: Any, modes: Sequence[Optional[str]]) -> Optional[str]:
    """The error of the first mode whose setup refuses the scenario as its file gives it, if any."""
    from .scenario import check_modes

    try:
        check_modes(scenario, modes)
    except ValueError as error:
        return str(error)
    return None


# What `run` writes into a mode's directory (scenario.run_scenario), and beside them with --mode all.
RUN_FILES = ("summary.json", "trajectory.npz", "trajectory.png", "distance.png", "profiles.png", "snapshots.png",
             "gantt.png", "replay.html")
RUN_ALL_FILES = ("modes.json",)


def _run(args: argparse.Namespace) -> int:
    from .programs import cell_modes
    from .scenario import ScenarioError, check_modes, json_safe, load_scenario, run_scenario

    out = _out_dir(args.out)
    scenario = load_scenario(args.scenario)
    modes = cell_modes(scenario) if args.mode == "all" else [args.mode] if args.mode else [None]
    overrides = _overrides(args.set)
    if args.mode and "mode" in overrides:  # --mode decides; the override would be dropped silently
        raise ValueError(f"--set mode={overrides['mode']}: the mode is given with --mode ({args.mode}) here; "
                         "use --mode alone")
    if modes == ["interference_zones"] and overrides.get("guard", False) is not False:
        # The interlock runs without avoidance and without the guard: the override was dropped silently.
        raise ValueError(f"--set guard={overrides['guard']!r}: mode interference_zones runs without the guard (the "
                         "zones alone sequence the robots)")
    # Every mode's setup errors before any output is written. One that the file alone does not cause is
    # reported as the overrides', not as the file's (an override may also fix what the file alone refuses).
    try:
        check_modes(scenario.with_overrides(overrides) if overrides else scenario, modes)
    except ValueError as error:
        if not overrides or _file_error(scenario, modes) == str(error):
            raise
        given = " ".join(f"{key}={value!r}" for key, value in overrides.items())
        raise ScenarioError(f"--set {given}: {str(error).removeprefix(f'{scenario.path}: ')}") from None
    from .executors import remove_outputs

    # An earlier run's files that this one may not rewrite (--no-replay, --no-figures, a stop, a scenario
    # without programs) would stay beside its summary.json.
    if len(modes) > 1:
        remove_outputs(out, RUN_ALL_FILES)
    for mode in modes:
        remove_outputs(out / mode if len(modes) > 1 else out, RUN_FILES)
    summaries = {}
    for mode in modes:
        target = out / mode if len(modes) > 1 else out
        summary = run_scenario(args.scenario, target, mode=mode, figures=not args.no_figures,
                               progress=not args.quiet and sys.stderr.isatty(), overrides=overrides,
                               replay=False if args.no_replay else None)
        summaries[summary["mode"]] = summary
        if not args.quiet:
            reached = "all goals reached" if all(summary["goal_reached"]) else "goal NOT reached"
            programs = [c for c in summary.get("program_completed", []) if c is not None]
            if programs:  # a cell: the programs are the goals (a robot at its last target may be a done one)
                reached = "every program completed" if all(programs) else "a program NOT completed"
            makespan = f"{summary['makespan_s']:.3f} s" if summary["makespan_s"] is not None else "-"
            print(
                f"{summary['mode']:>14}: min clearance {1000 * summary['min_clearance_m']:7.1f} mm "
                f"({' / '.join(summary['min_clearance_pair'] or ['-'])}), collision {summary['collision']}, "
                f"{reached}, makespan {makespan} -> {target}"
            )
            if "throughput_per_hour" in summary:
                print(f"{'':>14}  programs completed {sum(programs)}/{len(programs)}, throughput "
                      f"{summary['throughput_per_hour']:.0f} cycles/h, waiting "
                      f"{' / '.join(f'{w:.2f}' for w in summary['waiting_s'])} s")
    if len(modes) > 1:
        (out / "modes.json").write_text(json.dumps(json_safe(summaries), indent=2, allow_nan=False) + "\n")
    return 0


def _replay(args: argparse.Namespace) -> int:
    from .replay import write_replay_from_npz

    path = write_replay_from_npz(args.out_dir, max_frames=args.max_frames)
    if not args.quiet:
        print(f"{path} ({path.stat().st_size / 1e6:.1f} MB): open it in a browser, e.g. file://{path.resolve()}")
    return 0


def _bench_tasks(args: argparse.Namespace) -> int:
    from .bench import LAYOUTS, check_suite_options, run_suite
    from .executors import remove_outputs

    layouts = list(LAYOUTS) if args.layout == "all" else [args.layout]
    _out_dir(args.out)
    check_suite_options(args.count, args.modes.split(","), _overrides(args.set))  # what every layout would refuse
    remove_outputs(Path(args.out), ["skipped.txt"])  # an earlier run's; rewritten below if layouts are skipped
    if args.set and set(args.modes.split(",")) == {"none"}:
        print("ssvplan: --set changes no mode here: it applies to every mode but the reference none, the only "
              "mode run", file=sys.stderr)
    skipped = []
    for layout in layouts:
        out = Path(args.out) / layout if len(layouts) > 1 else Path(args.out)
        try:
            result = run_suite(args.robots, layout, args.count, args.seed, out, jobs=args.jobs,
                               modes=args.modes.split(","), progress=not args.quiet and sys.stderr.isatty(),
                               overrides=_overrides(args.set), executor=args.executor, scheduler=args.scheduler,
                               resume=args.resume)
        except (ValueError, RuntimeError) as error:  # RuntimeError: no feasible tasks in this layout
            if len(layouts) == 1:
                raise
            # 'all': a layout the robot cannot serve (out of reach, too close) is reported, the others run
            skipped.append(f"{layout}: {error}")
            print(f"ssvplan: layout {layout} skipped: {error}", file=sys.stderr)
            continue
        if not args.quiet:
            print(f"{layout}: {result['tasks']} tasks in {result['elapsed_s']:.1f} s -> {out / 'report.md'}")
            print((out / "report.md").read_text())
    if skipped:
        Path(args.out).mkdir(parents=True, exist_ok=True)
        (Path(args.out) / "skipped.txt").write_text("\n".join(skipped) + "\n")
        print(f"ssvplan: {len(skipped)} of {len(layouts)} layouts skipped (listed in {Path(args.out) / 'skipped.txt'})",
              file=sys.stderr)
        return 2  # the layouts that could run did; the status says that not all could
    return 0


# What run_cells writes beside cells.csv (cells.write_report, cell_plots.suite_figures, cells.gantt_cell).
CELL_REPORT_FILES = ("report.md", "throughput.png", "waiting.png", "gantt.png")


def _cells_written(path: Path, modes: int) -> int:
    """The cells whose rows (one per mode) are all in cells.csv."""
    import csv

    try:
        with path.open(newline="") as f:
            cells = [row.get("cell") for row in csv.DictReader(f)]
    except OSError:
        return 0
    return sum(1 for cell in set(cells) if cells.count(cell) == modes)


def _bench_cells(args: argparse.Namespace) -> int:
    from .cells import CELL_MODES, cell_robot, run_cells
    from .executors import Interrupted, remove_outputs

    if args.jobs is not None and args.jobs < 1:  # run_cells would take 0 for all cores
        raise ValueError(f"jobs: must be >= 1, got {args.jobs}")
    modes = list(dict.fromkeys(args.modes.split(",")))  # a mode given twice runs once, as in bench tasks
    out = _out_dir(args.out)
    # What run_cells refuses, before an earlier run's outputs go.
    cell_robot(args.robots)
    for mode in modes:
        if mode not in CELL_MODES:
            raise ValueError(f"modes: unknown mode '{mode}' (known: {', '.join(CELL_MODES)})")
    if args.count < 1:
        raise ValueError(f"count: must be >= 1, got {args.count}")
    # cells.csv is rewritten at once; the report and figures only at the end (the figures not with --no-figures):
    # an earlier run's must not stay beside other rows.
    remove_outputs(out, CELL_REPORT_FILES)
    try:
        result = run_cells(args.cell, args.count, args.seed, out, jobs=args.jobs, modes=modes,
                           progress=not args.quiet and sys.stderr.isatty(), figures=not args.no_figures,
                           robot=args.robots)
    except KeyboardInterrupt:
        raise Interrupted(f"interrupted: {_cells_written(out / 'cells.csv', len(modes))} of {args.count} cells "
                          f"written to {out / 'cells.csv'} (bench cells does not resume)") from None
    if not args.quiet:
        print(f"{args.cell}: {result['cells']} cells in {result['elapsed_s']:.1f} s -> {out / 'report.md'}")
        print(result["report"])
    return 0


def _add_bench_cells(bench_sub: "argparse._SubParsersAction") -> None:
    from .cells import CELL_KINDS, CELL_MODES

    cells = bench_sub.add_parser(
        "cells",
        help="seeded pick-and-place cells, every mode on the same cells: throughput, collisions, waiting",
        description="Samples COUNT seeded cells of a kind (robots at a shared table with fixtures, a fence and "
        "the floor, each running a pick-and-place program), runs every mode on each (a process pool) and "
        "writes cells.csv (one row per cell and mode), report.md, throughput.png, waiting.png and gantt.png "
        "into --out.",
    )
    cells.add_argument("--cell", default="facing2", choices=list(CELL_KINDS), help="cell kind (default facing2)")
    cells.add_argument("--robots", default="kr6r700sixx",
                       help="shipped robot name or description TOML for every robot of the cells; cells drawn for "
                       "the KR6 R700 are scaled by its reach (default kr6r700sixx)")
    cells.add_argument("--count", type=int, default=20, help="number of cells (default 20)")
    cells.add_argument("--seed", type=_seed, default=1, help="random seed (default 1)")
    cells.add_argument("--out", required=True, help="output directory")
    cells.add_argument("--jobs", type=int, default=None, help="worker processes (default: all cores)")
    cells.add_argument("--modes", default=",".join(CELL_MODES), help="comma-separated modes (default: all)")
    cells.add_argument("--no-figures", action="store_true", help="skip the figures")
    cells.add_argument("--quiet", action="store_true", help="no progress bar and no report on stdout")
    cells.set_defaults(func=_bench_cells)


def _bench_peers(args: argparse.Namespace) -> int:
    from .peers import run_peers

    report = run_peers(Path(args.out), quick=args.quick)
    if not args.quiet:
        print(report)
    return 0


def _package_paths(items: Sequence[str]) -> dict:
    """--package-path NAME=DIR pairs, for package://NAME/... mesh paths."""
    out = {}
    for item in items or []:
        name, sep, directory = item.partition("=")
        if not sep or not name.strip() or not directory.strip():
            raise ValueError(f"--package-path: expected NAME=DIR, got '{item}'")
        out[name.strip()] = Path(directory.strip())
    return out


def _fit_capsules(args: argparse.Namespace) -> int:
    from .fit_capsules import fit_urdf, format_table, write_description

    fit = fit_urdf(args.urdf, base_link=args.base_link, tip_link=args.tip_link,
                   package_paths=_package_paths(args.package_path), max_per_link=args.max_per_link)
    print(format_table(fit))
    out = write_description(fit, args.out, name=args.name)
    print(f"every capsule encloses its link's points: {fit.all_enclosed} -> {out}")
    return 0


def _add_fit_capsules(sub: "argparse._SubParsersAction") -> None:
    fit = sub.add_parser(
        "fit-capsules",
        help="fit capsules to a URDF's link meshes and primitives and write a robot description TOML",
        description="Reads the chain base -> tip of a URDF, fits to each link's collision geometry (visual if "
        "there is none; STL/OBJ/DAE meshes and box/cylinder/sphere primitives) the enclosing capsule of close "
        "to minimal volume, checks every vertex against it, prints a table per link and writes a description "
        "that ssvplan.load_robot reads. Needs pip install 'ssvplan[fit]'.",
    )
    fit.add_argument("urdf", help="URDF file")
    fit.add_argument("--out", required=True, help="description TOML to write, e.g. myrobot.toml")
    fit.add_argument("--base-link", help="first link of the chain (default: the URDF's root link)")
    fit.add_argument("--tip-link", help="tool frame link (default: the leaf below the most movable joints)")
    fit.add_argument("--max-per-link", type=int, choices=[1, 2], default=1,
                     help="2 allows two capsules for a link (L-shaped links) when that lowers the volume "
                     "by more than 20 %% (default 1)")
    fit.add_argument("--package-path", action="append", metavar="NAME=DIR",
                     help="resolve package://NAME/... mesh paths under DIR (repeatable)")
    fit.add_argument("--name", help="robot name written to the description (default: the URDF's)")
    fit.set_defaults(func=_fit_capsules)


def _robots(args: argparse.Namespace) -> int:
    from .robots import available_robots, robot_info

    if args.samples < 1:
        raise ValueError(f"--samples: must be >= 1, got {args.samples}")
    infos = [robot_info(name, samples=args.samples) for name in args.names or available_robots()]
    width = max([14] + [len(info.name) for info in infos])  # a brought robot's name can be longer
    print(f"{'robot':<{width}} {'joints':>6} {'reach mm':>9} {'datasheet':>9} {'IK':<8} {'capsules':>8}  description")
    for info in infos:
        sheet = f"{1000 * info.datasheet_reach_m:9.0f}" if info.datasheet_reach_m else f"{'-':>9}"
        print(f"{info.name:<{width}} {info.joints:>6} {1000 * info.reach_m:9.0f} {sheet} {info.ik_kind:<8} "
              f"{info.capsules:>8}  {info.title}")
    print("reach: largest distance of the tool frame from the first joint axis over random joint samples; "
          "datasheet: the vendor's figure (wrist centre for most arms)")
    return 0


def _add_robots(sub: "argparse._SubParsersAction") -> None:
    robots = sub.add_parser(
        "robots",
        help="list the shipped robots: joints, reach, IK kind",
        description="Lists the shipped robots (or the given names / description files) with their joint count, "
        "their reach (the largest distance of the tool frame from the first joint axis over seeded random "
        "joint samples within the limits) and the inverse kinematics used for them.",
    )
    robots.add_argument("names", nargs="*", help="robot names or description TOMLs (default: all shipped)")
    robots.add_argument("--samples", type=int, default=4000, help="joint samples for the reach (default 4000)")
    robots.set_defaults(func=_robots)


def build_parser() -> argparse.ArgumentParser:
    from .bench import LAYOUTS

    parser = argparse.ArgumentParser(
        prog="ssvplan",
        description="Real-time collision avoidance between manipulators sharing a workspace.",
    )
    parser.add_argument("--version", action="version", version=f"ssvplan {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    demo = sub.add_parser("demo", help="distance queries between two capsule arms, written as JSON")
    demo.add_argument("--out", default="out/demo", help="output directory (default: out/demo)")
    demo.set_defaults(func=_demo)
    run = sub.add_parser(
        "run",
        help="simulate a scenario TOML and write summary.json, trajectory.npz and figures",
        description="Simulates a scenario (ideal tracking) and writes summary.json, trajectory.npz "
        "(t, q, qd, qdd, TCP, clearance per capsule pair, capsules per robot, events), trajectory.png, "
        "distance.png, profiles.png, snapshots.png and replay.html (a 3-D replay to open in a browser) "
        "into --out.",
    )
    run.add_argument("scenario", help="scenario TOML file, e.g. scenarios/paper_kr6r700.toml")
    run.add_argument("--out", required=True, help="output directory (created if missing)")
    run.add_argument(
        "--mode",
        choices=["ssv", "none", "zone_blocking", "stop_and_wait", "interference_zones", "all"],
        help="planner mode (default: the scenario's); 'all' runs every mode into OUT/<mode>/ "
        "(interference_zones, the vendors' zone interlock, when the scenario has [[zones]])",
    )
    run.add_argument(
        "--set",
        action="append",
        metavar="KEY=VALUE",
        help="override a planner setting for every mode, e.g. --set lookahead_s=0 (repeatable)",
    )
    run.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    run.add_argument("--no-replay", action="store_true", help="skip replay.html (the 3-D replay)")
    run.add_argument("--quiet", action="store_true", help="no progress and no result line")
    run.set_defaults(func=_run)

    replay = sub.add_parser(
        "replay",
        help="rebuild OUT_DIR/replay.html (3-D replay, one offline HTML file) from OUT_DIR/trajectory.npz",
        description="Rebuilds the 3-D replay of a run from OUT_DIR/trajectory.npz alone: one self-contained "
        "HTML file (open it from disk in any browser; it needs no network) with the capsules, TCP traces, "
        "obstacles, the closest pair coloured by clearance, play/pause, a time slider, speed and the "
        "clearance curve.",
    )
    replay.add_argument("out_dir", help="a directory written by `ssvplan run` (holding trajectory.npz), or that file")
    replay.add_argument("--max-frames", type=int, default=2000,
                        help="at most this many 3-D frames; longer runs are subsampled (default 2000)")
    replay.add_argument("--quiet", action="store_true", help="do not print the path")
    replay.set_defaults(func=_replay)

    bench = sub.add_parser("bench", help="the randomized task suite and the peer comparison")
    bench_sub = bench.add_subparsers(dest="bench_command", required=True)
    tasks = bench_sub.add_parser(
        "tasks",
        help="seeded random multi-robot tasks, every mode on the same tasks, in parallel",
        description="Samples COUNT seeded tasks in a layout, runs every mode on each (a process pool over "
        "the machine's cores, or Dask) and writes tasks.csv, report.md, makespan.png and clearance.png into "
        "--out. tasks.csv grows as tasks finish, so a stopped campaign can go on with --resume.",
    )
    tasks.add_argument("--robots", default="kr6r700sixx", help="shipped robot name or description TOML")
    tasks.add_argument(
        "--layout",
        default="paper",
        choices=[*LAYOUTS, "all"],
        help="robot arrangement (paper = facing, 900 mm apart); 'all' runs every layout into OUT/<layout>/",
    )
    tasks.add_argument("--count", type=int, default=100, help="number of tasks (default 100)")
    tasks.add_argument("--seed", type=_seed, default=1, help="random seed (default 1)")
    tasks.add_argument("--out", required=True, help="output directory")
    tasks.add_argument("--jobs", type=int, default=None,
                       help="worker processes, or Dask workers of the LocalCluster (default: all cores)")
    tasks.add_argument("--executor", choices=["process", "dask"], default="process",
                       help="where tasks run: a process pool on this machine, or Dask (default: process)")
    tasks.add_argument("--scheduler", metavar="ADDRESS", default=None,
                       help="with --executor dask: an existing cluster's scheduler, e.g. "
                       "tcp://scheduler-host:8786 (default: a LocalCluster on 127.0.0.1)")
    tasks.add_argument("--resume", action="store_true",
                       help="keep the tasks already in OUT/tasks.csv (same campaign) and run only the rest")
    tasks.add_argument("--modes", default="ssv,none,zone_blocking,stop_and_wait",
                       help="comma-separated modes (none is always run: it defines conflicts)")
    tasks.add_argument("--set", action="append", metavar="KEY=VALUE",
                       help="override a planner setting of every mode but the reference none, e.g. --set lookahead_s=0")
    tasks.add_argument("--quiet", action="store_true", help="no progress bar and no report on stdout")
    tasks.set_defaults(func=_bench_tasks)
    _add_bench_cells(bench_sub)
    peers = bench_sub.add_parser(
        "peers",
        help="our distance, filter and FK side by side with coal, Ruckig and pinocchio (pip install .[bench])",
    )
    peers.add_argument("--out", required=True, help="output directory for peers.md and peers.json")
    peers.add_argument("--quick", action="store_true", help="fewer samples (a smoke run)")
    peers.add_argument("--quiet", action="store_true", help="do not print the table")
    peers.set_defaults(func=_bench_peers)
    _add_fit_capsules(sub)
    _add_robots(sub)
    return parser


def main(argv: Optional[Sequence[str]] = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except (ValueError, RuntimeError, OSError) as error:
        print(f"ssvplan: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as error:  # Ctrl-C: one line (a campaign's says what it kept), no traceback
        print(f"ssvplan: {error or 'interrupted'}", file=sys.stderr)
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
