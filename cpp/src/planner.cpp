// The planner's setup (validation, zone-border precomputation) and its real-time cycle.
#include "ssvplan/planner.hpp"

#include "ssvplan/swept_bound.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <utility>

namespace ssvplan {

namespace {

/// Progress towards the goal that resets the stall timer of deadlock resolution (m).
constexpr double kProgressM = 0.002;

std::string robot_label(const std::string& name, std::size_t index) {
  return "robot " + std::to_string(index) + (name.empty() ? "" : " '" + name + "'");
}

std::string fmt(double value) {
  std::ostringstream out;
  out << value;
  return out.str();
}

void check_joint_vector(const JointVector& q, const RobotModel& model, const std::string& label,
                        const char* field) {
  if (q.size() != model.dof())
    throw std::invalid_argument(label + ": " + field + ": expected " + std::to_string(model.dof()) +
                                " joint values, got " + std::to_string(q.size()));
  for (int j = 0; j < q.size(); ++j) {
    if (!std::isfinite(q[j]))
      throw std::invalid_argument(label + ": " + field + "[" + std::to_string(j) + "] is not finite");
    const double slack = 1e-9 * std::max(1.0, std::abs(q[j]));
    if (q[j] < model.lower()[j] - slack || q[j] > model.upper()[j] + slack)
      throw std::invalid_argument(label + ": " + field + "[" + std::to_string(j) + "] = " + fmt(q[j]) +
                                  " is outside the joint limits [" + fmt(model.lower()[j]) + ", " +
                                  fmt(model.upper()[j]) + "] of " +
                                  model.joint_names()[static_cast<std::size_t>(j)]);
  }
}

JointVector limits_or_model(const JointVector& given, const JointVector& from_model, const RobotModel& model,
                            const std::string& label, const char* field) {
  const JointVector values = given.size() == 0 ? from_model : given;
  if (values.size() != model.dof())
    throw std::invalid_argument(label + ": " + field + ": expected " + std::to_string(model.dof()) +
                                " values, got " + std::to_string(values.size()));
  for (int j = 0; j < values.size(); ++j)
    if (!(std::isfinite(values[j]) && values[j] > 0.0))
      throw std::invalid_argument(label + ": " + field + "[" + std::to_string(j) + "] must be finite and > 0, got " +
                                  fmt(values[j]) +
                                  (given.size() == 0 ? " (taken from the robot model; give it explicitly)" : ""));
  return values;
}

}  // namespace

struct Planner::Impl {
  struct Robot {
    std::string name;
    RobotModel model;
    RobotData data;       // FK of the current state
    RobotData scratch;    // IK and prediction workspace
    DynamicNonlinearFilter filter;
    DynamicNonlinearFilter predicted;  // copy of filter stepped one cycle ahead
    // Guard: the state before this cycle's step, the stepped state, and the joint box of an interval.
    DynamicNonlinearFilter before;
    DynamicNonlinearFilter candidate;
    JointVector box_lo{};
    JointVector box_hi{};
    JointVector box_centre{};
    JointVector box_half{};
    std::array<Capsule, kMaxCapsules> inflated{};
    std::array<double, kMaxCapsules> sweep{};
    int checked_count{0};
    // Goal blocking: the checked capsules at the goal and how far they intrude into the others' paths.
    std::array<Capsule, kMaxCapsules> goal_capsules{};
    double goal_blocking_m{0.0};
    JointVector start{};
    JointVector goal{};
    JointVector reference{};
    JointVector last_valid_reference{};
    JointVector via{};
    JointVector zero{};
    Eigen::Vector3d goal_position{Eigen::Vector3d::Zero()};
    Eigen::Vector3d displacement{Eigen::Vector3d::Zero()};
    int task_priority{0};
    int fixed_rank{0};
    // Zone blocking.
    bool needs_zone{false};
    bool zone_done{false};
    bool entered_zone{false};
    JointVector zone_border{};
    // Brake-aware activation: the checked capsules of the previous cycle and their extrapolation.
    std::array<Capsule, kMaxCapsules> previous_checked{};
    std::array<Capsule, kMaxCapsules> extrapolated{};
    bool has_previous{false};
    // Deadlock resolution: progress towards the goal.
    double best_goal_distance{std::numeric_limits<double>::infinity()};
    double stalled_s{0.0};
    bool at_goal{false};

    Robot(PlannerRobot&& setup, const JointVector& v_max, const JointVector& a_max, double ts, bool sync)
        : name(std::move(setup.name)),
          model(std::move(setup.model)),
          data(model),
          scratch(model),
          filter(v_max, a_max, ts, sync),
          predicted(filter),
          before(filter),
          candidate(filter),
          start(setup.start),
          goal(setup.goal),
          reference(setup.goal),
          last_valid_reference(setup.goal),
          via(setup.start),
          zero(JointVector::Zero(setup.start.size())),
          task_priority(setup.task_priority),
          zone_border(setup.start) {
      for (int i = 0; i < model.capsule_count(); ++i) checked_count += model.capsule_checked(i) ? 1 : 0;
      box_lo = box_hi = box_centre = box_half = start;
    }

    /// Joint position at guard time index n: -1 before this cycle's step, 0 after it, n > 0 after n
    /// cycles of braking from the stepped state.
    double guarded_position(int j, int n) const noexcept {
      if (n < 0) return before.position()[j];
      return brake_axis_position(filter.position()[j], filter.velocity()[j], filter.cycle_time_s(),
                                 filter.a_max()[j], n);
    }

    int brake_cycles() const noexcept {
      int cycles = 0;
      for (int j = 0; j < filter.dof(); ++j)
        cycles = std::max(cycles, brake_axis_cycles(filter.velocity()[j], filter.cycle_time_s(), filter.a_max()[j]));
      return cycles;
    }

    /// The joint box of the guarded motion over [n0, n1] (n0 >= -1): braking is monotone in every joint,
    /// so its end points bound it; the step itself may turn round (its velocity changes sign), and its
    /// extreme then joins the box.
    void motion_box(int n0, int n1) noexcept {
      for (int j = 0; j < filter.dof(); ++j) {
        const double x0 = guarded_position(j, n0);
        const double x1 = guarded_position(j, n1);
        double lo = std::min(x0, x1);
        double hi = std::max(x0, x1);
        if (n0 < 0) {
          const double q0 = before.position()[j];
          const double v0 = before.velocity()[j];
          const double v1 = filter.velocity()[j];
          const double q1 = filter.position()[j];
          lo = std::min(lo, q1);
          hi = std::max(hi, q1);
          if (v0 * v1 < 0.0) {
            const double turn = q0 + 0.5 * v0 * (filter.cycle_time_s() * v0 / (v0 - v1));
            lo = std::min(lo, turn);
            hi = std::max(hi, turn);
          }
        }
        box_lo[j] = lo;
        box_hi[j] = hi;
      }
    }

    /// Swept bound of every checked capsule over the current box, from the current state (its FK is data):
    /// the bound holds from any point of the box, with the distances to the box's far faces.
    void sweep_from_current() noexcept {
      box_half = (box_hi - before.position()).cwiseMax(before.position() - box_lo);
      for (int k = 0; k < checked_count; ++k)
        sweep[static_cast<std::size_t>(k)] = capsule_sweep_bound(model, data, data.checked_capsule_index(k), box_half);
    }

    /// FK at the centre of the current box and every checked capsule inflated by its swept bound.
    void inflate_box() noexcept {
      box_centre = 0.5 * (box_lo + box_hi);
      box_half = 0.5 * (box_hi - box_lo);
      forward_kinematics(model, scratch, box_centre);
      for (int k = 0; k < checked_count; ++k) {
        Capsule c = scratch.checked_capsules()[k];
        c.radius += capsule_sweep_bound(model, scratch, scratch.checked_capsule_index(k), box_half);
        inflated[static_cast<std::size_t>(k)] = c;
      }
    }
  };

  PlannerSettings settings;
  std::vector<Robot> robots;
  std::vector<std::pair<int, int>> pairs;
  std::vector<double> pair_clearances;  // pairs x kMaxCapsules^2
  CycleDiagnostics diagnostics;
  std::array<PriorityInput, kMaxRobots> priority_inputs{};
  std::array<int, kMaxRobots> rank{};
  int zone_holder{-1};
  int boosted{-1};  // deadlock resolution: the robot that ranks first, or -1
  std::int64_t cycle{0};

  /// l = k |d_act - clearance| for a conflicting pair, with the worse of the current and the lookahead
  /// clearance, capped at max_via_length_m.
  double via_length_of(const PairDiagnostics& pd) const noexcept {
    return std::min(settings.max_via_length_m,
                    via_length(settings.via_gain, settings.activation_margin_m,
                               std::min(pd.clearance_m, pd.lookahead_clearance_m)));
  }

  bool ik_to_displaced(Robot& robot, RobotDiagnostics& diag) noexcept {
    Eigen::Isometry3d target = robot.data.tool_pose();
    target.translation() += robot.displacement;
    diag.via_point = target.translation();
    const IkResult ik = inverse_kinematics(robot.model, robot.scratch, target, robot.filter.position(),
                                           robot.via, settings.ik);
    diag.ik_status = ik.status;
    diag.ik_iterations += ik.iterations;
    if (ik.status == IkStatus::Converged) {
      robot.reference = robot.via;
      robot.last_valid_reference = robot.via;
      return true;
    }
    robot.reference = robot.last_valid_reference;
    return false;
  }

  void plan_ssv(bool& ik_failed) noexcept {
    const int n = static_cast<int>(robots.size());
    // First pass: the lower-priority robot of every conflicting pair yields along tau.
    for (std::size_t p = 0; p < pairs.size(); ++p) {
      PairDiagnostics& pd = diagnostics.pairs[p];
      if (!pd.conflict) continue;
      const int a = pairs[p].first;
      const int b = pairs[p].second;
      const bool a_higher = rank[static_cast<std::size_t>(a)] < rank[static_cast<std::size_t>(b)];
      const int low = a_higher ? b : a;
      const Eigen::Vector3d tau_low = low == a ? pd.direction : Eigen::Vector3d(-pd.direction);
      const double l = via_length_of(pd);
      Robot& yielding = robots[static_cast<std::size_t>(low)];
      yielding.displacement += l * tau_low;
      if (settings.slide_length_m > 0.0) {
        // Slide past the other robot towards the goal: the part of the goal direction across tau.
        const Eigen::Vector3d to_goal = yielding.goal_position - yielding.data.tool_pose().translation();
        const Eigen::Vector3d across = to_goal - to_goal.dot(tau_low) * tau_low;
        const double length = across.norm();
        if (length > 1e-9) yielding.displacement += std::min(settings.slide_length_m, length) / length * across;
      }
      diagnostics.robots[static_cast<std::size_t>(low)].yielded = true;
      diagnostics.robots[static_cast<std::size_t>(low)].modified = true;
    }
    for (int i = 0; i < n; ++i) {
      Robot& robot = robots[static_cast<std::size_t>(i)];
      if (diagnostics.robots[static_cast<std::size_t>(i)].modified)
        ik_failed |= !ik_to_displaced(robot, diagnostics.robots[static_cast<std::size_t>(i)]);
    }
    if (!settings.predict_both_modify) return;

    // Prediction: every robot one cycle ahead on its current reference (copies of the filters).
    bool any_conflict = false;
    for (const PairDiagnostics& pd : diagnostics.pairs) any_conflict |= pd.conflict;
    if (!any_conflict) return;
    for (Robot& robot : robots) {
      robot.predicted = robot.filter;
      robot.predicted.step(robot.reference, robot.zero);
      forward_kinematics(robot.model, robot.scratch, robot.predicted.position());
    }
    std::array<bool, kMaxRobots> modify_again{};
    for (std::size_t p = 0; p < pairs.size(); ++p) {
      PairDiagnostics& pd = diagnostics.pairs[p];
      if (!pd.conflict) continue;
      const int a = pairs[p].first;
      const int b = pairs[p].second;
      const RobotData& da = robots[static_cast<std::size_t>(a)].scratch;
      const RobotData& db = robots[static_cast<std::size_t>(b)].scratch;
      ClearanceResult predicted;
      if (min_clearance(da.checked_capsules(), static_cast<std::size_t>(da.checked_capsule_count()),
                        db.checked_capsules(), static_cast<std::size_t>(db.checked_capsule_count()),
                        predicted) != Result::Ok)
        continue;
      pd.predicted_clearance_m = predicted.clearance;
      // B's modification is enough while it opens the gap; A modifies too only if the gap would not grow.
      if (!(predicted.clearance < std::min(settings.activation_margin_m, pd.clearance_m))) continue;
      const bool a_higher = rank[static_cast<std::size_t>(a)] < rank[static_cast<std::size_t>(b)];
      const int high = a_higher ? a : b;
      const Eigen::Vector3d tau_high = high == a ? pd.direction : Eigen::Vector3d(-pd.direction);
      const double l = via_length_of(pd);
      robots[static_cast<std::size_t>(high)].displacement += l * tau_high;
      pd.both_modify = true;
      modify_again[static_cast<std::size_t>(high)] = true;
    }
    for (int i = 0; i < n; ++i) {
      if (!modify_again[static_cast<std::size_t>(i)]) continue;
      RobotDiagnostics& rd = diagnostics.robots[static_cast<std::size_t>(i)];
      rd.modified = true;
      ik_failed |= !ik_to_displaced(robots[static_cast<std::size_t>(i)], rd);
    }
  }

  void plan_stop_and_wait() noexcept {
    for (std::size_t p = 0; p < pairs.size(); ++p) {
      if (!diagnostics.pairs[p].conflict) continue;
      const int a = pairs[p].first;
      const int b = pairs[p].second;
      const int low = rank[static_cast<std::size_t>(a)] < rank[static_cast<std::size_t>(b)] ? b : a;
      diagnostics.robots[static_cast<std::size_t>(low)].waiting = true;
    }
    for (std::size_t i = 0; i < robots.size(); ++i) {
      if (!diagnostics.robots[i].waiting) continue;
      Robot& robot = robots[i];
      robot.reference = stopping_point(robot.filter.position(), robot.filter.velocity(), robot.filter.a_max())
                            .cwiseMax(robot.model.lower())
                            .cwiseMin(robot.model.upper());
    }
  }

  void plan_zone_blocking() noexcept {
    const int n = static_cast<int>(robots.size());
    std::array<bool, kMaxRobots> in_zone{};
    for (int i = 0; i < n; ++i) {
      Robot& robot = robots[static_cast<std::size_t>(i)];
      in_zone[static_cast<std::size_t>(i)] =
          capsules_in_zone(robot.data.checked_capsules(), robot.data.checked_capsule_count(), settings.zone);
      if (in_zone[static_cast<std::size_t>(i)]) robot.entered_zone = true;
    }
    if (zone_holder >= 0) {
      Robot& holder = robots[static_cast<std::size_t>(zone_holder)];
      const bool at_goal = holder.filter.status() == FilterStatus::Arrived && holder.filter.position() == holder.goal;
      // Released once it has passed through, or once it rests at a goal outside the zone. A robot that
      // rests at its goal inside the zone keeps it: letting another robot in next to it is what zone
      // blocking exists to prevent, so the others wait (a deadlock the task suite reports).
      if (!in_zone[static_cast<std::size_t>(zone_holder)] && (holder.entered_zone || at_goal)) {
        holder.zone_done = true;
        zone_holder = -1;
      }
    }
    if (zone_holder < 0) {
      // Robots already inside go first, then the priority order.
      int best = -1;
      for (int i = 0; i < n; ++i) {
        const Robot& robot = robots[static_cast<std::size_t>(i)];
        if (!robot.needs_zone || robot.zone_done) continue;
        if (best < 0) {
          best = i;
          continue;
        }
        const bool inside_i = in_zone[static_cast<std::size_t>(i)];
        const bool inside_best = in_zone[static_cast<std::size_t>(best)];
        if ((inside_i && !inside_best) ||
            (inside_i == inside_best && rank[static_cast<std::size_t>(i)] < rank[static_cast<std::size_t>(best)]))
          best = i;
      }
      if (best >= 0) {
        zone_holder = best;
        robots[static_cast<std::size_t>(best)].entered_zone = in_zone[static_cast<std::size_t>(best)];
      }
    }
    for (int i = 0; i < n; ++i) {
      Robot& robot = robots[static_cast<std::size_t>(i)];
      RobotDiagnostics& rd = diagnostics.robots[static_cast<std::size_t>(i)];
      rd.holds_zone = i == zone_holder;
      if (i != zone_holder && robot.needs_zone && !robot.zone_done) {
        robot.reference = robot.zone_border;
        rd.waiting = true;
      }
    }
  }

  /// Whether robots a and b, each in its current filter state (stepped or braking), can both brake to rest
  /// from it without coming closer than guard_margin_m, this cycle's step included. Depth-first over time
  /// intervals: an interval whose inflated clearance is too small is halved, down to single cycles.
  bool pair_safe(std::size_t pair, int& evaluations) noexcept {
    const auto [a, b] = pairs[pair];
    Robot& ra = robots[static_cast<std::size_t>(a)];
    Robot& rb = robots[static_cast<std::size_t>(b)];
    if (ra.checked_count == 0 || rb.checked_count == 0) return true;  // nothing of theirs can meet
    const int last = std::max({ra.brake_cycles(), rb.brake_cycles(), 0});
    // First, without FK: the whole motion's box around the current state, whose FK (data) and capsule
    // clearances (pair_clearances) this cycle has already computed. Enough whenever the robots are far
    // apart for their speeds.
    ra.motion_box(-1, last);
    rb.motion_box(-1, last);
    ra.sweep_from_current();
    rb.sweep_from_current();
    const double* matrix = pair_clearances.data() + pair * kMaxCapsules * kMaxCapsules;
    double worst = std::numeric_limits<double>::infinity();
    for (int k = 0; k < ra.checked_count; ++k)
      for (int l = 0; l < rb.checked_count; ++l)
        worst = std::min(worst, matrix[k * rb.checked_count + l] - ra.sweep[static_cast<std::size_t>(k)] -
                                    rb.sweep[static_cast<std::size_t>(l)]);
    if (worst >= settings.guard_margin_m) return true;
    // Every evaluation pops one interval and pushes at most two: the stack grows by one per evaluation.
    std::array<std::pair<int, int>, kMaxGuardEvaluations + 1> stack{};
    std::size_t top = 0;
    stack[top++] = {-1, last};
    int used = 0;
    while (top > 0) {
      const auto [n0, n1] = stack[--top];
      if (used >= settings.guard_max_evaluations) {
        evaluations += used;
        return false;
      }
      ++used;
      ra.motion_box(n0, n1);
      rb.motion_box(n0, n1);
      ra.inflate_box();
      rb.inflate_box();
      ClearanceResult result;
      if (min_clearance(ra.inflated.data(), static_cast<std::size_t>(ra.checked_count), rb.inflated.data(),
                        static_cast<std::size_t>(rb.checked_count), result) != Result::Ok) {
        evaluations += used;
        return false;  // cannot happen for finite states; if it did, braking is the safe answer
      }
      if (result.clearance >= settings.guard_margin_m) continue;
      if (n1 - n0 <= 1 || top + 2 > stack.size()) {
        evaluations += used;
        return false;
      }
      // Split where half of the interval's braking travel is done, not half of its time: braking slows
      // down, so a time halving leaves 3/4 of the travel in the first half, which then fails again.
      const double r0 = static_cast<double>(last - n0);
      const double r1 = static_cast<double>(last - n1);
      const int mid = std::clamp(static_cast<int>(std::lround(last - std::sqrt(0.5 * (r0 * r0 + r1 * r1)))),
                                 n0 + 1, n1 - 1);
      stack[top++] = {mid, n1};
      stack[top++] = {n0, mid};  // the earlier half first: a failure is likelier soon
    }
    evaluations += used;
    return true;
  }

  void brake(int i, std::array<bool, kMaxRobots>& braking) noexcept {
    Robot& robot = robots[static_cast<std::size_t>(i)];
    robot.filter = robot.before;
    robot.filter.brake();
    braking[static_cast<std::size_t>(i)] = true;
  }

  /// Replaces unsafe steps by braking until every pair is verified safe, or brakes on both sides (which
  /// the previous cycle's check made safe). Decisions only add braking robots, and a pair is checked again
  /// only when one of its robots changed to braking since, so this ends after at most n changes.
  void guard(std::array<bool, kMaxRobots>& braking) noexcept {
    int evaluations = 0;
    std::array<bool, kMaxRobotPairs> verified{};
    const auto start_braking = [&](int i, std::size_t pair) {
      brake(i, braking);
      for (std::size_t q = 0; q < pairs.size(); ++q)
        if (q != pair && (pairs[q].first == i || pairs[q].second == i)) verified[q] = false;
    };
    for (bool changed = true; changed;) {
      changed = false;
      for (std::size_t p = 0; p < pairs.size(); ++p) {
        if (verified[p]) continue;
        verified[p] = true;
        const auto [a, b] = pairs[p];
        const bool brake_a = braking[static_cast<std::size_t>(a)];
        const bool brake_b = braking[static_cast<std::size_t>(b)];
        if ((brake_a && brake_b) || pair_safe(p, evaluations)) continue;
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
        Robot& rh = robots[static_cast<std::size_t>(high)];
        rh.candidate = rh.filter;
        brake(high, braking);
        if (pair_safe(p, evaluations)) {
          start_braking(high, p);  // already braking: only the other pairs of `high` are checked again
          continue;
        }
        rh.filter = rh.candidate;
        braking[static_cast<std::size_t>(high)] = false;
        start_braking(low, p);
        if (pair_safe(p, evaluations)) continue;
        start_braking(high, p);
      }
    }
    diagnostics.guard_evaluations = evaluations;
  }

  /// Goal blocking (PriorityRule::TaskThenGoalBlockingThenGoalDistance): every robot moved on its own from
  /// its current state to its goal (a copy of its filter, at most zone_precompute_max_cycles cycles),
  /// against every other robot resting at its goal. Bounded cost: per simulated cycle one FK and one
  /// clearance query per other robot; a 1 s move at Ts = 4 ms takes about 0.2 ms for two robots.
  void compute_goal_blocking() noexcept {
    for (Robot& robot : robots) {
      forward_kinematics(robot.model, robot.scratch, robot.goal);
      std::copy(robot.scratch.checked_capsules(), robot.scratch.checked_capsules() + robot.checked_count,
                robot.goal_capsules.begin());
      robot.goal_blocking_m = 0.0;
    }
    for (std::size_t j = 0; j < robots.size(); ++j) {
      Robot& mover = robots[j];
      DynamicNonlinearFilter& sim = mover.predicted;
      sim = mover.filter;
      for (int k = 0; k <= settings.zone_precompute_max_cycles; ++k) {
        forward_kinematics(mover.model, mover.scratch, sim.position());
        for (std::size_t i = 0; i < robots.size(); ++i) {
          if (i == j) continue;
          Robot& resting = robots[i];
          ClearanceResult c;
          if (min_clearance(resting.goal_capsules.data(), static_cast<std::size_t>(resting.checked_count),
                            mover.scratch.checked_capsules(), static_cast<std::size_t>(mover.checked_count),
                            c) == Result::Ok)
            resting.goal_blocking_m =
                std::max(resting.goal_blocking_m, settings.activation_margin_m - c.clearance);
        }
        if (sim.status() == FilterStatus::Arrived && sim.position() == mover.goal) break;
        sim.step(mover.goal, mover.zero);
      }
    }
  }

  void precompute_zone_borders() {
    for (Robot& robot : robots) {
      robot.needs_zone = false;
      robot.zone_done = false;
      robot.entered_zone = false;
      robot.zone_border = robot.start;
      DynamicNonlinearFilter sim = robot.filter;
      sim.reset(robot.start);
      JointVector previous = robot.start;
      for (int k = 0; k <= settings.zone_precompute_max_cycles; ++k) {
        forward_kinematics(robot.model, robot.scratch, sim.position());
        if (capsules_in_zone(robot.scratch.checked_capsules(), robot.scratch.checked_capsule_count(),
                             settings.zone)) {
          robot.needs_zone = true;
          robot.zone_border = k == 0 ? robot.start : previous;
          break;
        }
        if (sim.status() == FilterStatus::Arrived && sim.position() == robot.goal) break;
        previous = sim.position();
        sim.step(robot.goal, robot.zero);
      }
    }
  }
};

Planner::Planner(std::vector<PlannerRobot> robots, PlannerSettings settings) : impl_(std::make_unique<Impl>()) {
  if (robots.empty()) throw std::invalid_argument("planner: expected at least one robot, got none");
  if (robots.size() > static_cast<std::size_t>(kMaxRobots))
    throw std::invalid_argument("planner: at most " + std::to_string(kMaxRobots) + " robots, got " +
                                std::to_string(robots.size()));
  if (!(std::isfinite(settings.cycle_time_s) && settings.cycle_time_s > 0.0))
    throw std::invalid_argument("planner: cycle_time_s must be finite and > 0, got " + fmt(settings.cycle_time_s));
  if (!(std::isfinite(settings.activation_margin_m) && settings.activation_margin_m >= 0.0))
    throw std::invalid_argument("planner: activation_margin_m must be finite and >= 0, got " +
                                fmt(settings.activation_margin_m));
  if (!(std::isfinite(settings.lookahead_s) && settings.lookahead_s >= 0.0))
    throw std::invalid_argument("planner: lookahead_s must be finite and >= 0, got " + fmt(settings.lookahead_s));
  if (!(std::isfinite(settings.deadlock_swap_s) && settings.deadlock_swap_s >= 0.0))
    throw std::invalid_argument("planner: deadlock_swap_s must be finite and >= 0, got " +
                                fmt(settings.deadlock_swap_s));
  if (!(settings.max_via_length_m > 0.0))
    throw std::invalid_argument("planner: max_via_length_m must be > 0 (infinity: no cap), got " +
                                fmt(settings.max_via_length_m));
  if (!(std::isfinite(settings.via_gain) && settings.via_gain > 0.0))
    throw std::invalid_argument("planner: via_gain must be finite and > 0, got " + fmt(settings.via_gain));
  if (!(std::isfinite(settings.slide_length_m) && settings.slide_length_m >= 0.0))
    throw std::invalid_argument("planner: slide_length_m must be finite and >= 0, got " +
                                fmt(settings.slide_length_m));
  if (!(std::isfinite(settings.guard_margin_m) && settings.guard_margin_m >= 0.0))
    throw std::invalid_argument("planner: guard_margin_m must be finite and >= 0, got " +
                                fmt(settings.guard_margin_m));
  if (settings.guard && (settings.mode == PlannerMode::Ssv || settings.mode == PlannerMode::StopAndWait) &&
      !(settings.guard_margin_m < settings.activation_margin_m))
    throw std::invalid_argument("planner: with the guard, guard_margin_m (" + fmt(settings.guard_margin_m) +
                                ") must be below activation_margin_m (" + fmt(settings.activation_margin_m) +
                                "): else the guard stops the robots before mode " + to_string(settings.mode) +
                                " reacts, and they wait for ever");
  if (settings.guard_max_evaluations < 1 || settings.guard_max_evaluations > kMaxGuardEvaluations)
    throw std::invalid_argument("planner: guard_max_evaluations must be in 1.." +
                                std::to_string(kMaxGuardEvaluations) + ", got " +
                                std::to_string(settings.guard_max_evaluations));
  if (settings.ik.max_iterations < 1)
    throw std::invalid_argument("planner: ik.max_iterations must be >= 1, got " +
                                std::to_string(settings.ik.max_iterations));
  if (settings.mode == PlannerMode::ZoneBlocking && !settings.zone.valid())
    throw std::invalid_argument("planner: mode zone_blocking needs a zone box with finite min <= max");
  const std::size_t n = robots.size();
  if (settings.priority_rule == PriorityRule::Fixed) {
    std::vector<bool> seen(n, false);
    if (settings.fixed_order.size() != n)
      throw std::invalid_argument("planner: fixed_order must list every robot index once (" + std::to_string(n) +
                                  " robots), got " + std::to_string(settings.fixed_order.size()) + " entries");
    for (int index : settings.fixed_order) {
      if (index < 0 || static_cast<std::size_t>(index) >= n || seen[static_cast<std::size_t>(index)])
        throw std::invalid_argument("planner: fixed_order must be a permutation of 0.." + std::to_string(n - 1) +
                                    ", got index " + std::to_string(index) + " out of range or repeated");
      seen[static_cast<std::size_t>(index)] = true;
    }
  }

  Impl& impl = *impl_;
  impl.robots.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    PlannerRobot& setup = robots[i];
    const std::string label = robot_label(setup.name, i);
    check_joint_vector(setup.start, setup.model, label, "start");
    check_joint_vector(setup.goal, setup.model, label, "goal");
    const JointVector v_max = limits_or_model(setup.v_max, setup.model.v_max(), setup.model, label, "v_max");
    const JointVector a_max = limits_or_model(setup.a_max, setup.model.a_max(), setup.model, label, "a_max");
    if (settings.guard)
      for (int j = 0; j < v_max.size(); ++j)
        if (v_max[j] / (a_max[j] * settings.cycle_time_s) >= static_cast<double>(kMaxBrakeCycles - 1))
          throw std::invalid_argument(label + ": braking joint " + std::to_string(j) + " from v_max takes more than " +
                                      std::to_string(kMaxBrakeCycles - 1) +
                                      " cycles (v_max / (a_max cycle_time_s)), beyond what the guard can check");
    impl.robots.emplace_back(std::move(setup), v_max, a_max, settings.cycle_time_s, settings.synchronized);
  }
  if (settings.priority_rule == PriorityRule::Fixed)
    for (std::size_t r = 0; r < n; ++r)
      impl.robots[static_cast<std::size_t>(settings.fixed_order[r])].fixed_rank = static_cast<int>(r);
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = i + 1; j < n; ++j) impl.pairs.emplace_back(static_cast<int>(i), static_cast<int>(j));
  impl.pair_clearances.assign(impl.pairs.size() * kMaxCapsules * kMaxCapsules,
                              std::numeric_limits<double>::infinity());
  impl.settings = std::move(settings);
  for (Impl::Robot& robot : impl.robots) {
    forward_kinematics(robot.model, robot.scratch, robot.goal);
    robot.goal_position = robot.scratch.tool_pose().translation();
  }
  if (impl.settings.mode == PlannerMode::ZoneBlocking) impl.precompute_zone_borders();
  if (impl.settings.guard) {
    // The guard keeps the margin by induction from the start: robots that start closer could only brake,
    // that is stay, for ever.
    for (Impl::Robot& robot : impl.robots) forward_kinematics(robot.model, robot.data, robot.start);
    for (const auto& [a, b] : impl.pairs) {
      const RobotData& da = impl.robots[static_cast<std::size_t>(a)].data;
      const RobotData& db = impl.robots[static_cast<std::size_t>(b)].data;
      ClearanceResult start;
      if (min_clearance(da.checked_capsules(), static_cast<std::size_t>(da.checked_capsule_count()),
                        db.checked_capsules(), static_cast<std::size_t>(db.checked_capsule_count()), start) ==
              Result::Ok &&
          !(start.clearance >= impl.settings.guard_margin_m))
        throw std::invalid_argument(
            "planner: with the guard, " + robot_label(impl.robots[static_cast<std::size_t>(a)].name, a) + " and " +
            robot_label(impl.robots[static_cast<std::size_t>(b)].name, b) + " start " + fmt(start.clearance) +
            " m apart, closer than guard_margin_m (" + fmt(impl.settings.guard_margin_m) +
            "): the guard could only hold them there");
    }
  }
  reset();
}

Planner::~Planner() = default;
Planner::Planner(Planner&&) noexcept = default;
Planner& Planner::operator=(Planner&&) noexcept = default;

void Planner::reset() noexcept {
  Impl& impl = *impl_;
  for (Impl::Robot& robot : impl.robots) {
    robot.filter.reset(robot.start);
    robot.reference = robot.goal;
    robot.last_valid_reference = robot.goal;
    robot.zone_done = false;
    robot.entered_zone = false;
    robot.has_previous = false;
    robot.best_goal_distance = std::numeric_limits<double>::infinity();
    robot.stalled_s = 0.0;
    robot.at_goal = false;
  }
  impl.zone_holder = -1;
  impl.boosted = -1;
  impl.cycle = 0;
  impl.diagnostics = CycleDiagnostics{};
  impl.diagnostics.robot_count = static_cast<int>(impl.robots.size());
  impl.diagnostics.pair_count = static_cast<int>(impl.pairs.size());
  if (impl.settings.priority_rule == PriorityRule::TaskThenGoalBlockingThenGoalDistance) impl.compute_goal_blocking();
  update_kinematics();
}

void Planner::update_kinematics() noexcept {
  for (Impl::Robot& robot : impl_->robots) forward_kinematics(robot.model, robot.data, robot.filter.position());
}

PlannerStatus Planner::set_goal(int robot, const JointVector& goal) noexcept {
  Impl& impl = *impl_;
  if (robot < 0 || robot >= robot_count()) return PlannerStatus::ErrorInvalidInput;
  Impl::Robot& r = impl.robots[static_cast<std::size_t>(robot)];
  if (goal.size() != r.model.dof() || !goal.allFinite() || (goal.array() < r.model.lower().array()).any() ||
      (goal.array() > r.model.upper().array()).any())
    return PlannerStatus::ErrorInvalidInput;
  r.goal = goal;
  r.last_valid_reference = goal;
  forward_kinematics(r.model, r.scratch, goal);
  r.goal_position = r.scratch.tool_pose().translation();
  // A new goal in zone-blocking mode: conservatively ask for the zone again, waiting where it is.
  r.needs_zone = impl.settings.mode == PlannerMode::ZoneBlocking;
  r.zone_done = false;
  r.entered_zone = false;
  r.zone_border = r.filter.position();
  if (impl.settings.priority_rule == PriorityRule::TaskThenGoalBlockingThenGoalDistance) impl.compute_goal_blocking();
  return PlannerStatus::Ok;
}

PlannerStatus Planner::step() noexcept {
  const auto started = std::chrono::steady_clock::now();
  Impl& impl = *impl_;
  CycleDiagnostics& diag = impl.diagnostics;
  const int n = static_cast<int>(impl.robots.size());
  const PlannerSettings& settings = impl.settings;

  // 1. Forward kinematics of the current state.
  for (int i = 0; i < n; ++i) {
    Impl::Robot& robot = impl.robots[static_cast<std::size_t>(i)];
    if (forward_kinematics(robot.model, robot.data, robot.filter.position()) != Result::Ok) {
      diag.status = PlannerStatus::ErrorInvalidInput;
      return diag.status;
    }
    if (settings.lookahead_s > 0.0) {
      const double gain = settings.lookahead_s / settings.cycle_time_s;
      for (int k = 0; k < robot.data.checked_capsule_count(); ++k) {
        const Capsule& now = robot.data.checked_capsules()[k];
        Capsule& ahead = robot.extrapolated[static_cast<std::size_t>(k)];
        ahead = now;
        if (robot.has_previous) {
          const Capsule& before = robot.previous_checked[static_cast<std::size_t>(k)];
          ahead.p0 = now.p0 + gain * (now.p0 - before.p0);
          ahead.p1 = now.p1 + gain * (now.p1 - before.p1);
        }
        robot.previous_checked[static_cast<std::size_t>(k)] = now;
      }
      robot.has_previous = true;
    }
    RobotDiagnostics& rd = diag.robots[static_cast<std::size_t>(i)];
    rd = RobotDiagnostics{};
    rd.goal_distance_m = (robot.data.tool_pose().translation() - robot.goal_position).norm();
    robot.reference = robot.goal;
    robot.displacement.setZero();
    if (robot.at_goal || rd.goal_distance_m < robot.best_goal_distance - kProgressM) {
      robot.best_goal_distance = rd.goal_distance_m;
      robot.stalled_s = 0.0;
    } else {
      robot.stalled_s += settings.cycle_time_s;
    }
    rd.stalled_s = robot.stalled_s;
    rd.goal_blocking_m = robot.goal_blocking_m;
    impl.priority_inputs[static_cast<std::size_t>(i)] = {robot.task_priority, rd.goal_distance_m, robot.fixed_rank,
                                                         false, robot.goal_blocking_m};
  }

  // Deadlock resolution: one robot at a time ranks first, from the moment it has stalled for
  // deadlock_swap_s until it rests at its goal; if it stalls for as long again even so, it gives way.
  if (settings.deadlock_swap_s > 0.0) {
    if (impl.boosted >= 0) {
      Impl::Robot& boosted = impl.robots[static_cast<std::size_t>(impl.boosted)];
      if (boosted.at_goal || boosted.stalled_s > 2.0 * settings.deadlock_swap_s) {
        boosted.stalled_s = 0.0;
        impl.boosted = -1;
      }
    }
    if (impl.boosted < 0) {
      double longest = settings.deadlock_swap_s;
      for (int i = 0; i < n; ++i) {
        const double stalled = impl.robots[static_cast<std::size_t>(i)].stalled_s;
        if (stalled > longest) {
          longest = stalled;
          impl.boosted = i;
        }
      }
      if (impl.boosted >= 0) impl.robots[static_cast<std::size_t>(impl.boosted)].stalled_s = 0.0;
    }
    if (impl.boosted >= 0) {
      impl.priority_inputs[static_cast<std::size_t>(impl.boosted)].boosted = true;
      diag.robots[static_cast<std::size_t>(impl.boosted)].boosted = true;
    }
  }

  // 2. Clearance of every robot pair.
  diag.min_clearance_m = std::numeric_limits<double>::infinity();
  bool any_conflict = false;
  for (std::size_t p = 0; p < impl.pairs.size(); ++p) {
    const auto [a, b] = impl.pairs[p];
    const RobotData& da = impl.robots[static_cast<std::size_t>(a)].data;
    const RobotData& db = impl.robots[static_cast<std::size_t>(b)].data;
    PairDiagnostics& pd = diag.pairs[p];
    pd = PairDiagnostics{};
    pd.robot_a = a;
    pd.robot_b = b;
    ClearanceResult result;
    double* matrix = impl.pair_clearances.data() + p * kMaxCapsules * kMaxCapsules;
    if (min_clearance(da.checked_capsules(), static_cast<std::size_t>(da.checked_capsule_count()),
                      db.checked_capsules(), static_cast<std::size_t>(db.checked_capsule_count()), result,
                      matrix) != Result::Ok) {
      // A robot without checked capsules never conflicts. Anything else (non-finite capsules) must not
      // leave the last cycle's clearances for the guard's first check.
      std::fill(matrix, matrix + kMaxCapsules * kMaxCapsules, -std::numeric_limits<double>::infinity());
      continue;
    }
    pd.clearance_m = result.clearance;
    pd.capsule_a = da.checked_capsule_index(result.index_a);
    pd.capsule_b = db.checked_capsule_index(result.index_b);
    pd.point_a = result.point_a;
    pd.point_b = result.point_b;
    pd.direction = result.direction;
    pd.conflict = result.clearance < settings.activation_margin_m;
    if (settings.lookahead_s > 0.0) {
      ClearanceResult ahead;
      const Impl::Robot& ra = impl.robots[static_cast<std::size_t>(a)];
      const Impl::Robot& rb = impl.robots[static_cast<std::size_t>(b)];
      if (min_clearance(ra.extrapolated.data(), static_cast<std::size_t>(da.checked_capsule_count()),
                        rb.extrapolated.data(), static_cast<std::size_t>(db.checked_capsule_count()), ahead) ==
          Result::Ok) {
        pd.lookahead_clearance_m = ahead.clearance;
        pd.conflict = pd.conflict || ahead.clearance < settings.activation_margin_m;
      }
    }
    any_conflict |= pd.conflict;
    diag.min_clearance_m = std::min(diag.min_clearance_m, result.clearance);
  }

  // 3./4. References: the goals, modified by the mode's rule.
  rank_robots(settings.priority_rule, impl.priority_inputs.data(), n, impl.rank);
  for (int i = 0; i < n; ++i) diag.robots[static_cast<std::size_t>(i)].rank = impl.rank[static_cast<std::size_t>(i)];
  bool ik_failed = false;
  switch (settings.mode) {
    case PlannerMode::Ssv:
      if (any_conflict) impl.plan_ssv(ik_failed);
      break;
    case PlannerMode::StopAndWait:
      if (any_conflict) impl.plan_stop_and_wait();
      break;
    case PlannerMode::ZoneBlocking:
      impl.plan_zone_blocking();
      break;
    case PlannerMode::None:
      break;
  }

  // 5. Filters: each reference is a point to reach and rest at (reference velocity 0), as in the paper:
  // a via point recomputed every cycle from the current position must pull the robot, not be chased.
  for (int i = 0; i < n; ++i) {
    Impl::Robot& robot = impl.robots[static_cast<std::size_t>(i)];
    robot.before = robot.filter;
    const FilterStatus fs = robot.filter.step(robot.reference, robot.zero);
    if (is_error(fs)) {
      for (int k = 0; k < i; ++k)  // leave the state unchanged
        impl.robots[static_cast<std::size_t>(k)].filter = impl.robots[static_cast<std::size_t>(k)].before;
      diag.status = PlannerStatus::ErrorInvalidInput;
      return diag.status;
    }
  }

  // 6. Guard: commanded only what every robot can still brake from.
  std::array<bool, kMaxRobots> braking{};
  diag.guard_evaluations = 0;
  if (settings.guard) impl.guard(braking);

  bool all_at_goal = true;
  bool avoiding = false;
  for (int i = 0; i < n; ++i) {
    Impl::Robot& robot = impl.robots[static_cast<std::size_t>(i)];
    RobotDiagnostics& rd = diag.robots[static_cast<std::size_t>(i)];
    const FilterStatus fs = robot.filter.status();
    rd.filter_status = fs;
    rd.braking = braking[static_cast<std::size_t>(i)];
    rd.at_goal = fs == FilterStatus::Arrived && robot.filter.position() == robot.goal;
    robot.at_goal = rd.at_goal;
    all_at_goal &= rd.at_goal;
    avoiding |= rd.modified || rd.waiting || rd.braking;
  }

  ++impl.cycle;
  diag.cycle = impl.cycle;
  diag.time_s = static_cast<double>(impl.cycle) * settings.cycle_time_s;
  diag.status = ik_failed ? PlannerStatus::IkFailed
                          : avoiding ? PlannerStatus::Avoiding
                                     : all_at_goal ? PlannerStatus::Finished : PlannerStatus::Ok;
  diag.step_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  return diag.status;
}

int Planner::robot_count() const noexcept { return static_cast<int>(impl_->robots.size()); }
int Planner::pair_count() const noexcept { return static_cast<int>(impl_->pairs.size()); }
const PlannerSettings& Planner::settings() const noexcept { return impl_->settings; }
const std::string& Planner::robot_name(int robot) const noexcept { return impl_->robots[static_cast<std::size_t>(robot)].name; }
const RobotModel& Planner::model(int robot) const noexcept { return impl_->robots[static_cast<std::size_t>(robot)].model; }
const JointVector& Planner::position(int robot) const noexcept { return impl_->robots[static_cast<std::size_t>(robot)].filter.position(); }
const JointVector& Planner::velocity(int robot) const noexcept { return impl_->robots[static_cast<std::size_t>(robot)].filter.velocity(); }
const JointVector& Planner::acceleration(int robot) const noexcept { return impl_->robots[static_cast<std::size_t>(robot)].filter.acceleration(); }
const JointVector& Planner::reference(int robot) const noexcept { return impl_->robots[static_cast<std::size_t>(robot)].reference; }
const JointVector& Planner::goal(int robot) const noexcept { return impl_->robots[static_cast<std::size_t>(robot)].goal; }
const JointVector& Planner::v_max(int robot) const noexcept { return impl_->robots[static_cast<std::size_t>(robot)].filter.v_max(); }
const JointVector& Planner::a_max(int robot) const noexcept { return impl_->robots[static_cast<std::size_t>(robot)].filter.a_max(); }
const RobotData& Planner::data(int robot) const noexcept { return impl_->robots[static_cast<std::size_t>(robot)].data; }
const CycleDiagnostics& Planner::diagnostics() const noexcept { return impl_->diagnostics; }
const double* Planner::pair_clearances(int pair) const noexcept {
  return impl_->pair_clearances.data() + static_cast<std::size_t>(pair) * kMaxCapsules * kMaxCapsules;
}

}  // namespace ssvplan
