"""The randomized task suite, small: honest invariants only (no tuned outcomes)."""

from __future__ import annotations

import csv

import pytest

from ssvplan.bench import LAYOUTS, run_suite
from ssvplan.cli import main


@pytest.fixture(scope="module")
def suite(tmp_path_factory):
    out = tmp_path_factory.mktemp("suite")
    result = run_suite("kr6r700sixx", "paper", 50, 7, out, jobs=2, progress=False)
    with (out / "tasks.csv").open() as f:
        rows = list(csv.DictReader(f))
    return out, result, rows


def test_files_and_rows(suite):
    out, result, rows = suite
    for name in ("tasks.csv", "report.md", "makespan.png", "clearance.png"):
        assert (out / name).stat().st_size > 0
    assert len(rows) == 50 * 4
    assert {r["mode"] for r in rows} == {"ssv", "none", "zone_blocking", "stop_and_wait"}
    assert "## Targets for `ssv`" in (out / "report.md").read_text()


def test_no_avoidance_collides_on_some_tasks(suite):
    _, _, rows = suite
    none = [r for r in rows if r["mode"] == "none"]
    assert any(r["collision"] == "True" for r in none)
    # 'conflict' is defined by the no-avoidance run.
    assert all((r["conflict"] == "True") == (r["collision"] == "True") for r in none)


def test_no_mode_exceeds_the_joint_limits(suite):
    _, _, rows = suite
    for r in rows:
        assert float(r["max_velocity_ratio"]) <= 1.0 + 1e-12
        assert float(r["max_acceleration_ratio"]) <= 1.0 + 1e-9


def test_ssv_with_the_guard_never_collides(suite):
    # The suite runs ssv with the guard: separation is guaranteed, so no task may collide, while `none`
    # collides on some of the same tasks (test_no_avoidance_collides_on_some_tasks).
    _, result, rows = suite
    ssv = [r for r in rows if r["mode"] == "ssv"]
    assert all(r["collision"] == "False" for r in ssv)
    assert min(float(r["min_clearance_m"]) for r in ssv) >= 0.005 - 1e-9
    assert result["table"]["ssv"]["collision_rate"] == 0.0


def test_every_layout_samples_tasks(tmp_path):
    for layout in LAYOUTS:
        result = run_suite("kr6r700sixx", layout, 3, 1, tmp_path / layout, jobs=1, progress=False, modes=["ssv"])
        assert result["tasks"] == 3


def test_cli_rejects_bad_input(tmp_path, capsys):
    assert main(["bench", "tasks", "--count", "0", "--out", str(tmp_path), "--quiet"]) == 2
    assert "count: must be >= 1" in capsys.readouterr().err
    assert main(["bench", "tasks", "--count", "2", "--out", str(tmp_path), "--quiet", "--set", 'guard="on"']) == 2
    assert "planner.guard: expected true or false" in capsys.readouterr().err
    assert main(["bench", "tasks", "--count", "2", "--out", str(tmp_path), "--quiet", "--set", "speed=3"]) == 2


def test_a_target_against_a_mode_not_run_says_not_run(tmp_path):
    run_suite("kr6r700sixx", "paper", 2, 7, tmp_path, jobs=1, progress=False, modes=["ssv"])
    report = (tmp_path / "report.md").read_text()
    assert "| median makespan ≥ 25 % below zone_blocking | not run | zone_blocking not run |" in report


def test_set_leaves_the_reference_none_alone(tmp_path):
    # Tasks 0-3 of seed 7 collide without avoidance; the guard would keep `none` apart if --set reached it.
    def rows(out):
        with (out / "tasks.csv").open() as f:
            return [{k: r[k] for k in ("task", "collision", "min_clearance_m", "makespan_s")}
                    for r in csv.DictReader(f) if r["mode"] == "none"]

    run_suite("kr6r700sixx", "paper", 2, 7, tmp_path / "plain", jobs=1, progress=False, modes=["none"])
    run_suite("kr6r700sixx", "paper", 2, 7, tmp_path / "set", jobs=1, progress=False, modes=["ssv"],
              overrides={"guard": True})
    assert rows(tmp_path / "set") == rows(tmp_path / "plain")
    assert all(r["collision"] == "True" for r in rows(tmp_path / "set"))
    report = (tmp_path / "set" / "report.md").read_text()
    assert "none defaults; ssv {'preset': 'recommended', 'guard': True}" in report
    assert "--set applies to every mode but the reference `none`" in report


def test_set_with_only_none_says_it_changes_nothing(tmp_path, capsys):
    assert main(["bench", "tasks", "--count", "1", "--modes", "none", "--set", "guard=true", "--jobs", "1",
                 "--out", str(tmp_path), "--quiet"]) == 0
    assert "--set changes no mode here" in capsys.readouterr().err
    assert "the only mode run: it changed nothing" in (tmp_path / "report.md").read_text()
