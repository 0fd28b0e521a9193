// The crowded cells of the planner benchmarks: KR6 R700 sixx placed by position and yaw, and the
// 8-robot cell of two facing rows.
#pragma once

#include <cmath>
#include <initializer_list>
#include <string>
#include <vector>

#include "ssvplan/planner.hpp"

namespace ssvplan_bench {

inline ssvplan::JointVector deg(std::initializer_list<double> values) {
  ssvplan::JointVector q(static_cast<Eigen::Index>(values.size()));
  int j = 0;
  for (double v : values) q[j++] = v * M_PI / 180.0;
  return q;
}

inline ssvplan::RobotModel kr6_at(double x, double y, double yaw_rad) {
  Eigen::Isometry3d base = Eigen::Isometry3d::Identity();
  base.translation() = Eigen::Vector3d(x, y, 0.0);
  base.linear() = Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return ssvplan::RobotModel::from_description_file(std::string(SSVPLAN_DATA_DIR) + "/robots/kr6r700sixx.toml", base);
}

// Two facing rows of 4 KR6 (900 mm apart in a row, the rows 1 m apart); each sweeps joint 1 from -40 to
// +40 deg, so facing robots pass each other in the middle.
inline std::vector<ssvplan::PlannerRobot> rows8() {
  std::vector<ssvplan::PlannerRobot> robots;
  const ssvplan::JointVector v = ssvplan::JointVector::Constant(6, 3.0), a = ssvplan::JointVector::Constant(6, 15.0);
  for (int row = 0; row < 2; ++row)
    for (int k = 0; k < 4; ++k)
      robots.push_back({"R" + std::to_string(4 * row + k), kr6_at(0.9 * k, row, row == 0 ? M_PI / 2 : -M_PI / 2),
                        deg({-40, -75, 100, 0, 65, 0}), deg({40, -75, 100, 0, 65, 0}), v, a, 0});
  return robots;
}

}  // namespace ssvplan_bench
