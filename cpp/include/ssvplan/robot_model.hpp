// A robot for the planner: its kinematic chain, joint limits and collision capsules (RobotModel, fixed
// after loading) and the per-cycle workspace (RobotData), with forward and inverse kinematics.
//
// Model/data split as in Pinocchio: f(model, data, q) never allocates and never throws. Loading (URDF
// via urdfdom and KDL, capsule/description files via toml++) is compiled into ssvplan::kinematics and
// throws std::invalid_argument (bad content: the message names the file, link, joint or field) or
// std::runtime_error (a file that cannot be read). No KDL or urdfdom type appears here.
//
// Frames: the world frame is shared by all robots; base_pose() maps the robot's base link frame to the
// world. "Tool frame" is the frame of the tip link. Units: metres, radians, seconds.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Geometry>

#include "ssvplan/capsule.hpp"
#include "ssvplan/kinematic_chain.hpp"
#include "ssvplan/opw_kinematics.hpp"
#include "ssvplan/result.hpp"
#include "ssvplan/types.hpp"

namespace ssvplan {

/// A capsule attached to a link, as read from a description file (setup only).
struct CapsuleSpec {
  std::string name;                             ///< unique name, e.g. "L4"
  std::string link;                             ///< link (frame) the end points are expressed in
  Eigen::Vector3d p0{Eigen::Vector3d::Zero()};  ///< first end point in the link frame (m)
  Eigen::Vector3d p1{Eigen::Vector3d::Zero()};  ///< second end point in the link frame (m)
  double radius{0.0};                           ///< m, >= 0
  bool checked{true};                           ///< takes part in robot-robot checks
};

/// Which inverse kinematics a robot has (see solve_ik() in ssvplan/solve_ik.hpp).
enum class IkKind : int {
  Numeric = 0,  ///< damped least squares only (inverse_kinematics())
  Opw = 1,      ///< closed form, all solutions (opw_inverse()), with the numeric IK for position-only targets
};

constexpr const char* to_string(IkKind kind) noexcept {
  switch (kind) {
    case IkKind::Numeric: return "numeric";
    case IkKind::Opw: return "opw";
  }
  return "unknown";
}

/// Name given to the tool/workpiece capsule in capsule_name().
inline constexpr const char* kToolCapsuleName = "tool";

class RobotModel {
 public:
  /// Loads the chain base_link -> tip_link of a URDF file; capsules are attached by link name.
  static RobotModel from_urdf_file(const std::string& urdf_path, const std::string& base_link,
                                   const std::string& tip_link, const std::vector<CapsuleSpec>& capsule_specs = {},
                                   const Eigen::Isometry3d& base_pose = Eigen::Isometry3d::Identity());
  /// Same from URDF XML text; errors name the source as "<urdf string>".
  static RobotModel from_urdf_string(const std::string& urdf_xml, const std::string& base_link,
                                     const std::string& tip_link, const std::vector<CapsuleSpec>& capsule_specs = {},
                                     const Eigen::Isometry3d& base_pose = Eigen::Isometry3d::Identity());
  /// Loads a robot description TOML (names the URDF, base and tip link; lists capsules and a_max).
  static RobotModel from_description_file(const std::string& toml_path,
                                          const Eigen::Isometry3d& base_pose = Eigen::Isometry3d::Identity());
  /// Reads only the [[capsules]] tables of a TOML file.
  static std::vector<CapsuleSpec> read_capsule_file(const std::string& toml_path);

  // ---- chain and joints
  const std::string& name() const noexcept { return name_; }
  int dof() const noexcept { return chain_.dof(); }
  const KinematicChain& chain() const noexcept { return chain_; }
  const std::string& base_link() const noexcept { return base_link_; }
  const std::string& tip_link() const noexcept { return tip_link_; }
  /// Moving joints in chain order (URDF joint names); q follows this order.
  const std::vector<std::string>& joint_names() const noexcept { return joint_names_; }
  /// Child link name of each chain segment (segment i's frame is this link's frame).
  const std::vector<std::string>& segment_link_names() const noexcept { return segment_links_; }
  /// Position limits (rad or m); -inf/+inf for a continuous joint.
  const JointVector& lower() const noexcept { return lower_; }
  const JointVector& upper() const noexcept { return upper_; }
  /// Velocity limits from the URDF (rad/s or m/s); +inf where the URDF gives none (or 0).
  const JointVector& v_max() const noexcept { return v_max_; }
  /// Acceleration limits from the description file (rad/s^2 or m/s^2); +inf where none is given.
  const JointVector& a_max() const noexcept { return a_max_; }
  /// True when the description file gave a_max for at least one joint.
  bool has_a_max() const noexcept { return has_a_max_; }
  /// Uses the given OPW parameters, read as the chain from its base frame to its tip frame with no further
  /// transform (as opw_kinematics parameter files); setup. Throws std::invalid_argument, `where` and the
  /// field at fault first in the message, unless OPW FK matches the chain's FK to 1e-9 m / 1e-9 rad on 300
  /// seeded random configurations within the limits.
  void set_opw_from_table(const OpwParameters& table, const std::string& where);
  /// Sets a_max for all joints (setup; throws std::invalid_argument for a wrong size or a value <= 0).
  void set_a_max(const JointVector& a_max);

  // ---- inverse kinematics
  /// Opw when the chain is an OPW arm: six revolute joints, an ortho-parallel base and a spherical wrist.
  /// Detected from the joint axes at load time and accepted only when OPW FK matches the chain's FK to
  /// 1e-9 m and 1e-9 rad on 300 seeded random configurations; or given by an [ik.opw] table of the
  /// description file (checked the same way).
  IkKind ik_kind() const noexcept { return ik_kind_; }
  /// The OPW parameters and the fixed transforms around them (chain base frame; meaningful when
  /// ik_kind() == IkKind::Opw).
  const OpwKinematics& opw_kinematics() const noexcept { return opw_; }

  // ---- base pose
  const Eigen::Isometry3d& base_pose() const noexcept { return base_pose_; }
  /// Throws std::invalid_argument when the pose is not finite or its rotation is not orthonormal.
  void set_base_pose(const Eigen::Isometry3d& base_pose);

  // ---- capsules (link capsules in file order, then the tool capsule when set)
  int capsule_count() const noexcept { return link_capsule_count_ + (has_tool_capsule_ ? 1 : 0); }
  int link_capsule_count() const noexcept { return link_capsule_count_; }
  const std::vector<CapsuleSpec>& capsule_specs() const noexcept { return capsule_specs_; }
  /// Name of capsule i; the tool capsule is called kToolCapsuleName.
  const std::string& capsule_name(int i) const noexcept;
  bool capsule_checked(int i) const noexcept {
    return i >= link_capsule_count_ ? true : capsule_checked_[static_cast<std::size_t>(i)];
  }
  /// Frame a capsule is attached to: -1 = base link, else a segment index. Tool capsule: last segment.
  int capsule_frame(int i) const noexcept {
    return i >= link_capsule_count_ ? chain_.segment_count() - 1 : capsule_frame_[static_cast<std::size_t>(i)];
  }
  /// True when capsule i keeps its shape in the world whatever the joints do: a capsule of the base link,
  /// or one that the joints before it only turn about its own axis (the robot library's first-link
  /// capsules along joint 1's axis), found when the model is built. Such capsules stand where the robot
  /// is mounted (their end hemispheres may reach into the floor or table it stands on): the planner
  /// checks them against other robots but not against obstacles. The tool capsule is never fixed.
  bool capsule_fixed(int i) const noexcept {
    return i < link_capsule_count_ && capsule_fixed_[static_cast<std::size_t>(i)];
  }
  /// Capsule i in its own link frame.
  const Capsule& capsule_local(int i) const noexcept {
    return i >= link_capsule_count_ ? tool_capsule_ : capsule_local_[static_cast<std::size_t>(i)];
  }
  /// Sets the tool/workpiece capsule, end points in the tool (tip link) frame; it is always checked.
  /// Throws std::invalid_argument for non-finite points or a negative radius.
  void set_tool_capsule(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1, double radius);
  void clear_tool_capsule() noexcept { has_tool_capsule_ = false; }
  /// set_tool_capsule for the real-time path: returns false (model unchanged) for an invalid capsule.
  bool try_set_tool_capsule(const Capsule& local) noexcept {
    if (!is_valid(local)) return false;
    tool_capsule_ = local;
    has_tool_capsule_ = true;
    return true;
  }
  bool has_tool_capsule() const noexcept { return has_tool_capsule_; }

  /// Builds a model from an already converted chain (used by the loaders; public for tests and for
  /// robots that do not come from a URDF). Throws std::invalid_argument on inconsistent input.
  RobotModel(std::string name, KinematicChain chain, std::string base_link, std::string tip_link,
             std::vector<std::string> joint_names, std::vector<std::string> segment_links, JointVector lower,
             JointVector upper, JointVector v_max, const std::vector<CapsuleSpec>& capsule_specs,
             const Eigen::Isometry3d& base_pose);

 private:
  void find_fixed_capsules();  // fills capsule_fixed_ (see capsule_fixed())
  std::string name_;
  KinematicChain chain_{};
  std::string base_link_;
  std::string tip_link_;
  std::vector<std::string> joint_names_;
  std::vector<std::string> segment_links_;
  JointVector lower_{};
  JointVector upper_{};
  JointVector v_max_{};
  JointVector a_max_{};
  bool has_a_max_{false};
  Eigen::Isometry3d base_pose_{Eigen::Isometry3d::Identity()};
  std::vector<CapsuleSpec> capsule_specs_;
  std::array<Capsule, kMaxCapsules> capsule_local_{};
  std::array<int, kMaxCapsules> capsule_frame_{};
  std::array<bool, kMaxCapsules> capsule_checked_{};
  std::array<bool, kMaxCapsules> capsule_fixed_{};
  int link_capsule_count_{0};
  Capsule tool_capsule_{};
  bool has_tool_capsule_{false};
  std::string tool_capsule_name_{kToolCapsuleName};
  IkKind ik_kind_{IkKind::Numeric};
  OpwKinematics opw_{};
};

/// Loads a robot description TOML (same as RobotModel::from_description_file).
inline RobotModel load_robot_description(const std::string& toml_path,
                                         const Eigen::Isometry3d& base_pose = Eigen::Isometry3d::Identity()) {
  return RobotModel::from_description_file(toml_path, base_pose);
}

/// Per-cycle workspace of one robot: allocated once from a model, then reused by every call.
struct RobotData {
  explicit RobotData(const RobotModel& model);

  const Eigen::Isometry3d& tool_pose() const noexcept { return tool_pose_world; }
  /// World pose of segment i's frame (see RobotModel::segment_link_names()).
  const Eigen::Isometry3d& segment_frame(int i) const noexcept { return segment_frames[static_cast<std::size_t>(i)]; }
  /// World pose of the frame of joint j's child link (0 <= j < dof).
  const Eigen::Isometry3d& joint_frame(int j) const noexcept {
    return segment_frames[static_cast<std::size_t>(joint_segments[static_cast<std::size_t>(j)])];
  }
  /// All capsules in the world frame (model order: link capsules, then the tool capsule when set).
  const Capsule* capsules() const noexcept { return world_capsules.data(); }
  int capsule_count() const noexcept { return world_capsule_count; }
  /// Only the capsules that take part in robot-robot checks, contiguous, for min_clearance().
  const Capsule* checked_capsules() const noexcept { return checked.data(); }
  int checked_capsule_count() const noexcept { return checked_count; }
  /// Index into capsules() (and the model's capsule_name()) of checked capsule k.
  int checked_capsule_index(int k) const noexcept { return checked_index[static_cast<std::size_t>(k)]; }

  // Workspace, public as in Pinocchio's Data; filled by forward_kinematics().
  int dof{0};
  int segment_count{0};
  Eigen::Isometry3d base_pose_world{Eigen::Isometry3d::Identity()};
  Eigen::Isometry3d tool_pose_world{Eigen::Isometry3d::Identity()};
  std::array<Eigen::Isometry3d, kMaxSegments> segment_frames{};
  std::array<int, kMaxDof> joint_segments{};
  std::array<Capsule, kMaxCapsules> world_capsules{};
  int world_capsule_count{0};
  std::array<Capsule, kMaxCapsules> checked{};
  std::array<int, kMaxCapsules> checked_index{};
  int checked_count{0};
  JointTrigCache joint_trig{};  ///< the last configuration's cos and sin per joint (chain_forward)
  Jacobian6 jacobian{};
  JointVector q_work{};   ///< IK scratch
  JointVector q_trial{};  ///< IK scratch
};

/// The frames of forward_kinematics() only: every segment frame and the tool pose, with the capsules
/// left as they are (place_capsule() forms the ones a caller reads, from these frames). For a caller that
/// reads a few capsules of many configurations (the guard's boxes). Same errors and checks.
/// `capsule_frames_only`: only the frames up to the last one a capsule is attached to (what
/// place_capsule() and the sweep bounds read); the later frames and the tool pose are left as they are.
inline Result forward_kinematics_frames(const RobotModel& model, RobotData& data, const JointVector& q,
                                        bool capsule_frames_only = false) noexcept {
  const KinematicChain& chain = model.chain();
  if (q.size() != chain.dof() || data.dof != chain.dof() || data.segment_count != chain.segment_count() ||
      !q.allFinite())
    return Result::ErrorInvalidInput;
  data.base_pose_world = model.base_pose();
  if (capsule_frames_only) {
    int segments = 0;
    for (int k = 0; k < model.capsule_count(); ++k) segments = std::max(segments, model.capsule_frame(k) + 1);
    data.world_capsule_count = model.capsule_count();
    chain_forward(chain, data.base_pose_world, q.data(), data.segment_frames.data(), &data.joint_trig, segments);
    return Result::Ok;
  }
  chain_forward(chain, data.base_pose_world, q.data(), data.segment_frames.data(), &data.joint_trig);
  data.tool_pose_world = chain.segment_count() > 0
                             ? data.segment_frames[static_cast<std::size_t>(chain.segment_count() - 1)]
                             : data.base_pose_world;
  data.world_capsule_count = model.capsule_count();
  return Result::Ok;
}

/// Capsule i (< model.capsule_count()) in the world frame, from data's frames: forward_kinematics()'s
/// capsule, bit for bit, once forward_kinematics_frames() has formed them.
inline void place_capsule(const RobotModel& model, RobotData& data, int i) noexcept {
  const int frame = model.capsule_frame(i);
  const Eigen::Isometry3d& f = frame < 0 ? data.base_pose_world : data.segment_frames[static_cast<std::size_t>(frame)];
  const Capsule& local = model.capsule_local(i);
  Capsule& world = data.world_capsules[static_cast<std::size_t>(i)];
  world.p0 = f * local.p0;
  world.p1 = f * local.p1;
  world.radius = local.radius;
}

/// Forward kinematics: every segment frame, the tool pose and every capsule in the world frame, in one
/// pass along the chain. Returns ErrorInvalidInput (data untouched) when q has the wrong size or is not
/// finite, or when data was built for a different chain. noexcept, no allocation.
inline Result forward_kinematics(const RobotModel& model, RobotData& data, const JointVector& q) noexcept {
  const Result status = forward_kinematics_frames(model, data, q);
  if (status != Result::Ok) return status;
  const int count = model.capsule_count();
  data.checked_count = 0;
  for (int i = 0; i < count; ++i) {
    place_capsule(model, data, i);
    if (model.capsule_checked(i)) {
      data.checked[static_cast<std::size_t>(data.checked_count)] = data.world_capsules[static_cast<std::size_t>(i)];
      data.checked_index[static_cast<std::size_t>(data.checked_count)] = i;
      ++data.checked_count;
    }
  }
  return Result::Ok;
}

// ------------------------------------------------------------------------------------------------
// Inverse kinematics

/// Outcome of inverse_kinematics(). Negative = error with q_out untouched (as Result and KDL).
enum class IkStatus : int {
  Converged = 0,           ///< both residuals below the tolerances; q_out within limits
  NotConverged = 1,        ///< iteration budget spent; q_out is the best iterate (within limits)
  JointLimits = 2,         ///< not converged and the best iterate has a joint on a limit
  ErrorInvalidInput = -1,  ///< wrong size, NaN/inf, a non-orthonormal target rotation, bad options
  ErrorUnreachable = -2,   ///< closed-form IK (solve_ik): no joint vector reaches the target
  ErrorOutsideLimits = -3  ///< closed-form IK (solve_ik): reachable only outside the joint limits
};

constexpr const char* to_string(IkStatus status) noexcept {
  switch (status) {
    case IkStatus::Converged: return "converged";
    case IkStatus::NotConverged: return "not converged (iteration limit)";
    case IkStatus::JointLimits: return "not converged, stopped at a joint limit";
    case IkStatus::ErrorInvalidInput: return "invalid input";
    case IkStatus::ErrorUnreachable: return "unreachable target";
    case IkStatus::ErrorOutsideLimits: return "target reachable only outside the joint limits";
  }
  return "unknown IK status";
}

/// What the IK target constrains.
enum class IkMode : int {
  Pose = 0,                         ///< position and orientation of the tool frame
  PositionHoldSeedOrientation = 1,  ///< target position; orientation held at FK(seed)'s orientation
  PositionOnly = 2,                 ///< target position only; orientation free
};

struct IkOptions {
  IkMode mode{IkMode::Pose};
  int max_iterations{100};                  ///< bound on FK + 6x6 solves: fixes the worst-case time
  double position_tolerance_m{1e-10};       ///< converged when |p_target - p| is below this ...
  double orientation_tolerance_rad{1e-10};  ///< ... and the rotation angle error is below this
  double initial_damping{1e-2};             ///< Levenberg-Marquardt lambda at the first iteration
  double max_step{0.5};                     ///< largest change of one joint per iteration (rad or m)
};

struct IkResult {
  IkStatus status{IkStatus::ErrorInvalidInput};
  double position_error_m{std::numeric_limits<double>::infinity()};       ///< at q_out
  double orientation_error_rad{std::numeric_limits<double>::infinity()};  ///< angle of R_target R^T
  int iterations{0};                                                      ///< Jacobian solves done
};

namespace internal {

/// Task-space error (world frame): [p_target - p; log(R_target R^T)]; also the two residual norms.
inline void ik_error(const Eigen::Isometry3d& target, const Eigen::Isometry3d& current, IkMode mode,
                     Eigen::Matrix<double, 6, 1>& e, double& position_error, double& orientation_error) noexcept {
  e.head<3>() = target.translation() - current.translation();
  const Eigen::Matrix3d r_err = target.linear() * current.linear().transpose();
  const Eigen::AngleAxisd aa(r_err);
  orientation_error = std::abs(aa.angle());
  e.tail<3>() = aa.angle() * aa.axis();
  position_error = e.head<3>().norm();
  if (mode == IkMode::PositionOnly) e.tail<3>().setZero();
}

inline double ik_cost(const Eigen::Matrix<double, 6, 1>& e) noexcept { return e.squaredNorm(); }

}  // namespace internal

/// Inverse kinematics of the tool pose (world frame), seeded from `seed`: joint-limited, damped
/// least-squares Newton-Raphson (Levenberg-Marquardt on J J^T + lambda^2 I with Nielsen's damping update:
/// a step that lowers the error is kept and lambda shrinks by how well the linear model predicted the
/// decrease; a step that does not is discarded and lambda grows, faster each time; the fixed 10x up/down
/// rule stalls in the curved valleys near the shoulder singularity). Every
/// iterate is clamped to [lower, upper]; joints on a limit that the step pushes outwards are frozen for
/// that step. At most options.max_iterations Jacobian solves (each: one FK pass, one 6x6 LDLT), so the
/// worst case is bounded. On return (status >= 0) q_out is the best iterate and data holds FK(q_out).
/// noexcept, no allocation. solve_ik() (ssvplan/solve_ik.hpp) takes the same arguments and uses the
/// closed form instead where the robot has one.
inline IkResult inverse_kinematics(const RobotModel& model, RobotData& data,
                                   const Eigen::Isometry3d& target_tool_pose_world, const JointVector& seed,
                                   JointVector& q_out, const IkOptions& options = {}) noexcept {
  IkResult result;
  const int n = model.dof();
  const Eigen::Matrix3d& rt = target_tool_pose_world.linear();
  if (seed.size() != n || !seed.allFinite() || !target_tool_pose_world.matrix().allFinite() ||
      !((rt * rt.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() < 1e-9) ||
      !(rt.determinant() > 0.0) || options.max_iterations < 0 || !(options.position_tolerance_m > 0.0) ||
      !(options.orientation_tolerance_rad > 0.0) || !(options.initial_damping > 0.0) || !(options.max_step > 0.0) ||
      data.dof != n)
    return result;

  const JointVector& lo = model.lower();
  const JointVector& hi = model.upper();
  JointVector& q = data.q_work;
  JointVector& trial = data.q_trial;
  q = seed.cwiseMax(lo).cwiseMin(hi);
  if (forward_kinematics(model, data, q) != Result::Ok) return result;

  Eigen::Isometry3d target = target_tool_pose_world;
  if (options.mode == IkMode::PositionHoldSeedOrientation) {
    // Hold the orientation the robot has at the seed itself (not the clamped seed).
    JointVector& s = trial;
    s = seed;
    if (forward_kinematics(model, data, s) != Result::Ok) return result;
    target.linear() = data.tool_pose_world.linear();
    if (forward_kinematics(model, data, q) != Result::Ok) return result;
  }
  const bool position_only = options.mode == IkMode::PositionOnly;

  Eigen::Matrix<double, 6, 1> e;
  double pos_err = 0.0;
  double ori_err = 0.0;
  internal::ik_error(target, data.tool_pose_world, options.mode, e, pos_err, ori_err);
  double cost = internal::ik_cost(e);
  // mu = lambda^2 is added to the diagonal of J J^T.
  constexpr double kMinMu = 1e-24;
  constexpr double kMaxMu = 1e12;
  double mu = options.initial_damping * options.initial_damping;
  double nu = 2.0;
  const auto converged = [&](double pe, double oe) {
    return pe < options.position_tolerance_m && (position_only || oe < options.orientation_tolerance_rad);
  };

  int iterations = 0;
  Eigen::Matrix<double, 6, 6> a;
  Eigen::Matrix<double, 6, 1> y;
  JointVector dq(n);
  while (!converged(pos_err, ori_err) && iterations < options.max_iterations) {
    ++iterations;
    chain_jacobian(model.chain(), data.segment_frames.data(), data.tool_pose_world.translation(), data.jacobian);
    Jacobian6& jac = data.jacobian;
    if (position_only) jac.bottomRows<3>().setZero();
    // Freeze joints on a limit that the unconstrained step would push outwards (two passes suffice in
    // practice; a third changes nothing measurable).
    for (int pass = 0; pass < 3; ++pass) {
      a.noalias() = jac * jac.transpose();
      a.diagonal().array() += mu;
      if (position_only) a.bottomRightCorner<3, 3>().setIdentity();
      y = a.ldlt().solve(e);
      dq.noalias() = jac.transpose() * y;
      bool frozen = false;
      for (int j = 0; j < n; ++j) {
        if ((q[j] <= lo[j] && dq[j] < 0.0) || (q[j] >= hi[j] && dq[j] > 0.0)) {
          if (jac.col(j).squaredNorm() > 0.0) frozen = true;
          jac.col(j).setZero();
          dq[j] = 0.0;
        }
      }
      if (!frozen) break;
    }
    const double largest = dq.cwiseAbs().maxCoeff();
    if (largest > options.max_step) dq *= options.max_step / largest;
    trial = (q + dq).cwiseMax(lo).cwiseMin(hi);
    if (forward_kinematics(model, data, trial) != Result::Ok) break;
    Eigen::Matrix<double, 6, 1> e_trial;
    double pe = 0.0;
    double oe = 0.0;
    internal::ik_error(target, data.tool_pose_world, options.mode, e_trial, pe, oe);
    const double c = internal::ik_cost(e_trial);
    if (c < cost) {
      // Nielsen's update: shrink the damping by how well the linear model predicted the decrease.
      const Eigen::Matrix<double, 6, 1> r_lin = e - jac * dq;
      const double predicted = cost - r_lin.squaredNorm();
      const double rho = predicted > 0.0 ? (cost - c) / predicted : 0.0;
      const double t = 2.0 * rho - 1.0;
      mu = std::max(mu * std::max(1.0 / 3.0, 1.0 - t * t * t), kMinMu);
      nu = 2.0;
      q = trial;
      e = e_trial;
      cost = c;
      pos_err = pe;
      ori_err = oe;
    } else {
      mu = std::min(mu * nu, kMaxMu);
      nu = std::min(2.0 * nu, 1024.0);
      forward_kinematics(model, data, q);  // data must describe the kept iterate
    }
  }
  if (forward_kinematics(model, data, q) != Result::Ok) return result;
  q_out = q;
  result.iterations = iterations;
  result.position_error_m = pos_err;
  result.orientation_error_rad = ori_err;
  if (converged(pos_err, ori_err)) {
    result.status = IkStatus::Converged;
  } else {
    bool at_limit = false;
    for (int j = 0; j < n; ++j) at_limit = at_limit || q[j] <= lo[j] || q[j] >= hi[j];
    result.status = at_limit ? IkStatus::JointLimits : IkStatus::NotConverged;
  }
  return result;
}

}  // namespace ssvplan
