"""The campaign commands' (bench tasks, bench cells, run, robots, replay) handling of user input and of
earlier outputs: errors name the flag and stop before anything runs."""

from __future__ import annotations

import pytest

from ssvplan.cli import main


@pytest.mark.parametrize("command", [["bench", "tasks"], ["bench", "cells"]])
@pytest.mark.parametrize("jobs", ["0", "-2"])
def test_jobs_below_one_is_refused(tmp_path, capsys, command, jobs):
    assert main([*command, "--count", "1", "--jobs", jobs, "--out", str(tmp_path / "out"), "--quiet"]) == 2
    assert f"jobs: must be >= 1, got {jobs}" in capsys.readouterr().err
    assert not (tmp_path / "out" / "report.md").exists()


def test_cells_run_a_mode_given_twice_once(tmp_path):
    import csv

    out = tmp_path / "cells"
    assert main(["bench", "cells", "--count", "1", "--jobs", "1", "--modes", "none,none", "--no-figures",
                 "--out", str(out), "--quiet"]) == 0
    with (out / "cells.csv").open() as f:
        rows = [(r["cell"], r["mode"]) for r in csv.DictReader(f)]
    assert rows == [("0", "none")]
    assert "| none | 1 |" in (out / "report.md").read_text()


@pytest.mark.parametrize("samples", ["0", "-5"])
def test_robots_refuses_fewer_than_one_sample(capsys, samples):
    assert main(["robots", "kr6r700sixx", "--samples", samples]) == 2
    captured = capsys.readouterr()
    assert f"--samples: must be >= 1, got {samples}" in captured.err and captured.out == ""


@pytest.mark.parametrize("mode", ["all", "zone_blocking"])
def test_run_refuses_set_mode_beside_mode(tmp_path, capsys, mode):
    from pathlib import Path

    scenario = Path(__file__).parents[2] / "scenarios" / "paper_kr6r700.toml"
    out = tmp_path / "out"
    assert main(["run", str(scenario), "--out", str(out), "--mode", mode, "--set", "mode=none", "--quiet"]) == 2
    assert f"--set mode=none: the mode is given with --mode ({mode})" in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.parametrize("setting, message", [
    ("guard=yes", "--set guard='yes': planner.guard: expected true or false, got 'yes'"),
    ("coordination_stall_s=-1", "--set coordination_stall_s=-1: planner: coordination_stall_s must be"),
])
def test_bench_tasks_names_the_set_argument(tmp_path, capsys, setting, message):
    assert main(["bench", "tasks", "--count", "1", "--out", str(tmp_path / "out"), "--quiet", "--set", setting]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("command", [["run", "scenarios/paper_kr6r700.toml"], ["bench", "tasks", "--count", "1"],
                                     ["bench", "cells", "--count", "1"]])
@pytest.mark.parametrize("below", [False, True])
def test_out_that_is_a_file_is_named(tmp_path, capsys, monkeypatch, command, below):
    from pathlib import Path

    monkeypatch.chdir(Path(__file__).parents[2])
    afile = tmp_path / "afile"
    afile.write_text("kept\n")
    out = afile / "sub" if below else afile
    assert main([*command, "--out", str(out), "--quiet"]) == 2
    assert f"--out: '{afile}' is a file, not a directory" in capsys.readouterr().err
    assert afile.read_text() == "kept\n"


def test_replay_of_a_text_file_says_it_is_not_a_trajectory(tmp_path, capsys):
    junk = tmp_path / "junk.npz"
    junk.write_text("not a trajectory\n")
    assert main(["replay", str(junk)]) == 2
    err = capsys.readouterr().err
    assert f"{junk}: not a trajectory.npz written by ssvplan" in err and "pickled" not in err
