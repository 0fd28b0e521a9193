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

#include <Eigen/Core>

#include "ssvplan/types.hpp"

namespace ssvplan {

/// Result of one filter update. Non-negative values: the state was advanced; negative: it was not.
enum class FilterStatus : int {
  Arrived = 0,   ///< every joint is on a constant reference: x = r exactly and velocity 0
  Tracking = 1,  ///< not arrived: on the way to a constant reference (a time-optimal step runs at the
                 ///< limits and is still Tracking), or following a moving reference the limits allow
  Limited = 2,   ///< the reference moves and a limit (v_max, a_max) held the output back: infeasible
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
inline AxisFilterOutput nonlinear_filter_axis_step(double position_rad, double velocity_rad_s,
                                                   double reference_rad, double reference_velocity_rad_s,
                                                   double cycle_time_s, double v_max_rad_s,
                                                   double a_max_rad_s2) noexcept {
  using internal::sign;
  const double T = cycle_time_s;
  const double V = v_max_rad_s;
  const double U = a_max_rad_s2;
  const double x = position_rad;
  const double v = velocity_rad_s;
  const double r = reference_rad;
  const double rd = internal::clamp(reference_velocity_rad_s, -V, V);

  AxisFilterOutput out;
  const double e = (x - r) / U;
  const double ed = (v - rd) / U;
  const double z = (e / T + 0.5 * ed) / T;
  const double zd = ed / T;
  const double m = std::floor(0.5 * (1.0 + std::sqrt(1.0 + 8.0 * std::abs(z))));
  const double sigma = zd + z / m + 0.5 * (m - 1.0) * sign(z);
  double u = -U * internal::clamp(sigma, -1.0, 1.0);
  out.limited = std::abs(sigma) > 1.0;

  if (v > V) {
    // The limit was lowered below the current speed: brake towards V at up to U, harder if the filter
    // asks for it, and never speed up.
    const double u_hi = -std::min(U, (v - V) / T);
    out.limited = out.limited || u > u_hi;
    u = std::min(u, u_hi);
  } else if (v < -V) {
    const double u_lo = std::min(U, (-V - v) / T);
    out.limited = out.limited || u < u_lo;
    u = std::max(u, u_lo);
  } else {
    // Velocity bound as a clamp of u. The +-U bounds keep the rounding of (V - v) / T from ever producing
    // an acceleration beyond U.
    const double u_lo = std::max(-U, (-V - v) / T);
    const double u_hi = std::min(U, (V - v) / T);
    const double clamped = internal::clamp(u, u_lo, u_hi);
    out.limited = out.limited || clamped != u;
    u = clamped;
  }

  out.velocity = v + T * u;
  out.position = x + 0.5 * T * (out.velocity + v);
  out.acceleration = u;

  if (rd == 0.0) {
    // Rounding floor. Positions carry the rounding of every update since the move began, a few ulps of
    // the largest |x| on the way, which this filter's 1/T^2 gain turns into a residual velocity of that
    // over T in the landing sample (measured: up to ~100 ulps of 1 rad, i.e. 1e-11 rad/s at T = 1 ms).
    // The 1 rad (1 m) floor covers moves that end near 0 after starting far from it.
    const double rounding = 1024.0 * internal::kEpsilon * std::max({std::abs(r), std::abs(x), 1.0});
    const double position_tolerance = 1e-9 * U * T * T + rounding;
    const double velocity_tolerance = 1e-9 * U * T + rounding / T;
    if (std::abs(out.position - r) <= position_tolerance && std::abs(out.velocity) <= velocity_tolerance) {
      out.position = r;
      out.velocity = 0.0;
      out.acceleration = internal::clamp(-v / T, -U, U);  // differs from u by the snap, <= tolerance / T
      out.arrived = true;
    }
  }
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
  const double full =
      std::max(0.0, std::ceil(w / (a_max_rad_s2 * cycle_time_s) - 1.0 - internal::kBrakeSlack));
  return static_cast<int>(std::min(full, double(kMaxBrakeCycles - 1))) + 1;
}

/// Position after n cycles of brake_axis_step from (x, v), in closed form (n beyond the stop: the rest
/// position). Agrees with repeated brake_axis_step up to rounding (a few ulps).
inline double brake_axis_position(double position_rad, double velocity_rad_s, double cycle_time_s,
                                  double a_max_rad_s2, int cycles) noexcept {
  const double w = std::abs(velocity_rad_s);
  if (w == 0.0 || cycles <= 0) return position_rad;
  const double T = cycle_time_s;
  const double a = a_max_rad_s2;
  const int total = brake_axis_cycles(velocity_rad_s, T, a);
  const int k = std::min(cycles, total - 1);  // cycles at full deceleration
  double d = k * T * w - 0.5 * a * T * T * k * k;
  if (cycles >= total) d += 0.5 * T * (w - (total - 1) * a * T);  // the last, partial cycle
  return position_rad + std::copysign(d, velocity_rad_s);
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
      throw std::invalid_argument("a_max: expected " + std::to_string(n) +
                                  " values (one per joint, as v_max), got " + std::to_string(a_max.size()));
    check_positive(v_max, "v_max");
    check_positive(a_max, "a_max");
    if (!(std::isfinite(cycle_time_s) && cycle_time_s > 0.0))
      throw std::invalid_argument("cycle_time_s must be > 0, got " + number_string(cycle_time_s));
    dof_ = static_cast<int>(n);
    v_max_ = v_max;
    a_max_ = a_max;
    v_active_ = v_max;
    a_active_ = a_max;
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
    if (reference.size() != dof_ || !reference.allFinite()) return fail();
    Vector rd = Vector::Zero(dof_);
    if (has_previous_reference_) {
      for (int i = 0; i < dof_; ++i) {
        const double delta = reference[i] - previous_reference_[i];
        if (std::abs(delta) <= v_max_[i] * cycle_time_s_ * (1.0 + 1e-9)) rd[i] = delta / cycle_time_s_;
      }
    }
    return update(reference, rd);
  }

  /// One cycle with the reference velocity given by the caller (rad/s, clamped to +-v_max).
  FilterStatus step(const Vector& reference, const Vector& reference_velocity) noexcept {
    if (reference.size() != dof_ || reference_velocity.size() != dof_ || !reference.allFinite() ||
        !reference_velocity.allFinite())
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

  void update_synchronisation(const Vector& reference, const Vector& rd) noexcept {
    if (!synchronized_ || !rd.isZero(0.0)) {
      v_active_ = v_max_;
      a_active_ = a_max_;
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
      v_active_ = v_max_;
      a_active_ = a_max_;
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
    for (int i = 0; i < dof_; ++i) {
      const bool shares = largest > 0.0 && distance[i] > negligible;
      v_active_[i] = shares ? distance[i] * speed : v_max_[i];
      a_active_[i] = shares ? distance[i] * accel : a_max_[i];
    }
  }

  FilterStatus update(const Vector& reference, const Vector& reference_velocity) noexcept {
    update_synchronisation(reference, reference_velocity);
    bool all_arrived = true;
    bool any_limited = false;
    const unsigned changed_mask = reference_changed_mask_;
    unsigned changed_mask_next = 0u;
    for (int i = 0; i < dof_; ++i) {
      const double rd = reference_velocity[i];
      const AxisFilterOutput out = nonlinear_filter_axis_step(position_[i], velocity_[i], reference[i], rd,
                                                              cycle_time_s_, v_active_[i], a_active_[i]);
      position_[i] = out.position;
      velocity_[i] = out.velocity;
      acceleration_[i] = out.acceleration;
      const bool arrived = out.arrived || (position_[i] == reference[i] && velocity_[i] == 0.0 && rd == 0.0);
      all_arrived = all_arrived && arrived;
      // A reference that changed in this cycle and the one before moves (a single jump does not); a
      // reference velocity also says so. Only then is a held-back output "Limited".
      const unsigned bit = 1u << i;
      const bool changed = has_previous_reference_ && reference[i] != previous_reference_[i];
      const bool moving = rd != 0.0 || (changed && (changed_mask & bit) != 0u);
      changed_mask_next |= changed ? bit : 0u;
      any_limited = any_limited || (moving && (out.limited || std::abs(rd) > v_active_[i]));
    }
    reference_changed_mask_ = changed_mask_next;
    previous_reference_ = reference;
    has_previous_reference_ = true;
    status_ = all_arrived ? FilterStatus::Arrived
                          : (any_limited ? FilterStatus::Limited : FilterStatus::Tracking);
    return status_;
  }

  Vector v_max_{};
  Vector a_max_{};
  Vector v_active_{};
  Vector a_active_{};
  Vector position_{};
  Vector velocity_{};
  Vector acceleration_{};
  Vector previous_reference_{};
  Vector sync_reference_{};
  double cycle_time_s_{0.0};
  int dof_{0};
  unsigned reference_changed_mask_{0u};  ///< bit i: joint i's reference changed in the last step
  bool synchronized_{false};
  bool has_previous_reference_{false};
  bool sync_valid_{false};
  FilterStatus status_{FilterStatus::Arrived};
};

/// Run-time number of joints (1..kMaxDof), no allocation.
using DynamicNonlinearFilter = NonlinearFilter<Eigen::Dynamic>;

}  // namespace ssvplan
