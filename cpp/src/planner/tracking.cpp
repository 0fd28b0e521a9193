// Measured states: the first measurement synchronises the command with the robot (at start-up only when it
// lies outside the tracking tolerance of the start), later ones are compared with the command sent
// latency_cycles earlier; a robot that leaves the tracking tolerance is
// brought to rest from its measured state and holds until it is enabled again.
#include <cmath>

#include "planner_internal.hpp"

namespace ssvplan {

void Planner::Impl::read_measurement(int i, const RobotMeasurement* measurement) noexcept {
  Motion& robot = robots[static_cast<std::size_t>(i)];
  Tracking& tr = tracking[static_cast<std::size_t>(i)];
  tr.invalid = false;
  tr.error_rad = 0.0;
  if (measurement == nullptr || measurement->position.size() == 0) return;  // ideal tracking
  const JointVector& q = measurement->position;
  const JointVector& qd = measurement->velocity;
  const int n = robot.model.dof();
  if (q.size() != n || !q.allFinite() || (qd.size() != 0 && (qd.size() != n || !qd.allFinite()))) {
    tr.invalid = true;
    return;
  }
  // A joint outside its limits (by more than the tracking tolerance) is no state of the model: the
  // robot brakes, and a first measurement like that does not synchronise the command with it.
  const JointVector& tolerance = boxes[static_cast<std::size_t>(i)].tolerance;
  for (int j = 0; j < n; ++j)
    if (q[j] < robot.model.lower()[j] - tolerance[j] - 1e-9 || q[j] > robot.model.upper()[j] + tolerance[j] + 1e-9) {
      tr.invalid = true;
      return;
    }
  const bool has_velocity = qd.size() != 0;
  // A measured velocity beyond twice the joint's v_max is none the planner commanded, and braking from it
  // may take longer than the guard's braking model counts (kMaxBrakeCycles).
  for (int j = 0; has_velocity && j < n; ++j)
    if (!(std::abs(qd[j]) <= 2.0 * robot.v_max[j])) {
      tr.invalid = true;
      return;
    }
  if (tr.synchronise_if_outside) {
    tr.synchronise_if_outside = false;
    // Synchronising a first measurement within the tolerance moved the command off the start it was checked
    // at, by up to the tolerance, and the real robot could then be twice the tolerance from the start: 1.7 mm
    // into a table that the start kept 5.3 mm from (blind test). Within it, the command stays at the start
    // and the measurement is compared with it (the history holds the start) like every later one.
    for (int j = 0; j < n && !tr.synchronise; ++j)
      tr.synchronise = std::abs(q[j] - robot.filter.position()[j]) > tolerance[j];
  }
  if (tr.synchronise) {
    robot.filter.reset(q, has_velocity ? qd : robot.zero);
    for (JointVector& sent : tr.sent) sent = q;
    tr.synchronise = false;
    // The next latency_cycles measurements show the robot before a command from this state reached it: the
    // history filled with q is no command it was given, so they are not compared with it.
    tr.unchecked = settings.latency_cycles;
    obstacle_cache[static_cast<std::size_t>(i)].valid = false;  // the state jumped
    return;
  }
  if (tr.unchecked > 0) {
    --tr.unchecked;
    return;
  }
  const int index = (tr.head - settings.latency_cycles + internal::kHistory) % internal::kHistory;
  const JointVector& sent = tr.sent[static_cast<std::size_t>(index)];
  if (tr.fault) {  // the command follows the measured state while the robot is brought to rest
    follow_measurement(i, q, sent, has_velocity ? &qd : nullptr);
    return;
  }
  bool outside = false;
  for (int j = 0; j < n; ++j) {
    const double error = std::abs(q[j] - sent[j]);
    tr.error_rad = std::max(tr.error_rad, error);
    // A tolerance of 0 means "not checked": the guard then assumes exact tracking.
    outside = outside || (tolerance[j] > 0.0 && error > tolerance[j]);
  }
  if (!outside) return;
  tr.fault = true;
  follow_measurement(i, q, sent, has_velocity ? &qd : nullptr);
}

void Planner::Impl::follow_measurement(int i, const JointVector& measured, const JointVector& sent,
                                       const JointVector* velocity) noexcept {
  Motion& robot = robots[static_cast<std::size_t>(i)];
  if (settings.latency_cycles == 0) {  // the measurement answers the newest command: it is the state now
    robot.filter.reset(measured, velocity != nullptr ? *velocity : robot.filter.velocity());
    return;
  }
  // With latency the measurement answers an older command, and the commands since then were sent as they
  // are: the command moves by the robot's offset from the one it answers, keeping the motion since (set to
  // the measured state itself, it went back by latency_cycles of motion every cycle and swung between old
  // and new states for as long as the fault lasted). The next latency_cycles measurements answer commands
  // formed before this correction, so they are not read (one would count the same offset twice).
  // Kept within the band a measurement may lie in (the limits widened by the tolerance).
  const JointVector& tolerance = boxes[static_cast<std::size_t>(i)].tolerance;
  const JointVector moved = (robot.filter.position() + (measured - sent))
                                .cwiseMax(robot.model.lower() - tolerance)
                                .cwiseMin(robot.model.upper() + tolerance);
  robot.filter.reset(moved, robot.filter.velocity());
  tracking[static_cast<std::size_t>(i)].unchecked = settings.latency_cycles;
}

void Planner::Impl::record_command(int i) noexcept {
  Tracking& tr = tracking[static_cast<std::size_t>(i)];
  tr.head = (tr.head + 1) % internal::kHistory;
  tr.sent[static_cast<std::size_t>(tr.head)] = robots[static_cast<std::size_t>(i)].filter.position();
}

}  // namespace ssvplan
