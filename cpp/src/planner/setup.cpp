// Setup: validation of robots, settings and obstacles, the presets, reset().
#include <algorithm>
#include <array>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <tuple>
#include <utility>

#include "planner_internal.hpp"

namespace ssvplan {

namespace {

std::string robot_label(const std::string& name, std::size_t index) {
  return "robot " + std::to_string(index) + (name.empty() ? "" : " '" + name + "'");
}

std::string fmt(double value) {
  std::ostringstream out;
  out << value;
  return out.str();
}

void check_joint_vector(const JointVector& q, const RobotModel& model, const std::string& label, const char* field) {
  if (q.size() != model.dof())
    throw std::invalid_argument(label + ": " + field + ": expected " + std::to_string(model.dof()) +
                                " joint values, got " + std::to_string(q.size()));
  for (int j = 0; j < q.size(); ++j) {
    if (!std::isfinite(q[j]))
      throw std::invalid_argument(label + ": " + field + "[" + std::to_string(j) + "] is not finite");
    const double slack = 1e-9 * std::max(1.0, std::abs(q[j]));
    if (q[j] < model.lower()[j] - slack || q[j] > model.upper()[j] + slack)
      throw std::invalid_argument(label + ": " + field + "[" + std::to_string(j) + "] = " + fmt(q[j]) +
                                  " is outside the joint limits [" + fmt(model.lower()[j]) + ", " +
                                  fmt(model.upper()[j]) + "] of " + model.joint_names()[static_cast<std::size_t>(j)]);
  }
}

JointVector limits_or_model(const JointVector& given, const JointVector& from_model, const RobotModel& model,
                            const std::string& label, const char* field) {
  const JointVector values = given.size() == 0 ? from_model : given;
  if (values.size() != model.dof())
    throw std::invalid_argument(label + ": " + field + ": expected " + std::to_string(model.dof()) + " values, got " +
                                std::to_string(values.size()));
  for (int j = 0; j < values.size(); ++j)
    if (!(std::isfinite(values[j]) && values[j] > 0.0))
      throw std::invalid_argument(label + ": " + field + "[" + std::to_string(j) + "] must be finite and > 0, got " +
                                  fmt(values[j]) +
                                  (given.size() == 0 ? " (taken from the robot model; give it explicitly)" : ""));
  // Above the robot's own limit the planner would command the joint beyond what its drive allows (a C++
  // embedder's v_max of 20 rad/s ran a KR6 joint at 2.3 times its URDF velocity; blind test).
  for (int j = 0; j < values.size() && given.size() != 0; ++j)
    if (from_model.size() == values.size() && std::isfinite(from_model[j]) && from_model[j] > 0.0 &&
        values[j] > from_model[j])
      throw std::invalid_argument(label + ": " + field + "[" + std::to_string(j) + "] = " + fmt(values[j]) +
                                  " is above joint '" + model.joint_names()[static_cast<std::size_t>(j)] +
                                  "''s own limit " + fmt(from_model[j]) + " (the robot model's)");
  return values;
}

std::string capsule_label(const RobotModel& model, int k) { return "capsule '" + model.capsule_name(k) + "'"; }

}  // namespace

std::string internal::blocked_first_joint_way(const RobotModel& model, const JointVector& a, const JointVector& b,
                                              double need, int obstacle_count,
                                              const std::function<const Obstacle&(int)>& obstacle,
                                              const std::function<std::string(int)>& obstacle_name) {
  constexpr double kStep_m = 2e-4;  // the largest motion of a capsule point between two scanned q[0]
  const KinematicChain& chain = model.chain();
  if (chain.dof() < 2 || a[0] == b[0] || obstacle_count == 0) return "";
  std::array<bool, kMaxCapsules> turned{};
  bool any = false;
  for (int k = 0; k < model.link_capsule_count(); ++k) {
    turned[static_cast<std::size_t>(k)] = !model.capsule_fixed(k) && moved_by_first_joint_only(model, k);
    any = any || turned[static_cast<std::size_t>(k)];
  }
  if (!any) return "";
  RobotData data(model);
  const ChainSegment& joint = chain.segment(chain.joint_segment(0));
  // A point at distance r from the first joint's axis moves by r |dq| (|dq| for a prismatic joint); r is
  // bounded by the distance to a point of the axis, here at `a` (turning about the axis keeps it).
  forward_kinematics(model, data, a);
  const Eigen::Vector3d on_axis = data.joint_frame(0) * joint.axis_point;
  double reach = 1e-3;
  for (int k = 0; k < model.link_capsule_count(); ++k) {
    if (!turned[static_cast<std::size_t>(k)]) continue;
    const Capsule& c = data.capsules()[k];
    reach = std::max({reach, (c.p0 - on_axis).norm() + c.radius, (c.p1 - on_axis).norm() + c.radius});
  }
  const double rate = joint.type == JointType::Prismatic ? 1.0 : reach;
  const int steps = static_cast<int>(std::ceil(std::abs(b[0] - a[0]) * rate / kStep_m));
  std::array<double, kMaxCapsules * kMaxObstacles> threshold{};
  JointVector q = a;
  for (int n = 0; n <= steps; ++n) {
    q[0] = n == steps ? b[0] : a[0] + (b[0] - a[0]) * static_cast<double>(n) / static_cast<double>(steps);
    forward_kinematics(model, data, q);
    for (int k = 0; k < model.link_capsule_count(); ++k) {
      if (!turned[static_cast<std::size_t>(k)]) continue;
      for (int o = 0; o < obstacle_count; ++o) {
        const double clearance = capsule_obstacle_clearance(data.capsules()[k], obstacle(o)).clearance;
        double& limit = threshold[static_cast<std::size_t>(k * kMaxObstacles + o)];
        if (n == 0) limit = std::min(need, clearance) - 1e-9;  // 1e-9: round-off
        if (clearance >= limit) continue;
        std::ostringstream out;
        out << "capsule '" << model.capsule_name(k) << "' (moved by the first joint alone) passes "
            << clearance * 1000.0 << " mm from obstacle '" << obstacle_name(o) << "' at joint 0 = " << q[0]
            << ", closer than guard_margin_m + guard_escape_m (" << need * 1000.0
            << " mm) and than at the start of the way: the guard cannot let the robot pass";
        return out.str();
      }
    }
  }
  return "";
}

PlannerSettings PlannerSettings::preset(const std::string& name) {
  PlannerSettings s;
  if (name == "paper") return s;
  if (name == "recommended") {
    s.activation_margin_m = 0.05;
    s.lookahead_s = 0.2;
    s.max_via_length_m = 0.05;
    s.slide_length_m = 0.02;
    s.via_turn_rad = 0.1;
    s.deadlock_swap_s = 0.25;
    s.priority_rule = PriorityRule::TaskThenGoalBlockingThenGoalDistance;
    s.guard = true;
    s.guard_margin_m = 0.005;
    s.guard_escape_m = 0.001;
    s.coordination = true;
    s.coordination_on_goal = true;
    s.program_target_clearance_m = 0.05;
    return s;
  }
  throw std::invalid_argument("preset: expected 'paper' or 'recommended', got '" + name + "'");
}

std::vector<std::string> PlannerSettings::preset_names() { return {"paper", "recommended"}; }

Planner::Impl::Motion::Motion(PlannerRobot&& setup, const JointVector& v, const JointVector& a, double ts, bool sync)
    : name(std::move(setup.name)),
      model(std::move(setup.model)),
      data(model),
      scratch(model),
      filter(v, a, ts, sync),
      before(filter),
      predicted(filter),
      start(setup.start),
      goal(setup.goal),
      setup_goal(setup.goal),
      reference(setup.goal),
      last_valid_reference(setup.goal),
      via(setup.start),
      ik_solution(setup.start),
      zero(JointVector::Zero(setup.start.size())),
      v_max(v),
      task_priority(setup.task_priority),
      setup_task_priority(setup.task_priority),
      setup_has_tool(model.has_tool_capsule()),
      setup_tool(model.capsule_local(model.link_capsule_count())) {}

Planner::Planner(std::vector<PlannerRobot> robots, PlannerSettings settings, std::vector<NamedObstacle> obstacles)
    : impl_(std::make_unique<Impl>()) {
  if (robots.empty()) throw std::invalid_argument("planner: expected at least one robot, got none");
  if (robots.size() > static_cast<std::size_t>(kMaxRobots))
    throw std::invalid_argument("planner: at most " + std::to_string(kMaxRobots) + " robots, got " +
                                std::to_string(robots.size()));
  if (!(std::isfinite(settings.cycle_time_s) && settings.cycle_time_s > 0.0))
    throw std::invalid_argument("planner: cycle_time_s must be finite and > 0, got " + fmt(settings.cycle_time_s));
  if (!(std::isfinite(settings.activation_margin_m) && settings.activation_margin_m >= 0.0))
    throw std::invalid_argument("planner: activation_margin_m must be finite and >= 0, got " +
                                fmt(settings.activation_margin_m));
  if (!(std::isfinite(settings.lookahead_s) && settings.lookahead_s >= 0.0))
    throw std::invalid_argument("planner: lookahead_s must be finite and >= 0, got " + fmt(settings.lookahead_s));
  if (!(std::isfinite(settings.program_target_clearance_m) && settings.program_target_clearance_m >= 0.0))
    throw std::invalid_argument("planner: program_target_clearance_m must be finite and >= 0, got " +
                                fmt(settings.program_target_clearance_m));
  if (!(std::isfinite(settings.deadlock_swap_s) && settings.deadlock_swap_s >= 0.0))
    throw std::invalid_argument("planner: deadlock_swap_s must be finite and >= 0, got " +
                                fmt(settings.deadlock_swap_s));
  if (!(settings.max_via_length_m > 0.0))
    throw std::invalid_argument("planner: max_via_length_m must be > 0 (infinity: no cap), got " +
                                fmt(settings.max_via_length_m));
  if (!(std::isfinite(settings.via_gain) && settings.via_gain > 0.0))
    throw std::invalid_argument("planner: via_gain must be finite and > 0, got " + fmt(settings.via_gain));
  if (!(std::isfinite(settings.slide_length_m) && settings.slide_length_m >= 0.0))
    throw std::invalid_argument("planner: slide_length_m must be finite and >= 0, got " + fmt(settings.slide_length_m));
  if (!(std::isfinite(settings.via_turn_rad) && settings.via_turn_rad >= 0.0))
    throw std::invalid_argument("planner: via_turn_rad must be finite and >= 0, got " + fmt(settings.via_turn_rad));
  if (!(std::isfinite(settings.guard_margin_m) && settings.guard_margin_m >= 0.0))
    throw std::invalid_argument("planner: guard_margin_m must be finite and >= 0, got " + fmt(settings.guard_margin_m));
  if (!(std::isfinite(settings.guard_escape_m) && settings.guard_escape_m >= 0.0))
    throw std::invalid_argument("planner: guard_escape_m must be finite and >= 0, got " + fmt(settings.guard_escape_m));
  if (settings.guard && (settings.mode == PlannerMode::Ssv || settings.mode == PlannerMode::StopAndWait) &&
      !(settings.guard_margin_m + settings.guard_escape_m < settings.activation_margin_m))
    throw std::invalid_argument("planner: with the guard, guard_margin_m + guard_escape_m (" +
                                fmt(settings.guard_margin_m + settings.guard_escape_m) +
                                ") must be below activation_margin_m (" + fmt(settings.activation_margin_m) +
                                "): else the guard stops the robots before mode " + to_string(settings.mode) +
                                " reacts, and they wait for ever");
  if (settings.guard_max_evaluations < 1 || settings.guard_max_evaluations > kMaxGuardEvaluations)
    throw std::invalid_argument("planner: guard_max_evaluations must be in 1.." + std::to_string(kMaxGuardEvaluations) +
                                ", got " + std::to_string(settings.guard_max_evaluations));
  if (settings.ik.max_iterations < 1)
    throw std::invalid_argument("planner: ik.max_iterations must be >= 1, got " +
                                std::to_string(settings.ik.max_iterations));
  if (settings.mode == PlannerMode::ZoneBlocking && !settings.zone.valid())
    throw std::invalid_argument("planner: mode zone_blocking needs a zone box with finite min <= max");
  const std::size_t n = robots.size();
  if (settings.priority_rule == PriorityRule::Fixed) {
    std::vector<bool> seen(n, false);
    if (settings.fixed_order.size() != n)
      throw std::invalid_argument("planner: fixed_order must list every robot index once (" + std::to_string(n) +
                                  " robots), got " + std::to_string(settings.fixed_order.size()) + " entries");
    for (int index : settings.fixed_order) {
      if (index < 0 || static_cast<std::size_t>(index) >= n || seen[static_cast<std::size_t>(index)])
        throw std::invalid_argument("planner: fixed_order must be a permutation of 0.." + std::to_string(n - 1) +
                                    ", got index " + std::to_string(index) + " out of range or repeated");
      seen[static_cast<std::size_t>(index)] = true;
    }
  }

  if (!(std::isfinite(settings.tracking_tolerance_rad) && settings.tracking_tolerance_rad >= 0.0))
    throw std::invalid_argument("planner: tracking_tolerance_rad must be finite and >= 0, got " +
                                fmt(settings.tracking_tolerance_rad));
  for (int j = 0; j < settings.tracking_tolerance_per_joint_rad.size(); ++j)
    if (!(std::isfinite(settings.tracking_tolerance_per_joint_rad[j]) &&
          settings.tracking_tolerance_per_joint_rad[j] >= 0.0))
      throw std::invalid_argument("planner: tracking_tolerance_per_joint_rad[" + std::to_string(j) +
                                  "] must be finite and >= 0");
  if (settings.latency_cycles < 0 || settings.latency_cycles > kMaxLatencyCycles)
    throw std::invalid_argument("planner: latency_cycles must be in 0.." + std::to_string(kMaxLatencyCycles) +
                                ", got " + std::to_string(settings.latency_cycles));
  if (settings.zone_precompute_max_cycles < 1)
    throw std::invalid_argument("planner: zone_precompute_max_cycles must be >= 1, got " +
                                std::to_string(settings.zone_precompute_max_cycles));
  if (settings.goal_blocking_max_cycles < 1)
    throw std::invalid_argument("planner: goal_blocking_max_cycles must be >= 1, got " +
                                std::to_string(settings.goal_blocking_max_cycles));
  if (settings.goal_ik.max_iterations < 1) throw std::invalid_argument("planner: goal_ik.max_iterations must be >= 1");
  for (const auto& [value, name] : {std::pair{settings.coordination_stall_s, "coordination_stall_s"},
                                    std::pair{settings.coordination_horizon_s, "coordination_horizon_s"},
                                    std::pair{settings.coordination_budget_s, "coordination_budget_s"},
                                    std::pair{settings.coordination_hold_s, "coordination_hold_s"},
                                    std::pair{settings.coordination_order_horizon_s, "coordination_order_horizon_s"}})
    if (!(std::isfinite(value) && value > 0.0))
      throw std::invalid_argument(std::string("planner: ") + name + " must be finite and > 0, got " + fmt(value));
  // A rollout simulates the whole planner for its horizon, and the worker runs dozens of them per request: a
  // horizon of 20 s made a simulated run 9x slower, 1e9 s never ended (blind test).
  for (const auto& [value, name, most] :
       {std::tuple{settings.coordination_horizon_s, "coordination_horizon_s", kMaxCoordinationHorizonS},
        std::tuple{settings.coordination_order_horizon_s, "coordination_order_horizon_s",
                   kMaxCoordinationOrderHorizonS}})
    if (value > most)
      throw std::invalid_argument(std::string("planner: ") + name + " must be at most " + fmt(most) +
                                  " s (each rollout simulates the planner that long), got " + fmt(value));
  for (const auto& [value, name] : {std::pair{settings.coordination_latency_s, "coordination_latency_s"},
                                    std::pair{settings.coordination_order_latency_s, "coordination_order_latency_s"}})
    if (!(std::isfinite(value) && value >= 0.0))
      throw std::invalid_argument(std::string("planner: ") + name + " must be finite and >= 0, got " + fmt(value));
  if (static_cast<int>(settings.mode) < 0 || static_cast<int>(settings.mode) > 3)
    throw std::invalid_argument("planner: mode: unknown value " + std::to_string(static_cast<int>(settings.mode)));
  if (static_cast<int>(settings.priority_rule) < 0 || static_cast<int>(settings.priority_rule) > 2)
    throw std::invalid_argument("planner: priority_rule: unknown value " +
                                std::to_string(static_cast<int>(settings.priority_rule)));
  if (settings.coordination_strategy != CoordinationStrategy::Rollouts && !coordination_has_ompl())
    throw std::invalid_argument(std::string("planner: coordination_strategy '") +
                                (settings.coordination_strategy == CoordinationStrategy::Ompl ? "ompl" : "best") +
                                "' needs ssvplan built with OMPL (SSVPLAN_WITH_OMPL=ON, Debian libompl-dev); this "
                                "build has none: use 'rollouts'");
  if (static_cast<int>(settings.coordination_strategy) < 0 || static_cast<int>(settings.coordination_strategy) > 2)
    throw std::invalid_argument("planner: coordination_strategy: unknown value " +
                                std::to_string(static_cast<int>(settings.coordination_strategy)));
  if (obstacles.size() > static_cast<std::size_t>(kMaxObstacles))
    throw std::invalid_argument("planner: at most " + std::to_string(kMaxObstacles) + " obstacles, got " +
                                std::to_string(obstacles.size()));
  for (std::size_t o = 0; o < obstacles.size(); ++o) {
    if (!is_valid(obstacles[o].shape))
      throw std::invalid_argument("planner: obstacle " + std::to_string(o) + " '" + obstacles[o].name + "' (" +
                                  to_string(obstacles[o].shape.type) +
                                  "): invalid shape (non-finite value, negative radius or size, a value beyond "
                                  "2^101 m, a plane normal of zero length or a rotation that is not orthonormal)");
    for (std::size_t q = 0; q < o; ++q)
      if (!obstacles[o].name.empty() && obstacles[o].name == obstacles[q].name)
        throw std::invalid_argument("planner: obstacle name '" + obstacles[o].name + "' is used twice");
  }

  Impl& impl = *impl_;
  // The coordination worker's own planner is built from the same robots and obstacles, after these are
  // validated (below) and moved into this one.
  std::vector<PlannerRobot> worker_robots;
  std::vector<NamedObstacle> worker_obstacles;
  if (settings.coordination) {
    worker_robots = robots;
    worker_obstacles = obstacles;
  }
  impl.robots.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    PlannerRobot& setup = robots[i];
    const std::string label = robot_label(setup.name, i);
    check_joint_vector(setup.start, setup.model, label, "start");
    check_joint_vector(setup.goal, setup.model, label, "goal");
    const JointVector v_max = limits_or_model(setup.v_max, setup.model.v_max(), setup.model, label, "v_max");
    const JointVector a_max = limits_or_model(setup.a_max, setup.model.a_max(), setup.model, label, "a_max");
    // The filter reaches v_max from rest in v_max / (a_max Ts) cycles; far below one its rounding breaks the
    // velocity limit (at a_max Ts = 1e9 v_max a 1 rad step ran 1.8 v_max), so a_max is bounded well before.
    for (int j = 0; j < v_max.size(); ++j)
      if (a_max[j] * settings.cycle_time_s > 1e6 * v_max[j])
        throw std::invalid_argument(label + ": a_max[" + std::to_string(j) + "] = " + fmt(a_max[j]) + " with v_max[" +
                                    std::to_string(j) + "] = " + fmt(v_max[j]) +
                                    " is beyond what the filter keeps exact: a_max cycle_time_s must be at most 1e6 "
                                    "v_max (so a_max at most " +
                                    fmt(1e6 * v_max[j] / settings.cycle_time_s) +
                                    " here): v_max too small or a_max too large");
    if (settings.guard)
      for (int j = 0; j < v_max.size(); ++j)
        if (v_max[j] / (a_max[j] * settings.cycle_time_s) >= static_cast<double>(kMaxBrakeCycles - 1))
          throw std::invalid_argument(label + ": braking joint " + std::to_string(j) + " from v_max takes more than " +
                                      std::to_string(kMaxBrakeCycles - 1) +
                                      " cycles (v_max / (a_max cycle_time_s)), beyond what the guard can check");
    if (settings.tracking_tolerance_per_joint_rad.size() != 0 &&
        settings.tracking_tolerance_per_joint_rad.size() != setup.model.dof())
      throw std::invalid_argument(label + ": tracking_tolerance_per_joint_rad: expected " +
                                  std::to_string(setup.model.dof()) + " values, got " +
                                  std::to_string(settings.tracking_tolerance_per_joint_rad.size()));
    impl.robots.emplace_back(std::move(setup), v_max, a_max, settings.cycle_time_s, settings.synchronized);
  }
  for (Impl::Motion& robot : impl.robots) {
    impl.lookahead.emplace_back();
    impl.boxes.emplace_back(robot.filter, robot.model);
    Impl::GuardBox& box = impl.boxes.back();
    box.lo = box.hi = box.centre = box.half = robot.start;
    box.tolerance = settings.tracking_tolerance_per_joint_rad.size() != 0
                        ? settings.tracking_tolerance_per_joint_rad
                        : JointVector(JointVector::Constant(robot.model.dof(), settings.tracking_tolerance_rad));
    impl.blocking.emplace_back();
    impl.zones.emplace_back();
    impl.zones.back().border = robot.start;
    impl.progress.emplace_back();
    impl.tracking.emplace_back();
    for (JointVector& sent : impl.tracking.back().sent) sent = robot.start;
    impl.contacts.emplace_back();
    impl.coordination_robots.emplace_back();
  }
  if (settings.priority_rule == PriorityRule::Fixed)
    for (std::size_t r = 0; r < n; ++r)
      impl.robots[static_cast<std::size_t>(settings.fixed_order[r])].fixed_rank = static_cast<int>(r);
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = i + 1; j < n; ++j) impl.pairs.emplace_back(static_cast<int>(i), static_cast<int>(j));
  impl.pair_clearances.assign(impl.pairs.size() * kMaxCapsules * kMaxCapsules, std::numeric_limits<double>::infinity());
  impl.pair_matrix_ready.fill(true);  // the infinities until the first cycle
  impl.obstacles = std::move(obstacles);
  impl.settings = std::move(settings);
  for (int i = 0; i < impl.robot_count(); ++i) impl.form_goal(i);
  impl.validate_configurations();
  if (impl.settings.mode == PlannerMode::ZoneBlocking) impl.precompute_zone_borders();
  reset();
  if (impl.settings.coordination) impl.start_worker(std::move(worker_robots), std::move(worker_obstacles));
}

Planner::~Planner() = default;
Planner::Planner(Planner&&) noexcept = default;
Planner& Planner::operator=(Planner&&) noexcept = default;

void Planner::Impl::validate_configurations() const {
  // Starts and goals: no contact with an obstacle or between robots; with the guard, the margin too
  // (the guard keeps it by induction from the start, and cannot let a robot reach a goal inside it).
  const double margin = settings.guard ? settings.guard_margin_m : 0.0;
  const char* why = settings.guard ? " (guard_margin_m with the guard, 0 without)" : "";
  const double rest_margin = internal::guard_rest_margin(settings);
  const char* rest_why = settings.guard ? " (guard_margin_m + guard_escape_m with the guard, 0 without)" : "";
  std::vector<RobotData> at_start;
  std::vector<RobotData> at_goal;
  for (const Motion& robot : robots) {
    at_start.emplace_back(robot.model);
    at_goal.emplace_back(robot.model);
    forward_kinematics(robot.model, at_start.back(), robot.start);
    forward_kinematics(robot.model, at_goal.back(), robot.goal);
  }
  for (int i = 0; i < robot_count(); ++i) {
    const Motion& robot = robots[static_cast<std::size_t>(i)];
    const std::string label = robot_label(robot.name, static_cast<std::size_t>(i));
    for (int which = 0; which < 2; ++which) {
      const RobotData& d = which == 0 ? at_start[static_cast<std::size_t>(i)] : at_goal[static_cast<std::size_t>(i)];
      const char* field = which == 0 ? "start" : "goal";
      for (int k = 0; k < d.capsule_count(); ++k) {
        if (!robot.capsule_moves(k)) continue;
        for (int o = 0; o < obstacle_count(); ++o) {
          const ClearanceResult c =
              capsule_obstacle_clearance(d.capsules()[k], obstacles[static_cast<std::size_t>(o)].shape);
          // A goal needs the escape too: the guard lets a robot come to rest no closer (see guard.cpp).
          const double need = which == 0 ? margin : rest_margin;
          if (c.clearance < need)
            throw std::invalid_argument(label + ": " + field + ": " + capsule_label(robot.model, k) + " is " +
                                        fmt(c.clearance) + " m from obstacle '" +
                                        obstacles[static_cast<std::size_t>(o)].name + "', closer than " + fmt(need) +
                                        " m" + (which == 0 ? why : rest_why));
        }
      }
    }
    if (settings.guard) {
      const std::string blocked = internal::blocked_first_joint_way(
          robot.model, robot.start, robot.goal, rest_margin, obstacle_count(),
          [&](int o) -> const Obstacle& { return obstacles[static_cast<std::size_t>(o)].shape; },
          [&](int o) { return obstacles[static_cast<std::size_t>(o)].name; });
      if (!blocked.empty()) throw std::invalid_argument(label + ": goal: on the way from the start, " + blocked);
    }
  }
  // With the guard and a tracking tolerance, the real robot is anywhere within the tolerance of its start
  // (a first measurement within it leaves the command at the start): every such state keeps the margin. A
  // start 5.3 mm from a table was accepted, and states 5 mrad off it touched the table (blind test).
  if (settings.guard) {
    std::vector<std::array<double, kMaxCapsules>> sweep(robots.size());
    bool any = false;
    for (std::size_t i = 0; i < robots.size(); ++i) {
      const JointVector& tolerance = boxes[i].tolerance;
      for (int k = 0; k < at_start[i].capsule_count(); ++k)
        sweep[i][static_cast<std::size_t>(k)] = capsule_sweep_bound(robots[i].model, at_start[i], k, tolerance);
      any = any || (tolerance.array() > 0.0).any();
    }
    const std::string within = " within tracking_tolerance_rad of the start, ";
    for (int i = 0; i < robot_count() && any; ++i) {
      const Motion& robot = robots[static_cast<std::size_t>(i)];
      const RobotData& d = at_start[static_cast<std::size_t>(i)];
      for (int k = 0; k < d.capsule_count(); ++k) {
        if (!robot.capsule_moves(k)) continue;
        for (int o = 0; o < obstacle_count(); ++o) {
          const double c =
              capsule_obstacle_clearance(d.capsules()[k], obstacles[static_cast<std::size_t>(o)].shape).clearance -
              sweep[static_cast<std::size_t>(i)][static_cast<std::size_t>(k)];
          if (c < margin)
            throw std::invalid_argument(robot_label(robot.name, static_cast<std::size_t>(i)) + ": start:" + within +
                                        capsule_label(robot.model, k) + " can come " + fmt(c) + " m from obstacle '" +
                                        obstacles[static_cast<std::size_t>(o)].name + "', closer than " + fmt(margin) +
                                        " m (guard_margin_m)");
        }
      }
    }
    for (const auto& [a, b] : pairs) {
      if (!any) break;
      const RobotData& da = at_start[static_cast<std::size_t>(a)];
      const RobotData& db = at_start[static_cast<std::size_t>(b)];
      for (int ka = 0; ka < da.capsule_count(); ++ka)
        for (int kb = 0; kb < db.capsule_count(); ++kb) {
          const double c = capsule_clearance_value(da.capsules()[ka], db.capsules()[kb]) -
                           sweep[static_cast<std::size_t>(a)][static_cast<std::size_t>(ka)] -
                           sweep[static_cast<std::size_t>(b)][static_cast<std::size_t>(kb)];
          if (c < margin) {
            const Motion& ra = robots[static_cast<std::size_t>(a)];
            const Motion& rb = robots[static_cast<std::size_t>(b)];
            throw std::invalid_argument("planner: " + robot_label(ra.name, static_cast<std::size_t>(a)) + " and " +
                                        robot_label(rb.name, static_cast<std::size_t>(b)) + ": start:" + within +
                                        capsule_label(ra.model, ka) + " and " + capsule_label(rb.model, kb) +
                                        " can come " + fmt(c) + " m apart, closer than " + fmt(margin) +
                                        " m (guard_margin_m)");
          }
        }
    }
  }
  for (const auto& [a, b] : pairs) {
    for (int which = 0; which < 2; ++which) {
      const RobotData& da = which == 0 ? at_start[static_cast<std::size_t>(a)] : at_goal[static_cast<std::size_t>(a)];
      const RobotData& db = which == 0 ? at_start[static_cast<std::size_t>(b)] : at_goal[static_cast<std::size_t>(b)];
      ClearanceResult c;
      if (min_clearance(da.capsules(), static_cast<std::size_t>(da.capsule_count()), db.capsules(),
                        static_cast<std::size_t>(db.capsule_count()), c) != Result::Ok)
        continue;
      // Both robots rest at their goals at the end: with the guard no closer than its rest margin (two goals
      // 0.3 mm apart were accepted and never both reached; blind test).
      const double need = which == 0 ? margin : rest_margin;
      if (c.clearance < need) {
        const Motion& ra = robots[static_cast<std::size_t>(a)];
        const Motion& rb = robots[static_cast<std::size_t>(b)];
        throw std::invalid_argument(
            "planner: " + robot_label(ra.name, static_cast<std::size_t>(a)) + " and " +
            robot_label(rb.name, static_cast<std::size_t>(b)) + (which == 0 ? " start " : " rest at their goals ") +
            fmt(c.clearance) + " m apart (" + capsule_label(ra.model, c.index_a) + " and " +
            capsule_label(rb.model, c.index_b) + "), closer than " + fmt(need) + " m" +
            (settings.guard ? (which == 0 ? ": with the guard (guard_margin_m) they could only stay"
                                          : " (guard_margin_m + guard_escape_m): the guard cannot let both rest there")
                            : ""));
      }
    }
  }
}

void Planner::reset() noexcept { impl_->reset(); }

void Planner::Impl::reset() noexcept {
  for (int i = 0; i < robot_count(); ++i) {
    Motion& robot = robots[static_cast<std::size_t>(i)];
    robot.filter.set_limits(robot.v_max, robot.filter.a_max());
    robot.filter.reset(robot.start);
    robot.reference = robot.goal;
    robot.last_valid_reference = robot.goal;
    robot.task_priority = robot.setup_task_priority;
    robot.speed_override = 1.0;
    robot.enabled = true;
    robot.forced_brake = false;
    const int tool_index = robot.model.link_capsule_count();
    const Capsule tool = robot.model.capsule_local(tool_index);
    const bool tool_changed =
        robot.model.has_tool_capsule() != robot.setup_has_tool ||
        (robot.setup_has_tool &&
         (tool.p0 != robot.setup_tool.p0 || tool.p1 != robot.setup_tool.p1 || tool.radius != robot.setup_tool.radius));
    if (robot.setup_has_tool)
      robot.model.try_set_tool_capsule(robot.setup_tool);
    else
      robot.model.clear_tool_capsule();
    if (robot.goal != robot.setup_goal || tool_changed) {
      // A live set_goal() or tool change since: the construction-time goal, its tool pose and its obstacle
      // clearances with the construction-time tool (as the constructor formed them).
      robot.goal = robot.setup_goal;
      robot.reference = robot.goal;
      robot.last_valid_reference = robot.goal;
      ++coordination_robots[static_cast<std::size_t>(i)].goal_version;
      form_goal(i);
    }
    Zone& zone = zones[static_cast<std::size_t>(i)];
    zone.zone_done = false;
    zone.entered_zone = false;
    obstacle_cache[static_cast<std::size_t>(i)].valid = false;
    contacts[static_cast<std::size_t>(i)].engaged.fill(false);  // whether or not form_goal ran
    progress[static_cast<std::size_t>(i)] = Progress{};
    Tracking& tr = tracking[static_cast<std::size_t>(i)];
    for (JointVector& sent : tr.sent) sent = robot.start;
    tr.head = 0;
    const bool every_joint_checked = (boxes[static_cast<std::size_t>(i)].tolerance.array() > 0.0).all();
    tr.synchronise = !every_joint_checked;
    tr.synchronise_if_outside = every_joint_checked;
    tr.fault = false;
    tr.invalid = false;
    tr.unchecked = 0;
    tr.error_rad = 0.0;
  }
  zone_holder = -1;
  boosted = -1;
  cycle = 0;
  pair_held.fill(false);
  obstacle_held.fill(false);
  forget_proofs();
  reset_coordination();
  diagnostics = CycleDiagnostics{};
  diagnostics.robot_count = robot_count();
  diagnostics.pair_count = static_cast<int>(pairs.size());
  if (settings.priority_rule == PriorityRule::TaskThenGoalBlockingThenGoalDistance)
    compute_goal_blocking(settings.zone_precompute_max_cycles);
  for (Motion& robot : robots) forward_kinematics(robot.model, robot.data, robot.filter.position());
}

}  // namespace ssvplan
