// A rigorous bound of how far a robot's capsules can move while its joints stay in a box, so that a whole
// stretch of motion can be checked with one clearance query (the safety guard of the planner).
//
// Moving joint j by dq moves every point of a capsule downstream of it by at most lever(capsule, j) |dq|,
// where the lever arm bounds the distance of the capsule's points from joint j's axis over every
// configuration (a sum of link offsets, not a maximum over samples). For any q in the box
// [centre - half, centre + half], each capsule therefore lies inside its pose at the centre inflated by
// sum_j lever(capsule, j) half_j: one FK at the centre and one min_clearance over the inflated capsules
// bound the clearance over the whole box from below. Units: metres, radians.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Core>

#include "ssvplan/kinematic_chain.hpp"
#include "ssvplan/robot_model.hpp"

namespace ssvplan {

/// Upper bound, valid for every configuration, of the speed of any point of capsule `capsule`'s axis per
/// unit rate of joint `joint` (m/rad for a revolute joint, 1 for a prismatic one, 0 when the joint does
/// not carry the capsule). Infinite when a prismatic joint between them has an unbounded range.
inline double capsule_lever_arm(const RobotModel& model, int capsule, int joint) noexcept {
  const KinematicChain& chain = model.chain();
  const int frame = model.capsule_frame(capsule);
  const int joint_segment = chain.joint_segment(joint);
  if (frame < 0 || joint_segment > frame) return 0.0;
  const ChainSegment& moving = chain.segment(joint_segment);
  if (moving.type == JointType::Prismatic) return 1.0;
  // Distance from the axis <= distance from its point axis_point, bounded link by link down the chain.
  const Capsule& local = model.capsule_local(capsule);
  double reach = moving.axis_point.norm() + std::max(local.p0.norm(), local.p1.norm());
  for (int i = joint_segment + 1; i <= frame; ++i) {
    const ChainSegment& s = chain.segment(i);
    reach += s.origin.translation().norm();
    if (s.type == JointType::Revolute) {
      reach += 2.0 * s.axis_point.norm();  // the translation a - R a of a rotation about a point a
    } else if (s.type == JointType::Prismatic) {
      const int q = s.q_index;
      reach += std::max(std::abs(model.lower()[q]), std::abs(model.upper()[q]));
    }
  }
  return reach;
}

}  // namespace ssvplan
