// The program target clearance (PlannerSettings::program_target_clearance_m): a robot ready for its next
// motion starts it only once its next target keeps the clearance to every other robot's goal. Fixed
// capsules (RobotModel::capsule_fixed(): they rest on their mounting) take no part: no program could
// change their clearance.
#include <limits>

#include "cell_internal.hpp"

namespace ssvplan {

namespace {

double moving_clearance(const RobotModel& model_a, const RobotData& a, const RobotModel& model_b,
                        const RobotData& b) noexcept {
  double low = std::numeric_limits<double>::infinity();
  for (int x = 0; x < a.capsule_count(); ++x) {
    if (model_a.capsule_fixed(x)) continue;
    for (int y = 0; y < b.capsule_count(); ++y) {
      if (model_b.capsule_fixed(y)) continue;
      const double c = capsule_clearance(a.capsules()[x], b.capsules()[y]).clearance;
      if (c < low) low = c;
    }
  }
  return low;
}

}  // namespace

bool Cell::Impl::target_clear(int robot) noexcept {
  const double needed = planner.settings().program_target_clearance_m;
  if (!(needed > 0.0)) return true;
  const Run& run = runs[static_cast<std::size_t>(robot)];
  const RobotModel& model = planner.model(robot);
  RobotData& target = goal_data[static_cast<std::size_t>(robot)];
  // The tool it carries now is the one it carries at the target (attach and detach follow the dwell).
  forward_kinematics(model, target, run.program.targets[static_cast<std::size_t>(run.target)].joints);
  for (int j = 0; j < planner.robot_count(); ++j) {
    if (j == robot) continue;
    RobotData& goal = goal_data[static_cast<std::size_t>(j)];
    forward_kinematics(planner.model(j), goal, planner.goal(j));
    if (moving_clearance(model, target, planner.model(j), goal) < needed) return false;
  }
  return true;
}

}  // namespace ssvplan
