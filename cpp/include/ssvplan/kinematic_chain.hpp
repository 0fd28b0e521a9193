// A serial kinematic chain without KDL: fixed-capacity segments and the forward pass over them.
//
// The chain is built once (from a URDF, through KDL, by ssvplan::kinematics) and evaluated every
// cycle here in Eigen: header-only, noexcept, no allocation. Units: metres and radians.
//
// Segment i maps the frame of its parent (segment i-1, or the chain base for i = 0) to its own frame:
//   T_i = T_{i-1} * origin_i * M_i(q)
// where M_i is the joint motion expressed in the joint frame (identity for a fixed joint, a rotation by
// q about `axis` through `axis_point` for a revolute joint, a translation by q along `axis` for a
// prismatic joint). For chains read from URDF, segment i's frame is the URDF frame of its child link
// and axis_point is zero.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "ssvplan/types.hpp"

namespace ssvplan {

enum class JointType : int {
  Fixed = 0,      ///< no motion
  Revolute = 1,   ///< rotation by q (rad) about the axis; URDF revolute and continuous joints
  Prismatic = 2,  ///< translation by q (m) along the axis
};

constexpr const char* to_string(JointType type) noexcept {
  switch (type) {
    case JointType::Fixed: return "fixed";
    case JointType::Revolute: return "revolute";
    case JointType::Prismatic: return "prismatic";
  }
  return "unknown";
}

/// One segment of the chain: a fixed transform followed by the joint's motion.
struct ChainSegment {
  Eigen::Isometry3d origin{Eigen::Isometry3d::Identity()};  ///< parent frame -> joint frame at q = 0
  Eigen::Vector3d axis{Eigen::Vector3d::UnitZ()};           ///< unit joint axis in the joint frame
  Eigen::Vector3d axis_point{Eigen::Vector3d::Zero()};      ///< a point of the rotation axis (m)
  JointType type{JointType::Fixed};
  int q_index{-1};  ///< index of this joint's coordinate in q; -1 for a fixed segment
  // Set by KinematicChain::add_segment for the forward pass's fast path (most URDF chains): the origin
  // has no rotation, and a revolute axis is +-x, +-y or +-z through the joint frame's origin.
  bool origin_translation_only{false};
  int unit_axis{-1};           ///< 0, 1, 2 for an axis +-x, +-y, +-z through the origin; -1 otherwise
  int unit_axis_next{1};       ///< (unit_axis + 1) % 3 and (unit_axis + 2) % 3: the two columns the
  int unit_axis_after{2};      ///< rotation about that axis changes
  double unit_axis_sign{1.0};  ///< +1 or -1: the sign of that axis
};

/// Joint-space Jacobian with the joint count known only at run time, capped at kMaxDof columns.
using Jacobian6 = Eigen::Matrix<double, 6, Eigen::Dynamic, 0, 6, kMaxDof>;

/// An immutable-after-setup serial chain of at most kMaxSegments segments and kMaxDof joints.
class KinematicChain {
 public:
  /// Setup only: appends a segment, assigning the next joint index to moving segments. Throws
  /// std::length_error when the capacity is exceeded, std::invalid_argument for a non-finite transform or
  /// a zero axis.
  void add_segment(const ChainSegment& segment) {
    if (segment_count_ >= kMaxSegments)
      throw std::length_error("kinematic chain: more than " + std::to_string(kMaxSegments) + " segments");
    if (!segment.origin.matrix().allFinite() || !segment.axis.allFinite() || !segment.axis_point.allFinite())
      throw std::invalid_argument("kinematic chain: segment " + std::to_string(segment_count_) +
                                  " has a non-finite origin or axis");
    ChainSegment s = segment;
    s.q_index = -1;
    s.unit_axis = -1;
    s.unit_axis_sign = 1.0;
    s.origin_translation_only = s.origin.linear() == Eigen::Matrix3d::Identity();
    if (s.type != JointType::Fixed) {
      if (dof_ >= kMaxDof)
        throw std::length_error("kinematic chain: more than kMaxDof = " + std::to_string(kMaxDof) + " joints");
      const double n = s.axis.norm();
      if (!(n > 1e-12))
        throw std::invalid_argument("kinematic chain: segment " + std::to_string(segment_count_) +
                                    " has a zero joint axis");
      s.axis /= n;
      s.q_index = dof_;
      for (int k = 0; k < 3; ++k) {
        const int a = (k + 1) % 3, b = (k + 2) % 3;
        if (std::abs(s.axis[k]) == 1.0 && s.axis[a] == 0.0 && s.axis[b] == 0.0 && s.axis_point.isZero(0.0)) {
          s.unit_axis = k;
          s.unit_axis_next = a;
          s.unit_axis_after = b;
          s.unit_axis_sign = s.axis[k] > 0.0 ? 1.0 : -1.0;
        }
      }
      joint_segment_[static_cast<std::size_t>(dof_)] = segment_count_;
      ++dof_;
    }
    segments_[static_cast<std::size_t>(segment_count_)] = s;
    ++segment_count_;
  }

  int segment_count() const noexcept { return segment_count_; }
  int dof() const noexcept { return dof_; }
  const ChainSegment& segment(int i) const noexcept { return segments_[static_cast<std::size_t>(i)]; }
  /// Index of the segment that carries joint j (0 <= j < dof()).
  int joint_segment(int j) const noexcept { return joint_segment_[static_cast<std::size_t>(j)]; }

 private:
  std::array<ChainSegment, kMaxSegments> segments_{};
  std::array<int, kMaxDof> joint_segment_{};
  int segment_count_{0};
  int dof_{0};
};

/// Motion of one joint in its joint frame for coordinate q.
inline Eigen::Isometry3d joint_motion(const ChainSegment& s, double q) noexcept {
  Eigen::Isometry3d m = Eigen::Isometry3d::Identity();
  if (s.type == JointType::Revolute) {
    const Eigen::Matrix3d r = Eigen::AngleAxisd(q, s.axis).toRotationMatrix();
    m.linear() = r;
    m.translation() = s.axis_point - r * s.axis_point;
  } else if (s.type == JointType::Prismatic) {
    m.translation() = q * s.axis;
  }
  return m;
}

/// The cosine and sine of each joint's last angle in chain_forward's fast path, for a caller whose
/// successive configurations share joint values (a joint at rest, or braked to rest): the same angle
/// takes the same values without another std::cos and std::sin (NaN: nothing kept).
struct JointTrigCache {
  std::array<double, kMaxDof> angle;
  std::array<double, kMaxDof> cos;
  std::array<double, kMaxDof> sin;
  JointTrigCache() noexcept {
    angle.fill(std::numeric_limits<double>::quiet_NaN());
    cos.fill(0.0);
    sin.fill(0.0);
  }
};

/// cos(angle) and sin(angle) in one call where the C library has one (glibc's sincos, the same values as
/// its cos and sin), else std::cos and std::sin.
inline void cos_sin(double angle, double& c, double& s) noexcept {
#if defined(__GLIBC__) && (defined(__GNUC__) || defined(__clang__))
  __builtin_sincos(angle, &s, &c);
#else
  c = std::cos(angle);
  s = std::sin(angle);
#endif
}

/// Forward pass: frames[i] = world pose of segment i's frame, for all segments, in one sweep.
/// `base` is the world pose of the chain base; q holds chain.dof() coordinates; frames must hold
/// chain.segment_count() entries. noexcept, no allocation; the caller checks sizes and finiteness.
/// `segments`: only the first this many frames (the others are left as they are), for a caller that reads
/// no frame past them; -1 (or more than the chain has): all.
inline void chain_forward(const KinematicChain& chain, const Eigen::Isometry3d& base, const double* q,
                          Eigen::Isometry3d* frames, JointTrigCache* trig = nullptr, int segments = -1) noexcept {
  const Eigen::Isometry3d* parent = &base;
  const int end = segments < 0 ? chain.segment_count() : std::min(segments, chain.segment_count());
  for (int i = 0; i < end; ++i) {
    const ChainSegment& s = chain.segment(i);
    Eigen::Isometry3d& out = frames[i];
    if (s.type == JointType::Revolute && s.unit_axis >= 0) {
      // Fast path: T = parent * origin * Rot(axis_k, q) with the axis through the joint frame's origin.
      // The rotation about a coordinate axis changes two columns of the rotation only.
      out.translation() = parent->linear() * s.origin.translation() + parent->translation();
      if (s.origin_translation_only)
        out.linear() = parent->linear();
      else
        out.linear() = parent->linear() * s.origin.linear();
      const double angle = s.unit_axis_sign * q[s.q_index];
      double c = 0.0, sn = 0.0;
      const auto j = static_cast<std::size_t>(s.q_index);
      if (trig != nullptr && trig->angle[j] == angle) {
        c = trig->cos[j];
        sn = trig->sin[j];
      } else {
        cos_sin(angle, c, sn);
        if (trig != nullptr) {
          trig->angle[j] = angle;
          trig->cos[j] = c;
          trig->sin[j] = sn;
        }
      }
      const int a = s.unit_axis_next, b = s.unit_axis_after;
      const Eigen::Vector3d col_a = out.linear().col(a), col_b = out.linear().col(b);
      out.linear().col(a) = c * col_a + sn * col_b;
      out.linear().col(b) = c * col_b - sn * col_a;
      out.makeAffine();  // the caller's frames need not be initialised
    } else if (s.type == JointType::Fixed && s.origin_translation_only) {
      // A fixed offset without rotation (flanges, tool frames): the product's translation, and the
      // parent's rotation as it is (the product with the identity would only round it to itself).
      out.translation() = parent->linear() * s.origin.translation() + parent->translation();
      out.linear() = parent->linear();
      out.makeAffine();
    } else if (s.type == JointType::Fixed) {
      out = (*parent) * s.origin;
    } else {
      out = ((*parent) * s.origin) * joint_motion(s, q[s.q_index]);
    }
    parent = &out;
  }
}

/// Geometric Jacobian of the point `point_world` attached to the last segment, in the world frame:
/// rows 0-2 linear velocity (m/s per unit joint rate), rows 3-5 angular velocity (rad/s per unit rate).
/// `frames` is the output of chain_forward; jacobian is resized to 6 x dof (capped: no allocation).
inline void chain_jacobian(const KinematicChain& chain, const Eigen::Isometry3d* frames,
                           const Eigen::Vector3d& point_world, Jacobian6& jacobian) noexcept {
  jacobian.resize(6, chain.dof());
  for (int j = 0; j < chain.dof(); ++j) {
    const int i = chain.joint_segment(j);
    const ChainSegment& s = chain.segment(i);
    const Eigen::Isometry3d& f = frames[i];
    const Eigen::Vector3d axis_world = f.linear() * s.axis;
    if (s.type == JointType::Revolute) {
      const Eigen::Vector3d on_axis = f * s.axis_point;
      jacobian.template block<3, 1>(0, j) = axis_world.cross(point_world - on_axis);
      jacobian.template block<3, 1>(3, j) = axis_world;
    } else {
      jacobian.template block<3, 1>(0, j) = axis_world;
      jacobian.template block<3, 1>(3, j).setZero();
    }
  }
}

}  // namespace ssvplan
