// Shared by the planner, guard, cell, program and coordination tests: the shipped KR6 R700 sixx, base
// poses, joint vectors in degrees, and the crowded circle cell of the coordination tests.
#pragma once

#include <cmath>
#include <initializer_list>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "ssvplan/planner.hpp"

namespace ssvplan_test {

inline const std::string kRobotFile = std::string(SSVPLAN_DATA_DIR) + "/robots/kr6r700sixx.toml";

/// A base at (x, y, 0) turned yaw_deg about the vertical.
inline Eigen::Isometry3d base(double x, double y, double yaw_deg) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.translation() = Eigen::Vector3d(x, y, 0.0);
  pose.linear() = Eigen::AngleAxisd(yaw_deg * M_PI / 180.0, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return pose;
}
inline Eigen::Isometry3d base(double x, double yaw_deg) { return base(x, 0.0, yaw_deg); }

/// Joint vector from degrees (rad).
inline ssvplan::JointVector deg(std::initializer_list<double> values) {
  ssvplan::JointVector q(static_cast<Eigen::Index>(values.size()));
  Eigen::Index i = 0;
  for (double v : values) q[i++] = v * M_PI / 180.0;
  return q;
}

/// n KR6 on a circle (radius 0.45 m) facing the centre, each sweeping joint 1 across the middle towards
/// its neighbour, joints 2 and 3 perturbed (seeded). Starts or goals may be in contact: the planner's
/// constructor refuses those.
inline std::vector<ssvplan::PlannerRobot> crowded_robots(unsigned seed, int n) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> sweep(35.0, 65.0), bend(-10.0, 10.0);
  std::vector<ssvplan::PlannerRobot> robots;
  for (int i = 0; i < n; ++i) {
    const double angle = 2.0 * M_PI * i / n;
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.translation() = Eigen::Vector3d(0.45 * std::cos(angle), 0.45 * std::sin(angle), 0.0);
    pose.linear() = Eigen::AngleAxisd(angle + M_PI, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    const ssvplan::RobotModel model = ssvplan::RobotModel::from_description_file(kRobotFile, pose);
    const ssvplan::JointVector start = deg({-sweep(rng), -75.0 + bend(rng), 100.0 + bend(rng), 0, 65, 0});
    const ssvplan::JointVector goal = deg({sweep(rng), -75.0 + bend(rng), 100.0 + bend(rng), 0, 65, 0});
    robots.push_back(ssvplan::PlannerRobot{"R" + std::to_string(i), model, start, goal,
                                           ssvplan::JointVector::Constant(6, 3.0),
                                           ssvplan::JointVector::Constant(6, 15.0), 0});
  }
  return robots;
}

}  // namespace ssvplan_test
