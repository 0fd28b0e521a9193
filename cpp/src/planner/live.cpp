// Live changes from the controller: goal (joints or tool pose), task priority, tool capsule, speed
// override, enable. Each is noexcept, allocates nothing and takes effect from the next cycle.
#include <cmath>

#include "planner_internal.hpp"
#include "ssvplan/solve_ik.hpp"

namespace ssvplan {

namespace {

bool valid_robot(const Planner& planner, int robot) noexcept { return robot >= 0 && robot < planner.robot_count(); }

}  // namespace

PlannerStatus Planner::set_goal(int robot, const JointVector& goal) noexcept {
  Impl& impl = *impl_;
  if (!valid_robot(*this, robot)) return PlannerStatus::ErrorInvalidInput;
  Impl::Motion& r = impl.robots[static_cast<std::size_t>(robot)];
  if (goal.size() != r.model.dof() || !goal.allFinite() || (goal.array() < r.model.lower().array()).any() ||
      (goal.array() > r.model.upper().array()).any())
    return PlannerStatus::ErrorInvalidInput;
  // A goal closer to an obstacle than the construction allows (guard_margin_m + guard_escape_m with the
  // guard, contact without) is Rejected: the guard could never let the robot come to rest there. Holding
  // where the command is (a goal equal to it) is always possible, however close that is.
  forward_kinematics(r.model, r.scratch, goal);
  if (goal != r.filter.position() && impl.goal_near_obstacle(robot, r.scratch)) return PlannerStatus::Rejected;
  r.goal = goal;
  r.last_valid_reference = goal;
  ++impl.coordination_robots[static_cast<std::size_t>(robot)].goal_version;  // a result in flight is stale
  impl.coordination.goal_request = impl.settings.coordination && impl.settings.coordination_on_goal;
  impl.form_goal(robot);
  // A new goal is a new task: no stall carried over (it would trigger a false deadlock boost).
  Impl::Progress& pr = impl.progress[static_cast<std::size_t>(robot)];
  pr = Impl::Progress{};
  if (impl.boosted == robot) impl.boosted = -1;
  // A new goal in zone-blocking mode: conservatively ask for the zone again, waiting where it is.
  Impl::Zone& zone = impl.zones[static_cast<std::size_t>(robot)];
  zone.needs_zone = impl.settings.mode == PlannerMode::ZoneBlocking;
  zone.zone_done = false;
  zone.entered_zone = false;
  zone.border = r.filter.position();
  if (impl.settings.priority_rule == PriorityRule::TaskThenGoalBlockingThenGoalDistance)
    impl.compute_goal_blocking(impl.settings.goal_blocking_max_cycles);
  return PlannerStatus::Ok;
}

PlannerStatus Planner::set_goal_pose(int robot, const Eigen::Isometry3d& tool_pose_world) noexcept {
  Impl& impl = *impl_;
  if (!valid_robot(*this, robot) || !tool_pose_world.matrix().allFinite()) return PlannerStatus::ErrorInvalidInput;
  Impl::Motion& r = impl.robots[static_cast<std::size_t>(robot)];
  const IkResult ik =
      solve_ik(r.model, r.scratch, tool_pose_world, r.filter.position(), r.ik_solution, impl.settings.goal_ik);
  if (ik.status == IkStatus::ErrorInvalidInput) return PlannerStatus::ErrorInvalidInput;
  if (ik.status != IkStatus::Converged) return PlannerStatus::IkFailed;
  return set_goal(robot, r.ik_solution);
}

PlannerStatus Planner::set_task_priority(int robot, int task_priority) noexcept {
  if (!valid_robot(*this, robot)) return PlannerStatus::ErrorInvalidInput;
  impl_->robots[static_cast<std::size_t>(robot)].task_priority = task_priority;
  return PlannerStatus::Ok;
}

PlannerStatus Planner::set_tool_capsule(int robot, const Eigen::Vector3d& p0, const Eigen::Vector3d& p1,
                                        double radius) noexcept {
  Impl& impl = *impl_;
  if (!valid_robot(*this, robot) || !p0.allFinite() || !p1.allFinite() || !std::isfinite(radius) || radius < 0.0)
    return PlannerStatus::ErrorInvalidInput;
  Impl::Motion& r = impl.robots[static_cast<std::size_t>(robot)];
  // With the tool changed: the capsules now, the goal's capsules and its pairs' activations and
  // clearances, and the obstacle clearances, formed again.
  const auto tool_changed = [&]() {
    forward_kinematics(r.model, r.data, r.filter.position());
    forward_kinematics(r.model, r.scratch, r.goal);
    impl.measure_goal_pairs(robot);
    impl.measure_goal_obstacles(robot);
    impl.obstacle_cache[static_cast<std::size_t>(robot)].valid = false;
    return PlannerStatus::Ok;
  };
  if (radius == 0.0) {
    r.model.clear_tool_capsule();
    return tool_changed();
  }
  if (r.model.link_capsule_count() >= kMaxCapsules) return PlannerStatus::ErrorInvalidInput;
  const bool had_tool = r.model.has_tool_capsule();
  const Capsule previous = r.model.capsule_local(r.model.link_capsule_count());
  // Refused (nothing changed) beyond kMaxCoordinate.
  if (!r.model.try_set_tool_capsule(Capsule{p0, p1, radius})) return PlannerStatus::ErrorInvalidInput;
  if (impl.settings.guard && !(impl.immediate_clearance(robot) >= impl.settings.guard_margin_m)) {
    if (had_tool)
      r.model.try_set_tool_capsule(previous);
    else
      r.model.clear_tool_capsule();
    forward_kinematics(r.model, r.data, r.filter.position());
    return PlannerStatus::Rejected;
  }
  return tool_changed();
}

PlannerStatus Planner::set_speed_override(int robot, double fraction) noexcept {
  Impl& impl = *impl_;
  if (!valid_robot(*this, robot) || !(fraction >= 0.0 && fraction <= 1.0)) return PlannerStatus::ErrorInvalidInput;
  Impl::Motion& r = impl.robots[static_cast<std::size_t>(robot)];
  r.speed_override = fraction;
  // a_max stays: braking (and so the guard's proof of the last cycle) is unchanged. 0 holds the robot
  // (the cycle gives it its stopping point), so the filter keeps a positive limit.
  const double scale = fraction > 0.0 ? fraction : 1.0;
  r.filter.set_limits(scale * r.v_max, r.filter.a_max());
  return PlannerStatus::Ok;
}

PlannerStatus Planner::set_enabled(int robot, bool enabled) noexcept {
  Impl& impl = *impl_;
  if (!valid_robot(*this, robot)) return PlannerStatus::ErrorInvalidInput;
  Impl::Motion& r = impl.robots[static_cast<std::size_t>(robot)];
  Impl::Tracking& tr = impl.tracking[static_cast<std::size_t>(robot)];
  if (enabled && (!r.enabled || tr.fault)) {
    // After a tracking error, or where a joint's tracking is not checked (tolerance 0: the robot may have
    // been moved while disabled), the next measurement is where the robot really is. A robot that was only
    // disabled and kept within the tolerance goes on from its command: synchronising it with a measurement
    // (noisy, and with latency an old one) would move the command off the robot instead.
    const JointVector& tolerance = impl.boxes[static_cast<std::size_t>(robot)].tolerance;
    if (tr.fault || (tolerance.array() <= 0.0).any()) tr.synchronise = true;
    tr.fault = false;
    impl.progress[static_cast<std::size_t>(robot)] = Impl::Progress{};
  }
  r.enabled = enabled;
  return PlannerStatus::Ok;
}

}  // namespace ssvplan
