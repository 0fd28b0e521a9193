"""A short run of scripts/fuzz_loaders.py (atheris): every input ends in a model or a clean ValueError
naming the file. The long run (10^6 inputs) is `python scripts/fuzz_loaders.py`."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("atheris")
pytest.importorskip("trimesh")

ROOT = Path(__file__).resolve().parents[2]


def test_short_fuzz_run_of_the_loaders_finds_nothing(tmp_path):
    artifacts = tmp_path / "findings"
    result = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "fuzz_loaders.py"), "--runs", "2500", "--seed", "1",
         "--timeout", "20", "--artifacts", str(artifacts)],
        cwd=tmp_path, capture_output=True, text=True, timeout=240,
        # The script's work directory (tempfile.mkdtemp) then lies under tmp_path: libFuzzer ends the
        # process with exit(), so the script cannot remove it itself.
        env={**os.environ, "TMPDIR": str(tmp_path)},
    )
    findings = sorted(p.name for p in artifacts.glob("*")) if artifacts.exists() else []
    assert result.returncode == 0 and not findings, (findings, result.stderr[-3000:])
    # libFuzzer ends with "Done N runs in S second(s)" and the final stats. Both counts are read as
    # numbers and the message shows the end of the log: once, in a full suite run, the exact string
    # "Done 2500 runs" was missing from a clean run, and the truncated message did not say why.
    done = re.search(r"Done (\d+) runs", result.stderr)
    executed = re.search(r"stat::number_of_executed_units:\s*(\d+)", result.stderr)
    counts = [int(m.group(1)) for m in (done, executed) if m]
    assert counts and min(counts) >= 2500, result.stderr[-3000:]
