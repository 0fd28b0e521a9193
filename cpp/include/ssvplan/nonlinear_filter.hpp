// Online trajectory generation: the discrete-time second-order nonlinear filter ("C2") of
// Zanasi, Guarino Lo Bianco and Tonielli, "Nonlinear filters for the generation of smooth trajectories",
// Automatica 36 (2000), with the corrections the printed equations need.
//
// Each joint follows a reference r_k that may jump every cycle with |velocity| <= V = v_max and
// |acceleration| <= U = a_max. For a step the output is the time-optimal (bang-coast-bang) profile and
// lands exactly on the reference; a feasible moving reference is tracked with an O(T^2) error.
//
// Units: joint positions in rad (m for prismatic joints), velocities in rad/s, accelerations in rad/s^2,
// the cycle time T in seconds.
//
// One sample k, with the state (x_k, v_k) *before* the update (the printed form is circular):
//   1. reference velocity rd_k: given by the caller or the backward difference (r_k - r_{k-1}) / T
//      (see NonlinearFilter::step for how jumps are told apart from motion); clamped to [-V, V].
//   2. e = (x_k - r_k) / U, ed = (v_k - rd_k) / U;  z = (e / T + ed / 2) / T,  zd = ed / T.
//   3. m = floor((1 + sqrt(1 + 8 |z|)) / 2);  sigma = zd + z / m + (m - 1) / 2 * sign(z).
//   4. u = -U sat(sigma), clamped to [max(-U, (-V - v_k) / T), min(U, (V - v_k) / T)] so that
//      |v_{k+1}| <= V; if |v_k| > V (limit lowered mid-motion) u decelerates at up to U towards V.
//   5. v_{k+1} = v_k + T u (rectangular), x_{k+1} = x_k + T / 2 (v_{k+1} + v_k) (trapezoidal). The
//      finite-time landing depends on exactly this pair.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <type_traits>

#include <Eigen/Core>

#include "ssvplan/internal/lanes.hpp"
#include "ssvplan/types.hpp"

namespace ssvplan {

/// Result of one filter update. Non-negative values: the state was advanced; negative: it was not.
enum class FilterStatus : int {
  Arrived = 0,             ///< every joint is on a constant reference: x = r exactly and velocity 0
  Tracking = 1,            ///< not arrived: on the way to a constant reference (a time-optimal step runs at the
                           ///< limits and is still Tracking), or following a moving reference the limits allow
  Limited = 2,             ///< the reference moves and a limit (v_max, a_max) held the output back: infeasible
                           ///< reference, or catching up with a moving reference
  ErrorInvalidInput = -1,  ///< NaN/inf or wrong-size input, or non-positive limits; state unchanged
};

constexpr const char* to_string(FilterStatus status) noexcept {
  switch (status) {
    case FilterStatus::Arrived: return "arrived";
    case FilterStatus::Tracking: return "tracking";
    case FilterStatus::Limited: return "limited";
    case FilterStatus::ErrorInvalidInput: return "invalid input";
  }
  return "unknown status";
}

constexpr bool is_error(FilterStatus status) noexcept { return static_cast<int>(status) < 0; }

/// State of one joint after a filter update.
struct AxisFilterOutput {
  double position{0.0};      ///< x_{k+1}, rad (m)
  double velocity{0.0};      ///< v_{k+1}, rad/s (m/s)
  double acceleration{0.0};  ///< u applied over the sample, rad/s^2 (m/s^2)
  bool limited{false};       ///< u was saturated at +-a_max or cut by the velocity bound
  bool arrived{false};       ///< x_{k+1} = r and v_{k+1} = 0 exactly, on a reference at rest (rd = 0)
};

namespace internal {

constexpr double kEpsilon = std::numeric_limits<double>::epsilon();

inline double sign(double x) noexcept { return static_cast<double>((x > 0.0) - (x < 0.0)); }

inline double clamp(double x, double lo, double hi) noexcept { return x < lo ? lo : (x > hi ? hi : x); }

}  // namespace internal

namespace internal {

/// One sample of the corrected C2 filter on lanes of joints: the arithmetic of
/// nonlinear_filter_axis_step, written once for ScalarLanes and PackedLanes so that a joint gives the same
/// bits whichever it runs on. Branches are selects: every lane computes every case and keeps its own.
/// inv_T = 1 / T and inv_U = 1 / U are passed in, so that the class forms them once, not every cycle.
template <class L>
struct AxisLanes {
  L position, velocity, acceleration;
  typename L::Mask limited, arrived;
};

/// The per-joint constants of one update: the limits, their reciprocals and the parts of the landing
/// tolerances that depend on them only, formed once per filter (NonlinearFilter) or per call (the free
/// function) by the same expressions, so that both give the same bits.
template <class L>
struct AxisConstants {
  L V, U, inv_U;
  L position_tolerance;  ///< 1e-9 U T^2
  L velocity_tolerance;  ///< 1e-9 U T
};

/// The constants of the cycle time: T, 1 / T and T / 2.
template <class L>
struct CycleConstants {
  L T, inv_T, half_T;
};

inline double landing_position_tolerance(double a_max, double T) noexcept { return 1e-9 * a_max * T * T; }
inline double landing_velocity_tolerance(double a_max, double T) noexcept { return 1e-9 * a_max * T; }

template <class L>
inline AxisLanes<L> axis_step_lanes(L x, L v, L r, L reference_velocity, const CycleConstants<L>& cycle,
                                    const AxisConstants<L>& axis) noexcept {
  const L T = cycle.T;
  const L inv_T = cycle.inv_T;
  const L V = axis.V;
  const L U = axis.U;
  const L inv_U = axis.inv_U;
  const L zero = L::broadcast(0.0);
  const L one = L::broadcast(1.0);
  const L half = L::broadcast(0.5);
  // internal::clamp(x, lo, hi) is max then min whenever lo <= hi, as it is in every use below (NaN too:
  // both return x).
  const auto clamp = [](L value, L lo, L hi) noexcept { return min(max(value, lo), hi); };
  const L rd = clamp(reference_velocity, -V, V);
  const L e = (x - r) * inv_U;
  const L ed = (v - rd) * inv_U;
  const L z = (e * inv_T + half * ed) * inv_T;
  const L zd = ed * inv_T;
  const L m = floor_non_negative(half * (one + sqrt(one + L::broadcast(8.0) * abs(z))));
  // (m - 1) / 2 sign(z), as the product with sign(z) in {-1, 0, 1} gives it (-0 for z < 0 and m = 1).
  const L sigma = zd + z / m + select_or_zero(z != zero, flip_sign(half * (m - one), z));
  const L u_filter = -U * clamp(sigma, -one, one);
  AxisLanes<L> out;
  out.limited = abs(sigma) > one;

  // v > V: the limit was lowered below the current speed: brake towards V at up to U, harder if the
  // filter asks for it, and never speed up. v < -V: the mirror image. Else the velocity bound as a clamp
  // of u; the +-U bounds keep the rounding of (V - v) / T from ever producing an acceleration beyond U.
  const L u_inside = clamp(u_filter, max(-U, (-V - v) * inv_T), min(U, (V - v) * inv_T));
  L u = u_inside;
  if ((abs(v) > V).bits() != 0) {  // rare: only after set_limits lowered a limit mid-motion
    const typename L::Mask above = v > V;
    const typename L::Mask below = v < -V;
    const L u_above = min(u_filter, -min(U, (v - V) * inv_T));
    const L u_below = max(u_filter, min(U, (-V - v) * inv_T));
    u = select(above, u_above, select(below, u_below, u_inside));
  }
  // Held back by a bound: u_above differs from u_filter exactly when u_filter > u_hi_above, u_below when
  // u_filter < u_lo_below, u_inside when the clamp changed it.
  out.limited = out.limited || u != u_filter;

  out.velocity = v + T * u;
  out.position = x + cycle.half_T * (out.velocity + v);
  out.acceleration = u;

  // Rounding floor of the landing test. Positions carry the rounding of every update since the move
  // began, a few ulps of the largest |x| on the way, which this filter's 1/T^2 gain turns into a residual
  // velocity of that over T in the landing sample (measured: up to ~100 ulps of 1 rad, i.e. 1e-11 rad/s
  // at T = 1 ms). The 1 rad (1 m) floor covers moves that end near 0 after starting far from it.
  const typename L::Mask at_rest = rd == zero;
  if (at_rest.bits() == 0) {  // a moving reference on every lane: no landing to test
    out.arrived = at_rest;
    return out;
  }
  const L rounding = L::broadcast(1024.0 * kEpsilon) * max(max(abs(r), abs(x)), one);
  const L position_tolerance = axis.position_tolerance + rounding;
  const L velocity_tolerance = axis.velocity_tolerance + rounding * inv_T;
  out.arrived = at_rest && abs(out.position - r) <= position_tolerance && abs(out.velocity) <= velocity_tolerance;
  if (out.arrived.bits() == 0) return out;  // landing is one sample of a move: most samples skip the snap
  out.position = select(out.arrived, r, out.position);
  out.velocity = select(out.arrived, zero, out.velocity);
  // Differs from u by the snap, <= tolerance / T.
  out.acceleration = select(out.arrived, clamp(-v * inv_T, -U, U), out.acceleration);
  return out;
}

}  // namespace internal

/// One sample of the corrected C2 filter for one joint: a pure function of the state before the update
/// (position_rad, velocity_rad_s), the reference (reference_rad, reference_velocity_rad_s), the cycle
/// time and the limits. Preconditions (not checked here, NonlinearFilter checks them): all finite,
/// cycle_time_s, v_max, a_max > 0. Real-time safe: noexcept, no allocation, no branch on the history.
///
/// reference_velocity_rad_s is clamped to [-v_max, v_max]: the filter steers towards the state
/// (r, rd), and only a state with |rd| <= v_max can be reached under the velocity bound.
///
/// Exact arrival: when the reference is at rest and the update lands within rounding of it (|x - r|
/// below 1e-9 of one sample's reach a_max T^2 plus 1024 ulps of max(|r|, |x|, 1), i.e. 2.3e-13 rad, and
/// |v| below 1e-9 a_max T plus that rounding over T), the state is set to (r, 0) exactly, so that the
/// next samples compute e = ed = 0 and u = 0: no chattering, and every joint of a synchronized move lands
/// in the same sample. The reported acceleration of that sample is the one that reaches v = 0, clamped
/// to +-a_max (the snap changes the velocity by at most the tolerance, ~1e-10 rad/s at T = 1 ms).
///
/// Divisions by T and a_max are multiplications by their reciprocals (formed once per filter in
/// NonlinearFilter), which is within one rounding of the quotient.
inline AxisFilterOutput nonlinear_filter_axis_step(double position_rad, double velocity_rad_s, double reference_rad,
                                                   double reference_velocity_rad_s, double cycle_time_s,
                                                   double v_max_rad_s, double a_max_rad_s2) noexcept {
  using L = internal::ScalarLanes;
  const internal::CycleConstants<L> cycle{{cycle_time_s}, {1.0 / cycle_time_s}, {0.5 * cycle_time_s}};
  const internal::AxisConstants<L> axis{{v_max_rad_s},
                                        {a_max_rad_s2},
                                        {1.0 / a_max_rad_s2},
                                        {internal::landing_position_tolerance(a_max_rad_s2, cycle_time_s)},
                                        {internal::landing_velocity_tolerance(a_max_rad_s2, cycle_time_s)}};
  const internal::AxisLanes<L> lanes = internal::axis_step_lanes<L>({position_rad}, {velocity_rad_s}, {reference_rad},
                                                                    {reference_velocity_rad_s}, cycle, axis);
  AxisFilterOutput out;
  out.position = lanes.position.v;
  out.velocity = lanes.velocity.v;
  out.acceleration = lanes.acceleration.v;
  out.limited = lanes.limited.m;
  out.arrived = lanes.arrived.m;
  return out;
}

namespace internal {
/// Relative slack of "more than one cycle of braking left": a speed within rounding of a whole number of
/// cycles' braking stops in that many cycles, whether it was reached by subtraction or given exactly, so
/// that the steps and the closed form count the same cycles.
constexpr double kBrakeSlack = 1e-9;
}  // namespace internal

/// One cycle of full braking for one joint: decelerate at a_max towards rest; a joint that would come to
/// rest within the cycle (up to 1e-9 relative slack) stops exactly at its end (u = -v / T, |u| <= a_max
/// (1 + 1e-9)). Position by the trapezoidal rule, as the filter. Braking from the state after a step
/// continues the same trajectory (it depends on the state only), which is what makes a checked braking
/// trajectory a guarantee: see brake_axis_position.
inline AxisFilterOutput brake_axis_step(double position_rad, double velocity_rad_s, double cycle_time_s,
                                        double a_max_rad_s2) noexcept {
  AxisFilterOutput out;
  const double T = cycle_time_s;
  const bool full = std::abs(velocity_rad_s) > a_max_rad_s2 * T * (1.0 + internal::kBrakeSlack);
  out.acceleration = full ? -std::copysign(a_max_rad_s2, velocity_rad_s) : -velocity_rad_s / T;
  out.velocity = full ? velocity_rad_s + out.acceleration * T : 0.0;
  out.position = position_rad + 0.5 * T * (velocity_rad_s + out.velocity);
  out.arrived = out.velocity == 0.0;
  return out;
}

/// Largest number of braking cycles brake_axis_cycles counts; the planner refuses limits whose braking
/// from v_max takes longer (v_max / (a_max Ts) above it).
constexpr int kMaxBrakeCycles = 1 << 20;

/// Number of brake_axis_step cycles from velocity v to rest (0 at rest); saturates at kMaxBrakeCycles.
inline int brake_axis_cycles(double velocity_rad_s, double cycle_time_s, double a_max_rad_s2) noexcept {
  const double w = std::abs(velocity_rad_s);
  if (w == 0.0) return 0;
  const double full = std::max(0.0, std::ceil(w / (a_max_rad_s2 * cycle_time_s) - 1.0 - internal::kBrakeSlack));
  return static_cast<int>(std::min(full, double(kMaxBrakeCycles - 1))) + 1;
}

/// brake_axis_position() below for a caller that asks for many `cycles` of one state (the guard):
/// `total` is brake_axis_cycles(velocity_rad_s, cycle_time_s, a_max_rad_s2), formed once per state; the
/// result is the same, bit for bit.
inline double brake_axis_position(double position_rad, double velocity_rad_s, double cycle_time_s, double a_max_rad_s2,
                                  int cycles, int total) noexcept {
  const double w = std::abs(velocity_rad_s);
  if (w == 0.0 || cycles <= 0) return position_rad;
  const double T = cycle_time_s;
  const double a = a_max_rad_s2;
  const int k = std::min(cycles, total - 1);  // cycles at full deceleration
  double d = k * T * w - 0.5 * a * T * T * k * k;
  if (cycles >= total) d += 0.5 * T * (w - (total - 1) * a * T);  // the last, partial cycle
  return position_rad + std::copysign(d, velocity_rad_s);
}

/// Position after n cycles of brake_axis_step from (x, v), in closed form (n beyond the stop: the rest
/// position). Agrees with repeated brake_axis_step up to rounding (a few ulps).
inline double brake_axis_position(double position_rad, double velocity_rad_s, double cycle_time_s, double a_max_rad_s2,
                                  int cycles) noexcept {
  return brake_axis_position(position_rad, velocity_rad_s, cycle_time_s, a_max_rad_s2, cycles,
                             brake_axis_cycles(velocity_rad_s, cycle_time_s, a_max_rad_s2));
}

/// Online trajectory generator for a robot: one corrected C2 filter per joint, per-joint limits, and an
/// optional time-synchronized mode in which a step of the whole joint vector moves on the straight line
/// in joint space with every joint arriving at the same sample.
///
/// Dof is the number of joints, or Eigen::Dynamic for a run-time size of 1..kMaxDof joints; both use
/// fixed-capacity storage, so after construction nothing allocates. The real-time calls (reset, step,
/// set_limits, set_synchronized) are noexcept and report bad input through FilterStatus; only the
/// constructor throws.
///
/// Usage: construct with the limits and the cycle time, reset() to the measured joint state, then call
/// step() once per cycle with the (possibly jumping) reference and send position()/velocity() on.
template <int Dof>
class NonlinearFilter {
  static_assert(Dof == Eigen::Dynamic || (Dof >= 1 && Dof <= kMaxDof),
                "NonlinearFilter: Dof must be Eigen::Dynamic or in 1..kMaxDof");

 public:
  using Vector = JointVectorT<Dof>;

  /// v_max (rad/s) and a_max (rad/s^2) per joint, all finite and > 0; cycle_time_s finite and > 0. With
  /// Dof == Eigen::Dynamic the number of joints is v_max.size() (1..kMaxDof) and a_max must match.
  /// The state starts at rest at q = 0. Throws std::invalid_argument naming the field at fault, e.g.
  /// "v_max[2] must be > 0, got -1".
  NonlinearFilter(const Vector& v_max, const Vector& a_max, double cycle_time_s, bool synchronized = false)
      : cycle_time_s_{cycle_time_s}, synchronized_{synchronized} {
    const Eigen::Index n = v_max.size();
    if (n < 1 || n > kMaxDof)
      throw std::invalid_argument("v_max: expected 1.." + std::to_string(kMaxDof) + " joints, got " +
                                  std::to_string(n));
    if (a_max.size() != n)
      throw std::invalid_argument("a_max: expected " + std::to_string(n) + " values (one per joint, as v_max), got " +
                                  std::to_string(a_max.size()));
    check_positive(v_max, "v_max");
    check_positive(a_max, "a_max");
    if (!(std::isfinite(cycle_time_s) && cycle_time_s > 0.0))
      throw std::invalid_argument("cycle_time_s must be > 0, got " + number_string(cycle_time_s));
    dof_ = static_cast<int>(n);
    inv_cycle_time_s_ = 1.0 / cycle_time_s;
    half_cycle_time_s_ = 0.5 * cycle_time_s;
    jump_reach_ = Vector::Zero(n);
    position_tolerance_active_ = Vector::Zero(n);
    velocity_tolerance_active_ = Vector::Zero(n);
    v_max_ = v_max;
    a_max_ = a_max;
    form_limit_constants();
    v_active_ = v_max;
    a_active_ = a_max;
    inv_a_active_ = inv_a_max_;
    form_active_tolerances();
    position_ = Vector::Zero(n);
    velocity_ = Vector::Zero(n);
    acceleration_ = Vector::Zero(n);
    previous_reference_ = Vector::Zero(n);
    sync_reference_ = Vector::Zero(n);
  }

  /// Sets the state to position q (rad) and velocity qd (rad/s), forgets the previous reference (the
  /// next step() estimates a reference velocity of 0) and the synchronisation. |qd| may exceed v_max:
  /// the filter then brakes. Returns Arrived for qd = 0, Tracking otherwise, ErrorInvalidInput (state
  /// unchanged) for a wrong size or a non-finite value.
  FilterStatus reset(const Vector& q, const Vector& qd) noexcept {
    if (q.size() != dof_ || qd.size() != dof_ || !q.allFinite() || !qd.allFinite())
      return FilterStatus::ErrorInvalidInput;
    position_ = q;
    velocity_ = qd;
    acceleration_.setZero();
    has_previous_reference_ = false;
    reference_changed_mask_ = 0u;
    sync_valid_ = false;
    status_ = qd.isZero(0.0) ? FilterStatus::Arrived : FilterStatus::Tracking;
    return status_;
  }

  /// reset(q, 0): at rest at q.
  FilterStatus reset(const Vector& q) noexcept { return reset(q, Vector::Zero(dof_)); }

  /// One cycle with the reference velocity estimated from the references: rd_k = (r_k - r_{k-1}) / T.
  /// Afterwards position()/velocity() are the state of the next cycle, t_k + T: on a constant reference
  /// they land on it, and a feasible moving reference is matched at t_k + T, r(t_k + T), up to O(T^2).
  ///
  /// The backward difference is the velocity of a reference that moves; it is not when the reference
  /// jumps. A jump of d in one cycle would read as a velocity d / T, thousands of rad/s, and even clamped
  /// to v_max it would make the filter aim one sample at a moving target that is in fact at rest. Since
  /// no reference that can be followed moves more than v_max T in one cycle, a joint whose reference moves
  /// farther (1e-9 relative slack for rounding) is treated as a jump: rd = 0, and the filter heads for the
  /// new reference at rest, time-optimally. The same rule makes a reference faster than v_max into a
  /// sequence of jumps, which the filter chases at v_max. On the first step after reset (or
  /// construction) r_{k-1} = r_k, so rd = 0.
  FilterStatus step(const Vector& reference) noexcept {
    if (reference.size() != dof_ || !all_finite(reference)) return fail();
    Vector rd = Vector::Zero(dof_);
    if (has_previous_reference_) {
      const int n = joints();
      int i = 0;
      if constexpr (kHasPackets)
        for (; i + kPacket <= n; i += kPacket) estimate_reference_velocity<internal::Lanes>(reference, rd, i);
      for (; i < n; ++i) estimate_reference_velocity<internal::ScalarLanes>(reference, rd, i);
    }
    return update(reference, rd);
  }

  /// One cycle with the reference velocity given by the caller (rad/s, clamped to +-v_max).
  FilterStatus step(const Vector& reference, const Vector& reference_velocity) noexcept {
    if (reference.size() != dof_ || reference_velocity.size() != dof_ || !all_finite(reference) ||
        !all_finite(reference_velocity))
      return fail();
    return update(reference, reference_velocity);
  }

  /// One cycle of full braking (brake_axis_step on every joint at its configured a_max, whatever the
  /// synchronisation): the stop a safety layer commands. Forgets the reference, as reset(). Returns
  /// Arrived once every joint is at rest, else Tracking.
  FilterStatus brake() noexcept {
    bool rest = true;
    for (int i = 0; i < dof_; ++i) {
      const AxisFilterOutput out = brake_axis_step(position_[i], velocity_[i], cycle_time_s_, a_max_[i]);
      position_[i] = out.position;
      velocity_[i] = out.velocity;
      acceleration_[i] = out.acceleration;
      rest = rest && out.arrived;
    }
    has_previous_reference_ = false;
    reference_changed_mask_ = 0u;
    sync_valid_ = false;
    status_ = rest ? FilterStatus::Arrived : FilterStatus::Tracking;
    return status_;
  }

  /// Changes the limits at run time (e.g. a speed override). Takes effect from the next step; a joint
  /// faster than the new v_max brakes at a_max towards it. Returns ErrorInvalidInput (limits unchanged)
  /// for a wrong size or a value that is not finite and > 0, else status().
  FilterStatus set_limits(const Vector& v_max, const Vector& a_max) noexcept {
    if (v_max.size() != dof_ || a_max.size() != dof_ || !all_positive(v_max) || !all_positive(a_max))
      return FilterStatus::ErrorInvalidInput;
    v_max_ = v_max;
    a_max_ = a_max;
    form_limit_constants();
    active_limits_configured_ = false;
    sync_valid_ = false;
    return status_;
  }

  /// Turns time synchronisation on or off from the next step (see the class comment and synchronized()).
  void set_synchronized(bool synchronized) noexcept {
    synchronized_ = synchronized;
    sync_valid_ = false;
  }

  /// Time-synchronized mode: when the reference changes to a new value at rest (every joint's rd = 0),
  /// each joint's limits are scaled by its share of the move, v_i = |d_i| min_j(v_max_j / |d_j|) and
  /// a_i = |d_i| min_j(a_max_j / |d_j|) with d = r - x, so that all joints run one and the same
  /// normalised profile: from rest they move on the straight line and arrive at the same sample, with
  /// the duration of the slowest joint (longer only if one joint limits the speed and another the
  /// acceleration). A joint with no share of the move (|d_i| <= 1e-12 max |d|) keeps its own limits.
  /// The scaling is computed when the reference changes while the robot is at rest (after reset() or
  /// arrival) and kept while that reference holds. A reference that changes while the robot moves, or
  /// moves itself (some rd != 0), is followed with the unscaled limits, each joint time-optimally.
  ///
  /// This generalises "scale every joint's limits by its distance over that of the slowest joint": that
  /// rule applies the slowest joint's V and U to the others and exceeds a joint's own limit whenever
  /// another joint limits the speed than the one that limits the acceleration; the minimum over joints
  /// never does.
  bool synchronized() const noexcept { return synchronized_; }

  const Vector& position() const noexcept { return position_; }          ///< x_k, rad
  const Vector& velocity() const noexcept { return velocity_; }          ///< dx_k, rad/s
  const Vector& acceleration() const noexcept { return acceleration_; }  ///< u of the last step, rad/s^2
  FilterStatus status() const noexcept { return status_; }               ///< result of the last call
  int dof() const noexcept { return dof_; }
  double cycle_time_s() const noexcept { return cycle_time_s_; }
  const Vector& v_max() const noexcept { return v_max_; }  ///< rad/s, as configured (not scaled)
  const Vector& a_max() const noexcept { return a_max_; }  ///< rad/s^2, as configured (not scaled)
  /// Limits applied in the last step (scaled in synchronized mode), rad/s and rad/s^2.
  const Vector& active_v_max() const noexcept { return v_active_; }
  const Vector& active_a_max() const noexcept { return a_active_; }

 private:
  /// allFinite() in packets and without a branch per value: x - x is 0 for finite x, NaN otherwise.
  static bool all_finite(const Vector& values) noexcept {
    const int n = static_cast<int>(values.size());
    internal::Lanes sum = internal::Lanes::broadcast(0.0);
    int i = 0;
    if constexpr (kHasPackets)
      for (; i + kPacket <= n; i += kPacket) {
        const internal::Lanes x = internal::Lanes::load(values.data() + i);
        sum = sum + (x - x);
      }
    double tail = 0.0;
    for (; i < n; ++i) tail += values[i] - values[i];
    return (sum == internal::Lanes::broadcast(tail)).bits() == internal::Lanes::kAllLanes && tail == 0.0;
  }

  static bool all_positive(const Vector& values) noexcept {
    for (Eigen::Index i = 0; i < values.size(); ++i)
      if (!(std::isfinite(values[i]) && values[i] > 0.0)) return false;
    return true;
  }

  static std::string number_string(double value) {
    if (std::isnan(value)) return "nan";
    std::string s = std::to_string(value);
    // std::to_string prints six decimals; drop the trailing zeros so that -1 reads "-1".
    if (s.find('.') != std::string::npos) {
      s.erase(s.find_last_not_of('0') + 1);
      if (!s.empty() && s.back() == '.') s.pop_back();
    }
    return s;
  }

  static void check_positive(const Vector& values, const char* name) {
    for (Eigen::Index i = 0; i < values.size(); ++i)
      if (!(std::isfinite(values[i]) && values[i] > 0.0))
        throw std::invalid_argument(std::string(name) + "[" + std::to_string(i) + "] must be > 0, got " +
                                    number_string(values[i]));
  }

  FilterStatus fail() noexcept {
    status_ = FilterStatus::ErrorInvalidInput;
    return status_;
  }

  /// What the update needs of the configured limits, formed when they are set, not every cycle.
  void form_limit_constants() noexcept {
    inv_a_max_ = a_max_.cwiseInverse();
    for (int i = 0; i < dof_; ++i) jump_reach_[i] = v_max_[i] * cycle_time_s_ * (1.0 + 1e-9);
  }

  /// The landing tolerances of the active limits, formed when those change. Not kept for the configured
  /// limits as well: the planner copies its filters several times a cycle, and every vector costs.
  void form_active_tolerances() noexcept {
    for (int i = 0; i < dof_; ++i) {
      position_tolerance_active_[i] = internal::landing_position_tolerance(a_active_[i], cycle_time_s_);
      velocity_tolerance_active_[i] = internal::landing_velocity_tolerance(a_active_[i], cycle_time_s_);
    }
  }

  /// Active limits = configured limits; copied only when they were not already (the common case).
  void use_configured_limits() noexcept {
    if (active_limits_configured_) return;
    v_active_ = v_max_;
    a_active_ = a_max_;
    inv_a_active_ = inv_a_max_;
    form_active_tolerances();
    active_limits_configured_ = true;
  }

  void update_synchronisation(const Vector& reference, const Vector& rd) noexcept {
    if (!synchronized_ || !rd.isZero(0.0)) {
      use_configured_limits();
      sync_valid_ = false;
      return;
    }
    if (sync_valid_ && reference == sync_reference_) return;
    sync_reference_ = reference;
    sync_valid_ = true;
    if (!velocity_.isZero(0.0)) {
      // No straight line passes through a moving state in general, and a joint moving fast with a small
      // share of the move would have to brake at its scaled, possibly tiny, a_max: follow a reference
      // that changes mid-motion time-optimally per joint instead.
      use_configured_limits();
      return;
    }
    const Vector distance = (reference - position_).cwiseAbs();
    const double largest = distance.maxCoeff();
    double speed = std::numeric_limits<double>::infinity();  // path parameter s in [0, 1], 1/s
    double accel = std::numeric_limits<double>::infinity();  // 1/s^2
    const double negligible = 1e-12 * largest;
    for (int i = 0; i < dof_; ++i) {
      if (distance[i] <= negligible) continue;
      speed = std::min(speed, v_max_[i] / distance[i]);
      accel = std::min(accel, a_max_[i] / distance[i]);
    }
    active_limits_configured_ = false;
    for (int i = 0; i < dof_; ++i) {
      const bool shares = largest > 0.0 && distance[i] > negligible;
      v_active_[i] = shares ? distance[i] * speed : v_max_[i];
      a_active_[i] = shares ? distance[i] * accel : a_max_[i];
      inv_a_active_[i] = shares ? 1.0 / a_active_[i] : inv_a_max_[i];
    }
    form_active_tolerances();
  }

  /// The number of joints, a compile-time constant for a fixed Dof (the packet loops' trip count is known).
  int joints() const noexcept { return Dof == Eigen::Dynamic ? dof_ : Dof; }

  /// Joints per packet of the vectorised update; the joints past the last full packet run as scalars.
  static constexpr int kPacket = static_cast<int>(internal::Lanes::kWidth);
  // A fixed size below one packet has no packet loop at all (its bound is never met, and the compiler
  // would warn about the packet stores it cannot rule out).
  static constexpr bool kHasPackets = Dof == Eigen::Dynamic || Dof >= kPacket;

  /// rd_k = (r_k - r_{k-1}) / T for joints [i, i + width), or 0 for a jump (see step()).
  template <class L>
  void estimate_reference_velocity(const Vector& reference, Vector& rd, int i) const noexcept {
    const L delta = L::load(reference.data() + i) - L::load(previous_reference_.data() + i);
    const L reach = L::load(jump_reach_.data() + i);
    select(abs(delta) <= reach, delta * L::broadcast(inv_cycle_time_s_), L::broadcast(0.0)).store(rd.data() + i);
  }

  /// What one update tells about joints [i, i + width), accumulated over the packets.
  /// The packets' masks are combined lane by lane and read once, after the last packet.
  struct UpdateFlags {
    unsigned changed_bits{0u};  ///< bit i: joint i's reference changed in this step
    internal::Lanes::Mask packets_arrived{internal::Lanes::Mask::from_bits(~0u)};  ///< lane-wise over the packets
    internal::Lanes::Mask packets_limited{internal::Lanes::Mask::from_bits(0u)};
    bool tail_arrived{true};  ///< the joints past the last packet
    bool tail_limited{false};
    bool all_arrived() const noexcept { return packets_arrived.bits() == internal::Lanes::kAllLanes && tail_arrived; }
    bool any_limited() const noexcept { return packets_limited.bits() != 0 || tail_limited; }
  };

  /// What every packet of one update reads, copied out of the filter: the compiler cannot keep members
  /// in registers across the packets' stores to the state.
  struct UpdateConstants {
    double T, inv_T, half_T;
    unsigned changed_before;  ///< reference_changed_mask_
  };

  /// The filter on joints [i, i + width). Joints at rest on a reference at rest (x = r, v = 0, rd = 0)
  /// stay there, so a packet of them is not computed.
  template <class L>
  void update_lanes(const Vector& reference, const Vector& reference_velocity, int i, const UpdateConstants& c,
                    UpdateFlags& flags) noexcept {
    using Mask = typename L::Mask;
    const L x = L::load(position_.data() + i);
    const L v = L::load(velocity_.data() + i);
    const L r = L::load(reference.data() + i);
    const L rd = L::load(reference_velocity.data() + i);
    const L zero = L::broadcast(0.0);
    const L v_max = L::load(v_active_.data() + i);
    Mask arrived;
    Mask limited;
    if ((x == r && v == zero && rd == zero).bits() == L::kAllLanes) {
      // What the full update gives there: the same state, u = -a_max * 0 = -0, not limited.
      L::broadcast(-0.0).store(acceleration_.data() + i);
      arrived = r == r;
      limited = r != r;
    } else {
      const internal::CycleConstants<L> cycle{L::broadcast(c.T), L::broadcast(c.inv_T), L::broadcast(c.half_T)};
      const internal::AxisConstants<L> axis{v_max, L::load(a_active_.data() + i), L::load(inv_a_active_.data() + i),
                                            L::load(position_tolerance_active_.data() + i),
                                            L::load(velocity_tolerance_active_.data() + i)};
      const internal::AxisLanes<L> out = internal::axis_step_lanes<L>(x, v, r, rd, cycle, axis);
      out.position.store(position_.data() + i);
      out.velocity.store(velocity_.data() + i);
      out.acceleration.store(acceleration_.data() + i);
      arrived = out.arrived;  // x = r, v = 0, rd = 0 after the update is within the landing tolerance
      limited = out.limited || abs(rd) > v_max;
    }
    // A reference that changed in this cycle and the one before moves (a single jump does not); a
    // reference velocity also says so. Only then is a held-back output "Limited".
    const Mask changed = r != L::load(previous_reference_.data() + i);  // false without a previous reference
    const Mask moving = rd != zero || (changed && Mask::from_bits(c.changed_before >> i));
    flags.changed_bits |= static_cast<unsigned>(changed.bits()) << i;
    if constexpr (std::is_same_v<L, internal::Lanes>) {
      flags.packets_arrived = flags.packets_arrived && arrived;
      flags.packets_limited = flags.packets_limited || (moving && limited);
    } else {
      flags.tail_arrived = flags.tail_arrived && arrived.bits() == L::kAllLanes;
      flags.tail_limited = flags.tail_limited || (moving && limited).bits() != 0;
    }
  }

  FilterStatus update(const Vector& reference, const Vector& reference_velocity) noexcept {
    update_synchronisation(reference, reference_velocity);
    // Without a previous reference none changed: comparing with this one says so to every packet.
    if (!has_previous_reference_) previous_reference_ = reference;
    UpdateFlags flags;
    const UpdateConstants c{cycle_time_s_, inv_cycle_time_s_, half_cycle_time_s_, reference_changed_mask_};
    const int n = joints();
    int i = 0;
    if constexpr (kHasPackets)
      for (; i + kPacket <= n; i += kPacket) update_lanes<internal::Lanes>(reference, reference_velocity, i, c, flags);
    for (; i < n; ++i) update_lanes<internal::ScalarLanes>(reference, reference_velocity, i, c, flags);
    reference_changed_mask_ = flags.changed_bits;
    previous_reference_ = reference;
    has_previous_reference_ = true;
    status_ = flags.all_arrived() ? FilterStatus::Arrived
                                  : (flags.any_limited() ? FilterStatus::Limited : FilterStatus::Tracking);
    return status_;
  }

  Vector v_max_{};
  Vector a_max_{};
  Vector v_active_{};
  Vector a_active_{};
  Vector inv_a_max_{};                  ///< 1 / a_max, per joint
  Vector inv_a_active_{};               ///< 1 / active_a_max
  Vector position_tolerance_active_{};  ///< landing_position_tolerance(active_a_max, T), per joint
  Vector velocity_tolerance_active_{};  ///< landing_velocity_tolerance(active_a_max, T), per joint
  Vector jump_reach_{};  ///< v_max T (1 + 1e-9): a reference moving farther in one cycle jumps (see step())
  Vector position_{};
  Vector velocity_{};
  Vector acceleration_{};
  Vector previous_reference_{};
  Vector sync_reference_{};
  double cycle_time_s_{0.0};
  double inv_cycle_time_s_{0.0};   ///< 1 / cycle_time_s_
  double half_cycle_time_s_{0.0};  ///< cycle_time_s_ / 2
  int dof_{0};
  unsigned reference_changed_mask_{0u};  ///< bit i: joint i's reference changed in the last step
  bool synchronized_{false};
  bool has_previous_reference_{false};
  bool sync_valid_{false};
  bool active_limits_configured_{true};  ///< v_active_, a_active_, inv_a_active_ are the configured limits
  FilterStatus status_{FilterStatus::Arrived};
};

/// Run-time number of joints (1..kMaxDof), no allocation.
using DynamicNonlinearFilter = NonlinearFilter<Eigen::Dynamic>;

}  // namespace ssvplan
