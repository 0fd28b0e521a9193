"""Ctrl-C of a campaign: one line saying what was kept, exit status 130, and no pool worker left."""

from __future__ import annotations

import csv
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest

import ssvplan


def _interrupt(command, csv_path: Path, rows: int):
    """Starts the command in its own process group, sends SIGINT to the group (as a terminal's Ctrl-C)
    once `rows` rows are in `csv_path`; returns (status, stderr, the workers it had)."""
    env = {**os.environ, "PYTHONPATH": str(Path(ssvplan.__file__).parents[1])}
    proc = subprocess.Popen([sys.executable, "-m", "ssvplan", *command], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env, start_new_session=True)
    try:
        deadline = time.monotonic() + 240
        while time.monotonic() < deadline and proc.poll() is None:
            if csv_path.is_file() and len(csv_path.read_text().splitlines()) > rows:
                break
            time.sleep(0.2)
        assert proc.poll() is None, proc.communicate()
        workers = psutil.Process(proc.pid).children(recursive=True)
        assert workers
        os.killpg(proc.pid, signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    return proc.returncode, err, workers


def test_ctrl_c_of_bench_tasks(tmp_path):
    status, err, workers = _interrupt(["bench", "tasks", "--count", "300", "--modes", "ssv", "--jobs", "2",
                                       "--out", str(tmp_path), "--quiet"], tmp_path / "tasks.csv", 4)
    assert status == 130, err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    match = re.fullmatch(r"ssvplan: interrupted: (\d+) of 300 tasks written to (.*); resume with the same command "
                         r"and --resume", err.strip())
    assert match and Path(match[2]) == tmp_path / "tasks.csv", err
    with (tmp_path / "tasks.csv").open() as f:
        assert len({r["task"] for r in csv.DictReader(f)}) == int(match[1]) >= 2
    _, alive = psutil.wait_procs(workers, timeout=20)
    assert not alive


@pytest.mark.parametrize("jobs", ["2"])
def test_ctrl_c_of_bench_cells(tmp_path, jobs):
    status, err, workers = _interrupt(["bench", "cells", "--count", "200", "--modes", "none", "--jobs", jobs,
                                       "--no-figures", "--out", str(tmp_path), "--quiet"], tmp_path / "cells.csv", 2)
    assert status == 130, err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    assert re.fullmatch(r"ssvplan: interrupted: \d+ of 200 cells written to .*cells.csv \(bench cells does not "
                        r"resume\)", err.strip()), err
    _, alive = psutil.wait_procs(workers, timeout=20)
    assert not alive
