// The paper's dynamic motion planner for several robots sharing a workspace, one control cycle per step().
//
// Per cycle of period Ts (source paper, section 2):
//  1. joint state -> forward kinematics -> world-frame capsules of every robot;
//  2. for every robot pair, the minimal clearance over the checked capsules (closed-form SSV distance);
//  3. no conflict (clearance >= d_act for all pairs of a robot): the robot's reference is its goal;
//  4. conflict: the lower-priority robot of the pair gets the via point P(t + dt) = P(t) + l tau for its
//     tool centre point (tau: unit vector from the other robot's closest point to its own, l =
//     k |d_act - clearance|, orientation held); IK of the via point, seeded from the current q, becomes
//     its joint reference. Then the pair is predicted one cycle ahead (both filters stepped on copies);
//     if it would still be in conflict, the higher-priority robot modifies too, with -tau.
//     N > 2 robots: every conflicting pair is handled this way; a robot that yields to several robots
//     moves along the sum of their displacements, so one robot can be pushed by two.
//  5. every reference goes through the robot's nonlinear filter -> q, qd, qdd within the limits.
//  6. optionally (guard), the new states are checked to be safe to brake from; a robot whose state is
//     not brakes instead (guaranteed separation, beyond the paper).
//  7. diagnostics of the cycle.
// The baselines run in the same planner: None (straight to the goals), ZoneBlocking (one robot at a time
// in a shared box, the others wait at its border) and StopAndWait (the lower-priority robot of a
// conflicting pair holds until the clearance is back above d_act).
//
// Real time: step() is noexcept, allocates nothing, and its cost is bounded (one FK per robot, one
// clearance query per pair, at most two IK solves of at most ik.max_iterations iterations per robot per
// cycle, one prediction per conflicting pair, at most guard_max_evaluations guard evaluations per pair
// check). Construction validates everything and throws
// std::invalid_argument naming the robot and the field. Units: metres, radians, seconds.
#pragma once

#include <array>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "ssvplan/capsule.hpp"
#include "ssvplan/nonlinear_filter.hpp"
#include "ssvplan/planning_rules.hpp"
#include "ssvplan/robot_model.hpp"
#include "ssvplan/types.hpp"
#include "ssvplan/zone.hpp"

namespace ssvplan {

enum class PlannerMode : int {
  Ssv = 0,           ///< the paper's method: via points away from the other robot
  None = 1,          ///< no avoidance: every robot goes straight (in joint space) to its goal
  ZoneBlocking = 2,  ///< one robot at a time inside the shared zone; the others wait at its border
  StopAndWait = 3,   ///< the lower-priority robot holds while the clearance is below d_act
};

constexpr const char* to_string(PlannerMode mode) noexcept {
  switch (mode) {
    case PlannerMode::Ssv: return "ssv";
    case PlannerMode::None: return "none";
    case PlannerMode::ZoneBlocking: return "zone_blocking";
    case PlannerMode::StopAndWait: return "stop_and_wait";
  }
  return "unknown";
}

enum class PlannerStatus : int {
  Ok = 0,        ///< no conflict; every robot heads for its goal
  Avoiding = 1,  ///< at least one robot follows a via point or waits
  IkFailed = 2,  ///< a via-point IK did not converge; that robot kept its last valid reference
  Finished = 3,  ///< every robot rests at its goal
  ErrorInvalidInput = -1,  ///< a non-finite state or filter failure; the state was left unchanged
};

constexpr const char* to_string(PlannerStatus status) noexcept {
  switch (status) {
    case PlannerStatus::Ok: return "ok";
    case PlannerStatus::Avoiding: return "avoiding";
    case PlannerStatus::IkFailed: return "ik_failed";
    case PlannerStatus::Finished: return "finished";
    case PlannerStatus::ErrorInvalidInput: return "invalid_input";
  }
  return "unknown";
}

/// One robot handed to the planner (setup).
struct PlannerRobot {
  std::string name;          ///< for diagnostics and error messages
  RobotModel model;          ///< copied into the planner (the planner owns what it uses)
  JointVector start{};       ///< joint vector at t = 0 (rad / m), within the limits
  JointVector goal{};        ///< joint vector of the goal, within the limits
  JointVector v_max{};       ///< rad/s per joint; empty = the model's v_max
  JointVector a_max{};       ///< rad/s^2 per joint; empty = the model's a_max (must then be finite)
  int task_priority{0};      ///< larger = more important task (e.g. 1 while holding a workpiece)
};

/// Upper bound of PlannerSettings::guard_max_evaluations (the guard's fixed interval stack).
constexpr int kMaxGuardEvaluations = 64;

struct PlannerSettings {
  double cycle_time_s{0.004};            ///< Ts, the control period
  PlannerMode mode{PlannerMode::Ssv};
  double activation_margin_m{0.0};       ///< d_act >= 0: react when clearance < d_act (paper: 0)
  double via_gain{1.5};                  ///< k in l = k |d_act - clearance| (paper: 1.5)
  /// Beyond the paper: brake-aware activation. With lookahead_s > 0 a pair is also in conflict when the
  /// clearance it would have lookahead_s from now, every capsule end point moving on at its current
  /// velocity (finite difference over the last cycle), is below d_act; the smaller of the two clearances
  /// sets the via length. A robot that must brake to yield needs about v/a to stop (0.2 s at 3 rad/s and
  /// 15 rad/s^2): reacting that much earlier keeps the dip of the paper's method out. 0 = the paper.
  double lookahead_s{0.0};
  /// Largest via-point displacement l (m); infinity = the paper. A lookahead conflict can predict a deep
  /// overlap, and a via point far from the current pose may be beyond the workspace for IK; the robot
  /// only needs the direction and a few centimetres to brake and turn away.
  double max_via_length_m{std::numeric_limits<double>::infinity()};
  /// Beyond the paper: a yielding robot's via point also moves up to slide_length_m across tau, towards
  /// its goal (the goal direction minus its part along tau), so that it slides past the other robot
  /// instead of hovering at the activation boundary in front of it. 0 = the paper.
  double slide_length_m{0.0};
  /// Beyond the paper: deadlock resolution. A robot whose tool centre point has come no closer to its
  /// goal (by 2 mm) for deadlock_swap_s seconds ranks above the others until it rests at its goal, so
  /// that a robot resting at its goal in the way yields and lets it pass. One robot at a time; if it
  /// stalls for 2 deadlock_swap_s even so, it gives way again. 0 = off (the paper).
  double deadlock_swap_s{0.0};
  /// Beyond the paper: guaranteed separation. Before a new state is commanded, the guard checks that
  /// from it every robot could still brake to rest (each joint at its a_max, brake_axis_step) with no two
  /// capsules of different robots closer than guard_margin_m at any instant of this cycle's step and of
  /// the braking: the motion is cut into intervals whose joint boxes are bounded by swept_bound.hpp
  /// (one FK and one inflated clearance query per interval, halved where the bound is too coarse). A pair
  /// that fails brakes its higher-priority robot instead, else its lower one, else both. Braking on from a
  /// checked state is itself checked, so with ideal tracking no two robots ever come closer than
  /// guard_margin_m. The constructor refuses starts closer than the margin (the robots could only stay)
  /// and limits whose braking takes more than kMaxBrakeCycles cycles. Off = the paper.
  bool guard{false};
  double guard_margin_m{0.005};          ///< clearance the guard keeps (m), >= 0
  /// Interval evaluations per pair check (1..kMaxGuardEvaluations) before the check gives up and counts
  /// as failed (the robot brakes): bounds the guard's cost per cycle (at most three checks per pair and cycle, ~1 us per
  /// evaluation for two KR6). In the task suite 8, 12 and 16 gave the same success within 0.2 points;
  /// fewer make the guard brake a little more often.
  int guard_max_evaluations{12};
  bool synchronized{false};              ///< time-synchronized joints in the filters
  bool predict_both_modify{true};        ///< the paper's check whether the higher robot must modify too
  PriorityRule priority_rule{PriorityRule::TaskThenGoalDistance};
  std::vector<int> fixed_order{};        ///< robot indices, highest priority first (PriorityRule::Fixed)
  /// Via-point IK. A via point lies a few centimetres from the current pose, seeded there: in the task
  /// suite every such solve that converged took at most 7 iterations (13,929 solves), so 12 bounds the
  /// cost of the ones that cannot converge (a via point behind a joint limit) without losing any.
  IkOptions ik{IkMode::PositionHoldSeedOrientation, 12, 1e-7, 1e-7, 1e-2, 0.5};
  ZoneBox zone{};                        ///< the shared zone (ZoneBlocking only)
  int zone_precompute_max_cycles{20000}; ///< bound of the setup simulation that finds zone borders
};

/// One robot pair in one cycle.
struct PairDiagnostics {
  int robot_a{-1};
  int robot_b{-1};
  double clearance_m{std::numeric_limits<double>::infinity()};  ///< min over checked capsule pairs
  int capsule_a{-1};  ///< model capsule index of robot_a attaining it
  int capsule_b{-1};
  bool conflict{false};      ///< clearance < d_act
  bool both_modify{false};   ///< the prediction made the higher-priority robot modify too
  double predicted_clearance_m{std::numeric_limits<double>::infinity()};  ///< next cycle, after yielding
  double lookahead_clearance_m{std::numeric_limits<double>::infinity()};  ///< extrapolated (lookahead_s)
  Eigen::Vector3d point_a{Eigen::Vector3d::Zero()};    ///< closest point on robot_a's capsule axis
  Eigen::Vector3d point_b{Eigen::Vector3d::Zero()};
  Eigen::Vector3d direction{Eigen::Vector3d::UnitX()};  ///< unit, from point_b to point_a
};

/// One robot in one cycle.
struct RobotDiagnostics {
  int rank{0};              ///< 0 = highest priority this cycle
  bool yielded{false};      ///< got a via point as the lower-priority robot of a pair
  bool modified{false};     ///< its reference is a via point (yield or both-modify)
  bool waiting{false};      ///< holds (StopAndWait) or waits at the zone border (ZoneBlocking)
  bool holds_zone{false};   ///< ZoneBlocking: owns the shared zone
  bool at_goal{false};      ///< rests at its goal
  bool boosted{false};      ///< ranked first because it stalled for deadlock_swap_s
  bool braking{false};      ///< the guard replaced its step by full braking
  double stalled_s{0.0};    ///< time since it last came 2 mm closer to its goal
  IkStatus ik_status{IkStatus::Converged};  ///< of this cycle's via-point IK (Converged if none ran)
  int ik_iterations{0};
  FilterStatus filter_status{FilterStatus::Arrived};
  double goal_distance_m{0.0};  ///< tool centre point to goal position
  double goal_blocking_m{0.0};  ///< PriorityInput::goal_blocking_m (0 unless the rule computes it)
  Eigen::Vector3d via_point{Eigen::Vector3d::Zero()};  ///< world, when modified
};

struct CycleDiagnostics {
  std::int64_t cycle{0};
  double time_s{0.0};              ///< simulated time at the end of the cycle
  PlannerStatus status{PlannerStatus::Ok};
  double min_clearance_m{std::numeric_limits<double>::infinity()};
  double step_time_s{0.0};         ///< wall-clock time step() took
  int guard_evaluations{0};        ///< interval evaluations (FK + clearance) the guard made this cycle
  int pair_count{0};
  int robot_count{0};
  std::array<PairDiagnostics, kMaxRobotPairs> pairs{};
  std::array<RobotDiagnostics, kMaxRobots> robots{};
};

class Planner {
 public:
  /// Validates and copies everything; throws std::invalid_argument naming the robot and field.
  Planner(std::vector<PlannerRobot> robots, PlannerSettings settings);
  ~Planner();
  Planner(Planner&&) noexcept;
  Planner& operator=(Planner&&) noexcept;
  Planner(const Planner&) = delete;
  Planner& operator=(const Planner&) = delete;

  /// One control cycle with ideal tracking (measured = commanded). noexcept, no allocation.
  PlannerStatus step() noexcept;
  /// Restarts from the start configurations at rest.
  void reset() noexcept;
  /// Replaces robot i's goal at run time (returns ErrorInvalidInput for a bad index, size, NaN or a
  /// goal outside the joint limits). With PriorityRule::TaskThenGoalBlockingThenGoalDistance this (and
  /// reset()) re-measures goal blocking: every robot's move to its goal is simulated, at most
  /// zone_precompute_max_cycles + 1 cycles each, with one FK and n - 1 clearance queries per cycle. A
  /// 1 s move at 4 ms is about 0.2 ms for two KR6; the bound (20001 cycles) is tens of milliseconds.
  /// Not for every cycle.
  PlannerStatus set_goal(int robot, const JointVector& goal) noexcept;

  int robot_count() const noexcept;
  int pair_count() const noexcept;
  const PlannerSettings& settings() const noexcept;
  const std::string& robot_name(int robot) const noexcept;
  const RobotModel& model(int robot) const noexcept;
  const JointVector& position(int robot) const noexcept;      ///< commanded q (rad)
  const JointVector& velocity(int robot) const noexcept;      ///< commanded qd (rad/s)
  const JointVector& acceleration(int robot) const noexcept;  ///< commanded qdd (rad/s^2)
  const JointVector& reference(int robot) const noexcept;     ///< reference given to the filter
  const JointVector& goal(int robot) const noexcept;
  const JointVector& v_max(int robot) const noexcept;
  const JointVector& a_max(int robot) const noexcept;
  /// Robot data (frames, tool pose, world capsules) at the state *before* the last step's filter update,
  /// i.e. the configuration the clearances in diagnostics() were computed for.
  const RobotData& data(int robot) const noexcept;
  const CycleDiagnostics& diagnostics() const noexcept;
  /// Clearance of every checked capsule pair of robot pair p in the last cycle, row-major: entry
  /// [k_a * data(robot_b).checked_capsule_count() + k_b] for checked capsules k_a of robot_a and k_b of
  /// robot_b (RobotData::checked_capsule_index maps them to model capsule indices).
  const double* pair_clearances(int pair) const noexcept;
  /// Updates FK of every robot for the current commanded state (e.g. after the final step, for logging).
  void update_kinematics() noexcept;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace ssvplan
