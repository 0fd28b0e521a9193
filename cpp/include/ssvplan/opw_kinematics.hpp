// Closed-form kinematics of 6-joint arms with an ortho-parallel base and a spherical wrist ("OPW",
// Brandstötter, Angerer and Hofbaur 2014): most industrial arms (KUKA, ABB, FANUC, Stäubli, Yaskawa...).
//
// Header-only, Eigen only, noexcept, no allocation. Units: metres and radians.
//
// The OPW form. In the OPW base frame, with every OPW angle theta = 0, the arm stands straight up:
//   joint 1 turns about z through the origin;
//   joint 2 turns about y through (a1, *, c1), joint 3 about y through (a1, *, c1 + c2);
//   the wrist centre is at (a1 + a2, b, c1 + c2 + c3); joints 4 and 6 turn about z through it, joint 5
//   about y through it;
//   the flange frame is the wrist frame moved by c4 along z.
// So the flange frame has the rotation R = Rz(t1) Ry(t2 + t3) Rz(t4) Ry(t5) Rz(t6) and the origin
// C + c4 R e_z, with the wrist centre
//   C = Rz(t1) (a1 + c2 sin t2 + c3 sin(t2 + t3) + a2 cos(t2 + t3), b,
//               c1 + c2 cos t2 + c3 cos(t2 + t3) - a2 sin(t2 + t3)).
// A robot's joint value q_j maps to the OPW angle  t_j = sign_corrections[j] * q_j - offsets_rad[j]
// (and back: q_j = sign_corrections[j] * (t_j + offsets_rad[j])), the convention of the opw_kinematics
// parameter files. OpwKinematics adds a fixed base transform (where the OPW base frame is in the chain's
// base frame) and a fixed tool transform (where the robot's tool frame is in the OPW flange frame).
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace ssvplan {

/// The six joint values of an OPW arm (rad).
using OpwJoints = Eigen::Matrix<double, 6, 1>;

/// The geometry of an OPW arm (see the file comment). Lengths in metres.
struct OpwParameters {
  double a1{0.0};  ///< joint 2 axis: offset from the joint 1 axis along x
  double a2{0.0};  ///< forearm: offset of the wrist centre across the forearm (x at theta = 0)
  double b{0.0};   ///< wrist centre: offset along the joint 2 axis (y)
  double c1{0.0};  ///< joint 2 axis: height above the base along z
  double c2{0.0};  ///< upper arm: joint 2 axis to joint 3 axis (> 0)
  double c3{0.0};  ///< forearm: joint 3 axis to the wrist centre along the forearm (z at theta = 0)
  double c4{0.0};  ///< wrist centre to the flange along the joint 6 axis
  std::array<double, 6> offsets_rad{};                      ///< t_j = sign_j q_j - offset_j
  std::array<int, 6> sign_corrections{{1, 1, 1, 1, 1, 1}};  ///< each +1 or -1
};

/// An OPW arm inside a robot's chain: parameters plus the fixed transforms around them.
struct OpwKinematics {
  OpwParameters parameters{};
  /// Pose of the OPW base frame in the chain's base frame.
  Eigen::Isometry3d opw_base_pose{Eigen::Isometry3d::Identity()};
  /// Pose of the robot's tool (tip link) frame in the OPW flange frame.
  Eigen::Isometry3d tool_in_flange{Eigen::Isometry3d::Identity()};
};

/// Outcome of opw_inverse(). As in KDL and Ruckig: 0 ok, > 0 usable with a caveat, < 0 no solution.
enum class OpwStatus : int {
  Ok = 0,                 ///< every solution within the limits is listed
  Singular = 1,           ///< a singular pose: a free joint was set to its seed value (see free_joints)
  ErrorUnreachable = -1,  ///< no joint vector reaches the pose (whatever the limits)
  ErrorJointLimits = -2,  ///< the pose is reachable, but no solution is within the joint limits
  ErrorInvalidInput = -3  ///< NaN/inf, a non-orthonormal rotation, lower > upper, or c2 or |(a2, c3)| = 0
};

constexpr const char* to_string(OpwStatus status) noexcept {
  switch (status) {
    case OpwStatus::Ok: return "ok";
    case OpwStatus::Singular: return "singular pose (a free joint set to its seed value)";
    case OpwStatus::ErrorUnreachable: return "unreachable pose";
    case OpwStatus::ErrorJointLimits: return "no solution within the joint limits";
    case OpwStatus::ErrorInvalidInput: return "invalid input";
  }
  return "unknown OPW status";
}

constexpr bool is_error(OpwStatus status) noexcept { return static_cast<int>(status) < 0; }

/// All solutions of one pose, nearest to the seed first.
struct OpwSolutions {
  std::array<OpwJoints, 8> q{};  ///< q[0 .. count-1]: robot joint values (rad), within the limits
  int count{0};
  OpwStatus status{OpwStatus::ErrorInvalidInput};
  /// Bit j set: joint j was free at this pose (a singularity) and was set to the seed's value.
  /// Bit 3 (joint 4): wrist singularity, t5 = 0 or pi (joints 4 and 6 aligned; only t4 + t6, or t4 - t6,
  /// is fixed by the pose). Bit 0 (joint 1): shoulder singularity, wrist centre on the joint 1 axis
  /// (b = 0). Bit 1 (joint 2): wrist centre on the joint 2 axis (only where |(a2, c3)| = c2).
  int free_joints{0};
};

namespace internal {

/// Wraps an angle to (-pi, pi].
inline double opw_wrap(double a) noexcept {
  constexpr double kPi = 3.14159265358979323846;
  a = std::remainder(a, 2.0 * kPi);
  return a <= -kPi ? a + 2.0 * kPi : a;
}

/// Wrist angles (t4, t5, t6) of W = Rz(t4) Ry(t5) Rz(t6) for the branch t5 >= 0; the other branch is
/// (t4 + pi, -t5, t6 - pi). t6 comes from t4 + t6 (near t5 = 0) or t4 - t6 (near t5 = pi), which stay
/// exact as joints 4 and 6 align, so the pose error stays at rounding level however close the wrist is to
/// its singularity. Returns false (and sets t4 = t4_seed) when sin t5 is below the singularity threshold.
inline bool opw_wrist(const Eigen::Matrix3d& w, double t4_seed, double& t4, double& t5, double& t6) noexcept {
  constexpr double kPi = 3.14159265358979323846;
  constexpr double kSingularSin = 1e-12;
  const double s5 = std::sqrt(w(0, 2) * w(0, 2) + w(1, 2) * w(1, 2));
  const double c5 = w(2, 2);
  const bool singular = s5 < kSingularSin;
  if (singular) {
    t4 = t4_seed;
    t5 = c5 >= 0.0 ? 0.0 : kPi;
  } else {
    t4 = std::atan2(w(1, 2), w(0, 2));
    t5 = std::atan2(s5, c5);
  }
  if (c5 >= 0.0) {
    // (1 + c5) (cos, sin)(t4 + t6) = (w00 + w11, w10 - w01)
    t6 = std::atan2(w(1, 0) - w(0, 1), w(0, 0) + w(1, 1)) - t4;
  } else {
    // (1 - c5) (cos, sin)(t4 - t6) = (w11 - w00, -(w10 + w01))
    t6 = t4 - std::atan2(-(w(1, 0) + w(0, 1)), w(1, 1) - w(0, 0));
  }
  return !singular;
}

/// Brings q near `seed` (mod 2 pi) and into [lo, hi] (within kLimitSlack, then clamped): the value nearest
/// the seed among q + 2 pi k within the limits. Returns false when no such value exists.
inline bool opw_unwrap(double q, double seed, double lo, double hi, double& out) noexcept {
  constexpr double kTwoPi = 6.28318530717958647692;
  constexpr double kLimitSlack = 1e-12;
  constexpr double kInvTwoPi = 0.15915494309189533577;
  constexpr double kPi = 3.14159265358979323846;
  double d = q - seed;
  if (d > kPi || d < -kPi) d -= kTwoPi * std::floor(d * kInvTwoPi + 0.5);  // within pi of the seed
  double v = seed + d;
  if (v < lo - kLimitSlack) {
    v += kTwoPi * std::ceil((lo - kLimitSlack - v) / kTwoPi);
  } else if (v > hi + kLimitSlack) {
    v -= kTwoPi * std::ceil((v - hi - kLimitSlack) / kTwoPi);
  }
  if (!(v >= lo - kLimitSlack && v <= hi + kLimitSlack)) return false;
  out = v < lo ? lo : (v > hi ? hi : v);
  return true;
}

/// The angle between sides u and v of a triangle with third side w, in [0, pi], from
///   1 - cos = (w - u + v)(w + u - v) / (2 u v),   1 + cos = (u + v - w)(u + v + w) / (2 u v),
/// exact near 0 and pi where acos of the law of cosines is not. False when the sides make no triangle
/// (beyond `slack`, relative). A value below the rounding of its products is 0: the square root would
/// turn that rounding into an angle of ~1e-8 (two solutions for one stretched or folded elbow), while
/// taking 0 moves the triangle's sides by rounding only.
inline bool opw_triangle_angle(double u, double v, double w, double slack, double& angle) noexcept {
  const double two_uv = 2.0 * u * v;
  double one_minus = (w - u + v) * (w + u - v) / two_uv;
  double one_plus = (u + v - w) * (u + v + w) / two_uv;
  if (one_minus < -slack || one_plus < -slack) return false;
  const double sum = u + v + w;
  const double noise = 8.0 * std::numeric_limits<double>::epsilon() * sum * sum / two_uv;
  one_minus = one_minus < noise ? 0.0 : one_minus;
  one_plus = one_plus < noise ? 0.0 : one_plus;
  angle = 2.0 * std::atan2(std::sqrt(one_minus), std::sqrt(one_plus));
  return true;
}

inline bool opw_parameters_usable(const OpwParameters& p) noexcept {
  const double k2 = p.a2 * p.a2 + p.c3 * p.c3;
  bool ok = std::isfinite(p.a1) && std::isfinite(p.a2) && std::isfinite(p.b) && std::isfinite(p.c1) &&
            std::isfinite(p.c2) && std::isfinite(p.c3) && std::isfinite(p.c4) && p.c2 != 0.0 && k2 > 0.0;
  for (int j = 0; j < 6; ++j)
    ok = ok && std::isfinite(p.offsets_rad[j]) && (p.sign_corrections[j] == 1 || p.sign_corrections[j] == -1);
  return ok;
}

inline bool opw_rotation_ok(const Eigen::Matrix3d& r) noexcept {
  return (r * r.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() < 1e-9 && r.determinant() > 0.0;
}

}  // namespace internal

/// Forward kinematics in OPW form: the OPW flange frame in the OPW base frame for robot joint values q.
inline Eigen::Isometry3d opw_flange_pose(const OpwParameters& p, const OpwJoints& q) noexcept {
  double t[6];
  for (int j = 0; j < 6; ++j) t[j] = p.sign_corrections[j] * q[j] - p.offsets_rad[j];
  const double s1 = std::sin(t[0]), c1 = std::cos(t[0]);
  const double s2 = std::sin(t[1]), c2 = std::cos(t[1]);
  const double s23 = std::sin(t[1] + t[2]), c23 = std::cos(t[1] + t[2]);
  const double cx0 = p.a1 + p.c2 * s2 + p.c3 * s23 + p.a2 * c23;
  const double cz0 = p.c1 + p.c2 * c2 + p.c3 * c23 - p.a2 * s23;
  const Eigen::Vector3d centre(cx0 * c1 - p.b * s1, cx0 * s1 + p.b * c1, cz0);
  const Eigen::Matrix3d r_arm =
      (Eigen::AngleAxisd(t[0], Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(t[1] + t[2], Eigen::Vector3d::UnitY()))
          .toRotationMatrix();
  const Eigen::Matrix3d r_wrist =
      (Eigen::AngleAxisd(t[3], Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(t[4], Eigen::Vector3d::UnitY()) *
       Eigen::AngleAxisd(t[5], Eigen::Vector3d::UnitZ()))
          .toRotationMatrix();
  Eigen::Isometry3d flange = Eigen::Isometry3d::Identity();
  flange.linear() = r_arm * r_wrist;
  flange.translation() = centre + p.c4 * flange.linear().col(2);
  return flange;
}

/// Forward kinematics of the tool frame in the chain's base frame.
inline Eigen::Isometry3d opw_tool_pose(const OpwKinematics& k, const OpwJoints& q) noexcept {
  return k.opw_base_pose * opw_flange_pose(k.parameters, q) * k.tool_in_flange;
}

namespace internal {

template <bool kNearestOnly>
OpwStatus opw_solve(const OpwKinematics& k, const Eigen::Isometry3d& tool_pose, const OpwJoints& seed,
                    const OpwJoints& lower, const OpwJoints& upper, OpwSolutions& solutions) noexcept {
  constexpr double kPi = 3.14159265358979323846;
  constexpr double kSlack = 1e-12;  // metres (distances) or unitless (cosines)
  solutions.count = 0;
  solutions.free_joints = 0;
  solutions.status = OpwStatus::ErrorInvalidInput;
  const OpwParameters& p = k.parameters;
  if (!tool_pose.matrix().allFinite() || !opw_rotation_ok(tool_pose.linear()) || !seed.allFinite() ||
      !opw_parameters_usable(p) || (lower.array().isNaN()).any() || (upper.array().isNaN()).any() ||
      (lower.array() > upper.array()).any())
    return solutions.status;

  // Flange pose in the OPW base frame, and the seed in OPW angles.
  const Eigen::Isometry3d flange =
      k.opw_base_pose.inverse(Eigen::Isometry) * tool_pose * k.tool_in_flange.inverse(Eigen::Isometry);
  const Eigen::Matrix3d& r = flange.linear();
  double t_seed[6];
  for (int j = 0; j < 6; ++j) t_seed[j] = p.sign_corrections[j] * seed[j] - p.offsets_rad[j];

  const Eigen::Vector3d c = flange.translation() - p.c4 * r.col(2);
  int free_mask = 0;

  // Joint 1: the wrist centre seen from the joint 1 axis, at distance rho in the arm plane.
  const double horizontal2 = c.x() * c.x() + c.y() * c.y();
  double rho2 = horizontal2 - p.b * p.b;
  if (rho2 < 0.0) {
    if (std::sqrt(horizontal2) < std::abs(p.b) - kSlack) {
      solutions.status = OpwStatus::ErrorUnreachable;
      return solutions.status;
    }
    rho2 = 0.0;
  }
  // On the |b| cylinder rho2 is a difference of nearly equal squares, and its rounding (a few ulps of
  // |b| times the size of the pose) would become a rho of ~1e-9 m through the square root: front and back
  // solutions ~1e-8 rad apart instead of one. Below that noise rho is 0; the position error this causes,
  // rho^2 / (2 |b|), is at rounding level. (b = 0: the threshold is 0 and nothing changes.)
  constexpr double kEps = std::numeric_limits<double>::epsilon();
  const double rho2_noise = 8.0 * kEps * std::abs(p.b) * (std::abs(p.b) + c.norm() + flange.translation().norm());
  if (rho2 < rho2_noise) rho2 = 0.0;
  const double rho = std::sqrt(rho2);
  double phi = 0.0;
  if (std::sqrt(horizontal2) < kSlack) {
    phi = t_seed[0] + std::atan2(p.b, rho);  // so that t1 (front branch) is the seed's t1
    free_mask |= 1;
  } else {
    phi = std::atan2(c.y(), c.x());
  }
  const double shoulder = std::atan2(p.b, rho);
  const double t1_front = phi - shoulder;
  const double t1_back = phi + shoulder - kPi;

  // Joints 2 and 3: the triangle joint 2 axis - joint 3 axis - wrist centre, in the arm plane.
  const double nx1 = rho - p.a1;
  const double dz = c.z() - p.c1;
  const double k2 = p.a2 * p.a2 + p.c3 * p.c3;
  const double kk = std::sqrt(k2);
  const double psi = std::atan2(p.a2, p.c3);
  struct Arm {
    double t1, t2, t3;
  };
  Arm arms[4];
  int arm_count = 0;
  for (int side = 0; side < 2; ++side) {
    const double x = side == 0 ? nx1 : nx1 + 2.0 * p.a1;  // arm-plane distance of the centre (back: -x)
    const double t1 = side == 0 ? t1_front : t1_back;
    const double s = std::hypot(x, dz);
    // Triangle angles by the half-angle form: 1 -/+ cos as products of differences of lengths, which
    // stay exact near the stretched and folded elbow, where acos loses half the digits.
    double inner = 0.0;  // the triangle's angle at the joint 3 axis
    if (!opw_triangle_angle(p.c2, kk, s, kSlack, inner)) continue;
    const double elbow = kPi - inner;  // the bend from the upper arm's direction to the forearm's
    const double direction = side == 0 ? std::atan2(x, dz) : -std::atan2(x, dz);
    if (s < kSlack) {
      // The wrist centre on the joint 2 axis: t2 is free.
      const double t3 = elbow - psi;
      arms[arm_count++] = Arm{t1, t_seed[1], t3};
      free_mask |= 2;
      continue;
    }
    double opening = 0.0;  // angle at the joint 2 axis between the upper arm and the wrist centre
    opw_triangle_angle(s, p.c2, kk, kSlack, opening);
    arms[arm_count++] = Arm{t1, direction - opening, elbow - psi};
    if (elbow > 0.0) arms[arm_count++] = Arm{t1, direction + opening, -elbow - psi};
  }
  if (arm_count == 0) {
    solutions.status = OpwStatus::ErrorUnreachable;
    return solutions.status;
  }

  // Joints 1 to 3 within the limits first: an arm outside them needs no wrist.
  OpwJoints arm_q[4];
  double arm_partial[4];  // squared distance of joints 1 to 3 from the seed's
  int order[4];
  int within_count = 0;
  for (int a = 0; a < arm_count; ++a) {
    bool arm_within = true;
    for (int j = 0; j < 3 && arm_within; ++j) {
      const double t = j == 0 ? arms[a].t1 : (j == 1 ? arms[a].t2 : arms[a].t3);
      arm_within = opw_unwrap(p.sign_corrections[j] * (t + p.offsets_rad[j]), seed[j], lower[j], upper[j], arm_q[a][j]);
    }
    if (!arm_within) continue;
    arm_partial[a] = (arm_q[a].head<3>() - seed.head<3>()).squaredNorm();
    order[within_count++] = a;
  }
  if (kNearestOnly) {
    // Nearest partial distance first (ties in generation order): an arm whose joints 1 to 3 are already
    // farther than the best solution found cannot beat it, and its wrist is not formed.
    for (int i = 1; i < within_count; ++i)
      for (int j = i; j > 0 && arm_partial[order[j - 1]] > arm_partial[order[j]]; --j)
        std::swap(order[j - 1], order[j]);
  }
  double best_distance = std::numeric_limits<double>::infinity();
  int best_index = 0;  // generation index (2 arm + branch) of solutions.q[0] in kNearestOnly
  int best_free = 0;   // the wrist bit of that solution
  // Joints 4 to 6 from the wrist rotation W = (Rz(t1) Ry(t2 + t3))^T R, two branches each.
  for (int o = 0; o < within_count; ++o) {
    const int a = order[o];
    // An arm whose joints 1 to 3 alone are farther from the seed than the best solution cannot hold a nearer
    // one (beyond rounding: the partial sum is grouped unlike the full one), unless it is the earlier copy
    // of the best solution itself, which opw_inverse() keeps (front and back arms coincide on the |b|
    // cylinder around joint 1).
    if (kNearestOnly && arm_partial[a] > best_distance * (1.0 + 1e-12) &&
        !(2 * a < best_index && (arm_q[a].head<3>() - solutions.q[0].head<3>()).cwiseAbs().maxCoeff() < 1e-9))
      continue;
    const Arm& arm = arms[a];
    OpwJoints q = arm_q[a];
    // R_arm = Rz(t1) Ry(t23); W = R_arm^T R, written out.
    const double s1 = std::sin(arm.t1), c1 = std::cos(arm.t1);
    const double s23 = std::sin(arm.t2 + arm.t3), c23 = std::cos(arm.t2 + arm.t3);
    Eigen::Matrix3d r_arm;
    r_arm << c1 * c23, -s1, c1 * s23, s1 * c23, c1, s1 * s23, -s23, 0.0, c23;
    const Eigen::Matrix3d w = r_arm.transpose() * r;
    double t4 = 0.0, t5 = 0.0, t6 = 0.0;
    const bool regular = opw_wrist(w, t_seed[3], t4, t5, t6);
    if (!regular && !kNearestOnly) free_mask |= 8;
    for (int branch = 0; branch < 2; ++branch) {
      const double t[6] = {
          arm.t1, arm.t2, arm.t3, branch == 0 ? t4 : t4 + kPi, branch == 0 ? t5 : -t5, branch == 0 ? t6 : t6 - kPi};
      bool within = true;
      for (int j = 3; j < 6 && within; ++j) {
        const double raw = p.sign_corrections[j] * (t[j] + p.offsets_rad[j]);
        within = opw_unwrap(raw, seed[j], lower[j], upper[j], q[j]);
      }
      if (within && kNearestOnly) {
        // The solution opw_inverse() lists first: the least distance, the earliest generated among equal
        // ones, and of two that coincide (within 1e-9) the earlier, which opw_inverse() keeps.
        const int index = 2 * a + branch;
        const double d = (q - seed).squaredNorm();
        const bool same = solutions.count > 0 && (solutions.q[0] - q).cwiseAbs().maxCoeff() < 1e-9;
        if (solutions.count == 0 ||
            (same ? index < best_index : (d < best_distance || (d == best_distance && index < best_index)))) {
          solutions.q[0] = q;
          solutions.count = 1;
          best_distance = d;
          best_index = index;
          best_free = regular ? 0 : 8;
        }
      } else if (within) {
        bool duplicate = false;
        for (int i = 0; i < solutions.count && !duplicate; ++i)
          duplicate = (solutions.q[static_cast<std::size_t>(i)] - q).cwiseAbs().maxCoeff() < 1e-9;
        if (!duplicate) solutions.q[static_cast<std::size_t>(solutions.count++)] = q;
      }
      if (!regular) break;  // t5 and -t5 coincide: one wrist solution
    }
  }
  if (kNearestOnly) free_mask |= best_free;
  if (solutions.count == 0) {
    solutions.status = OpwStatus::ErrorJointLimits;
    return solutions.status;
  }
  if (kNearestOnly) {
    solutions.free_joints = free_mask;
    solutions.status = free_mask != 0 ? OpwStatus::Singular : OpwStatus::Ok;
    return solutions.status;
  }
  // Insertion sort by distance to the seed (at most 8 entries).
  double d[8];
  for (int i = 0; i < solutions.count; ++i) d[i] = (solutions.q[static_cast<std::size_t>(i)] - seed).squaredNorm();
  for (int i = 1; i < solutions.count; ++i) {
    const OpwJoints qi = solutions.q[static_cast<std::size_t>(i)];
    const double di = d[i];
    int j = i - 1;
    while (j >= 0 && d[j] > di) {
      d[j + 1] = d[j];
      solutions.q[static_cast<std::size_t>(j + 1)] = solutions.q[static_cast<std::size_t>(j)];
      --j;
    }
    d[j + 1] = di;
    solutions.q[static_cast<std::size_t>(j + 1)] = qi;
  }
  solutions.free_joints = free_mask;
  solutions.status = free_mask != 0 ? OpwStatus::Singular : OpwStatus::Ok;
  return solutions.status;
}

}  // namespace internal

/// Inverse kinematics: every joint vector within [lower, upper] whose tool frame (chain base frame) is
/// `tool_pose`, at most 8. Each angle is the value nearest the seed among q_j + 2 pi k within the limits
/// (so a joint with more than 2 pi of travel is unwrapped towards the seed; -inf/+inf limits are fine).
/// Solutions are sorted by their Euclidean joint-space distance to the seed, nearest first.
///
/// Singular poses (status Singular; solutions.free_joints says which joint was free): the solution set is
/// infinite, and a finite representative one is returned with the free joint set to the seed's value:
///  - wrist (t5 = 0 or pi): t4 = the seed's t4, t6 takes the rest; one wrist solution per arm solution
///    (the t5 and -t5 branches coincide), so at most 4 solutions;
///  - shoulder (b = 0 and the wrist centre on the joint 1 axis): t1 = the seed's t1, and t1 - pi;
///  - wrist centre on the joint 2 axis (only possible when |(a2, c3)| = c2): t2 = the seed's t2.
/// Coinciding solutions at an elbow or shoulder boundary (t3 stretched, or the wrist centre on the
/// |b| cylinder around joint 1) are listed once. A singularity is detected when the relevant sine or
/// distance is below 1e-12, so nearby poses are solved by the regular branch, to rounding error.
///
/// Returns solutions.status; count = 0 for every error. noexcept, no allocation, bounded time.
inline OpwStatus opw_inverse(const OpwKinematics& k, const Eigen::Isometry3d& tool_pose, const OpwJoints& seed,
                             const OpwJoints& lower, const OpwJoints& upper, OpwSolutions& solutions) noexcept {
  return internal::opw_solve<false>(k, tool_pose, seed, lower, upper, solutions);
}

/// The solution opw_inverse() lists first (nearest the seed), alone: solutions.q[0], count 1, or count 0
/// with the same error status. The same arithmetic, bit for bit, without the wrists of the arms whose
/// joints 1 to 3 alone are already farther from the seed than a solution found (most of the work: the
/// planner's via points need only this one). status is Singular when the pose is singular at joint 1 or 2,
/// or the returned solution's wrist is (free_joints says which), Ok otherwise.
/// noexcept, no allocation, bounded time.
inline OpwStatus opw_nearest(const OpwKinematics& k, const Eigen::Isometry3d& tool_pose, const OpwJoints& seed,
                             const OpwJoints& lower, const OpwJoints& upper, OpwSolutions& solutions) noexcept {
  return internal::opw_solve<true>(k, tool_pose, seed, lower, upper, solutions);
}

}  // namespace ssvplan
