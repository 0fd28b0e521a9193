// Robot model: loading (URDF -> KDL -> KinematicChain, description TOML), forward kinematics against
// independent references (hand-written transform products, KDL's own solver), inverse kinematics round
// trips and every setup error.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>

#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/jntarray.hpp>

#include "kinematics_test_support.hpp"
#include "ssvplan/robot_model.hpp"
#include "urdf_chain.hpp"

using namespace ssvplan;
using namespace ssvplan_test;

namespace {

std::string read_file(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

RobotModel kr6(const Eigen::Isometry3d& base = Eigen::Isometry3d::Identity()) {
  return load_robot_description(kr6_description(), base);
}

RobotModel arm7() { return RobotModel::from_description_file(test_data_dir() + "/arm7.toml"); }

JointVector degrees(std::initializer_list<double> d) {
  JointVector q(static_cast<Eigen::Index>(d.size()));
  Eigen::Index i = 0;
  for (double v : d) q[i++] = deg(v);
  return q;
}

int segment_of(const RobotModel& m, const std::string& link) {
  for (std::size_t i = 0; i < m.segment_link_names().size(); ++i)
    if (m.segment_link_names()[i] == link) return static_cast<int>(i);
  return -1;
}

/// Expects `call` to throw E with a message containing every fragment; returns the message.
template <class E, class F>
std::string expect_error(F&& call, std::initializer_list<const char*> fragments) {
  testing::internal::CaptureStderr();
  std::string message;
  try {
    call();
    ADD_FAILURE() << "no exception thrown";
  } catch (const E& e) {
    message = e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "wrong exception type: " << e.what();
  }
  const std::string printed = testing::internal::GetCapturedStderr();
  EXPECT_EQ(printed, "") << "the loader printed to stderr instead of putting it in the message";
  for (const char* f : fragments) EXPECT_NE(message.find(f), std::string::npos) << message << "\n  lacks: " << f;
  return message;
}

const char* kTwoLinks = R"(<robot name="r"><link name="a"/><link name="b"/>
  <joint name="j" type="%TYPE%"><parent link="a"/><child link="b"/><origin xyz="%XYZ%" rpy="0 0 0"/>
  <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>)";

std::string two_links(const std::string& type, const std::string& xyz = "0 0 1") {
  std::string s = kTwoLinks;
  s.replace(s.find("%TYPE%"), 6, type);
  s.replace(s.find("%XYZ%"), 5, xyz);
  return s;
}

}  // namespace

TEST(RobotModel, Kr6LoadsWithNamesLimitsAndCapsules) {
  const RobotModel m = kr6();
  EXPECT_EQ(m.name(), "kr6r700sixx");
  ASSERT_EQ(m.dof(), 6);
  EXPECT_EQ(m.chain().segment_count(), 8);
  const std::vector<std::string> names{"joint_a1", "joint_a2", "joint_a3", "joint_a4", "joint_a5", "joint_a6"};
  EXPECT_EQ(m.joint_names(), names);
  const JointVector lo = degrees({-170, -190, -120, -185, -120, -350});
  const JointVector hi = degrees({170, 45, 156, 185, 120, 350});
  const JointVector v = degrees({360, 300, 360, 381, 388, 615});
  EXPECT_LT((m.lower() - lo).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_LT((m.upper() - hi).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_LT((m.v_max() - v).cwiseAbs().maxCoeff(), 1e-14);
  EXPECT_FALSE(m.has_a_max());
  EXPECT_TRUE(std::isinf(m.a_max()[0]));
  ASSERT_EQ(m.capsule_count(), 6);
  EXPECT_EQ(m.capsule_name(2), "L2");
  for (int i = 0; i < 6; ++i) EXPECT_TRUE(m.capsule_checked(i));  // every capsule counts
  EXPECT_DOUBLE_EQ(m.capsule_local(0).radius, 0.226);             // half diagonal of the 320 x 320 mm footprint
  EXPECT_DOUBLE_EQ(m.capsule_local(1).radius, 0.16);              // half its width
  EXPECT_DOUBLE_EQ(m.capsule_local(2).radius, 0.132);
  EXPECT_DOUBLE_EQ(m.capsule_local(3).radius, 0.093);
  EXPECT_DOUBLE_EQ(m.capsule_local(4).radius, 0.077);
  EXPECT_DOUBLE_EQ(m.capsule_local(5).radius, 0.052);
}

TEST(ForwardKinematics, Kr6AtZeroHasTheFlangeAt785_0_435mm) {
  const RobotModel m = kr6();
  RobotData d(m);
  ASSERT_EQ(forward_kinematics(m, d, JointVector::Zero(6)), Result::Ok);
  const Eigen::Vector3d flange = d.segment_frame(segment_of(m, "flange")).translation();
  EXPECT_LT((flange - Eigen::Vector3d(0.785, 0, 0.435)).norm(), 1e-15);
  EXPECT_LT((d.tool_pose().translation() - Eigen::Vector3d(0.785, 0, 0.435)).norm(), 1e-15);
  // tool0's z axis is the flange normal, which points along +x at q = 0.
  EXPECT_LT((d.tool_pose().linear().col(2) - Eigen::Vector3d::UnitX()).norm(), 1e-15);
}

TEST(ForwardKinematics, Kr6MatchesTheJointTableOnRandomQ) {
  const RobotModel m = kr6();
  RobotData d(m);
  std::mt19937_64 rng(42);
  double worst_p = 0.0, worst_r = 0.0;
  for (int k = 0; k < 2000; ++k) {
    const JointVector q = random_q(m, rng);
    Eigen::Isometry3d links[6];
    const Eigen::Isometry3d ref = kr6_reference(q, links);
    ASSERT_EQ(forward_kinematics(m, d, q), Result::Ok);
    worst_p = std::max(worst_p, (d.tool_pose().translation() - ref.translation()).norm());
    worst_r = std::max(worst_r, (d.tool_pose().linear() - ref.linear()).cwiseAbs().maxCoeff());
    for (int j = 0; j < 6; ++j) {
      worst_p = std::max(worst_p, (d.joint_frame(j).translation() - links[j].translation()).norm());
      worst_r = std::max(worst_r, (d.joint_frame(j).linear() - links[j].linear()).cwiseAbs().maxCoeff());
    }
    // Capsule end points are the joint origins of the table.
    EXPECT_LT((d.capsules()[2].p0 - links[1].translation()).norm(), 1e-12);  // L2: a2 origin
    EXPECT_LT((d.capsules()[2].p1 - links[2].translation()).norm(), 1e-12);  // ... -> a3 origin
    EXPECT_LT((d.capsules()[4].p1 - links[4].translation()).norm(), 1e-12);  // L4 -> a5 origin
    EXPECT_LT((d.capsules()[5].p1 - ref.translation()).norm(), 1e-12);       // L5 -> flange
    EXPECT_LT((d.capsules()[3].p1 - links[2] * Eigen::Vector3d(0.04, 0, 0.03)).norm(), 1e-12);
  }
  EXPECT_LT(worst_p, 1e-12);
  EXPECT_LT(worst_r, 1e-12);
}

TEST(ForwardKinematics, Kr6PaperScenarioPointsWithTheToolPointingDown) {
  Eigen::Isometry3d base_b = Eigen::Isometry3d::Identity();
  base_b.translation() = Eigen::Vector3d(0.9, 0, 0);
  base_b.linear() = Eigen::AngleAxisd(kPi, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const RobotModel a = kr6();
  const RobotModel b = kr6(base_b);
  RobotData da(a), db(b);
  struct Case {
    const RobotModel* model;
    RobotData* data;
    JointVector q;
    Eigen::Vector3d point_mm;
  };
  const Case cases[] = {
      {&a, &da, degrees({0, -75.26, 100.61, 0, 64.65, 0}), {450, 0, 500}},
      {&a, &da, degrees({90, -75.26, 100.61, 0, 64.65, 0}), {0, -450, 500}},
      {&a, &da, degrees({90, -75.26, 100.61, 0, 64.65, 90}), {0, -450, 500}},
      {&b, &db, degrees({-45, -75.31, 100.67, 0, 64.64, 0}), {582, -318, 500}},
      {&b, &db, degrees({0, -75.26, 100.61, 0, 64.65, 45}), {450, 0, 500}},
  };
  for (const Case& c : cases) {
    ASSERT_EQ(forward_kinematics(*c.model, *c.data, c.q), Result::Ok);
    const Eigen::Vector3d p_mm = 1000.0 * c.data->tool_pose().translation();
    EXPECT_LT((p_mm - c.point_mm).norm(), 0.5) << p_mm.transpose();  // 2-decimal degrees: ~0.1 mm
    const double down = std::acos(std::min(1.0, -c.data->tool_pose().linear().col(2).z()));
    EXPECT_LT(down, deg(0.02)) << "tool z axis " << c.data->tool_pose().linear().col(2).transpose();
  }
}

TEST(ForwardKinematics, MatchesKdlsRecursiveSolverForEverySegment) {
  for (const std::string& which : {std::string("kr6"), std::string("arm7")}) {
    const std::string urdf = which == "kr6" ? data_dir() + "/robots/kr6r700sixx.urdf" : test_data_dir() + "/arm7.urdf";
    const std::string base = which == "kr6" ? "base_link" : "base";
    const std::string tip = which == "kr6" ? "tool0" : "tcp";
    const auto parsed = detail::parse_urdf(read_file(urdf), urdf);
    detail::UrdfChainInfo info;
    const KDL::Chain kdl_chain = detail::kdl_chain_from_urdf(*parsed, base, tip, urdf, info);
    KDL::ChainFkSolverPos_recursive solver(kdl_chain);
    const RobotModel m = RobotModel::from_urdf_file(urdf, base, tip);
    ASSERT_EQ(static_cast<unsigned>(m.chain().segment_count()), kdl_chain.getNrOfSegments());
    RobotData d(m);
    std::mt19937_64 rng(7);
    double worst = 0.0;
    for (int k = 0; k < 500; ++k) {
      const JointVector q = random_q(m, rng);
      KDL::JntArray jq(kdl_chain.getNrOfJoints());
      for (int j = 0; j < m.dof(); ++j) jq(static_cast<unsigned>(j)) = q[j];
      ASSERT_EQ(forward_kinematics(m, d, q), Result::Ok);
      for (int s = 0; s < m.chain().segment_count(); ++s) {
        KDL::Frame f;
        ASSERT_GE(solver.JntToCart(jq, f, s + 1), 0);
        for (int r = 0; r < 3; ++r) {
          worst = std::max(worst, std::abs(d.segment_frame(s).translation()[r] - f.p(r)));
          for (int c = 0; c < 3; ++c) worst = std::max(worst, std::abs(d.segment_frame(s).linear()(r, c) - f.M(r, c)));
        }
      }
    }
    EXPECT_LT(worst, 1e-12) << which;
  }
}

// The forward pass's fast path (a revolute axis +-x, +-y or +-z through the joint frame's origin, with or
// without a rotated origin) against the general transform product origin * joint_motion, on random
// chains that mix it with general axes, axes off the origin, prismatic and fixed segments.
TEST(ForwardKinematics, CoordinateAxisFastPathMatchesTheGeneralProduct) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::uniform_int_distribution<int> pick(0, 9);
  int fast_segments = 0;
  double worst = 0.0;
  for (int trial = 0; trial < 200; ++trial) {
    KinematicChain chain;
    const int n = 1 + static_cast<int>(rng() % static_cast<unsigned>(kMaxDof));
    for (int i = 0; i < n; ++i) {
      ChainSegment s;
      s.origin.translation() = Eigen::Vector3d(u(rng), u(rng), u(rng));
      if (pick(rng) < 5)
        s.origin.linear() = Eigen::Quaterniond(u(rng), u(rng), u(rng), u(rng)).normalized().toRotationMatrix();
      const int kind = pick(rng);
      s.type = kind == 9 ? JointType::Prismatic : JointType::Revolute;
      if (kind < 6) {
        s.axis = Eigen::Vector3d::Zero();
        s.axis[kind % 3] = kind < 3 ? 1.0 : -1.0;
      } else {
        s.axis = Eigen::Vector3d(u(rng), u(rng), u(rng));
      }
      if (kind == 8) s.axis_point = Eigen::Vector3d(u(rng), u(rng), u(rng));
      chain.add_segment(s);
      if (pick(rng) == 0) {
        ChainSegment fixed;
        fixed.origin.translation() = Eigen::Vector3d(u(rng), u(rng), u(rng));
        if (chain.segment_count() < kMaxSegments) chain.add_segment(fixed);
      }
    }
    for (int i = 0; i < chain.segment_count(); ++i) fast_segments += chain.segment(i).unit_axis >= 0 ? 1 : 0;
    Eigen::Isometry3d base = Eigen::Isometry3d::Identity();
    base.linear() = Eigen::Quaterniond(u(rng), u(rng), u(rng), u(rng)).normalized().toRotationMatrix();
    base.translation() = Eigen::Vector3d(u(rng), u(rng), u(rng));
    std::array<double, kMaxDof> q{};
    for (int j = 0; j < chain.dof(); ++j) q[static_cast<std::size_t>(j)] = 4.0 * u(rng);
    std::array<Eigen::Isometry3d, kMaxSegments> frames;
    chain_forward(chain, base, q.data(), frames.data());
    Eigen::Isometry3d reference = base;
    for (int i = 0; i < chain.segment_count(); ++i) {
      const ChainSegment& s = chain.segment(i);
      reference = reference * s.origin;
      if (s.type != JointType::Fixed) reference = reference * joint_motion(s, q[static_cast<std::size_t>(s.q_index)]);
      worst =
          std::max(worst, (frames[static_cast<std::size_t>(i)].matrix() - reference.matrix()).cwiseAbs().maxCoeff());
    }
  }
  EXPECT_GT(fast_segments, 300);  // the fast path was exercised
  EXPECT_LT(worst, 1e-13);
}

TEST(ForwardKinematics, CosSinIsTheCosineAndTheSine) {
  // chain_forward's one-call cos and sin (glibc's sincos where there is one) against std::cos and
  // std::sin, within one rounding, on angles up to the largest a joint may take and far beyond.
  std::mt19937_64 rng(5);
  for (const double range : {1.0, 10.0, 1e3, 1e8}) {
    std::uniform_real_distribution<double> u(-range, range);
    for (int k = 0; k < 2000; ++k) {
      const double angle = u(rng);
      double c = 0.0, s = 0.0;
      cos_sin(angle, c, s);
      EXPECT_NEAR(c, std::cos(angle), 2.3e-16) << angle;
      EXPECT_NEAR(s, std::sin(angle), 2.3e-16) << angle;
    }
  }
  double c = 0.0, s = 0.0;
  cos_sin(0.0, c, s);
  EXPECT_EQ(c, 1.0);
  EXPECT_EQ(s, 0.0);
}

TEST(KdlConversion, KeepsJointTypesAxesAndLimits) {
  const std::string urdf = test_data_dir() + "/arm7.urdf";
  const auto parsed = detail::parse_urdf(read_file(urdf), urdf);
  detail::UrdfChainInfo info;
  const KDL::Chain c = detail::kdl_chain_from_urdf(*parsed, "base", "tcp", urdf, info);
  ASSERT_EQ(c.getNrOfSegments(), 9u);
  ASSERT_EQ(c.getNrOfJoints(), 7u);
  EXPECT_EQ(c.getSegment(2).getJoint().getType(), KDL::Joint::TransAxis);
  EXPECT_EQ(c.getSegment(3).getJoint().getType(), KDL::Joint::Fixed);
  EXPECT_EQ(c.getSegment(4).getJoint().getType(), KDL::Joint::RotAxis);
  EXPECT_EQ(c.getSegment(3).getName(), "mount");
  const std::vector<std::string> names{"j1", "j2", "j3", "j4", "j5", "j6", "j7"};
  EXPECT_EQ(info.joint_names, names);
  EXPECT_DOUBLE_EQ(info.lower[2], 0.0);
  EXPECT_DOUBLE_EQ(info.upper[2], 0.25);
  EXPECT_TRUE(std::isinf(info.lower[3]) && info.lower[3] < 0);  // continuous
  EXPECT_TRUE(std::isinf(info.v_max[3]));                       // continuous without <limit>
  EXPECT_DOUBLE_EQ(info.v_max[6], 4.0);
  // The skew axis (1 1 0) of j4 is normalised, in the parent frame of the segment.
  EXPECT_NEAR(c.getSegment(4).getJoint().JointAxis().Norm(), 1.0, 1e-15);
}

TEST(ForwardKinematics, SevenJointArmMatchesItsOwnReference) {
  const RobotModel m = arm7();
  EXPECT_EQ(m.dof(), 7);
  EXPECT_TRUE(m.has_a_max());
  EXPECT_DOUBLE_EQ(m.a_max()[0], 12.5);
  EXPECT_DOUBLE_EQ(m.a_max()[2], 2.0);
  EXPECT_TRUE(std::isinf(m.a_max()[1]));
  RobotData d(m);
  std::mt19937_64 rng(3);
  for (int k = 0; k < 1000; ++k) {
    const JointVector q = random_q(m, rng);
    ASSERT_EQ(forward_kinematics(m, d, q), Result::Ok);
    const Eigen::Isometry3d ref = arm7_reference(q);
    ASSERT_LT((d.tool_pose().translation() - ref.translation()).norm(), 1e-12);
    ASSERT_LT((d.tool_pose().linear() - ref.linear()).cwiseAbs().maxCoeff(), 1e-12);
  }
  ASSERT_EQ(d.checked_capsule_count(), 2);
  EXPECT_EQ(m.capsule_name(d.checked_capsule_index(1)), "wrist");
}

TEST(ForwardKinematics, BasePoseMovesEverythingRigidly) {
  Eigen::Isometry3d base = xyz_rpy(0.9, 0.1, -0.2, 0.1, 0.2, 3.0);
  const RobotModel m0 = kr6();
  const RobotModel m1 = kr6(base);
  RobotData d0(m0), d1(m1);
  std::mt19937_64 rng(11);
  const JointVector q = random_q(m0, rng);
  forward_kinematics(m0, d0, q);
  forward_kinematics(m1, d1, q);
  EXPECT_LT((d1.tool_pose().matrix() - (base * d0.tool_pose()).matrix()).cwiseAbs().maxCoeff(), 1e-14);
  for (int i = 0; i < d0.capsule_count(); ++i)
    EXPECT_LT((d1.capsules()[i].p1 - base * d0.capsules()[i].p1).norm(), 1e-14);
}

TEST(ForwardKinematics, ToolCapsuleIsCheckedAndLast) {
  RobotModel m = kr6();
  RobotData d(m);
  forward_kinematics(m, d, JointVector::Zero(6));
  EXPECT_EQ(d.capsule_count(), 6);
  EXPECT_EQ(d.checked_capsule_count(), 6);
  EXPECT_EQ(m.capsule_name(d.checked_capsule_index(0)), "base");
  m.set_tool_capsule(Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, 0.1), 0.04);
  forward_kinematics(m, d, JointVector::Zero(6));
  ASSERT_EQ(d.capsule_count(), 7);
  ASSERT_EQ(d.checked_capsule_count(), 7);
  EXPECT_EQ(d.checked_capsule_index(6), 6);
  EXPECT_EQ(m.capsule_name(6), "tool");
  // tool0 z = +x at q = 0: the tool capsule sticks out 100 mm beyond the flange.
  EXPECT_LT((d.checked_capsules()[6].p1 - Eigen::Vector3d(0.885, 0, 0.435)).norm(), 1e-15);
  EXPECT_DOUBLE_EQ(d.checked_capsules()[6].radius, 0.04);
  m.clear_tool_capsule();
  forward_kinematics(m, d, JointVector::Zero(6));
  EXPECT_EQ(d.checked_capsule_count(), 6);
}

TEST(RobotModel, FixedCapsulesAreTheOnesNoJointMoves) {
  // KR6: only the base; its link-1 capsule leans off joint 1's axis, so it moves.
  RobotModel kr = kr6();
  EXPECT_TRUE(kr.capsule_fixed(0));
  for (int k = 1; k < kr.capsule_count(); ++k) EXPECT_FALSE(kr.capsule_fixed(k)) << kr.capsule_name(k);
  // UR5e of the robot library: the base and the first link's capsule, which lies on joint 1's axis (its
  // lower hemisphere reaches 67 mm below the mounting plane); every capsule after it moves.
  const RobotModel ur = RobotModel::from_description_file(data_dir() + "/robots/ur5e.toml");
  ASSERT_EQ(ur.capsule_name(1), "link_1");
  EXPECT_TRUE(ur.capsule_fixed(0));
  EXPECT_TRUE(ur.capsule_fixed(1));
  for (int k = 2; k < ur.capsule_count(); ++k) EXPECT_FALSE(ur.capsule_fixed(k)) << ur.capsule_name(k);
  // Checked against the definition: at random joint vectors the fixed capsules do not move, the others do.
  RobotData a(ur), b(ur);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  JointVector q0(6), q1(6);
  for (int j = 0; j < 6; ++j) q0[j] = u(rng), q1[j] = u(rng);
  forward_kinematics(ur, a, q0.cwiseMax(ur.lower()).cwiseMin(ur.upper()));
  forward_kinematics(ur, b, q1.cwiseMax(ur.lower()).cwiseMin(ur.upper()));
  for (int k = 0; k < ur.capsule_count(); ++k) {
    const double moved =
        (a.capsules()[k].p0 - b.capsules()[k].p0).norm() + (a.capsules()[k].p1 - b.capsules()[k].p1).norm();
    if (ur.capsule_fixed(k))
      EXPECT_LT(moved, 1e-12) << ur.capsule_name(k);
    else
      EXPECT_GT(moved, 1e-3) << ur.capsule_name(k);
  }
  // The tool capsule moves with the flange: never fixed, also on its axis.
  kr.set_tool_capsule(Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, 0.1), 0.04);
  EXPECT_FALSE(kr.capsule_fixed(kr.capsule_count() - 1));
}

TEST(ForwardKinematics, InvalidQIsRejectedWithoutTouchingData) {
  const RobotModel m = kr6();
  RobotData d(m);
  const Eigen::Isometry3d before = d.tool_pose();
  EXPECT_EQ(forward_kinematics(m, d, JointVector::Zero(5)), Result::ErrorInvalidInput);
  JointVector q = JointVector::Zero(6);
  q[3] = std::nan("");
  EXPECT_EQ(forward_kinematics(m, d, q), Result::ErrorInvalidInput);
  EXPECT_TRUE(d.tool_pose().isApprox(before));
  const RobotModel other = arm7();
  EXPECT_EQ(forward_kinematics(other, d, JointVector::Zero(7)), Result::ErrorInvalidInput);
}

// ---- inverse kinematics

namespace {

std::string format(const JointVector& q) {
  std::string out;
  char buffer[32];
  for (int j = 0; j < q.size(); ++j) {
    std::snprintf(buffer, sizeof buffer, "%s%.4f", j ? " " : "", q[j]);
    out += buffer;
  }
  return out;
}

struct RoundTrip {
  int converged{0};
  int total{0};
  double worst_p{0}, worst_r{0};
  int outside_limits{0};
};

RoundTrip ik_round_trip(const RobotModel& m, int count, double perturbation, std::uint64_t seed_value,
                        IkMode mode = IkMode::Pose) {
  RobotData d(m);
  std::mt19937_64 rng(seed_value);
  std::uniform_real_distribution<double> noise(-perturbation, perturbation);
  RoundTrip out;
  for (int k = 0; k < count; ++k) {
    const JointVector q_true = random_q(m, rng);
    forward_kinematics(m, d, q_true);
    const Eigen::Isometry3d target = d.tool_pose();
    JointVector seed = q_true;
    for (int j = 0; j < m.dof(); ++j) seed[j] += noise(rng);
    JointVector q;
    IkOptions options;
    options.mode = mode;
    const IkResult r = inverse_kinematics(m, d, target, seed, q, options);
    ++out.total;
    EXPECT_GE(static_cast<int>(r.status), 0);
    for (int j = 0; j < m.dof(); ++j)
      if (q[j] < m.lower()[j] || q[j] > m.upper()[j]) ++out.outside_limits;
    if (r.status == IkStatus::Converged) {
      ++out.converged;
      // Check the residual independently of the solver's own bookkeeping.
      forward_kinematics(m, d, q);
      out.worst_p = std::max(out.worst_p, (d.tool_pose().translation() - target.translation()).norm());
      if (mode != IkMode::PositionOnly)
        out.worst_r = std::max(out.worst_r, rotation_angle(d.tool_pose().linear(), target.linear()));
    } else {
      std::printf("  IK case %d: %s, %.3g m, %.3g rad after %d iterations\n", k, to_string(r.status),
                  r.position_error_m, r.orientation_error_rad, r.iterations);
      std::printf("    q_true %s\n    q_out  %s\n", format(q_true).c_str(), format(q).c_str());
    }
  }
  std::printf("  %d / %d converged; worst %.3g m, %.3g rad\n", out.converged, out.total, out.worst_p, out.worst_r);
  return out;
}

}  // namespace

TEST(InverseKinematics, Kr6RoundTripOnAThousandRandomPoses) {
  const RoundTrip r = ik_round_trip(kr6(), 1000, 0.2, 2024);
  EXPECT_GE(r.converged, 995);
  EXPECT_LT(r.worst_p, 1e-9);
  EXPECT_LT(r.worst_r, 1e-9);
  EXPECT_EQ(r.outside_limits, 0);
}

TEST(InverseKinematics, SevenJointArmRoundTrip) {
  const RoundTrip r = ik_round_trip(arm7(), 300, 0.2, 99);
  EXPECT_GE(r.converged, 294);
  EXPECT_LT(r.worst_p, 1e-9);
  EXPECT_LT(r.worst_r, 1e-9);
  EXPECT_EQ(r.outside_limits, 0);
}

TEST(InverseKinematics, PositionOnlyRoundTrip) {
  const RoundTrip r = ik_round_trip(kr6(), 300, 0.3, 5, IkMode::PositionOnly);
  EXPECT_GE(r.converged, 297);
  EXPECT_LT(r.worst_p, 1e-9);
}

TEST(InverseKinematics, HoldSeedOrientationKeepsTheSeedsToolOrientation) {
  // Reachable by construction: with A4 = 0 the KR6's tool orientation depends on A1, A2 + A3 + A5 and A6
  // only, so moving A2 and A3 and compensating with A5 changes the position and keeps the orientation.
  const RobotModel m = kr6();
  RobotData d(m);
  std::mt19937_64 rng(17);
  std::uniform_real_distribution<double> delta(-0.1, 0.1);
  int converged = 0;
  for (int k = 0; k < 300; ++k) {
    JointVector seed = random_q(m, rng).cwiseMax(m.lower() * 0.6).cwiseMin(m.upper() * 0.6);
    seed[3] = 0.0;
    JointVector q_true = seed;
    const double d2 = delta(rng), d3 = delta(rng);
    q_true[1] += d2;
    q_true[2] += d3;
    q_true[4] -= d2 + d3;
    forward_kinematics(m, d, seed);
    const Eigen::Matrix3d held = d.tool_pose().linear();
    forward_kinematics(m, d, q_true);
    ASSERT_LT(rotation_angle(d.tool_pose().linear(), held), 1e-12);  // the construction itself
    Eigen::Isometry3d target = d.tool_pose();
    target.linear() = Eigen::AngleAxisd(1.0, Eigen::Vector3d::UnitX()).toRotationMatrix();  // ignored
    IkOptions options;
    options.mode = IkMode::PositionHoldSeedOrientation;
    JointVector q;
    const IkResult r = inverse_kinematics(m, d, target, seed, q, options);
    if (r.status != IkStatus::Converged) {
      std::printf("  hold case %d: %s, %.3g m, %.3g rad after %d iterations\n    seed %s\n", k, to_string(r.status),
                  r.position_error_m, r.orientation_error_rad, r.iterations, format(seed).c_str());
      continue;
    }
    ++converged;
    forward_kinematics(m, d, q);
    EXPECT_LT((d.tool_pose().translation() - target.translation()).norm(), 1e-9);
    EXPECT_LT(rotation_angle(d.tool_pose().linear(), held), 1e-9);
  }
  EXPECT_GE(converged, 297);
}

TEST(InverseKinematics, HoldSeedOrientationIsPoseIkWithTheSeedsOrientation) {
  const RobotModel m = arm7();
  RobotData d(m);
  std::mt19937_64 rng(23);
  for (int k = 0; k < 100; ++k) {
    const JointVector seed = random_q(m, rng);
    forward_kinematics(m, d, seed);
    Eigen::Isometry3d pose_target = d.tool_pose();
    pose_target.translation() += Eigen::Vector3d(0.01, -0.02, 0.015);
    Eigen::Isometry3d hold_target = pose_target;
    hold_target.linear() = Eigen::Matrix3d::Identity();
    JointVector q_pose, q_hold;
    IkOptions options;
    const IkResult rp = inverse_kinematics(m, d, pose_target, seed, q_pose, options);
    options.mode = IkMode::PositionHoldSeedOrientation;
    const IkResult rh = inverse_kinematics(m, d, hold_target, seed, q_hold, options);
    EXPECT_EQ(rp.status, rh.status);
    EXPECT_EQ(rp.iterations, rh.iterations);
    EXPECT_LT((q_pose - q_hold).cwiseAbs().maxCoeff(), 1e-12);
  }
}

TEST(InverseKinematics, UnreachableTargetReportsWithinLimitsAndBoundedIterations) {
  const RobotModel m = kr6();
  RobotData d(m);
  Eigen::Isometry3d far = Eigen::Isometry3d::Identity();
  far.translation() = Eigen::Vector3d(3.0, 0, 0.4);
  JointVector q;
  IkOptions options;
  options.max_iterations = 60;
  const IkResult r = inverse_kinematics(m, d, far, JointVector::Zero(6), q, options);
  EXPECT_TRUE(r.status == IkStatus::NotConverged || r.status == IkStatus::JointLimits) << to_string(r.status);
  EXPECT_LE(r.iterations, 60);
  EXPECT_GT(r.position_error_m, 1.0);
  for (int j = 0; j < 6; ++j) EXPECT_TRUE(q[j] >= m.lower()[j] && q[j] <= m.upper()[j]);
  // data describes q_out
  forward_kinematics(m, d, q);
  EXPECT_NEAR((d.tool_pose().translation() - far.translation()).norm(), r.position_error_m, 1e-12);
}

TEST(InverseKinematics, TargetBeyondAJointLimitStopsAtTheLimit) {
  const RobotModel m = kr6();
  RobotData d(m);
  // q1 = 180 deg is out of A1's +-170 deg (the paper's reason for turning robot B around).
  JointVector q_target = degrees({180, -75.26, 100.61, 0, 64.65, 0});
  forward_kinematics(m, d, q_target);
  const Eigen::Isometry3d target = d.tool_pose();
  JointVector q;
  const IkResult r = inverse_kinematics(m, d, target, degrees({165, -75, 100, 0, 64, 0}), q);
  EXPECT_EQ(r.status, IkStatus::JointLimits);
  EXPECT_DOUBLE_EQ(q[0], m.upper()[0]);
}

TEST(InverseKinematics, InvalidInputLeavesQOutUntouched) {
  const RobotModel m = kr6();
  RobotData d(m);
  JointVector q = JointVector::Constant(6, 0.123);
  Eigen::Isometry3d target = d.tool_pose();
  EXPECT_EQ(inverse_kinematics(m, d, target, JointVector::Zero(5), q).status, IkStatus::ErrorInvalidInput);
  JointVector nan_seed = JointVector::Zero(6);
  nan_seed[0] = std::nan("");
  EXPECT_EQ(inverse_kinematics(m, d, target, nan_seed, q).status, IkStatus::ErrorInvalidInput);
  Eigen::Isometry3d bad = target;
  bad.linear() *= 2.0;
  EXPECT_EQ(inverse_kinematics(m, d, bad, JointVector::Zero(6), q).status, IkStatus::ErrorInvalidInput);
  bad = target;
  bad.translation().x() = std::nan("");
  EXPECT_EQ(inverse_kinematics(m, d, bad, JointVector::Zero(6), q).status, IkStatus::ErrorInvalidInput);
  IkOptions options;
  options.max_iterations = -1;
  EXPECT_EQ(inverse_kinematics(m, d, target, JointVector::Zero(6), q, options).status, IkStatus::ErrorInvalidInput);
  EXPECT_TRUE(q.isApprox(JointVector::Constant(6, 0.123)));
}

// ---- setup errors: every one a clear exception naming what is wrong, nothing on stderr

TEST(LoadErrors, MalformedXmlCarriesUrdfdomsMessage) {
  const std::string msg = expect_error<std::invalid_argument>(
      [] { RobotModel::from_urdf_string("<robot name='x'><link name='a'>", "a", "a"); },
      {"<urdf string>", "malformed URDF"});
  EXPECT_GT(msg.size(), std::string("<urdf string>: malformed URDF: ").size() + 5) << msg;
  // A joint naming a link that does not exist: urdfdom's own sentence must reach the message.
  expect_error<std::invalid_argument>(
      [] {
        RobotModel::from_urdf_string(R"(<robot name="r"><link name="a"/>
          <joint name="j" type="fixed"><parent link="a"/><child link="ghost"/></joint></robot>)",
                                     "a", "ghost");
      },
      {"malformed URDF", "ghost"});
}

TEST(LoadErrors, MissingLinksAndTipNotBelowBase) {
  const std::string urdf = data_dir() + "/robots/kr6r700sixx.urdf";
  expect_error<std::invalid_argument>([&] { RobotModel::from_urdf_file(urdf, "nope", "tool0"); },
                                      {"kr6r700sixx.urdf", "base link 'nope' not found"});
  expect_error<std::invalid_argument>([&] { RobotModel::from_urdf_file(urdf, "base_link", "tool9"); },
                                      {"tip link 'tool9' not found"});
  expect_error<std::invalid_argument>([&] { RobotModel::from_urdf_file(urdf, "link_3", "link_1"); },
                                      {"tip link 'link_1' is not below base link 'link_3'"});
  expect_error<std::runtime_error>([] { RobotModel::from_urdf_file("/no/such/file.urdf", "a", "b"); },
                                   {"/no/such/file.urdf", "cannot open"});
  // A directory opened as an empty file: its description was "missing table [robot]" (blind test).
  const std::string directory = data_dir();
  expect_error<std::runtime_error>([&] { RobotModel::from_description_file(directory); },
                                   {directory.c_str(), "is a directory, not a file"});
}

TEST(LoadErrors, UnsupportedJointTypes) {
  expect_error<std::invalid_argument>([] { RobotModel::from_urdf_string(two_links("floating"), "a", "b"); },
                                      {"joint 'j'", "unsupported joint type 'floating'"});
  expect_error<std::invalid_argument>([] { RobotModel::from_urdf_string(two_links("planar"), "a", "b"); },
                                      {"unsupported joint type 'planar'"});
  expect_error<std::invalid_argument>([] { RobotModel::from_urdf_string(two_links("fixed"), "a", "b"); },
                                      {"no moving joint"});
  // Floating joints off the chain are fine: arm7 has one.
  EXPECT_NO_THROW(RobotModel::from_urdf_file(test_data_dir() + "/arm7.urdf", "base", "tcp"));
}

TEST(LoadErrors, NanInTheUrdf) {
  expect_error<std::invalid_argument>([] { RobotModel::from_urdf_string(two_links("revolute", "nan 0 0"), "a", "b"); },
                                      {"<urdf string>"});
  expect_error<std::invalid_argument>([] { RobotModel::from_urdf_string(two_links("revolute", "inf 0 0"), "a", "b"); },
                                      {"<urdf string>"});
}

TEST(LoadErrors, BadCapsules) {
  const std::string urdf = data_dir() + "/robots/kr6r700sixx.urdf";
  CapsuleSpec c;
  c.name = "arm";
  c.link = "link_9";
  c.radius = 0.1;
  expect_error<std::invalid_argument>([&] { RobotModel::from_urdf_file(urdf, "base_link", "tool0", {c}); },
                                      {"capsule 'arm'", "unknown link 'link_9'", "link_4"});
  c.link = "link_2";
  c.radius = -0.1;
  expect_error<std::invalid_argument>([&] { RobotModel::from_urdf_file(urdf, "base_link", "tool0", {c}); },
                                      {"capsule 'arm'", "negative radius"});
  c.radius = 0.1;
  c.p1.y() = std::nan("");
  expect_error<std::invalid_argument>([&] { RobotModel::from_urdf_file(urdf, "base_link", "tool0", {c}); },
                                      {"capsule 'arm'", "NaN"});
  RobotModel m = RobotModel::from_urdf_file(urdf, "base_link", "tool0");
  expect_error<std::invalid_argument>([&] { m.set_tool_capsule(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), -1); },
                                      {"tool capsule", "negative radius"});
  Eigen::Isometry3d nan_pose = Eigen::Isometry3d::Identity();
  nan_pose.translation().x() = std::nan("");
  expect_error<std::invalid_argument>([&] { RobotModel::from_urdf_file(urdf, "base_link", "tool0", {}, nan_pose); },
                                      {"base_pose", "NaN"});
}

TEST(LoadErrors, BadDescriptionFiles) {
  // A directory of our own: concurrent test runs (ctest -j, other worktrees) must not share the files.
  const std::string dir = testing::TempDir() + "ssvplan_load_errors_" + std::to_string(::getpid());
  std::filesystem::create_directories(dir);
  const std::string kr6_urdf = data_dir() + "/robots/kr6r700sixx.urdf";
  const auto write = [&](const std::string& name, const std::string& text) {
    const std::string path = dir + "/" + name;
    std::ofstream(path) << text;
    return path;
  };
  const std::string head = "[robot]\nurdf = \"" + kr6_urdf + "\"\nbase_link = \"base_link\"\ntip_link = \"tool0\"\n";
  const std::string cap = "[[capsules]]\nname = \"c\"\nlink = \"link_2\"\np0 = [0, 0, 0]\np1 = [0.3, 0, 0]\n";
  expect_error<std::invalid_argument>(
      [&] { RobotModel::from_description_file(write("nan.toml", head + cap + "radius = nan\n")); },
      {"nan.toml", "capsules[0].radius", "NaN"});
  expect_error<std::invalid_argument>(
      [&] { RobotModel::from_description_file(write("neg.toml", head + cap + "radius = -0.1\n")); },
      {"neg.toml", "capsule 'c'", "negative radius"});
  expect_error<std::invalid_argument>(
      [&] { RobotModel::from_description_file(write("syntax.toml", head + "[[capsules]\n")); },
      {"syntax.toml:5", "TOML syntax error"});
  expect_error<std::invalid_argument>([&] { RobotModel::from_description_file(write("missing.toml", head + cap)); },
                                      {"missing.toml", "capsules[0]", "missing key 'radius'"});
  expect_error<std::invalid_argument>(
      [&] { RobotModel::from_description_file(write("typo.toml", head + cap + "radius = 0.1\nchecke = true\n")); },
      {"typo.toml", "unknown key 'checke'"});
  expect_error<std::invalid_argument>(
      [&] { RobotModel::from_description_file(write("joint.toml", head + "[joints.joint_z9]\na_max = 3.0\n")); },
      {"joint.toml", "joints.joint_z9", "no moving joint"});
  // A robot the planner could keep no distance to; its URDF and other fields are fine.
  expect_error<std::invalid_argument>([&] { RobotModel::from_description_file(write("nocapsules.toml", head)); },
                                      {"nocapsules.toml", "capsules", "no [[capsules]]"});
  EXPECT_NO_THROW(RobotModel::from_description_file(write("one.toml", head + cap + "radius = 0.1\n")));
  expect_error<std::invalid_argument>(
      [&] { RobotModel::from_description_file(write("norobot.toml", cap + "radius = 0.1\n")); },
      {"norobot.toml", "[robot]"});
  expect_error<std::runtime_error>(
      [&] {
        RobotModel::from_description_file(
            write("nourdf.toml", "[robot]\nurdf = \"absent.urdf\"\nbase_link = \"a\"\ntip_link = \"b\"\n"));
      },
      {"nourdf.toml", "robot.urdf", "absent.urdf", "cannot open"});
  std::filesystem::remove_all(dir);
}
