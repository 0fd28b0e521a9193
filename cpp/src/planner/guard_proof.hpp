// The guard's proof over time intervals (guard.cpp): where an interval is split, the partition a proof
// leaves for the next one, and the depth-first search itself. Apart from the planner, so that tests can
// drive the search with interval checks of their own and compare it with brute force.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>

#include "ssvplan/planner.hpp"  // kMaxGuardEvaluations

namespace ssvplan::internal {

/// The intervals of a guard proof's last success, or of the frontier where it failed, and where each sits
/// in its tree of splits: the next proof of the same pair, or of the robot against the obstacles, at the
/// same margin starts from them (prove_intervals). Any partition of the motion into intervals that each
/// keep the margin is a proof, so a stale one can cost evaluations, never safety.
struct ProofPartition {
  std::array<std::int16_t, kMaxGuardEvaluations> split{};  ///< start of interval c + 1, increasing
  std::array<std::uint8_t, kMaxGuardEvaluations> depth{};  ///< splits from [-1, last] to interval c
  /// Interval c's smallest inflated clearance (or obstacle lower bound) less the margin (>= 0: it kept it;
  /// -infinity: a failed proof's frontier had not cleared it), and its largest inflation (the swept bounds
  /// added to the radii of a pair it checked): whether two halves are worth joining again (see
  /// prove_intervals).
  std::array<float, kMaxGuardEvaluations> slack{};
  std::array<float, kMaxGuardEvaluations> inflation{};
  int count{0};  ///< intervals
  int last{-1};  ///< the proof's `last`
  bool valid{false};
  /// RestCheck::cycle of the proof that wrote it: a rest check that fails in the same cycle keeps it for
  /// the pair's next candidate, and drops an older one (see prove_intervals).
  std::uint64_t written{0};
};

/// Split where half of the interval's braking travel is done, not half of its time: braking slows down,
/// so a time halving leaves 3/4 of the travel in the first half, which then fails again.
inline int split_point(int n0, int n1, int last) noexcept {
  const double r0 = static_cast<double>(last - n0);
  const double r1 = static_cast<double>(last - n1);
  return std::clamp(static_cast<int>(std::lround(last - std::sqrt(0.5 * (r0 * r0 + r1 * r1)))), n0 + 1, n1 - 1);
}

/// When a proof checks the rest state `last` with `state_close` (see prove_intervals).
struct RestCheck {
  bool first{false};       ///< before any interval: this proof failed last cycle (a robot held stays held)
  bool tail_again{false};  ///< when the tail [n0, last] fails a second time (a robot heading at a static
                           ///< obstacle comes closest at rest)
  std::uint64_t cycle{0};  ///< the guard's cycle (counted by the guard): what a failed first check keeps
};

/// What an interval's evaluation measured besides its answer (for the next cycle's partition): the smallest
/// inflated clearance less the margin (for obstacles the lower bound where that sufficed), and the largest
/// inflation, over the capsule pairs it checked.
struct IntervalSlack {
  double slack{std::numeric_limits<double>::infinity()};
  double inflation{0.0};
  void add(double clearance_less_margin, double inflated_by) noexcept {
    slack = std::min(slack, clearance_less_margin);
    inflation = std::max(inflation, inflated_by);
  }
};

/// Whether two adjacent intervals of a kept partition are joined again for the next proof (`slack` and
/// `inflation` as in IntervalSlack). Joined, the box spans both halves: its swept bound is about the sum of
/// theirs, w0 + w1, and the clearance at its centre about the mean of theirs, margin + ((s0 + w0) + (s1 +
/// w1)) / 2. The joined interval is likely to keep the margin where that exceeds margin + w0 + w1, that is
/// s0 + s1 >= w0 + w1. A join that fails costs an evaluation and splits where the halves were: in the
/// paper's conflict every cycle joined and split again the same two or three pairs (8 evaluations where 6
/// held the proof). A passing proof is valid from any partition; the choice changes the evaluations and,
/// within guard_max_evaluations, whether a proof finishes.
inline bool worth_joining(float slack0, float inflation0, float slack1, float inflation1) noexcept {
  return slack0 + slack1 >= inflation0 + inflation1;
}

/// The guard's proof over time intervals, depth first: `interval_clear(n0, n1, slack)` says whether the
/// motion over [n0, n1] keeps the margin (one evaluation: FK and inflated clearances); one that does not is split
/// where half of its braking travel is done, down to single cycles. Every evaluation pops one interval and
/// pushes at most two, so the stack grows by one per evaluation; at most `budget` evaluations, and the
/// proof gives up as soon as the intervals left outnumber the evaluations left (each needs one): the
/// same answer as running the budget out, in up to half the evaluations.
///
/// `state_close(n)` says whether the exact capsules at the state n of the motion come closer than the
/// margin: then every interval holding that state fails, down to single cycles, and the proof cannot
/// succeed within any budget. It is asked at most once per proof, of the rest state, when `rest` says
/// so, outside the budget: it only ends a proof that fails anyway, sooner (a robot the guard held back
/// ran the whole budget in every proof of every cycle it was held). Where the proof succeeds, the check
/// is one evaluation more, so it is asked only where a failure is likely.
///
/// `partition` holds the intervals of this proof's last success (last cycle's, usually), or the frontier
/// where it last failed (see below), one level coarser: each pair of halves at the deepest level of its
/// splits joined again where their room above the margin covers their inflation (worth_joining), split afresh
/// otherwise. The proof starts from those instead of from the whole motion [-1, last], their ends scaled from
/// the last proof's `last` to this one's (split points sit at fractions of the braking travel, see
/// split_point). Where the robots keep their course, the intervals the last proof split above that level are
/// not evaluated again; the joined pairs are, and split again where they must. Where the robots move apart,
/// the partition gets a level coarser every cycle. (Starting from the last intervals as they were saved more
/// where the robots keep their course, but a partition that never gets coarser makes proofs ever finer where
/// they need not be: in the 8-robot rows the guard then evaluated 46 % more intervals over 3000 cycles,
/// against 9 % fewer this way.) On success `partition` is replaced by this proof's intervals. On failure it
/// is replaced by the proof's frontier: the intervals it cleared and those it had still to clear (dropped
/// where they outnumber kMaxGuardEvaluations). The next proof of the pair (this cycle's next candidate, or
/// next cycle's) then starts there, not from [-1, last] again: it evaluates the cleared intervals again, but
/// none of the failed ones above them, so a proof a few evaluations over the budget finishes in the next one.
/// (In the 8-robot rows' standoff a fresh proof needed 13 evaluations of a budget of 12; each of the four
/// facing pairs failed all three candidates from scratch, 144 evaluations a cycle for 16 cycles.) A rest
/// check that fails searches nothing and leaves `partition` as it is if this cycle wrote it (`written` is
/// `rest.cycle`: an earlier candidate's, which the next candidate, or next cycle's first proof, starts
/// from), and drops an older one: the robots are held, and their motion is another by the time the check
/// passes. (Keeping an older one too cost 5–26 % more evaluations a cycle on five layouts of the task
/// suite, at the same cycle p99. Dropping this cycle's too made the 8-robot benchmark cell's slowest cycle:
/// the "high brakes" candidate's frontier went with the next candidate's failed rest check, and the next
/// cycle's first proof ran out of budget from scratch, 20 evaluations a pair where 8 did.)
template <class IntervalClear, class StateClose>
bool prove_intervals(int last, int budget, int& evaluations, RestCheck rest, ProofPartition& partition,
                     IntervalClear interval_clear, StateClose state_close) noexcept {
  if (rest.first) {
    ++evaluations;
    if (state_close(last)) {
      if (partition.written != rest.cycle) partition.valid = false;
      return false;
    }
  }
  struct Interval {
    int n0;
    int n1;
    int depth;  // splits from [-1, last]
  };
  std::array<Interval, kMaxGuardEvaluations + 1> stack{};
  std::size_t top = 0;
  if (partition.valid && partition.count > 1 && partition.count <= budget) {
    // The kept intervals' starts, scaled to this `last`; two that meet, or one that leaves (-1, last),
    // become one interval.
    std::array<int, kMaxGuardEvaluations> start{};
    std::array<int, kMaxGuardEvaluations> depth{};
    std::array<float, kMaxGuardEvaluations> slack{};
    std::array<float, kMaxGuardEvaluations> inflation{};
    int count = 0;
    int deepest = 0;
    const double scale = static_cast<double>(last + 1) / static_cast<double>(partition.last + 1);
    for (int c = 0; c < partition.count; ++c) {
      const auto u = static_cast<std::size_t>(c);
      const int d = partition.depth[u];
      deepest = std::max(deepest, d);
      if (c > 0) {
        const int s0 = static_cast<int>(std::lround(static_cast<double>(partition.split[u - 1] + 1) * scale)) - 1;
        const auto p = static_cast<std::size_t>(count - 1);
        if (!(s0 > start[p] && s0 < last)) {
          depth[p] = std::min(depth[p], d);
          slack[p] = std::min(slack[p], partition.slack[u]);  // as one interval: at most the least room
          inflation[p] += partition.inflation[u];             // and at most both inflations
          continue;
        }
        start[static_cast<std::size_t>(count)] = s0;
      } else {
        start[0] = -1;
      }
      slack[static_cast<std::size_t>(count)] = partition.slack[u];
      inflation[static_cast<std::size_t>(count)] = partition.inflation[u];
      depth[static_cast<std::size_t>(count++)] = d;
    }
    // One level coarser where it is worth it: in time order, the halves of a deepest split come as a pair,
    // the earlier first (a deepest interval's sibling cannot have been split: its halves would lie
    // deeper). A pair not worth joining (worth_joining) is split again where a failed join would split it,
    // half of its braking travel (split_point of this `last`), without evaluating the join.
    int joined = 0;
    for (int c = 0; c < count; ++c) {
      const auto u = static_cast<std::size_t>(c);
      const auto w = static_cast<std::size_t>(joined++);
      start[w] = start[u];
      depth[w] = depth[u];
      if (deepest > 0 && depth[u] == deepest && c + 1 < count && depth[u + 1] == deepest) {
        if (worth_joining(slack[u], inflation[u], slack[u + 1], inflation[u + 1])) {
          depth[w] = deepest - 1;
        } else {
          const int pair_end = c + 2 < count ? start[u + 2] : last;
          start[static_cast<std::size_t>(joined)] = split_point(start[u], pair_end, last);
          depth[static_cast<std::size_t>(joined++)] = deepest;
        }
        ++c;
      }
    }
    int end = last;
    for (int c = joined; c-- > 0;) {  // the latest first: the earliest is popped first
      const auto u = static_cast<std::size_t>(c);
      stack[top++] = {start[u], end, depth[u]};
      end = start[u];
    }
  } else {
    stack[top++] = {-1, last, 0};
  }
  partition.valid = false;
  int kept = 0;  // intervals of this proof that keep the margin, in time order, into `partition`
  const auto keep = [&partition, &kept](const Interval& interval, float slack, float inflation) {
    // While clearing, kept <= used <= budget <= kMaxGuardEvaluations; the frontier is checked below.
    const auto u = static_cast<std::size_t>(kept++);
    if (u > 0) partition.split[u - 1] = static_cast<std::int16_t>(interval.n0);
    partition.depth[u] = static_cast<std::uint8_t>(std::min(interval.depth, 255));
    partition.slack[u] = slack;
    partition.inflation[u] = inflation;
  };
  int used = 0;
  int tail_failures = 0;
  bool safe = true;
  bool rest_close = false;
  while (top > 0) {
    // Every interval still on the stack takes at least one evaluation to clear: when they outnumber
    // what is left of the budget, the proof cannot succeed, and ends now rather than after the budget.
    if (used + static_cast<int>(top) > budget) {
      safe = false;
      break;
    }
    const Interval interval = stack[--top];
    const int n0 = interval.n0;
    const int n1 = interval.n1;
    ++used;
    IntervalSlack measured;
    if (interval_clear(n0, n1, measured)) {
      // Depth first, the earlier half first: the intervals that keep the margin come in time order.
      keep(interval, static_cast<float>(measured.slack), static_cast<float>(measured.inflation));
      continue;
    }
    if (n1 - n0 <= 1 || top + 2 > stack.size()) {
      stack[top++] = interval;  // still to clear: part of the frontier below
      safe = false;
      break;
    }
    if (n1 == last && ++tail_failures == 2 && rest.tail_again && !rest.first && used < budget) {
      ++evaluations;
      if (state_close(last)) {
        rest_close = true;
        safe = false;
        break;
      }
    }
    const int mid = split_point(n0, n1, last);
    stack[top++] = {mid, n1, interval.depth + 1};
    stack[top++] = {n0, mid, interval.depth + 1};  // the earlier half first: a failure is likelier soon
  }
  evaluations += used;
  if (rest_close || kept + static_cast<int>(top) > kMaxGuardEvaluations) {
    partition.valid = false;  // the search has overwritten it, or a frontier too long to keep
    return false;
  }
  // On failure, the frontier: after the intervals this proof cleared, those it had still to clear (the
  // stack's top is the earliest), a partition of [-1, last] in time order (at most kMaxGuardEvaluations,
  // checked above). Those not cleared get no room to be joined again.
  while (top > 0) keep(stack[--top], -std::numeric_limits<float>::infinity(), 0.0f);
  partition.valid = true;
  partition.written = rest.cycle;
  partition.count = kept;
  partition.last = last;
  return safe;
}

}  // namespace ssvplan::internal
