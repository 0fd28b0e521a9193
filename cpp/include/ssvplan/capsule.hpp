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

/// The bound on every |coordinate| and radius the queries take (metres, or any consistent unit): 2^101,
/// about 2.5e30, beyond any use and far below where the segment query's products (fourth powers of
/// coordinate differences) overflow, about 1e76. A value at or above it is invalid input: past the
/// overflow a pair reads as infinitely far apart. A power of two so that the set queries test it with
/// their finiteness test: x * 2^923 overflows exactly when |x| >= 2^101.
constexpr double kMaxCoordinate = 0x1p101;

/// True when every coordinate of v is below kMaxCoordinate in magnitude (the shared test of the setup
/// checks; finiteness is tested on its own where a message tells the two apart).
inline bool within_max_coordinate(const Eigen::Vector3d& v) noexcept {
  return v.cwiseAbs().maxCoeff() < kMaxCoordinate;
}

/// True when every coordinate is finite and the radius is finite and non-negative, all of them below
/// kMaxCoordinate in magnitude.
inline bool is_valid(const Capsule& c) noexcept {
  return c.p0.allFinite() && c.p1.allFinite() && std::isfinite(c.radius) && c.radius >= 0.0 &&
         within_max_coordinate(c.p0) && within_max_coordinate(c.p1) && c.radius < kMaxCoordinate;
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
SSVPLAN_ALWAYS_INLINE double pair_distance(const Capsule& a, const Capsule& b, SegmentParameters& p) noexcept {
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
/// Absolute slack per metre of coordinate (the largest |coordinate| of a capsule's axis midpoint): the
/// rounding of the midpoints, and of the pair query's differences of coordinates, is relative to the
/// coordinates, not to the pair (two micrometre capsules 1000 m from the origin). About 450 times the
/// bound on that rounding; 1e-13 m for a capsule 1 m from the origin.
constexpr double kCoordinateSlack = 1e-13;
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

/// True when the gap between the two capsules' projections onto the line through their centres exceeds
/// `best`: with d = c_b - c_a and h the half axes, every point of a's axis projects onto d / |d| within
/// |h_a . d| / |d| of c_a, every point of b's within |h_b . d| / |d| of c_b, so
/// |d| - (|h_a . d| + |h_b . d|) / |d| - r_a - r_b bounds the pair's clearance from below. It never
/// exceeds bound_exceeds()'s |d| - |h_a| - |h_b| - r_a - r_b and is the clearance itself for parallel
/// axes side by side: long links near each other, where the sphere bound culls little. The slack is
/// bound_exceeds()'s, relative to |d| and to the spread, plus kBoundSlack * `reach` (the sum of half
/// lengths and radii) for the rounding of the dot products, which is relative to |h| |d|, not to
/// |h . d|, and `coordinate_slack` (kCoordinateSlack times both capsules' coordinate magnitudes, which
/// `reach` includes too). A zero |d| gives NaN or -inf: false, the pair is evaluated.
inline bool projected_exceeds(const Eigen::Vector3d& d, double distance_squared, const Eigen::Vector3d& half_a,
                              const Eigen::Vector3d& half_b, double radii, double reach, double coordinate_slack,
                              double best) noexcept {
  const double distance = std::sqrt(distance_squared);
  const double spread = (std::abs(half_a.dot(d)) + std::abs(half_b.dot(d))) / distance + radii;
  return (1.0 - kBoundSlack) * distance - (1.0 + kBoundSlack) * spread - kBoundSlack * reach - coordinate_slack > best;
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

/// A buffered capsule set as structure of arrays: axis midpoints, half axes and reaches (half length
/// plus radius plus the coordinate slack: the radius of the bounding sphere about the
/// midpoint). Set b's rows have room for padding to whole packets.
struct SetBuffers {
  alignas(16) double x[kBufferedCapsules];
  alignas(16) double y[kBufferedCapsules];
  alignas(16) double z[kBufferedCapsules];
  alignas(16) double hx[kBufferedCapsules];
  alignas(16) double hy[kBufferedCapsules];
  alignas(16) double hz[kBufferedCapsules];
  alignas(16) double reach[kBufferedCapsules];
  alignas(16) double slack[kBufferedCapsules];  ///< kCoordinateSlack * the midpoint's largest |coordinate|

  /// One pass over the capsules. The reach's half length is a double square root, correctly rounded:
  /// its relative error (a few ulp with the sums) is far inside kBoundSlack, which the bounds apply to
  /// the reach, and 1e-153 m covers the absolute error where the squared length underflows. (An earlier version took
  /// the roots in single precision, four to a packed instruction, and rounded them up: measured here, the conversions
  /// and the extra passes cost twice the four double roots they saved.)
  ///
  /// Returns whether every capsule is valid (is_valid(): finite, coordinates and radius below
  /// kMaxCoordinate in magnitude, radius >= 0), tested on the values it loads: the set queries check
  /// their buffered sets here instead of in a pass of their own (check_set()).
  bool fill(const Capsule* c, std::size_t count) noexcept {
    // Lanes::kWidth capsules at a time, each field read across the capsules (Capsule is seven doubles).
    // Where the last packet runs past the set, its last lane repeats the last capsule: what it writes
    // lies in the padding, which the loop after this one sets where the searches read it.
    static_assert(sizeof(Capsule) == 7 * sizeof(double), "Capsule: p0, p1, radius, without padding");
    constexpr auto kStride = static_cast<std::ptrdiff_t>(sizeof(Capsule) / sizeof(double));
    const Lanes half = Lanes::broadcast(0.5);
    const Lanes underflow = Lanes::broadcast(1e-153);
    const Lanes slack_per_metre = Lanes::broadcast(kCoordinateSlack);
    const Lanes bound = Lanes::broadcast(kMaxCoordinate);
    const Lanes zero = Lanes::broadcast(0.0);
    auto valid = Lanes::Mask::from_bits(Lanes::kAllLanes);
    for (std::size_t k = 0; k < count; k += Lanes::kWidth) {
      const std::ptrdiff_t stride = k + 1 < count ? kStride : 0;
      const double* p0 = c[k].p0.data();
      const double* p1 = c[k].p1.data();
      const Lanes x0 = Lanes::load_strided(p0, stride);
      const Lanes y0 = Lanes::load_strided(p0 + 1, stride);
      const Lanes z0 = Lanes::load_strided(p0 + 2, stride);
      const Lanes x1 = Lanes::load_strided(p1, stride);
      const Lanes y1 = Lanes::load_strided(p1 + 1, stride);
      const Lanes z1 = Lanes::load_strided(p1 + 2, stride);
      const Lanes mx = half * (x0 + x1);
      const Lanes my = half * (y0 + y1);
      const Lanes mz = half * (z0 + z1);
      const Lanes dx = x1 - x0;
      const Lanes dy = y1 - y0;
      const Lanes dz = z1 - z0;
      mx.store(x + k);
      my.store(y + k);
      mz.store(z + k);
      (half * dx).store(hx + k);
      (half * dy).store(hy + k);
      (half * dz).store(hz + k);
      const Lanes coordinate = slack_per_metre * max(max(abs(mx), abs(my)), abs(mz));
      coordinate.store(slack + k);
      const Lanes radius = Lanes::load_strided(&c[k].radius, stride);
      (half * sqrt(dx * dx + dy * dy + dz * dz) + underflow + radius + coordinate).store(reach + k);
      // |v| < bound is false for NaN and infinities too; zero <= radius is false for NaN.
      valid = valid && abs(x0) < bound && abs(y0) < bound && abs(z0) < bound && abs(x1) < bound && abs(y1) < bound &&
              abs(z1) < bound && radius < bound && zero <= radius;
    }
    // Padding to whole packets, for search_packed() when this is set b: a centre at infinity (+inf,
    // never the seed) and a reach of -inf (bound -inf < 0: always culled).
    for (std::size_t k = count; k % Lanes::kWidth != 0; ++k) {
      x[k] = std::numeric_limits<double>::infinity();
      y[k] = 0.0;
      z[k] = 0.0;
      reach[k] = -std::numeric_limits<double>::infinity();
    }
    return valid.bits() == Lanes::kAllLanes;
  }
};

/// The projected bound of culled(), for a pair the sphere bound kept (`reach`: both reaches).
inline bool projected_culled(const Capsule* a, const SetBuffers& sa, std::size_t i, const Capsule* b,
                             const SetBuffers& sb, std::size_t j, double center_distance_squared, double reach,
                             double best) noexcept {
  return projected_exceeds(Eigen::Vector3d(sa.x[i] - sb.x[j], sa.y[i] - sb.y[j], sa.z[i] - sb.z[j]),
                           center_distance_squared, Eigen::Vector3d(sa.hx[i], sa.hy[i], sa.hz[i]),
                           Eigen::Vector3d(sb.hx[j], sb.hy[j], sb.hz[j]), a[i].radius + b[j].radius, reach,
                           sa.slack[i] + sb.slack[j], best);
}

/// Whether pair (i, j), centre distance^2 `center_distance_squared`, is culled against `best`: first the
/// sphere bound (no square root), then, for the pairs it keeps, the projected bound.
inline bool culled(const Capsule* a, const SetBuffers& sa, std::size_t i, const Capsule* b, const SetBuffers& sb,
                   std::size_t j, double center_distance_squared, double best) noexcept {
  const double reach = sa.reach[i] + sb.reach[j];
  return bound_exceeds(center_distance_squared, reach, best) ||
         projected_culled(a, sa, i, b, sb, j, center_distance_squared, reach, best);
}

/// The branch and bound of search_min_clearance() on the buffers, in packets of lanes. Evaluates the
/// same pairs as the scalar pass, hence the same result bit for bit:
/// * the squared centre distances of all pairs, a packet at a time, over set b's padded rows;
/// * the seed, the first pair with the closest centres, from a packed minimum and a packed compare
///   instead of a chain of dependent compares and branches;
/// * the sphere bounds of all pairs against the best after the seed, with the arithmetic of
///   bound_exceeds() lane by lane, as candidate bits per row; then the candidates in row-major order,
///   each re-checked against the best so far (culled()). Every bound only tightens as the best
///   decreases (every step is monotonic), so a pair culled against the seed is culled by the
///   one-pair-at-a-time pass too.
inline void search_packed(const Capsule* a, std::size_t count_a, const Capsule* b, std::size_t count_b,
                          const SetBuffers& sa, const SetBuffers& sb, PairMinimum& best) noexcept {
  constexpr std::size_t kWidth = Lanes::kWidth;
  const std::size_t stride = (count_b + kWidth - 1) / kWidth * kWidth;  // set b's padding: SetBuffers::fill
  alignas(16) double center_distance_squared[kBufferedCapsules * kBufferedCapsules];
  Lanes closest = Lanes::broadcast(std::numeric_limits<double>::infinity());
  for (std::size_t i = 0; i < count_a; ++i) {
    double* row = center_distance_squared + i * stride;
    const Lanes x = Lanes::broadcast(sa.x[i]);
    const Lanes y = Lanes::broadcast(sa.y[i]);
    const Lanes z = Lanes::broadcast(sa.z[i]);
    for (std::size_t j = 0; j < stride; j += kWidth) {
      const Lanes dx = x - Lanes::load(sb.x + j);
      const Lanes dy = y - Lanes::load(sb.y + j);
      const Lanes dz = z - Lanes::load(sb.z + j);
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
  if (!culled(a, sa, first_i, b, sb, first_j, lowest, best.clearance))  // the seed's squared distance is `lowest`
    consider_pair(a, b, first_i, first_j, count_b, best);
  constexpr double kInverseLowerSlack = 1.0 / (1.0 - kBoundSlack);
  const Lanes seed_clearance = Lanes::broadcast(best.clearance);
  const Lanes zero = Lanes::broadcast(0.0);
  const Lanes upper_slack = Lanes::broadcast(1.0 + kBoundSlack);
  const Lanes inverse_lower_slack = Lanes::broadcast(kInverseLowerSlack);
  std::uint32_t row_candidates[kBufferedCapsules];
  for (std::size_t i = 0; i < count_a; ++i) {
    const Lanes reach_i = Lanes::broadcast(sa.reach[i]);
    std::uint32_t bits = 0;
    for (std::size_t j = 0; j < stride; j += kWidth) {
      const Lanes limit = (seed_clearance + upper_slack * (reach_i + Lanes::load(sb.reach + j))) * inverse_lower_slack;
      const auto exceeds = limit < zero || Lanes::load(center_distance_squared + i * stride + j) > limit * limit;
      bits |= static_cast<std::uint32_t>((!exceeds).bits()) << j;
    }
    row_candidates[i] = bits;
  }
  row_candidates[first_i] &= ~(std::uint32_t{1} << first_j);
  for (std::size_t i = 0; i < count_a; ++i) {
    for (std::uint32_t bits = row_candidates[i]; bits != 0; bits &= bits - 1u) {
      const std::size_t j = lowest_set_bit(bits);
      if (!culled(a, sa, i, b, sb, j, center_distance_squared[i * stride + j], best.clearance))
        consider_pair(a, b, i, j, count_b, best);
    }
  }
}

/// kCoordinateSlack times the largest |coordinate| of a capsule's axis midpoint.
inline double coordinate_slack(const Capsule& c) noexcept {
  return kCoordinateSlack * (0.5 * (c.p0 + c.p1)).cwiseAbs().maxCoeff();
}

/// The search of search_min_clearance() below on sets already in buffers (both at most kBufferedCapsules capsules,
/// valid and non-empty, `sa` and `sb` filled from them): for callers that query one set against several others.
inline PairMinimum search_buffered(const Capsule* a, const SetBuffers& sa, std::size_t count_a, const Capsule* b,
                                   const SetBuffers& sb, std::size_t count_b,
                                   double limit = std::numeric_limits<double>::infinity()) noexcept {
  PairMinimum best;
  best.clearance = limit;
  if (count_a * count_b == 1) {
    consider_pair(a, b, 0, 0, count_b, best);
    return best;
  }
  if (count_a * count_b > kScalarCullingPairs) {
    search_packed(a, count_a, b, count_b, sa, sb, best);
    return best;
  }
  // The squared centre distances, and the seed: the first pair with the closest centres.
  alignas(16) double center_distance_squared[kBufferedCapsules * kBufferedCapsules];
  std::size_t first_i = 0;
  std::size_t first_j = 0;
  double first_squared = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < count_a; ++i) {
    double* row = center_distance_squared + i * count_b;
    for (std::size_t j = 0; j < count_b; ++j) {
      const double dx = sa.x[i] - sb.x[j];
      const double dy = sa.y[i] - sb.y[j];
      const double dz = sa.z[i] - sb.z[j];
      const double squared = dx * dx + dy * dy + dz * dz;
      row[j] = squared;
      // Selects, not a branch: on random sets the running minimum changes unpredictably. The seed's
      // row and column as they are (a flat index took a division and a remainder on the way to it).
      const bool closer = squared < first_squared;
      first_i = closer ? i : first_i;
      first_j = closer ? j : first_j;
      first_squared = closer ? squared : first_squared;
    }
  }
  if (!culled(a, sa, first_i, b, sb, first_j, first_squared, best.clearance))
    consider_pair(a, b, first_i, first_j, count_b, best);
  // The seed is done: a centre distance of +inf culls it in the pass below, whose best is now finite
  // (the seed's clearance, or a finite limit). Were the limit so large that its square overflows, the
  // seed would be evaluated again, and consider_pair() keeps the same pair.
  center_distance_squared[first_i * count_b + first_j] = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < count_a; ++i) {
    const double* row = center_distance_squared + i * count_b;
    for (std::size_t j = 0; j < count_b; ++j) {
      // The sphere bound here, where it culls most pairs without a call; the projected one out of line.
      const double reach = sa.reach[i] + sb.reach[j];
      if (bound_exceeds(row[j], reach, best.clearance)) continue;
      if (!projected_culled(a, sa, i, b, sb, j, row[j], reach, best.clearance))
        consider_pair(a, b, i, j, count_b, best);
    }
  }
  return best;
}

/// Half length plus radius of a capsule, plus its coordinate slack: the radius of its bounding sphere
/// about the axis midpoint, as the bounds use it.
inline double reach(const Capsule& c) noexcept { return 0.5 * (c.p1 - c.p0).norm() + c.radius + coordinate_slack(c); }

/// The minimum over all pairs below `limit`, by branch and bound: `best` starts at `limit`, and a pair
/// is evaluated only if its lower bounds (the sphere bound |c_a - c_b| - h_a - h_b - r_a - r_b, c: axis
/// midpoint, h: half length, r: radius, then the projected bound) do not exceed the best so far. The
/// pair with the closest centres is evaluated first; its clearance then skips nearly every other pair
/// in one row-major pass. Below the limit: the same pair, same value as the exhaustive loop. When no
/// pair is below it, the clearance is `limit` (index 0, 0). Inputs must be valid and the sets
/// non-empty. Buffered sets with more than kScalarCullingPairs pairs run the same search in packets
/// (search_packed).
inline PairMinimum search_min_clearance(const Capsule* a, std::size_t count_a, const Capsule* b, std::size_t count_b,
                                        double limit = std::numeric_limits<double>::infinity()) noexcept {
  PairMinimum best;
  best.clearance = limit;
  if (count_a == 0 || count_b == 0) return best;  // excluded by the callers; also tells the compiler so
  if (count_a * count_b == 1) {
    consider_pair(a, b, 0, 0, count_b, best);
    return best;
  }
  if (count_a > kBufferedCapsules || count_b > kBufferedCapsules) {
    auto center = [](const Capsule& c) -> Eigen::Vector3d { return 0.5 * (c.p0 + c.p1); };
    auto half = [](const Capsule& c) -> Eigen::Vector3d { return 0.5 * (c.p1 - c.p0); };
    for (std::size_t i = 0; i < count_a; ++i) {
      const Eigen::Vector3d center_a = center(a[i]);
      const double reach_a = reach(a[i]);
      for (std::size_t j = 0; j < count_b; ++j) {
        const Eigen::Vector3d d = center_a - center(b[j]);
        const double distance_squared = d.squaredNorm();
        const double reach_sum = reach_a + reach(b[j]);
        if (bound_exceeds(distance_squared, reach_sum, best.clearance) ||
            projected_exceeds(d, distance_squared, half(a[i]), half(b[j]), a[i].radius + b[j].radius, reach_sum,
                              coordinate_slack(a[i]) + coordinate_slack(b[j]), best.clearance))
          continue;
        consider_pair(a, b, i, j, count_b, best);
      }
    }
    return best;
  }
  SetBuffers sa;
  SetBuffers sb;
  sa.fill(a, count_a);
  sb.fill(b, count_b);
  return search_buffered(a, sa, count_a, b, sb, count_b, limit);
}

/// The error check of one set of the set queries, without a branch per capsule: x * 0 is 0 for every
/// finite x and NaN otherwise, so sums of such products tell whether every coordinate is finite (and,
/// scaled first, below kMaxCoordinate).
inline Result check_set(const Capsule* c, std::size_t count) noexcept {
  if (count == 0) return Result::ErrorEmptyInput;
  if (c == nullptr) return Result::ErrorInvalidInput;
  // x * 2^923 is exact, and infinite exactly when |x| >= 2^101 = kMaxCoordinate; times 0 it is then NaN.
  constexpr double kScale = 0x1p923;
  Eigen::Vector3d zero_if_finite = Eigen::Vector3d::Zero();
  double radius_zero_if_finite = 0.0;
  double min_radius = std::numeric_limits<double>::infinity();
  for (std::size_t k = 0; k < count; ++k) {
    zero_if_finite += (c[k].p0 * kScale) * 0.0 + (c[k].p1 * kScale) * 0.0;
    radius_zero_if_finite += (c[k].radius * kScale) * 0.0;
    min_radius = std::min(min_radius, c[k].radius);
  }
  const bool finite = zero_if_finite.x() == 0.0 && zero_if_finite.y() == 0.0 && zero_if_finite.z() == 0.0 &&
                      radius_zero_if_finite == 0.0;
  return finite && min_radius >= 0.0 ? Result::Ok : Result::ErrorInvalidInput;
}

/// The error check shared by the set queries: an empty set first, then a null or invalid one.
inline Result check_sets(const Capsule* a, std::size_t count_a, const Capsule* b, std::size_t count_b) noexcept {
  if (count_a == 0 || count_b == 0) return Result::ErrorEmptyInput;
  const Result status = check_set(a, count_a);
  return status != Result::Ok ? status : check_set(b, count_b);
}

/// check_sets() and then search_min_clearance(), into `best`: buffered sets of more than one pair are
/// checked by SetBuffers::fill() as they are filled, without a pass of their own. The same status and
/// the same result.
inline Result checked_search(const Capsule* a, std::size_t count_a, const Capsule* b, std::size_t count_b, double limit,
                             PairMinimum& best) noexcept {
  if (count_a == 0 || count_b == 0) return Result::ErrorEmptyInput;
  if (count_a * count_b > 1 && count_a <= kBufferedCapsules && count_b <= kBufferedCapsules) {
    if (a == nullptr || b == nullptr) return Result::ErrorInvalidInput;
    SetBuffers sa;
    SetBuffers sb;
    const bool valid_a = sa.fill(a, count_a);
    const bool valid_b = sb.fill(b, count_b);
    if (!(valid_a && valid_b)) return Result::ErrorInvalidInput;
    best = search_buffered(a, sa, count_a, b, sb, count_b, limit);
    return Result::Ok;
  }
  const Result status = check_sets(a, count_a, b, count_b);
  if (status != Result::Ok) return status;
  best = search_min_clearance(a, count_a, b, count_b, limit);
  return Result::Ok;
}

/// The full result of the pair the search found (index_a, index_b of sets a and b): points and direction
/// from its parameters, with the arithmetic of segment_distance().
inline void pair_result(const Capsule* a, const Capsule* b, const PairMinimum& best, ClearanceResult& out) noexcept {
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
}

}  // namespace internal

/// Minimal clearance over all pairs (i, j) of set a (count_a capsules) and set b (count_b capsules).
///
/// If `pair_clearances` is not null it receives the clearance of every pair, row-major
/// (pair_clearances[i * count_b + j]); it must hold count_a * count_b doubles.
/// Returns Result::Ok, or an error with `out` untouched: ErrorEmptyInput for an empty set,
/// ErrorInvalidInput for a null pointer, a non-finite coordinate, a negative radius or a coordinate or
/// radius at or beyond kMaxCoordinate.
/// Without `pair_clearances` the pairs are searched by branch and bound on bounding spheres and on the
/// capsules' projections onto their centre line (see internal::search_min_clearance): the same pair and
/// the same value, bit for bit, as the exhaustive loop, which runs when `pair_clearances` is given.
/// Ties go to the first pair in row-major order.
/// Real-time safe: noexcept, no allocation, cost at most count_a * count_b segment queries.
inline Result min_clearance(const Capsule* a, std::size_t count_a, const Capsule* b, std::size_t count_b,
                            ClearanceResult& out, double* pair_clearances = nullptr) noexcept {
  internal::PairMinimum best;
  if (pair_clearances != nullptr) {
    const Result status = internal::check_sets(a, count_a, b, count_b);
    if (status != Result::Ok) return status;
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
    const Result status =
        internal::checked_search(a, count_a, b, count_b, std::numeric_limits<double>::infinity(), best);
    if (status != Result::Ok) return status;
  }
  internal::pair_result(a, b, best, out);
  return Result::Ok;
}

/// The minimal clearance only (metres): the same value as min_clearance().clearance, bit for bit,
/// without closest points or direction. Same errors (with `clearance` untouched).
///
/// With a `limit`, `clearance` receives min(limit, the minimal clearance), and only pairs that may lie
/// below the limit are evaluated: for callers that read the value only below a threshold (a margin,
/// or the minimum over other sets so far). A NaN limit is ErrorInvalidInput. Real-time safe: noexcept,
/// no allocation.
inline Result min_clearance_value(const Capsule* a, std::size_t count_a, const Capsule* b, std::size_t count_b,
                                  double& clearance, double limit = std::numeric_limits<double>::infinity()) noexcept {
  if (count_a == 0 || count_b == 0) return Result::ErrorEmptyInput;
  if (std::isnan(limit)) return Result::ErrorInvalidInput;
  internal::PairMinimum best;
  const Result status = internal::checked_search(a, count_a, b, count_b, limit, best);
  if (status != Result::Ok) return status;
  clearance = best.clearance;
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
Result min_clearance_value(const ContainerA& a, const ContainerB& b, double& clearance,
                           double limit = std::numeric_limits<double>::infinity()) noexcept {
  return min_clearance_value(a.data(), a.size(), b.data(), b.size(), clearance, limit);
}

}  // namespace ssvplan
