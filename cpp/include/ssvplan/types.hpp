// Joint-space vector types shared by the filter, the kinematics and the planner.
//
// Units: radians (revolute joints) or metres (prismatic joints), and their time derivatives in SI.
#pragma once

#include <Eigen/Core>

namespace ssvplan {

/// Largest number of joints a run-time-sized robot may have. Capped-size vectors of this many doubles
/// live on the stack, so nothing on the real-time path allocates.
constexpr int kMaxDof = 12;

/// A joint vector: fixed size Dof, or run-time size capped at kMaxDof for Dof == Eigen::Dynamic.
template <int Dof>
using JointVectorT = Eigen::Matrix<double, Dof, 1, 0, (Dof == Eigen::Dynamic ? kMaxDof : Dof), 1>;

/// Run-time-sized joint vector (1..kMaxDof joints), never allocates.
using JointVector = JointVectorT<Eigen::Dynamic>;

}  // namespace ssvplan
