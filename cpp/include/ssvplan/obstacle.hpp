// Static obstacles of a cell (floor, walls, tables, fixtures, fences) and the closed-form signed clearance
// between a capsule and each of them.
//
// Shapes: a half-space (plane with an outward normal: the solid side is behind it), a sphere, a capsule
// and an oriented box. The clearance is signed like the capsule-capsule one: the distance from the
// capsule's surface to the obstacle, negative when they overlap (then its magnitude is the depth of the
// capsule's deepest axis point, measured by the obstacle's signed distance function).
// Units: metres. Header-only, noexcept, no allocation.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "ssvplan/capsule.hpp"

namespace ssvplan {

enum class ObstacleType : int {
  Plane = 0,    ///< half-space: every point p with normal . (p - center) <= 0 is solid (floor, wall)
  Sphere = 1,   ///< centre and radius
  Capsule = 2,  ///< segment center-p1 and radius
  Box = 3,      ///< oriented box: centre, half extents along the box axes, rotation (world from box)
};

constexpr const char* to_string(ObstacleType type) noexcept {
  switch (type) {
    case ObstacleType::Plane: return "plane";
    case ObstacleType::Sphere: return "sphere";
    case ObstacleType::Capsule: return "capsule";
    case ObstacleType::Box: return "box";
  }
  return "unknown";
}

/// One fixed shape in the world frame. Build it with the named constructors; fields not used by a type
/// keep their defaults.
struct Obstacle {
  ObstacleType type{ObstacleType::Sphere};
  Eigen::Vector3d center{Eigen::Vector3d::Zero()};        ///< plane: a point on it; capsule: first end point
  Eigen::Vector3d p1{Eigen::Vector3d::Zero()};            ///< capsule: second end point (m)
  Eigen::Vector3d normal{Eigen::Vector3d::UnitZ()};       ///< plane: outward unit normal
  Eigen::Vector3d half_size{Eigen::Vector3d::Zero()};     ///< box: half extents (m), >= 0
  Eigen::Matrix3d rotation{Eigen::Matrix3d::Identity()};  ///< box: world from box frame, orthonormal
  double radius{0.0};                                     ///< sphere, capsule (m), >= 0

  static Obstacle plane(const Eigen::Vector3d& point, const Eigen::Vector3d& outward_normal) noexcept {
    Obstacle o;
    o.type = ObstacleType::Plane;
    o.center = point;
    const double n = outward_normal.norm();
    o.normal = n > 0.0 ? Eigen::Vector3d(outward_normal / n) : outward_normal;
    return o;
  }
  static Obstacle sphere(const Eigen::Vector3d& center, double radius) noexcept {
    Obstacle o;
    o.type = ObstacleType::Sphere;
    o.center = center;
    o.radius = radius;
    return o;
  }
  static Obstacle capsule(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1, double radius) noexcept {
    Obstacle o;
    o.type = ObstacleType::Capsule;
    o.center = p0;
    o.p1 = p1;
    o.radius = radius;
    return o;
  }
  /// size: full edge lengths (m) along the box axes; rotation: world from box frame.
  static Obstacle box(const Eigen::Vector3d& center, const Eigen::Vector3d& size,
                      const Eigen::Matrix3d& rotation = Eigen::Matrix3d::Identity()) noexcept {
    Obstacle o;
    o.type = ObstacleType::Box;
    o.center = center;
    o.half_size = 0.5 * size;
    o.rotation = rotation;
    return o;
  }
};

/// True when every field the type uses is finite, radii and sizes are >= 0, a plane's normal has unit
/// length and a box's rotation is orthonormal with determinant +1; coordinates, radii and sizes within
/// kMaxCoordinate in magnitude (capsule.hpp: beyond it the distance queries could overflow).
inline bool is_valid(const Obstacle& o) noexcept {
  auto within = [](const Eigen::Vector3d& v) { return v.allFinite() && within_max_coordinate(v); };
  auto radius_ok = [](double r) { return std::isfinite(r) && r >= 0.0 && r < kMaxCoordinate; };
  if (!within(o.center)) return false;
  switch (o.type) {
    case ObstacleType::Plane: return o.normal.allFinite() && std::abs(o.normal.norm() - 1.0) < 1e-9;
    case ObstacleType::Sphere: return radius_ok(o.radius);
    case ObstacleType::Capsule: return within(o.p1) && radius_ok(o.radius);
    case ObstacleType::Box:
      return within(o.half_size) && (o.half_size.array() >= 0.0).all() && o.rotation.allFinite() &&
             (o.rotation * o.rotation.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() < 1e-9 &&
             o.rotation.determinant() > 0.0;
  }
  return false;
}

namespace internal {

/// Signed distance from a point x (box frame) to the box [-h, h]: positive outside, negative inside.
inline double box_sdf(const Eigen::Vector3d& x, const Eigen::Vector3d& h) noexcept {
  const Eigen::Vector3d q = x.cwiseAbs() - h;
  return q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0);
}

/// Minimiser over s in [0, 1] of the box's signed distance along the segment a + s d (box frame). The
/// signed distance of a convex set is convex, and along the segment it is smooth between the parameters
/// where a coordinate crosses a face plane (+-h_i) or zero, or two coordinates' |x_i| - h_i are equal:
/// outside the box a piece is the root of a quadratic (its minimiser is closed form), inside a piece is
/// linear (its minimum is at an end). So the minimum is among at most 2 + 6 + 3 + 12 break points and
/// one stationary point per outside piece: all are evaluated exactly. A segment that does not meet the
/// box is outside everywhere, and only its 2 + 6 face crossings are needed.
inline double segment_box_parameter(const Eigen::Vector3d& a, const Eigen::Vector3d& d,
                                    const Eigen::Vector3d& h) noexcept {
  // Does the segment meet the box (slab test)? If not, only the face crossings are break points.
  double enter = 0.0;
  double exit = 1.0;
  for (int i = 0; i < 3 && enter <= exit; ++i) {
    if (d[i] == 0.0) {
      if (std::abs(a[i]) > h[i]) exit = -1.0;
      continue;
    }
    double t0 = (-h[i] - a[i]) / d[i];
    double t1 = (h[i] - a[i]) / d[i];
    if (t0 > t1) std::swap(t0, t1);
    enter = std::max(enter, t0);
    exit = std::min(exit, t1);
  }
  const bool meets = enter <= exit;
  std::array<double, 24> t{};
  int count = 0;
  t[static_cast<std::size_t>(count++)] = 0.0;
  t[static_cast<std::size_t>(count++)] = 1.0;
  const auto add = [&](double value) {
    if (value > 0.0 && value < 1.0) t[static_cast<std::size_t>(count++)] = value;
  };
  for (int i = 0; i < 3; ++i) {
    if (d[i] == 0.0) continue;
    add((h[i] - a[i]) / d[i]);
    add((-h[i] - a[i]) / d[i]);
    if (meets) add(-a[i] / d[i]);
  }
  // Inside the box only: |x_i| - h_i = |x_j| - h_j with x = a + s d, for the four sign choices.
  if (meets)
    for (int i = 0; i < 3; ++i)
      for (int j = i + 1; j < 3; ++j)
        for (int signs = 0; signs < 4; ++signs) {
          const double si = (signs & 1) ? -1.0 : 1.0;
          const double sj = (signs & 2) ? -1.0 : 1.0;
          const double slope = si * d[i] - sj * d[j];
          if (slope != 0.0) add((h[i] - h[j] - si * a[i] + sj * a[j]) / slope);
        }
  // Insertion sort: at most 24 values, usually 8.
  for (int k = 1; k < count; ++k) {
    const double value = t[static_cast<std::size_t>(k)];
    int m = k;
    for (; m > 0 && t[static_cast<std::size_t>(m - 1)] > value; --m)
      t[static_cast<std::size_t>(m)] = t[static_cast<std::size_t>(m - 1)];
    t[static_cast<std::size_t>(m)] = value;
  }
  double best_s = 0.0;
  double best = std::numeric_limits<double>::infinity();
  const auto consider = [&](double s) {
    const double value = box_sdf(a + s * d, h);
    if (value < best) {
      best = value;
      best_s = s;
    }
  };
  for (int k = 0; k < count; ++k) consider(t[static_cast<std::size_t>(k)]);
  // Outside pieces: minimise the squared distance to the faces that are active at the piece's midpoint.
  for (int k = 0; k + 1 < count; ++k) {
    const double s0 = t[static_cast<std::size_t>(k)];
    const double s1 = t[static_cast<std::size_t>(k + 1)];
    if (!(s1 > s0)) continue;
    const Eigen::Vector3d mid = a + (0.5 * (s0 + s1)) * d;
    double num = 0.0;
    double den = 0.0;
    bool outside = false;
    for (int i = 0; i < 3; ++i) {
      if (std::abs(mid[i]) <= h[i]) continue;
      outside = true;
      const double face = mid[i] > 0.0 ? h[i] : -h[i];
      num += (a[i] - face) * d[i];
      den += d[i] * d[i];
    }
    if (!outside || den == 0.0) continue;
    consider(std::clamp(-num / den, s0, s1));
  }
  return best_s;
}

}  // namespace internal

/// Signed clearance between a capsule and an obstacle (m). In the result, point_a is the capsule's axis
/// point that attains it, point_b the nearest point of the obstacle's core (the plane's or box's surface
/// point nearest to point_a, the sphere's centre, the obstacle capsule's axis point), and direction the
/// unit vector in which moving point_a increases the clearance fastest (away from the obstacle; the
/// outward normal of the nearest face when point_a is inside a box). index_a and index_b are 0.
/// noexcept, no allocation; the caller checks is_valid() for both (setup does, for obstacles).
inline ClearanceResult capsule_obstacle_clearance(const Capsule& c, const Obstacle& o) noexcept {
  ClearanceResult out;
  out.index_a = 0;
  out.index_b = 0;
  switch (o.type) {
    case ObstacleType::Plane: {
      const double d0 = o.normal.dot(c.p0 - o.center);
      const double d1 = o.normal.dot(c.p1 - o.center);
      const bool first = d0 <= d1;
      out.s = first ? 0.0 : 1.0;
      out.point_a = first ? c.p0 : c.p1;
      out.distance = first ? d0 : d1;
      out.point_b = out.point_a - out.distance * o.normal;
      out.direction = o.normal;
      out.clearance = out.distance - c.radius;
      return out;
    }
    case ObstacleType::Sphere: {
      const Eigen::Vector3d d = c.p1 - c.p0;
      const double dd = d.squaredNorm();
      const double s = dd > 0.0 ? std::clamp((o.center - c.p0).dot(d) / dd, 0.0, 1.0) : 0.0;
      out.s = s;
      out.point_a = c.p0 + s * d;
      out.point_b = o.center;
      const Eigen::Vector3d offset = out.point_a - o.center;
      out.distance = offset.norm();
      out.direction = out.distance > 0.0 ? Eigen::Vector3d(offset / out.distance) : internal::any_orthogonal(d);
      out.clearance = out.distance - c.radius - o.radius;
      return out;
    }
    case ObstacleType::Capsule: {
      out = capsule_clearance(c, Capsule{o.center, o.p1, o.radius});
      return out;
    }
    case ObstacleType::Box: {
      const Eigen::Matrix3d rt = o.rotation.transpose();
      const Eigen::Vector3d a = rt * (c.p0 - o.center);
      const Eigen::Vector3d d = rt * (c.p1 - c.p0);
      const Eigen::Vector3d& h = o.half_size;
      const double s = internal::segment_box_parameter(a, d, h);
      const Eigen::Vector3d x = a + s * d;
      const Eigen::Vector3d nearest = x.cwiseMax(-h).cwiseMin(h);
      const Eigen::Vector3d offset = x - nearest;
      const double outside = offset.norm();
      Eigen::Vector3d local_direction;
      Eigen::Vector3d local_b = nearest;
      if (outside > 0.0) {
        out.distance = outside;
        local_direction = offset / outside;
      } else {
        // Inside (or on the surface): the nearest face is the one with the largest |x_i| - h_i.
        const Eigen::Vector3d q = x.cwiseAbs() - h;
        int face = 0;
        if (q[1] > q[face]) face = 1;
        if (q[2] > q[face]) face = 2;
        const double sign = x[face] >= 0.0 ? 1.0 : -1.0;
        local_direction = Eigen::Vector3d::Zero();
        local_direction[face] = sign;
        local_b[face] = sign * h[face];
        out.distance = q[face];
      }
      out.s = s;
      out.point_a = c.p0 + s * (c.p1 - c.p0);
      out.point_b = o.center + o.rotation * local_b;
      out.direction = o.rotation * local_direction;
      out.clearance = out.distance - c.radius;
      return out;
    }
  }
  return out;
}

/// A cheap lower bound of capsule_obstacle_clearance(c, o): the obstacle's signed distance at the
/// capsule's midpoint (closed form, no minimisation) minus the half length and the radius. Signed
/// distance functions are 1-Lipschitz, so no point of the capsule is nearer. Planes are exact anyway.
inline double capsule_obstacle_lower_bound(const Capsule& c, const Obstacle& o) noexcept {
  const Eigen::Vector3d mid = 0.5 * (c.p0 + c.p1);
  const double reach = 0.5 * (c.p1 - c.p0).norm() + c.radius;
  switch (o.type) {
    case ObstacleType::Plane: return std::min(o.normal.dot(c.p0 - o.center), o.normal.dot(c.p1 - o.center)) - c.radius;
    case ObstacleType::Sphere: return (mid - o.center).norm() - o.radius - reach;
    case ObstacleType::Capsule: {
      const Eigen::Vector3d d = o.p1 - o.center;
      const double dd = d.squaredNorm();
      const double t = dd > 0.0 ? std::clamp((mid - o.center).dot(d) / dd, 0.0, 1.0) : 0.0;
      return (mid - (o.center + t * d)).norm() - o.radius - reach;
    }
    case ObstacleType::Box: return internal::box_sdf(o.rotation.transpose() * (mid - o.center), o.half_size) - reach;
  }
  return -std::numeric_limits<double>::infinity();
}

}  // namespace ssvplan
