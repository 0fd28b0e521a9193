// The paper's dynamic motion planner for several robots sharing a cell, one control cycle per call.
//
// Per cycle of period Ts (source paper, section 2, and the cell additions):
//  1. joint state -> forward kinematics -> world-frame capsules of every robot (every capsule counts);
//  2. for every robot pair, the minimal clearance over all capsule pairs (closed-form SSV distance), and
//     for every robot the clearance to each static obstacle (floor, walls, tables, fixtures, fences);
//  3. no conflict (clearance >= d_act for all pairs of a robot; for a pair whose goals are closer, the
//     goals' clearance): the robot's reference is its goal;
//  4. conflict: the lower-priority robot of the pair gets the via point P(t + dt) = P(t) + l tau for its
//     tool centre point (tau: unit vector from the other robot's closest point to its own, l =
//     k |d_act - clearance|, orientation held); IK of the via point, seeded from the current q, becomes
//     its joint reference. An obstacle is a robot that never yields; a via point never pushes a robot
//     towards an obstacle it is close to. Then the pair is predicted one cycle ahead (both filters stepped
//     on copies); if it would still be in conflict, the higher-priority robot modifies too, with -tau.
//  5. every reference goes through the robot's nonlinear filter -> q, qd, qdd within the limits.
//  6. optionally (guard), the new states are checked to be safe to brake from, against the other robots
//     and the obstacles, for a real robot within the tracking tolerance; a robot whose state is not brakes.
//  7. diagnostics and the per-robot status of the cycle.
// The baselines run in the same planner: None (straight to the goals), ZoneBlocking (one robot at a time
// in a shared box, the others wait at its border) and StopAndWait (the lower-priority robot of a
// conflicting pair holds until the clearance is back above d_act).
//
// Two calls run a cycle: update(input, output), the controller's cycle (measured joint states in,
// commands and a status per robot out), and step(), the simulation convenience with ideal tracking (the
// same cycle with no measurement). Live changes (goal, task priority, tool capsule, speed override,
// enable) take effect from the next cycle.
//
// Real time: update(), step() and every live change are noexcept, allocate nothing, and their cost is
// bounded (documented per call). Construction validates everything and throws std::invalid_argument
// naming the robot, capsule, obstacle or field. Units: metres, radians, seconds.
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
#include "ssvplan/coordination.hpp"
#include "ssvplan/nonlinear_filter.hpp"
#include "ssvplan/obstacle.hpp"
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
  Ok = 0,                  ///< no conflict; every robot heads for its goal
  Avoiding = 1,            ///< at least one robot follows a via point, waits or brakes
  IkFailed = 2,            ///< a via-point IK did not converge; that robot kept its last valid reference
  Finished = 3,            ///< every enabled robot rests at its goal
  Fault = 4,               ///< a robot reports tracking_error or error (see robot_status); the commands are valid:
                           ///< that robot brakes, the others go on and keep their margin to it
  Rejected = 5,            ///< a live change was refused (it would break the guard's margin now); nothing changed
  ErrorInvalidInput = -1,  ///< bad index, size, NaN or out-of-range argument; nothing was changed
};

constexpr const char* to_string(PlannerStatus status) noexcept {
  switch (status) {
    case PlannerStatus::Ok: return "ok";
    case PlannerStatus::Avoiding: return "avoiding";
    case PlannerStatus::IkFailed: return "ik_failed";
    case PlannerStatus::Finished: return "finished";
    case PlannerStatus::Fault: return "fault";
    case PlannerStatus::Rejected: return "rejected";
    case PlannerStatus::ErrorInvalidInput: return "invalid_input";
  }
  return "unknown";
}

constexpr bool is_error(PlannerStatus status) noexcept { return static_cast<int>(status) < 0; }

/// What one robot did in the last cycle. Negative values are faults (is_error).
enum class RobotStatus : int {
  Moving = 0,          ///< heads for its goal
  Avoiding = 1,        ///< follows a via point (ssv)
  Waiting = 2,         ///< holds: stop_and_wait, at a zone border, or speed override 0
  Braking = 3,         ///< the guard replaced its step by full braking
  Arrived = 4,         ///< rests at its goal
  Disabled = 5,        ///< disabled by set_enabled(false): it brakes to rest and holds; the others avoid it
  TrackingError = -1,  ///< its measured state left tracking_tolerance_rad of the command: it is brought to
                       ///< rest from the measured state and holds until set_enabled(true)
  Error = -2,          ///< its measurement this cycle was invalid (size, NaN, a joint outside its limits by
                       ///< more than the tracking tolerance, a velocity above twice v_max): it brakes
};

constexpr const char* to_string(RobotStatus status) noexcept {
  switch (status) {
    case RobotStatus::Moving: return "moving";
    case RobotStatus::Avoiding: return "avoiding";
    case RobotStatus::Waiting: return "waiting";
    case RobotStatus::Braking: return "braking";
    case RobotStatus::Arrived: return "arrived";
    case RobotStatus::Disabled: return "disabled";
    case RobotStatus::TrackingError: return "tracking_error";
    case RobotStatus::Error: return "error";
  }
  return "unknown";
}

constexpr bool is_error(RobotStatus status) noexcept { return static_cast<int>(status) < 0; }

/// One robot handed to the planner (setup).
struct PlannerRobot {
  std::string name;      ///< for diagnostics and error messages
  RobotModel model;      ///< copied into the planner (the planner owns what it uses)
  JointVector start{};   ///< joint vector at t = 0 (rad / m), within the limits
  JointVector goal{};    ///< joint vector of the goal, within the limits
  JointVector v_max{};   ///< rad/s per joint; empty = the model's v_max
  JointVector a_max{};   ///< rad/s^2 per joint; empty = the model's a_max (must then be finite)
  int task_priority{0};  ///< larger = more important task (e.g. 1 while holding a workpiece)
};

/// A named static obstacle handed to the planner (setup).
struct NamedObstacle {
  std::string name;  ///< for diagnostics and error messages, e.g. "table"
  Obstacle shape{};
};

/// Upper bound of PlannerSettings::guard_max_evaluations (the guard's fixed interval stack).
constexpr int kMaxGuardEvaluations = 64;
/// Largest number of static obstacles of a planner.
constexpr int kMaxObstacles = 32;
/// Largest PlannerSettings::latency_cycles.
constexpr int kMaxLatencyCycles = 15;
/// Longest rollout of the coordination layer (s of simulated time): coordination_horizon_s and
/// coordination_order_horizon_s. The worker simulates the whole planner that long for every candidate.
constexpr double kMaxCoordinationHorizonS = 10.0;
constexpr double kMaxCoordinationOrderHorizonS = 60.0;

struct PlannerSettings {
  double cycle_time_s{0.004};  ///< Ts, the control period
  PlannerMode mode{PlannerMode::Ssv};
  double activation_margin_m{0.0};  ///< d_act >= 0: react when clearance < d_act (paper: 0)
  double via_gain{1.5};             ///< k in l = k |d_act - clearance| (paper: 1.5)
  /// Brake-aware activation (beyond the paper): a pair is also in conflict when the clearance it would
  /// have lookahead_s from now, every capsule end point moving on at its current velocity (finite
  /// difference over the last cycle), is below d_act; the smaller of the two clearances sets the via
  /// length. 0 = the paper.
  double lookahead_s{0.0};
  /// Largest via-point displacement l (m); infinity = the paper.
  double max_via_length_m{std::numeric_limits<double>::infinity()};
  /// Beyond the paper: a yielding robot's via point also moves up to slide_length_m across tau, towards
  /// its goal, so that it slides past the other robot. 0 = the paper.
  double slide_length_m{0.0};
  /// Beyond the paper: a via point's tool orientation turns up to via_turn_rad (rad, >= 0) from the
  /// current orientation towards the goal's. The paper's via point keeps the current orientation; since
  /// it is formed anew every cycle from wherever the robot is, and the filter reaches no via point on a
  /// joint-space line that keeps the orientation, a robot that yields for long can wind its tool away
  /// (a UR5e turned its tool from down to up over 6 s). 0 = the paper.
  double via_turn_rad{0.0};
  /// Beyond the paper: deadlock resolution. A robot whose tool centre point has come no closer to its
  /// goal (by 2 mm) for deadlock_swap_s seconds ranks above the others until it rests at its goal; if it
  /// stalls for 2 deadlock_swap_s even so, it gives way again. 0 = off (the paper).
  double deadlock_swap_s{0.0};
  /// Beyond the paper: guaranteed separation. Before a new state is commanded, the guard checks that
  /// from it every robot could still brake to rest (each joint at its a_max) with no two capsules of
  /// different robots, and no capsule and obstacle, closer than guard_margin_m at any instant of this
  /// cycle's step and of the braking, for every real state within tracking_tolerance_rad of the command
  /// (swept_bound.hpp bounds the capsules over joint boxes). A robot whose step fails brakes instead.
  /// Off = the paper.
  bool guard{false};
  double guard_margin_m{0.005};  ///< clearance the guard keeps (m), >= 0
  /// Beyond the paper: the guard's escape (m, >= 0; 0 = off, the paper preset; 0.001 in recommended). A
  /// command must keep guard_margin_m + guard_escape_m; one that does not is still commanded if it keeps
  /// guard_margin_m and the state it would brake to rest at is no closer, for each robot pair it checks
  /// (and for the robot and the obstacles), than now. Without it, robots the guard brakes to rest at the
  /// margin can never move again: from a state at the margin no braking proof succeeds, not even for a
  /// motion straight away (the sweep bound does not know the direction). It helps when it exceeds what
  /// one cycle of full acceleration from rest sweeps. Every command keeps guard_margin_m either way.
  double guard_escape_m{0.0};
  /// Interval evaluations per check (1..kMaxGuardEvaluations) before the check gives up and counts as
  /// failed (the robot brakes): bounds the guard's cost per cycle.
  int guard_max_evaluations{12};
  /// How far a real joint may be from its command (rad, or m for a prismatic joint), after
  /// latency_cycles: the guard's guarantee covers every real state within it, and a measured state
  /// outside it is a tracking error. One value for every joint (tracking_tolerance_rad), or one per
  /// joint for every robot (tracking_tolerance_per_joint_rad, non-empty: overrides).
  double tracking_tolerance_rad{0.0};
  JointVector tracking_tolerance_per_joint_rad{};
  /// Cycles between a command and the measurement that reflects it (0..kMaxLatencyCycles): a measurement
  /// is compared with the command sent latency_cycles cycles earlier.
  int latency_cycles{0};
  bool synchronized{false};        ///< time-synchronized joints in the filters
  bool predict_both_modify{true};  ///< the paper's check whether the higher robot must modify too
  PriorityRule priority_rule{PriorityRule::TaskThenGoalDistance};
  std::vector<int> fixed_order{};  ///< robot indices, highest priority first (PriorityRule::Fixed)
  /// Via-point IK: a via point lies a few centimetres from the current pose, seeded there; 12 iterations
  /// bound the ones that cannot converge (every converging solve in the task suite took at most 7).
  IkOptions ik{IkMode::PositionHoldSeedOrientation, 12, 1e-7, 1e-7, 1e-2, 0.5};
  /// IK of a pose goal given to set_goal_pose (from the current state; bounds its cost).
  IkOptions goal_ik{IkMode::Pose, 100, 1e-9, 1e-9, 1e-2, 0.5};
  ZoneBox zone{};                         ///< the shared zone (ZoneBlocking only)
  int zone_precompute_max_cycles{20000};  ///< bound of the setup simulation that finds zone borders
  /// Bound of the goal-blocking simulation per robot in set_goal (cycles): see Planner::set_goal.
  int goal_blocking_max_cycles{1000};

  /// Beyond the paper: the coordination layer (coordination.hpp). When a robot has stalled for
  /// coordination_stall_s, a worker thread owned by the planner rolls the planner itself (same robots,
  /// settings and obstacles, coordination off) forward from a snapshot for coordination_horizon_s under
  /// candidate priority orders and retreat poses, and hands the best to the cycle if it beats going on.
  /// The cycle never waits for it (update()); step() (simulation) waits only when
  /// coordination_latency_s > 0 and the worker is not done by then, since simulated time is not wall
  /// time. Off = the paper.
  bool coordination{false};
  double coordination_stall_s{0.25};   ///< stall time (s) after which a request is made, > 0
  double coordination_horizon_s{1.5};  ///< simulated time (s) of each rollout, in (0, kMaxCoordinationHorizonS]
  /// Wall-clock time (s) after which the worker stops, > 0; real-time mode only (latency 0): with a
  /// fixed latency every candidate is evaluated, so that runs are reproducible.
  double coordination_budget_s{0.05};
  /// > 0: a result takes effect this long (simulated s) after its snapshot, for reproducible runs;
  /// 0: as soon as the worker is done (real time).
  double coordination_latency_s{0.05};
  double coordination_hold_s{2.0};  ///< how long a result holds at most (s), > 0
  /// Beyond the paper: the coordination layer also looks ahead when goals change (construction, reset,
  /// set_goal). It rolls the planner out from the new goals' first cycle for up to
  /// coordination_order_horizon_s, finds the robots that would meet, and tries priority orders of them
  /// (every order of up to 4 robots, rank by rank for more); the order that brings every robot to its
  /// goal first is handed to the cycle and holds until they are there. Needs coordination.
  bool coordination_on_goal{false};
  /// Simulated time (s) of each order rollout, in (0, kMaxCoordinationOrderHorizonS].
  double coordination_order_horizon_s{6.0};
  /// As coordination_latency_s, for the orders found when goals change (they take longer to compute: up
  /// to 24 rollouts to the goals): > 0 takes effect this long after the snapshot and every order is
  /// evaluated; 0 = as soon as the worker is done, cut at coordination_budget_s.
  double coordination_order_latency_s{0.3};
  /// How the worker looks for a way out (coordination.hpp). Ompl and Best need a build with OMPL
  /// (coordination_has_ompl()); the constructor throws otherwise.
  CoordinationStrategy coordination_strategy{CoordinationStrategy::Rollouts};

  /// Beyond the paper, for robot programs (Cell, cell.hpp; the Planner alone ignores it): a program robot
  /// starts its motion to the next target only when every moving capsule of it at that target keeps at
  /// least this clearance (m) to every moving capsule of each other robot at that robot's goal (the
  /// target it heads for or rests at); until then it waits at its current target. Robots whose targets
  /// overlap (a place on a shared fixture and the other robot's approach right above it) take turns
  /// instead of each blocking the other's goal. A wait that cannot end (robots waiting for each other's
  /// resting places, or for a robot that is done or has no program) is not kept: one of those robots, the
  /// one whose target keeps the most clearance, starts anyway. With the interlock (CellSettings::interlock)
  /// the zones alone sequence the robots and this is ignored. 0 = off (the paper), >= 0.
  double program_target_clearance_m{0.0};

  /// The shipped settings by name: "paper" (the source paper's method, the defaults) and "recommended"
  /// (everything beyond the paper that the task suite shows best: d_act 50 mm with a 0.2 s lookahead, a
  /// 50 mm via cap, 20 mm sliding, goal-blocking priority, deadlock swap after 0.5 s, the guard with a
  /// 5 mm margin, the coordination layer and, for programs, a 50 mm target clearance). Throws
  /// std::invalid_argument for another name.
  static PlannerSettings preset(const std::string& name);
  /// The names preset() knows.
  static std::vector<std::string> preset_names();
};

/// One robot pair in one cycle.
struct PairDiagnostics {
  int robot_a{-1};
  int robot_b{-1};
  double clearance_m{std::numeric_limits<double>::infinity()};  ///< min over all capsule pairs
  int capsule_a{-1};                                            ///< model capsule index of robot_a attaining it
  int capsule_b{-1};
  bool conflict{false};  ///< clearance (or the lookahead clearance) < activation_m
  /// The distance below which the pair is in conflict: d_act, or in the ssv mode with the guard, for a
  /// pair whose goals are closer than d_act (and at least the guard's rest margin apart), their
  /// clearance less 1 um: such robots arrive instead of hovering about d_act apart.
  double activation_m{0.0};
  bool both_modify{false};  ///< the prediction made the higher-priority robot modify too
  double predicted_clearance_m{std::numeric_limits<double>::infinity()};  ///< next cycle, after yielding
  /// Extrapolated (lookahead_s): exact below d_act; at or above it, a lower bound (the clearance now minus
  /// how far the capsules move to the extrapolation) that no rule reads.
  double lookahead_clearance_m{std::numeric_limits<double>::infinity()};
  Eigen::Vector3d point_a{Eigen::Vector3d::Zero()};  ///< closest point on robot_a's capsule axis
  Eigen::Vector3d point_b{Eigen::Vector3d::Zero()};
  Eigen::Vector3d direction{Eigen::Vector3d::UnitX()};  ///< unit, from point_b to point_a
};

/// One robot in one cycle.
/// Below this clearance (m) the per-cycle robot-obstacle clearances of the diagnostics are exact:
/// max(0.1 m, 2 d_act), at least twice what a rule reads (the ssv rule reacts below d_act and keeps off
/// obstacles within 2 d_act). Above it sensing may report a lower bound, which is cheaper to keep.
constexpr double obstacle_clearance_exact_below(double activation_margin_m) noexcept {
  return 2.0 * activation_margin_m > 0.1 ? 2.0 * activation_margin_m : 0.1;
}

struct RobotDiagnostics {
  RobotStatus status{RobotStatus::Moving};
  int rank{0};                              ///< 0 = highest priority this cycle
  bool yielded{false};                      ///< got a via point as the lower-priority robot of a pair
  bool modified{false};                     ///< its reference is a via point (yield, obstacle or both-modify)
  bool waiting{false};                      ///< holds (StopAndWait, zone border, speed override 0)
  bool holds_zone{false};                   ///< ZoneBlocking: owns the shared zone
  bool at_goal{false};                      ///< rests at its goal
  bool boosted{false};                      ///< ranked first because it stalled for deadlock_swap_s
  bool braking{false};                      ///< the guard replaced its step by full braking
  double stalled_s{0.0};                    ///< time since it last came 2 mm closer to its goal
  IkStatus ik_status{IkStatus::Converged};  ///< of this cycle's via-point IK (Converged if none ran)
  int ik_iterations{0};
  FilterStatus filter_status{FilterStatus::Arrived};
  double goal_distance_m{0.0};  ///< tool centre point to goal position
  double goal_blocking_m{0.0};  ///< PriorityInput::goal_blocking_m (0 unless the rule computes it)
  Eigen::Vector3d via_point{Eigen::Vector3d::Zero()};  ///< world, when modified
  /// Smallest clearance of its capsules to the static obstacles (infinity without obstacles), the model
  /// capsule and the obstacle index attaining it, and whether the ssv rule reacted to an obstacle. Exact
  /// below obstacle_clearance_exact_below(d_act); above it, a lower bound that is itself at least that
  /// (far obstacles are not queried exactly every cycle; the capsule and obstacle are then those of the
  /// bound). Planner::run's logs and the summaries compute exact clearances of their own.
  double obstacle_clearance_m{std::numeric_limits<double>::infinity()};
  int obstacle_capsule{-1};
  int obstacle{-1};
  bool obstacle_conflict{false};
  double tracking_error_rad{0.0};  ///< largest |measured - command| over its joints (0 without measurement)
};

struct CycleDiagnostics {
  std::int64_t cycle{0};
  double time_s{0.0};  ///< simulated time at the end of the cycle
  PlannerStatus status{PlannerStatus::Ok};
  double min_clearance_m{std::numeric_limits<double>::infinity()};  ///< robot-robot
  /// Robot-obstacle, exact below obstacle_clearance_exact_below(d_act), a lower bound at least that above.
  double min_obstacle_clearance_m{std::numeric_limits<double>::infinity()};
  double step_time_s{0.0};  ///< wall-clock time the cycle took
  /// Evaluations (FK + clearances) the guard made this cycle: of time intervals, and of single states that
  /// end a failing proof early.
  int guard_evaluations{0};
  int obstacle_queries{0};  ///< exact capsule-obstacle clearance queries this cycle (sensing and guard)
  int pair_count{0};
  int robot_count{0};
  std::array<PairDiagnostics, kMaxRobotPairs> pairs{};
  std::array<RobotDiagnostics, kMaxRobots> robots{};
};

/// What a robot's drives measured this cycle (the controller's input). Empty vectors: not measured (the
/// planner assumes the command was followed exactly).
struct RobotMeasurement {
  JointVector position{};  ///< rad (m); empty, or one value per joint
  JointVector velocity{};  ///< rad/s; optional: used when a robot is brought to rest from its measured state
};

struct CycleInput {
  std::array<RobotMeasurement, kMaxRobots> robots{};
};

/// One robot's command for the drives.
struct RobotCommand {
  JointVector position{};      ///< rad (m)
  JointVector velocity{};      ///< rad/s
  JointVector acceleration{};  ///< rad/s^2
  RobotStatus status{RobotStatus::Moving};
};

struct CycleOutput {
  PlannerStatus status{PlannerStatus::Ok};
  int robot_count{0};
  std::array<RobotCommand, kMaxRobots> robots{};
};

class Planner {
 public:
  /// Validates and copies everything; throws std::invalid_argument naming the robot, capsule, obstacle
  /// and field: a start or goal in contact with an obstacle or another robot's start or goal, with the
  /// guard a start closer than guard_margin_m (to robots or obstacles), a goal closer than it to an
  /// obstacle, and bad settings.
  Planner(std::vector<PlannerRobot> robots, PlannerSettings settings, std::vector<NamedObstacle> obstacles = {});
  ~Planner();
  Planner(Planner&&) noexcept;
  Planner& operator=(Planner&&) noexcept;
  Planner(const Planner&) = delete;
  Planner& operator=(const Planner&) = delete;

  /// The controller's cycle: measured states in, the commands of the next cycle out. A robot's first
  /// measurement (after construction, reset() or set_enabled(true)) synchronises its command with it;
  /// later ones are compared with the command of latency_cycles earlier (tracking_tolerance_rad). An
  /// invalid measurement makes that robot Error for this cycle (it brakes). Returns ErrorInvalidInput
  /// (nothing changed) only when the planner itself fails (a non-finite internal state). noexcept, no
  /// allocation; cost bounded as step().
  PlannerStatus update(const CycleInput& input, CycleOutput& output) noexcept;
  /// One control cycle with ideal tracking (update() without measurements). noexcept, no allocation;
  /// cost: one FK per robot, one clearance query per pair and per robot and obstacle, at most two IK
  /// solves of at most ik.max_iterations iterations per robot, one prediction per conflicting pair, at
  /// most three guard checks of guard_max_evaluations evaluations per pair and one per robot.
  PlannerStatus step() noexcept;
  /// Restarts from the start configurations at rest, with the construction-time goals, priorities,
  /// tool capsules and no override; every robot enabled.
  void reset() noexcept;

  // ---- live changes: noexcept, no allocation, take effect from the next cycle
  /// Robot i's new goal (joint vector within the limits). Rejected (nothing changed) when a moving
  /// capsule there would be closer to an obstacle than the construction allows a goal: guard_margin_m +
  /// guard_escape_m with the guard (it could never let the robot rest there), contact without; a goal
  /// equal to the current command (holding) is always taken. Resets its stall timer and progress. With
  /// PriorityRule::TaskThenGoalBlockingThenGoalDistance goal blocking is re-measured: every robot's move
  /// to its goal is simulated from its current state, at most goal_blocking_max_cycles cycles each, with
  /// one FK and n - 1 clearance queries per cycle (two KR6 at the default: at most ~1 ms, typically
  /// 0.2 ms for a 1 s move).
  PlannerStatus set_goal(int robot, const JointVector& goal) noexcept;
  /// Goal as a world tool pose: IK (settings.goal_ik) from the current command; IkFailed when it does not
  /// converge within the limits (the goal is unchanged). Then as set_goal.
  PlannerStatus set_goal_pose(int robot, const Eigen::Isometry3d& tool_pose_world) noexcept;
  /// Task priority (larger = more important; the paper raises it while a workpiece is held).
  PlannerStatus set_task_priority(int robot, int task_priority) noexcept;
  /// Tool/workpiece capsule in the tool frame (attach); radius 0 removes it (detach). With the guard a
  /// capsule that would be closer than guard_margin_m to a robot or obstacle now is Rejected.
  PlannerStatus set_tool_capsule(int robot, const Eigen::Vector3d& p0, const Eigen::Vector3d& p1,
                                 double radius) noexcept;
  /// Speed override in [0, 1]: scales v_max (a_max stays, so braking is unchanged); 0 holds the robot.
  PlannerStatus set_speed_override(int robot, double fraction) noexcept;
  /// Disabled: the robot brakes to rest and holds there; the others avoid it. Enabling clears a
  /// tracking error and synchronises the robot with its next measurement (so does enabling a robot with
  /// a joint of tracking tolerance 0); a robot that was only disabled goes on from its command.
  PlannerStatus set_enabled(int robot, bool enabled) noexcept;
  /// Hands a coordination result to the next cycle (e.g. from an external coordinator); the planner's
  /// own worker uses the same path. ErrorInvalidInput (nothing changed) for a bad index, size, NaN,
  /// a pose outside the limits or hold_s <= 0; a result for an old snapshot is checked when it would
  /// take effect and ignored if stale. noexcept, no allocation.
  PlannerStatus offer_coordination(const CoordinationResult& result) noexcept;
  /// How often and how long the coordination layer worked.
  const CoordinationStats& coordination_stats() const noexcept;

  /// Accessors. Precondition: an index is in [0, robot_count()) (pair_count(), obstacle_count() for pairs
  /// and obstacles), as for std::vector::operator[]: out of range is undefined behaviour, stopped by an
  /// assert in builds without NDEBUG. The live changes above check their index instead (ErrorInvalidInput),
  /// and the Python bindings check every index (IndexOutOfRangeError).
  int robot_count() const noexcept;
  int pair_count() const noexcept;
  int obstacle_count() const noexcept;
  const PlannerSettings& settings() const noexcept;
  const std::string& robot_name(int robot) const noexcept;
  const std::string& obstacle_name(int obstacle) const noexcept;
  const Obstacle& obstacle(int obstacle) const noexcept;
  const RobotModel& model(int robot) const noexcept;
  RobotStatus robot_status(int robot) const noexcept;
  bool enabled(int robot) const noexcept;
  int task_priority(int robot) const noexcept;
  double speed_override(int robot) const noexcept;
  const JointVector& position(int robot) const noexcept;      ///< commanded q (rad)
  const JointVector& velocity(int robot) const noexcept;      ///< commanded qd (rad/s)
  const JointVector& acceleration(int robot) const noexcept;  ///< commanded qdd (rad/s^2)
  const JointVector& reference(int robot) const noexcept;     ///< reference given to the filter
  const JointVector& goal(int robot) const noexcept;
  const JointVector& v_max(int robot) const noexcept;  ///< configured (without the override)
  const JointVector& a_max(int robot) const noexcept;
  /// Robot data (frames, tool pose, world capsules) at the state *before* the last step's filter update,
  /// i.e. the configuration the clearances in diagnostics() were computed for.
  const RobotData& data(int robot) const noexcept;
  const CycleDiagnostics& diagnostics() const noexcept;
  /// Clearance of every capsule pair of robot pair p in the last cycle, row-major: entry
  /// [k_a * data(robot_b).capsule_count() + k_b] for capsules k_a of robot_a and k_b of robot_b.
  const double* pair_clearances(int pair) const noexcept;
  /// Updates FK of every robot for the current commanded state (e.g. after the final step, for logging).
  void update_kinematics() noexcept;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace ssvplan
