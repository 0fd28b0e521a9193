// The coordination layer's OMPL strategy: a composite plan checked against our own FK and capsule
// clearances along every segment; the guard's margin holds while the plan is followed; invalid waypoint
// lists are refused; the cycle thread allocates nothing while the worker plans (which allocates on its
// own thread); a fixed latency makes runs reproducible. Every test skips in a build without OMPL, where
// the strategy is refused at setup instead.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <optional>
#include <random>
#include <thread>
#include <vector>

#include "planner/composite_plan.hpp"
#include "ssvplan/planner.hpp"

#include "allocation_counter.hpp"
#include "cell_test_support.hpp"

namespace {

using ssvplan::CoordinationResult;
using ssvplan::CoordinationStrategy;
using ssvplan::CycleInput;
using ssvplan::CycleOutput;
using ssvplan::JointVector;
using ssvplan::Planner;
using ssvplan::PlannerRobot;
using ssvplan::PlannerSettings;
using ssvplan::PlannerStatus;
using ssvplan::RobotData;
using ssvplan::RobotModel;

using ssvplan_test::crowded_robots;

#define SKIP_WITHOUT_OMPL() \
  if (!ssvplan::coordination_has_ompl()) GTEST_SKIP() << "built without OMPL (SSVPLAN_WITH_OMPL=OFF)"

PlannerSettings settings(CoordinationStrategy strategy, double latency_s = 0.05) {
  PlannerSettings s = PlannerSettings::preset("recommended");
  s.coordination_strategy = strategy;
  s.coordination_budget_s = 30.0;
  s.coordination_horizon_s = 1.0;
  s.coordination_latency_s = latency_s;
  // The strategy answers stalls: without the priority orders on new goals (which leave few stalls in
  // these cells), the robots stall and the worker plans.
  s.coordination_on_goal = false;
  return s;
}

std::optional<Planner> crowded(unsigned seed, const PlannerSettings& s, int n = 3) {
  try {
    return std::optional<Planner>(std::in_place, crowded_robots(seed, n), s);
  } catch (const std::invalid_argument&) {
    return std::nullopt;
  }
}

/// Smallest clearance between capsules of different robots, from an FK of our own (every capsule).
double clearance_at(const std::vector<RobotModel>& models, const std::vector<JointVector>& q) {
  std::vector<RobotData> data;
  for (std::size_t i = 0; i < models.size(); ++i) {
    data.emplace_back(models[i]);
    ssvplan::forward_kinematics(models[i], data.back(), q[i]);
  }
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t a = 0; a < data.size(); ++a)
    for (std::size_t b = a + 1; b < data.size(); ++b)
      for (int x = 0; x < data[a].capsule_count(); ++x)
        for (int y = 0; y < data[b].capsule_count(); ++y)
          best = std::min(best, ssvplan::capsule_clearance(data[a].capsules()[x], data[b].capsules()[y]).clearance);
  return best;
}

double min_clearance(const Planner& p) {
  std::vector<RobotModel> models;
  std::vector<JointVector> q;
  for (int i = 0; i < p.robot_count(); ++i) {
    models.push_back(p.model(i));
    q.push_back(p.position(i));
  }
  return clearance_at(models, q);
}

TEST(CoordinationOmpl, APlanForTwoRobotsThatSwapSidesKeepsItsClearanceAlongEverySegment) {
  SKIP_WITHOUT_OMPL();
  // Two KR6 facing each other, each sweeping joint 1 across the shared middle: the straight joint-space
  // motion collides (checked below), so the plan has to go around. Checked against our own FK, finely
  // sampled along every straight segment between waypoints (the planner checks at 0.03 rad steps).
  std::vector<PlannerRobot> robots = crowded_robots(3, 2);
  std::vector<RobotModel> models{robots[0].model, robots[1].model};
  ssvplan::internal::CompositeProblem p;
  p.robot_count = 2;
  for (std::size_t i = 0; i < 2; ++i) {
    p.models[i] = &models[i];
    p.in_group[i] = true;
    p.start[i] = robots[i].start;
    p.goal[i] = robots[i].goal;
  }
  double straight = std::numeric_limits<double>::infinity();
  for (int k = 0; k <= 100; ++k) {
    const double t = k / 100.0;
    straight = std::min(
        straight, clearance_at(models, {(1 - t) * p.start[0] + t * p.goal[0], (1 - t) * p.start[1] + t * p.goal[1]}));
  }
  ASSERT_LT(straight, 0.0) << "the straight motion must collide, or the test shows nothing";
  p.floor_m = 0.005;
  p.clearance_m = 0.025;
  p.motion_step_rad = 0.03;
  p.iterations = 5000;
  p.seed = 42;
  CoordinationResult out;
  ASSERT_TRUE(ssvplan::internal::plan_composite(p, out));
  ASSERT_GE(out.waypoint_count, 1);
  ASSERT_LE(out.waypoint_count, ssvplan::kMaxCoordinationWaypoints);
  EXPECT_TRUE(out.path_robot[0] && out.path_robot[1] && !out.path_robot[2]);
  double worst = std::numeric_limits<double>::infinity();
  std::vector<JointVector> from{p.start[0], p.start[1]};
  for (int k = 0; k < out.waypoint_count; ++k) {
    std::vector<JointVector> to{out.waypoints[k][0], out.waypoints[k][1]};
    for (std::size_t i = 0; i < 2; ++i) {
      ASSERT_EQ(to[i].size(), 6);
      EXPECT_TRUE((to[i].array() >= models[i].lower().array()).all() &&
                  (to[i].array() <= models[i].upper().array()).all());
    }
    for (int m = 0; m <= 200; ++m) {
      const double t = m / 200.0;
      worst = std::min(worst, clearance_at(models, {(1 - t) * from[0] + t * to[0], (1 - t) * from[1] + t * to[1]}));
    }
    from = to;
  }
  for (std::size_t i = 0; i < 2; ++i) EXPECT_LT((from[i] - p.goal[i]).cwiseAbs().maxCoeff(), 1e-9) << "robot " << i;
  // The plan keeps 25 mm at its checked states; between them (0.03 rad apart) a little less.
  EXPECT_GE(worst, p.floor_m) << "closest approach along the plan";
  // The same seed gives the same plan.
  CoordinationResult again;
  ASSERT_TRUE(ssvplan::internal::plan_composite(p, again));
  ASSERT_EQ(again.waypoint_count, out.waypoint_count);
  for (int k = 0; k < out.waypoint_count; ++k)
    for (std::size_t i = 0; i < 2; ++i) EXPECT_EQ(again.waypoints[k][i], out.waypoints[k][i]);
}

TEST(CoordinationOmpl, TheGuardsMarginHoldsWhileThePlanIsFollowed) {
  SKIP_WITHOUT_OMPL();
  long plans = 0;
  int cycles_on_plan = 0;
  int runs = 0;
  for (unsigned seed = 1; seed <= 60 && runs < 4; ++seed) {
    std::optional<Planner> p = crowded(seed, settings(CoordinationStrategy::Ompl));
    if (!p) continue;
    const double margin = p->settings().guard_margin_m;
    double worst = min_clearance(*p);
    for (int k = 0; k < 2500; ++k) {
      if (p->step() == PlannerStatus::Finished) break;
      cycles_on_plan += p->coordination_stats().waypoints > 0 ? 1 : 0;
      worst = std::min(worst, min_clearance(*p));
    }
    EXPECT_GE(worst, margin - 1e-9) << "seed " << seed;
    plans += p->coordination_stats().plans;
    runs += p->coordination_stats().plans > 0 ? 1 : 0;  // cells that stall and get a plan
  }
  ASSERT_GE(runs, 2);
  EXPECT_GT(plans, 0) << "no OMPL plan: the test would not see one break the margin";
  EXPECT_GT(cycles_on_plan, 0) << "no plan was followed";
}

TEST(CoordinationOmpl, InvalidWaypointListsAreRefused) {
  SKIP_WITHOUT_OMPL();
  std::optional<Planner> p;
  for (unsigned seed = 1; !p && seed < 20; ++seed) p = crowded(seed, settings(CoordinationStrategy::Ompl));
  ASSERT_TRUE(p);
  const int n = p->robot_count();
  CoordinationResult good;
  good.hold_s = 1.0;
  good.waypoint_count = 2;
  good.path_robot[0] = good.path_robot[1] = true;
  for (int i = 0; i < 2; ++i) {
    good.waypoints[0][i] = p->position(i);
    good.waypoints[1][i] = p->goal(i);
  }
  std::vector<CoordinationResult> bad(8, good);
  bad[0].waypoints[1][0][2] = std::nan("");
  bad[1].waypoints[0][1][0] = p->model(1).upper()[0] + 0.1;
  bad[2].waypoints[1][1] = JointVector::Zero(5);
  bad[3].waypoint_count = ssvplan::kMaxCoordinationWaypoints + 1;
  bad[4].waypoint_count = -1;
  bad[5].path_robot[n] = true;  // no such robot
  bad[6].retreat_robot = 1;     // a robot both retreats and follows the waypoints
  bad[6].retreat_position = p->position(1);
  bad[7].path_robot = {};  // waypoints for nobody
  for (std::size_t k = 0; k < bad.size(); ++k)
    EXPECT_EQ(p->offer_coordination(bad[k]), PlannerStatus::ErrorInvalidInput) << "case " << k;
  p->step();
  EXPECT_EQ(p->coordination_stats().applied, 0);
  ASSERT_EQ(p->offer_coordination(good), PlannerStatus::Ok);
  p->step();
  EXPECT_EQ(p->coordination_stats().applied, 1);
  EXPECT_EQ(p->coordination_stats().waypoints, 2);
  EXPECT_EQ(p->reference(0), good.waypoints[1][0]) << "at the first waypoint already: the reference is the second";
}

TEST(CoordinationOmpl, TheCycleAllocatesNothingWhileTheWorkerPlans) {
  SKIP_WITHOUT_OMPL();
  for (const double latency : {0.0, 0.05}) {
    std::int64_t planned = 0;
    int cycles_while_pending = 0;
    long allocations = 0;
    for (unsigned seed = 1; seed <= 60 && planned < 2; ++seed) {
      std::optional<Planner> p = crowded(seed, settings(CoordinationStrategy::Best, latency));
      if (!p) continue;
      CycleInput input;
      CycleOutput output;
      const long before = ssvplan_test::t_allocations;  // this thread's: the worker's own are its business
      for (int k = 0; k < 1500; ++k) {
        if (p->update(input, output) == PlannerStatus::Finished) break;
        cycles_while_pending += p->coordination_stats().pending ? 1 : 0;
      }
      // The cycles run far faster than wall time: go on cycling (at rest) until the worker is done.
      for (int k = 0; k < 100000 && p->coordination_stats().pending; ++k) {
        p->update(input, output);
        std::this_thread::sleep_for(std::chrono::microseconds(100));
      }
      allocations += ssvplan_test::t_allocations - before;
      planned += p->coordination_stats().plans + p->coordination_stats().plan_failures;
    }
    EXPECT_GE(planned, 1) << "latency " << latency << ": the worker never ran OMPL";
    EXPECT_GE(cycles_while_pending, 1) << "latency " << latency;
    EXPECT_EQ(allocations, 0) << "latency " << latency;
  }
}

TEST(CoordinationOmpl, AFixedLatencyMakesRunsReproducible) {
  SKIP_WITHOUT_OMPL();
  for (unsigned seed = 1; seed <= 60; ++seed) {
    std::optional<Planner> a = crowded(seed, settings(CoordinationStrategy::Ompl));
    std::optional<Planner> b = crowded(seed, settings(CoordinationStrategy::Ompl));
    if (!a) continue;
    for (int k = 0; k < 1500; ++k) {
      a->step();
      b->step();
    }
    if (a->coordination_stats().plans == 0) continue;
    for (int i = 0; i < a->robot_count(); ++i) EXPECT_EQ(a->position(i), b->position(i)) << "robot " << i;
    EXPECT_EQ(a->coordination_stats().applied, b->coordination_stats().applied);
    return;
  }
  FAIL() << "no seeded cell made the worker plan";
}

TEST(CoordinationOmpl, WithoutOmplTheStrategyIsRefusedAtSetup) {
  if (ssvplan::coordination_has_ompl()) GTEST_SKIP() << "built with OMPL: the strategy is available";
  for (const CoordinationStrategy strategy : {CoordinationStrategy::Ompl, CoordinationStrategy::Best})
    EXPECT_THROW(Planner(crowded_robots(1, 2), settings(strategy)), std::invalid_argument);
  EXPECT_NO_THROW(Planner(crowded_robots(1, 2), settings(CoordinationStrategy::Rollouts)));
}

}  // namespace
