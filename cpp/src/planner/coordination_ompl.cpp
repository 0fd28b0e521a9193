// The coordination layer's OMPL strategy: RRT-Connect in the composite joint space of the stalled group
// (joint limits as bounds), the other robots frozen, the project's capsule clearances as the validity
// check, then OMPL's path simplifier. Runs on the worker thread only, so it may allocate. Reproducible:
// an iteration count ends the search (a wall-clock limit only in real time), and every OMPL random
// generator it creates is seeded locally from the request.
#include "composite_plan.hpp"

#ifdef SSVPLAN_WITH_OMPL

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <mutex>
#include <ompl/base/PlannerTerminationCondition.h>
#include <ompl/base/ProblemDefinition.h>
#include <ompl/base/ScopedState.h>
#include <ompl/base/SpaceInformation.h>
#include <ompl/base/StateValidityChecker.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/base/terminationconditions/IterationTerminationCondition.h>
#include <ompl/geometric/PathGeometric.h>
#include <ompl/geometric/PathSimplifier.h>
#include <ompl/geometric/planners/rrt/RRTConnect.h>
#include <ompl/util/Console.h>

#include "ssvplan/capsule.hpp"

namespace ob = ompl::base;
namespace og = ompl::geometric;

namespace ssvplan {

bool coordination_has_ompl() noexcept { return true; }

namespace internal {

namespace {

/// Longest composite segment (rad, L2 over the group's joints) between two waypoints: longer ones are
/// split while there is room, so that the robots, which each move on to the waypoint at their own
/// speed, stay near the straight composite segment that was checked.
constexpr double kMaxSegmentRad = 0.6;
/// RRT-Connect's largest extension (rad, L2 over the group's joints).
constexpr double kRangeRad = 1.0;

// The RNGs OMPL's classes own are protected members: these subclasses give them a local seed.
class SeededSampler : public ob::RealVectorStateSampler {
 public:
  SeededSampler(const ob::StateSpace* space, std::uint32_t seed) : ob::RealVectorStateSampler(space) {
    rng_.setLocalSeed(seed);
  }
};

class SeededRRTConnect : public og::RRTConnect {
 public:
  SeededRRTConnect(const ob::SpaceInformationPtr& si, std::uint32_t seed) : og::RRTConnect(si) {
    rng_.setLocalSeed(seed);
  }
};

class SeededSimplifier : public og::PathSimplifier {
 public:
  SeededSimplifier(const ob::SpaceInformationPtr& si, std::uint32_t seed) : og::PathSimplifier(si) {
    rng_.setLocalSeed(seed);
  }
};

/// Capsule clearances of a composite state: every pair of robots with at least one in the group, and
/// the group's moving capsules against the obstacles.
class Clearance : public ob::StateValidityChecker {
 public:
  Clearance(const ob::SpaceInformationPtr& si, const CompositeProblem& problem)
      : ob::StateValidityChecker(si), problem_(problem) {
    for (int i = 0; i < problem.robot_count; ++i) {
      const RobotModel& model = *problem.models[static_cast<std::size_t>(i)];
      data_.emplace_back(model);
      forward_kinematics(model, data_.back(), problem.start[static_cast<std::size_t>(i)]);
      if (problem.in_group[static_cast<std::size_t>(i)]) group_.push_back(i);
    }
  }

  void set_threshold(double threshold_m) { threshold_m_ = threshold_m; }

  bool isValid(const ob::State* state) const override { return clearance_of(state, threshold_m_) >= threshold_m_; }

  /// The smallest clearance (m), or any value below `stop_below` as soon as one is found.
  double clearance_of(const ob::State* state, double stop_below) const {
    const auto* values = state->as<ob::RealVectorStateSpace::StateType>()->values;
    int offset = 0;
    for (int i : group_) {
      const RobotModel& model = *problem_.models[static_cast<std::size_t>(i)];
      JointVector q(model.dof());
      for (int j = 0; j < model.dof(); ++j) q[j] = values[offset + j];
      offset += model.dof();
      if (forward_kinematics(model, data_[static_cast<std::size_t>(i)], q) != Result::Ok)
        return -std::numeric_limits<double>::infinity();
    }
    double best = std::numeric_limits<double>::infinity();
    for (int i : group_) {
      const RobotData& di = data_[static_cast<std::size_t>(i)];
      for (int other = 0; other < problem_.robot_count; ++other) {
        // Each group pair once; frozen robots against every group robot.
        if (other == i || (problem_.in_group[static_cast<std::size_t>(other)] && other < i)) continue;
        const RobotData& dj = data_[static_cast<std::size_t>(other)];
        double c = std::numeric_limits<double>::infinity();
        if (min_clearance_value(di.capsules(), static_cast<std::size_t>(di.capsule_count()), dj.capsules(),
                                static_cast<std::size_t>(dj.capsule_count()), c, best) != Result::Ok)
          continue;  // a robot without capsules
        best = std::min(best, c);
        if (best < stop_below) return best;
      }
      const RobotModel& model = *problem_.models[static_cast<std::size_t>(i)];
      for (int k = 0; k < di.capsule_count(); ++k) {
        if (model.capsule_fixed(k)) continue;  // a fixed capsule stands on something
        for (int o = 0; o < problem_.obstacle_count; ++o) {
          best = std::min(best, capsule_obstacle_clearance(di.capsules()[k], problem_.obstacles[o]).clearance);
          if (best < stop_below) return best;
        }
      }
    }
    return best;
  }

 private:
  const CompositeProblem& problem_;
  mutable std::vector<RobotData> data_;
  std::vector<int> group_;
  double threshold_m_{0.0};
};

void to_state(const CompositeProblem& p, const std::array<JointVector, kMaxRobots>& q, ob::State* state) {
  auto* values = state->as<ob::RealVectorStateSpace::StateType>()->values;
  int offset = 0;
  for (int i = 0; i < p.robot_count; ++i) {
    if (!p.in_group[static_cast<std::size_t>(i)]) continue;
    const RobotModel& model = *p.models[static_cast<std::size_t>(i)];
    for (int j = 0; j < model.dof(); ++j)
      values[offset + j] = std::clamp(q[static_cast<std::size_t>(i)][j], model.lower()[j], model.upper()[j]);
    offset += model.dof();
  }
}

void from_state(const CompositeProblem& p, const ob::State* state, std::array<JointVector, kMaxRobots>& q) {
  const auto* values = state->as<ob::RealVectorStateSpace::StateType>()->values;
  int offset = 0;
  for (int i = 0; i < p.robot_count; ++i) {
    if (!p.in_group[static_cast<std::size_t>(i)]) continue;
    const int dof = p.models[static_cast<std::size_t>(i)]->dof();
    JointVector& out = q[static_cast<std::size_t>(i)];
    out.resize(dof);
    for (int j = 0; j < dof; ++j) out[j] = values[offset + j];
    offset += dof;
  }
}

bool plan(const CompositeProblem& p, CoordinationResult& out) {
  static std::once_flag quiet;
  // OMPL logs every solve at INFO level: keep its errors only (a process-wide OMPL setting).
  std::call_once(quiet, [] { ompl::msg::setLogLevel(ompl::msg::LOG_ERROR); });
  int dimension = 0;
  for (int i = 0; i < p.robot_count; ++i)
    if (p.in_group[static_cast<std::size_t>(i)]) dimension += p.models[static_cast<std::size_t>(i)]->dof();
  if (dimension == 0) return false;
  auto space = std::make_shared<ob::RealVectorStateSpace>(static_cast<unsigned>(dimension));
  ob::RealVectorBounds bounds(static_cast<unsigned>(dimension));
  int offset = 0;
  for (int i = 0; i < p.robot_count; ++i) {
    if (!p.in_group[static_cast<std::size_t>(i)]) continue;
    const RobotModel& model = *p.models[static_cast<std::size_t>(i)];
    for (int j = 0; j < model.dof(); ++j) {
      bounds.setLow(static_cast<unsigned>(offset + j), model.lower()[j]);
      bounds.setHigh(static_cast<unsigned>(offset + j), model.upper()[j]);
    }
    offset += model.dof();
  }
  space->setBounds(bounds);
  auto samplers = std::make_shared<std::uint32_t>(p.seed);
  space->setStateSamplerAllocator([samplers](const ob::StateSpace* s) -> ob::StateSamplerPtr {
    return std::make_shared<SeededSampler>(s, (*samplers)++);
  });
  auto si = std::make_shared<ob::SpaceInformation>(space);
  auto checker = std::make_shared<Clearance>(si, p);
  si->setStateValidityChecker(checker);
  si->setStateValidityCheckingResolution(std::min(1.0, p.motion_step_rad / space->getMaximumExtent()));
  si->setup();

  ob::ScopedState<> start(space);
  ob::ScopedState<> goal(space);
  to_state(p, p.start, start.get());
  to_state(p, p.goal, goal.get());
  // The clearance every state keeps: the asked one, lowered to what the start (and the goal) has, so
  // that a group that stalled close together can plan its way apart; never below the floor.
  const double inf = std::numeric_limits<double>::infinity();
  const double at_start = checker->clearance_of(start.get(), -inf);
  const double at_goal = checker->clearance_of(goal.get(), -inf);
  if (!(at_goal >= p.floor_m) || !(at_start >= p.floor_m)) return false;
  checker->set_threshold(std::max(p.floor_m, std::min({p.clearance_m, at_start, at_goal}) - 1e-9));

  auto pdef = std::make_shared<ob::ProblemDefinition>(si);
  pdef->setStartAndGoalStates(start, goal);
  auto planner = std::make_shared<SeededRRTConnect>(si, p.seed + 7919u);
  planner->setRange(kRangeRad);
  planner->setProblemDefinition(pdef);
  planner->setup();
  ob::IterationTerminationCondition iterations(p.iterations);
  ob::PlannerTerminationCondition ptc(iterations);
  if (p.time_limit_s > 0.0)
    ptc = ob::plannerOrTerminationCondition(ptc, ob::timedPlannerTerminationCondition(p.time_limit_s));
  if (planner->solve(ptc) != ob::PlannerStatus::EXACT_SOLUTION) return false;
  auto* path = pdef->getSolutionPath()->as<og::PathGeometric>();
  SeededSimplifier simplifier(si, p.seed + 104729u);
  simplifier.reduceVertices(*path);
  simplifier.shortcutPath(*path);
  simplifier.reduceVertices(*path);
  if (path->getStateCount() < 2 || !path->check()) return false;
  // Waypoints: the path's states after the start; split the longest segment while there is room.
  std::vector<ob::State*> states(path->getStates().begin() + 1, path->getStates().end());
  if (static_cast<int>(states.size()) > kMaxCoordinationWaypoints) return false;
  std::vector<ob::State*> owned;
  for (;;) {
    if (static_cast<int>(states.size()) >= kMaxCoordinationWaypoints) break;
    double longest = 0.0;
    std::size_t at = 0;
    for (std::size_t k = 0; k < states.size(); ++k) {
      const double d = si->distance(k == 0 ? path->getState(0) : states[k - 1], states[k]);
      if (d > longest) {
        longest = d;
        at = k;
      }
    }
    if (longest <= kMaxSegmentRad) break;
    ob::State* middle = si->allocState();
    owned.push_back(middle);
    space->interpolate(at == 0 ? path->getState(0) : states[at - 1], states[at], 0.5, middle);
    states.insert(states.begin() + static_cast<std::ptrdiff_t>(at), middle);
  }
  out.waypoint_count = static_cast<int>(states.size());
  out.path_robot = p.in_group;
  for (std::size_t k = 0; k < states.size(); ++k) from_state(p, states[k], out.waypoints[k]);
  for (ob::State* s : owned) si->freeState(s);
  return true;
}

}  // namespace

bool plan_composite(const CompositeProblem& problem, CoordinationResult& out) noexcept {
  try {
    return plan(problem, out);
  } catch (...) {  // OMPL throws ompl::Exception, allocations std::bad_alloc: no plan
    out.waypoint_count = 0;
    return false;
  }
}

}  // namespace internal
}  // namespace ssvplan

#else  // no OMPL in this build

namespace ssvplan {

bool coordination_has_ompl() noexcept { return false; }

namespace internal {
bool plan_composite(const CompositeProblem&, CoordinationResult& out) noexcept {
  out.waypoint_count = 0;
  return false;
}
}  // namespace internal

}  // namespace ssvplan

#endif
