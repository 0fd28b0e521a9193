#!/usr/bin/env bash
# Installs what ssvplan needs on Debian 12 (as root, or with sudo available) into the system and a
# virtual environment at .venv. Idempotent: a second run installs nothing new. Sourced by demo.sh and
# test.sh; run it alone to set up a development machine.
set -euo pipefail

SSVPLAN_SOURCE_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export SSVPLAN_SOURCE_ROOT
SSVPLAN_VENV="${SSVPLAN_VENV:-$SSVPLAN_SOURCE_ROOT/.venv}"
export SSVPLAN_VENV

DEBIAN_PACKAGES=(
  build-essential git pkg-config python3 python3-dev python3-venv
  libeigen3-dev liborocos-kdl-dev liburdfdom-dev libtomlplusplus-dev
  libgtest-dev libbenchmark-dev libfcl-dev
  libompl-dev  # optional: the coordination layer's OMPL strategy (SSVPLAN_WITH_OMPL)
  chromium  # the replay's browser test: headless Chromium with software WebGL (SwiftShader)
  clang-format  # the test command checks the C++ files' format (.clang-format)
)

missing=()
for package in "${DEBIAN_PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$package" 2>/dev/null | grep -q "install ok installed" || missing+=("$package")
done
if ((${#missing[@]})); then
  echo "== ssvplan: installing Debian packages: ${missing[*]}"
  SUDO=""
  [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

if [ ! -x "$SSVPLAN_VENV/bin/python" ]; then
  echo "== ssvplan: creating virtual environment $SSVPLAN_VENV"
  python3 -m venv "$SSVPLAN_VENV"
fi
# Build tools and test/run dependencies, all from PyPI (CMake 4.x, pybind11 3.x, scikit-build-core).
# meshcat: the viewer bundle inlined into replay.html (extra [replay]); pillow reads the browser test's
# screenshots; dask[distributed]: campaigns with --executor dask (extra [dask]); trimesh, scipy and
# pycollada (trimesh's DAE reader): ssvplan fit-capsules (extra [fit]) and its tests; atheris: the loader
# fuzz test. Optional for the package, installed here for the demo and the tests. tqdm: the progress bars
# (a runtime dependency). The test command's checks (extras [test] and [dev]): hypothesis fuzzes the
# scenario loader, pybind11-stubgen generates python/ssvplan/_core.pyi (scripts/stubs.sh) and mypy's
# stubtest checks it, ruff lints.
"$SSVPLAN_VENV/bin/python" -m pip install -q --disable-pip-version-check \
  "cmake>=3.20" ninja "pybind11>=3.0" "scikit-build-core>=0.10" numpy matplotlib pytest mpmath \
  "meshcat>=0.3.2" "dask[distributed]>=2024.1" pillow "trimesh>=4" "scipy>=1.9" "pycollada>=0.7" "atheris>=2.3" \
  "tqdm>=4.60" "hypothesis>=6.100" "pybind11-stubgen>=2.5" "mypy>=1.10" "ruff>=0.5"
export PATH="$SSVPLAN_VENV/bin:$PATH"
