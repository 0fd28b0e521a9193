// One inverse-kinematics call for every robot: the closed form where the robot has one, the numeric IK
// elsewhere. A drop-in for inverse_kinematics(): same arguments, same result type.
#pragma once

#include <Eigen/Geometry>

#include "ssvplan/opw_kinematics.hpp"
#include "ssvplan/robot_model.hpp"

namespace ssvplan {

/// Inverse kinematics of the tool pose (world frame) nearest `seed`.
///
/// When model.ik_kind() == IkKind::Opw and options.mode is Pose or PositionHoldSeedOrientation (the
/// orientation then taken from FK(seed), as inverse_kinematics() does):
///  - q_out = the OPW solution nearest the seed within the joint limits (Euclidean joint distance, each
///    angle unwrapped towards the seed; at a singular pose the free joint keeps the seed's value, see
///    opw_inverse()); status Converged, iterations 0, residuals measured by FK(q_out), data = FK(q_out);
///  - if those residuals exceed options' tolerances (looser than rounding only in pathological cases),
///    inverse_kinematics() polishes q_out from there and its result is returned;
///  - an unreachable pose returns IkStatus::ErrorUnreachable, a pose reachable only outside the joint
///    limits IkStatus::ErrorOutsideLimits, both with q_out untouched and without spending the numeric
///    iteration budget (the numeric IK could not converge there either: every exact solution it can
///    find is among the OPW solutions).
/// Cost: one opw_nearest() (opw_inverse()'s first solution, without the wrists of arms that cannot be
/// nearer) plus one or two forward_kinematics() passes, about 1 us in all,
/// bounded (see README, "Closed-form IK"), against up to options.max_iterations FK + 6x6 solves.
///
/// Otherwise (IkKind::Numeric, or IkMode::PositionOnly, where the solution set is not finite): exactly
/// inverse_kinematics(model, data, target, seed, q_out, options).
///
/// noexcept, no allocation.
inline IkResult solve_ik(const RobotModel& model, RobotData& data, const Eigen::Isometry3d& target_tool_pose_world,
                         const JointVector& seed, JointVector& q_out, const IkOptions& options = {}) noexcept {
  if (model.ik_kind() != IkKind::Opw || options.mode == IkMode::PositionOnly)
    return inverse_kinematics(model, data, target_tool_pose_world, seed, q_out, options);

  IkResult result;
  const int n = model.dof();
  const Eigen::Matrix3d& rt = target_tool_pose_world.linear();
  if (n != 6 || seed.size() != n || !seed.allFinite() || !target_tool_pose_world.matrix().allFinite() ||
      !((rt * rt.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() < 1e-9) ||
      !(rt.determinant() > 0.0) || options.max_iterations < 0 || !(options.position_tolerance_m > 0.0) ||
      !(options.orientation_tolerance_rad > 0.0) || !(options.initial_damping > 0.0) || !(options.max_step > 0.0) ||
      data.dof != n)
    return result;

  Eigen::Isometry3d target = target_tool_pose_world;
  if (options.mode == IkMode::PositionHoldSeedOrientation) {
    if (forward_kinematics(model, data, seed) != Result::Ok) return result;
    target.linear() = data.tool_pose_world.linear();
  }
  const Eigen::Isometry3d target_in_base = model.base_pose().inverse(Eigen::Isometry) * target;
  // A seed a little past a limit (a measured state within the tracking tolerance) is taken at the limit, as
  // the numeric IK takes it: at a singular pose the free joint keeps the seed's value, which must lie within
  // the limits (it was ErrorOutsideLimits for a reachable pose; blind test).
  const OpwJoints seed_within = OpwJoints(seed).cwiseMax(OpwJoints(model.lower())).cwiseMin(OpwJoints(model.upper()));
  OpwSolutions solutions;
  const OpwStatus status = opw_nearest(model.opw_kinematics(), target_in_base, seed_within, OpwJoints(model.lower()),
                                       OpwJoints(model.upper()), solutions);
  if (is_error(status)) {
    result.status = status == OpwStatus::ErrorUnreachable   ? IkStatus::ErrorUnreachable
                    : status == OpwStatus::ErrorJointLimits ? IkStatus::ErrorOutsideLimits
                                                            : IkStatus::ErrorInvalidInput;
    return result;
  }
  JointVector& q = data.q_work;
  q = solutions.q[0];
  if (forward_kinematics(model, data, q) != Result::Ok) return result;
  Eigen::Matrix<double, 6, 1> e;
  double position_error = 0.0;
  double orientation_error = 0.0;
  internal::ik_error(target, data.tool_pose_world, IkMode::Pose, e, position_error, orientation_error);
  if (!(position_error < options.position_tolerance_m && orientation_error < options.orientation_tolerance_rad)) {
    IkOptions polish = options;
    polish.mode = IkMode::Pose;  // target already holds the orientation to reach
    const JointVector start = q;
    return inverse_kinematics(model, data, target, start, q_out, polish);
  }
  q_out = q;
  result.status = IkStatus::Converged;
  result.position_error_m = position_error;
  result.orientation_error_rad = orientation_error;
  result.iterations = 0;
  return result;
}

}  // namespace ssvplan
