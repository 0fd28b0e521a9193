// Shared vocabulary types of ssvplan: joint vectors with a compile-time capacity.
#pragma once

#include <Eigen/Core>

namespace ssvplan {

/// Largest number of joints a robot may have; capped-size types use it so nothing allocates.
constexpr int kMaxDof = 12;

/// Joint vector: fixed size for Dof > 0, capped at kMaxDof (no heap) for Dof == Eigen::Dynamic.
template <int Dof>
using JointVectorT = Eigen::Matrix<double, Dof, 1, 0, (Dof == Eigen::Dynamic ? kMaxDof : Dof), 1>;
using JointVector = JointVectorT<Eigen::Dynamic>;

/// Largest number of capsules per robot (including the tool/workpiece capsule).
constexpr int kMaxCapsules = 16;
/// Largest number of chain segments (moving and fixed joints) between base and tip.
constexpr int kMaxSegments = 32;

}  // namespace ssvplan
