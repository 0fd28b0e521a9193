// Capsules (swept-sphere lines: a segment plus a radius) and the batch clearance query between two sets.
//
// Units: metres. Clearance is signed: distance between the axes minus both radii, negative when the
// capsules overlap (its magnitude is then the penetration depth along the axes' closest points).
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "ssvplan/internal/lanes.hpp"
#include "ssvplan/result.hpp"
#include "ssvplan/segment_distance.hpp"

namespace ssvplan {

/// A swept-sphere line: every point within `radius` of the segment p0-p1.
struct Capsule {
  Eigen::Vector3d p0{Eigen::Vector3d::Zero()};  ///< first end point of the axis (metres)
  Eigen::Vector3d p1{Eigen::Vector3d::Zero()};  ///< second end point of the axis (metres)
  double radius{0.0};                           ///< metres, >= 0
};

/// Result of a clearance query between two capsules or two sets of capsules.
struct ClearanceResult {
  double clearance{std::numeric_limits<double>::infinity()};  ///< axis distance - r_a - r_b (metres)
  double distance{std::numeric_limits<double>::infinity()};   ///< distance between the axes (metres)
  int index_a{-1};                                   ///< index of the capsule in set a that attains the minimum
  int index_b{-1};                                   ///< index of the capsule in set b that attains the minimum
  double s{0.0};                                     ///< parameter of point_a on capsule a's axis
  double t{0.0};                                     ///< parameter of point_b on capsule b's axis
  Eigen::Vector3d point_a{Eigen::Vector3d::Zero()};  ///< closest point on capsule a's axis (metres)
  Eigen::Vector3d point_b{Eigen::Vector3d::Zero()};  ///< closest point on capsule b's axis (metres)
  /// Unit vector from point_b to point_a: the direction in which moving capsule a increases the
  /// clearance fastest. Always finite; see separation_direction() for the fallback when the axes meet.
  Eigen::Vector3d direction{Eigen::Vector3d::UnitX()};
};

/// True when every coordinate is finite and the radius is finite and non-negative.
inline bool is_valid(const Capsule& c) noexcept {
  return c.p0.allFinite() && c.p1.allFinite() && std::isfinite(c.radius) && c.radius >= 0.0;
}

namespace internal {

/// Any unit vector orthogonal to v (v need not be normalised; v = 0 gives the x axis).
inline Eigen::Vector3d any_orthogonal(const Eigen::Vector3d& v) noexcept {
  const Eigen::Vector3d a = v.cwiseAbs();
  // Cross with the axis least aligned with v: the result is well away from zero.
  Eigen::Vector3d axis = Eigen::Vector3d::UnitX();
  if (a.y() <= a.x() && a.y() <= a.z())
    axis = Eigen::Vector3d::UnitY();
  else if (a.z() <= a.x() && a.z() <= a.y())
    axis = Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d n = v.cross(axis);
  const double len = n.norm();
  return len > 0.0 ? Eigen::Vector3d(n / len) : Eigen::Vector3d::UnitX();
}

}  // namespace internal

/// Unit direction from capsule b's closest axis point to capsule a's, given the segment query.
///
/// Where the axes meet (offset below 1e-12 of the capsules' scale) the offset has no direction. The
/// fallback is the common normal of the two axes (the direction that separates crossing axes), oriented
/// from b's axis midpoint towards a's; for parallel or degenerate axes, an axis orthogonal to a's segment
/// (or b's) with the same orientation rule. Never NaN for finite input.
inline Eigen::Vector3d separation_direction(const Capsule& a, const Capsule& b, const SegmentDistance& sd) noexcept {
  const Eigen::Vector3d d1 = a.p1 - a.p0;
  const Eigen::Vector3d d2 = b.p1 - b.p0;
  // distance > 1e-12 * scale, compared squared: no square root for the scale on the common path, and a
  // single division (the reciprocal) for the unit vector.
  const double scale_squared = std::max({d1.squaredNorm(), d2.squaredNorm(), (a.p0 - b.p0).squaredNorm()});
  if (sd.distance * sd.distance > 1e-24 * scale_squared) return sd.offset * (1.0 / sd.distance);
  const Eigen::Vector3d mid_offset = 0.5 * ((a.p0 - b.p0) + (a.p1 - b.p1));
  Eigen::Vector3d n = internal::accurate_cross(d1, d2);
  const double nn = n.norm();
  if (nn > 1e-9 * d1.norm() * d2.norm() && nn > 0.0) {
    n /= nn;
  } else if (d1.squaredNorm() >= d2.squaredNorm()) {
    n = internal::any_orthogonal(d1);
  } else {
    n = internal::any_orthogonal(d2);
  }
  return n.dot(mid_offset) < 0.0 ? Eigen::Vector3d(-n) : n;
}

/// Clearance between two capsules. Real-time safe: noexcept, no allocation.
inline ClearanceResult capsule_clearance(const Capsule& a, const Capsule& b) noexcept {
  const SegmentDistance sd = segment_distance(a.p0, a.p1, b.p0, b.p1);
  ClearanceResult out;
  out.distance = sd.distance;
  out.clearance = sd.distance - a.radius - b.radius;
  out.index_a = 0;
  out.index_b = 0;
  out.s = sd.s;
  out.t = sd.t;
  out.point_a = sd.point_a;
  out.point_b = sd.point_b;
  out.direction = separation_direction(a, b, sd);
  return out;
}

/// Clearance only between two capsules: the same value as capsule_clearance().clearance, bit for bit,
/// without closest points or direction (one square root). Real-time safe: noexcept, no allocation.
inline double capsule_clearance_value(const Capsule& a, const Capsule& b) noexcept {
  return segment_distance_value(a.p0, a.p1, b.p0, b.p1) - a.radius - b.radius;
}

namespace internal {

/// The pair of two capsule sets with the smallest clearance, and its segment parameters.
struct PairMinimum {
  double clearance{std::numeric_limits<double>::infinity()};
  double distance{std::numeric_limits<double>::infinity()};
  std::size_t index_a{0};
  std::size_t index_b{0};
  double s{0.0};
  double t{0.0};
};

/// Axis distance of one pair with the arithmetic of segment_distance(), with its parameters.
inline double pair_distance(const Capsule& a, const Capsule& b, SegmentParameters& p) noexcept {
  const Eigen::Vector3d d1 = a.p1 - a.p0;
  const Eigen::Vector3d d2 = b.p1 - b.p0;
  const Eigen::Vector3d r = a.p0 - b.p0;
  p = closest_parameters(r, d1, d2);
  return (r + p.s * d1 - p.t * d2).norm();
}

/// Takes pair (i, j) if it is below the best so far, or ties it earlier in row-major order: the result
/// is then the pair the exhaustive row-major loop with a strict < finds, whatever the evaluation order.
inline void consider_pair(const Capsule* a, const Capsule* b, std::size_t i, std::size_t j, std::size_t count_b,
                          PairMinimum& best) noexcept {
  SegmentParameters p;
  const double distance = pair_distance(a[i], b[j], p);
  const double clearance = distance - a[i].radius - b[j].radius;
  if (clearance < best.clearance ||
      (clearance == best.clearance && i * count_b + j < best.index_a * count_b + best.index_b)) {
    best = {clearance, distance, i, j, p.s, p.t};
  }
}

/// Relative slack on the bounding-sphere lower bound: it covers the rounding of the bound itself and the
/// error of the computed pair clearance (far below 1e-9 of the pair's scale, see segment_distance.hpp),
/// so that a pair is skipped only if its computed clearance cannot reach the best so far.
constexpr double kBoundSlack = 1e-8;
/// Sets up to this size keep centres and reaches in stack buffers (16 x 16 pairs: the robots' capsule
/// cap, and under a page, so no stack probing on entry); larger sets form them per pair.
constexpr std::size_t kBufferedCapsules = 16;

/// True when no pair with centre distance^2 `center_distance_squared` and reach sum `reach` (half
/// lengths plus radii) can have a clearance at or below `best`: the bound
/// (1 - slack) |c_a - c_b| - (1 + slack) reach > best, compared squared (no square root per pair).
/// A NaN anywhere gives false: the pair is evaluated.
inline bool bound_exceeds(double center_distance_squared, double reach, double best) noexcept {
  constexpr double kInverseLowerSlack = 1.0 / (1.0 - kBoundSlack);
  const double limit = (best + (1.0 + kBoundSlack) * reach) * kInverseLowerSlack;
  return limit < 0.0 || center_distance_squared > limit * limit;
}

/// Sets with more pairs than this (and at most kBufferedCapsules capsules each) are culled in packets
/// (search_packed below); up to it, one pair at a time. Measured on the benchmark's sets: packets are
/// 10-20 % faster at 6 x 6 and 10-15 % slower at 4 x 4, where the scalar pass's branches are few and
/// predicted.
constexpr std::size_t kScalarCullingPairs = 16;

/// Index of the lowest set bit of a non-zero word.
inline std::size_t lowest_set_bit(std::uint32_t bits) noexcept {
#if defined(__GNUC__) || defined(__clang__)
  return static_cast<std::size_t>(__builtin_ctz(bits));
#else
  std::size_t index = 0;
  while ((bits & 1u) == 0u) bits >>= 1, ++index;
  return index;
#endif
}

/// The branch and bound of search_min_clearance() on structure-of-arrays buffers, in packets of lanes:
/// centres (ax, ay, az and bx, by, bz) and reaches of both sets, with room for set b's rows padded to
/// whole packets. Evaluates the same pairs as the scalar pass, hence the same result bit for bit:
/// * the squared centre distances of all pairs, a packet at a time, rows padded with a centre at
///   infinity (+inf, never the seed) and a reach of -inf (bound -inf < 0: always culled);
/// * the seed, the first pair with the closest centres, from a packed minimum and a packed compare
///   instead of a chain of dependent compares and branches;
/// * the bounds of all pairs against the seed's clearance, with the arithmetic of bound_exceeds() lane
///   by lane, as candidate bits per row; then the candidates in row-major order, each re-checked
///   against the best so far. The bound only tightens as the best decreases (every step is monotonic),
///   so a pair culled against the seed is culled by the one-pair-at-a-time pass too.
inline void search_packed(const Capsule* a, std::size_t count_a, const Capsule* b, std::size_t count_b,
                          const double* ax, const double* ay, const double* az, const double* reach_a, double* bx,
                          double* by, double* bz, double* reach_b, PairMinimum& best) noexcept {
  constexpr std::size_t kWidth = Lanes::kWidth;
  const std::size_t stride = (count_b + kWidth - 1) / kWidth * kWidth;
  for (std::size_t j = count_b; j < stride; ++j) {
    bx[j] = std::numeric_limits<double>::infinity();
    by[j] = 0.0;
    bz[j] = 0.0;
    reach_b[j] = -std::numeric_limits<double>::infinity();
  }
  alignas(16) double center_distance_squared[kBufferedCapsules * kBufferedCapsules];
  Lanes closest = Lanes::broadcast(std::numeric_limits<double>::infinity());
  for (std::size_t i = 0; i < count_a; ++i) {
    double* row = center_distance_squared + i * stride;
    const Lanes x = Lanes::broadcast(ax[i]);
    const Lanes y = Lanes::broadcast(ay[i]);
    const Lanes z = Lanes::broadcast(az[i]);
    for (std::size_t j = 0; j < stride; j += kWidth) {
      const Lanes dx = x - Lanes::load(bx + j);
      const Lanes dy = y - Lanes::load(by + j);
      const Lanes dz = z - Lanes::load(bz + j);
      const Lanes squared = dx * dx + dy * dy + dz * dz;
      squared.store(row + j);
      closest = min(closest, squared);
    }
  }
  alignas(16) double lanes[kWidth];
  closest.store(lanes);
  double lowest = lanes[0];
  for (std::size_t l = 1; l < kWidth; ++l) lowest = std::min(lowest, lanes[l]);
  std::size_t first_i = 0;
  std::size_t first_j = 0;
  const std::uint32_t real_columns = (std::uint32_t{1} << count_b) - 1u;  // not the padding
  const Lanes target = Lanes::broadcast(lowest);
  for (std::size_t i = 0; i < count_a; ++i) {
    std::uint32_t bits = 0;
    for (std::size_t j = 0; j < stride; j += kWidth)
      bits |= static_cast<std::uint32_t>((Lanes::load(center_distance_squared + i * stride + j) == target).bits()) << j;
    bits &= real_columns;
    if (bits != 0) {
      first_i = i;
      first_j = lowest_set_bit(bits);
      break;
    }
  }
  consider_pair(a, b, first_i, first_j, count_b, best);
  constexpr double kInverseLowerSlack = 1.0 / (1.0 - kBoundSlack);
  const Lanes seed_clearance = Lanes::broadcast(best.clearance);
  const Lanes zero = Lanes::broadcast(0.0);
  const Lanes upper_slack = Lanes::broadcast(1.0 + kBoundSlack);
  const Lanes inverse_lower_slack = Lanes::broadcast(kInverseLowerSlack);
  std::uint32_t row_candidates[kBufferedCapsules];
  for (std::size_t i = 0; i < count_a; ++i) {
    const Lanes reach_i = Lanes::broadcast(reach_a[i]);
    std::uint32_t bits = 0;
    for (std::size_t j = 0; j < stride; j += kWidth) {
      const Lanes limit = (seed_clearance + upper_slack * (reach_i + Lanes::load(reach_b + j))) * inverse_lower_slack;
      const auto exceeds = limit < zero || Lanes::load(center_distance_squared + i * stride + j) > limit * limit;
      bits |= static_cast<std::uint32_t>((!exceeds).bits()) << j;
    }
    row_candidates[i] = bits;
  }
  row_candidates[first_i] &= ~(std::uint32_t{1} << first_j);
  for (std::size_t i = 0; i < count_a; ++i) {
    for (std::uint32_t bits = row_candidates[i]; bits != 0; bits &= bits - 1u) {
      const std::size_t j = lowest_set_bit(bits);
      if (!bound_exceeds(center_distance_squared[i * stride + j], reach_a[i] + reach_b[j], best.clearance))
        consider_pair(a, b, i, j, count_b, best);
    }
  }
}

/// Half length plus radius of a capsule: the radius of its bounding sphere about the axis midpoint.
inline double reach(const Capsule& c) noexcept { return 0.5 * (c.p1 - c.p0).norm() + c.radius; }

/// The minimum over all pairs, by branch and bound. |c_a - c_b| - h_a - h_b - r_a - r_b (c: axis
/// midpoint, h: half length, r: radius) bounds a pair's clearance from below. The pair with the closest
/// centres is evaluated first; its clearance then skips nearly every other pair in one row-major pass
/// that evaluates only the pairs whose bound does not exceed the best so far. Same pair, same value as
/// the exhaustive loop. Inputs must be valid and the sets non-empty. Buffered sets with more than
/// kScalarCullingPairs pairs run the same search in packets (search_packed).
inline PairMinimum search_min_clearance(const Capsule* a, std::size_t count_a, const Capsule* b,
                                        std::size_t count_b) noexcept {
  PairMinimum best;
  if (count_a * count_b == 1) {
    consider_pair(a, b, 0, 0, count_b, best);
    return best;
  }
  auto center = [](const Capsule& c) -> Eigen::Vector3d { return 0.5 * (c.p0 + c.p1); };
  if (count_a > kBufferedCapsules || count_b > kBufferedCapsules) {
    for (std::size_t i = 0; i < count_a; ++i) {
      const Eigen::Vector3d center_a = center(a[i]);
      const double reach_a = reach(a[i]);
      for (std::size_t j = 0; j < count_b; ++j)
        if (!bound_exceeds((center_a - center(b[j])).squaredNorm(), reach_a + reach(b[j]), best.clearance))
          consider_pair(a, b, i, j, count_b, best);
    }
    return best;
  }
  // Structure of arrays: centres, and reaches whose square roots run in single precision, four to a
  // packed SSE2 instruction (Eigen arrays): a double square root costs as much as a whole bound here.
  // The float length is rounded up (relative error of the conversions and the root below 2e-7, plus an
  // absolute 1e-19 m for lengths whose square underflows a float), so the bound stays a lower bound.
  alignas(16) double ax[kBufferedCapsules], ay[kBufferedCapsules], az[kBufferedCapsules];
  alignas(16) double bx[kBufferedCapsules], by[kBufferedCapsules], bz[kBufferedCapsules];
  alignas(16) double reach_a[kBufferedCapsules], reach_b[kBufferedCapsules];
  auto fill = [&center](const Capsule* c, std::size_t count, double* x, double* y, double* z, double* r) {
    alignas(16) float length[kBufferedCapsules];
    for (std::size_t k = 0; k < count; ++k) {
      const Eigen::Vector3d m = center(c[k]);
      x[k] = m.x();
      y[k] = m.y();
      z[k] = m.z();
      length[k] = static_cast<float>((c[k].p1 - c[k].p0).squaredNorm());
    }
    Eigen::Map<Eigen::ArrayXf> lengths(length, static_cast<Eigen::Index>(count));
    lengths = lengths.sqrt();
    for (std::size_t k = 0; k < count; ++k)
      r[k] = (0.5 * (1.0 + 1e-6)) * static_cast<double>(length[k]) + 1e-19 + c[k].radius;
  };
  fill(a, count_a, ax, ay, az, reach_a);
  fill(b, count_b, bx, by, bz, reach_b);
  if (count_a * count_b > kScalarCullingPairs) {
    search_packed(a, count_a, b, count_b, ax, ay, az, reach_a, bx, by, bz, reach_b, best);
    return best;
  }
  alignas(16) double center_distance_squared[kBufferedCapsules * kBufferedCapsules];
  for (std::size_t i = 0; i < count_a; ++i) {
    double* row = center_distance_squared + i * count_b;
    for (std::size_t j = 0; j < count_b; ++j) {
      const double dx = ax[i] - bx[j];
      const double dy = ay[i] - by[j];
      const double dz = az[i] - bz[j];
      row[j] = dx * dx + dy * dy + dz * dz;
    }
  }
  std::size_t first = 0;
  const std::size_t pairs = count_a * count_b;
  for (std::size_t k = 1; k < pairs; ++k)
    if (center_distance_squared[k] < center_distance_squared[first]) first = k;
  consider_pair(a, b, first / count_b, first % count_b, count_b, best);
  for (std::size_t i = 0; i < count_a; ++i) {
    const double* row = center_distance_squared + i * count_b;
    for (std::size_t j = 0; j < count_b; ++j)
      if (i * count_b + j != first && !bound_exceeds(row[j], reach_a[i] + reach_b[j], best.clearance))
        consider_pair(a, b, i, j, count_b, best);
  }
  return best;
}

/// The error check shared by the set queries, without a branch per capsule: x * 0 is 0 for every
/// finite x and NaN otherwise, so sums of such products tell whether every coordinate is finite.
inline Result check_sets(const Capsule* a, std::size_t count_a, const Capsule* b, std::size_t count_b) noexcept {
  if (count_a == 0 || count_b == 0) return Result::ErrorEmptyInput;
  if (a == nullptr || b == nullptr) return Result::ErrorInvalidInput;
  Eigen::Vector3d zero_if_finite = Eigen::Vector3d::Zero();
  double radius_zero_if_finite = 0.0;
  double min_radius = std::numeric_limits<double>::infinity();
  auto add = [&](const Capsule& c) {
    zero_if_finite += c.p0 * 0.0 + c.p1 * 0.0;
    radius_zero_if_finite += c.radius * 0.0;
    min_radius = std::min(min_radius, c.radius);
  };
  for (std::size_t i = 0; i < count_a; ++i) add(a[i]);
  for (std::size_t j = 0; j < count_b; ++j) add(b[j]);
  const bool finite = zero_if_finite.x() == 0.0 && zero_if_finite.y() == 0.0 && zero_if_finite.z() == 0.0 &&
                      radius_zero_if_finite == 0.0;
  return finite && min_radius >= 0.0 ? Result::Ok : Result::ErrorInvalidInput;
}

}  // namespace internal

/// Minimal clearance over all pairs (i, j) of set a (count_a capsules) and set b (count_b capsules).
///
/// If `pair_clearances` is not null it receives the clearance of every pair, row-major
/// (pair_clearances[i * count_b + j]); it must hold count_a * count_b doubles.
/// Returns Result::Ok, or an error with `out` untouched: ErrorEmptyInput for an empty set,
/// ErrorInvalidInput for a null pointer, a non-finite coordinate or a negative radius.
/// Without `pair_clearances` the pairs are searched by branch and bound on bounding spheres (see
/// internal::search_min_clearance): the same pair and the same value, bit for bit, as the exhaustive
/// loop, which runs when `pair_clearances` is given. Ties go to the first pair in row-major order.
/// Real-time safe: noexcept, no allocation, cost at most count_a * count_b segment queries.
inline Result min_clearance(const Capsule* a, std::size_t count_a, const Capsule* b, std::size_t count_b,
                            ClearanceResult& out, double* pair_clearances = nullptr) noexcept {
  const Result status = internal::check_sets(a, count_a, b, count_b);
  if (status != Result::Ok) return status;

  internal::PairMinimum best;
  if (pair_clearances != nullptr) {
    // Every pair is wanted: the exhaustive row-major loop.
    for (std::size_t i = 0; i < count_a; ++i)
      for (std::size_t j = 0; j < count_b; ++j) {
        internal::SegmentParameters p;
        const double distance = internal::pair_distance(a[i], b[j], p);
        const double clearance = distance - a[i].radius - b[j].radius;
        pair_clearances[i * count_b + j] = clearance;
        if (clearance < best.clearance) best = {clearance, distance, i, j, p.s, p.t};
      }
  } else {
    best = internal::search_min_clearance(a, count_a, b, count_b);
  }
  // Points and direction for the best pair only, from its parameters: the arithmetic of segment_distance().
  const Capsule& ca = a[best.index_a];
  const Capsule& cb = b[best.index_b];
  const Eigen::Vector3d d1 = ca.p1 - ca.p0;
  const Eigen::Vector3d d2 = cb.p1 - cb.p0;
  SegmentDistance sd;
  sd.s = best.s;
  sd.t = best.t;
  sd.offset = (ca.p0 - cb.p0) + best.s * d1 - best.t * d2;
  sd.distance = best.distance;  // sd.offset.norm(), already formed by the search
  sd.point_a = ca.p0 + best.s * d1;
  sd.point_b = cb.p0 + best.t * d2;
  out.clearance = best.clearance;
  out.distance = sd.distance;
  out.index_a = static_cast<int>(best.index_a);
  out.index_b = static_cast<int>(best.index_b);
  out.s = sd.s;
  out.t = sd.t;
  out.point_a = sd.point_a;
  out.point_b = sd.point_b;
  out.direction = separation_direction(ca, cb, sd);
  return Result::Ok;
}

/// The minimal clearance only (metres): the same value as min_clearance().clearance, bit for bit,
/// without closest points or direction. Same errors (with `clearance` untouched).
/// Real-time safe: noexcept, no allocation.
inline Result min_clearance_value(const Capsule* a, std::size_t count_a, const Capsule* b, std::size_t count_b,
                                  double& clearance) noexcept {
  const Result status = internal::check_sets(a, count_a, b, count_b);
  if (status != Result::Ok) return status;
  clearance = internal::search_min_clearance(a, count_a, b, count_b).clearance;
  return Result::Ok;
}

/// Same query over any two contiguous containers of Capsule (std::array, std::vector, ...).
template <class ContainerA, class ContainerB>
Result min_clearance(const ContainerA& a, const ContainerB& b, ClearanceResult& out,
                     double* pair_clearances = nullptr) noexcept {
  return min_clearance(a.data(), a.size(), b.data(), b.size(), out, pair_clearances);
}

/// min_clearance_value() over any two contiguous containers of Capsule.
template <class ContainerA, class ContainerB>
Result min_clearance_value(const ContainerA& a, const ContainerB& b, double& clearance) noexcept {
  return min_clearance_value(a.data(), a.size(), b.data(), b.size(), clearance);
}

}  // namespace ssvplan
