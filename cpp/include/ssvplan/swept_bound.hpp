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

#include <Eigen/Core>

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
inline void capsule_sweep_bounds(const RobotModel& model, const RobotData& centre, const JointVector& half,
                                 double* bounds, const bool* needed = nullptr) noexcept {
  const KinematicChain& chain = model.chain();
  const int count = centre.capsule_count();
  for (int k = 0; k < count; ++k)
    if (needed == nullptr || needed[k]) bounds[k] = 0.0;
  for (int j = 0; j < model.dof(); ++j) {
    if (half[j] == 0.0) continue;
    const int segment = chain.joint_segment(j);
    const ChainSegment& s = chain.segment(segment);
    const bool revolute = s.type == JointType::Revolute;
    Eigen::Vector3d axis = Eigen::Vector3d::Zero();
    Eigen::Vector3d on_axis = Eigen::Vector3d::Zero();
    if (revolute) {
      const Eigen::Isometry3d& f = centre.segment_frame(segment);
      axis = f.linear() * s.axis;
      on_axis = f * s.axis_point;
    }
    for (int k = 0; k < count; ++k) {
      if ((needed != nullptr && !needed[k]) || model.capsule_frame(k) < segment) continue;
      double rho = 1.0;  // prismatic
      if (revolute) {
        const Capsule& c = centre.capsules()[k];
        rho = std::sqrt(std::max(axis.cross(c.p0 - on_axis).squaredNorm(), axis.cross(c.p1 - on_axis).squaredNorm()));
      }
      bounds[k] += rho * half[j];
    }
  }
}

}  // namespace ssvplan
