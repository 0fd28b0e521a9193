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


class _Stop(Exception):
    pass


def _earlier_outputs(directory, names):
    directory.mkdir(parents=True, exist_ok=True)
    for name in [*names, "notes.txt"]:
        (directory / name).write_text("earlier\n")


def test_a_stopped_bench_tasks_leaves_no_earlier_report(tmp_path, monkeypatch):
    from ssvplan import bench

    _earlier_outputs(tmp_path, ["report.md", "makespan.png", "clearance.png", "skipped.txt"])

    def stops(args):
        raise _Stop()

    monkeypatch.setattr(bench, "_run_task", stops)
    with pytest.raises(_Stop):
        main(["bench", "tasks", "--count", "1", "--modes", "none", "--jobs", "1", "--out", str(tmp_path), "--quiet"])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["campaign.json", "notes.txt", "tasks.csv"]


def test_bench_tasks_all_layouts_removes_an_earlier_skipped_txt(tmp_path, monkeypatch):
    from ssvplan import bench

    monkeypatch.setattr(bench, "LAYOUTS", {name: bench.LAYOUTS[name] for name in ("paper", "facing700")})
    _earlier_outputs(tmp_path, ["skipped.txt"])
    assert main(["bench", "tasks", "--layout", "all", "--count", "1", "--modes", "none", "--jobs", "1",
                 "--out", str(tmp_path), "--quiet"]) == 0
    assert not (tmp_path / "skipped.txt").exists() and (tmp_path / "notes.txt").exists()
    assert (tmp_path / "facing700" / "report.md").exists()


def test_a_stopped_bench_cells_leaves_no_earlier_report(tmp_path, monkeypatch):
    from ssvplan import cells

    _earlier_outputs(tmp_path, ["report.md", "throughput.png", "waiting.png", "gantt.png"])

    def stops(args):
        raise _Stop()

    monkeypatch.setattr(cells, "_run_cell", stops)
    with pytest.raises(_Stop):
        main(["bench", "cells", "--count", "1", "--jobs", "1", "--out", str(tmp_path), "--quiet"])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cells.csv", "notes.txt"]


RUN_FILES = ["summary.json", "trajectory.npz", "trajectory.png", "distance.png", "profiles.png", "snapshots.png",
             "gantt.png", "replay.html"]


def test_run_removes_an_earlier_runs_files_before_it_starts(tmp_path, monkeypatch):
    from pathlib import Path

    from ssvplan import scenario

    def writes_the_summary_only(path, out, mode=None, **_):  # as --no-replay --no-figures
        Path(out).mkdir(parents=True, exist_ok=True)
        (Path(out) / "summary.json").write_text("{}\n")
        return {"mode": mode or "ssv"}

    paper = str(Path(__file__).parents[2] / "scenarios" / "paper_kr6r700.toml")
    _earlier_outputs(tmp_path, RUN_FILES)
    monkeypatch.setattr(scenario, "run_scenario", writes_the_summary_only)
    assert main(["run", paper, "--out", str(tmp_path), "--no-replay", "--no-figures", "--quiet"]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt", "summary.json"]


def test_a_stopped_run_all_leaves_no_earlier_modes(tmp_path, monkeypatch):
    from pathlib import Path

    from ssvplan import scenario

    def stops(*args, **kwargs):
        raise _Stop()

    paper = str(Path(__file__).parents[2] / "scenarios" / "paper_kr6r700.toml")
    _earlier_outputs(tmp_path, ["modes.json"])
    for mode in scenario.MODES:
        _earlier_outputs(tmp_path / mode, RUN_FILES)
    monkeypatch.setattr(scenario, "run_scenario", stops)
    with pytest.raises(_Stop):
        main(["run", paper, "--out", str(tmp_path), "--mode", "all", "--quiet"])
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(["notes.txt", *scenario.MODES])
    for mode in scenario.MODES:
        assert [p.name for p in (tmp_path / mode).iterdir()] == ["notes.txt"]
