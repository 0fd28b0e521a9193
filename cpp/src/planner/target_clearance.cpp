// The program target clearance (PlannerSettings::program_target_clearance_m): a robot ready for its next
// motion starts it only once its next target keeps the clearance to every other robot's goal. Fixed
// capsules (RobotModel::capsule_fixed(): they rest on their mounting) take no part: no program could
// change their clearance.
#include <array>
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

std::uint32_t Cell::Impl::target_blockers(int robot, double& closest) noexcept {
  closest = std::numeric_limits<double>::infinity();
  const double needed = planner.settings().program_target_clearance_m;
  if (!(needed > 0.0)) return 0;
  const Run& run = runs[static_cast<std::size_t>(robot)];
  const RobotModel& model = planner.model(robot);
  RobotData& target = goal_data[static_cast<std::size_t>(robot)];
  // The tool it carries now is the one it carries at the target (attach and detach follow the dwell).
  forward_kinematics(model, target, run.program.targets[static_cast<std::size_t>(run.target)].joints);
  std::uint32_t blockers = 0;
  for (int j = 0; j < planner.robot_count(); ++j) {
    if (j == robot) continue;
    RobotData& goal = goal_data[static_cast<std::size_t>(j)];
    forward_kinematics(planner.model(j), goal, planner.goal(j));
    const double clearance = moving_clearance(model, target, planner.model(j), goal);
    if (clearance < closest) closest = clearance;
    if (clearance < needed) blockers |= std::uint32_t{1} << j;
  }
  return blockers;
}

std::uint32_t endless_waits(const std::array<std::uint32_t, kMaxRobots>& blockers, std::uint32_t waiting,
                            std::uint32_t fixed) noexcept {
  // The largest set of waiting robots each blocked only by members or by fixed robots: shrink the waiting
  // set by every robot with a blocker outside it (that blocker moves on, so the wait can end) until
  // nothing changes.
  std::uint32_t stuck = waiting;
  for (bool changed = true; changed;) {
    changed = false;
    for (int i = 0; i < kMaxRobots; ++i) {
      if ((stuck >> i & 1u) && (blockers[static_cast<std::size_t>(i)] & ~(stuck | fixed)) != 0) {
        stuck &= ~(std::uint32_t{1} << i);
        changed = true;
      }
    }
  }
  return stuck;
}

}  // namespace ssvplan
