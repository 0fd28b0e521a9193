"""The coordination layer's strategy setting: bound like the other settings, refused clearly when the
build has no OMPL, and with OMPL a crowded suite run that plans and never collides."""

from __future__ import annotations

import pytest

import ssvplan
from ssvplan.bench import run_suite
from ssvplan.scenario import ScenarioError, _check_setting_types

needs_ompl = pytest.mark.skipif(not ssvplan.has_ompl(), reason="ssvplan built without OMPL (SSVPLAN_WITH_OMPL=OFF)")


def test_the_strategy_is_a_bound_setting_with_rollouts_by_default():
    assert ssvplan.PlannerSettings().coordination_strategy == "rollouts"
    assert ssvplan.PlannerSettings("recommended").coordination_strategy == "rollouts"
    assert "coordination_strategy" in ssvplan.PlannerSettings.setting_names
    for name in ("rollouts", "ompl", "best"):
        assert ssvplan.PlannerSettings(coordination_strategy=name).coordination_strategy == name
    with pytest.raises(ValueError, match="coordination_strategy: expected 'rollouts', 'ompl' or 'best'"):
        ssvplan.PlannerSettings(coordination_strategy="rrt")
    # Scenario keys come from the bound settings.
    _check_setting_types({"coordination_strategy": "best"})
    with pytest.raises(ScenarioError, match="planner.coordination_strategy"):
        _check_setting_types({"coordination_strategy": 3})


def _robots():
    a = ssvplan.load_robot("kr6r700sixx")
    b = ssvplan.load_robot("kr6r700sixx", base_pose=[[-1, 0, 0, 1.2], [0, -1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])
    q = [0, -1.2, 1.7, 0, 1.1, 0]
    return [ssvplan.PlannerRobot(a, q, q, name="A"), ssvplan.PlannerRobot(b, q, q, name="B")]


@pytest.mark.skipif(ssvplan.has_ompl(), reason="built with OMPL: the strategy is available")
def test_without_ompl_the_strategy_is_refused_at_setup():
    with pytest.raises(ValueError, match="needs ssvplan built with OMPL"):
        ssvplan.Planner(_robots(), ssvplan.PlannerSettings("recommended", coordination_strategy="ompl"))


@needs_ompl
@pytest.mark.parametrize("strategy", ["ompl", "best"])
def test_a_crowded_suite_plans_and_never_collides(tmp_path, strategy):
    result = run_suite(
        "kr6r700sixx", "circle3", 12, 1, tmp_path, jobs=1, progress=False, modes=["ssv"],
        overrides={"coordination_strategy": strategy},
    )
    ssv = result["table"]["ssv"]
    assert ssv["collision_rate"] == 0.0
    assert ssv["clearance_p1_m"] >= 0.005 - 1e-9
    assert ssv["coord_requests_mean"] > 0, "no task stalled: the run shows nothing of the strategy"
