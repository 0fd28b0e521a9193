// The coordination layer: a worker thread beside the cycle that looks further ahead than the local
// method. When a robot stalls, or goals change, the cycle copies a fixed-size snapshot of the state into
// the worker's slot; the worker rolls a second planner (the same robots, settings and obstacles,
// coordination off) forward from it under candidate changes and hands back the best if it beats going on
// unchanged. On a stall: a robot that ranks first; that, with the robot nearest to it retreating to its
// start pose or halfway there. On new goals: priority orders of the robots the local method would make
// meet, scored by when the last robot arrives.
// The cycle polls for the result without waiting, checks it is still valid, and applies it as a priority
// override and an intermediate joint reference: the ssv rule and the guard run every cycle unchanged.
// With coordination_strategy "ompl" the worker instead plans the stalled group's way to its goals in
// their composite joint space (coordination_ompl.cpp) and hands back composite waypoints, which the
// cycle makes the group's references one after the other; "best" lets that plan compete with the
// rollout candidates by the same score. The rollouts allocate nothing after setup (their planner is
// built once); OMPL allocates, on the worker thread only.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <limits>
#include <mutex>
#include <thread>
#include <utility>

#include "composite_plan.hpp"
#include "planner_internal.hpp"

namespace ssvplan {

namespace {

enum WorkerState : int { kIdle = 0, kRequested = 1, kWorking = 2, kDone = 3 };

/// A leader or retreat computed for a snapshot is stale once a robot moved further than this from it (rad).
constexpr double kMaxDriftRad = 0.3;
/// Robots closer than this (m) to a stalled robot are part of its group (leaders and retreaters).
constexpr double kGroupClearanceM = 0.15;
/// A change must beat going on unchanged by this much of the score (robots' worth of progress).
constexpr double kMinGain = 0.1;
/// The largest number of candidates per request: unchanged, and per leader itself and two retreats.
/// ... and the OMPL plan (strategy Best).
constexpr int kMaxCandidates = 1 + 3 * kMaxRobots + 1;
/// Groups up to this size get every priority order (4! = 24 rollouts); larger ones are ranked greedily.
constexpr int kMaxExhaustiveGroup = 4;
/// An order must bring the last robot to its goal this much earlier than going on unchanged (share of
/// the unchanged makespan, at least one cycle).
constexpr double kMinOrderGain = 0.02;
/// A group moves on to its next waypoint once every joint of every robot in it is this close (rad).
constexpr double kWaypointToleranceRad = 0.1;
/// A plan ends once the group came no closer to its current waypoint (by 0.01 rad) for this many
/// coordination_stall_s.
constexpr double kWaypointStallFactor = 2.0;
constexpr double kWaypointProgressRad = 0.01;
/// The OMPL plan keeps this much more than the guard's margin between robots (m), where the start and
/// goal allow.
constexpr double kPlanExtraClearanceM = 0.02;
/// RRT-Connect's iteration budget per request, and the composite step of its motion checks (rad).
constexpr unsigned kPlanIterations = 2000;
constexpr double kPlanMotionStepRad = 0.03;

/// How often an idle worker looks for a request the controller's cycle made without notifying it.
constexpr std::chrono::milliseconds kWorkerPoll{2};

std::int64_t cycles_of(double seconds, double cycle_time_s) noexcept {
  return static_cast<std::int64_t>(std::ceil(seconds / cycle_time_s - 1e-9));
}

}  // namespace

struct Planner::Impl::Worker {
  explicit Worker(Planner simulation) : sim(std::move(simulation)) {}
  ~Worker() {
    {
      std::lock_guard<std::mutex> lock(mutex);
      stop = true;
    }
    wake.notify_all();
    if (thread.joinable()) thread.join();
  }
  Worker(const Worker&) = delete;
  Worker& operator=(const Worker&) = delete;

  Planner sim;  // coordination off: the rollouts
  Snapshot request{};
  CoordinationResult result{};
  bool unchanged{false};    // the result is "go on": nothing beat the local method
  bool over_budget{false};  // stopped at coordination_budget_s
  int plans{0};             // this request: OMPL plans found, and not found
  int plan_failures{0};
  double compute_s{0.0};
  std::atomic<int> state{kIdle};
  std::mutex mutex;
  std::condition_variable wake;
  bool stop{false};  // under mutex
  std::thread thread;

  /// What one rollout found.
  struct Outcome {
    double score{0.0};             // the stall score (see rollout)
    bool complete{false};          // every movable robot rests at its goal at the end
    std::int64_t last_arrival{0};  // cycles from the snapshot until the last arrival (complete only)
    double progress{0.0};          // sum over robots: 1 at the goal, else the share of the distance covered
    std::uint32_t met{0};          // robots the local method made yield, wait or brake (bit i = robot i)
    bool cut{false};               // stopped at the deadline
    bool error{false};
  };

  void run() noexcept;
  void compute() noexcept;
  void compute_order() noexcept;
  /// Rolls the planner out from the snapshot: the change (if any) takes effect after the latency, for
  /// at most `horizon` cycles after it, or until `give_up_after` cycles from the snapshot.
  Outcome rollout(const Snapshot& s, const CoordinationResult* change, std::int64_t horizon,
                  std::chrono::steady_clock::time_point deadline,
                  std::int64_t give_up_after = std::numeric_limits<std::int64_t>::max()) noexcept;
  /// The OMPL strategy: composite waypoints for the stalled group into `out` (a copy of the base result).
  bool plan(const Snapshot& s, CoordinationResult& out, std::chrono::steady_clock::time_point deadline) noexcept;
};

void Planner::Impl::WorkerDeleter::operator()(Worker* worker) const noexcept { delete worker; }

void Planner::Impl::start_worker(std::vector<PlannerRobot> setup_robots, std::vector<NamedObstacle> setup_obstacles) {
  PlannerSettings sim_settings = settings;
  sim_settings.coordination = false;
  worker.reset(new Worker(Planner(std::move(setup_robots), sim_settings, std::move(setup_obstacles))));
  Worker* w = worker.get();
  w->thread = std::thread([w] { w->run(); });
}

void Planner::Impl::Worker::run() noexcept {
  for (;;) {
    {
      std::unique_lock<std::mutex> lock(mutex);
      // The cycle sets kRequested under try_lock, and notifies only in simulation (step()); the timed
      // wait is the poll that finds a real-time request.
      while (!stop && state.load(std::memory_order_acquire) != kRequested) wake.wait_for(lock, kWorkerPoll);
      if (stop) return;
      state.store(kWorking, std::memory_order_relaxed);
    }
    const auto started = std::chrono::steady_clock::now();
    compute();
    compute_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
    state.store(kDone, std::memory_order_release);
  }
}

Planner::Impl::Worker::Outcome Planner::Impl::Worker::rollout(const Snapshot& s, const CoordinationResult* change,
                                                              std::int64_t horizon,
                                                              std::chrono::steady_clock::time_point deadline,
                                                              std::int64_t give_up_after) noexcept {
  Impl& impl = *sim.impl_;
  impl.load_snapshot(s);
  Outcome out;
  const int n = s.robot_count;
  const double ts = impl.settings.cycle_time_s;
  const std::int64_t latency = cycles_of(impl.request_latency_s(s.goal_request), ts);
  std::array<double, kMaxRobots> start_distance{};
  std::array<double, kMaxRobots> distance{};
  std::array<std::int64_t, kMaxRobots> arrived{};
  arrived.fill(-1);
  for (int i = 0; i < n; ++i) {
    Motion& robot = impl.robots[static_cast<std::size_t>(i)];
    forward_kinematics(robot.model, robot.scratch, robot.filter.position());
    start_distance[static_cast<std::size_t>(i)] =
        (robot.scratch.tool_pose().translation() - robot.goal_position).norm();
    distance[static_cast<std::size_t>(i)] = start_distance[static_cast<std::size_t>(i)];
    if (s.robots[static_cast<std::size_t>(i)].progress.at_goal) arrived[static_cast<std::size_t>(i)] = 0;
  }
  // The local method goes on while the result is computed (latency), then the change takes effect.
  const std::int64_t end = std::min(latency + horizon, give_up_after);
  std::int64_t k = 0;
  for (; k < end; ++k) {
    if (k == latency && change != nullptr) impl.apply_result(*change);
    const PlannerStatus status = sim.step();
    if (is_error(status)) {
      out.error = true;
      out.score = -std::numeric_limits<double>::infinity();
      return out;
    }
    for (int i = 0; i < n; ++i) {
      const RobotDiagnostics& rd = impl.diagnostics.robots[static_cast<std::size_t>(i)];
      distance[static_cast<std::size_t>(i)] = rd.goal_distance_m;
      if (rd.at_goal && arrived[static_cast<std::size_t>(i)] < 0) arrived[static_cast<std::size_t>(i)] = k + 1;
      if (!rd.at_goal) arrived[static_cast<std::size_t>(i)] = -1;  // left its goal again (a retreat)
      if (rd.yielded || rd.modified || rd.waiting || rd.braking) out.met |= 1u << static_cast<unsigned>(i);
    }
    if (status == PlannerStatus::Finished) break;
    if ((k & 31) == 31 && std::chrono::steady_clock::now() > deadline) {
      out.cut = true;
      return out;
    }
  }
  // Stall score: a robot at its goal counts 1, plus up to 0.5 the earlier it arrived; one on its way
  // counts the fraction of its distance it covered (negative when it moved away).
  const double total = static_cast<double>(latency + horizon);
  out.complete = true;
  for (int i = 0; i < n; ++i) {
    const std::size_t u = static_cast<std::size_t>(i);
    const bool movable = s.robots[u].movable;
    if (arrived[u] >= 0) {
      out.score += 1.0 + 0.5 * (1.0 - static_cast<double>(arrived[u]) / total);
      out.progress += 1.0;
      out.last_arrival = std::max(out.last_arrival, arrived[u]);
    } else {
      const double covered = (start_distance[u] - distance[u]) / std::max(start_distance[u], 0.05);
      out.score += covered;
      out.progress += std::min(covered, 0.999);
      out.complete &= !movable;
    }
  }
  return out;
}

void Planner::Impl::Worker::compute() noexcept {
  if (request.goal_request) {
    compute_order();
    return;
  }
  const Snapshot& s = request;
  const Impl& sim_impl = *sim.impl_;
  const PlannerSettings& cfg = sim_impl.settings;
  // With a fixed latency (reproducible runs) every candidate is evaluated: a wall-clock cut would make
  // the result depend on the machine's load. In real time the budget bounds the worker.
  const auto budget = cfg.coordination_latency_s > 0.0 ? std::chrono::duration<double>(3600.0)
                                                       : std::chrono::duration<double>(cfg.coordination_budget_s);
  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::duration_cast<std::chrono::steady_clock::duration>(budget);
  const int n = s.robot_count;
  over_budget = false;
  unchanged = true;
  plans = 0;
  plan_failures = 0;
  result = CoordinationResult{};
  result.request = s.id;
  result.hold_s = cfg.coordination_hold_s;
  const CoordinationStrategy strategy = cfg.coordination_strategy;
  std::array<CoordinationResult, kMaxCandidates> candidates{};
  int count = 0;
  if (strategy != CoordinationStrategy::Rollouts) {
    CoordinationResult c = result;
    const bool found = plan(s, c, deadline);
    plans += found ? 1 : 0;
    plan_failures += found ? 0 : 1;
    if (strategy == CoordinationStrategy::Ompl) {
      if (found) {
        result = c;
        unchanged = false;
      }
      return;
    }
    if (found) candidates[static_cast<std::size_t>(count++)] = c;
  }

  // Pair clearance lookup from the snapshot.
  const auto clearance = [&](int a, int b) {
    if (a > b) std::swap(a, b);
    // index of pair (a, b) in the planner's order (0,1), (0,2), ..., (1,2), ...
    const int index = a * n - a * (a + 1) / 2 + (b - a - 1);
    return s.pair_clearance[static_cast<std::size_t>(index)];
  };
  // Leaders: robots on their way that are stalled or near a stalled robot, the longest stalled first.
  std::array<int, kMaxRobots> leaders{};
  int leader_count = 0;
  for (int i = 0; i < n; ++i) {
    const SnapshotRobot& r = s.robots[static_cast<std::size_t>(i)];
    if (!r.movable || r.progress.at_goal) continue;
    bool near = r.stalled;
    for (int j = 0; j < n && !near; ++j)
      near = j != i && s.robots[static_cast<std::size_t>(j)].stalled && clearance(i, j) < kGroupClearanceM;
    if (!near) continue;
    int m = leader_count++;
    for (; m > 0 && s.robots[static_cast<std::size_t>(leaders[static_cast<std::size_t>(m - 1)])].progress.stalled_s <
                        r.progress.stalled_s;
         --m)
      leaders[static_cast<std::size_t>(m)] = leaders[static_cast<std::size_t>(m - 1)];
    leaders[static_cast<std::size_t>(m)] = i;
  }
  for (int l = 0; l < leader_count; ++l) {
    const int leader = leaders[static_cast<std::size_t>(l)];
    CoordinationResult c = result;
    c.leader = leader;
    candidates[static_cast<std::size_t>(count++)] = c;
    // The robot nearest to the leader (at its goal or not) retreats: to its start, or halfway there.
    int nearest = -1;
    double best = kGroupClearanceM;
    for (int j = 0; j < n; ++j) {
      if (j == leader || !s.robots[static_cast<std::size_t>(j)].movable) continue;
      if (clearance(leader, j) < best) {
        best = clearance(leader, j);
        nearest = j;
      }
    }
    if (nearest < 0) continue;
    const JointVector& start = sim_impl.robots[static_cast<std::size_t>(nearest)].start;
    const JointVector& now = s.robots[static_cast<std::size_t>(nearest)].position;
    c.retreat_robot = nearest;
    c.retreat_position = start;
    candidates[static_cast<std::size_t>(count++)] = c;
    c.retreat_position = 0.5 * (start + now);
    candidates[static_cast<std::size_t>(count++)] = c;
  }
  if (count == 0) return;
  const std::int64_t horizon = std::max<std::int64_t>(1, cycles_of(cfg.coordination_horizon_s, cfg.cycle_time_s));
  const Outcome baseline = rollout(s, nullptr, horizon, deadline);
  if (baseline.cut) {
    over_budget = true;
    return;
  }
  double best_score = baseline.score + kMinGain;
  for (int k = 0; k < count; ++k) {
    const Outcome o = rollout(s, &candidates[static_cast<std::size_t>(k)], horizon, deadline);
    if (o.cut) {
      over_budget = true;
      break;
    }
    if (o.score > best_score) {
      best_score = o.score;
      result = candidates[static_cast<std::size_t>(k)];
      unchanged = false;
    }
  }
}

void Planner::Impl::Worker::compute_order() noexcept {
  const Snapshot& s = request;
  const PlannerSettings& cfg = sim.impl_->settings;
  const auto budget = cfg.coordination_order_latency_s > 0.0 ? std::chrono::duration<double>(3600.0)
                                                             : std::chrono::duration<double>(cfg.coordination_budget_s);
  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::duration_cast<std::chrono::steady_clock::duration>(budget);
  const std::int64_t horizon = std::max<std::int64_t>(1, cycles_of(cfg.coordination_order_horizon_s, cfg.cycle_time_s));
  over_budget = false;
  unchanged = true;
  result = CoordinationResult{};
  result.request = s.id;
  plans = 0;
  plan_failures = 0;
  result.hold_s = cfg.coordination_order_horizon_s + sim.impl_->request_latency_s(true);

  // Going on unchanged, and who meets whom on the way: only they are ordered.
  const Outcome baseline = rollout(s, nullptr, horizon, deadline);
  if (baseline.cut || baseline.error) {
    over_budget = baseline.cut;
    return;
  }
  std::array<int, kMaxRobots> group{};
  int g = 0;
  for (int i = 0; i < s.robot_count; ++i)
    if ((baseline.met >> static_cast<unsigned>(i) & 1u) != 0 && s.robots[static_cast<std::size_t>(i)].movable)
      group[static_cast<std::size_t>(g++)] = i;
  if (g < 2) return;

  // Better: every robot arrives where the other does not; then the last arrival earlier; then more
  // progress. Against going on unchanged, an order must gain kMinOrderGain.
  Outcome best = baseline;
  bool best_is_baseline = true;
  const auto beats = [&](const Outcome& o, const Outcome& than, bool margin) {
    if (o.error) return false;
    if (o.complete != than.complete) return o.complete;
    if (o.complete) {
      const std::int64_t gain =
          margin ? std::max<std::int64_t>(
                       1, static_cast<std::int64_t>(kMinOrderGain * static_cast<double>(than.last_arrival)))
                 : 1;
      return o.last_arrival <= than.last_arrival - gain;
    }
    return o.progress > than.progress + (margin ? kMinGain : 0.0);
  };
  // A candidate that cannot arrive before the best so far is stopped there.
  const auto bound = [&]() { return best.complete ? best.last_arrival : std::numeric_limits<std::int64_t>::max(); };
  const auto consider = [&](const CoordinationResult& c, Outcome& o) {
    o = rollout(s, &c, horizon, deadline, bound());
    if (o.cut) return false;
    if (beats(o, best, best_is_baseline)) {
      best = o;
      best_is_baseline = false;
      result = c;
      unchanged = false;
    }
    return true;
  };
  CoordinationResult c = result;
  Outcome o;
  if (g <= kMaxExhaustiveGroup) {
    // Every order of the group (the indices are ascending, so next_permutation visits them all).
    c.order_count = g;
    std::copy(group.begin(), group.begin() + g, c.order.begin());
    do {
      if (!consider(c, o)) {
        over_budget = true;
        return;
      }
    } while (std::next_permutation(c.order.begin(), c.order.begin() + g));
    return;
  }
  // Rank by rank: the robot that does best first, then the best second after it, and so on.
  int remaining = g;
  for (int rank = 0; rank + 1 < g; ++rank) {
    int chosen = -1;
    Outcome chosen_outcome;
    for (int k = 0; k < remaining; ++k) {
      c.order_count = rank + 1;
      c.order[static_cast<std::size_t>(rank)] = group[static_cast<std::size_t>(k)];
      o = rollout(s, &c, horizon, deadline);
      if (o.cut) {
        over_budget = true;
        return;
      }
      if (beats(o, best, best_is_baseline)) {
        best = o;
        best_is_baseline = false;
        result = c;
        unchanged = false;
      }
      if (chosen < 0 || beats(o, chosen_outcome, false)) {
        chosen = k;
        chosen_outcome = o;
      }
    }
    c.order[static_cast<std::size_t>(rank)] = group[static_cast<std::size_t>(chosen)];
    group[static_cast<std::size_t>(chosen)] = group[static_cast<std::size_t>(remaining - 1)];
    --remaining;
  }
}

bool Planner::Impl::Worker::plan(const Snapshot& s, CoordinationResult& out,
                                 std::chrono::steady_clock::time_point deadline) noexcept {
  const Impl& impl = *sim.impl_;
  const PlannerSettings& cfg = impl.settings;
  const int n = s.robot_count;
  const auto clearance = [&](int a, int b) {
    if (a > b) std::swap(a, b);
    return s.pair_clearance[static_cast<std::size_t>(a * n - a * (a + 1) / 2 + (b - a - 1))];
  };
  // The group: the stalled robots and every movable robot (at its goal or not) near one of them.
  internal::CompositeProblem p;
  p.robot_count = n;
  int members = 0;
  for (int i = 0; i < n; ++i) {
    const std::size_t u = static_cast<std::size_t>(i);
    const SnapshotRobot& r = s.robots[u];
    bool in = r.movable && r.stalled;
    for (int j = 0; j < n && !in && r.movable; ++j)
      in = j != i && s.robots[static_cast<std::size_t>(j)].stalled && clearance(i, j) < kGroupClearanceM;
    p.in_group[u] = in;
    members += in ? 1 : 0;
    p.models[u] = &impl.robots[u].model;
    p.start[u] = r.position;
    p.goal[u] = r.goal;
  }
  if (members == 0) return false;
  // NamedObstacle holds its shape beside a name: the shapes, contiguous.
  std::array<Obstacle, kMaxObstacles> shapes{};
  for (const NamedObstacle& o : impl.obstacles) shapes[static_cast<std::size_t>(p.obstacle_count++)] = o.shape;
  p.obstacles = shapes.data();
  p.floor_m = cfg.guard ? cfg.guard_margin_m : 0.0;
  p.clearance_m = p.floor_m + kPlanExtraClearanceM;
  p.motion_step_rad = kPlanMotionStepRad;
  p.iterations = kPlanIterations;
  if (cfg.coordination_latency_s <= 0.0)  // real time: the budget bounds the search too
    p.time_limit_s = std::max(1e-3, std::chrono::duration<double>(deadline - std::chrono::steady_clock::now()).count());
  p.seed = static_cast<std::uint32_t>(s.id * 2654435761ULL + static_cast<std::uint64_t>(s.cycle));
  if (!internal::plan_composite(p, out) || out.waypoint_count <= 0) {
    out.waypoint_count = 0;
    return false;
  }
  // Hold it long enough to follow: every segment at the slowest joint's v_max, twice over.
  double duration_s = 0.0;
  for (int k = 0; k < out.waypoint_count; ++k) {
    double segment_s = 0.0;
    for (int i = 0; i < n; ++i) {
      const std::size_t u = static_cast<std::size_t>(i);
      if (!out.path_robot[u]) continue;
      const JointVector& from = k == 0 ? s.robots[u].position : out.waypoints[static_cast<std::size_t>(k - 1)][u];
      const JointVector& to = out.waypoints[static_cast<std::size_t>(k)][u];
      const double speed = s.robots[u].speed_override > 0.0 ? s.robots[u].speed_override : 1.0;
      segment_s =
          std::max(segment_s, ((to - from).cwiseAbs().array() / (speed * impl.robots[u].v_max.array())).maxCoeff());
    }
    duration_s += segment_s;
  }
  out.leader = -1;
  out.retreat_robot = -1;
  out.hold_s = cfg.coordination_hold_s + 2.0 * duration_s;
  return true;
}

// ---- the cycle's side: noexcept, no allocation, never waits (update) ------------------------------

double Planner::Impl::request_latency_s(bool goal_request) const noexcept {
  if (!goal_request) return settings.coordination_latency_s;
  // In real time an order takes effect once the worker is done, within the budget: its rollouts assume
  // the budget.
  return settings.coordination_order_latency_s > 0.0 ? settings.coordination_order_latency_s
                                                     : settings.coordination_budget_s;
}

void Planner::Impl::reset_coordination() noexcept {
  for (CoordinationRobot& r : coordination_robots) ++r.goal_version;  // an in-flight result is stale
  Coordination& c = coordination;
  const bool pending = c.stats.pending;
  const std::uint64_t last = c.stats.last_request;
  c.active = false;
  c.waypoint_count = 0;
  c.has_incoming = false;
  c.has_offer = false;
  c.next_request_cycle = 0;
  c.order_count = 0;
  c.goal_request = settings.coordination && settings.coordination_on_goal;  // the goals are new
  c.stats = CoordinationStats{};
  c.stats.pending = pending;
  c.stats.last_request = last;
}

void Planner::Impl::take_snapshot(Snapshot& s) const noexcept {
  const int n = robot_count();
  s.cycle = cycle;
  s.robot_count = n;
  s.boosted = boosted;
  for (int i = 0; i < n; ++i) {
    const std::size_t u = static_cast<std::size_t>(i);
    const Motion& robot = robots[u];
    SnapshotRobot& r = s.robots[u];
    r.position = robot.filter.position();
    r.velocity = robot.filter.velocity();
    r.goal = robot.goal;
    r.last_valid_reference = robot.last_valid_reference;
    r.task_priority = robot.task_priority;
    r.speed_override = robot.speed_override;
    r.movable = robot.enabled && !tracking[u].fault;
    r.progress = progress[u];
    r.stalled = r.movable && !r.progress.at_goal && r.progress.stalled_s >= settings.coordination_stall_s;
    r.goal_version = coordination_robots[u].goal_version;
    r.blocking_m = blocking[u].blocking_m;
    r.obstacle_engaged = contacts[u].engaged;
    r.lookahead = lookahead[u];
  }
  for (std::size_t p = 0; p < pairs.size(); ++p) s.pair_clearance[p] = diagnostics.pairs[p].clearance_m;
}

void Planner::Impl::load_snapshot(const Snapshot& s) noexcept {
  for (int i = 0; i < s.robot_count && i < robot_count(); ++i) {
    const std::size_t u = static_cast<std::size_t>(i);
    Motion& robot = robots[u];
    const SnapshotRobot& r = s.robots[u];
    if (robot.goal != r.goal) {
      robot.goal = r.goal;
      form_goal(i);
    }
    robot.speed_override = r.speed_override;
    robot.filter.set_limits((r.speed_override > 0.0 ? r.speed_override : 1.0) * robot.v_max, robot.filter.a_max());
    robot.filter.reset(r.position, r.velocity);
    robot.reference = r.goal;
    robot.last_valid_reference = r.last_valid_reference;
    robot.task_priority = r.task_priority;
    robot.enabled = r.movable;
    Tracking& tr = tracking[u];
    tr.fault = false;
    tr.invalid = false;
    tr.synchronise = false;
    progress[u] = r.progress;
    lookahead[u] = r.lookahead;
    blocking[u].blocking_m = r.blocking_m;
    contacts[u].engaged = r.obstacle_engaged;  // after form_goal, which clears it
  }
  boosted = s.boosted;
  cycle = s.cycle;
  forget_proofs();
  coordination.active = false;
  coordination.waypoint_count = 0;
  coordination.has_incoming = false;
  coordination.has_offer = false;
}

bool Planner::Impl::result_valid(const CoordinationResult& r) const noexcept {
  const int n = robot_count();
  if (r.leader < -1 || r.leader >= n || r.retreat_robot < -1 || r.retreat_robot >= n) return false;
  if (r.order_count < 0 || r.order_count > n) return false;
  if (r.leader < 0 && r.retreat_robot < 0 && r.order_count == 0 && r.waypoint_count == 0) return false;
  for (int k = 0; k < r.order_count; ++k) {
    const int i = r.order[static_cast<std::size_t>(k)];
    if (i < 0 || i >= n) return false;
    for (int m = 0; m < k; ++m)
      if (r.order[static_cast<std::size_t>(m)] == i) return false;
  }
  if (r.leader >= 0 && r.leader == r.retreat_robot) return false;
  if (!(std::isfinite(r.hold_s) && r.hold_s > 0.0)) return false;
  const auto within_limits = [&](int robot, const JointVector& q) {
    const RobotModel& model = robots[static_cast<std::size_t>(robot)].model;
    return q.size() == model.dof() && q.allFinite() && !(q.array() < model.lower().array()).any() &&
           !(q.array() > model.upper().array()).any();
  };
  if (r.retreat_robot >= 0 && !within_limits(r.retreat_robot, r.retreat_position)) return false;
  if (r.waypoint_count < 0 || r.waypoint_count > kMaxCoordinationWaypoints) return false;
  if (r.waypoint_count > 0) {
    int members = 0;
    for (int i = 0; i < kMaxRobots; ++i) {
      if (!r.path_robot[static_cast<std::size_t>(i)]) continue;
      if (i >= n || i == r.retreat_robot) return false;
      ++members;
      for (int k = 0; k < r.waypoint_count; ++k)
        if (!within_limits(i, r.waypoints[static_cast<std::size_t>(k)][static_cast<std::size_t>(i)])) return false;
    }
    if (members == 0) return false;
  }
  return true;
}

bool Planner::Impl::result_current(const CoordinationResult& r, const Snapshot& s) const noexcept {
  if (r.request != s.id || r.request != coordination.stats.last_request || s.robot_count != robot_count()) return false;
  for (int i = 0; i < robot_count(); ++i) {
    const std::size_t u = static_cast<std::size_t>(i);
    const SnapshotRobot& sr = s.robots[u];
    const bool movable = robots[u].enabled && !tracking[u].fault;
    if (sr.goal_version != coordination_robots[u].goal_version || sr.movable != movable) return false;
    if (sr.task_priority != robots[u].task_priority) return false;  // the rollouts ranked with the old one
    // A leader or a retreat was chosen for the robots where they were; an order only ranks them, and the
    // robots are where its rollouts took them (in simulation) or near it (measured).
    const bool order_only = r.leader < 0 && r.retreat_robot < 0 && r.waypoint_count == 0;
    if (!order_only && !((robots[u].filter.position() - sr.position).cwiseAbs().maxCoeff() <= kMaxDriftRad))
      return false;
  }
  return true;
}

void Planner::Impl::apply_result(const CoordinationResult& r) noexcept {
  Coordination& c = coordination;
  c.active = true;
  c.leader = r.leader;
  c.retreat_robot = r.retreat_robot;
  if (r.retreat_robot >= 0) c.retreat_position = r.retreat_position;
  c.order_rank.fill(kMaxRobots);
  c.order_count = r.order_count;
  for (int k = 0; k < r.order_count; ++k)
    c.order_rank[static_cast<std::size_t>(r.order[static_cast<std::size_t>(k)])] = k;
  c.stats.order = r.order;
  c.waypoint_count = r.waypoint_count;
  c.waypoint = 0;
  c.waypoint_error = std::numeric_limits<double>::infinity();
  c.waypoint_progress_cycle = cycle;
  if (r.waypoint_count > 0) {
    c.path_robot = r.path_robot;
    for (int k = 0; k < r.waypoint_count; ++k)
      for (int i = 0; i < robot_count(); ++i)
        if (r.path_robot[static_cast<std::size_t>(i)])
          c.waypoints[static_cast<std::size_t>(k)][static_cast<std::size_t>(i)] =
              r.waypoints[static_cast<std::size_t>(k)][static_cast<std::size_t>(i)];
  }
  c.until_cycle = cycle + cycles_of(r.hold_s, settings.cycle_time_s);
  if (r.leader >= 0) progress[static_cast<std::size_t>(r.leader)].stalled_s = 0.0;
  boosted = -1;  // the deadlock swap starts afresh after the result
  ++c.stats.applied;
}

void Planner::Impl::end_coordination() noexcept {
  Coordination& c = coordination;
  c.active = false;
  c.order_count = 0;
  if (c.retreat_robot >= 0) progress[static_cast<std::size_t>(c.retreat_robot)] = Progress{};
  for (int i = 0; i < robot_count() && c.waypoint_count > 0; ++i)
    if (c.path_robot[static_cast<std::size_t>(i)]) progress[static_cast<std::size_t>(i)] = Progress{};
  c.waypoint_count = 0;
  c.next_request_cycle = cycle + 1;
}

bool Planner::Impl::follow_waypoints() noexcept {
  Coordination& c = coordination;
  const auto error_to = [&](int k) {
    double error = 0.0;
    for (int i = 0; i < robot_count(); ++i) {
      const std::size_t u = static_cast<std::size_t>(i);
      if (c.path_robot[u])
        error = std::max(
            error, (robots[u].filter.position() - c.waypoints[static_cast<std::size_t>(k)][u]).cwiseAbs().maxCoeff());
    }
    return error;
  };
  double error = error_to(c.waypoint);
  while (error <= kWaypointToleranceRad) {
    if (c.waypoint + 1 >= c.waypoint_count) return false;  // at the last waypoint (the goals): done
    ++c.waypoint;
    c.waypoint_error = std::numeric_limits<double>::infinity();
    error = error_to(c.waypoint);
  }
  if (error < c.waypoint_error - kWaypointProgressRad) {
    c.waypoint_error = error;
    c.waypoint_progress_cycle = cycle;
  }
  return cycle - c.waypoint_progress_cycle <=
         cycles_of(kWaypointStallFactor * settings.coordination_stall_s, settings.cycle_time_s);
}

void Planner::Impl::enforce_coordination() noexcept {
  Coordination& c = coordination;
  for (int i = 0; i < robot_count(); ++i) {
    const std::size_t u = static_cast<std::size_t>(i);
    if (c.order_count > 0) priority_inputs[u].order_rank = c.order_rank[u];
    // an order alone leaves the deadlock swap be
    if (c.leader < 0 && c.retreat_robot < 0 && c.waypoint_count == 0) continue;
    priority_inputs[u].boosted = i == c.leader;
    diagnostics.robots[u].boosted = i == c.leader;
  }
  if (c.retreat_robot >= 0) robots[static_cast<std::size_t>(c.retreat_robot)].reference = c.retreat_position;
  for (int i = 0; i < robot_count() && c.waypoint_count > 0; ++i) {
    const std::size_t u = static_cast<std::size_t>(i);
    if (c.path_robot[u]) robots[u].reference = c.waypoints[static_cast<std::size_t>(c.waypoint)][u];
  }
  c.stats.active_s += settings.cycle_time_s;
}

void Planner::Impl::coordinate(bool simulation) noexcept {
  Coordination& c = coordination;
  c.waited_s = 0.0;
  if (!settings.coordination && !c.active && !c.has_offer) return;
  CoordinationStats& st = c.stats;
  Worker* w = worker.get();

  // 1. The worker's result: taken when it is done; in simulation with a fixed latency, taken when due and
  // waited for if need be (simulated time is not wall time), never earlier: a result seen early would
  // free the worker for the next request, or time the next one, by the machine's load. update() never
  // waits.
  const bool fixed_latency = simulation && c.request_latency_s > 0.0;
  if (w != nullptr && st.pending && (!fixed_latency || cycle >= c.apply_cycle)) {
    if (fixed_latency && w->state.load(std::memory_order_acquire) != kDone) {
      const auto waiting = std::chrono::steady_clock::now();
      while (w->state.load(std::memory_order_acquire) != kDone)
        std::this_thread::sleep_for(std::chrono::microseconds(50));
      c.waited_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - waiting).count();
    }
    if (w->state.load(std::memory_order_acquire) == kDone) {
      st.pending = false;
      st.last_compute_s = w->compute_s;
      st.compute_s_total += w->compute_s;
      st.compute_s_max = std::max(st.compute_s_max, w->compute_s);
      st.over_budget += w->over_budget ? 1 : 0;
      st.plans += w->plans;
      st.plan_failures += w->plan_failures;
      if (w->unchanged) {
        ++st.unchanged;
        c.next_request_cycle = cycle + cycles_of(settings.coordination_stall_s, settings.cycle_time_s);
      } else {
        c.incoming = w->result;
        c.has_incoming = true;
      }
      w->state.store(kIdle, std::memory_order_release);
    }
  }
  // 2. A result offered from outside, or the worker's once due: applied if still valid.
  if (c.has_offer) {
    c.has_offer = false;
    if (result_valid(c.offer) && (c.offer.request == 0 || (w != nullptr && result_current(c.offer, w->request))))
      apply_result(c.offer);
    else
      ++st.discarded;
  }
  if (c.has_incoming && cycle >= c.apply_cycle) {
    c.has_incoming = false;
    if (!c.active && w != nullptr && result_valid(c.incoming) && result_current(c.incoming, w->request))
      apply_result(c.incoming);
    else
      ++st.discarded;
  }
  // 3. The result in force, until the leader rests at its goal, stalls again, cannot move, or hold_s; an
  // order until every robot in it rests at its goal or one of them stalls or cannot move; either until
  // goals change again.
  if (c.active) {
    const auto stopped = [&](int i) { return i >= 0 && robots[static_cast<std::size_t>(i)].forced_brake; };
    const auto stalled = [&](int i) {
      return progress[static_cast<std::size_t>(i)].stalled_s >= settings.coordination_stall_s;
    };
    const bool leader_done =
        c.leader >= 0 && (progress[static_cast<std::size_t>(c.leader)].at_goal || stalled(c.leader));
    bool order_done = c.order_count > 0;
    bool order_stopped = false;
    for (int i = 0; i < robot_count() && c.order_count > 0; ++i) {
      if (c.order_rank[static_cast<std::size_t>(i)] >= kMaxRobots) continue;
      order_done &= progress[static_cast<std::size_t>(i)].at_goal;
      order_stopped |= stopped(i) || stalled(i);
    }
    bool path_stopped = false;
    for (int i = 0; i < robot_count() && c.waypoint_count > 0; ++i)
      path_stopped |= c.path_robot[static_cast<std::size_t>(i)] && stopped(i);
    if (cycle >= c.until_cycle || leader_done || order_done || order_stopped || stopped(c.leader) ||
        stopped(c.retreat_robot) || path_stopped || (c.goal_request && settings.coordination_on_goal) ||
        (c.waypoint_count > 0 && !follow_waypoints()))
      end_coordination();
    else
      enforce_coordination();
  }
  // 4. A new request when goals changed or a robot has stalled (ssv only; nothing in force or in flight).
  const bool goal_request = c.goal_request && settings.coordination_on_goal;
  if (w != nullptr && settings.mode == PlannerMode::Ssv && !st.pending && !c.has_incoming && !c.active &&
      (goal_request || cycle >= c.next_request_cycle)) {
    bool stalled = goal_request;
    for (int i = 0; i < robot_count() && !stalled; ++i) {
      const std::size_t u = static_cast<std::size_t>(i);
      stalled =
          !robots[u].forced_brake && !progress[u].at_goal && progress[u].stalled_s >= settings.coordination_stall_s;
    }
    // The worker holds its mutex for a moment each time it checks for a request. In real time the cycle
    // never waits for it (the request goes out next cycle); in simulation it does, so that a request, and
    // everything after it, falls on the same cycle in every run whatever the machine's load.
    const auto lock = [&] {
      if (!simulation) return w->mutex.try_lock();
      while (!w->mutex.try_lock()) std::this_thread::yield();
      return true;
    };
    if (stalled && w->state.load(std::memory_order_acquire) == kIdle && lock()) {
      take_snapshot(w->request);
      w->request.goal_request = goal_request;
      c.goal_request = false;
      st.goal_requests += goal_request ? 1 : 0;
      w->request.id = st.last_request + 1;
      w->state.store(kRequested, std::memory_order_release);
      w->mutex.unlock();
      // In real time the worker finds the request at its next poll (within kWorkerPoll): a notify is a
      // futex system call while the worker waits, which the controller's cycle does not make (it took
      // over 10 us in 46 of 300 timed request cycles on this VM). In simulation the cycle waits for the
      // worker anyway, and the notify saves the poll's delay.
      if (simulation) w->wake.notify_one();
      st.last_request = w->request.id;
      st.pending = true;
      ++st.requests;
      c.request_latency_s = goal_request ? settings.coordination_order_latency_s : settings.coordination_latency_s;
      c.apply_cycle = cycle + cycles_of(c.request_latency_s, settings.cycle_time_s);
    }
  }
  st.active = c.active;
  st.leader = c.active ? c.leader : -1;
  st.retreat_robot = c.active ? c.retreat_robot : -1;
  st.order_count = c.active ? c.order_count : 0;
  st.waypoints = c.active ? c.waypoint_count : 0;
}

PlannerStatus Planner::offer_coordination(const CoordinationResult& result) noexcept {
  Impl& impl = *impl_;
  if (!impl.result_valid(result)) return PlannerStatus::ErrorInvalidInput;
  impl.coordination.offer = result;
  impl.coordination.has_offer = true;
  return PlannerStatus::Ok;
}

const CoordinationStats& Planner::coordination_stats() const noexcept { return impl_->coordination.stats; }

}  // namespace ssvplan
