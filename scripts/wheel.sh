#!/usr/bin/env bash
# Builds a manylinux wheel of ssvplan that bundles its shared libraries (KDL, urdfdom, console_bridge,
# tinyxml, toml++) with auditwheel and patchelf, then installs it into a fresh virtual environment of
# Debian's own Python and runs the paper scenario from it, away from the source and build trees.
# Writes the wheel to build/wheel/wheelhouse/ (or $SSVPLAN_WHEEL_DIR/wheelhouse/). Exits non-zero if
# anything fails.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/setup.sh"
cd "$SSVPLAN_SOURCE_ROOT"
OUT="${SSVPLAN_WHEEL_DIR:-$SSVPLAN_SOURCE_ROOT/build/wheel}"

echo "== ssvplan: wheel, repaired by auditwheel (patchelf rewrites the RPATHs)"
python -m pip install -q --disable-pip-version-check "auditwheel>=6" "patchelf>=0.17"
rm -rf "$OUT"
mkdir -p "$OUT/dist"
python -m pip wheel -q --disable-pip-version-check --no-build-isolation --no-deps -w "$OUT/dist" .
# Without --plat, auditwheel picks the most compatible manylinux tag that the wheel's glibc and
# libstdc++ symbols allow (built on Debian 12: manylinux_2_34; manylinux_2_35 with OMPL, whose bundled
# libraries need a newer libm).
auditwheel repair -w "$OUT/wheelhouse" "$OUT"/dist/ssvplan-*.whl
WHEEL="$(ls "$OUT"/wheelhouse/ssvplan-*manylinux*.whl)"
auditwheel show "$WHEEL"

echo "== ssvplan: the wheel in a fresh venv of Debian's Python, from an empty directory"
TRY="$(mktemp -d)"
trap 'rm -rf "$TRY"' EXIT
PYTHON=/usr/bin/python3
[ -x "$PYTHON" ] || PYTHON=python3
"$PYTHON" -m venv "$TRY/venv"
"$TRY/venv/bin/python" -m pip install -q --disable-pip-version-check "$WHEEL"
cp scenarios/paper_kr6r700.toml "$TRY/"
# The same run from the development install, for comparison.
python -m pip install -q --disable-pip-version-check --no-build-isolation .
ssvplan run scenarios/paper_kr6r700.toml --out "$TRY/reference" --mode ssv --no-figures --no-replay --quiet
(
  cd "$TRY"
  # A clean environment: no PYTHONPATH, no LD_LIBRARY_PATH, PATH without the development venv.
  env -i HOME="$HOME" PATH=/usr/bin:/bin SSVPLAN_SOURCE_ROOT="$SSVPLAN_SOURCE_ROOT" \
    "$TRY/venv/bin/python" -I - <<'PY'
import json
import os
import sys
from pathlib import Path

import ssvplan

source = os.environ["SSVPLAN_SOURCE_ROOT"]
summary = ssvplan.run_scenario("paper_kr6r700.toml", "out", mode="ssv", replay=False)
reference = json.loads(Path("reference/summary.json").read_text())
maps = Path("/proc/self/maps").read_text().splitlines()
mapped = sorted({line.split()[-1] for line in maps if line.split()[-1].startswith("/")})
from_source = [path for path in mapped if path.startswith(source)]
bundled = [path for path in mapped if "/ssvplan.libs/" in path]
system_copies = [path for path in mapped if any(name in Path(path).name for name in
                 ("orocos-kdl", "urdfdom", "console_bridge", "tinyxml", "tomlplusplus"))
                 and "/ssvplan.libs/" not in path]
print(f"ssvplan {ssvplan.__version__} from {Path(ssvplan.__file__).parent}")
print("bundled libraries loaded:", *[Path(p).name for p in bundled], sep="\n  ")
problems = []
if not Path(ssvplan.__file__).resolve().is_relative_to(Path(sys.prefix).resolve()):
    problems.append(f"ssvplan imported from {ssvplan.__file__}, not from the fresh venv")
if from_source:
    problems.append(f"files from the source or build tree are loaded: {from_source}")
if system_copies or len(bundled) < 4:
    problems.append(f"expected the bundled KDL/urdfdom/console_bridge/tinyxml/toml++, got {bundled}; "
                    f"system copies: {system_copies}")
for key in ("min_clearance_m", "collision", "goal_reached", "makespan_s", "min_clearance_pair"):
    if summary[key] != reference[key]:
        problems.append(f"{key}: wheel {summary[key]!r}, development install {reference[key]!r}")
print(f"paper scenario, ssv: min clearance {1000 * summary['min_clearance_m']:.1f} mm "
      f"({' / '.join(summary['min_clearance_pair'])}), collision {summary['collision']}, "
      f"makespan {summary['makespan_s']:.3f} s (figures: {', '.join(sorted(p.name for p in Path('out').glob('*.png')))})")
if problems:
    sys.exit("wheel check FAILED:\n  " + "\n  ".join(problems))
print("wheel check passed")
PY
)
echo "Wheel: $WHEEL"
