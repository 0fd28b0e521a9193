// Closest points between two 3-D line segments, in closed form.
//
// Units: metres (any consistent unit works; the tolerances are relative to the problem's scale).
//
// Accuracy notes, because this is where the classic implementations fail:
// * Everything is computed from the difference vectors d1 = a1 - a0, d2 = b1 - b0, r = a0 - b0 and the
//   distance from w = r + s*d1 - t*d2, never from points in absolute coordinates, so segments 1000 m away
//   from the origin keep their sub-nanometre accuracy.
// * Below 0.01 rad between the segments, the line-line parameter uses the cross-product form
//   s = ((b0 - a0) x d2).n / |n|^2 with n = d1 x d2 (above, the cheaper textbook form is accurate).
//   Its error is of the order eps/sin(angle) instead of eps/sin^2(angle) for the textbook
//   (b f - c e)/(a e - b^2), and since the valley of nearly parallel segments is only sin(angle) steep,
//   the distance it costs is of the order eps * scale.
// * Degenerate segments and the parallel test use thresholds relative to the segments' own lengths.
// * The constrained minimum is found by clamping the line-line parameter and projecting back onto the
//   other segment (Ericson, Real-Time Collision Detection, sec. 5.1.9), which is exact for this convex
//   quadratic over the unit square.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Core>
#include <Eigen/Geometry>

/// Inlines a small function of the distance queries where the compiler's size heuristics would not:
/// its callers run it in loops over capsule pairs, where a call costs as much as the arithmetic.
#if defined(__GNUC__) || defined(__clang__)
#define SSVPLAN_ALWAYS_INLINE inline __attribute__((always_inline))
#else
#define SSVPLAN_ALWAYS_INLINE inline
#endif

namespace ssvplan {

/// Closest points of two segments a0-a1 and b0-b1.
struct SegmentDistance {
  double distance{0.0};                              ///< |point_a - point_b| in metres, >= 0
  double s{0.0};                                     ///< point_a = a0 + s (a1 - a0), s in [0, 1]
  double t{0.0};                                     ///< point_b = b0 + t (b1 - b0), t in [0, 1]
  Eigen::Vector3d point_a{Eigen::Vector3d::Zero()};  ///< closest point on segment a (metres)
  Eigen::Vector3d point_b{Eigen::Vector3d::Zero()};  ///< closest point on segment b (metres)
  Eigen::Vector3d offset{Eigen::Vector3d::Zero()};   ///< point_a - point_b, from the difference vectors
};

namespace internal {

/// a*b - c*d. With hardware FMA this is Kahan's algorithm (one rounding in the result); without it the
/// plain form, whose absolute error eps*|a b| still keeps the distance error of the order eps * scale
/// (the valley slope shrinks with the angle as fast as the parameter error grows). A software std::fma
/// would cost more than the whole query, so it is never used.
inline double difference_of_products(double a, double b, double c, double d) noexcept {
#if defined(__FMA__) || defined(__ARM_FEATURE_FMA)
  const double cd = c * d;
  const double error = std::fma(-c, d, cd);
  const double result = std::fma(a, b, -cd);
  return result + error;
#else
  return a * b - c * d;
#endif
}

inline Eigen::Vector3d accurate_cross(const Eigen::Vector3d& u, const Eigen::Vector3d& v) noexcept {
  return {difference_of_products(u.y(), v.z(), u.z(), v.y()), difference_of_products(u.z(), v.x(), u.x(), v.z()),
          difference_of_products(u.x(), v.y(), u.y(), v.x())};
}

/// Clamp to [0, 1]; NaN maps to 0 so that a degenerate input never propagates into the parameters.
/// Written with min/max (argument order matters for NaN) so that it compiles without branches.
inline double clamp_unit(double x) noexcept { return std::min(std::max(0.0, x), 1.0); }

/// Squared relative length below which a segment is treated as a point: the error this costs is at most
/// sqrt(kDegenerate) * scale, far below the accuracy the rest of the computation delivers.
constexpr double kDegenerateSquared = 1e-30;
/// sin^2 of the angle below which two segments are treated as parallel. Treating them as parallel costs at
/// most length * sin(angle) = 1e-16 * length of distance, so the threshold only guards the division.
constexpr double kParallelSinSquared = 1e-32;
/// sin^2 of the angle above which the textbook line parameter (b f - c e) / (a e - b^2) is used; below
/// it, the cross-product form. At 1e-4 (0.01 rad) the textbook error eps / sin^2 is about 1e-12.
constexpr double kTextbookSinSquared = 1e-4;

/// Core of the segment query on difference vectors: r = a0 - b0, d1 = a1 - a0, d2 = b1 - b0.
/// Returns (s, t); the caller forms w = r + s d1 - t d2.
///
/// The common path has no data-dependent branch: the reciprocals are formed up front (off the
/// dependency chain), and the "t left [0, 1], project back onto segment a" step is computed always and
/// selected, because on random input that branch is taken half of the time and mispredicts.
struct SegmentParameters {
  double s{0.0};
  double t{0.0};
};

/// Returned by value (two registers): written through references, s and t went to the stack as two
/// 8-byte stores and came back as one 16-byte load wherever the call was not inlined, a store-forwarding
/// stall on the dependency chain of the query.
SSVPLAN_ALWAYS_INLINE SegmentParameters closest_parameters(const Eigen::Vector3d& r, const Eigen::Vector3d& d1,
                                                           const Eigen::Vector3d& d2) noexcept {
  double s = 0.0;
  double t = 0.0;
  const double aa = d1.squaredNorm();
  const double ee = d2.squaredNorm();
  const double c = d1.dot(r);
  const double f = d2.dot(r);
  const double degenerate = kDegenerateSquared * std::max(std::max(aa, ee), r.squaredNorm());
  if (!(aa > degenerate) || !(ee > degenerate)) {  // a point on either side (rare, predictable)
    const bool a_is_point = !(aa > degenerate);
    const bool b_is_point = !(ee > degenerate);
    s = a_is_point ? 0.0 : clamp_unit(-c / aa);
    t = b_is_point ? 0.0 : clamp_unit(f / ee);
    return {s, t};
  }
  const double inv_aa = 1.0 / aa;
  const double inv_ee = 1.0 / ee;
  const double b = d1.dot(d2);
  const double determinant = aa * ee - b * b;  // |d1 x d2|^2, with cancellation when nearly parallel
  double s_line = 0.0;
  if (determinant > kTextbookSinSquared * aa * ee) {
    // Well away from parallel the textbook form is accurate (error eps / sin^2 < 1e-12) and cheaper.
    s_line = clamp_unit((b * f - c * ee) / determinant);
  } else {
    const Eigen::Vector3d n = accurate_cross(d1, d2);
    const double nn = n.squaredNorm();
    // Parallel: every s on the overlap is optimal; s = 0 and the projections below pick a valid pair.
    if (nn > kParallelSinSquared * aa * ee) s_line = clamp_unit(accurate_cross(-r, d2).dot(n) / nn);
  }
  const double t_line = (b * s_line + f) * inv_ee;
  t = clamp_unit(t_line);
  const double s_back = clamp_unit((b * t - c) * inv_aa);
  s = t_line == t ? s_line : s_back;
  return {s, t};
}

/// The same, through references (the earlier signature).
inline void closest_parameters(const Eigen::Vector3d& r, const Eigen::Vector3d& d1, const Eigen::Vector3d& d2,
                               double& s, double& t) noexcept {
  const SegmentParameters p = closest_parameters(r, d1, d2);
  s = p.s;
  t = p.t;
}

}  // namespace internal

/// Closest points between segment a0-a1 and segment b0-b1. Zero-length segments are points.
/// Real-time safe: noexcept, no allocation. Non-finite input gives non-finite distance, never a crash.
inline SegmentDistance segment_distance(const Eigen::Vector3d& a0, const Eigen::Vector3d& a1, const Eigen::Vector3d& b0,
                                        const Eigen::Vector3d& b1) noexcept {
  SegmentDistance out;
  const Eigen::Vector3d d1 = a1 - a0;
  const Eigen::Vector3d d2 = b1 - b0;
  const Eigen::Vector3d r = a0 - b0;
  const internal::SegmentParameters p = internal::closest_parameters(r, d1, d2);
  out.s = p.s;
  out.t = p.t;
  out.offset = r + p.s * d1 - p.t * d2;
  out.distance = out.offset.norm();
  out.point_a = a0 + out.s * d1;
  out.point_b = b0 + out.t * d2;
  return out;
}

/// Distance only between segment a0-a1 and segment b0-b1: the same arithmetic as
/// segment_distance().distance, bit for bit, without forming the closest points. One square root.
/// Real-time safe: noexcept, no allocation.
inline double segment_distance_value(const Eigen::Vector3d& a0, const Eigen::Vector3d& a1, const Eigen::Vector3d& b0,
                                     const Eigen::Vector3d& b1) noexcept {
  const Eigen::Vector3d d1 = a1 - a0;
  const Eigen::Vector3d d2 = b1 - b0;
  const Eigen::Vector3d r = a0 - b0;
  const internal::SegmentParameters p = internal::closest_parameters(r, d1, d2);
  return (r + p.s * d1 - p.t * d2).norm();
}

}  // namespace ssvplan
