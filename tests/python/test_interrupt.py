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

import pytest

import ssvplan


def _group(pgid: int) -> "list[int]":
    """The live processes of process group `pgid` (Linux /proc; zombies, already ended, left out)."""
    members = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
        except OSError:
            continue
        fields = stat[stat.rindex(")") + 2:].split()  # after "pid (comm) ": state, ppid, pgrp, ...
        if int(fields[2]) == pgid and fields[0] != "Z":
            members.append(int(entry.name))
    return members


def _wait_until_gone(pgid: int, timeout: float) -> "list[int]":
    deadline = time.monotonic() + timeout
    while _group(pgid) and time.monotonic() < deadline:
        time.sleep(0.2)
    return _group(pgid)


def _interrupt(command, csv_path: Path, rows: int):
    """Starts the command in its own process group, sends SIGINT to the group (as a terminal's Ctrl-C)
    once `rows` rows are in `csv_path`; returns (status, stderr, the process group, which held workers)."""
    env = {**os.environ, "PYTHONPATH": str(Path(ssvplan.__file__).parents[1])}
    # Ctrl-C's default disposition in the command, as on a terminal: a test run started in the background
    # (`cmd &` in a script, nohup) hands its children SIGINT ignored, and Python then keeps it ignored.
    proc = subprocess.Popen([sys.executable, "-m", "ssvplan", *command], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env, start_new_session=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        deadline = time.monotonic() + 240
        while time.monotonic() < deadline and proc.poll() is None:
            if csv_path.is_file() and len(csv_path.read_text().splitlines()) > rows:
                break
            time.sleep(0.2)
        assert proc.poll() is None, proc.communicate()
        workers = [pid for pid in _group(proc.pid) if pid != proc.pid]  # the pool's, in its process group
        assert workers
        os.killpg(proc.pid, signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()  # reaps it and closes the pipes
    return proc.returncode, err, proc.pid


def test_ctrl_c_of_bench_tasks(tmp_path):
    status, err, group = _interrupt(["bench", "tasks", "--count", "300", "--modes", "ssv", "--jobs", "2",
                                       "--out", str(tmp_path), "--quiet"], tmp_path / "tasks.csv", 4)
    assert status == 130, err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    match = re.fullmatch(r"ssvplan: interrupted: (\d+) of 300 tasks written to (.*); resume with the same command "
                         r"and --resume", err.strip())
    assert match and Path(match[2]) == tmp_path / "tasks.csv", err
    with (tmp_path / "tasks.csv").open() as f:
        assert len({r["task"] for r in csv.DictReader(f)}) == int(match[1]) >= 2
    assert not _wait_until_gone(group, 20)


@pytest.mark.parametrize("jobs", ["2"])
def test_ctrl_c_of_bench_cells(tmp_path, jobs):
    status, err, group = _interrupt(["bench", "cells", "--count", "200", "--modes", "none", "--jobs", jobs,
                                       "--no-figures", "--out", str(tmp_path), "--quiet"], tmp_path / "cells.csv", 2)
    assert status == 130, err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    assert re.fullmatch(r"ssvplan: interrupted: \d+ of 200 cells written to .*cells.csv \(bench cells does not "
                        r"resume\)", err.strip()), err
    assert not _wait_until_gone(group, 20)
