#!/usr/bin/env bash
# Installs everything and runs the main job, writing its figures and summary under out/.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/setup.sh"
cd "$SSVPLAN_SOURCE_ROOT"
python -m pip install -q --disable-pip-version-check --no-build-isolation .
ssvplan demo --out out/demo
