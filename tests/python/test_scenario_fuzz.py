"""A short run of the scenario fuzzer (scripts/fuzz_scenarios.py; its long run does 10^6 inputs): every
edited scenario loads or raises a ScenarioError naming the field, and so do random bytes as a file."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

import ssvplan

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "fuzz_scenarios.py"


def _fuzzer():
    spec = importlib.util.spec_from_file_location("fuzz_scenarios", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_short_fuzz_run_finds_nothing(capsys):
    assert _fuzzer().main(["--runs", "300", "--seed", "1", "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "no other outcome" in out and " 0 loaded" not in out  # some edits keep the scenario valid


@pytest.mark.parametrize(
    "edit, message",
    [
        (lambda d: d.update(name=5), "name: expected a non-empty string"),
        (lambda d: d.update(planner=[1]), "planner: expected a table"),
        (lambda d: d.update(cycle_time_s=10**400), "cycle_time_s: expected a finite number"),
        (lambda d: d.update(robot=[]), "scenario: unknown field 'robot'"),
        (lambda d: d["robots"].__setitem__(0, "A"), r"robots\[0\]: expected a table"),
        (lambda d: d["robots"][0].update(model=7), r"robots\[0\] \('A'\).model: expected a non-empty string"),
        (lambda d: d["robots"][0].update(task_priority=2**40), "task_priority: expected an integer"),
        (lambda d: d["robots"][0].update(base_position_m=["0", 0, 0]), "base_position_m: expected 3 numbers"),
        (lambda d: d["robots"][0].update(base_rpy_deg=[True, 0, 0]), "base_rpy_deg: expected 3 numbers"),
        (lambda d: d["robots"][0].update(tool_capsule=[0.1]), "tool_capsule: expected a table"),
        (lambda d: d["robots"][0]["start"].update(tool=1), "start.tool: only 'down'"),
        (lambda d: d["robots"][0]["goal"].update(joints_deg=[0] * 6), "goal: give one of"),
        (lambda d: d["robots"][1].update(speed=1), r"robots\[1\]: unknown field 'speed'"),
        (lambda d: d["planner"].update(zone_min=[True, 0, 0]), "planner.zone_min: expected a list of numbers"),
        (lambda d: d["planner"].update(guard_max_evaluations=2**40), "planner.guard_max_evaluations: expected an int"),
        (lambda d: d.update(obstacles={"a": 1}), r"obstacles: expected a list of \[\[obstacles\]\] tables"),
        (lambda d: d.update(obstacles=[{"name": "t", "type": "sphere", "center_m": [0, 0, 2], "radius_m": 0.1}] * 2),
         r"obstacles\[1\] \('t'\).name: used twice"),
        (lambda d: d.update(zones=[5]), r"zones\[0\]: expected a table"),
        (lambda d: d.update(zones=[{"name": ""}]), r"zones\[0\].name: expected a non-empty string"),
        (lambda d: d.update(zones=[{"center_m": [0, 0, 1], "size_m": [1, 1, 1]}, {"name": "zone0"}]),
         r"zones\[1\] \('zone0'\).name: used twice"),
    ],
)
def test_wrong_types_name_the_field(edit, message):
    import tomllib

    data = tomllib.loads((SCRIPT.parents[1] / "scenarios" / "paper_kr6r700.toml").read_text())
    edit(data)
    with pytest.raises(ssvplan.ScenarioError, match=message):
        ssvplan.scenario.scenario_from_dict(data)


def test_a_file_that_is_not_utf8_is_a_scenario_error(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_bytes(b"name = '\xff'\n")
    with pytest.raises(ssvplan.ScenarioError, match="not valid TOML"):
        ssvplan.load_scenario(path)
