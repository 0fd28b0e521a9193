// A rigorous bound of how far a robot's capsules can move while its joints stay in a box, so that a whole
// stretch of motion can be checked with one clearance query (the safety guard of the planner).
//
// Go from the box centre c to any q in the box one joint at a time, the first joint first. While joint
// j turns, the joints after it are still at their centre values, and the distance of a point from joint
// j's axis depends only on those (the joints before j move the axis and the point together): the point
// runs on a circle of radius d_j(c), the distance at the centre, and travels at most d_j(c) |q_j - c_j|.
// A prismatic joint moves every point after it by |q_j - c_j|. So every point of a capsule's axis stays
// within sum_j rho_j half_j of its position at the centre, rho_j = d_j(c) (the larger of the two end
// points' distances: the distance to a line is convex along the segment) or 1 for a prismatic joint.
// One FK at the centre and one min_clearance over the capsules inflated by that bound thus bound the
// clearance over the whole box from below. Units: metres, radians.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>

#include <Eigen/Core>

#include "ssvplan/internal/lanes.hpp"
#include "ssvplan/kinematic_chain.hpp"
#include "ssvplan/robot_model.hpp"

namespace ssvplan {

/// How far any point of capsule `capsule`'s axis can be from where it is at the configuration r, for
/// every q with |q_j - r_j| <= half_j (m). `centre` holds forward_kinematics at r, usually the centre of a
/// joint box (half = its half widths); r may be any point of a box if half holds the distances to the
/// box's far faces. noexcept, no allocation.
inline double capsule_sweep_bound(const RobotModel& model, const RobotData& centre, int capsule,
                                  const JointVector& half) noexcept {
  const KinematicChain& chain = model.chain();
  const int frame = model.capsule_frame(capsule);
  const Capsule& c = centre.capsules()[capsule];
  double bound = 0.0;
  for (int j = 0; j < model.dof(); ++j) {
    const int segment = chain.joint_segment(j);
    if (frame < segment || half[j] == 0.0) continue;  // the joint does not carry the capsule
    const ChainSegment& s = chain.segment(segment);
    double rho = 1.0;  // prismatic
    if (s.type == JointType::Revolute) {
      const Eigen::Isometry3d& f = centre.segment_frame(segment);
      const Eigen::Vector3d axis = f.linear() * s.axis;
      const Eigen::Vector3d on_axis = f * s.axis_point;
      // One square root: sqrt is monotone and correctly rounded, so this is the larger of the two norms.
      rho = std::sqrt(std::max(axis.cross(c.p0 - on_axis).squaredNorm(), axis.cross(c.p1 - on_axis).squaredNorm()));
    }
    bound += rho * half[j];
  }
  return bound;
}

/// capsule_sweep_bound for the capsules k < centre.capsule_count() at once, bit for bit the same values,
/// with every joint axis transformed once for all of them: bounds[k], for every k or, with `needed`, for
/// the k where needed[k] is true (the other entries are left as they are). noexcept, no allocation.
///
/// The capsules run in packets of lanes (two to an SSE2 register), each lane with the scalar
/// expression's IEEE operations in the same order (Eigen's cross product, and its squared norm
/// (x^2 + y^2) + z^2), so the bounds are capsule_sweep_bound's bit for bit. A joint that does not carry
/// a lane's capsule adds +0 to it: the bound is >= +0 (or NaN) throughout, which +0 leaves unchanged.
/// It reads the segment frames up to the last one a capsule asked for is attached to, so `centre` may
/// come from forward_kinematics_frames(..., capsule_frames_only = true) and place_capsule().
inline void capsule_sweep_bounds(const RobotModel& model, const RobotData& centre, const JointVector& half,
                                 double* bounds, const bool* needed = nullptr) noexcept {
  using internal::Lanes;
  constexpr std::size_t kWidth = Lanes::kWidth;
  constexpr std::size_t kRows = (kMaxCapsules + kWidth - 1) / kWidth * kWidth;
  const KinematicChain& chain = model.chain();
  const int count = centre.capsule_count();
  // The capsules asked for, as structure of arrays, padded to whole packets with copies of the last.
  alignas(16) double p0[3][kRows];
  alignas(16) double p1[3][kRows];
  int frame[kRows];
  int index[kRows];
  std::size_t m = 0;
  int last_frame = -1;  // no joint after it carries any of them, and its frame may not be formed
  for (int k = 0; k < count; ++k) {
    if (needed != nullptr && !needed[k]) continue;
    const Capsule& c = centre.capsules()[k];
    for (int d = 0; d < 3; ++d) {
      p0[d][m] = c.p0[d];
      p1[d][m] = c.p1[d];
    }
    frame[m] = model.capsule_frame(k);
    last_frame = std::max(last_frame, frame[m]);
    index[m] = k;
    ++m;
  }
  if (m == 0) return;
  const std::size_t rows = (m + kWidth - 1) / kWidth * kWidth;
  for (std::size_t r = m; r < rows; ++r) {
    for (int d = 0; d < 3; ++d) {
      p0[d][r] = p0[d][m - 1];
      p1[d][r] = p1[d][m - 1];
    }
    frame[r] = frame[m - 1];
  }
  alignas(16) double sum[kRows]{};
  for (int j = 0; j < model.dof(); ++j) {
    if (half[j] == 0.0) continue;
    const int segment = chain.joint_segment(j);
    if (segment > last_frame) break;  // joint segments rise with j
    const ChainSegment& s = chain.segment(segment);
    const Lanes half_j = Lanes::broadcast(half[j]);
    if (s.type != JointType::Revolute) {  // prismatic: rho = 1, 1 * half = half
      for (std::size_t r = 0; r < m; ++r)
        if (frame[r] >= segment) sum[r] += half[j];
      continue;
    }
    const Eigen::Isometry3d& f = centre.segment_frame(segment);
    // An axis +-e_k through the frame's origin (chain_forward's fast path) is +-column k, through the
    // frame's translation: the products with the unit vector and the zero point give these values up to
    // the sign of zero entries, which the squared norms below do not see.
    const Eigen::Vector3d axis =
        s.unit_axis >= 0 ? Eigen::Vector3d(s.unit_axis_sign * f.linear().col(s.unit_axis)) : f.linear() * s.axis;
    const Eigen::Vector3d on_axis = s.unit_axis >= 0 ? f.translation() : f * s.axis_point;
    const Lanes ax = Lanes::broadcast(axis.x()), ay = Lanes::broadcast(axis.y()), az = Lanes::broadcast(axis.z());
    const Lanes ox = Lanes::broadcast(on_axis.x()), oy = Lanes::broadcast(on_axis.y()),
                oz = Lanes::broadcast(on_axis.z());
    // |axis x (p - on_axis)|^2 with the operations of Eigen's cross() and squaredNorm().
    const auto distance_squared = [&](const double(*p)[kRows], std::size_t r) {
      const Lanes vx = Lanes::load(p[0] + r) - ox, vy = Lanes::load(p[1] + r) - oy, vz = Lanes::load(p[2] + r) - oz;
      const Lanes cx = ay * vz - az * vy, cy = az * vx - ax * vz, cz = ax * vy - ay * vx;
      return (cx * cx + cy * cy) + cz * cz;
    };
    for (std::size_t r = 0; r < rows; r += kWidth) {
      unsigned carried = 0;
      for (std::size_t l = 0; l < kWidth; ++l) carried |= (frame[r + l] >= segment ? 1u : 0u) << l;
      if (carried == 0) continue;
      // One square root: sqrt is monotone and correctly rounded, so this is the larger of the two norms.
      const Lanes rho = sqrt(max(distance_squared(p0, r), distance_squared(p1, r)));
      (Lanes::load(sum + r) + select_or_zero(Lanes::Mask::from_bits(carried), rho * half_j)).store(sum + r);
    }
  }
  for (std::size_t r = 0; r < m; ++r) bounds[index[r]] = sum[r];
}

}  // namespace ssvplan
