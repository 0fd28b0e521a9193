// The coordination layer's result and statistics: what a look-ahead above the real-time planner hands to
// its cycle (a robot that ranks first, optionally a robot that retreats to an intermediate joint
// reference first, or a list of composite waypoints for a group of robots), and how often and how long
// it worked.
//
// The layer only changes references and priorities: the ssv rule and the guard run every cycle
// unchanged, so the guard's margin never depends on it. A result is validated by the cycle before it
// takes effect (indices, sizes, finite values within the joint limits, and for a result computed for a
// snapshot: the same goals and enabled robots, and robots still near the snapshot's state); an invalid
// or stale result is ignored and counted.
#pragma once

#include <array>
#include <cstdint>

#include "ssvplan/planning_rules.hpp"
#include "ssvplan/types.hpp"

namespace ssvplan {

/// How the coordination layer's worker looks for a way out of a stall.
enum class CoordinationStrategy : int {
  /// Rollouts of the planner itself under candidate priority orders and retreat poses.
  Rollouts = 0,
  /// Composite-space planning with OMPL (RRT-Connect) for the stalled group, other robots frozen; needs a
  /// build with OMPL (coordination_has_ompl()).
  Ompl = 1,
  /// Both: the OMPL plan competes with the rollout candidates by the same rollout score.
  Best = 2,
};

/// Whether this build has the OMPL strategy (built with SSVPLAN_WITH_OMPL).
bool coordination_has_ompl() noexcept;

/// Largest number of composite waypoints in a CoordinationResult.
constexpr int kMaxCoordinationWaypoints = 16;

/// What the coordination layer hands to the cycle. A leader or retreat holds until the leader rests at its
/// goal; a priority order until every robot in it rests at its goal; either for hold_s seconds at most,
/// and ends when a robot stalls again.
struct CoordinationResult {
  /// The snapshot it was computed for (CoordinationStats::last_request); 0 = computed for the current
  /// state (an external coordinator calling Planner::offer_coordination), checked against nothing older.
  std::uint64_t request{0};
  int leader{-1};                  ///< robot that ranks above every other while the result holds; -1 = none
  int retreat_robot{-1};           ///< robot whose reference is retreat_position instead of its goal; -1 = none
  JointVector retreat_position{};  ///< rad (m): within the robot's joint limits
  double hold_s{0.0};              ///< > 0: how long the result holds at most (s)
  /// A priority order: order[0..order_count) rank in this order, first = highest, above the robots not
  /// in it and above the priority rule (PriorityInput::order_rank); distinct robot indices.
  std::array<int, kMaxRobots> order{};
  int order_count{0};
  /// Composite waypoints for the robots with path_robot[i] set (none may be retreat_robot): while the
  /// result holds, each such robot's reference is its joint vector in the current waypoint,
  /// waypoints[k][i] (rad (m), within its joint limits); the group moves on to the next waypoint once
  /// every one of them is within the tolerance of the current one. 0 = no waypoints.
  int waypoint_count{0};  ///< 0..kMaxCoordinationWaypoints
  std::array<bool, kMaxRobots> path_robot{};
  std::array<std::array<JointVector, kMaxRobots>, kMaxCoordinationWaypoints> waypoints{};
};

/// How the coordination layer worked so far (since construction or reset()).
struct CoordinationStats {
  std::int64_t requests{0};       ///< snapshots handed to the worker (a robot stalled, or goals changed)
  std::int64_t goal_requests{0};  ///< of them, because goals changed (coordination_on_goal)
  std::int64_t applied{0};        ///< results that took effect (a change was found and was still valid)
  std::int64_t unchanged{0};      ///< results that found nothing better than going on with the local method
  std::int64_t discarded{0};      ///< results ignored: stale (goal changed, robot disabled or moved) or invalid
  std::int64_t over_budget{0};    ///< requests whose worker stopped at coordination_budget_s
  std::int64_t plans{0};          ///< OMPL plans found (strategies "ompl" and "best")
  std::int64_t plan_failures{0};  ///< OMPL plans asked for and not found
  double compute_s_total{0.0};    ///< wall-clock time the worker computed (s)
  double compute_s_max{0.0};
  double last_compute_s{0.0};
  double active_s{0.0};           ///< simulated time a result was in force (s)
  std::uint64_t last_request{0};  ///< id of the newest snapshot (0 = none yet)
  bool pending{false};            ///< a request is being worked on
  bool active{false};             ///< a result is in force this cycle
  int leader{-1};                 ///< of the result in force
  int retreat_robot{-1};
  std::array<int, kMaxRobots> order{};  ///< of the result in force, first = highest
  int order_count{0};
  int waypoints{0};  ///< of the result in force (0 = none)
};

}  // namespace ssvplan
