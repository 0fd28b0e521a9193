// The guard's search over time intervals (cpp/src/planner/guard_proof.hpp), driven by synthetic motions
// and checked against brute force. A motion is a clearance per state n = -1 .. last; an interval
// [n0, n1] keeps the margin when the least clearance of its states exceeds an inflation that grows with
// its length, as the guard's boxes do (an interval inside a clear one is clear).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <vector>

#include "planner/guard_proof.hpp"

namespace {

using ssvplan::internal::IntervalSlack;
using ssvplan::internal::ProofPartition;
using ssvplan::internal::prove_intervals;
using ssvplan::internal::RestCheck;

struct Motion {
  int last{0};
  std::vector<double> clearance;  // state n at [n + 1]
  double inflation_per_cycle{0.0};
  double power{1.0};

  double at(int n) const { return clearance[static_cast<std::size_t>(n + 1)]; }
  double least(int n0, int n1) const {
    double m = at(n0);
    for (int n = n0 + 1; n <= n1; ++n) m = std::min(m, at(n));
    return m;
  }
  double inflation(int n0, int n1) const { return inflation_per_cycle * std::pow(n1 - n0, power); }
  bool clear(int n0, int n1) const { return least(n0, n1) - inflation(n0, n1) >= 0.0; }
};

Motion random_motion(std::mt19937& rng) {
  std::uniform_int_distribution<int> last(0, 60);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Motion m;
  m.last = last(rng);
  m.inflation_per_cycle = 0.002 + 0.01 * u(rng);
  m.power = 0.5 + u(rng);
  // A clearance that dips somewhere: its floor is as often below the margin (0) as above it.
  const double floor = 0.02 * u(rng) - 0.004;
  const double centre = -1.0 + (m.last + 1) * u(rng);
  const double width = 1.0 + 20.0 * u(rng);
  const double slope = 0.05 * u(rng);
  for (int n = -1; n <= m.last; ++n) {
    const double x = (n - centre) / width;
    m.clearance.push_back(floor + slope * std::abs(n - centre) + 0.01 * x * x);
  }
  return m;
}

struct Proof {
  bool safe{false};
  int evaluations{0};
  int interval_evaluations{0};
};

Proof prove(const Motion& m, int budget, ProofPartition& partition, RestCheck rest = {}) {
  Proof p;
  const auto interval_clear = [&](int n0, int n1, IntervalSlack& measured) {
    ++p.interval_evaluations;
    const double inflation = m.inflation(n0, n1);
    const double slack = m.least(n0, n1) - inflation;
    if (!(slack >= 0.0)) return false;
    measured.add(slack, inflation);
    return true;
  };
  const auto state_close = [&](int n) { return m.at(n) < 0.0; };
  p.safe = prove_intervals(m.last, budget, p.evaluations, rest, partition, interval_clear, state_close);
  return p;
}

/// The intervals a partition describes, [starts[c], ends[c]], after checking that they tile [-1, last].
struct Tiling {
  std::vector<int> starts;
  std::vector<int> ends;
};

Tiling tiling(const ProofPartition& partition, int last) {
  Tiling t;
  int start = -1;
  for (int c = 0; c < partition.count; ++c) {
    const int end = c + 1 < partition.count ? partition.split[static_cast<std::size_t>(c)] : last;
    EXPECT_LT(start, end) << "interval " << c << " of " << partition.count;
    t.starts.push_back(start);
    t.ends.push_back(end);
    start = end;
  }
  return t;
}

// Whenever the search says a motion keeps the margin, the partition it leaves tiles the whole motion and
// each of its intervals keeps the margin by brute force: so every state does. Proofs follow each other on
// the same partition as in the planner, on motions that change a little every proof or are replaced.
TEST(GuardProof, ASuccessIsATilingOfClearIntervals) {
  std::mt19937 rng(11);
  int successes = 0;
  int failures = 0;
  int states_below = 0;
  for (int task = 0; task < 3000; ++task) {
    const int budget = 1 + task % 20;
    ProofPartition partition;
    Motion m = random_motion(rng);
    for (int k = 0; k < 6; ++k) {
      if (k == 3) m = random_motion(rng);  // another motion on a kept partition
      if (k > 0 && k != 3)
        for (double& c : m.clearance) c += 0.0005 * (k % 2 ? 1.0 : -1.0);
      const Proof p = prove(m, budget, partition, RestCheck{k % 2 == 1, false});
      EXPECT_LE(p.interval_evaluations, budget);
      EXPECT_LE(p.evaluations, budget + 1);  // the rest check is outside the budget
      const bool some_state_below = m.least(-1, m.last) < 0.0;
      states_below += some_state_below;
      if (!p.safe) {
        ++failures;
        continue;
      }
      ++successes;
      EXPECT_FALSE(some_state_below) << "task " << task;
      ASSERT_TRUE(partition.valid);
      const Tiling t = tiling(partition, m.last);
      ASSERT_GE(t.starts.size(), 1U);
      EXPECT_EQ(t.starts.front(), -1);
      EXPECT_EQ(t.ends.back(), m.last);
      for (std::size_t c = 0; c < t.starts.size(); ++c)
        EXPECT_TRUE(m.clear(t.starts[c], t.ends[c])) << "task " << task << " interval " << c;
    }
  }
  // Not vacuous either way (measured: 7552 successes, 10448 failures, 965 proofs of a motion with a state
  // below the margin).
  EXPECT_GT(successes, 3000);
  EXPECT_GT(failures, 3000);
  EXPECT_GT(states_below, 500);
}

// A proof that stops on the budget leaves its frontier, a tiling of the whole motion by the intervals it
// cleared and those it had still to clear, where the next proof starts. A motion that a fresh proof
// clears in a few evaluations more than the budget is then cleared by the second proof: before, the
// second started afresh and failed the same way (the 8-robot rows' standoff, three candidates a pair
// failing every cycle).
TEST(GuardProof, AProofThatRunsOutOfBudgetLeavesWhereTheNextStarts) {
  std::mt19937 rng(5);
  int over_budget = 0;
  int second_cleared = 0;
  for (int task = 0; task < 20000 && over_budget < 400; ++task) {
    const Motion m = random_motion(rng);
    ProofPartition fresh;
    const Proof unlimited = prove(m, ssvplan::kMaxGuardEvaluations, fresh);
    if (!unlimited.safe || unlimited.interval_evaluations < 3) continue;
    // A budget one to three evaluations short of what a fresh proof needs.
    const int budget = std::max(1, unlimited.interval_evaluations - 1 - task % 3);
    ProofPartition partition;
    const Proof first = prove(m, budget, partition);
    ASSERT_FALSE(first.safe) << "task " << task;  // a fresh proof, as every proof was after a failure
    ++over_budget;
    // The frontier: the intervals the proof cleared (slack >= 0), then those it had not (no room to be
    // joined again), tiling the whole motion.
    ASSERT_TRUE(partition.valid);
    const Tiling t = tiling(partition, m.last);
    ASSERT_GE(t.starts.size(), 1U);
    EXPECT_EQ(t.starts.front(), -1);
    EXPECT_EQ(t.ends.back(), m.last);
    std::size_t cleared = 0;
    while (cleared < t.starts.size() && m.clear(t.starts[cleared], t.ends[cleared]) && partition.slack[cleared] >= 0.0f)
      ++cleared;
    EXPECT_LT(cleared, t.starts.size());
    for (std::size_t c = cleared; c < t.starts.size(); ++c)
      EXPECT_EQ(partition.slack[c], -std::numeric_limits<float>::infinity()) << "task " << task;
    second_cleared += prove(m, budget, partition).safe;
  }
  EXPECT_EQ(over_budget, 400);
  // Measured: 351 of 400; without the frontier none. The others need more splits than the budget leaves.
  EXPECT_GE(second_cleared, 300);
}

// A frontier longer than the partition holds is dropped, and the next proof starts afresh: intervals
// that pass only where at most one cycle long, a budget of kMaxGuardEvaluations (the planner's largest).
TEST(GuardProof, AFrontierLongerThanThePartitionHoldsIsDropped) {
  int dropped = 0;
  for (int last = 10; last <= 400; ++last) {
    ProofPartition partition;
    for (int k = 0; k < 40; ++k) {
      int evaluations = 0;
      const auto interval_clear = [](int n0, int n1, IntervalSlack& measured) {
        if (n1 - n0 > 1) return false;
        measured.add(0.0, 1.0);
        return true;
      };
      const auto state_close = [](int) { return false; };
      const bool safe = prove_intervals(last, ssvplan::kMaxGuardEvaluations, evaluations, RestCheck{}, partition,
                                        interval_clear, state_close);
      EXPECT_LE(evaluations, ssvplan::kMaxGuardEvaluations);
      if (safe) break;
      if (!partition.valid) {
        ++dropped;
        break;
      }
      EXPECT_LE(partition.count, ssvplan::kMaxGuardEvaluations);
    }
  }
  EXPECT_GT(dropped, 100);
}

// A rest state closer than the margin ends a proof before any interval (the pair was held), and a
// partition from an earlier cycle is dropped: by the time the rest check passes, the motion is another.
TEST(GuardProof, AFailedRestCheckEndsTheProofAndDropsThePartition) {
  Motion m;
  m.last = 20;
  m.inflation_per_cycle = 0.001;
  for (int n = -1; n <= m.last; ++n) m.clearance.push_back(0.05 - 0.002 * (n + 1));  // 8 mm at rest
  ProofPartition partition;
  ASSERT_TRUE(prove(m, 12, partition, RestCheck{false, false, 4}).safe);
  ASSERT_TRUE(partition.valid);
  EXPECT_EQ(partition.written, 4u);
  m.clearance.back() = -0.001;
  const Proof held = prove(m, 12, partition, RestCheck{true, false, 5});  // the next cycle
  EXPECT_FALSE(held.safe);
  EXPECT_EQ(held.evaluations, 1);
  EXPECT_EQ(held.interval_evaluations, 0);
  EXPECT_FALSE(partition.valid);
  // The same where the rest state is checked when the tail fails a second time (a robot heading at an
  // obstacle): after two tail failures, one rest check, and the partition is dropped.
  ASSERT_FALSE(prove(m, 12, partition, RestCheck{false, false, 6}).safe);
  ASSERT_TRUE(partition.valid);  // the frontier of a proof that failed without the rest check
  const Proof tail = prove(m, 12, partition, RestCheck{false, true, 6});  // the same cycle: dropped all the same
  EXPECT_FALSE(tail.safe);
  EXPECT_EQ(tail.evaluations, tail.interval_evaluations + 1);
  EXPECT_FALSE(partition.valid);
}

// Within one cycle the pair's candidates follow each other on one partition: a candidate whose rest check
// fails leaves it as the one before left it (a frontier, say), for the next candidate and next cycle's
// first; only the next cycle's failed rest check drops it. (In the 8-robot rows' standoff the frontier of
// the "high brakes" candidate was dropped by the next candidate's rest check, and the next cycle's first
// proof ran out of budget from scratch: 20 evaluations a pair where 8 did.)
TEST(GuardProof, AFailedRestCheckKeepsThisCyclesPartition) {
  std::mt19937 rng(7);
  int kept_and_used = 0;
  for (int task = 0; task < 2000; ++task) {
    const Motion m = random_motion(rng);
    ProofPartition partition;
    const std::uint64_t cycle = 10 + static_cast<std::uint64_t>(task);
    prove(m, 12, partition, RestCheck{false, false, cycle});  // success or frontier, written this cycle
    if (!partition.valid) continue;
    ASSERT_EQ(partition.written, cycle);
    const ProofPartition before = partition;
    Motion held = m;
    held.clearance.back() = -0.001;  // another candidate, whose rest state is too close
    const Proof rest = prove(held, 12, partition, RestCheck{true, false, cycle});
    ASSERT_FALSE(rest.safe);
    ASSERT_EQ(rest.interval_evaluations, 0);
    ASSERT_TRUE(partition.valid) << "task " << task;
    ASSERT_EQ(partition.count, before.count);
    ASSERT_EQ(partition.last, before.last);
    ASSERT_EQ(partition.written, before.written);
    for (int c = 0; c < partition.count; ++c) {
      const auto u = static_cast<std::size_t>(c);
      if (c + 1 < partition.count) {
        ASSERT_EQ(partition.split[u], before.split[u]);
      }
      ASSERT_EQ(partition.depth[u], before.depth[u]);
      ASSERT_EQ(partition.slack[u], before.slack[u]);  // what the next proof's joins read
      ASSERT_EQ(partition.inflation[u], before.inflation[u]);
    }
    // The next cycle's proof starts from it, and a success is still a tiling of clear intervals.
    const Proof next = prove(m, 12, partition, RestCheck{false, false, cycle + 1});
    if (next.safe) {
      const Tiling t = tiling(partition, m.last);
      for (std::size_t c = 0; c < t.starts.size(); ++c) ASSERT_TRUE(m.clear(t.starts[c], t.ends[c]));
      ++kept_and_used;
    }
    // A failed rest check a cycle later drops it: an older partition.
    if (!partition.valid) continue;
    prove(held, 12, partition, RestCheck{true, false, cycle + 2});
    ASSERT_FALSE(partition.valid);
  }
  EXPECT_GT(kept_and_used, 500);
}

}  // namespace
