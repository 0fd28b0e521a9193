// The coordination layer's OMPL strategy, seen from the worker: a planning problem in the composite joint
// space of a group of robots, the others frozen, and the plan as composite waypoints. OMPL itself stays
// in coordination_ompl.cpp; without SSVPLAN_WITH_OMPL, plan_composite() finds nothing.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "ssvplan/coordination.hpp"
#include "ssvplan/obstacle.hpp"
#include "ssvplan/robot_model.hpp"

namespace ssvplan::internal {

struct CompositeProblem {
  int robot_count{0};
  std::array<const RobotModel*, kMaxRobots> models{};
  std::array<bool, kMaxRobots> in_group{};      // planned for; the others stay at start
  std::array<JointVector, kMaxRobots> start{};  // every robot (the frozen ones: where they stay)
  std::array<JointVector, kMaxRobots> goal{};   // the group's robots
  const Obstacle* obstacles{nullptr};
  int obstacle_count{0};
  /// Clearance every state of the plan keeps between capsules of different robots and between moving
  /// capsules and obstacles (m); lowered to what the start or goal has, but never below floor_m.
  double clearance_m{0.0};
  double floor_m{0.0};
  /// Largest composite joint step (rad, L2 over the group's joints) between checked states of a motion.
  double motion_step_rad{0.02};
  unsigned iterations{0};    // RRT-Connect's termination: this many iterations
  double time_limit_s{0.0};  // > 0: also stop after this wall-clock time (real time only)
  std::uint32_t seed{1};     // OMPL's sampler, planner and simplifier RNGs
};

/// Plans with RRT-Connect and simplifies the path. On success fills waypoint_count, path_robot and
/// waypoints of `out` (the last waypoint is the goal) and returns true. Never throws; allocates (the
/// worker thread only).
bool plan_composite(const CompositeProblem& problem, CoordinationResult& out) noexcept;

}  // namespace ssvplan::internal
