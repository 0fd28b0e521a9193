// What the planner's rule files share: Planner::Impl, its per-robot state split by rule, and the rules'
// entry points. Each rule lives in its own file under cpp/src/planner/:
//   setup.cpp         construction, validation, presets, reset
//   sensing.cpp       clearances of the current state: robot pairs, robot-obstacle, lookahead
//   ssv_rule.cpp      the paper's via points (and obstacles as robots that never yield)
//   baselines.cpp     stop_and_wait and zone_blocking
//   guard.cpp         the braking proof that keeps guard_margin_m (its search over time intervals:
//                     guard_proof.hpp)
//   goal_blocking.cpp the goal-blocking priority measure
//   deadlock.cpp      progress, stall timers and the priority swap
//   tracking.cpp      measured states: synchronisation, latency, tolerance, faults
//   live.cpp          live changes (goal, priority, tool, override, enable)
//   coordination.cpp  the coordination layer: its worker thread, rollouts and the cycle's handoff
//   coordination_ompl.cpp  its OMPL strategy (composite_plan.hpp; OMPL appears nowhere else)
//   cycle.cpp         the cycle that composes them, and the accessors
// Nothing here allocates after construction; every rule is noexcept.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "guard_proof.hpp"
#include "ssvplan/planner.hpp"
#include "ssvplan/swept_bound.hpp"

namespace ssvplan {

namespace internal {

/// Progress towards the goal that resets the stall timer of deadlock resolution (m).
constexpr double kProgressM = 0.002;
/// Ring buffer length of past commands (latency).
constexpr int kHistory = kMaxLatencyCycles + 1;

/// How close to an obstacle the guard lets a robot come to rest: guard_margin_m + guard_escape_m (see
/// guard.cpp); 0 without the guard. Setup refuses goals, program targets and ways that need less.
inline double guard_rest_margin(const PlannerSettings& s) noexcept {
  return s.guard ? s.guard_margin_m + s.guard_escape_m : 0.0;
}

/// True when only the first joint moves capsule `k` (a capsule of the first link, as fitted to a base
/// column off its axis; the fixed ones too): its pose depends on q[0] alone.
inline bool moved_by_first_joint_only(const RobotModel& model, int k) noexcept {
  const KinematicChain& chain = model.chain();
  return chain.dof() >= 2 && model.capsule_frame(k) < chain.joint_segment(1);
}

/// Setup: why the guard could never let a robot move from `a` to `b`, or "" when nothing tells. A capsule
/// only the first joint moves (not fixed) depends on q[0] alone, and q[0] passes every value between the
/// ends whatever the other joints do. If such a capsule comes closer to an obstacle there than the guard
/// lets a robot come to rest (`need`: guard_margin_m + guard_escape_m), and than it was at `a` where that
/// is less (the escape moves a robot that starts closer away, never closer), the guard holds the robot
/// before it for ever. q[0] is scanned in steps that move no capsule point by more than 0.2 mm: a narrower
/// dip is missed, but every reason given is an exact clearance.
std::string blocked_first_joint_way(const RobotModel& model, const JointVector& a, const JointVector& b, double need,
                                    int obstacle_count, const std::function<const Obstacle&(int)>& obstacle,
                                    const std::function<std::string(int)>& obstacle_name);

}  // namespace internal

struct Planner::Impl {
  // ---- per-robot state, one struct per rule ------------------------------------------------------

  /// The cycle's core: the model, the commanded state, the goal and the reference of this cycle.
  struct Motion {
    std::string name;
    RobotModel model;
    RobotData data;                    // FK of the current command
    RobotData scratch;                 // IK, prediction and guard workspace
    DynamicNonlinearFilter filter;     // the commanded state
    DynamicNonlinearFilter before;     // the state before this cycle's step
    DynamicNonlinearFilter predicted;  // prediction and goal-blocking simulation
    JointVector start{};
    JointVector goal{};
    JointVector setup_goal{};  // the construction-time goal, which reset() restores
    JointVector reference{};
    JointVector last_valid_reference{};
    JointVector via{};
    JointVector ik_solution{};
    JointVector zero{};
    JointVector v_max{};  // configured; the override scales it
    Eigen::Vector3d goal_position{Eigen::Vector3d::Zero()};
    Eigen::Matrix3d goal_rotation{Eigen::Matrix3d::Identity()};  // the tool's at the goal
    Eigen::Vector3d displacement{Eigen::Vector3d::Zero()};
    int task_priority{0};
    int setup_task_priority{0};
    int fixed_rank{0};
    double speed_override{1.0};
    bool enabled{true};
    bool setup_has_tool{false};
    Capsule setup_tool{};
    bool forced_brake{false};  // this cycle: disabled, faulted or invalid measurement

    Motion(PlannerRobot&& setup, const JointVector& v, const JointVector& a, double ts, bool sync);
    int capsule_count() const noexcept { return model.capsule_count(); }
    /// Capsules whose shape changes with the joints: the ones checked against obstacles (a fixed capsule,
    /// RobotModel::capsule_fixed(), stands where the robot is mounted).
    bool capsule_moves(int k) const noexcept { return !model.capsule_fixed(k); }
  };

  /// Brake-aware activation: the joint state lookahead_s ahead and its capsules.
  struct Lookahead {
    JointVector position{};
    std::array<Capsule, kMaxCapsules> extrapolated{};
    /// How far any axis point of any capsule moves from now to the extrapolation (m): the largest end
    /// point shift (a point of a segment moves at most as far as its end points).
    double shift{0.0};
  };

  /// The guard's joint boxes and inflated capsules of one robot.
  struct GuardBox {
    DynamicNonlinearFilter candidate;
    JointVector lo{};
    JointVector hi{};
    JointVector centre{};
    JointVector half{};
    JointVector tolerance{};  // per joint: the real robot may be this far from the command
    std::array<Capsule, kMaxCapsules> inflated{};
    std::array<double, kMaxCapsules> sweep{};
    RobotData centre_data;   // frames at the centre of the box [inflated_n0, inflated_n1], and the capsules
                             // inflated_formed says (only inflate_box writes it)
    int swept_last{-2};      // the `last` that sweep covers from the current state; -2: none (the state changed)
    int braking_cycles{-1};  // brake_cycles() of the current state; -1: not yet formed (the state changed)
    std::array<int, kMaxDof> axis_braking_cycles{};  // per joint, formed with braking_cycles
    // The commanded joint positions at states n >= 0 of the guarded motion (guarded_position), for the
    // last kBrakeStates states asked for: a proof's intervals share their end points. -1: empty.
    static constexpr int kBrakeStates = 8;
    std::array<int, kBrakeStates> brake_state{};
    std::array<JointVector, kBrakeStates> brake_position{};
    int brake_next{0};
    // The interval [n0, n1] (each at most braking_cycles: the same box) that `inflated` holds, and which of
    // its capsules are formed; inflated_n0 = -3: none.
    int inflated_n0{-3};
    int inflated_n1{-3};
    std::array<bool, kMaxCapsules> inflated_formed{};
    // FK at one state of the guarded motion (state_kinematics): a proof's rest check and the escape's
    // pair_moves_away ask for the same rest state. state_n: that state, as min(n, braking_cycles) (every
    // later state is the same rest position, bit for bit); -3: none.
    RobotData state_data;
    int state_n{-3};

    /// The filter state was replaced: the sweep, the braking cycles and the inflated capsules formed from
    /// it are gone.
    void state_changed() noexcept {
      swept_last = -2;
      braking_cycles = -1;
      brake_state.fill(-1);
      inflated_n0 = -3;
      state_n = -3;
    }

    GuardBox(const DynamicNonlinearFilter& filter, const RobotModel& model)
        : candidate(filter), centre_data(model), state_data(model) {
      brake_state.fill(-1);
    }
  };

  /// Goal blocking: the capsules at the goal and how far they intrude into the others' paths.
  struct GoalBlocking {
    std::array<Capsule, kMaxCapsules> goal_capsules{};
    int goal_capsule_count{0};
    double blocking_m{0.0};
  };

  /// Zone blocking.
  struct Zone {
    bool needs_zone{false};
    bool zone_done{false};
    bool entered_zone{false};
    JointVector border{};
  };

  /// Deadlock resolution: progress towards the goal.
  struct Progress {
    double best_goal_distance{std::numeric_limits<double>::infinity()};
    double stalled_s{0.0};
    bool at_goal{false};
  };

  /// Measured states: the commands of the last cycles (latency), synchronisation and faults.
  struct Tracking {
    std::array<JointVector, internal::kHistory> sent{};
    int head{0};  // index of the newest command
    bool synchronise{true};
    // Start-up with a tolerance on every joint: the first measurement synchronises only if it lies outside
    // the tolerance of the start (within it, the command stays at the start, where the construction checked
    // every state within the tolerance against the margin).
    bool synchronise_if_outside{false};
    bool fault{false};    // latched tracking error, cleared by set_enabled(true)
    bool invalid{false};  // this cycle's measurement was invalid
    int unchecked{0};     // measurements to come that answer commands from before the last sync or correction
    double error_rad{0.0};
  };

  /// Robot-obstacle clearances of the current state.
  struct ObstacleContact {
    std::array<double, kMaxObstacles> clearance{};   // min over the robot's moving capsules
    std::array<double, kMaxObstacles> activation{};  // min(d_act, clearance of the motion to the goal)
    std::array<Eigen::Vector3d, kMaxObstacles> direction{};
    std::array<int, kMaxObstacles> capsule{};
    std::array<double, kMaxCapsules> capsule_min{};  // per capsule, min over obstacles (guard)
    // The obstacle rule holds for this obstacle: set below `activation`, kept until the clearance reaches
    // kObstacleReleaseFactor times it, cleared when the goal changes.
    std::array<bool, kMaxObstacles> engaged{};
  };

  /// Coordination layer: what makes a result computed for an old snapshot stale.
  struct CoordinationRobot {
    std::uint64_t goal_version{0};  // bumped by set_goal and reset
  };

  /// Coordination layer, planner-wide: the result in force and the handoff with the worker.
  struct Coordination {
    bool active{false};
    int leader{-1};
    int retreat_robot{-1};
    JointVector retreat_position{};
    std::array<int, kMaxRobots> order_rank{};  // of the result in force; kMaxRobots = not in its order
    int order_count{0};
    bool goal_request{false};       // goals changed: ask the worker for a priority order (coordination_on_goal)
    double request_latency_s{0.0};  // of the request in flight (s): its kind's latency setting
    // Composite waypoints (the OMPL strategy): the group's current waypoint, and how close the group
    // came to it (the largest joint error, rad) and when it last came closer, to end a plan that stalls.
    int waypoint_count{0};
    int waypoint{0};
    std::array<bool, kMaxRobots> path_robot{};
    std::array<std::array<JointVector, kMaxRobots>, kMaxCoordinationWaypoints> waypoints{};
    double waypoint_error{std::numeric_limits<double>::infinity()};
    std::int64_t waypoint_progress_cycle{0};
    std::int64_t until_cycle{0};
    std::int64_t next_request_cycle{0};
    std::int64_t apply_cycle{0};  // a received result takes effect from this cycle
    bool has_incoming{false};     // a result waits for apply_cycle
    CoordinationResult incoming{};
    bool has_offer{false};  // from offer_coordination
    CoordinationResult offer{};
    CoordinationStats stats{};
    double waited_s{0.0};  // this cycle: how long step() waited for the worker (simulation only)
  };

  /// The worker thread and its simulation planner (coordination.cpp). On the heap: its thread keeps
  /// pointing at it while the Planner moves.
  struct Worker;
  struct WorkerDeleter {
    void operator()(Worker* worker) const noexcept;
  };

  /// What the cycle hands to the worker: a fixed-size copy of the state (coordination.cpp).
  struct SnapshotRobot {
    JointVector position{};
    JointVector velocity{};
    JointVector goal{};
    JointVector last_valid_reference{};
    int task_priority{0};
    double speed_override{1.0};
    bool movable{false};  // enabled and not faulted
    bool stalled{false};  // stalled for coordination_stall_s
    std::uint64_t goal_version{0};
    double blocking_m{0.0};
    Progress progress{};
    Lookahead lookahead{};
    std::array<bool, kMaxObstacles> obstacle_engaged{};  // ObstacleContact::engaged
  };
  struct Snapshot {
    std::uint64_t id{0};
    std::int64_t cycle{0};
    int robot_count{0};
    int boosted{-1};
    bool goal_request{false};  // asked because goals changed: the worker looks for a priority order
    std::array<SnapshotRobot, kMaxRobots> robots{};
    std::array<double, kMaxRobotPairs> pair_clearance{};
  };

  /// Robot-obstacle sensing across cycles, per capsule k and obstacle o (index k * kMaxObstacles + o):
  /// this cycle's lower bound of the clearance (exact where `exact` is set), and the last exact clearance
  /// carried forward by how far the capsule can have moved since (capsule_sweep_bound of every cycle's
  /// joint step, summed in `travelled`), so that most exact queries are answered by a bound.
  struct ObstacleCache {
    std::array<double, kMaxCapsules * kMaxObstacles> now{};       // lower bound of this cycle's clearance
    std::array<bool, kMaxCapsules * kMaxObstacles> exact{};       // `now` is the exact clearance
    std::array<double, kMaxCapsules * kMaxObstacles> anchored{};  // exact clearance + travelled[k] then
    std::array<double, kMaxCapsules> travelled{};                 // per capsule, summed sweep bounds (m)
    JointVector position{};                                       // the state `travelled` was last advanced to
    bool valid{false};  // cleared by anything that changes the geometry or jumps the state
  };
  static std::size_t cache_entry(int capsule, int obstacle) noexcept {
    return static_cast<std::size_t>(capsule * kMaxObstacles + obstacle);
  }

  // ---- the planner ------------------------------------------------------------------------------

  PlannerSettings settings;
  std::vector<Motion> robots;
  std::vector<Lookahead> lookahead;
  std::vector<GuardBox> boxes;
  // Whether a proof of the pair, and the robot's obstacle proof, failed in the guard's last cycle.
  std::array<bool, kMaxRobotPairs> pair_held{};
  std::array<bool, kMaxRobots> obstacle_held{};
  // The pair's exact clearance at the robots' commands (data), formed once per guard() for the escape
  // (pair_moves_away): every candidate of the pair compares with it, and braking does not change data.
  std::array<double, kMaxRobotPairs> pair_now_clearance{};
  std::array<bool, kMaxRobotPairs> pair_now_formed{};
  // [pair or robot][0: the margin with the escape, 1: the margin alone]
  std::array<std::array<internal::ProofPartition, 2>, kMaxRobotPairs> pair_partition{};
  std::array<std::array<internal::ProofPartition, 2>, kMaxRobots> obstacle_partition{};
  std::uint64_t guard_cycle{0};  // guard() calls: which partitions this cycle wrote (RestCheck::cycle)
  /// Forget every kept proof partition (reset, a loaded snapshot): the cycles after it then do not depend
  /// on what ran before.
  void forget_proofs() noexcept {
    for (auto& variants : pair_partition)
      for (internal::ProofPartition& p : variants) p.valid = false;
    for (auto& variants : obstacle_partition)
      for (internal::ProofPartition& p : variants) p.valid = false;
  }
  std::vector<GoalBlocking> blocking;
  std::vector<Zone> zones;
  std::vector<Progress> progress;
  std::vector<Tracking> tracking;
  std::vector<ObstacleContact> contacts;
  std::array<ObstacleCache, kMaxRobots> obstacle_cache{};
  std::vector<NamedObstacle> obstacles;
  std::vector<std::pair<int, int>> pairs;
  // Each robot's capsules at its goal (with its tool), and per pair the activation distance of the ssv
  // rule: d_act, or just below the clearance of the two goals where that is under d_act (measure_goal_pairs).
  std::array<std::array<Capsule, kMaxCapsules>, kMaxRobots> goal_capsules{};
  std::array<int, kMaxRobots> goal_capsule_count{};  // 0: not formed yet (or no capsules)
  std::array<double, kMaxRobotPairs> pair_activation{};
  // Every capsule pair's clearance (pairs x kMaxCapsules^2), computed only where it is read (pair_matrix):
  // sense_pairs() finds each pair's minimum by branch and bound, and the guard needs the whole matrix only
  // for robots that come near each other.
  std::vector<double> pair_clearances;
  std::array<bool, kMaxRobotPairs> pair_matrix_ready{};  // pair_clearances of the pair are this cycle's
  std::array<bool, kMaxRobotPairs> pair_matrix_read{};   // read since the last sense_pairs()
  std::array<bool, kMaxRobotPairs> pair_sensed{};        // diagnostics.pairs[p].clearance_m is this cycle's minimum
  std::array<std::array<Capsule, kMaxCapsules>, kMaxRobots> sensed_capsules{};  // as sense_pairs() saw them
  std::array<int, kMaxRobots> sensed_count{};
  // The sensed capsules as the branch and bound reads them, filled at most once a cycle for all the
  // robot's pairs (every robot has at most kMaxCapsules = internal::kBufferedCapsules), whether they are
  // valid (non-empty, finite, radii >= 0: what min_clearance() checks), and whether both are formed.
  std::array<internal::SetBuffers, kMaxRobots> sensed_buffers{};
  std::array<bool, kMaxRobots> sensed_valid{};
  std::array<bool, kMaxRobots> sensed_buffered{};
  CycleDiagnostics diagnostics;
  CycleOutput output;  // of step()
  std::array<PriorityInput, kMaxRobots> priority_inputs{};
  std::array<int, kMaxRobots> rank{};
  int zone_holder{-1};
  int boosted{-1};
  std::int64_t cycle{0};
  std::vector<CoordinationRobot> coordination_robots;
  Coordination coordination;
  std::unique_ptr<Worker, WorkerDeleter> worker;

  int robot_count() const noexcept { return static_cast<int>(robots.size()); }
  int obstacle_count() const noexcept { return static_cast<int>(obstacles.size()); }

  // setup.cpp
  void validate_configurations() const;  // throws: starts and goals in contact
  void reset() noexcept;

  // cycle.cpp
  PlannerStatus run_cycle(const CycleInput* input, CycleOutput& out) noexcept;

  // tracking.cpp
  void read_measurement(int i, const RobotMeasurement* measurement) noexcept;
  void record_command(int i) noexcept;
  /// A faulted robot's command moves by what its measurement says it is off from the command it answers.
  void follow_measurement(int i, const JointVector& measured, const JointVector& sent,
                          const JointVector* velocity) noexcept;

  // sensing.cpp
  void extrapolate(int i) noexcept;
  bool sense_pairs() noexcept;                           // returns whether any pair is in conflict
  const double* pair_matrix(std::size_t pair) noexcept;  // pair_clearances of the pair, computed if need be
  bool sense_obstacles() noexcept;                       // whether any robot is in conflict with an obstacle (d_act)
  void obstacle_clearances(int i, const RobotData& data, const Capsule* capsules, ObstacleContact& out,
                           ObstacleCache* cache = nullptr) noexcept;
  void advance_obstacle_cache(int i) noexcept;  // the current state (data), before obstacle_clearances
  double obstacle_activation(int i, int o) const noexcept;
  void measure_goal_obstacles(int i) noexcept;
  /// The capsules of robot i at its goal (robot.scratch holds its FK there) and the activation of its pairs.
  void measure_goal_pairs(int i) noexcept;
  /// The ssv rule's activation distance of pair p (d_act outside the ssv mode).
  double activation_of_pair(std::size_t p) const noexcept {
    return settings.mode == PlannerMode::Ssv ? pair_activation[p] : settings.activation_margin_m;
  }
  /// Robot i's goal pose (FK of robot.goal) and its obstacle clearances (measure_goal_obstacles): what
  /// every change of goal (construction, set_goal, reset, a coordination snapshot) forms.
  void form_goal(int i) noexcept;
  /// Whether a moving capsule of robot i's FK `at` is closer to an obstacle than guard_rest_margin(): a
  /// goal there is Rejected by set_goal (the construction refuses it).
  bool goal_near_obstacle(int i, const RobotData& at) const noexcept;

  // ssv_rule.cpp
  void plan_ssv(bool any_pair_conflict, bool& ik_failed) noexcept;
  bool ik_to_displaced(int i, RobotDiagnostics& diag) noexcept;
  void keep_off_obstacles(int i) noexcept;

  // baselines.cpp
  void plan_stop_and_wait() noexcept;
  void plan_zone_blocking() noexcept;
  void precompute_zone_borders() noexcept;

  // guard.cpp
  void guard(std::array<bool, kMaxRobots>& braking) noexcept;
  // The braking proofs at a margin (held: the proof failed last cycle), and the guard's two-level check
  // of each: guard_margin_m + guard_escape_m, else the escape (see guard.cpp).
  bool pair_safe(std::size_t pair, int& evaluations, bool held, int variant) noexcept;
  bool obstacles_safe(int i, int& evaluations, bool held, int variant) noexcept;
  bool pair_guarded(std::size_t pair, int& evaluations, bool held) noexcept;
  bool obstacles_guarded(int i, int& evaluations, bool held) noexcept;
  bool pair_moves_away(std::size_t pair) noexcept;
  bool obstacles_move_away(int i) noexcept;
  void brake(int i, std::array<bool, kMaxRobots>& braking) noexcept;
  void motion_box(int i, int n0, int n1) noexcept;
  void sweep_from_current(int i) noexcept;
  void sweep_whole_motion(int i, int last) noexcept;  // motion_box(i, -1, last) and its sweep, once per state
  void inflate_box(int i, const bool* needed, bool kinematics) noexcept;      // needed: per capsule, or all
  void inflate_interval(int i, int n0, int n1, const bool* needed) noexcept;  // motion_box + inflate_box, kept
  bool state_kinematics(int i, int n) noexcept;  // FK into the box's state_data at state n (false: FK failed)
  int brake_cycles(int i) noexcept;
  double guarded_position(int i, int j, int n) noexcept;
  /// Every joint's guarded_position at state n >= 0, kept for the robot's other intervals of this state.
  const JointVector& braked_positions(int i, int n) noexcept;
  /// Clearance of robot i's capsules (at data) inflated by the tolerance sweep to everything else now.
  double immediate_clearance(int i) noexcept;

  // goal_blocking.cpp
  void compute_goal_blocking(int max_cycles) noexcept;

  // deadlock.cpp
  void update_progress(int i, double goal_distance_m) noexcept;
  void resolve_deadlock() noexcept;

  // coordination.cpp
  void start_worker(std::vector<PlannerRobot> robots, std::vector<NamedObstacle> obstacles);
  void coordinate(bool simulation) noexcept;  // the cycle's handoff: poll, validate, apply, request
  bool result_valid(const CoordinationResult& result) const noexcept;  // indices, sizes, values
  bool result_current(const CoordinationResult& result, const Snapshot& snapshot) const noexcept;
  void apply_result(const CoordinationResult& result) noexcept;
  void end_coordination() noexcept;
  void enforce_coordination() noexcept;  // the result in force: priorities and the retreat reference
  bool follow_waypoints() noexcept;      // moves on along the waypoints; false: done, or stalled
  void take_snapshot(Snapshot& snapshot) const noexcept;
  void load_snapshot(const Snapshot& snapshot) noexcept;  // the worker's simulation planner
  void reset_coordination() noexcept;
  /// How long after its snapshot a result of this kind takes effect in the rollouts (s).
  double request_latency_s(bool goal_request) const noexcept;
};

}  // namespace ssvplan
