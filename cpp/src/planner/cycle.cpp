// The cycle: it composes the rules (tracking, sensing, deadlock, the mode's rule, the filters, the guard)
// into update() and step(), and fills the diagnostics and the per-robot status.
#include <cassert>
#include <chrono>

#include "planner_internal.hpp"

namespace ssvplan {

PlannerStatus Planner::update(const CycleInput& input, CycleOutput& output) noexcept {
  return impl_->run_cycle(&input, output);
}

PlannerStatus Planner::step() noexcept { return impl_->run_cycle(nullptr, impl_->output); }

PlannerStatus Planner::Impl::run_cycle(const CycleInput* input, CycleOutput& out) noexcept {
  const auto started = std::chrono::steady_clock::now();
  CycleDiagnostics& diag = diagnostics;
  const int n = robot_count();

  // 0. Measurements, and the robots that can only brake this cycle.
  for (int i = 0; i < n; ++i) {
    read_measurement(i, input != nullptr ? &input->robots[static_cast<std::size_t>(i)] : nullptr);
    const Tracking& tr = tracking[static_cast<std::size_t>(i)];
    Motion& robot = robots[static_cast<std::size_t>(i)];
    robot.forced_brake = !robot.enabled || tr.fault || tr.invalid;
  }

  // 1. Forward kinematics of the current command, lookahead, progress.
  for (int i = 0; i < n; ++i) {
    Motion& robot = robots[static_cast<std::size_t>(i)];
    if (forward_kinematics(robot.model, robot.data, robot.filter.position()) != Result::Ok) {
      diag.status = PlannerStatus::ErrorInvalidInput;
      out.status = diag.status;
      return diag.status;
    }
    if (settings.lookahead_s > 0.0) extrapolate(i);
    RobotDiagnostics& rd = diag.robots[static_cast<std::size_t>(i)];
    rd = RobotDiagnostics{};
    rd.goal_distance_m = (robot.data.tool_pose().translation() - robot.goal_position).norm();
    rd.tracking_error_rad = tracking[static_cast<std::size_t>(i)].error_rad;
    robot.reference = robot.goal;
    robot.displacement.setZero();
    update_progress(i, rd.goal_distance_m);
    rd.stalled_s = progress[static_cast<std::size_t>(i)].stalled_s;
    rd.goal_blocking_m = blocking[static_cast<std::size_t>(i)].blocking_m;
    priority_inputs[static_cast<std::size_t>(i)] = {robot.task_priority,
                                                    rd.goal_distance_m,
                                                    robot.fixed_rank,
                                                    false,
                                                    blocking[static_cast<std::size_t>(i)].blocking_m,
                                                    kMaxRobots};
  }
  resolve_deadlock();
  coordinate(input == nullptr);

  diag.obstacle_queries = 0;
  // 2. Clearances: robot pairs (every capsule) and robots against the obstacles.
  const bool pair_conflict = sense_pairs();
  const bool obstacle_conflict = sense_obstacles();

  // 3./4. References: the goals, modified by the mode's rule.
  rank_robots(settings.priority_rule, priority_inputs.data(), n, rank);
  for (int i = 0; i < n; ++i) diag.robots[static_cast<std::size_t>(i)].rank = rank[static_cast<std::size_t>(i)];
  bool ik_failed = false;
  switch (settings.mode) {
    case PlannerMode::Ssv:
      if (pair_conflict || obstacle_conflict) plan_ssv(pair_conflict, ik_failed);
      break;
    case PlannerMode::StopAndWait:
      if (pair_conflict) plan_stop_and_wait();
      break;
    case PlannerMode::ZoneBlocking: plan_zone_blocking(); break;
    case PlannerMode::None: break;
  }
  for (int i = 0; i < n; ++i) {
    Motion& robot = robots[static_cast<std::size_t>(i)];
    if (robot.speed_override > 0.0 || robot.forced_brake) continue;
    robot.reference = stopping_point(robot.filter.position(), robot.filter.velocity(), robot.filter.a_max())
                          .cwiseMax(robot.model.lower())
                          .cwiseMin(robot.model.upper());
    diag.robots[static_cast<std::size_t>(i)].waiting = true;
  }

  // 5. Filters: each reference is a point to reach and rest at (reference velocity 0), as in the paper:
  // a via point recomputed every cycle from the current position must pull the robot, not be chased.
  // Robots that may not move (disabled, faulted, invalid measurement) brake.
  std::array<bool, kMaxRobots> braking{};
  for (int i = 0; i < n; ++i) {
    Motion& robot = robots[static_cast<std::size_t>(i)];
    robot.before = robot.filter;
    if (robot.forced_brake) {
      robot.filter.brake();
      braking[static_cast<std::size_t>(i)] = true;
      continue;
    }
    if (is_error(robot.filter.step(robot.reference, robot.zero))) {
      for (int k = 0; k <= i; ++k)  // leave the state unchanged
        robots[static_cast<std::size_t>(k)].filter = robots[static_cast<std::size_t>(k)].before;
      diag.status = PlannerStatus::ErrorInvalidInput;
      out.status = diag.status;
      return diag.status;
    }
  }

  // 6. Guard: commanded only what every robot can still brake from.
  diag.guard_evaluations = 0;
  const std::array<bool, kMaxRobots> forced = braking;
  if (settings.guard) guard(braking);

  // 7. Status, diagnostics, the commands.
  bool all_at_goal = true;
  bool avoiding = false;
  bool fault = false;
  out.robot_count = n;
  for (int i = 0; i < n; ++i) {
    Motion& robot = robots[static_cast<std::size_t>(i)];
    RobotDiagnostics& rd = diag.robots[static_cast<std::size_t>(i)];
    const Tracking& tr = tracking[static_cast<std::size_t>(i)];
    const FilterStatus fs = robot.filter.status();
    rd.filter_status = fs;
    rd.braking = braking[static_cast<std::size_t>(i)] && !forced[static_cast<std::size_t>(i)];
    rd.at_goal = fs == FilterStatus::Arrived && robot.filter.position() == robot.goal;
    progress[static_cast<std::size_t>(i)].at_goal = rd.at_goal;
    if (tr.invalid) {
      rd.status = RobotStatus::Error;
    } else if (tr.fault) {
      rd.status = RobotStatus::TrackingError;
    } else if (!robot.enabled) {
      rd.status = RobotStatus::Disabled;
    } else if (rd.braking) {
      rd.status = RobotStatus::Braking;
    } else if (rd.waiting) {
      rd.status = RobotStatus::Waiting;
    } else if (rd.modified) {
      rd.status = RobotStatus::Avoiding;
    } else if (rd.at_goal) {
      rd.status = RobotStatus::Arrived;
    } else {
      rd.status = RobotStatus::Moving;
    }
    fault |= is_error(rd.status);
    if (robot.enabled) all_at_goal &= rd.at_goal;
    avoiding |= rd.modified || rd.waiting || rd.braking;
    record_command(i);
    RobotCommand& command = out.robots[static_cast<std::size_t>(i)];
    command.position = robot.filter.position();
    command.velocity = robot.filter.velocity();
    command.acceleration = robot.filter.acceleration();
    command.status = rd.status;
  }

  ++cycle;
  diag.cycle = cycle;
  diag.time_s = static_cast<double>(cycle) * settings.cycle_time_s;
  diag.status = fault         ? PlannerStatus::Fault
                : ik_failed   ? PlannerStatus::IkFailed
                : avoiding    ? PlannerStatus::Avoiding
                : all_at_goal ? PlannerStatus::Finished
                              : PlannerStatus::Ok;
  out.status = diag.status;
  // Without the time step() waited for the coordination worker (simulation with a fixed latency only).
  diag.step_time_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count() - coordination.waited_s;
  return diag.status;
}

void Planner::update_kinematics() noexcept {
  for (Impl::Motion& robot : impl_->robots) forward_kinematics(robot.model, robot.data, robot.filter.position());
}

namespace {
/// An accessor's index, checked in debug builds: its precondition is 0 <= index < size (planner.hpp).
std::size_t at(int index, std::size_t size) noexcept {
  assert(index >= 0 && static_cast<std::size_t>(index) < size && "ssvplan::Planner accessor: index out of range");
  static_cast<void>(size);
  return static_cast<std::size_t>(index);
}
}  // namespace

int Planner::robot_count() const noexcept { return impl_->robot_count(); }
int Planner::pair_count() const noexcept { return static_cast<int>(impl_->pairs.size()); }
int Planner::obstacle_count() const noexcept { return impl_->obstacle_count(); }
const PlannerSettings& Planner::settings() const noexcept { return impl_->settings; }
const std::string& Planner::robot_name(int robot) const noexcept {
  return impl_->robots[at(robot, impl_->robots.size())].name;
}
const std::string& Planner::obstacle_name(int obstacle) const noexcept {
  return impl_->obstacles[at(obstacle, impl_->obstacles.size())].name;
}
const Obstacle& Planner::obstacle(int obstacle) const noexcept {
  return impl_->obstacles[at(obstacle, impl_->obstacles.size())].shape;
}
const RobotModel& Planner::model(int robot) const noexcept {
  return impl_->robots[at(robot, impl_->robots.size())].model;
}
RobotStatus Planner::robot_status(int robot) const noexcept {
  return impl_->diagnostics.robots[at(robot, impl_->robots.size())].status;
}
bool Planner::enabled(int robot) const noexcept { return impl_->robots[at(robot, impl_->robots.size())].enabled; }
int Planner::task_priority(int robot) const noexcept {
  return impl_->robots[at(robot, impl_->robots.size())].task_priority;
}
double Planner::speed_override(int robot) const noexcept {
  return impl_->robots[at(robot, impl_->robots.size())].speed_override;
}
const JointVector& Planner::position(int robot) const noexcept {
  return impl_->robots[at(robot, impl_->robots.size())].filter.position();
}
const JointVector& Planner::velocity(int robot) const noexcept {
  return impl_->robots[at(robot, impl_->robots.size())].filter.velocity();
}
const JointVector& Planner::acceleration(int robot) const noexcept {
  return impl_->robots[at(robot, impl_->robots.size())].filter.acceleration();
}
const JointVector& Planner::reference(int robot) const noexcept {
  return impl_->robots[at(robot, impl_->robots.size())].reference;
}
const JointVector& Planner::goal(int robot) const noexcept {
  return impl_->robots[at(robot, impl_->robots.size())].goal;
}
const JointVector& Planner::v_max(int robot) const noexcept {
  return impl_->robots[at(robot, impl_->robots.size())].v_max;
}
const JointVector& Planner::a_max(int robot) const noexcept {
  return impl_->robots[at(robot, impl_->robots.size())].filter.a_max();
}
const RobotData& Planner::data(int robot) const noexcept { return impl_->robots[at(robot, impl_->robots.size())].data; }
const CycleDiagnostics& Planner::diagnostics() const noexcept { return impl_->diagnostics; }
const double* Planner::pair_clearances(int pair) const noexcept {
  return impl_->pair_matrix(at(pair, impl_->pairs.size()));  // computed on the first read after a cycle
}

}  // namespace ssvplan
