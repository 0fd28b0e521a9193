// Goal blocking (PriorityRule::TaskThenGoalBlockingThenGoalDistance): how far each robot's goal pose
// intrudes into the paths of the others, so that the robot whose goal is in the way goes last.
#include <algorithm>

#include "planner_internal.hpp"

namespace ssvplan {

void Planner::Impl::compute_goal_blocking(int max_cycles) noexcept {
  // Every robot moved on its own from its current state to its goal (a copy of its filter, at most
  // max_cycles cycles), against every other robot resting at its goal. Per simulated cycle one FK and one
  // clearance query per other robot.
  for (int i = 0; i < robot_count(); ++i) {
    Motion& robot = robots[static_cast<std::size_t>(i)];
    GoalBlocking& gb = blocking[static_cast<std::size_t>(i)];
    forward_kinematics(robot.model, robot.scratch, robot.goal);
    gb.goal_capsule_count = robot.scratch.capsule_count();
    std::copy(robot.scratch.capsules(), robot.scratch.capsules() + gb.goal_capsule_count, gb.goal_capsules.begin());
    gb.blocking_m = 0.0;
  }
  for (int j = 0; j < robot_count(); ++j) {
    Motion& mover = robots[static_cast<std::size_t>(j)];
    DynamicNonlinearFilter& sim = mover.predicted;
    sim = mover.filter;
    for (int k = 0; k <= max_cycles; ++k) {
      forward_kinematics(mover.model, mover.scratch, sim.position());
      for (int i = 0; i < robot_count(); ++i) {
        if (i == j) continue;
        GoalBlocking& resting = blocking[static_cast<std::size_t>(i)];
        // Only a clearance below margin - blocking can raise the blocking: pairs above that limit (with 1 nm
        // to spare for the rounding of the two subtractions) are not evaluated, and the result is the same.
        double clearance = 0.0;
        if (min_clearance_value(resting.goal_capsules.data(), static_cast<std::size_t>(resting.goal_capsule_count),
                                mover.scratch.capsules(), static_cast<std::size_t>(mover.scratch.capsule_count()),
                                clearance, settings.activation_margin_m - resting.blocking_m + 1e-9) == Result::Ok)
          resting.blocking_m = std::max(resting.blocking_m, settings.activation_margin_m - clearance);
      }
      if (sim.status() == FilterStatus::Arrived && sim.position() == mover.goal) break;
      sim.step(mover.goal, mover.zero);
    }
  }
}

}  // namespace ssvplan
