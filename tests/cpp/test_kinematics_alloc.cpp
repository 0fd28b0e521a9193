// The per-cycle kinematics never allocate: global operator new/delete are replaced by counting versions
// and Eigen's own malloc guard (EIGEN_RUNTIME_NO_MALLOC) is armed around the calls.
#define EIGEN_RUNTIME_NO_MALLOC
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>
#include <random>

#include "kinematics_test_support.hpp"
#include "ssvplan/robot_model.hpp"

#include "allocation_counter.hpp"

using ssvplan_test::g_allocations;

using namespace ssvplan;
using namespace ssvplan_test;

namespace {

/// Runs `body` with both guards armed; returns the number of operator new calls it made.
template <class F>
long allocations_in(F&& body) {
  const long before = g_allocations.load();
  Eigen::internal::set_is_malloc_allowed(false);
  body();
  Eigen::internal::set_is_malloc_allowed(true);
  return g_allocations.load() - before;
}

}  // namespace

TEST(KinematicsAllocation, CountingOperatorNewSeesAllocations) {
  // Guards the guard: the counter must notice an allocation, or the zero counts below mean nothing.
  const long before = g_allocations.load();
  void* volatile p = ::operator new(64);
  ::operator delete(p);
  std::vector<double> v;
  v.resize(static_cast<std::size_t>(g_allocations.load() % 7 + 10));
  EXPECT_GE(g_allocations.load() - before, 2);
}

TEST(KinematicsAllocation, ForwardKinematicsAndCapsulesAllocateNothing) {
  for (const std::string& file : {kr6_description(), test_data_dir() + "/arm7.toml"}) {
    RobotModel m = RobotModel::from_description_file(file);
    m.set_tool_capsule(Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, 0.1), 0.04);
    RobotData d(m);
    std::mt19937_64 rng(1);
    std::vector<JointVector> qs;
    for (int k = 0; k < 100; ++k) qs.push_back(random_q(m, rng));
    double sink = 0.0;
    const long count = allocations_in([&] {
      for (const JointVector& q : qs) {
        if (forward_kinematics(m, d, q) != Result::Ok) sink += 1e9;
        for (int i = 0; i < d.checked_capsule_count(); ++i) sink += d.checked_capsules()[i].p1.x();
      }
    });
    EXPECT_EQ(count, 0) << file;
    EXPECT_TRUE(std::isfinite(sink));
  }
}

TEST(KinematicsAllocation, InverseKinematicsAllocatesNothingInAnyMode) {
  for (const std::string& file : {kr6_description(), test_data_dir() + "/arm7.toml"}) {
    const RobotModel m = RobotModel::from_description_file(file);
    RobotData d(m);
    std::mt19937_64 rng(2);
    std::vector<Eigen::Isometry3d> targets;
    std::vector<JointVector> seeds;
    for (int k = 0; k < 30; ++k) {
      const JointVector q = random_q(m, rng);
      forward_kinematics(m, d, q);
      targets.push_back(d.tool_pose());
      seeds.push_back((q + JointVector::Constant(m.dof(), 0.1)).cwiseMin(m.upper()));
    }
    Eigen::Isometry3d unreachable = Eigen::Isometry3d::Identity();
    unreachable.translation() = Eigen::Vector3d(5, 0, 0);
    targets.push_back(unreachable);  // runs the whole iteration budget
    seeds.push_back(JointVector::Zero(m.dof()));
    JointVector q_out(m.dof());
    int converged = 0;
    const long count = allocations_in([&] {
      for (std::size_t k = 0; k < targets.size(); ++k) {
        for (IkMode mode : {IkMode::Pose, IkMode::PositionHoldSeedOrientation, IkMode::PositionOnly}) {
          IkOptions options;
          options.mode = mode;
          const IkResult r = inverse_kinematics(m, d, targets[k], seeds[k], q_out, options);
          if (r.status == IkStatus::Converged) ++converged;
        }
      }
    });
    EXPECT_EQ(count, 0) << file;
    EXPECT_GT(converged, 30);
  }
}
