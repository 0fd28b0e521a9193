// The decision rules of the paper's planner, separated from the robots so that they can be tested and
// replaced on their own: who ranks higher in a conflict, and where the yielding robot's via point goes.
// Header-only, noexcept, no allocation.
#pragma once

#include <array>
#include <cmath>

#include <Eigen/Core>

#include "ssvplan/types.hpp"

namespace ssvplan {

/// Largest number of robots a planner coordinates; pairs and diagnostics use fixed storage.
constexpr int kMaxRobots = 8;
constexpr int kMaxRobotPairs = kMaxRobots * (kMaxRobots - 1) / 2;

/// What decides who yields in a conflict.
enum class PriorityRule : int {
  /// The paper's rule: (1) the higher task_priority (e.g. holding a workpiece) ranks higher; (2) on a
  /// tie, the robot whose tool centre point is closer to its goal ranks higher; (3) then the lower index.
  TaskThenGoalDistance = 0,
  /// A fixed order given at setup (first = highest priority).
  Fixed = 1,
  /// Beyond the paper: as TaskThenGoalDistance, but between (1) and (2) a robot whose goal pose lies in
  /// another robot's way ranks lower, the less in the way the higher. "In the way" is measured at setup
  /// (and on set_goal) by moving every robot on its own to its goal and taking the clearance to each
  /// other robot resting at its goal (PriorityInput::goal_blocking_m). A robot that goes first should be
  /// one whose goal the others can pass: ranked the other way round, the paper's method leaves the
  /// later robot facing a robot at rest in its path, a local minimum it cannot leave.
  TaskThenGoalBlockingThenGoalDistance = 2,
};

/// What the planner knows of one robot when it ranks them.
struct PriorityInput {
  int task_priority{0};         ///< larger = more important task
  double goal_distance_m{0.0};  ///< distance of the tool centre point from its goal position
  int fixed_rank{0};            ///< position in the fixed order (0 = highest); used by Fixed
  bool boosted{false};          ///< stalled for longer than deadlock_swap_s: ranks above the others
  /// How far the robot's goal pose intrudes into the others' paths: max(0, d_act - the smallest
  /// clearance between it resting at its goal and another robot moving to its own goal) (m). Used by
  /// TaskThenGoalBlockingThenGoalDistance.
  double goal_blocking_m{0.0};
  /// Position in a priority order of the coordination layer (0 = first); kMaxRobots = not in one. Ranks
  /// after `boosted` and before every rule's own criteria.
  int order_rank{kMaxRobots};
};

/// True when robot a ranks strictly higher than robot b under the rule (ties broken by index). A boosted
/// robot (one that made no progress towards its goal for deadlock_swap_s) ranks above any other first,
/// then the coordination layer's order (PriorityInput::order_rank), then the rule.
inline bool ranks_higher(PriorityRule rule, const PriorityInput& a, int index_a, const PriorityInput& b,
                         int index_b) noexcept {
  if (a.boosted != b.boosted) return a.boosted;
  if (a.order_rank != b.order_rank) return a.order_rank < b.order_rank;
  if (rule == PriorityRule::Fixed) {
    if (a.fixed_rank != b.fixed_rank) return a.fixed_rank < b.fixed_rank;
    return index_a < index_b;
  }
  if (a.task_priority != b.task_priority) return a.task_priority > b.task_priority;
  if (rule == PriorityRule::TaskThenGoalBlockingThenGoalDistance && a.goal_blocking_m != b.goal_blocking_m)
    return a.goal_blocking_m < b.goal_blocking_m;
  if (a.goal_distance_m != b.goal_distance_m) return a.goal_distance_m < b.goal_distance_m;
  return index_a < index_b;
}

/// Ranks `count` robots: rank[i] = 0 for the highest priority. Insertion sort over at most kMaxRobots.
inline void rank_robots(PriorityRule rule, const PriorityInput* inputs, int count,
                        std::array<int, kMaxRobots>& rank) noexcept {
  std::array<int, kMaxRobots> order{};
  for (int i = 0; i < count; ++i) {
    int j = i;
    while (j > 0 && ranks_higher(rule, inputs[i], i, inputs[order[static_cast<std::size_t>(j - 1)]],
                                 order[static_cast<std::size_t>(j - 1)])) {
      order[static_cast<std::size_t>(j)] = order[static_cast<std::size_t>(j - 1)];
      --j;
    }
    order[static_cast<std::size_t>(j)] = i;
  }
  for (int r = 0; r < count; ++r) rank[static_cast<std::size_t>(order[static_cast<std::size_t>(r)])] = r;
}

/// Length of the via-point displacement, l = k |d_act - clearance| (m). With the paper's d_act = 0 this
/// is its l = 1.5 |d_safe - d_min|, since clearance = d_min - d_safe.
inline double via_length(double gain, double activation_margin_m, double clearance_m) noexcept {
  return gain * std::abs(activation_margin_m - clearance_m);
}

/// Where a joint at q (rad) moving at qd (rad/s) stops when it brakes at a (rad/s^2): q + qd |qd| / 2a.
/// Used as the hold reference so that a waiting robot stops smoothly instead of turning back.
template <class Vector>
Vector stopping_point(const Vector& q, const Vector& qd, const Vector& a_max) noexcept {
  return q + (qd.cwiseProduct(qd.cwiseAbs()).cwiseQuotient(2.0 * a_max));
}

}  // namespace ssvplan
