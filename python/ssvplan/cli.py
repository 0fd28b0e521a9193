"""Command line of ssvplan: ``ssvplan demo`` and, as they land, ``run`` and ``bench``."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Optional, Sequence

import numpy as np

from . import __version__, min_clearance, segment_distance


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


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="ssvplan",
        description="Real-time collision avoidance between manipulators sharing a workspace.",
    )
    parser.add_argument("--version", action="version", version=f"ssvplan {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    demo = sub.add_parser("demo", help="distance queries between two capsule arms, written as JSON")
    demo.add_argument("--out", default="out/demo", help="output directory (default: out/demo)")
    demo.set_defaults(func=_demo)
    return parser


def main(argv: Optional[Sequence[str]] = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except (ValueError, RuntimeError, OSError) as error:
        print(f"ssvplan: error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
