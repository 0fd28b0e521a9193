// The log of Planner.run and Cell.run: what the planner and its robots did, recorded in C++ (the GIL
// released) and handed to Python as numpy arrays.
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <algorithm>
#include <cstdint>
#include <limits>
#include <utility>
#include <vector>

#include "ssvplan/planner.hpp"

namespace ssvplan::py {

/// A numpy array of the given shape holding values (bool from 0/1 bytes).
template <class T, class V>
pybind11::array_t<T> to_array(const std::vector<V>& values, std::vector<pybind11::ssize_t> shape) {
  pybind11::array_t<T> out(shape);
  T* o = out.mutable_data();
  for (std::size_t i = 0; i < values.size(); ++i) o[i] = static_cast<T>(values[i]);
  return out;
}

/// States (the one at the start and the one after each cycle) and cycles of one run.
class RunLog {
 public:
  /// pad_tool: robot pairs are logged over every link capsule and the tool slot, NaN while a robot holds
  /// no tool capsule (a cell's tools come and go); otherwise over the capsules each robot has now.
  /// pair_clearances = false logs no capsule pairs (their arrays have 0 rows).
  RunLog(const Planner& p, bool pair_clearances, bool pad_tool)
      : robots_(p.robot_count()), pair_clearances_(pair_clearances), pairs_(static_cast<std::size_t>(p.pair_count())) {
    for (int i = 0; i < robots_; ++i) dof_ = std::max(dof_, p.model(i).dof());
    const auto count = [&](int i) {
      return pad_tool ? p.model(i).link_capsule_count() + 1 : p.data(i).capsule_count();
    };
    for (int a = 0; a < robots_; ++a)
      for (int b = a + 1; b < robots_; ++b) shape_.emplace_back(count(a), count(b));
    at_goal_.assign(static_cast<std::size_t>(robots_), 0);  // the state at the start
  }

  /// The state now at time_s; data_of(i) is robot i's kinematics at its position now.
  template <class DataOf>
  void record_state(const Planner& p, const DataOf& data_of, double time_s) {
    t_.push_back(time_s);
    for (int i = 0; i < robots_; ++i) {
      const int n = p.model(i).dof();
      for (int j = 0; j < dof_; ++j) {
        q_.push_back(j < n ? p.position(i)[j] : 0.0);
        qd_.push_back(j < n ? p.velocity(i)[j] : 0.0);
        qdd_.push_back(j < n ? p.acceleration(i)[j] : 0.0);
      }
      const Eigen::Vector3d x = data_of(i).tool_pose().translation();
      tcp_.insert(tcp_.end(), {x.x(), x.y(), x.z()});
    }
    // Every capsule pair between robots, and their minimum.
    double best = std::numeric_limits<double>::infinity();
    int k = 0;
    for (int a = 0; a < robots_; ++a)
      for (int b = a + 1; b < robots_; ++b, ++k) {
        const RobotData& da = data_of(a);
        const RobotData& db = data_of(b);
        const auto [na, nb] = shape_[static_cast<std::size_t>(k)];
        for (int x = 0; x < na; ++x)
          for (int y = 0; y < nb; ++y) {
            double c = std::numeric_limits<double>::quiet_NaN();
            if (x < da.capsule_count() && y < db.capsule_count()) {
              c = capsule_clearance(da.capsules()[x], db.capsules()[y]).clearance;
              best = std::min(best, c);
            }
            if (pair_clearances_) pairs_[static_cast<std::size_t>(k)].push_back(c);
          }
      }
    min_clearance_.push_back(best);
    // Robot-obstacle: per robot the smallest clearance of its moving capsules, and which pair.
    for (int i = 0; i < robots_; ++i) {
      const RobotData& d = data_of(i);
      double low = std::numeric_limits<double>::infinity();
      int capsule = -1;
      int obstacle = -1;
      for (int o = 0; o < p.obstacle_count(); ++o)
        for (int c = 0; c < d.capsule_count(); ++c) {
          if (p.model(i).capsule_fixed(c)) continue;  // stands where the robot is mounted
          const double value = capsule_obstacle_clearance(d.capsules()[c], p.obstacle(o)).clearance;
          if (value < low) {
            low = value;
            capsule = c;
            obstacle = o;
          }
        }
      obstacle_clearance_.push_back(low);
      obstacle_pair_.insert(obstacle_pair_.end(), {capsule, obstacle});
    }
  }

  /// The cycle just stepped: its status and each robot's part in it.
  void record_cycle(PlannerStatus status, const CycleDiagnostics& d) {
    status_.push_back(static_cast<int>(status));
    step_time_.push_back(d.step_time_s);
    guard_evaluations_.push_back(d.guard_evaluations);
    for (int i = 0; i < robots_; ++i) {
      const RobotDiagnostics& rd = d.robots[static_cast<std::size_t>(i)];
      yielded_.push_back(rd.yielded);
      modified_.push_back(rd.modified);
      waiting_.push_back(rd.waiting);
      braking_.push_back(rd.braking);
      at_goal_.push_back(rd.at_goal);
      robot_status_.push_back(static_cast<int>(rd.status));
    }
  }

  pybind11::ssize_t states() const { return static_cast<pybind11::ssize_t>(t_.size()); }

  /// The log as numpy arrays: per state (K = states()) and per cycle.
  pybind11::dict to_dict() const {
    namespace pyb = pybind11;
    const pyb::ssize_t k = states();
    const pyb::ssize_t cycles = static_cast<pyb::ssize_t>(status_.size());
    const pyb::ssize_t r = robots_;
    const pyb::ssize_t dof = dof_;
    pyb::dict out;
    out["t"] = to_array<double>(t_, {k});
    out["q"] = to_array<double>(q_, {k, r, dof});
    out["qd"] = to_array<double>(qd_, {k, r, dof});
    out["qdd"] = to_array<double>(qdd_, {k, r, dof});
    out["tcp"] = to_array<double>(tcp_, {k, r, 3});
    out["min_clearance"] = to_array<double>(min_clearance_, {k});
    out["step_time_s"] = to_array<double>(step_time_, {cycles});
    out["guard_evaluations"] = to_array<int>(guard_evaluations_, {cycles});
    out["at_goal"] = to_array<bool>(at_goal_, {k, r});
    out["yielded"] = to_array<bool>(yielded_, {cycles, r});
    out["modified"] = to_array<bool>(modified_, {cycles, r});
    out["waiting"] = to_array<bool>(waiting_, {cycles, r});
    out["braking"] = to_array<bool>(braking_, {cycles, r});
    out["status"] = to_array<int>(status_, {cycles});
    out["robot_status"] = to_array<int>(robot_status_, {cycles, r});
    pyb::list pair_list;
    for (std::size_t p = 0; p < pairs_.size(); ++p)
      pair_list.append(to_array<double>(pairs_[p], {pair_clearances_ ? k : 0, shape_[p].first, shape_[p].second}));
    out["pair_clearances"] = pair_list;
    out["obstacle_clearance"] = to_array<double>(obstacle_clearance_, {k, r});
    out["obstacle_pair"] = to_array<int>(obstacle_pair_, {k, r, pyb::ssize_t{2}});
    return out;
  }

 private:
  int robots_{0};
  int dof_{0};
  bool pair_clearances_{true};
  std::vector<std::pair<int, int>> shape_;  // capsules logged per robot pair
  std::vector<double> t_, q_, qd_, qdd_, tcp_, min_clearance_, step_time_, obstacle_clearance_;
  std::vector<int> status_, robot_status_, obstacle_pair_, guard_evaluations_;
  std::vector<std::uint8_t> at_goal_, yielded_, modified_, waiting_, braking_;
  std::vector<std::vector<double>> pairs_;
};

}  // namespace ssvplan::py
