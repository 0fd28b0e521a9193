// The ssv rule (source paper, section 2): the lower-priority robot of a conflicting pair gets the via
// point P + l tau, away from the other robot; an obstacle is a robot that never yields; if the prediction
// shows the gap would not grow, the higher-priority robot modifies too.
#include <algorithm>
#include <cmath>
#include <limits>

#include "planner_internal.hpp"
#include "ssvplan/solve_ik.hpp"

namespace ssvplan {

namespace {

/// l = k |d_act - clearance| with the worse of the current and the lookahead clearance, capped.
double via_length_of(const PlannerSettings& s, double activation_m, double clearance_m, double lookahead_m) noexcept {
  return std::min(s.max_via_length_m, via_length(s.via_gain, activation_m, std::min(clearance_m, lookahead_m)));
}

}  // namespace

void Planner::Impl::keep_off_obstacles(int i) noexcept {
  // A robot squeezed between a robot and an obstacle is not pushed into the obstacle: the part of the
  // displacement towards an obstacle it is near is removed (twice, for a corner between two). "Near" is
  // read on the capsules the tool's displacement moves: a capsule only the first joint moves (a base
  // column 40 mm above the floor) turns about the vertical axis whatever the tool does, and reading it
  // kept a floor robot from ever yielding downwards.
  Motion& robot = robots[static_cast<std::size_t>(i)];
  const ObstacleContact& contact = contacts[static_cast<std::size_t>(i)];
  const ObstacleCache& cache = obstacle_cache[static_cast<std::size_t>(i)];
  const double near = std::max(2.0 * settings.activation_margin_m, 0.02);
  std::array<bool, kMaxObstacles> is_near{};
  std::array<Eigen::Vector3d, kMaxObstacles> away{};
  for (int o = 0; o < obstacle_count(); ++o) {
    const std::size_t oo = static_cast<std::size_t>(o);
    is_near[oo] = contact.clearance[oo] < near;
    away[oo] = contact.direction[oo];
    if (!is_near[oo] || !internal::moved_by_first_joint_only(robot.model, contact.capsule[oo])) continue;
    // The closest capsule the displacement moves: exact where its lower bound this cycle is below near.
    double best = std::numeric_limits<double>::infinity();
    for (int k = 0; k < robot.data.capsule_count(); ++k) {
      if (!robot.capsule_moves(k) || internal::moved_by_first_joint_only(robot.model, k)) continue;
      if (!(cache.now[cache_entry(k, o)] < near)) continue;
      const ClearanceResult r = capsule_obstacle_clearance(robot.data.capsules()[k], obstacles[oo].shape);
      ++diagnostics.obstacle_queries;
      if (r.clearance < best) {
        best = r.clearance;
        away[oo] = r.direction;
      }
    }
    is_near[oo] = best < near;
  }
  for (int pass = 0; pass < 2; ++pass)
    for (int o = 0; o < obstacle_count(); ++o) {
      if (!is_near[static_cast<std::size_t>(o)]) continue;
      const double into = robot.displacement.dot(away[static_cast<std::size_t>(o)]);
      if (into < 0.0) robot.displacement -= into * away[static_cast<std::size_t>(o)];
    }
}

bool Planner::Impl::ik_to_displaced(int i, RobotDiagnostics& diag) noexcept {
  Motion& robot = robots[static_cast<std::size_t>(i)];
  Eigen::Isometry3d target = robot.data.tool_pose();
  target.translation() += robot.displacement;
  IkOptions options = settings.ik;
  if (settings.via_turn_rad > 0.0) {
    // Towards the goal's orientation, by at most via_turn_rad (a rotation in the world frame); the IK
    // then solves for that orientation, not the seed's.
    Eigen::AngleAxisd turn(robot.goal_rotation * target.linear().transpose());
    if (turn.angle() > settings.via_turn_rad) turn.angle() = settings.via_turn_rad;
    target.linear() = turn.toRotationMatrix() * target.linear();
    if (options.mode == IkMode::PositionHoldSeedOrientation) options.mode = IkMode::Pose;
  }
  diag.via_point = target.translation();
  const IkResult ik = solve_ik(robot.model, robot.scratch, target, robot.filter.position(), robot.via, options);
  diag.ik_status = ik.status;
  diag.ik_iterations += ik.iterations;
  if (ik.status == IkStatus::Converged) {
    robot.reference = robot.via;
    robot.last_valid_reference = robot.via;
    return true;
  }
  robot.reference = robot.last_valid_reference;
  return false;
}

void Planner::Impl::plan_ssv(bool any_pair_conflict, bool& ik_failed) noexcept {
  const int n = robot_count();
  std::array<bool, kMaxRobots> leaving_now{};  // heading straight for its goal between activation and release
  // Robot pairs: the lower-priority robot of every conflicting pair yields along tau.
  for (std::size_t p = 0; p < pairs.size(); ++p) {
    PairDiagnostics& pd = diagnostics.pairs[p];
    if (!pd.conflict) continue;
    const int a = pairs[p].first;
    const int b = pairs[p].second;
    const bool a_higher = rank[static_cast<std::size_t>(a)] < rank[static_cast<std::size_t>(b)];
    const int low = a_higher ? b : a;
    const Eigen::Vector3d tau_low = low == a ? pd.direction : Eigen::Vector3d(-pd.direction);
    Motion& yielding = robots[static_cast<std::size_t>(low)];
    yielding.displacement +=
        via_length_of(settings, activation_of_pair(p), pd.clearance_m, pd.lookahead_clearance_m) * tau_low;
    if (settings.slide_length_m > 0.0) {
      // Slide past the other robot towards the goal: the part of the goal direction across tau.
      const Eigen::Vector3d to_goal = yielding.goal_position - yielding.data.tool_pose().translation();
      const Eigen::Vector3d across = to_goal - to_goal.dot(tau_low) * tau_low;
      const double length = across.norm();
      if (length > 1e-9) yielding.displacement += std::min(settings.slide_length_m, length) / length * across;
    }
    diagnostics.robots[static_cast<std::size_t>(low)].yielded = true;
    diagnostics.robots[static_cast<std::size_t>(low)].modified = true;
  }
  // Obstacles never yield: a robot too close to one moves away from it.
  for (int i = 0; i < n; ++i) {
    Motion& robot = robots[static_cast<std::size_t>(i)];
    ObstacleContact& contact = contacts[static_cast<std::size_t>(i)];
    RobotDiagnostics& rd = diagnostics.robots[static_cast<std::size_t>(i)];
    bool leaving = false;  // released from an obstacle's activation, not yet from its release clearance
    for (int o = 0; o < obstacle_count(); ++o) {
      const double c = contact.clearance[static_cast<std::size_t>(o)];
      const double activation = obstacle_activation(i, o);
      if (!contact.engaged[static_cast<std::size_t>(o)]) continue;
      // The guard alone keeps such a capsule off the obstacle (its margin does not depend on this rule).
      // A via point for the tool cannot move such a capsule away from an obstacle, only turn it about the
      // first joint, and the IK of such a push failed for ever in a corner of the joint space.
      if (internal::moved_by_first_joint_only(robot.model, contact.capsule[static_cast<std::size_t>(o)])) continue;
      if (!(c < activation)) {
        // Between the activation and the release (sensing): on towards the goal's position in a straight
        // line, not back onto the joint line that met the obstacle; within one lead of it, released.
        leaving = true;
        continue;
      }
      const Eigen::Vector3d& away = contact.direction[static_cast<std::size_t>(o)];
      robot.displacement += via_length_of(settings, activation, c, c) * away;  // no lookahead to obstacles
      if (settings.slide_length_m > 0.0) {  // slide over or round it towards the goal, as past a robot
        const Eigen::Vector3d to_goal = robot.goal_position - robot.data.tool_pose().translation();
        const Eigen::Vector3d across = to_goal - to_goal.dot(away) * away;
        const double length = across.norm();
        if (length > 1e-9) robot.displacement += std::min(settings.slide_length_m, length) / length * across;
      }
      rd.modified = true;
      rd.obstacle_conflict = true;
    }
    // Leaving: only a robot nothing else steers (no pair yield, no obstacle below its activation, no
    // retreat or plan of the coordination layer) and that has a slide; released within one lead of the
    // goal's position, where the lead comes to nothing against a near obstacle's face, or where its IK
    // fails (below), so that the robot follows its goal's joint motion as before.
    const bool steered = coordination.retreat_robot == i ||
                         (coordination.waypoint_count > 0 && coordination.path_robot[static_cast<std::size_t>(i)]);
    leaving_now[static_cast<std::size_t>(i)] = false;
    if (leaving && !rd.modified && !steered && settings.slide_length_m > 0.0) {
      const Eigen::Vector3d to_goal = robot.goal_position - robot.data.tool_pose().translation();
      const double length = to_goal.norm();
      // One via point's length ahead (the slide's, where that is longer or the via length uncapped): a
      // lead of the slide's 20 mm crept.
      const double lead = std::isfinite(settings.max_via_length_m)
                              ? std::max(settings.slide_length_m, settings.max_via_length_m)
                              : settings.slide_length_m;
      bool release = !(length > lead);
      if (!release) {
        robot.displacement += lead / length * to_goal;
        keep_off_obstacles(i);
        release = !(robot.displacement.norm() > 0.5 * lead);
      }
      if (release) {
        robot.displacement.setZero();
        contact.engaged.fill(false);
      } else {
        rd.modified = true;
        leaving_now[static_cast<std::size_t>(i)] = true;
      }
      continue;
    }
    if (rd.modified) keep_off_obstacles(i);
  }
  for (int i = 0; i < n; ++i) {
    RobotDiagnostics& rd = diagnostics.robots[static_cast<std::size_t>(i)];
    if (!rd.modified) continue;
    const JointVector unmodified = robots[static_cast<std::size_t>(i)].reference;
    if (ik_to_displaced(i, rd)) continue;
    if (leaving_now[static_cast<std::size_t>(i)]) {  // no IK to the straight line: released, as it was
      contacts[static_cast<std::size_t>(i)].engaged.fill(false);
      robots[static_cast<std::size_t>(i)].reference = unmodified;
      rd.modified = false;
      continue;
    }
    ik_failed = true;
  }
  if (!settings.predict_both_modify || !any_pair_conflict) return;

  // Prediction: every robot one cycle ahead on its current reference (copies of the filters).
  for (Motion& robot : robots) {
    robot.predicted = robot.filter;
    robot.predicted.step(robot.reference, robot.zero);
    forward_kinematics(robot.model, robot.scratch, robot.predicted.position());
  }
  std::array<bool, kMaxRobots> modify_again{};
  std::array<Eigen::Vector3d, kMaxRobots> extra{};
  for (Eigen::Vector3d& e : extra) e.setZero();
  for (std::size_t p = 0; p < pairs.size(); ++p) {
    PairDiagnostics& pd = diagnostics.pairs[p];
    if (!pd.conflict) continue;
    const int a = pairs[p].first;
    const int b = pairs[p].second;
    const RobotData& da = robots[static_cast<std::size_t>(a)].scratch;
    const RobotData& db = robots[static_cast<std::size_t>(b)].scratch;
    double predicted = 0.0;
    if (min_clearance_value(da.capsules(), static_cast<std::size_t>(da.capsule_count()), db.capsules(),
                            static_cast<std::size_t>(db.capsule_count()), predicted) != Result::Ok)
      continue;
    pd.predicted_clearance_m = predicted;
    // The lower robot's modification is enough while it opens the gap; the higher one modifies too only
    // if the gap would not grow.
    if (!(predicted < std::min(activation_of_pair(p), pd.clearance_m))) continue;
    const bool a_higher = rank[static_cast<std::size_t>(a)] < rank[static_cast<std::size_t>(b)];
    const int high = a_higher ? a : b;
    const Eigen::Vector3d tau_high = high == a ? pd.direction : Eigen::Vector3d(-pd.direction);
    extra[static_cast<std::size_t>(high)] +=
        via_length_of(settings, activation_of_pair(p), pd.clearance_m, pd.lookahead_clearance_m) * tau_high;
    pd.both_modify = true;
    modify_again[static_cast<std::size_t>(high)] = true;
  }
  for (int i = 0; i < n; ++i) {
    if (!modify_again[static_cast<std::size_t>(i)]) continue;
    Motion& robot = robots[static_cast<std::size_t>(i)];
    robot.displacement += extra[static_cast<std::size_t>(i)];
    keep_off_obstacles(i);
    RobotDiagnostics& rd = diagnostics.robots[static_cast<std::size_t>(i)];
    rd.modified = true;
    ik_failed |= !ik_to_displaced(i, rd);
  }
}

}  // namespace ssvplan
