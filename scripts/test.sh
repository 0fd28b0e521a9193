#!/usr/bin/env bash
# Installs everything and runs every test: C++ build + ctest, the same tests under ASan+UBSan, the
# installed-package example, the Python package and pytest. Exits non-zero if anything fails.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/setup.sh"
cd "$SSVPLAN_SOURCE_ROOT"
JOBS="${SSVPLAN_JOBS:-$(nproc)}"
PYBIND11_DIR="$(python -m pybind11 --cmakedir)"

echo "== ssvplan: C++ build and tests (Release, -Wall -Wextra -Wpedantic -Werror)"
cmake -S . -B build/release -G Ninja -DCMAKE_BUILD_TYPE=Release -DSSVPLAN_BUILD_TESTS=ON \
  -DSSVPLAN_BUILD_EXAMPLES=ON -DSSVPLAN_WARNINGS_AS_ERRORS=ON -Dpybind11_DIR="$PYBIND11_DIR"
cmake --build build/release -j "$JOBS"
ctest --test-dir build/release --output-on-failure -j "$JOBS"
./build/release/examples/example_controller_loop --no-pacing

echo "== ssvplan: C++ tests under AddressSanitizer + UndefinedBehaviorSanitizer"
cmake -S . -B build/sanitize -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DSSVPLAN_BUILD_TESTS=ON \
  -DSSVPLAN_SANITIZE=ON -DSSVPLAN_INSTALL=OFF
cmake --build build/sanitize -j "$JOBS"
ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 \
  ctest --test-dir build/sanitize --output-on-failure -j "$JOBS"

echo "== ssvplan: install, then build and run a consumer against the installed package"
rm -rf build/install build/consumer
cmake --install build/release --prefix build/install
cmake -S examples/installed_consumer -B build/consumer -G Ninja -DCMAKE_PREFIX_PATH="$SSVPLAN_SOURCE_ROOT/build/install"
cmake --build build/consumer -j "$JOBS"
./build/consumer/ssvplan_consumer

echo "== ssvplan: Python package and pytest"
python -m pip install -q --disable-pip-version-check --no-build-isolation .
# Run from the tests directory so that the installed package, not the source tree, is imported.
python -m pytest -c pyproject.toml --rootdir . tests/python
