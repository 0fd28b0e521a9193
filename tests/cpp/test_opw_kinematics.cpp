// Closed-form (OPW) inverse kinematics: detection from the chain, the [ik.opw] table, FK(IK(pose))
// round trips on every shipped OPW robot and on synthetic OPW chains (reference: the chain's own FK, not
// OPW FK), completeness against the numeric IK, singular / unreachable / out-of-limit poses, unwrapping,
// the solve_ik() dispatch, and no allocation in the real-time calls.
#define EIGEN_RUNTIME_NO_MALLOC
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <string>
#include <system_error>
#include <vector>

#include <Eigen/SVD>

#include "kinematics_test_support.hpp"
#include "opw_from_chain.hpp"
#include "ssvplan/opw_kinematics.hpp"
#include "ssvplan/robot_model.hpp"
#include "ssvplan/solve_ik.hpp"

#include "allocation_counter.hpp"

using namespace ssvplan;
using namespace ssvplan_test;

namespace {

// The issue asks for 1e5 poses per robot; under the sanitizers (10-20x slower) a tenth of them.
#if defined(__SANITIZE_ADDRESS__)
constexpr int kRoundTrips = 10000;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
constexpr int kRoundTrips = 10000;
#else
constexpr int kRoundTrips = 100000;
#endif
#else
constexpr int kRoundTrips = 100000;
#endif

constexpr double kTolerance = 1e-10;  // m and rad

std::vector<std::string> shipped_robot_files() {
  std::vector<std::string> files;
  for (const auto& entry : std::filesystem::directory_iterator(data_dir() + "/robots"))
    if (entry.path().extension() == ".toml") files.push_back(entry.path().string());
  std::sort(files.begin(), files.end());
  return files;
}

double angle_between(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) { return rotation_angle(a, b); }

/// Same joint configuration up to whole turns of each joint.
bool same_modulo_turns(const JointVector& a, const OpwJoints& b, double tol) {
  for (int j = 0; j < 6; ++j)
    if (std::abs(std::remainder(a[j] - b[j], 2.0 * kPi)) > tol) return false;
  return true;
}

Eigen::Isometry3d random_transform(std::mt19937_64& rng, double reach) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = Eigen::Quaterniond(Eigen::Vector4d(u(rng), u(rng), u(rng), u(rng)).normalized()).toRotationMatrix();
  t.translation() = reach * Eigen::Vector3d(u(rng), u(rng), u(rng));
  return t;
}

/// An OPW arm built as a chain of arbitrary frames: each link frame carries a random extra rotation (as
/// URDF link frames do), b is split over three links, and random base and tool transforms are added. The
/// chain is written from the OPW definition (joint axes and points), not from opw_flange_pose().
/// `adjust` may change the drawn parameters before the chain is built (for the singular geometries).
template <class Adjust>
RobotModel synthetic_opw_robot(std::mt19937_64& rng, OpwParameters& p, Eigen::Isometry3d& base, Eigen::Isometry3d& tool,
                               Adjust&& adjust) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  p.a1 = 0.3 * u(rng);
  p.a2 = 0.2 * u(rng);
  p.b = 0.05 + 0.15 * std::abs(u(rng));
  if (u(rng) < 0.0) p.b = -p.b;
  p.c1 = 0.3 + 0.4 * std::abs(u(rng));
  p.c2 = 0.3 + 0.6 * std::abs(u(rng));
  p.c3 = 0.3 + 0.6 * std::abs(u(rng));
  p.c4 = 0.05 + 0.2 * std::abs(u(rng));
  for (std::size_t j = 0; j < 6; ++j) {
    p.offsets_rad[j] = 3.0 * u(rng);
    p.sign_corrections[j] = u(rng) < 0.0 ? -1 : 1;
  }
  adjust(p);
  base = random_transform(rng, 0.5);
  tool = random_transform(rng, 0.1);
  const Eigen::Vector3d ey = Eigen::Vector3d::UnitY(), ez = Eigen::Vector3d::UnitZ();
  const double b1 = p.b * 0.3, b2 = p.b * 0.5, b3 = p.b - b1 - b2;
  // In OPW frames: joint motion about s*axis by q equals OPW rotation t = s q - offset after the origin
  // rotation by -offset.
  const Eigen::Isometry3d opw_origins[6] = {
      Eigen::Isometry3d::Identity() * Eigen::AngleAxisd(-p.offsets_rad[0], ez),
      xyz_rpy(p.a1, b1, p.c1) * Eigen::AngleAxisd(-p.offsets_rad[1], ey),
      xyz_rpy(0, b2, p.c2) * Eigen::AngleAxisd(-p.offsets_rad[2], ey),
      xyz_rpy(p.a2, b3, p.c3) * Eigen::AngleAxisd(-p.offsets_rad[3], ez),
      Eigen::Isometry3d(Eigen::AngleAxisd(-p.offsets_rad[4], ey)),
      Eigen::Isometry3d(Eigen::AngleAxisd(-p.offsets_rad[5], ez)),
  };
  const Eigen::Vector3d opw_axes[6] = {ez, ey, ey, ez, ey, ez};
  KinematicChain chain;
  Eigen::Isometry3d previous_extra = Eigen::Isometry3d::Identity();
  for (int j = 0; j < 6; ++j) {
    // Re-express link j in a frame rotated by `extra`: origin' = extra_{j-1}^-1 origin extra_j.
    const Eigen::Isometry3d extra = random_transform(rng, 0.0);
    ChainSegment s;
    s.type = JointType::Revolute;
    s.origin = previous_extra.inverse() * (j == 0 ? base : Eigen::Isometry3d::Identity()) * opw_origins[j] * extra;
    s.axis = extra.linear().transpose() * (p.sign_corrections[static_cast<std::size_t>(j)] * opw_axes[j]);
    chain.add_segment(s);
    previous_extra = extra;
  }
  ChainSegment flange;
  flange.origin = previous_extra.inverse() * xyz_rpy(0, 0, p.c4) * tool;
  chain.add_segment(flange);
  JointVector lower(6), upper(6), v_max = JointVector::Constant(6, 1.0);
  for (int j = 0; j < 6; ++j) {
    lower[j] = -kPi + 0.2 * u(rng);
    upper[j] = kPi + 0.2 * u(rng);
  }
  lower[5] = -2.0 * kPi + 0.3;  // more than a turn: unwrapping matters
  upper[5] = 2.0 * kPi - 0.3;
  return RobotModel("synthetic", chain, "base", "tip", {"j1", "j2", "j3", "j4", "j5", "j6"},
                    {"l1", "l2", "l3", "l4", "l5", "l6", "tip"}, lower, upper, v_max, {},
                    Eigen::Isometry3d::Identity());
}

RobotModel synthetic_opw_robot(std::mt19937_64& rng, OpwParameters& p, Eigen::Isometry3d& base,
                               Eigen::Isometry3d& tool) {
  return synthetic_opw_robot(rng, p, base, tool, [](OpwParameters&) {});
}

/// Synthetic robot number `index`, from its own generator: which robots a test sees does not depend on
/// what was drawn before (the shipped robots, other tests).
RobotModel synthetic_opw_robot(int index) {
  std::mt19937_64 rng(1000 + static_cast<std::uint64_t>(index));
  OpwParameters p;
  Eigen::Isometry3d base, tool;
  return synthetic_opw_robot(rng, p, base, tool);
}

/// A seed for a shipped robot's generator from its file name (FNV-1a): adding a robot changes no other's.
std::uint64_t seed_of(const std::string& file) {
  std::uint64_t h = 14695981039346656037ull;
  for (const char c : std::filesystem::path(file).filename().string())
    h = (h ^ static_cast<unsigned char>(c)) * 1099511628211ull;
  return h;
}

OpwJoints lower6(const RobotModel& m) { return OpwJoints(m.lower()); }
OpwJoints upper6(const RobotModel& m) { return OpwJoints(m.upper()); }

struct RoundTripStats {
  int poses{0};
  int solutions{0};
  double position_error_m{0.0};
  double orientation_error_rad{0.0};
};

/// FK(IK(FK(q))) for `count` random q within the limits, checked with the chain's FK; the original q must
/// be among the solutions (up to whole turns), solutions within limits and sorted by distance to the seed.
RoundTripStats round_trips(const RobotModel& m, int count, std::uint64_t seed) {
  RobotData d(m);
  std::mt19937_64 rng(seed);
  RoundTripStats stats;
  OpwSolutions sol;
  for (int k = 0; k < count; ++k) {
    const JointVector q = random_q(m, rng);
    const JointVector q_seed = random_q(m, rng);
    forward_kinematics(m, d, q);
    const Eigen::Isometry3d target = d.tool_pose();  // base pose is the identity here
    const OpwStatus status = opw_inverse(m.opw_kinematics(), target, OpwJoints(q_seed), lower6(m), upper6(m), sol);
    EXPECT_FALSE(is_error(status)) << m.name() << ": " << to_string(status) << " for q = " << q.transpose();
    if (is_error(status)) return stats;
    bool found = false;
    double previous = -1.0;
    for (int i = 0; i < sol.count; ++i) {
      const OpwJoints& s = sol.q[static_cast<std::size_t>(i)];
      forward_kinematics(m, d, JointVector(s));
      const double pe = (d.tool_pose().translation() - target.translation()).norm();
      const double oe = angle_between(d.tool_pose().linear(), target.linear());
      stats.position_error_m = std::max(stats.position_error_m, pe);
      stats.orientation_error_rad = std::max(stats.orientation_error_rad, oe);
      EXPECT_TRUE((s.array() >= lower6(m).array()).all() && (s.array() <= upper6(m).array()).all()) << s.transpose();
      const double dist = (s - OpwJoints(q_seed)).squaredNorm();
      EXPECT_GE(dist, previous) << "solutions not sorted nearest to the seed first";
      previous = dist;
      found = found || same_modulo_turns(q, s, 1e-7);
    }
    // A singular pose lists a representative solution set, which need not hold q itself.
    if (sol.free_joints == 0) {
      EXPECT_TRUE(found) << m.name() << ": q = " << q.transpose() << " not among the solutions";
    }
    ++stats.poses;
    stats.solutions += sol.count;
    if (::testing::Test::HasFailure()) return stats;
  }
  return stats;
}

}  // namespace

// ---- detection

TEST(OpwDetection, Kr6HasTheReferenceParameters) {
  const RobotModel m = RobotModel::from_description_file(kr6_description());
  ASSERT_EQ(m.ik_kind(), IkKind::Opw);
  EXPECT_STREQ(to_string(m.ik_kind()), "opw");
  const OpwParameters& p = m.opw_kinematics().parameters;
  // From the reference notes (the robot's published OPW parameter file), mm -> m.
  EXPECT_NEAR(p.a1, 0.025, 1e-12);
  EXPECT_NEAR(p.a2, -0.035, 1e-12);
  EXPECT_NEAR(p.b, 0.0, 1e-12);
  EXPECT_NEAR(p.c1, 0.400, 1e-12);
  EXPECT_NEAR(p.c2, 0.315, 1e-12);
  EXPECT_NEAR(p.c3, 0.365, 1e-12);
  EXPECT_NEAR(p.c4, 0.080, 1e-12);
  const double offsets[6] = {0, -kPi / 2, 0, 0, 0, 0};
  const int signs[6] = {-1, 1, 1, -1, 1, -1};
  for (std::size_t j = 0; j < 6; ++j) {
    EXPECT_NEAR(p.offsets_rad[j], offsets[j], 1e-12) << j;
    EXPECT_EQ(p.sign_corrections[j], signs[j]) << j;
  }
  EXPECT_TRUE(m.opw_kinematics().opw_base_pose.isApprox(Eigen::Isometry3d::Identity(), 1e-12));
  EXPECT_TRUE(m.opw_kinematics().tool_in_flange.isApprox(Eigen::Isometry3d::Identity(), 1e-12));
}

TEST(OpwDetection, SevenJointArmIsNumeric) {
  const RobotModel m = RobotModel::from_description_file(test_data_dir() + "/arm7.toml");
  EXPECT_EQ(m.ik_kind(), IkKind::Numeric);
  EXPECT_STREQ(to_string(m.ik_kind()), "numeric");
}

TEST(OpwDetection, SyntheticChainsAreDetectedAndBrokenOnesAreNot) {
  std::mt19937_64 rng(7);
  for (int trial = 0; trial < 20; ++trial) {
    OpwParameters p;
    Eigen::Isometry3d base, tool;
    const RobotModel m = synthetic_opw_robot(rng, p, base, tool);
    ASSERT_EQ(m.ik_kind(), IkKind::Opw) << "trial " << trial;
    // A wrist that is not spherical (joint 6 axis moved by 1 mm) is not OPW.
    KinematicChain broken;
    for (int i = 0; i < m.chain().segment_count(); ++i) {
      ChainSegment s = m.chain().segment(i);
      if (i == 5) s.origin.translation() += 1e-3 * s.origin.linear() * s.axis.unitOrthogonal();
      broken.add_segment(s);
    }
    const RobotModel b("broken", broken, "base", "tip", m.joint_names(), m.segment_link_names(), m.lower(), m.upper(),
                       m.v_max(), {}, Eigen::Isometry3d::Identity());
    EXPECT_EQ(b.ik_kind(), IkKind::Numeric) << "trial " << trial;
  }
}

// ---- round trips

TEST(OpwRoundTrip, EveryShippedOpwRobot) {
  int opw_robots = 0;
  for (const std::string& file : shipped_robot_files()) {
    const RobotModel m = RobotModel::from_description_file(file);
    if (m.ik_kind() != IkKind::Opw) continue;
    ++opw_robots;
    const RoundTripStats s = round_trips(m, kRoundTrips, 11);
    EXPECT_EQ(s.poses, kRoundTrips) << file;
    EXPECT_LT(s.position_error_m, kTolerance) << file;
    EXPECT_LT(s.orientation_error_rad, kTolerance) << file;
    std::printf("  %-24s %d poses, %.2f solutions per pose, worst %.2g m / %.2g rad\n", m.name().c_str(), s.poses,
                static_cast<double>(s.solutions) / std::max(1, s.poses), s.position_error_m, s.orientation_error_rad);
  }
  EXPECT_GE(opw_robots, 1) << "no shipped OPW robot found (the KR6 is one)";
}

TEST(OpwRoundTrip, SyntheticChainsWithOffsetsSignsAndFixedTransforms) {
  std::mt19937_64 rng(3);
  constexpr int kRobots = 20;
  RoundTripStats total;
  for (int trial = 0; trial < kRobots; ++trial) {
    OpwParameters p;
    Eigen::Isometry3d base, tool;
    const RobotModel m = synthetic_opw_robot(rng, p, base, tool);
    ASSERT_EQ(m.ik_kind(), IkKind::Opw);
    const RoundTripStats s = round_trips(m, kRoundTrips / kRobots, 100 + static_cast<std::uint64_t>(trial));
    ASSERT_EQ(s.poses, kRoundTrips / kRobots) << "trial " << trial;
    total.position_error_m = std::max(total.position_error_m, s.position_error_m);
    total.orientation_error_rad = std::max(total.orientation_error_rad, s.orientation_error_rad);
  }
  EXPECT_LT(total.position_error_m, kTolerance);
  EXPECT_LT(total.orientation_error_rad, kTolerance);
}

// A numeric solution converges in task space (residual r below 1e-10), so it is near an exact solution
// only to first order, within r / sigma_min of it (sigma_min: the Jacobian's smallest singular value). Near
// a singularity that is far more than any fixed joint tolerance: one synthetic pose, 0.9 um outside the
// |b| cylinder around joint 1 with the wrist 0.1 rad from straight, has sigma_min = 3e-5 and a numeric
// solution 1.1e-6 rad from the exact one (which it reaches when its tolerance is 1e-13). So each numeric
// solution is compared, in joint space, with the nearest OPW solution against that bound; at regular poses
// the bound is a few 1e-9 rad.
struct NumericComparison {
  int converged{0};
  int compared{0};
  int missing{0};
  double worst_ratio{0.0};  ///< joint distance / bound, over the compared solutions
};

NumericComparison compare_with_numeric(const RobotModel& m, std::uint64_t rng_seed, int poses, int seeds_per_pose) {
  RobotData d(m);
  std::mt19937_64 rng(rng_seed);
  NumericComparison c;
  OpwSolutions sol;
  for (int k = 0; k < poses; ++k) {
    const JointVector q = random_q(m, rng);
    forward_kinematics(m, d, q);
    const Eigen::Isometry3d target = d.tool_pose();
    EXPECT_FALSE(is_error(opw_inverse(m.opw_kinematics(), target, OpwJoints(q), lower6(m), upper6(m), sol)));
    for (int s = 0; s < seeds_per_pose; ++s) {
      const JointVector seed = random_q(m, rng);
      JointVector q_out(6);
      const IkResult r = inverse_kinematics(m, d, target, seed, q_out);
      if (r.status != IkStatus::Converged) continue;
      ++c.converged;
      int nearest = -1;
      double distance = std::numeric_limits<double>::infinity();  // max over joints, modulo whole turns
      for (int i = 0; i < sol.count; ++i) {
        double di = 0.0;
        for (int j = 0; j < 6; ++j)
          di = std::max(di, std::abs(std::remainder(q_out[j] - sol.q[static_cast<std::size_t>(i)][j], 2.0 * kPi)));
        if (di < distance) {
          distance = di;
          nearest = i;
        }
      }
      if (nearest < 0) {
        ++c.missing;
        ADD_FAILURE() << m.name() << ": numeric solution " << q_out.transpose() << " but no OPW solution";
        continue;
      }
      forward_kinematics(m, d, JointVector(sol.q[static_cast<std::size_t>(nearest)]));
      chain_jacobian(m.chain(), d.segment_frames.data(), d.tool_pose_world.translation(), d.jacobian);
      const double sigma_min =
          Eigen::JacobiSVD<Eigen::Matrix<double, 6, 6>>(Eigen::Matrix<double, 6, 6>(d.jacobian)).singularValues()[5];
      const double residual = std::hypot(r.position_error_m, r.orientation_error_rad);
      // 4x the first-order bound (curvature), plus rounding of the OPW solution itself.
      const double bound = 1e-9 + 4.0 * residual / sigma_min;
      if (bound > 1e-3) continue;  // too close to a singularity to tell neighbouring solutions apart
      ++c.compared;
      c.worst_ratio = std::max(c.worst_ratio, distance / bound);
      if (distance > bound) {
        ++c.missing;
        ADD_FAILURE() << m.name() << ": numeric solution " << q_out.transpose() << " (residual " << residual
                      << ") is not an OPW solution: the nearest, "
                      << sol.q[static_cast<std::size_t>(nearest)].transpose() << ", is " << distance
                      << " rad away, more than " << bound << " (sigma_min " << sigma_min << ")";
      }
    }
  }
  return c;
}

TEST(OpwRoundTrip, NumericSolutionsAreAmongTheOpwSolutions) {
  // 30 poses x 10 seeds per robot, a tenth of the poses under the sanitizers (the numeric IK dominates).
  const int poses = kRoundTrips / 3300;
  constexpr int kSeeds = 10;
  constexpr int kSyntheticRobots = 50;
  NumericComparison total;
  const auto check = [&](const RobotModel& m, std::uint64_t seed, const std::string& what) {
    const NumericComparison c = compare_with_numeric(m, seed, poses, kSeeds);
    // Every robot is tested at least once; on average more than one random seed a pose converges (below).
    EXPECT_GT(c.converged, 0) << what << ": the numeric IK never converged, nothing was tested";
    EXPECT_GT(c.compared, c.converged * 9 / 10) << what << ": too many poses near a singularity";
    total.converged += c.converged;
    total.compared += c.compared;
    total.missing += c.missing;
    total.worst_ratio = std::max(total.worst_ratio, c.worst_ratio);
  };
  int shipped = 0;
  for (const std::string& file : shipped_robot_files()) {
    const RobotModel m = RobotModel::from_description_file(file);
    if (m.ik_kind() != IkKind::Opw) continue;
    ++shipped;
    check(m, seed_of(file), file);
  }
  for (int i = 0; i < kSyntheticRobots; ++i) {
    const RobotModel m = synthetic_opw_robot(i);
    ASSERT_EQ(m.ik_kind(), IkKind::Opw) << "synthetic robot " << i;
    check(m, 2000 + static_cast<std::uint64_t>(i), "synthetic robot " + std::to_string(i));
  }
  std::printf(
      "  %d robots (%d shipped): %d numeric solutions, %d compared, %d missing, worst distance %.2g of the bound\n",
      shipped + kSyntheticRobots, shipped, total.converged, total.compared, total.missing, total.worst_ratio);
  EXPECT_EQ(total.missing, 0);
  EXPECT_GT(total.converged, (shipped + kSyntheticRobots) * poses) << "the numeric IK converged too rarely";
}

// ---- special poses

namespace {

/// opw_nearest() against opw_inverse()'s first solution on one pose: the same status class (error or
/// not, and the same error), the same free joints 1 and 2, and the same solution bit for bit. Returns
/// whether the pose had a solution.
bool nearest_matches_inverse(const RobotModel& m, const Eigen::Isometry3d& target, const OpwJoints& seed,
                             const OpwJoints& lower, const OpwJoints& upper) {
  OpwSolutions all;
  OpwSolutions nearest;
  const OpwStatus a = opw_inverse(m.opw_kinematics(), target, seed, lower, upper, all);
  const OpwStatus b = opw_nearest(m.opw_kinematics(), target, seed, lower, upper, nearest);
  EXPECT_EQ(is_error(a), is_error(b)) << to_string(a) << " / " << to_string(b);
  if (is_error(a)) {
    EXPECT_EQ(a, b);
    EXPECT_EQ(nearest.count, 0);
    return false;
  }
  EXPECT_EQ(nearest.count, 1);
  EXPECT_EQ(all.free_joints & 3, nearest.free_joints & 3);
  for (int j = 0; j < 6; ++j) EXPECT_EQ(all.q[0][j], nearest.q[0][j]) << "joint " << j << ", seed " << seed.transpose();
  return true;
}

/// Robot joint values of OPW angles t (the inverse of t_j = sign_j q_j - offset_j).
JointVector robot_joints(const OpwParameters& p, const double* t) {
  JointVector q(6);
  for (int j = 0; j < 6; ++j)
    q[j] = p.sign_corrections[static_cast<std::size_t>(j)] * (t[j] + p.offsets_rad[static_cast<std::size_t>(j)]);
  return q;
}

/// A joint vector whose wrist centre lies on the |b| cylinder around joint 1 (the front and back arms then
/// coincide): t2 solves a1 + c2 sin t2 + c3 sin(t2 + t3) + a2 cos(t2 + t3) = 0 by bisection, from a t3
/// where it changes sign. False when none was found for this draw.
bool cylinder_joints(const OpwParameters& p, std::mt19937_64& rng, JointVector& q) {
  std::uniform_real_distribution<double> u(-kPi, kPi);
  const double t3 = u(rng);
  const auto x = [&](double t2) {
    return p.a1 + p.c2 * std::sin(t2) + p.c3 * std::sin(t2 + t3) + p.a2 * std::cos(t2 + t3);
  };
  double lo = u(rng);
  double hi = lo + 0.5;
  for (int k = 0; k < 12 && x(lo) * x(hi) > 0.0; ++k) hi += 0.5;
  if (x(lo) * x(hi) > 0.0) return false;
  for (int k = 0; k < 200; ++k) {
    const double mid = 0.5 * (lo + hi);
    (x(lo) * x(mid) <= 0.0 ? hi : lo) = mid;
  }
  const double t[6] = {u(rng), 0.5 * (lo + hi), t3, u(rng), u(rng), u(rng)};
  q = robot_joints(p, t);
  return true;
}

}  // namespace

// The planner's via points take opw_nearest(): it must be opw_inverse()'s first solution exactly, on
// poses from random joint vectors with seeds near and far and at the pose's own joints, at the wrist
// singularity (t5 = 0) and near it, with the wrist centre on the |b| cylinder around joint 1 (front and back
// arms coincide; seeds at the pose and 1e-9 from it), and with limits narrowed so that some arms, or
// every one, fall outside them.
TEST(OpwNearest, IsTheFirstSolutionOfOpwInverseBitForBit) {
  std::vector<RobotModel> robots;
  for (const std::string& file : shipped_robot_files()) {
    RobotModel m = RobotModel::from_description_file(file);
    if (m.ik_kind() == IkKind::Opw) robots.push_back(std::move(m));
  }
  const std::size_t shipped = robots.size();
  for (int index = 0; index < 10; ++index) robots.push_back(synthetic_opw_robot(index));
  ASSERT_GE(shipped, 1u);
  int solved = 0;
  int unsolved = 0;
  int cylinder = 0;
  int wrist_singular = 0;
  for (std::size_t r = 0; r < robots.size(); ++r) {
    const RobotModel& m = robots[r];
    const OpwParameters& p = m.opw_kinematics().parameters;
    RobotData d(m);
    std::mt19937_64 rng(77 + r);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    for (int k = 0; k < 3000; ++k) {
      JointVector q = random_q(m, rng);
      const int kind = k % 10;
      if (kind == 1) q[4] = p.sign_corrections[4] * p.offsets_rad[4];  // t5 = 0: the wrist singularity
      if (kind == 2) q[4] = p.sign_corrections[4] * (p.offsets_rad[4] + 1e-7 * u(rng));  // near it
      const bool on_cylinder = (kind == 3 || kind == 4) && p.b != 0.0 && cylinder_joints(p, rng, q);
      forward_kinematics(m, d, q);
      const Eigen::Isometry3d target = d.tool_pose();
      JointVector seed = random_q(m, rng);
      if (k % 3 == 0) seed = q + 0.3 * JointVector::NullaryExpr(6, [&] { return u(rng); });
      if (k % 7 == 0 || kind == 3) seed = q;  // the nearest solution at distance 0 (rounding aside)
      if (kind == 4) {                        // joints 1 to 3 a rounding's width from the pose's
        seed = q;
        for (int j = 0; j < 3; ++j) seed[j] += 1e-9 * u(rng);
      }
      OpwJoints lower = lower6(m);
      OpwJoints upper = upper6(m);
      if (k % 4 == 3 && !on_cylinder) {  // narrowed around q, or away from it: arms outside the limits
        for (int j = 0; j < 6; ++j) {
          const double centre = k % 8 == 3 ? q[j] : q[j] + 2.0;
          lower[j] = std::max(lower[j], centre - 0.5 - std::abs(u(rng)));
          upper[j] = std::min(upper[j], centre + 0.5 + std::abs(u(rng)));
          if (lower[j] > upper[j]) std::swap(lower[j], upper[j]);
        }
      }
      const bool had = nearest_matches_inverse(m, target, OpwJoints(seed), lower, upper);
      (had ? solved : unsolved) += 1;
      cylinder += on_cylinder ? 1 : 0;
      if (::testing::Test::HasFailure()) return;
    }
  }
  // At t5 = 0 with the seed at the pose (joint 5's value within its limits), the nearest solution is the
  // singular one: status Singular with joint 4 free.
  for (std::size_t r = 0; r < shipped; ++r) {
    const RobotModel& m = robots[r];
    const OpwParameters& p = m.opw_kinematics().parameters;
    RobotData d(m);
    std::mt19937_64 rng(5 + r);
    JointVector q = random_q(m, rng);
    q[4] = p.sign_corrections[4] * p.offsets_rad[4];
    if (!(q[4] >= m.lower()[4] && q[4] <= m.upper()[4])) continue;
    forward_kinematics(m, d, q);
    OpwSolutions nearest;
    if (opw_nearest(m.opw_kinematics(), d.tool_pose(), OpwJoints(q), lower6(m), upper6(m), nearest) ==
        OpwStatus::Singular)
      wrist_singular += (nearest.free_joints & 8) != 0 ? 1 : 0;
    nearest_matches_inverse(m, d.tool_pose(), OpwJoints(q), lower6(m), upper6(m));
  }
  EXPECT_GT(solved, 10000);
  EXPECT_GT(unsolved, 1000) << "the narrowed limits should leave some poses without a solution";
  EXPECT_GT(cylinder, 2000) << "the synthetic arms (b != 0) should give poses on the |b| cylinder";
  EXPECT_GE(wrist_singular, 1) << "a nearest solution at t5 = 0 has a free joint 4";
  // Poses out of reach and invalid input give the same errors.
  const RobotModel& first = robots[0];
  Eigen::Isometry3d far = Eigen::Isometry3d::Identity();
  far.translation() = Eigen::Vector3d(5.0, 0.0, 0.0);
  nearest_matches_inverse(first, far, OpwJoints::Zero(), lower6(first), upper6(first));
  Eigen::Isometry3d bad = far;
  bad.translation().x() = std::numeric_limits<double>::quiet_NaN();
  nearest_matches_inverse(first, bad, OpwJoints::Zero(), lower6(first), upper6(first));
}

TEST(OpwSpecialPoses, WristSingularityKeepsTheSeedsJoint4) {
  const RobotModel m = RobotModel::from_description_file(kr6_description());
  RobotData d(m);
  JointVector q(6);
  q << 0.3, -1.2, 1.4, 0.7, 0.0, -0.4;  // joint 5 at 0: axes 4 and 6 aligned
  forward_kinematics(m, d, q);
  const Eigen::Isometry3d target = d.tool_pose();
  JointVector seed(6);
  seed << 0.2, -1.0, 1.2, -0.5, 0.3, 0.1;
  OpwSolutions sol;
  EXPECT_EQ(opw_inverse(m.opw_kinematics(), target, OpwJoints(seed), lower6(m), upper6(m), sol), OpwStatus::Singular);
  EXPECT_EQ(sol.free_joints, 1 << 3);
  // The other arm configurations (elbow, shoulder) reach the pose with a regular wrist: 1 + 3 x 2.
  ASSERT_EQ(sol.count, 7);
  int singular = 0;
  for (int i = 0; i < sol.count; ++i) {
    const OpwJoints& s = sol.q[static_cast<std::size_t>(i)];
    if (std::abs(std::sin(s[4])) < 1e-9) {
      ++singular;
      EXPECT_NEAR(s[3], seed[3], 1e-12) << "joint 4 not at the seed's value";
    }
    forward_kinematics(m, d, JointVector(s));
    EXPECT_LT((d.tool_pose().translation() - target.translation()).norm(), kTolerance);
    EXPECT_LT(angle_between(d.tool_pose().linear(), target.linear()), kTolerance);
  }
  EXPECT_EQ(singular, 1) << "one wrist solution for the singular arm configuration";
  EXPECT_NEAR(sol.q[0][4], 0.0, 1e-9) << "the seed is nearest to the singular configuration";
  // solve_ik reaches it exactly and keeps joint 4 too.
  JointVector q_out(6);
  const IkResult r = solve_ik(m, d, target, seed, q_out);
  EXPECT_EQ(r.status, IkStatus::Converged);
  EXPECT_NEAR(q_out[3], seed[3], 1e-12);
  // A seed a little past joint 4's limit (a measured state within the tracking tolerance) is taken at the
  // limit, as the numeric IK takes it; it was ErrorOutsideLimits for this reachable pose (blind test).
  JointVector past = seed;
  past[3] = m.upper()[3] + 0.1;
  const IkResult clamped = solve_ik(m, d, target, past, q_out);
  EXPECT_EQ(clamped.status, IkStatus::Converged);
  EXPECT_NEAR(q_out[3], m.upper()[3], 1e-12);
  forward_kinematics(m, d, q_out);
  EXPECT_LT((d.tool_pose().translation() - target.translation()).norm(), kTolerance);
}

TEST(OpwSpecialPoses, ShoulderSingularityKeepsTheSeedsJoint1) {
  const RobotModel m = RobotModel::from_description_file(kr6_description());
  ASSERT_EQ(m.opw_kinematics().parameters.b, 0.0);
  RobotData d(m);
  // Bisect joint 2 until the wrist centre (origin of link_5) is on the joint 1 axis.
  JointVector q(6);
  q << 0.0, 0.0, 0.4, 0.5, 0.8, 0.2;
  const auto centre_x = [&](double q2) {
    JointVector t = q;
    t[1] = q2;
    forward_kinematics(m, d, t);
    return d.joint_frame(4).translation().x();
  };
  double lo = -kPi, hi = 0.0;
  ASSERT_LT(centre_x(lo) * centre_x(hi), 0.0);
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    (centre_x(mid) * centre_x(lo) > 0.0 ? lo : hi) = mid;
  }
  q[1] = lo;
  forward_kinematics(m, d, q);
  ASSERT_LT(d.joint_frame(4).translation().head<2>().norm(), 1e-14);
  const Eigen::Isometry3d target = d.tool_pose();
  JointVector seed = q;
  seed[0] = 0.6;
  OpwSolutions sol;
  EXPECT_EQ(opw_inverse(m.opw_kinematics(), target, OpwJoints(seed), lower6(m), upper6(m), sol), OpwStatus::Singular);
  EXPECT_TRUE(sol.free_joints & 1);
  ASSERT_GE(sol.count, 1);
  EXPECT_NEAR(sol.q[0][0], 0.6, 1e-12) << "the nearest solution keeps the seed's joint 1";
  for (int i = 0; i < sol.count; ++i) {
    forward_kinematics(m, d, JointVector(sol.q[static_cast<std::size_t>(i)]));
    EXPECT_LT((d.tool_pose().translation() - target.translation()).norm(), kTolerance);
    EXPECT_LT(angle_between(d.tool_pose().linear(), target.linear()), kTolerance);
  }
}

/// The wrist centre in the OPW base frame and its x in the arm plane (rotated by -t1), by OPW FK.
Eigen::Vector3d opw_wrist_centre(const OpwParameters& p, const OpwJoints& q) {
  const Eigen::Isometry3d f = opw_flange_pose(p, q);
  return f.translation() - p.c4 * f.linear().col(2);
}
double arm_plane_x(const OpwParameters& p, const OpwJoints& q) {
  const Eigen::Vector3d c = opw_wrist_centre(p, q);
  const double t1 = p.sign_corrections[0] * q[0] - p.offsets_rad[0];
  return c.x() * std::cos(t1) + c.y() * std::sin(t1);
}

/// No two solutions the same configuration (closer than `tol` modulo whole turns).
bool no_near_duplicates(const OpwSolutions& sol, double tol) {
  for (int i = 0; i < sol.count; ++i)
    for (int k = 0; k < i; ++k)
      if (same_modulo_turns(JointVector(sol.q[static_cast<std::size_t>(i)]), sol.q[static_cast<std::size_t>(k)], tol))
        return false;
  return true;
}

TEST(OpwSpecialPoses, WristCentreOnTheBCylinderWithBNonZero) {
  // With b != 0 the wrist centre keeps |b| from the joint 1 axis; on that cylinder (arm-plane x = 0) the
  // front and back shoulder solutions coincide and the Jacobian is singular, but no joint is free.
  for (int robot = 0; robot < 5; ++robot) {
    const RobotModel m = synthetic_opw_robot(robot);
    const OpwParameters& p = m.opw_kinematics().parameters;
    ASSERT_GT(std::abs(p.b), 0.04);
    RobotData d(m);
    std::mt19937_64 rng(50 + static_cast<std::uint64_t>(robot));
    OpwJoints q = OpwJoints(random_q(m, rng));
    // Bracket a root of x(q2) within the limits, then bisect.
    const auto x_of = [&](double q2) {
      OpwJoints t = q;
      t[1] = q2;
      return arm_plane_x(p, t);
    };
    double lo = m.lower()[1], hi = lo;
    for (int i = 1; i <= 64 && x_of(lo) * x_of(hi) > 0.0; ++i) {
      lo = hi;
      hi = m.lower()[1] + (m.upper()[1] - m.lower()[1]) * i / 64.0;
    }
    ASSERT_LE(x_of(lo) * x_of(hi), 0.0) << "robot " << robot;
    for (int i = 0; i < 200; ++i) {
      const double mid = 0.5 * (lo + hi);
      (x_of(mid) * x_of(lo) > 0.0 ? lo : hi) = mid;
    }
    q[1] = lo;
    ASSERT_LT(std::abs(opw_wrist_centre(p, q).head<2>().norm() - std::abs(p.b)), 1e-14);
    forward_kinematics(m, d, JointVector(q));
    const Eigen::Isometry3d target = d.tool_pose();
    const OpwJoints inf = OpwJoints::Constant(std::numeric_limits<double>::infinity());
    OpwSolutions sol;
    EXPECT_EQ(opw_inverse(m.opw_kinematics(), target, q, -inf, inf, sol), OpwStatus::Ok) << "robot " << robot;
    EXPECT_EQ(sol.free_joints, 0);
    EXPECT_EQ(sol.count, 4) << "robot " << robot << ": front and back coincide (2 elbows x 2 wrists)";
    EXPECT_TRUE(no_near_duplicates(sol, 1e-6)) << "robot " << robot;
    bool found = false;
    for (int i = 0; i < sol.count; ++i) {
      const OpwJoints& s = sol.q[static_cast<std::size_t>(i)];
      forward_kinematics(m, d, JointVector(s));
      EXPECT_LT((d.tool_pose().translation() - target.translation()).norm(), kTolerance) << "robot " << robot;
      EXPECT_LT(angle_between(d.tool_pose().linear(), target.linear()), kTolerance) << "robot " << robot;
      found = found || same_modulo_turns(JointVector(q), s, 1e-9);
    }
    EXPECT_TRUE(found) << "robot " << robot << ": q = " << q.transpose() << " not among the solutions";
    // 1 urad of joint 2 away (rho ~ 1e-6 m) the regular branch has 8 distinct solutions, q among them.
    q[1] += 1e-6;
    forward_kinematics(m, d, JointVector(q));
    const Eigen::Isometry3d near = d.tool_pose();
    EXPECT_EQ(opw_inverse(m.opw_kinematics(), near, q, -inf, inf, sol), OpwStatus::Ok) << "robot " << robot;
    EXPECT_EQ(sol.count, 8) << "robot " << robot;
    found = false;
    for (int i = 0; i < sol.count; ++i) {
      const OpwJoints& s = sol.q[static_cast<std::size_t>(i)];
      forward_kinematics(m, d, JointVector(s));
      EXPECT_LT((d.tool_pose().translation() - near.translation()).norm(), kTolerance) << "robot " << robot;
      EXPECT_LT(angle_between(d.tool_pose().linear(), near.linear()), kTolerance) << "robot " << robot;
      found = found || same_modulo_turns(JointVector(q), s, 1e-7);
    }
    EXPECT_TRUE(found) << "robot " << robot << ": q = " << q.transpose() << " not among the solutions";
  }
}

TEST(OpwSpecialPoses, StretchedElbowIsOneSolutionNotTwoNearbyOnes) {
  for (int robot = 0; robot < 5; ++robot) {
    const RobotModel m = synthetic_opw_robot(robot);
    const OpwParameters& p = m.opw_kinematics().parameters;
    RobotData d(m);
    std::mt19937_64 rng(70 + static_cast<std::uint64_t>(robot));
    OpwJoints q = OpwJoints(random_q(m, rng));
    q[2] = p.sign_corrections[2] * (-std::atan2(p.a2, p.c3) + p.offsets_rad[2]);  // t3 + psi = 0: stretched
    forward_kinematics(m, d, JointVector(q));
    const Eigen::Isometry3d target = d.tool_pose();
    const OpwJoints inf = OpwJoints::Constant(std::numeric_limits<double>::infinity());
    OpwSolutions sol;
    EXPECT_FALSE(is_error(opw_inverse(m.opw_kinematics(), target, q, -inf, inf, sol))) << "robot " << robot;
    EXPECT_TRUE(no_near_duplicates(sol, 1e-6)) << "robot " << robot << ": a solution listed twice";
    bool found = false;
    for (int i = 0; i < sol.count; ++i) {
      const OpwJoints& s = sol.q[static_cast<std::size_t>(i)];
      forward_kinematics(m, d, JointVector(s));
      EXPECT_LT((d.tool_pose().translation() - target.translation()).norm(), kTolerance) << "robot " << robot;
      EXPECT_LT(angle_between(d.tool_pose().linear(), target.linear()), kTolerance) << "robot " << robot;
      found = found || same_modulo_turns(JointVector(q), s, 1e-9);
    }
    EXPECT_TRUE(found) << "robot " << robot << ": q = " << q.transpose() << " not among the solutions";
  }
}

TEST(OpwSpecialPoses, WristCentreOnTheJoint2AxisKeepsTheSeedsJoint2) {
  // Only where |(a2, c3)| = c2: the forearm folded back onto the upper arm puts the wrist centre on the
  // joint 2 axis, and joint 2 turns the whole arm about it.
  for (int robot = 0; robot < 5; ++robot) {
    std::mt19937_64 gen(1000 + static_cast<std::uint64_t>(robot));
    OpwParameters drawn;
    Eigen::Isometry3d base, tool;
    const RobotModel m = synthetic_opw_robot(gen, drawn, base, tool, [](OpwParameters& a) {
      a.c3 = std::copysign(std::sqrt(a.c2 * a.c2 - a.a2 * a.a2), a.c3);
    });
    ASSERT_EQ(m.ik_kind(), IkKind::Opw);
    const OpwParameters& p = m.opw_kinematics().parameters;
    RobotData d(m);
    std::mt19937_64 rng(60 + static_cast<std::uint64_t>(robot));
    OpwJoints q = OpwJoints(random_q(m, rng));
    const double t3_folded = kPi - std::atan2(p.a2, p.c3);  // t3 + psi = pi
    q[2] = p.sign_corrections[2] * (t3_folded + p.offsets_rad[2]);
    const Eigen::Vector3d c = opw_wrist_centre(p, q);
    const double t1 = p.sign_corrections[0] * q[0] - p.offsets_rad[0];
    const Eigen::Vector3d joint2(p.a1 * std::cos(t1) - p.b * std::sin(t1), p.a1 * std::sin(t1) + p.b * std::cos(t1),
                                 p.c1);
    ASSERT_LT((c - joint2).norm(), 1e-14) << "robot " << robot;
    forward_kinematics(m, d, JointVector(q));
    const Eigen::Isometry3d target = d.tool_pose();
    OpwJoints seed = q;
    seed[1] = q[1] + 0.7;
    const OpwJoints inf = OpwJoints::Constant(std::numeric_limits<double>::infinity());
    OpwSolutions sol;
    EXPECT_EQ(opw_inverse(m.opw_kinematics(), target, seed, -inf, inf, sol), OpwStatus::Singular) << "robot " << robot;
    EXPECT_TRUE(sol.free_joints & 2) << "robot " << robot;
    ASSERT_GE(sol.count, 1);
    int keeps_seed = 0;
    for (int i = 0; i < sol.count; ++i) {
      const OpwJoints& s = sol.q[static_cast<std::size_t>(i)];
      if (std::abs(s[1] - seed[1]) < 1e-12) ++keeps_seed;
      forward_kinematics(m, d, JointVector(s));
      EXPECT_LT((d.tool_pose().translation() - target.translation()).norm(), kTolerance) << "robot " << robot;
      EXPECT_LT(angle_between(d.tool_pose().linear(), target.linear()), kTolerance) << "robot " << robot;
    }
    // Folded: one arm solution on the front side (the elbow bend is pi), two wrists.
    EXPECT_EQ(keeps_seed, 2) << "robot " << robot;
    EXPECT_NEAR(sol.q[0][1], seed[1], 1e-12) << "the nearest solution keeps the seed's joint 2";
  }
}

TEST(OpwSpecialPoses, UnreachableAndOutsideTheLimits) {
  const RobotModel m = RobotModel::from_description_file(kr6_description());
  RobotData d(m);
  OpwSolutions sol;
  Eigen::Isometry3d far = Eigen::Isometry3d::Identity();
  far.translation() = Eigen::Vector3d(3.0, 0.0, 0.4);
  EXPECT_EQ(opw_inverse(m.opw_kinematics(), far, OpwJoints::Zero(), lower6(m), upper6(m), sol),
            OpwStatus::ErrorUnreachable);
  EXPECT_EQ(sol.count, 0);
  JointVector q_out = JointVector::Constant(6, 7.0);
  EXPECT_EQ(solve_ik(m, d, far, JointVector::Zero(6), q_out).status, IkStatus::ErrorUnreachable);
  EXPECT_EQ(q_out, JointVector::Constant(6, 7.0)) << "q_out must stay untouched";

  // The same robot with +-0.1 rad on every joint cannot reach a pose of q = (1, -1, 1, 1, 1, 1).
  const RobotModel narrow("narrow", m.chain(), m.base_link(), m.tip_link(), m.joint_names(), m.segment_link_names(),
                          JointVector::Constant(6, -0.1), JointVector::Constant(6, 0.1), m.v_max(), {},
                          Eigen::Isometry3d::Identity());
  ASSERT_EQ(narrow.ik_kind(), IkKind::Opw);
  JointVector q(6);
  q << 1, -1, 1, 1, 1, 1;
  forward_kinematics(m, d, q);
  EXPECT_EQ(opw_inverse(narrow.opw_kinematics(), d.tool_pose(), OpwJoints::Zero(), lower6(narrow), upper6(narrow), sol),
            OpwStatus::ErrorJointLimits);
  EXPECT_EQ(sol.count, 0);
  RobotData dn(narrow);
  EXPECT_EQ(solve_ik(narrow, dn, d.tool_pose(), JointVector::Zero(6), q_out).status, IkStatus::ErrorOutsideLimits);

  // Bad input.
  Eigen::Isometry3d bad = Eigen::Isometry3d::Identity();
  bad.linear()(0, 0) = 2.0;
  EXPECT_EQ(opw_inverse(m.opw_kinematics(), bad, OpwJoints::Zero(), lower6(m), upper6(m), sol),
            OpwStatus::ErrorInvalidInput);
  EXPECT_EQ(opw_inverse(m.opw_kinematics(), far, OpwJoints::Constant(std::nan("")), lower6(m), upper6(m), sol),
            OpwStatus::ErrorInvalidInput);
  EXPECT_EQ(solve_ik(m, d, far, JointVector::Zero(5), q_out).status, IkStatus::ErrorInvalidInput);
}

TEST(OpwSpecialPoses, AnglesAreUnwrappedTowardsTheSeedWithinTheLimits) {
  const RobotModel m = RobotModel::from_description_file(kr6_description());  // A6: +-350 deg
  RobotData d(m);
  JointVector q(6);
  q << 0.2, -1.1, 1.3, 0.4, 0.9, -0.5;
  forward_kinematics(m, d, q);
  JointVector seed = q;
  seed[5] = 5.0;  // -0.5 + 2 pi = 5.78 is within the limit of 6.11 and nearer
  OpwSolutions sol;
  // The solution of q's own configuration (joints 1 to 5 as in q).
  const auto own = [&]() -> const OpwJoints* {
    for (int i = 0; i < sol.count; ++i)
      if ((sol.q[static_cast<std::size_t>(i)].head<5>() - OpwJoints(q).head<5>()).cwiseAbs().maxCoeff() < 1e-9)
        return &sol.q[static_cast<std::size_t>(i)];
    return nullptr;
  };
  ASSERT_EQ(opw_inverse(m.opw_kinematics(), d.tool_pose(), OpwJoints(seed), lower6(m), upper6(m), sol), OpwStatus::Ok);
  ASSERT_NE(own(), nullptr);
  EXPECT_NEAR((*own())[5], -0.5 + 2.0 * kPi, 1e-9);
  seed[5] = 5.9;  // 2.0 + 2 pi would be beyond 6.11: the solution stays at 2.0
  q[5] = 2.0;
  forward_kinematics(m, d, q);
  ASSERT_EQ(opw_inverse(m.opw_kinematics(), d.tool_pose(), OpwJoints(seed), lower6(m), upper6(m), sol), OpwStatus::Ok);
  ASSERT_NE(own(), nullptr);
  EXPECT_NEAR((*own())[5], 2.0, 1e-9);
  // A continuous joint (infinite limits) is unwrapped to within pi of the seed.
  JointVector lo = m.lower(), hi = m.upper();
  lo[5] = -std::numeric_limits<double>::infinity();
  hi[5] = std::numeric_limits<double>::infinity();
  seed[5] = 100.0;
  ASSERT_EQ(opw_inverse(m.opw_kinematics(), d.tool_pose(), OpwJoints(seed), OpwJoints(lo), OpwJoints(hi), sol),
            OpwStatus::Ok);
  ASSERT_NE(own(), nullptr);
  EXPECT_LE(std::abs((*own())[5] - 100.0), kPi);
  EXPECT_NEAR(std::remainder((*own())[5] - 2.0, 2.0 * kPi), 0.0, 1e-9);
}

// ---- the dispatch

TEST(SolveIk, OpwRobotsGetTheNearestClosedFormSolution) {
  const RobotModel m = RobotModel::from_description_file(kr6_description(), xyz_rpy(0.9, 0.1, 0.2, 0, 0, kPi));
  RobotData d(m);
  std::mt19937_64 rng(9);
  for (int k = 0; k < 200; ++k) {
    const JointVector q = random_q(m, rng);
    forward_kinematics(m, d, q);
    const Eigen::Isometry3d target = d.tool_pose();
    JointVector seed = q + JointVector::Constant(6, 0.05);
    JointVector q_out(6);
    const IkResult r = solve_ik(m, d, target, seed, q_out);
    ASSERT_EQ(r.status, IkStatus::Converged);
    EXPECT_EQ(r.iterations, 0);
    EXPECT_LT(r.position_error_m, kTolerance);
    EXPECT_LT(r.orientation_error_rad, kTolerance);
    OpwSolutions sol;
    // solve_ik takes a seed past a limit (q + 0.05 may be) at the limit.
    const OpwJoints seed_within = OpwJoints(seed).cwiseMax(lower6(m)).cwiseMin(upper6(m));
    opw_inverse(m.opw_kinematics(), m.base_pose().inverse() * target, seed_within, lower6(m), upper6(m), sol);
    EXPECT_EQ((q_out - JointVector(sol.q[0])).cwiseAbs().maxCoeff(), 0.0) << "not the nearest solution";

    // Hold the seed's orientation: the position of the target, the orientation of FK(seed).
    IkOptions hold;
    hold.mode = IkMode::PositionHoldSeedOrientation;
    forward_kinematics(m, d, seed);
    const Eigen::Matrix3d seed_rotation = d.tool_pose().linear();
    const IkResult h = solve_ik(m, d, target, seed, q_out, hold);
    if (h.status == IkStatus::Converged) {
      forward_kinematics(m, d, q_out);
      EXPECT_LT((d.tool_pose().translation() - target.translation()).norm(), kTolerance);
      EXPECT_LT(angle_between(d.tool_pose().linear(), seed_rotation), kTolerance);
    } else {
      EXPECT_TRUE(h.status == IkStatus::ErrorUnreachable || h.status == IkStatus::ErrorOutsideLimits);
    }
  }
}

TEST(SolveIk, PositionOnlyAndNumericRobotsUseTheNumericIk) {
  for (const std::string& file : {kr6_description(), test_data_dir() + "/arm7.toml"}) {
    const RobotModel m = RobotModel::from_description_file(file);
    RobotData d1(m), d2(m);
    std::mt19937_64 rng(4);
    for (int k = 0; k < 50; ++k) {
      const JointVector q = random_q(m, rng);
      forward_kinematics(m, d1, q);
      const Eigen::Isometry3d target = d1.tool_pose();
      const JointVector seed = (q + JointVector::Constant(m.dof(), 0.1)).cwiseMin(m.upper());
      for (IkMode mode : {IkMode::Pose, IkMode::PositionOnly}) {
        if (m.ik_kind() == IkKind::Opw && mode == IkMode::Pose) continue;
        IkOptions options;
        options.mode = mode;
        JointVector a(m.dof()), b(m.dof());
        const IkResult ra = solve_ik(m, d1, target, seed, a, options);
        const IkResult rb = inverse_kinematics(m, d2, target, seed, b, options);
        EXPECT_EQ(ra.status, rb.status);
        EXPECT_EQ(ra.iterations, rb.iterations);
        EXPECT_EQ(a, b);
      }
    }
  }
}

// ---- no allocation

template <class F>
long allocations_in(F&& body) {
  const long before = g_allocations.load();
  Eigen::internal::set_is_malloc_allowed(false);
  body();
  Eigen::internal::set_is_malloc_allowed(true);
  return g_allocations.load() - before;
}

TEST(OpwAllocation, InverseAndDispatchAllocateNothing) {
  const RobotModel m = RobotModel::from_description_file(kr6_description());
  RobotData d(m);
  std::mt19937_64 rng(2);
  std::vector<Eigen::Isometry3d> targets;
  std::vector<JointVector> seeds;
  for (int k = 0; k < 30; ++k) {
    forward_kinematics(m, d, random_q(m, rng));
    targets.push_back(d.tool_pose());
    seeds.push_back(random_q(m, rng));
  }
  Eigen::Isometry3d far = Eigen::Isometry3d::Identity();
  far.translation() = Eigen::Vector3d(3, 0, 0);
  targets.push_back(far);
  seeds.push_back(JointVector::Zero(6));
  OpwSolutions sol;
  JointVector q_out(6);
  int solved = 0;
  const long count = allocations_in([&] {
    for (std::size_t k = 0; k < targets.size(); ++k) {
      if (!is_error(opw_inverse(m.opw_kinematics(), targets[k], OpwJoints(seeds[k]), lower6(m), upper6(m), sol)))
        solved += sol.count;
      for (IkMode mode : {IkMode::Pose, IkMode::PositionHoldSeedOrientation, IkMode::PositionOnly}) {
        IkOptions options;
        options.mode = mode;
        if (solve_ik(m, d, targets[k], seeds[k], q_out, options).status == IkStatus::Converged) ++solved;
      }
    }
  });
  EXPECT_EQ(count, 0);
  EXPECT_GT(solved, 60);
}

// ---- the [ik.opw] table

class OpwTable : public ::testing::Test {
 protected:
  // The description files of a test, removed after it (every run left a directory in the temp dir).
  const std::string dir = testing::TempDir() + "ssvplan_opw_table_" + std::to_string(::getpid());
  void TearDown() override {
    std::error_code ignored;
    std::filesystem::remove_all(dir, ignored);
  }
  std::string write(const std::string& name, const std::string& opw) {
    std::filesystem::create_directories(dir);
    const std::string path = dir + "/" + name;
    std::ofstream(path) << "[robot]\nurdf = \"" << data_dir() << "/robots/kr6r700sixx.urdf\"\n"
                        << "base_link = \"base_link\"\ntip_link = \"tool0\"\n\n"
                        << "[[capsules]]\nname = \"arm\"\nlink = \"link_2\"\np0 = [0, 0, 0]\np1 = [0.3, 0, 0]\n"
                        << "radius = 0.05\n\n[ik.opw]\n"
                        << opw;
    return path;
  }
  static std::string table(const std::string& a1 = "0.025",
                           const std::string& offsets = "[0, -1.5707963267948966, 0, 0, 0, 0]",
                           const std::string& signs = "[-1, 1, 1, -1, 1, -1]") {
    return "a1_m = " + a1 + "\na2_m = -0.035\nb_m = 0.0\nc1_m = 0.400\nc2_m = 0.315\nc3_m = 0.365\nc4_m = 0.080\n" +
           "offsets_rad = " + offsets + "\nsign_corrections = " + signs + "\n";
  }
  static std::string error_of(const std::string& path) {
    try {
      RobotModel::from_description_file(path);
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
    return "(no error)";
  }
};

TEST_F(OpwTable, TheReferenceTableIsAccepted) {
  const RobotModel m = RobotModel::from_description_file(write("good.toml", table()));
  EXPECT_EQ(m.ik_kind(), IkKind::Opw);
  EXPECT_EQ(m.opw_kinematics().parameters.a1, 0.025);
  EXPECT_TRUE(m.opw_kinematics().opw_base_pose.isApprox(Eigen::Isometry3d::Identity(), 0.0));
}

TEST_F(OpwTable, AMismatchIsRefusedNamingFileAndField) {
  const auto expect_names = [&](const std::string& name, const std::string& text, const std::string& fragment) {
    const std::string message = error_of(write(name, text));
    EXPECT_NE(message.find(name), std::string::npos) << message;
    EXPECT_NE(message.find(fragment), std::string::npos) << message << "\n  lacks: " << fragment;
  };
  expect_names("a1.toml", table("0.030"), "ik.opw.a1_m: 0.03 does not match the chain");
  expect_names("offset.toml", table("0.025", "[0, 1.5707963267948966, 0, 0, 0, 0]"), "ik.opw.offsets_rad[1]");
  expect_names("sign.toml", table("0.025", "[0, -1.5707963267948966, 0, 0, 0, 0]", "[-1, 1, 1, -1, 1, 1]"),
               "ik.opw.sign_corrections[5]");
  expect_names("sign4.toml", table("0.025", "[0, -1.5707963267948966, 0, 0, 0, 0]", "[-1, 1, 1, 1, 1, -1]"),
               "ik.opw.sign_corrections[3]");
  expect_names("missing.toml", "a1_m = 0.025\n", "ik.opw: missing key 'a2_m'");
  expect_names("badsign.toml", table("0.025", "[0, -1.5707963267948966, 0, 0, 0, 0]", "[-1, 1, 1, -1, 1, 0]"),
               "ik.opw.sign_corrections[5]: expected 1 or -1");
  expect_names("short.toml", table("0.025", "[0, 0]"), "ik.opw.offsets_rad: expected an array of 6 values");
  expect_names("typo.toml", table() + "d1_m = 0.1\n", "unknown key 'd1_m'");
}
