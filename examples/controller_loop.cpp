// The planner inside a fixed-rate control loop, the way a robot controller runs it.
//
// Two KR 6 R700 sixx in the paper's layout; each cycle: step() (FK, clearance, priorities, via points,
// filters), then the commanded joint positions would go to the drives. Runs at Ts = 4 ms and at 1 ms
// and prints the step-time statistics (mean, p99, max) of each run.
//
//   ./build/release/examples/example_controller_loop            # real-time pacing (sleep_until)
//   ./build/release/examples/example_controller_loop --no-pacing  # as fast as possible (CI)
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "ssvplan/planner.hpp"

namespace {

Eigen::Isometry3d base(double x, double yaw_deg) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.translation() = Eigen::Vector3d(x, 0.0, 0.0);
  pose.linear() = Eigen::AngleAxisd(yaw_deg * M_PI / 180.0, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return pose;
}

// Tool z axis down, tool x axis at `yaw_deg` about the world z axis.
Eigen::Isometry3d tool_down(const Eigen::Vector3d& position, double yaw_deg) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = Eigen::AngleAxisd(yaw_deg * M_PI / 180.0, Eigen::Vector3d::UnitZ()).toRotationMatrix() *
                  Eigen::Vector3d(1.0, -1.0, -1.0).asDiagonal();
  pose.translation() = position;
  return pose;
}

ssvplan::JointVector solve(const ssvplan::RobotModel& model, const Eigen::Isometry3d& target,
                           std::initializer_list<double> seed_deg) {
  ssvplan::JointVector seed(6);
  int i = 0;
  for (double v : seed_deg) seed[i++] = v * M_PI / 180.0;
  ssvplan::RobotData data(model);
  ssvplan::JointVector q(6);
  const ssvplan::IkResult result = ssvplan::inverse_kinematics(model, data, target, seed, q);
  if (result.status != ssvplan::IkStatus::Converged) throw std::runtime_error("IK of a scenario pose failed");
  return q;
}

std::vector<ssvplan::PlannerRobot> paper_robots() {
  const std::string file = std::string(SSVPLAN_DATA_DIR) + "/robots/kr6r700sixx.toml";
  ssvplan::RobotModel a = ssvplan::RobotModel::from_description_file(file, base(0.0, 0.0));
  ssvplan::RobotModel b = ssvplan::RobotModel::from_description_file(file, base(0.9, 180.0));
  a.set_tool_capsule(Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, 0.1), 0.04);  // A holds a workpiece
  const ssvplan::JointVector v = ssvplan::JointVector::Constant(6, 3.0);
  const ssvplan::JointVector acc = ssvplan::JointVector::Constant(6, 15.0);
  ssvplan::PlannerRobot ra{"A", a,
                           solve(a, tool_down({0.45, 0.0, 0.5}, 180.0), {0, -75, 100, 0, 65, 0}),
                           solve(a, tool_down({0.0, -0.45, 0.5}, 90.0), {90, -75, 100, 0, 65, 0}), v, acc, 1};
  ssvplan::PlannerRobot rb{"B", b,
                           solve(b, tool_down({0.582, -0.318, 0.5}, 45.0), {-45, -75, 100, 0, 65, 0}),
                           solve(b, tool_down({0.45, 0.0, 0.5}, 0.0), {0, -75, 100, 0, 65, 0}), v, acc, 0};
  return {ra, rb};
}

void run(double cycle_time_s, bool pacing) {
  ssvplan::PlannerSettings settings;
  settings.cycle_time_s = cycle_time_s;
  settings.activation_margin_m = 0.05;  // as scenarios/paper_kr6r700.toml: brake-aware activation
  settings.lookahead_s = 0.2;
  settings.max_via_length_m = 0.05;
  settings.deadlock_swap_s = 0.5;
  ssvplan::Planner planner(paper_robots(), settings);  // setup: may throw, may allocate
  const int cycles = static_cast<int>(std::lround(3.0 / cycle_time_s));
  std::vector<double> step_us;
  step_us.reserve(static_cast<std::size_t>(cycles));  // no allocation inside the loop
  double min_clearance = 1e9;
  int avoiding = 0;
  int finished_at = -1;
  auto next = std::chrono::steady_clock::now();
  const auto period = std::chrono::duration_cast<std::chrono::steady_clock::duration>(
      std::chrono::duration<double>(cycle_time_s));
  for (int k = 0; k < cycles; ++k) {
    const ssvplan::PlannerStatus status = planner.step();
    // Here a controller sends planner.position(i) to robot i's drives.
    step_us.push_back(planner.diagnostics().step_time_s * 1e6);
    min_clearance = std::min(min_clearance, planner.diagnostics().min_clearance_m);
    avoiding += status == ssvplan::PlannerStatus::Avoiding;
    if (status == ssvplan::PlannerStatus::Finished && finished_at < 0) finished_at = k;
    if (ssvplan::is_error(planner.diagnostics().robots[0].filter_status)) break;
    if (pacing) {
      next += period;
      std::this_thread::sleep_until(next);
    }
  }
  std::vector<double> sorted = step_us;
  std::sort(sorted.begin(), sorted.end());
  double mean = 0.0;
  for (double v : sorted) mean += v / static_cast<double>(sorted.size());
  const double p99 = sorted[static_cast<std::size_t>(0.99 * static_cast<double>(sorted.size() - 1))];
  std::printf("Ts = %.0f ms: %d cycles, %d avoiding, finished after %.3f s, min clearance %.1f mm; "
              "step time mean %.2f us, p99 %.2f us, max %.2f us\n",
              cycle_time_s * 1e3, cycles, avoiding, finished_at < 0 ? -1.0 : (finished_at + 1) * cycle_time_s,
              min_clearance * 1e3, mean, p99, sorted.back());
}

}  // namespace

int main(int argc, char** argv) {
  const bool pacing = !(argc > 1 && std::strcmp(argv[1], "--no-pacing") == 0);
  try {
    run(0.004, pacing);
    run(0.001, pacing);
  } catch (const std::exception& error) {
    std::fprintf(stderr, "controller_loop: %s\n", error.what());
    return 1;
  }
  return 0;
}
