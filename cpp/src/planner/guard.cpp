// The guard: a state is commanded only if, from it, every robot can brake to rest with no two capsules
// of different robots, and no capsule and obstacle, closer than guard_margin_m, for every real state
// within the tracking tolerance of the command. By induction from a start that keeps the margin, braking
// from the last checked state is always safe.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>

#include "guard_proof.hpp"
#include "planner_internal.hpp"

namespace ssvplan {

using internal::IntervalSlack;
using internal::prove_intervals;
using internal::RestCheck;

double Planner::Impl::guarded_position(int i, int j, int n) noexcept {
  // -1 before this cycle's step, 0 after it, n > 0 after n cycles of braking from the stepped state.
  const Motion& robot = robots[static_cast<std::size_t>(i)];
  if (n < 0) return robot.before.position()[j];
  brake_cycles(i);  // forms each joint's braking cycles once per state: a motion box asks for 2 dof positions
  return brake_axis_position(robot.filter.position()[j], robot.filter.velocity()[j], robot.filter.cycle_time_s(),
                             robot.filter.a_max()[j], n,
                             boxes[static_cast<std::size_t>(i)].axis_braking_cycles[static_cast<std::size_t>(j)]);
}

const JointVector& Planner::Impl::braked_positions(int i, int n) noexcept {
  GuardBox& box = boxes[static_cast<std::size_t>(i)];
  for (int e = 0; e < GuardBox::kBrakeStates; ++e)
    if (box.brake_state[static_cast<std::size_t>(e)] == n) return box.brake_position[static_cast<std::size_t>(e)];
  const auto e = static_cast<std::size_t>(box.brake_next);
  box.brake_next = (box.brake_next + 1) % GuardBox::kBrakeStates;
  const DynamicNonlinearFilter& f = robots[static_cast<std::size_t>(i)].filter;
  JointVector& q = box.brake_position[e];
  q = f.position();
  for (int j = 0; j < f.dof(); ++j) q[j] = guarded_position(i, j, n);
  box.brake_state[e] = n;
  return q;
}

int Planner::Impl::brake_cycles(int i) noexcept {
  // Formed once per filter state: every pair of the robot asks for it.
  GuardBox& box = boxes[static_cast<std::size_t>(i)];
  if (box.braking_cycles >= 0) return box.braking_cycles;
  const DynamicNonlinearFilter& f = robots[static_cast<std::size_t>(i)].filter;
  int cycles = 0;
  for (int j = 0; j < f.dof(); ++j) {
    const int axis = brake_axis_cycles(f.velocity()[j], f.cycle_time_s(), f.a_max()[j]);
    box.axis_braking_cycles[static_cast<std::size_t>(j)] = axis;
    cycles = std::max(cycles, axis);
  }
  box.braking_cycles = cycles;
  return cycles;
}

void Planner::Impl::motion_box(int i, int n0, int n1) noexcept {
  // The joint box of the guarded motion over [n0, n1] (n0 >= -1): braking is monotone in every joint, so
  // its end points bound it; the step itself may turn round (its velocity changes sign), and its extreme
  // then joins the box. The tracking tolerance widens the box: the real robot is anywhere within it.
  const Motion& robot = robots[static_cast<std::size_t>(i)];
  GuardBox& box = boxes[static_cast<std::size_t>(i)];
  const DynamicNonlinearFilter& f = robot.filter;
  // End points of the motion: before the step (n0 = -1), or braked states, which the robot's other
  // intervals share (copied: the second look-up may replace the first).
  const JointVector start = n0 < 0 ? robot.before.position() : braked_positions(i, n0);
  const JointVector& end = n1 < 0 ? robot.before.position() : braked_positions(i, n1);
  for (int j = 0; j < f.dof(); ++j) {
    const double x0 = start[j];
    const double x1 = end[j];
    double lo = std::min(x0, x1);
    double hi = std::max(x0, x1);
    if (n0 < 0) {
      const double q0 = robot.before.position()[j];
      const double v0 = robot.before.velocity()[j];
      const double v1 = f.velocity()[j];
      const double q1 = f.position()[j];
      lo = std::min(lo, q1);
      hi = std::max(hi, q1);
      if (v0 * v1 < 0.0) {
        const double turn = q0 + 0.5 * v0 * (f.cycle_time_s() * v0 / (v0 - v1));
        lo = std::min(lo, turn);
        hi = std::max(hi, turn);
      }
    }
    box.lo[j] = lo - box.tolerance[j];
    box.hi[j] = hi + box.tolerance[j];
  }
}

void Planner::Impl::sweep_from_current(int i) noexcept {
  // Swept bound of every capsule over the current box, from the current state (its FK is data): the
  // bound holds from any point of the box, with the distances to the box's far faces.
  const Motion& robot = robots[static_cast<std::size_t>(i)];
  GuardBox& box = boxes[static_cast<std::size_t>(i)];
  box.half = (box.hi - robot.before.position()).cwiseMax(robot.before.position() - box.lo);
  capsule_sweep_bounds(robot.model, robot.data, box.half, box.sweep.data());
}

void Planner::Impl::sweep_whole_motion(int i, int last) noexcept {
  // Braking ends after brake_cycles(i): from then on every joint is at its rest position, the same
  // double whatever the cycle (brake_axis_position), so the box over [-1, last] is the box over
  // [-1, min(last, brake_cycles(i))] bit for bit. The robot-obstacle proof and every robot-pair proof of
  // the robot (their `last` is at least brake_cycles(i)) start from one sweep.
  GuardBox& box = boxes[static_cast<std::size_t>(i)];
  const int key = std::min(last, brake_cycles(i));
  if (box.swept_last == key) return;
  motion_box(i, -1, key);
  sweep_from_current(i);
  box.swept_last = key;
}

void Planner::Impl::inflate_box(int i, const bool* needed, bool kinematics) noexcept {
  // FK at the centre of the current box (unless `kinematics` is false: centre_data holds it already) and
  // every capsule (or the `needed` ones) inflated by its swept bound.
  Motion& robot = robots[static_cast<std::size_t>(i)];
  GuardBox& box = boxes[static_cast<std::size_t>(i)];
  box.centre = 0.5 * (box.lo + box.hi);
  box.half = 0.5 * (box.hi - box.lo);
  // The frames at the centre, and only the capsules asked for: a kept box's others are formed later,
  // from the same frames, when a proof asks for them.
  if (kinematics) forward_kinematics_frames(robot.model, box.centre_data, box.centre, true);
  for (int k = 0; k < box.centre_data.capsule_count(); ++k)
    if (needed == nullptr || needed[k]) place_capsule(robot.model, box.centre_data, k);
  std::array<double, kMaxCapsules> sweep{};
  capsule_sweep_bounds(robot.model, box.centre_data, box.half, sweep.data(), needed);
  for (int k = 0; k < box.centre_data.capsule_count(); ++k) {
    if (needed != nullptr && !needed[k]) continue;
    Capsule c = box.centre_data.capsules()[k];
    c.radius += sweep[static_cast<std::size_t>(k)];
    box.inflated[static_cast<std::size_t>(k)] = c;
  }
}

void Planner::Impl::inflate_interval(int i, int n0, int n1, const bool* needed) noexcept {
  // The inflated capsules of the robot's box over [n0, n1], kept for the robot's other proofs this state:
  // every pair's proof starts with the whole motion [-1, last], which is the same box for every
  // last >= brake_cycles(i) (see sweep_whole_motion), and so may later intervals be. A capsule's inflation
  // does not depend on which others are formed, so a proof that needs more capsules of the kept box forms
  // only those, from the kept FK at its centre.
  GuardBox& box = boxes[static_cast<std::size_t>(i)];
  const int count = robots[static_cast<std::size_t>(i)].data.capsule_count();  // what `needed` refers to
  const int stop = brake_cycles(i);
  const int k0 = std::min(n0, stop);
  const int k1 = std::min(n1, stop);
  const bool kept = box.inflated_n0 == k0 && box.inflated_n1 == k1;
  std::array<bool, kMaxCapsules> missing{};
  bool formed = true;
  for (int k = 0; k < count; ++k) {
    const auto c = static_cast<std::size_t>(k);
    missing[c] = (needed == nullptr || needed[k]) && !(kept && box.inflated_formed[c]);
    formed = formed && !missing[c];
  }
  if (formed) return;
  motion_box(i, k0, k1);
  inflate_box(i, missing.data(), !kept);
  if (!kept) box.inflated_formed.fill(false);
  for (int k = 0; k < count; ++k)
    box.inflated_formed[static_cast<std::size_t>(k)] =
        box.inflated_formed[static_cast<std::size_t>(k)] || missing[static_cast<std::size_t>(k)];
  box.inflated_n0 = k0;
  box.inflated_n1 = k1;
}

bool Planner::Impl::state_kinematics(int i, int n) noexcept {
  // FK (into the box's state_data) at the commanded state n of the guarded motion (see guarded_position),
  // kept for the state: a proof's rest check and pair_moves_away ask for the same `last`, and a robot's
  // state after braking_cycles is its rest position whatever n (see sweep_whole_motion). False where the
  // FK fails (a non-finite state): nothing is kept, and the callers take the unsafe answer.
  const Motion& robot = robots[static_cast<std::size_t>(i)];
  GuardBox& box = boxes[static_cast<std::size_t>(i)];
  const int key = n < 0 ? -1 : std::min(n, brake_cycles(i));
  if (box.state_n == key) return true;
  box.state_n = -3;
  if (forward_kinematics(robot.model, box.state_data, key < 0 ? robot.before.position() : braked_positions(i, key)) !=
      Result::Ok)
    return false;
  box.state_n = key;
  return true;
}

namespace {

/// Below the margin by more than round-off: the exact capsules of a state of the motion that come this
/// close prove that no split can clear it (the inflated capsules of every interval holding that state
/// contain them, so their clearance is at most this, below the margin).
constexpr double kStateCloseSlack_m = 1e-9;

}  // namespace

bool Planner::Impl::pair_safe(std::size_t pair, int& evaluations, bool held, int variant) noexcept {
  // Whether robots a and b, each in its current filter state (stepped or braking), can both brake to rest
  // from it without coming closer than the margin (variant 0: guard_margin_m +
  // guard_escape_m, 1: guard_margin_m), this cycle's step included. Depth-first over time
  // intervals: an interval whose inflated clearance is too small is split, down to single cycles.
  const double margin = settings.guard_margin_m + (variant == 0 ? settings.guard_escape_m : 0.0);
  const auto [a, b] = pairs[pair];
  const Motion& ra = robots[static_cast<std::size_t>(a)];
  const Motion& rb = robots[static_cast<std::size_t>(b)];
  const int count_a = ra.data.capsule_count();
  const int count_b = rb.data.capsule_count();
  if (count_a == 0 || count_b == 0) return true;  // nothing of theirs can meet
  const int last = std::max({brake_cycles(a), brake_cycles(b), 0});
  // First, without FK: the whole motion's box around the current state, whose FK (data) and capsule
  // clearances (pair_clearances) this cycle has already computed.
  sweep_whole_motion(a, last);
  sweep_whole_motion(b, last);
  const GuardBox& ba = boxes[static_cast<std::size_t>(a)];
  const GuardBox& bb = boxes[static_cast<std::size_t>(b)];
  // Robots apart: the pair's minimum less each robot's largest sweep keeps the margin, so every capsule
  // pair does (subtraction rounds monotonically: no capsule pair's test below can fail), and the matrix
  // is not needed.
  if (pair_sensed[pair]) {
    const auto largest = [](const std::array<double, kMaxCapsules>& sweep, int count) {
      double m = 0.0;
      for (int k = 0; k < count; ++k) {
        const double x = sweep[static_cast<std::size_t>(k)];
        m = x > m || std::isnan(x) ? x : m;  // a NaN stays: the test below fails, as each capsule's would
      }
      return m;
    };
    if (diagnostics.pairs[pair].clearance_m - largest(ba.sweep, count_a) - largest(bb.sweep, count_b) >= margin)
      return true;
  }
  const double* matrix = pair_matrix(pair);
  // A capsule pair whose clearance now exceeds the two sweeps over the whole motion by the margin keeps
  // it over every part of the motion too (each interval's boxes lie in the whole motion's boxes): the
  // intervals check only the others ("open"), and sweep only the capsules those involve.
  std::array<std::uint8_t, kMaxCapsules * kMaxCapsules> open{};
  std::array<bool, kMaxCapsules> needed_a{};
  std::array<bool, kMaxCapsules> needed_b{};
  int open_count = 0;
  for (int k = 0; k < count_a; ++k)
    for (int l = 0; l < count_b; ++l) {
      if (matrix[k * count_b + l] - ba.sweep[static_cast<std::size_t>(k)] - bb.sweep[static_cast<std::size_t>(l)] >=
          margin)
        continue;
      open[static_cast<std::size_t>(open_count++)] = static_cast<std::uint8_t>(k * kMaxCapsules + l);
      needed_a[static_cast<std::size_t>(k)] = true;
      needed_b[static_cast<std::size_t>(l)] = true;
    }
  if (open_count == 0) return true;
  const auto interval_clear = [&](int n0, int n1, IntervalSlack& measured) {
    inflate_interval(a, n0, n1, needed_a.data());
    inflate_interval(b, n0, n1, needed_b.data());
    // Non-finite capsules fail the comparison: braking is the safe answer.
    for (int m = 0; m < open_count; ++m) {
      const int e = open[static_cast<std::size_t>(m)];
      const Capsule& ca = ba.inflated[static_cast<std::size_t>(e / kMaxCapsules)];
      const Capsule& cb = bb.inflated[static_cast<std::size_t>(e % kMaxCapsules)];
      const double clearance = capsule_clearance_value(ca, cb);
      if (!(clearance >= margin)) return false;
      measured.add(clearance - margin, ca.radius - ra.data.capsules()[e / kMaxCapsules].radius + cb.radius -
                                           rb.data.capsules()[e % kMaxCapsules].radius);
    }
    return true;
  };
  const auto state_close = [&](int n) {
    if (!state_kinematics(a, n) || !state_kinematics(b, n)) return true;  // no FK: as close
    const Capsule* at_a = ba.state_data.capsules();
    const Capsule* at_b = bb.state_data.capsules();
    for (int m = 0; m < open_count; ++m) {
      const int e = open[static_cast<std::size_t>(m)];
      if (capsule_clearance_value(at_a[e / kMaxCapsules], at_b[e % kMaxCapsules]) < margin - kStateCloseSlack_m)
        return true;
    }
    return false;
  };
  // Two robots may come closest anywhere on their motions: the rest state is checked first only where
  // this pair's proof failed last cycle.
  return prove_intervals(last, settings.guard_max_evaluations, evaluations, RestCheck{held, false, guard_cycle},
                         pair_partition[pair][static_cast<std::size_t>(variant)], interval_clear, state_close);
}

bool Planner::Impl::obstacles_safe(int i, int& evaluations, bool held, int variant) noexcept {
  // The same proof for one robot against the static obstacles.
  const double margin = settings.guard_margin_m + (variant == 0 ? settings.guard_escape_m : 0.0);
  if (obstacles.empty()) return true;
  const Motion& robot = robots[static_cast<std::size_t>(i)];
  const GuardBox& box = boxes[static_cast<std::size_t>(i)];
  ObstacleCache& cache = obstacle_cache[static_cast<std::size_t>(i)];
  const int count = robot.data.capsule_count();
  const int last = std::max(brake_cycles(i), 0);
  sweep_whole_motion(i, last);
  // First, without FK: a capsule and obstacle whose clearance now (sensing's lower bound, made exact here
  // only where the bound is not enough) exceeds the capsule's sweep over the whole motion by the margin
  // keep it over the whole motion and over every part of it (each interval's box lies in the whole
  // motion's box). The intervals check only the others ("open").
  std::array<std::uint16_t, kMaxCapsules * kMaxObstacles> open{};
  std::array<bool, kMaxCapsules> needed{};
  int open_count = 0;
  for (int k = 0; k < count; ++k) {
    if (!robot.capsule_moves(k)) continue;
    const double sweep = box.sweep[static_cast<std::size_t>(k)];
    for (int o = 0; o < obstacle_count(); ++o) {
      const std::size_t e = cache_entry(k, o);
      if (cache.now[e] - sweep >= margin) continue;
      if (!cache.exact[e]) {
        const double c =
            capsule_obstacle_clearance(robot.data.capsules()[k], obstacles[static_cast<std::size_t>(o)].shape)
                .clearance;
        ++diagnostics.obstacle_queries;
        cache.now[e] = c;
        cache.exact[e] = true;
        cache.anchored[e] = c + cache.travelled[static_cast<std::size_t>(k)];
        if (c - sweep >= margin) continue;
      }
      open[static_cast<std::size_t>(open_count++)] = static_cast<std::uint16_t>(e);
      needed[static_cast<std::size_t>(k)] = true;
    }
  }
  if (open_count == 0) return true;
  const auto interval_clear = [&](int n0, int n1, IntervalSlack& measured) {
    inflate_interval(i, n0, n1, needed.data());
    for (int m = 0; m < open_count; ++m) {
      const int e = open[static_cast<std::size_t>(m)];
      const Obstacle& shape = obstacles[static_cast<std::size_t>(e % kMaxObstacles)].shape;
      const Capsule& c = box.inflated[static_cast<std::size_t>(e / kMaxObstacles)];
      const double inflated_by = c.radius - robot.data.capsules()[e / kMaxObstacles].radius;
      const double bound = capsule_obstacle_lower_bound(c, shape);
      if (bound >= margin) {  // the bound as the slack: no exact query only for the partition
        measured.add(bound - margin, inflated_by);
        continue;
      }
      ++diagnostics.obstacle_queries;
      const double clearance = capsule_obstacle_clearance(c, shape).clearance;
      if (!(clearance >= margin)) return false;
      measured.add(clearance - margin, inflated_by);
    }
    return true;
  };
  const auto state_close = [&](int n) {
    if (!state_kinematics(i, n)) return true;  // no FK: as close
    for (int m = 0; m < open_count; ++m) {
      const int e = open[static_cast<std::size_t>(m)];
      ++diagnostics.obstacle_queries;
      if (capsule_obstacle_clearance(box.state_data.capsules()[e / kMaxObstacles],
                                     obstacles[static_cast<std::size_t>(e % kMaxObstacles)].shape)
              .clearance < margin - kStateCloseSlack_m)
        return true;
    }
    return false;
  };
  return prove_intervals(last, settings.guard_max_evaluations, evaluations, RestCheck{held, true, guard_cycle},
                         obstacle_partition[static_cast<std::size_t>(i)][static_cast<std::size_t>(variant)],
                         interval_clear, state_close);
}

// The escape (guard_escape_m > 0). The sweep bound is isotropic: a box that holds a state at clearance c
// is bounded below c by any motion, even straight away. So from rest at the margin no proof can succeed,
// and two robots the guard braked there (or a robot at an obstacle) would stay for ever. With the escape,
// a command must keep guard_margin_m + guard_escape_m; one that does not is still commanded if it keeps
// guard_margin_m and the state it would brake to rest at is no closer than the current one. Robots then
// come to rest at least guard_escape_m above the margin, or no closer than where they were at rest,
// which leaves a proof at the margin room to move them apart. Every command keeps guard_margin_m either
// way. (Asking the same of the state after the step instead of the rest state let braking tails drift
// down to the margin: an LR Mate pair came to rest 0.999 mm above it and stayed.)

bool Planner::Impl::pair_guarded(std::size_t pair, int& evaluations, bool held) noexcept {
  if (pair_safe(pair, evaluations, held, 0)) return true;
  return settings.guard_escape_m > 0.0 && pair_moves_away(pair) && pair_safe(pair, evaluations, held, 1);
}

bool Planner::Impl::obstacles_guarded(int i, int& evaluations, bool held) noexcept {
  if (obstacles_safe(i, evaluations, held, 0)) return true;
  return settings.guard_escape_m > 0.0 && obstacles_move_away(i) && obstacles_safe(i, evaluations, held, 1);
}

bool Planner::Impl::pair_moves_away(std::size_t pair) noexcept {
  // The pair's exact clearance at the rest state of the guarded motion (`last`, as in pair_safe) against
  // now (data: FK of the current command, the same for every candidate of this guard()). Non-finite
  // values fail.
  const auto [a, b] = pairs[pair];
  const Motion& ra = robots[static_cast<std::size_t>(a)];
  const Motion& rb = robots[static_cast<std::size_t>(b)];
  const auto count_a = static_cast<std::size_t>(ra.data.capsule_count());
  const auto count_b = static_cast<std::size_t>(rb.data.capsule_count());
  if (!pair_now_formed[pair]) {
    pair_now_formed[pair] = true;
    if (min_clearance_value(ra.data.capsules(), count_a, rb.data.capsules(), count_b, pair_now_clearance[pair]) !=
        Result::Ok)
      pair_now_clearance[pair] = std::numeric_limits<double>::quiet_NaN();
  }
  const double now = pair_now_clearance[pair];
  if (std::isnan(now)) return false;
  const int last = std::max({brake_cycles(a), brake_cycles(b), 0});
  if (!state_kinematics(a, last) || !state_kinematics(b, last)) return false;
  // With `now` as the limit, `next` is min(now, the rest state's minimum), and only capsule pairs that may
  // lie below now are evaluated: the same answer.
  double next = 0.0;
  if (min_clearance_value(boxes[static_cast<std::size_t>(a)].state_data.capsules(), count_a,
                          boxes[static_cast<std::size_t>(b)].state_data.capsules(), count_b, next, now) != Result::Ok)
    return false;
  return next >= now;
}

bool Planner::Impl::obstacles_move_away(int i) noexcept {
  // The same for the robot's moving capsules against every obstacle.
  const Motion& robot = robots[static_cast<std::size_t>(i)];
  if (!state_kinematics(i, std::max(brake_cycles(i), 0))) return false;
  const RobotData& rest = boxes[static_cast<std::size_t>(i)].state_data;
  double now = std::numeric_limits<double>::infinity();
  double next = std::numeric_limits<double>::infinity();
  for (int k = 0; k < robot.data.capsule_count(); ++k) {
    if (!robot.capsule_moves(k)) continue;
    for (int o = 0; o < obstacle_count(); ++o) {
      const Obstacle& shape = obstacles[static_cast<std::size_t>(o)].shape;
      diagnostics.obstacle_queries += 2;
      const double c_now = capsule_obstacle_clearance(robot.data.capsules()[k], shape).clearance;
      const double c_next = capsule_obstacle_clearance(rest.capsules()[k], shape).clearance;
      if (std::isnan(c_now) || std::isnan(c_next)) return false;
      now = std::min(now, c_now);
      next = std::min(next, c_next);
    }
  }
  return next >= now;
}

void Planner::Impl::brake(int i, std::array<bool, kMaxRobots>& braking) noexcept {
  Motion& robot = robots[static_cast<std::size_t>(i)];
  robot.filter = robot.before;
  robot.filter.brake();
  braking[static_cast<std::size_t>(i)] = true;
  boxes[static_cast<std::size_t>(i)].state_changed();
}

void Planner::Impl::guard(std::array<bool, kMaxRobots>& braking) noexcept {
  // Replaces unsafe steps by braking until every pair is verified safe, or brakes on both sides (which
  // the previous cycle's check made safe). Decisions only add braking robots, and a pair is checked again
  // only when one of its robots changed to braking since, so this ends after at most n changes. A robot
  // that already brakes (disabled or faulted) is handled like one the guard made brake: its braking was
  // checked last cycle, unless its state was just replaced from a measurement, which no proof covers.
  int evaluations = 0;
  for (GuardBox& box : boxes) box.state_changed();
  std::fill(pair_now_formed.begin(), pair_now_formed.begin() + static_cast<std::ptrdiff_t>(pairs.size()), false);
  ++guard_cycle;  // a partition written before this is an older one (prove_intervals)
  std::array<bool, kMaxRobotPairs> verified{};
  const auto start_braking = [&](int i, std::size_t pair) {
    brake(i, braking);
    for (std::size_t q = 0; q < pairs.size(); ++q)
      if (q != pair && (pairs[q].first == i || pairs[q].second == i)) verified[q] = false;
  };
  // A proof that failed last cycle checks the rest state first (prove_intervals): held records whether
  // a robot's obstacle proof failed, and whether any proof of a pair did.
  for (int i = 0; i < robot_count(); ++i) {
    bool& held = obstacle_held[static_cast<std::size_t>(i)];
    if (braking[static_cast<std::size_t>(i)]) {
      held = false;
      continue;
    }
    held = !obstacles_guarded(i, evaluations, held);
    if (held) brake(i, braking);
  }
  const std::array<bool, kMaxRobotPairs> held_before = pair_held;
  pair_held.fill(false);
  const auto prove_pair = [&](std::size_t p) {
    const bool safe = pair_guarded(p, evaluations, held_before[p]);
    pair_held[p] = pair_held[p] || !safe;
    return safe;
  };
  for (bool changed = true; changed;) {
    changed = false;
    for (std::size_t p = 0; p < pairs.size(); ++p) {
      if (verified[p]) continue;
      verified[p] = true;
      const auto [a, b] = pairs[p];
      const bool brake_a = braking[static_cast<std::size_t>(a)];
      const bool brake_b = braking[static_cast<std::size_t>(b)];
      if (brake_a && brake_b) continue;
      if (prove_pair(p)) continue;
      changed = true;
      if (brake_a || brake_b) {
        start_braking(brake_a ? b : a, p);
        continue;
      }
      // Neither brakes yet: the higher-priority robot first (the lower one is the one that evades),
      // then the lower one alone, then both.
      const bool a_higher = rank[static_cast<std::size_t>(a)] < rank[static_cast<std::size_t>(b)];
      const int high = a_higher ? a : b;
      const int low = a_higher ? b : a;
      Motion& rh = robots[static_cast<std::size_t>(high)];
      GuardBox& bh = boxes[static_cast<std::size_t>(high)];
      bh.candidate = rh.filter;
      brake(high, braking);
      if (prove_pair(p)) {
        start_braking(high, p);  // already braking: only the other pairs of `high` are checked again
        continue;
      }
      rh.filter = bh.candidate;
      bh.state_changed();
      braking[static_cast<std::size_t>(high)] = false;
      start_braking(low, p);
      if (prove_pair(p)) continue;
      start_braking(high, p);
    }
  }
  diagnostics.guard_evaluations = evaluations;
}

double Planner::Impl::immediate_clearance(int i) noexcept {
  // Robot i at its current command (data), every capsule inflated by the tolerance sweep, against the
  // other robots (likewise) and the obstacles.
  Motion& robot = robots[static_cast<std::size_t>(i)];
  GuardBox& box = boxes[static_cast<std::size_t>(i)];
  box.inflated_n0 = -3;  // `inflated` holds other capsules now
  forward_kinematics(robot.model, robot.data, robot.filter.position());
  std::array<double, kMaxCapsules> sweep{};
  capsule_sweep_bounds(robot.model, robot.data, box.tolerance, sweep.data());
  for (int k = 0; k < robot.data.capsule_count(); ++k) {
    Capsule c = robot.data.capsules()[k];
    c.radius += sweep[static_cast<std::size_t>(k)];
    box.inflated[static_cast<std::size_t>(k)] = c;
  }
  double worst = std::numeric_limits<double>::infinity();
  for (int o = 0; o < obstacle_count(); ++o)
    for (int k = 0; k < robot.data.capsule_count(); ++k) {
      if (!robot.capsule_moves(k)) continue;
      const Capsule& c = box.inflated[static_cast<std::size_t>(k)];
      const Obstacle& shape = obstacles[static_cast<std::size_t>(o)].shape;
      if (capsule_obstacle_lower_bound(c, shape) >= worst) continue;  // cannot lower the minimum
      worst = std::min(worst, capsule_obstacle_clearance(c, shape).clearance);
    }
  for (int j = 0; j < robot_count(); ++j) {
    if (j == i) continue;
    Motion& other = robots[static_cast<std::size_t>(j)];
    GuardBox& ob = boxes[static_cast<std::size_t>(j)];
    ob.inflated_n0 = -3;
    forward_kinematics(other.model, other.scratch, other.filter.position());
    capsule_sweep_bounds(other.model, other.scratch, ob.tolerance, sweep.data());
    for (int k = 0; k < other.scratch.capsule_count(); ++k) {
      Capsule c = other.scratch.capsules()[k];
      c.radius += sweep[static_cast<std::size_t>(k)];
      ob.inflated[static_cast<std::size_t>(k)] = c;
    }
    double clearance = 0.0;
    const Result status =
        min_clearance_value(box.inflated.data(), static_cast<std::size_t>(robot.data.capsule_count()),
                            ob.inflated.data(), static_cast<std::size_t>(other.scratch.capsule_count()), clearance,
                            worst);                                             // min(worst, the pair's minimum)
    if (status == Result::ErrorEmptyInput) continue;                            // a robot without capsules
    if (status != Result::Ok) return -std::numeric_limits<double>::infinity();  // no clearance known: none assumed
    worst = std::min(worst, clearance);
  }
  return worst;
}

}  // namespace ssvplan
