// Sensing: the clearances of the current commanded state, between robot pairs (every capsule) and
// between robots and the static obstacles, with the brake-aware lookahead.
#include <algorithm>
#include <cmath>

#include "planner_internal.hpp"

namespace ssvplan {

namespace {
/// Far above the round-off of a clearance (metres of arm, a few 1e-16 m), far below anything physical.
constexpr double kGoalClearanceRoundOff_m = 1e-6;
/// The obstacle rule, once it holds for an obstacle, lets go only at this multiple of its activation.
constexpr double kObstacleReleaseFactor = 1.5;
}  // namespace

void Planner::Impl::extrapolate(int i) noexcept {
  // The capsules lookahead_s ahead along the robot's own joint motion at its current velocity, where a
  // joint heading for its goal stops at it: a robot decelerates onto its goal and does not pass it. (A
  // straight extrapolation of the capsules took every descent onto a pick into the fixture under it, and
  // the rule lifted every approach.)
  Motion& robot = robots[static_cast<std::size_t>(i)];
  Lookahead& la = lookahead[static_cast<std::size_t>(i)];
  const JointVector& q = robot.filter.position();
  const JointVector& qd = robot.filter.velocity();
  la.position = q;
  for (Eigen::Index j = 0; j < q.size(); ++j) {
    const double shift = settings.lookahead_s * qd[j];
    const double to_goal = robot.goal[j] - q[j];
    la.position[j] = shift * to_goal > 0.0 && std::abs(shift) >= std::abs(to_goal) ? robot.goal[j] : q[j] + shift;
  }
  forward_kinematics(robot.model, robot.scratch, la.position);
  la.shift = 0.0;
  for (int k = 0; k < robot.scratch.capsule_count(); ++k) {
    const Capsule& ahead = robot.scratch.capsules()[k];
    la.extrapolated[static_cast<std::size_t>(k)] = ahead;
    if (k < robot.data.capsule_count()) {
      const Capsule& now = robot.data.capsules()[k];
      la.shift = std::max({la.shift, (ahead.p0 - now.p0).norm(), (ahead.p1 - now.p1).norm()});
    }
  }
}

bool Planner::Impl::sense_pairs() noexcept {
  CycleDiagnostics& diag = diagnostics;
  diag.min_clearance_m = std::numeric_limits<double>::infinity();
  bool any_conflict = false;
  static_assert(kMaxCapsules <= static_cast<int>(internal::kBufferedCapsules), "sensed sets fit the buffers");
  for (int i = 0; i < robot_count(); ++i) {
    const RobotData& d = robots[static_cast<std::size_t>(i)].data;
    const auto r = static_cast<std::size_t>(i);
    sensed_count[r] = d.capsule_count();
    std::copy(d.capsules(), d.capsules() + d.capsule_count(), sensed_capsules[r].begin());
    sensed_buffered[r] = false;
  }
  // The buffers of a robot, filled when its first pair is searched (a pair whose matrix is wanted runs
  // the exhaustive loop instead).
  const auto buffered = [this](std::size_t r) {
    if (!sensed_buffered[r]) {
      const auto count = static_cast<std::size_t>(sensed_count[r]);
      sensed_valid[r] = internal::check_set(sensed_capsules[r].data(), count) == Result::Ok;
      if (sensed_valid[r]) sensed_buffers[r].fill(sensed_capsules[r].data(), count);
      sensed_buffered[r] = true;
    }
    return sensed_valid[r];
  };
  for (std::size_t p = 0; p < pairs.size(); ++p) {
    const auto [a, b] = pairs[p];
    const RobotData& da = robots[static_cast<std::size_t>(a)].data;
    const RobotData& db = robots[static_cast<std::size_t>(b)].data;
    PairDiagnostics& pd = diag.pairs[p];
    pd = PairDiagnostics{};
    pd.robot_a = a;
    pd.robot_b = b;
    const double activation = activation_of_pair(p);
    pd.activation_m = activation;
    ClearanceResult result;
    // A matrix read last cycle (robots near each other) is likely read again: the exhaustive loop gives
    // it with the minimum. Else the minimum by branch and bound (the same pair and value, bit for bit),
    // and the matrix waits until someone reads it (pair_matrix).
    double* matrix = pair_clearances.data() + p * kMaxCapsules * kMaxCapsules;
    pair_matrix_ready[p] = pair_matrix_read[p];
    pair_matrix_read[p] = false;
    if (pair_matrix_ready[p]) {
      pair_sensed[p] = min_clearance(da.capsules(), static_cast<std::size_t>(da.capsule_count()), db.capsules(),
                                     static_cast<std::size_t>(db.capsule_count()), result, matrix) == Result::Ok;
    } else {
      // min_clearance() on the buffers filled above: its check, its search, its result.
      const auto ra = static_cast<std::size_t>(a);
      const auto rb = static_cast<std::size_t>(b);
      pair_sensed[p] = buffered(ra) && buffered(rb);
      if (pair_sensed[p]) {
        const internal::PairMinimum best = internal::search_buffered(
            sensed_capsules[ra].data(), sensed_buffers[ra], static_cast<std::size_t>(sensed_count[ra]),
            sensed_capsules[rb].data(), sensed_buffers[rb], static_cast<std::size_t>(sensed_count[rb]));
        internal::pair_result(sensed_capsules[ra].data(), sensed_capsules[rb].data(), best, result);
      }
    }
    if (!pair_sensed[p]) {
      // A robot without capsules never conflicts. Anything else (non-finite capsules) must not leave the
      // last cycle's clearances for the guard's first check.
      std::fill(matrix, matrix + kMaxCapsules * kMaxCapsules, -std::numeric_limits<double>::infinity());
      pair_matrix_ready[p] = true;
      continue;
    }
    pd.clearance_m = result.clearance;
    pd.capsule_a = result.index_a;
    pd.capsule_b = result.index_b;
    pd.point_a = result.point_a;
    pd.point_b = result.point_b;
    pd.direction = result.direction;
    pd.conflict = result.clearance < activation;
    if (settings.lookahead_s > 0.0) {
      // The extrapolated capsules are within the two shifts of the current ones, so the lookahead
      // clearance is at least the current one minus both: where that clears the activation, no rule reads the
      // exact value (it is only read in conflict), and the bound is reported instead.
      const double bound = result.clearance - lookahead[static_cast<std::size_t>(a)].shift -
                           lookahead[static_cast<std::size_t>(b)].shift;
      if (bound >= activation) {
        pd.lookahead_clearance_m = bound;
        any_conflict |= pd.conflict;
        diag.min_clearance_m = std::min(diag.min_clearance_m, result.clearance);
        continue;
      }
      double ahead = 0.0;
      if (min_clearance_value(lookahead[static_cast<std::size_t>(a)].extrapolated.data(),
                              static_cast<std::size_t>(da.capsule_count()),
                              lookahead[static_cast<std::size_t>(b)].extrapolated.data(),
                              static_cast<std::size_t>(db.capsule_count()), ahead) == Result::Ok) {
        pd.lookahead_clearance_m = ahead;
        pd.conflict = pd.conflict || ahead < activation;
      }
    }
    any_conflict |= pd.conflict;
    diag.min_clearance_m = std::min(diag.min_clearance_m, result.clearance);
  }
  return any_conflict;
}

const double* Planner::Impl::pair_matrix(std::size_t pair) noexcept {
  double* matrix = pair_clearances.data() + pair * kMaxCapsules * kMaxCapsules;
  pair_matrix_read[pair] = true;
  if (pair_matrix_ready[pair]) return matrix;
  pair_matrix_ready[pair] = true;
  // From the capsules sense_pairs() saw (the robots' data may have moved on since, e.g. after
  // update_kinematics()), with min_clearance's exhaustive loop: the values it always gave.
  const auto [a, b] = pairs[pair];
  ClearanceResult unused;
  if (min_clearance(sensed_capsules[static_cast<std::size_t>(a)].data(),
                    static_cast<std::size_t>(sensed_count[static_cast<std::size_t>(a)]),
                    sensed_capsules[static_cast<std::size_t>(b)].data(),
                    static_cast<std::size_t>(sensed_count[static_cast<std::size_t>(b)]), unused, matrix) != Result::Ok)
    std::fill(matrix, matrix + kMaxCapsules * kMaxCapsules, -std::numeric_limits<double>::infinity());
  return matrix;
}

void Planner::Impl::advance_obstacle_cache(int i) noexcept {
  // Every axis point of a capsule at the cache's last state is within capsule_sweep_bound(|q - q_last|)
  // of where it is now (the bound covers the whole joint box around q), so an exact clearance c computed
  // then is at least c minus the sum of those bounds since: the cache's lower bound now.
  const Motion& robot = robots[static_cast<std::size_t>(i)];
  ObstacleCache& cache = obstacle_cache[static_cast<std::size_t>(i)];
  const JointVector& q = robot.filter.position();
  const int count = robot.data.capsule_count();
  // Started again once a capsule's sum passes kRestartM, so that it stays small next to the clearances
  // subtracted from it (no rounding worth the name).
  constexpr double kRestartM = 100.0;
  if (!cache.valid || cache.position.size() != q.size() ||
      *std::max_element(cache.travelled.begin(), cache.travelled.begin() + count) > kRestartM) {
    std::fill(cache.anchored.begin(), cache.anchored.end(), -std::numeric_limits<double>::infinity());
    std::fill(cache.travelled.begin(), cache.travelled.end(), 0.0);
    cache.position = q;
    cache.valid = true;
    return;
  }
  const JointVector step = (q - cache.position).cwiseAbs();
  if (!(step.maxCoeff() > 0.0)) return;  // at rest: nothing moved
  std::array<double, kMaxCapsules> moved{};
  capsule_sweep_bounds(robot.model, robot.data, step, moved.data());
  for (int k = 0; k < count; ++k) cache.travelled[static_cast<std::size_t>(k)] += moved[static_cast<std::size_t>(k)];
  cache.position = q;
}

void Planner::Impl::obstacle_clearances(int i, const RobotData& data, const Capsule* capsules, ObstacleContact& out,
                                        ObstacleCache* cache) noexcept {
  // Per obstacle, the capsules in the order of a lower bound of their clearance (the obstacle's signed
  // distance at the midpoint, and with a cache the last exact clearance carried forward), so that the
  // exact query runs only while a capsule can still beat the best and the answer can matter: below
  // exact_below. An obstacle whose every bound is above it gets the smallest bound, a lower bound that
  // no rule reads as more than "far". Capsules not queried keep their bound (capsule_min, the cache's
  // `now`): the guard queries them itself where a bound is not enough.
  const Motion& robot = robots[static_cast<std::size_t>(i)];
  const int count = data.capsule_count();
  const double exact_below = obstacle_clearance_exact_below(settings.activation_margin_m);
  for (int k = 0; k < count; ++k)
    out.capsule_min[static_cast<std::size_t>(k)] = std::numeric_limits<double>::infinity();
  std::array<double, kMaxCapsules> bound{};
  std::array<int, kMaxCapsules> order{};
  for (int o = 0; o < obstacle_count(); ++o) {
    const Obstacle& shape = obstacles[static_cast<std::size_t>(o)].shape;
    int moving = 0;
    for (int k = 0; k < count; ++k) {
      if (!robot.capsule_moves(k)) continue;
      double b = cache != nullptr ? cache->anchored[cache_entry(k, o)] - cache->travelled[static_cast<std::size_t>(k)]
                                  : -std::numeric_limits<double>::infinity();
      if (b < exact_below) b = std::max(b, capsule_obstacle_lower_bound(capsules[k], shape));
      int m = moving++;
      for (; m > 0 && bound[static_cast<std::size_t>(m - 1)] > b; --m) {
        bound[static_cast<std::size_t>(m)] = bound[static_cast<std::size_t>(m - 1)];
        order[static_cast<std::size_t>(m)] = order[static_cast<std::size_t>(m - 1)];
      }
      bound[static_cast<std::size_t>(m)] = b;
      order[static_cast<std::size_t>(m)] = k;
    }
    double best = std::numeric_limits<double>::infinity();
    int best_k = -1;
    Eigen::Vector3d direction = Eigen::Vector3d::UnitZ();
    int m = 0;
    for (; m < moving; ++m) {
      const double b = bound[static_cast<std::size_t>(m)];
      if (b >= best || b >= exact_below) break;
      const int k = order[static_cast<std::size_t>(m)];
      const ClearanceResult r = capsule_obstacle_clearance(capsules[k], shape);
      ++diagnostics.obstacle_queries;
      double& capsule_best = out.capsule_min[static_cast<std::size_t>(k)];
      capsule_best = std::min(capsule_best, r.clearance);
      if (cache != nullptr) {
        cache->now[cache_entry(k, o)] = r.clearance;
        cache->exact[cache_entry(k, o)] = true;
        cache->anchored[cache_entry(k, o)] = r.clearance + cache->travelled[static_cast<std::size_t>(k)];
      }
      if (r.clearance < best) {
        best = r.clearance;
        best_k = k;
        direction = r.direction;
      }
    }
    if (m < moving && bound[static_cast<std::size_t>(m)] < best) {  // a lower bound at or above exact_below
      best = bound[static_cast<std::size_t>(m)];
      best_k = order[static_cast<std::size_t>(m)];
    }
    for (; m < moving; ++m) {
      const int k = order[static_cast<std::size_t>(m)];
      double& capsule_best = out.capsule_min[static_cast<std::size_t>(k)];
      capsule_best = std::min(capsule_best, bound[static_cast<std::size_t>(m)]);
      if (cache != nullptr) {
        cache->now[cache_entry(k, o)] = bound[static_cast<std::size_t>(m)];
        cache->exact[cache_entry(k, o)] = false;
      }
    }
    out.clearance[static_cast<std::size_t>(o)] = best;
    out.capsule[static_cast<std::size_t>(o)] = best_k;
    out.direction[static_cast<std::size_t>(o)] = direction;
  }
}

double Planner::Impl::obstacle_activation(int i, int o) const noexcept {
  return contacts[static_cast<std::size_t>(i)].activation[static_cast<std::size_t>(o)];
}

void Planner::Impl::form_goal(int i) noexcept {
  Motion& robot = robots[static_cast<std::size_t>(i)];
  forward_kinematics(robot.model, robot.scratch, robot.goal);
  robot.goal_position = robot.scratch.tool_pose().translation();
  robot.goal_rotation = robot.scratch.tool_pose().linear();
  measure_goal_pairs(i);
  measure_goal_obstacles(i);
}

void Planner::Impl::measure_goal_pairs(int i) noexcept {
  // Two robots whose goals are closer than d_act: with d_act the rule pushes them apart below it, also
  // when both rest at their goals, and they hover about d_act apart for ever (five KR6 on a pentagon with
  // goals 28 mm apart). So such a pair reacts below the clearance of its goals, less the round-off, as a
  // robot does to an obstacle its goal is near, where the guard is on to keep its margin on the way.
  // Goals closer than the guard's rest margin (guard_margin_m + guard_escape_m: a construction with them
  // is refused, a live goal is not) keep d_act: the guard would never let the robots reach them, and
  // below it the pair would lean on the guard alone. Without the guard every pair keeps d_act, the
  // rule's own distance (the paper's method).
  Motion& robot = robots[static_cast<std::size_t>(i)];
  const auto u = static_cast<std::size_t>(i);
  goal_capsule_count[u] = robot.scratch.capsule_count();
  std::copy(robot.scratch.capsules(), robot.scratch.capsules() + goal_capsule_count[u], goal_capsules[u].begin());
  for (std::size_t p = 0; p < pairs.size(); ++p) {
    const int a = pairs[p].first;
    const int b = pairs[p].second;
    if (a != i && b != i) continue;
    const auto other = static_cast<std::size_t>(a == i ? b : a);
    pair_activation[p] = settings.activation_margin_m;
    if (goal_capsule_count[other] <= 0 || goal_capsule_count[u] <= 0) continue;  // not formed yet, or no capsules
    double clearance = 0.0;
    if (min_clearance_value(goal_capsules[u].data(), static_cast<std::size_t>(goal_capsule_count[u]),
                            goal_capsules[other].data(), static_cast<std::size_t>(goal_capsule_count[other]), clearance,
                            settings.activation_margin_m) != Result::Ok)
      continue;
    if (settings.guard && clearance >= internal::guard_rest_margin(settings) && clearance > kGoalClearanceRoundOff_m &&
        clearance < settings.activation_margin_m)
      pair_activation[p] = clearance - kGoalClearanceRoundOff_m;
  }
}

void Planner::Impl::measure_goal_obstacles(int i) noexcept {
  // A robot's own motion may run close to an obstacle (a pick on a table, the way off a fixture): the ssv
  // rule must not push the robot off the motion it was given, only keep it from being pushed (by other
  // robots) closer than that motion comes. So it reacts to an obstacle only below min(d_act, the
  // clearance of the unmodified motion from where the goal was set to the goal), simulated on a copy of
  // the filter for at most goal_blocking_max_cycles cycles (the goal itself included). (With d_act alone a
  // robot leaving a place on a joint path that first runs along the fixture was pushed off the path and
  // drawn back onto it every few cycles, and never left.) A motion that would come closer than
  // guard_margin_m (into the obstacle) is not one to keep: then, as before, below min(d_act, the goal's
  // clearance), so that the rule steers round the obstacle. Below it by more than round-off: a capsule
  // whose clearance cannot change (a base link turning about the vertical axis above the floor) has it in
  // every state, and a comparison at equality would flip with the last bit of each FK.
  if (obstacle_count() == 0) return;
  Motion& robot = robots[static_cast<std::size_t>(i)];
  ObstacleContact& contact = contacts[static_cast<std::size_t>(i)];
  std::array<double, kMaxObstacles> at_goal{};
  std::array<double, kMaxObstacles> along{};
  at_goal.fill(settings.activation_margin_m);
  along.fill(settings.activation_margin_m);
  const auto take = [&](const JointVector& q, std::array<double, kMaxObstacles>& low) {
    forward_kinematics(robot.model, robot.scratch, q);
    ObstacleContact at;
    obstacle_clearances(i, robot.scratch, robot.scratch.capsules(), at);
    for (std::size_t o = 0; o < static_cast<std::size_t>(obstacle_count()); ++o)
      low[o] = std::min(low[o], at.clearance[o]);
  };
  take(robot.goal, at_goal);
  DynamicNonlinearFilter& sim = robot.predicted;
  sim = robot.filter;
  for (int k = 0; k <= settings.goal_blocking_max_cycles; ++k) {
    take(sim.position(), along);
    if (sim.status() == FilterStatus::Arrived && sim.position() == robot.goal) break;
    sim.step(robot.goal, robot.zero);
  }
  for (std::size_t o = 0; o < static_cast<std::size_t>(obstacle_count()); ++o) {
    const double low = std::min(along[o], at_goal[o]) >= settings.guard_margin_m ? along[o] : at_goal[o];
    contact.activation[o] = std::max(0.0, std::min(low, at_goal[o]) - kGoalClearanceRoundOff_m);
    contact.engaged[o] = false;
  }
}

bool Planner::Impl::goal_near_obstacle(int i, const RobotData& at) const noexcept {
  const Motion& robot = robots[static_cast<std::size_t>(i)];
  const double need = internal::guard_rest_margin(settings);
  for (int k = 0; k < at.capsule_count(); ++k) {
    if (!robot.capsule_moves(k)) continue;
    for (int o = 0; o < obstacle_count(); ++o) {
      const double clearance =
          capsule_obstacle_clearance(at.capsules()[k], obstacles[static_cast<std::size_t>(o)].shape).clearance;
      if (!(clearance >= need)) return true;  // NaN too
    }
  }
  return false;
}

bool Planner::Impl::sense_obstacles() noexcept {
  diagnostics.min_obstacle_clearance_m = std::numeric_limits<double>::infinity();
  bool any_conflict = false;
  for (int i = 0; i < robot_count(); ++i) {
    Motion& robot = robots[static_cast<std::size_t>(i)];
    ObstacleContact& contact = contacts[static_cast<std::size_t>(i)];
    RobotDiagnostics& rd = diagnostics.robots[static_cast<std::size_t>(i)];
    advance_obstacle_cache(i);
    obstacle_clearances(i, robot.data, robot.data.capsules(), contact, &obstacle_cache[static_cast<std::size_t>(i)]);
    // No lookahead to obstacles: they do not move, and the activation already allows for the robot's own
    // motion to its goal (measure_goal_obstacles); the extrapolation along the current joint velocity left
    // that motion where it curves (a robot leaving a place on a fixture), so it conflicted where the motion
    // did not come close, and the robot, pushed off its motion and drawn back, never left the fixture.
    for (int o = 0; o < obstacle_count(); ++o) {
      const double c = contact.clearance[static_cast<std::size_t>(o)];
      if (c < rd.obstacle_clearance_m) {
        rd.obstacle_clearance_m = c;
        rd.obstacle = o;
        rd.obstacle_capsule = contact.capsule[static_cast<std::size_t>(o)];
      }
      // With a release above the activation: a robot that the rule had turned away from its motion's
      // joint line and that came back onto it just above the activation met the obstacle again, every
      // few cycles, for seconds (a lift off a fixture at the edge of the robot's reach, whose joint line
      // dips towards the fixture: the rule lifted the part, the way back to the line lowered it).
      const double activation = obstacle_activation(i, o);
      bool& engaged = contact.engaged[static_cast<std::size_t>(o)];
      engaged = c < activation || (engaged && c < kObstacleReleaseFactor * activation);
      any_conflict |= engaged;
    }
    diagnostics.min_obstacle_clearance_m = std::min(diagnostics.min_obstacle_clearance_m, rd.obstacle_clearance_m);
  }
  return any_conflict;
}

}  // namespace ssvplan
