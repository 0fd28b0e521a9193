// The coordination layer: the guard's margin holds while it (or an adversarial external coordinator)
// changes priorities and references; late and invalid results are ignored; the cycle allocates nothing
// while the worker runs (the counter covers the worker thread too) and never waits for it in real time.
// Crowded cells: three KR6 R700 on a circle facing the centre, seeded random sweeps of joint 1.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <optional>
#include <random>
#include <thread>
#include <vector>

#include "ssvplan/planner.hpp"

#include "allocation_counter.hpp"
#include "cell_test_support.hpp"

using ssvplan_test::g_allocations;

namespace {

using ssvplan::CoordinationResult;
using ssvplan::CoordinationStats;
using ssvplan::CycleInput;
using ssvplan::CycleOutput;
using ssvplan::JointVector;
using ssvplan::Planner;
using ssvplan::PlannerRobot;
using ssvplan::PlannerSettings;
using ssvplan::PlannerStatus;
using ssvplan::RobotData;
using ssvplan::RobotModel;

/// Settings of the tests: the shipped preset, with a budget that never cuts a rollout short (so a run is
/// reproducible even under the sanitizers) and a shorter horizon (so the sanitizer build stays quick).
PlannerSettings settings(double latency_s = 0.05) {
  PlannerSettings s = PlannerSettings::preset("recommended");
  EXPECT_TRUE(s.coordination);
  s.coordination_budget_s = 30.0;
  s.coordination_horizon_s = 1.0;
  s.coordination_latency_s = latency_s;
  if (latency_s == 0.0) s.coordination_order_latency_s = 0.0;  // real time for both kinds of request
  return s;
}

/// n KR6 on a circle (ssvplan_test::crowded_robots). A seed whose starts or goals are in contact gives
/// nullopt.
std::optional<Planner> crowded(unsigned seed, const PlannerSettings& s, int n = 3) {
  try {
    return std::optional<Planner>(std::in_place, ssvplan_test::crowded_robots(seed, n), s);
  } catch (const std::invalid_argument&) {
    return std::nullopt;
  }
}

/// Smallest clearance between any two capsules of different robots at the commanded positions,
/// pair by pair (every capsule counts), from an FK of our own.
double min_clearance(const Planner& p) {
  std::vector<RobotData> data;
  for (int i = 0; i < p.robot_count(); ++i) {
    data.emplace_back(p.model(i));
    ssvplan::forward_kinematics(p.model(i), data.back(), p.position(i));
  }
  double best = std::numeric_limits<double>::infinity();
  for (int a = 0; a < p.robot_count(); ++a)
    for (int b = a + 1; b < p.robot_count(); ++b)
      for (int x = 0; x < data[a].capsule_count(); ++x)
        for (int y = 0; y < data[b].capsule_count(); ++y)
          best = std::min(best, ssvplan::capsule_clearance(data[a].capsules()[x], data[b].capsules()[y]).clearance);
  return best;
}

TEST(Coordination, GuardMarginHoldsWhileTheLayerAndAnAdversaryChangeReferencesAndPriorities) {
  // The planner's own layer, plus an adversarial external coordinator that every 0.2 s ranks a random
  // robot first and sends another to a random pose within its joint limits: the guard must keep its
  // margin whatever the references and priorities are.
  std::mt19937 rng(11);
  long applied = 0;
  int runs = 0;
  for (unsigned seed = 1; seed <= 12 && runs < 4; ++seed) {
    for (const bool adversary : {false, true}) {
      std::optional<Planner> p = crowded(seed, settings());
      if (!p) continue;
      runs += adversary ? 1 : 0;
      const double margin = p->settings().guard_margin_m;
      double worst = min_clearance(*p);
      for (int k = 0; k < 1500; ++k) {
        if (adversary && k % 50 == 25) {
          std::uniform_int_distribution<int> robot(0, p->robot_count() - 1);
          CoordinationResult r;
          r.leader = robot(rng);
          r.retreat_robot = (r.leader + 1 + robot(rng) % (p->robot_count() - 1)) % p->robot_count();
          const RobotModel& m = p->model(r.retreat_robot);
          r.retreat_position = m.lower();
          for (int j = 0; j < m.dof(); ++j)
            r.retreat_position[j] +=
                std::uniform_real_distribution<double>(0.0, 1.0)(rng) * (m.upper()[j] - m.lower()[j]);
          r.hold_s = 0.5;
          ASSERT_EQ(p->offer_coordination(r), PlannerStatus::Ok);
        }
        if (p->step() == PlannerStatus::Finished) break;
        worst = std::min(worst, min_clearance(*p));
      }
      EXPECT_GE(worst, margin - 1e-9) << "seed " << seed << " adversary " << adversary;
      applied += p->coordination_stats().applied;
    }
  }
  ASSERT_GE(runs, 2);
  EXPECT_GT(applied, 0) << "the layer never changed anything: the test would not see it break the margin";
}

TEST(Coordination, InvalidResultsAreRefusedAndChangeNothing) {
  std::optional<Planner> p;
  for (unsigned seed = 1; !p && seed < 20; ++seed) p = crowded(seed, settings());
  ASSERT_TRUE(p);
  const int n = p->robot_count();
  CoordinationResult good;
  good.leader = 0;
  good.retreat_robot = 1;
  good.retreat_position = p->position(1);
  good.hold_s = 1.0;
  std::vector<CoordinationResult> bad(12, good);
  bad[0].retreat_position[2] = std::nan("");
  bad[1].retreat_position[0] = p->model(1).upper()[0] + 0.1;
  bad[2].retreat_position = JointVector::Zero(5);
  bad[3].leader = n;  // no such robot
  bad[4].retreat_robot = -2;
  bad[5].retreat_robot = 0;  // the leader itself
  bad[6].hold_s = 0.0;
  bad[7].leader = bad[7].retreat_robot = -1;  // no change at all
  bad[8].order_count = 2;                     // a robot twice in an order
  bad[8].order[0] = bad[8].order[1] = 1;
  bad[9].order_count = 1;
  bad[9].order[0] = n;          // no such robot
  bad[10].order_count = n + 1;  // longer than the robots
  bad[11].order_count = -1;
  for (std::size_t k = 0; k < bad.size(); ++k)
    EXPECT_EQ(p->offer_coordination(bad[k]), PlannerStatus::ErrorInvalidInput) << "case " << k;
  p->step();
  EXPECT_EQ(p->coordination_stats().applied, 0);
  EXPECT_FALSE(p->coordination_stats().active);
  // A result for a snapshot that does not exist (never requested) is stale when it would take effect.
  CoordinationResult stale = good;
  stale.request = 12345;
  ASSERT_EQ(p->offer_coordination(stale), PlannerStatus::Ok);
  p->step();
  EXPECT_EQ(p->coordination_stats().applied, 0);
  EXPECT_EQ(p->coordination_stats().discarded, 1);
  // The valid one takes effect: robot 0 ranks first, robot 1 heads for its retreat pose.
  ASSERT_EQ(p->offer_coordination(good), PlannerStatus::Ok);
  p->step();
  EXPECT_EQ(p->coordination_stats().applied, 1);
  EXPECT_TRUE(p->coordination_stats().active);
  EXPECT_TRUE(p->diagnostics().robots[0].boosted);
  EXPECT_EQ(p->diagnostics().robots[0].rank, 0);
}

/// Steps until the worker has a request in flight; returns the cycle it was made in, or -1.
std::int64_t step_until_request(Planner& p, int max_cycles) {
  for (int k = 0; k < max_cycles; ++k) {
    if (p.step() == PlannerStatus::Finished) return -1;
    if (p.coordination_stats().pending) return p.diagnostics().cycle;
  }
  return -1;
}

TEST(Coordination, AResultThatArrivesAfterItsGoalChangedIsIgnored) {
  // Find a seeded cell whose first worker result is applied; run it again, and between the request and
  // the result give one robot a new goal (the same joint vector: still a new task): the result must be
  // ignored, where the first run applied it.
  bool found = false;
  for (unsigned seed = 1; seed <= 30 && !found; ++seed) {
    std::optional<Planner> first = crowded(seed, settings());
    if (!first || step_until_request(*first, 1500) < 0) continue;
    while (first->coordination_stats().pending) first->step();
    first->step();  // the result takes effect at its snapshot + latency: past that now
    for (int k = 0; k < 20; ++k) first->step();
    if (first->coordination_stats().applied == 0) continue;
    found = true;
    std::optional<Planner> second = crowded(seed, settings());
    ASSERT_TRUE(second);
    ASSERT_GE(step_until_request(*second, 1500), 0);
    ASSERT_EQ(second->set_goal(0, second->goal(0)), PlannerStatus::Ok);
    // Until the first result's fate is decided (at its snapshot + latency). In the cycle that discards
    // it, a robot that is still stalled may make the next request, which is not this result.
    const CoordinationStats& st = second->coordination_stats();
    for (int k = 0; k < 1000 && st.applied + st.discarded + st.unchanged == 0; ++k) second->step();
    EXPECT_GE(st.requests, 1);
    EXPECT_EQ(st.unchanged, 0) << "seed " << seed;
    EXPECT_EQ(st.applied, 0) << "seed " << seed;
    EXPECT_EQ(st.discarded, 1) << "seed " << seed;
  }
  EXPECT_TRUE(found) << "no seeded cell made the layer act: the test cannot check a late result";
}

TEST(Coordination, TheCycleAllocatesNothingAndNeverWaitsWhileTheWorkerRuns) {
  for (const double latency : {0.0, 0.05}) {
    std::int64_t requests = 0;
    int cycles_while_pending = 0;
    long allocations = 0;
    for (unsigned seed = 1; seed <= 12 && requests < 2; ++seed) {
      std::optional<Planner> p = crowded(seed, settings(latency));
      if (!p) continue;
      CycleInput input;
      CycleOutput output;
      const long before = g_allocations.load();
      for (int k = 0; k < 1500; ++k) {
        // update() without measurements: the controller's cycle, which never waits for the worker.
        if (p->update(input, output) == PlannerStatus::Finished) break;
        cycles_while_pending += p->coordination_stats().pending ? 1 : 0;
      }
      allocations += g_allocations.load() - before;
      requests += p->coordination_stats().requests;
    }
    EXPECT_GE(requests, 1) << "latency " << latency;
    EXPECT_GE(cycles_while_pending, 1) << "latency " << latency << ": the cycle went on while the worker computed";
#ifdef SSVPLAN_TEST_COUNTS_MALLOC
    EXPECT_EQ(allocations, 0) << "latency " << latency;
#else
    EXPECT_EQ(allocations, 0) << "latency " << latency << " (operator new only, under the sanitizers)";
#endif
  }
}

TEST(Coordination, PresetPaperHasNoLayerAndBadSettingsAreRefused) {
  EXPECT_FALSE(PlannerSettings::preset("paper").coordination);
  unsigned seed = 1;
  while (seed < 20 && !crowded(seed, settings())) ++seed;
  ASSERT_LT(seed, 20u);
  for (int field = 0; field < 7; ++field) {
    PlannerSettings s = settings();
    double* values[] = {&s.coordination_stall_s,        &s.coordination_horizon_s, &s.coordination_budget_s,
                        &s.coordination_hold_s,         &s.coordination_latency_s, &s.coordination_order_horizon_s,
                        &s.coordination_order_latency_s};
    *values[field] = -1.0;
    EXPECT_FALSE(crowded(seed, s).has_value()) << "field " << field;  // crowded() returns nullopt on a refusal
  }
}

TEST(Coordination, NewGoalsGetAPriorityOrderThatBringsTheLastRobotInEarlier) {
  // On crowded cells, with the layer asked when goals change and without: every run keeps the guard's
  // margin; where the worker found an order it was applied, ranked the robots in it, and over all runs
  // the last robot arrives earlier than without it (the order is kept only when its rollout beats going
  // on unchanged, and the rollouts are this very planner).
  int ordered = 0;
  int runs = 0;
  double makespan_on = 0.0;
  double makespan_off = 0.0;
  for (unsigned seed = 1; seed <= 40 && ordered < 3; ++seed) {
    PlannerSettings on = settings();
    on.coordination_order_horizon_s = 3.0;
    ASSERT_TRUE(on.coordination_on_goal);
    PlannerSettings off = on;
    off.coordination_on_goal = false;
    std::optional<Planner> a = crowded(seed, on);
    std::optional<Planner> b = crowded(seed, off);
    if (!a || !b) continue;
    const double margin = a->settings().guard_margin_m;
    bool order_seen = false;
    double worst = min_clearance(*a);
    int k = 0;
    for (; k < 3000 && a->step() != PlannerStatus::Finished; ++k) {
      worst = std::min(worst, min_clearance(*a));
      const CoordinationStats& st = a->coordination_stats();
      if (st.active && st.order_count > 0) {
        order_seen = true;
        // The first of the order ranks above every robot not boosted by the deadlock swap.
        const int first = st.order[0];
        bool any_boosted = false;
        for (int i = 0; i < a->robot_count(); ++i) any_boosted |= a->diagnostics().robots[i].boosted;
        if (!any_boosted) {
          EXPECT_EQ(a->diagnostics().robots[first].rank, 0) << "seed " << seed;
        }
      }
    }
    int m = 0;
    while (m < 3000 && b->step() != PlannerStatus::Finished) ++m;
    EXPECT_GE(worst, margin - 1e-9) << "seed " << seed;
    EXPECT_GE(a->coordination_stats().goal_requests, 1) << "seed " << seed;
    EXPECT_EQ(b->coordination_stats().goal_requests, 0) << "seed " << seed;
    if (k == 3000 || m == 3000) continue;
    ++runs;
    makespan_on += k;
    makespan_off += m;
    ordered += order_seen ? 1 : 0;
  }
  ASSERT_GE(ordered, 1) << "no cell got an order: the test would not see one";
  EXPECT_LT(makespan_on, makespan_off) << runs << " runs";
}

TEST(Coordination, AFixedLatencyRunIsTheSameHoweverFastTheCallerSteps) {
  // With fixed latencies a run must not depend on wall time: one copy stepped flat out (the cycle waits
  // for the worker when a result is due) and one stepped slowly (the worker is done long before) give the
  // same motion, requests and time in force. Halfway to the first result being due every robot is sent
  // back to its start: the second request goes out once the first is settled, on the same cycle in both.
  int compared = 0;
  for (unsigned seed = 1; seed <= 12 && compared < 3; ++seed) {
    const PlannerSettings s = settings();
    std::optional<Planner> fast = crowded(seed, s);
    std::optional<Planner> slow = crowded(seed, s);
    if (!fast || !slow) continue;
    const std::int64_t due = std::llround(s.coordination_order_latency_s / s.cycle_time_s);
    std::vector<JointVector> starts;
    for (int i = 0; i < fast->robot_count(); ++i) starts.push_back(fast->position(i));
    for (int k = 0; k < 2000; ++k) {
      if (k == due / 2) {
        for (int i = 0; i < fast->robot_count(); ++i) {
          ASSERT_EQ(fast->set_goal(i, starts[i]), PlannerStatus::Ok);
          ASSERT_EQ(slow->set_goal(i, starts[i]), PlannerStatus::Ok);
        }
      }
      const PlannerStatus a = fast->step();
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
      const PlannerStatus b = slow->step();
      ASSERT_EQ(a, b) << "seed " << seed << " cycle " << k;
      bool same = true;
      for (int i = 0; i < fast->robot_count(); ++i) same &= fast->position(i) == slow->position(i);
      ASSERT_TRUE(same) << "seed " << seed << " cycle " << k;
      const CoordinationStats& x = fast->coordination_stats();
      const CoordinationStats& y = slow->coordination_stats();
      ASSERT_TRUE(x.requests == y.requests && x.pending == y.pending && x.applied == y.applied &&
                  x.unchanged == y.unchanged && x.active == y.active)
          << "seed " << seed << " cycle " << k << ": requests " << x.requests << " / " << y.requests;
      if (a == PlannerStatus::Finished) break;
    }
    const CoordinationStats& x = fast->coordination_stats();
    const CoordinationStats& y = slow->coordination_stats();
    ASSERT_EQ(x.goal_requests, 2) << "seed " << seed;
    EXPECT_EQ(x.requests, y.requests) << "seed " << seed;
    EXPECT_EQ(x.goal_requests, y.goal_requests) << "seed " << seed;
    EXPECT_EQ(x.applied, y.applied) << "seed " << seed;
    EXPECT_EQ(x.unchanged, y.unchanged) << "seed " << seed;
    EXPECT_EQ(x.discarded, y.discarded) << "seed " << seed;
    EXPECT_EQ(x.active_s, y.active_s) << "seed " << seed;
    ++compared;
  }
  EXPECT_EQ(compared, 3);
}

}  // namespace
