// The program runner: a robot arriving at its target dwells, then applies the target's detach/attach
// (the workpiece takes the tool capsule's slot) and task priority, and moves on to the next target;
// after the last target of the list one cycle of the program is complete.
#include <limits>

#include "cell_internal.hpp"

namespace ssvplan {

void Cell::Impl::start_motion(int robot) noexcept {
  Run& run = runs[static_cast<std::size_t>(robot)];
  const ProgramTarget& t = run.program.targets[static_cast<std::size_t>(run.target)];
  planner.set_speed_override(robot, t.speed);
  // The construction checked every target as the robot moves to it; a goal the planner still refuses
  // (Rejected) is asked for again next cycle, never skipped.
  if (planner.set_goal(robot, t.joints) != PlannerStatus::Ok) return;
  run.ready = false;
  run.state = CellRobotState::Moving;
  run.best_goal_distance_m = std::numeric_limits<double>::infinity();
  run.no_progress_s = 0.0;
}

std::uint32_t Cell::Impl::motion_mask(int robot) const noexcept {
  const Run& run = runs[static_cast<std::size_t>(robot)];
  if (interlocks.empty()) return 0;
  const Interlock& il = interlocks[static_cast<std::size_t>(robot)];
  const std::size_t t = static_cast<std::size_t>(run.target);
  return run.cycle == 0 ? il.first_mask[t] : il.steady_mask[t];
}

void Cell::Impl::advance_program(int robot, double dt) noexcept {
  Run& run = runs[static_cast<std::size_t>(robot)];
  if (!run.has_program || run.state == CellRobotState::Done) return;
  if (run.state == CellRobotState::WaitingForZone) {
    run.waiting_s += dt;
    run.zone_waiting_s += dt;
    return;
  }
  if (run.state == CellRobotState::WaitingForTarget) {
    run.waiting_s += dt;
    return;
  }
  const RobotDiagnostics& rd = planner.diagnostics().robots[static_cast<std::size_t>(robot)];
  if (run.state == CellRobotState::Moving) {
    if (!rd.at_goal) {
      if (rd.waiting || rd.braking) run.waiting_s += dt;
      if (rd.goal_distance_m < run.best_goal_distance_m - kProgressM) {
        run.best_goal_distance_m = rd.goal_distance_m;
        run.no_progress_s = 0.0;
      } else {
        run.no_progress_s += dt;
      }
      return;
    }
    const ProgramTarget& t = run.program.targets[static_cast<std::size_t>(run.target)];
    run.state = CellRobotState::Dwelling;
    run.dwell_left_s = t.dwell_s;
    return;  // the dwell starts with the next cycle
  }
  // Dwelling
  if (run.dwell_left_s > 0.5 * dt) {
    run.dwell_left_s -= dt;
    if (run.dwell_left_s > 0.5 * dt) return;
  }
  const ProgramTarget& t = run.program.targets[static_cast<std::size_t>(run.target)];
  int priority = planner.task_priority(robot);
  if (t.detach) {
    const PlannerStatus s =
        run.has_tool ? planner.set_tool_capsule(robot, run.tool.p0, run.tool.p1, run.tool.radius)
                     : planner.set_tool_capsule(robot, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), 0.0);
    if (s != PlannerStatus::Ok) {  // refused by the guard: try again next cycle
      run.waiting_s += dt;
      return;
    }
    priority = run.base_priority;
  }
  if (t.attach) {
    if (planner.set_tool_capsule(robot, t.workpiece.p0, t.workpiece.p1, t.workpiece.radius) != PlannerStatus::Ok) {
      run.waiting_s += dt;
      return;
    }
    // The paper's rule: the robot holding a workpiece. Saturated: a base priority of INT_MAX stays (the
    // sum would overflow, undefined behaviour).
    priority = run.base_priority < std::numeric_limits<int>::max() ? run.base_priority + 1 : run.base_priority;
  }
  if (t.has_task_priority) priority = t.task_priority;
  planner.set_task_priority(robot, priority);
  ++run.target;
  if (run.target >= static_cast<int>(run.program.targets.size())) {
    run.target = 0;
    ++run.cycle;
    if (run.cycle_end_s.size() < run.cycle_end_s.capacity()) run.cycle_end_s.push_back(planner.diagnostics().time_s);
    if (run.cycle >= run.program.cycles) {
      run.state = CellRobotState::Done;
      return;
    }
  }
  run.ready = true;
  run.state = CellRobotState::WaitingForZone;  // until dispatch() starts the motion
}

}  // namespace ssvplan
