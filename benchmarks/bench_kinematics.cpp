// Kinematics of the KR 6 R700 sixx: FK + world capsules (ns per call) and IK (us per call, mean,
// deviation and worst case over random reachable poses seeded from a perturbed q): the numeric IK, the
// closed-form OPW IK (all solutions) and the solve_ik() dispatch, on the same poses and seeds.
//
//   build/dev/benchmarks/bench_kinematics --benchmark_counters_tabular=true
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "ssvplan/opw_kinematics.hpp"
#include "ssvplan/robot_model.hpp"
#include "ssvplan/solve_ik.hpp"

using namespace ssvplan;

namespace {

RobotModel kr6() {
  RobotModel m = RobotModel::from_description_file(std::string(SSVPLAN_DATA_DIR) + "/robots/kr6r700sixx.toml");
  m.set_tool_capsule(Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, 0.1), 0.04);
  return m;
}

JointVector random_q(const RobotModel& m, std::mt19937_64& rng) {
  JointVector q(m.dof());
  for (int j = 0; j < m.dof(); ++j) q[j] = std::uniform_real_distribution<double>(m.lower()[j], m.upper()[j])(rng);
  return q;
}

void BM_ForwardKinematicsAndCapsules(benchmark::State& state) {
  const RobotModel m = kr6();
  RobotData d(m);
  std::mt19937_64 rng(1);
  std::vector<JointVector> qs;
  for (int k = 0; k < 1024; ++k) qs.push_back(random_q(m, rng));
  std::size_t k = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(forward_kinematics(m, d, qs[k++ & 1023]));
    benchmark::DoNotOptimize(d.checked_capsules()[0].p0.x());
  }
  state.counters["capsules"] = d.capsule_count();
}
BENCHMARK(BM_ForwardKinematicsAndCapsules);

constexpr int kCases = 1000;

/// The same random reachable poses and perturbed seeds for every IK benchmark.
void ik_cases(const RobotModel& m, double perturbation, std::vector<Eigen::Isometry3d>& targets,
              std::vector<JointVector>& seeds) {
  RobotData d(m);
  std::mt19937_64 rng(2);
  std::uniform_real_distribution<double> noise(-perturbation, perturbation);
  for (int k = 0; k < kCases; ++k) {
    const JointVector q = random_q(m, rng);
    forward_kinematics(m, d, q);
    targets.push_back(d.tool_pose());
    JointVector s = q;
    for (int j = 0; j < m.dof(); ++j) s[j] += noise(rng);
    seeds.push_back(s);
  }
}

/// Mean, deviation, worst case and percentiles of per-call times.
void report_times(benchmark::State& state, const std::vector<double>& times_us) {
  double mean = 0.0;
  for (double t : times_us) mean += t;
  mean /= static_cast<double>(times_us.size());
  double var = 0.0;
  for (double t : times_us) var += (t - mean) * (t - mean);
  state.counters["mean_us"] = mean;
  state.counters["stddev_us"] = std::sqrt(var / static_cast<double>(times_us.size()));
  state.counters["worst_us"] = *std::max_element(times_us.begin(), times_us.end());
  std::vector<double> sorted = times_us;
  std::sort(sorted.begin(), sorted.end());
  state.counters["p99_us"] = sorted[static_cast<std::size_t>(0.99 * static_cast<double>(sorted.size() - 1))];
  state.counters["p999_us"] = sorted[static_cast<std::size_t>(0.999 * static_cast<double>(sorted.size() - 1))];
}

/// IK timed per call (each call its own clock reading), so the worst case is a real single-call figure.
void ik_benchmark(benchmark::State& state, IkMode mode, double perturbation) {
  const RobotModel m = kr6();
  RobotData d(m);
  std::vector<Eigen::Isometry3d> targets;
  std::vector<JointVector> seeds;
  ik_cases(m, perturbation, targets, seeds);
  std::vector<double> times_us;
  times_us.reserve(1 << 20);
  double iterations = 0.0;
  int converged = 0;
  int calls = 0;
  int worst_iterations = 0;
  JointVector q_out(m.dof());
  IkOptions options;
  options.mode = mode;
  for (auto _ : state) {
    const int k = calls++ % kCases;
    const auto t0 = std::chrono::steady_clock::now();
    const IkResult r = inverse_kinematics(m, d, targets[static_cast<std::size_t>(k)],
                                          seeds[static_cast<std::size_t>(k)], q_out, options);
    const auto t1 = std::chrono::steady_clock::now();
    benchmark::DoNotOptimize(q_out.data());
    times_us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
    iterations += r.iterations;
    worst_iterations = std::max(worst_iterations, r.iterations);
    converged += r.status == IkStatus::Converged ? 1 : 0;
  }
  // On a shared, non-real-time machine the single worst call is mostly preemption; the percentiles and
  // worst_iter (x the per-iteration cost of BM_InverseKinematicsUnreachable) show the algorithm's own.
  report_times(state, times_us);
  state.counters["mean_iter"] = iterations / calls;
  state.counters["worst_iter"] = worst_iterations;
  state.counters["converged_pct"] = 100.0 * converged / calls;
}

void BM_InverseKinematicsPose(benchmark::State& state) { ik_benchmark(state, IkMode::Pose, 0.2); }
BENCHMARK(BM_InverseKinematicsPose)->Unit(benchmark::kMicrosecond);
void BM_InverseKinematicsPoseFarSeed(benchmark::State& state) { ik_benchmark(state, IkMode::Pose, 0.6); }
BENCHMARK(BM_InverseKinematicsPoseFarSeed)->Unit(benchmark::kMicrosecond);
void BM_InverseKinematicsPositionOnly(benchmark::State& state) { ik_benchmark(state, IkMode::PositionOnly, 0.2); }
BENCHMARK(BM_InverseKinematicsPositionOnly)->Unit(benchmark::kMicrosecond);

/// Closed-form OPW IK, all solutions within the limits, unwrapped and sorted nearest the seed first
/// (opw_inverse), or only the nearest (opw_nearest, what solve_ik and the planner's via points take).
template <bool kNearestOnly>
void opw_benchmark(benchmark::State& state) {
  const RobotModel m = kr6();
  std::vector<Eigen::Isometry3d> targets;
  std::vector<JointVector> seeds;
  ik_cases(m, 0.2, targets, seeds);
  const OpwJoints lower(m.lower()), upper(m.upper());
  std::vector<double> times_us;
  times_us.reserve(1 << 22);
  OpwSolutions solutions;
  long count = 0;
  int calls = 0;
  for (auto _ : state) {
    const std::size_t k = static_cast<std::size_t>(calls++ % kCases);
    const OpwJoints seed(seeds[k]);
    const auto t0 = std::chrono::steady_clock::now();
    if (kNearestOnly) {
      opw_nearest(m.opw_kinematics(), targets[k], seed, lower, upper, solutions);
    } else {
      opw_inverse(m.opw_kinematics(), targets[k], seed, lower, upper, solutions);
    }
    const auto t1 = std::chrono::steady_clock::now();
    benchmark::DoNotOptimize(solutions.q[0].data());
    times_us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
    count += solutions.count;
  }
  report_times(state, times_us);
  state.counters["solutions"] = static_cast<double>(count) / calls;
}
void BM_OpwInverseAllSolutions(benchmark::State& state) { opw_benchmark<false>(state); }
BENCHMARK(BM_OpwInverseAllSolutions)->Unit(benchmark::kMicrosecond);
void BM_OpwNearestSolution(benchmark::State& state) { opw_benchmark<true>(state); }
BENCHMARK(BM_OpwNearestSolution)->Unit(benchmark::kMicrosecond);

/// solve_ik() as the planner calls it: OPW nearest solution, then FK for data and the residuals.
void dispatch_benchmark(benchmark::State& state, IkMode mode) {
  const RobotModel m = kr6();
  RobotData d(m);
  std::vector<Eigen::Isometry3d> targets;
  std::vector<JointVector> seeds;
  ik_cases(m, 0.2, targets, seeds);
  std::vector<double> times_us;
  times_us.reserve(1 << 22);
  JointVector q_out(m.dof());
  IkOptions options;
  options.mode = mode;
  int converged = 0;
  int calls = 0;
  for (auto _ : state) {
    const std::size_t k = static_cast<std::size_t>(calls++ % kCases);
    const auto t0 = std::chrono::steady_clock::now();
    const IkResult r = solve_ik(m, d, targets[k], seeds[k], q_out, options);
    const auto t1 = std::chrono::steady_clock::now();
    benchmark::DoNotOptimize(q_out.data());
    times_us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
    converged += r.status == IkStatus::Converged ? 1 : 0;
  }
  report_times(state, times_us);
  state.counters["converged_pct"] = 100.0 * converged / calls;
}
void BM_SolveIkPose(benchmark::State& state) { dispatch_benchmark(state, IkMode::Pose); }
BENCHMARK(BM_SolveIkPose)->Unit(benchmark::kMicrosecond);
void BM_SolveIkHoldOrientation(benchmark::State& state) {
  dispatch_benchmark(state, IkMode::PositionHoldSeedOrientation);
}
BENCHMARK(BM_SolveIkHoldOrientation)->Unit(benchmark::kMicrosecond);

/// An unreachable target: solve_ik() answers at once, the numeric IK spends its budget (below).
void BM_SolveIkUnreachable(benchmark::State& state) {
  const RobotModel m = kr6();
  RobotData d(m);
  Eigen::Isometry3d far = Eigen::Isometry3d::Identity();
  far.translation() = Eigen::Vector3d(3.0, 0.0, 0.4);
  JointVector q_out(m.dof());
  for (auto _ : state) {
    benchmark::DoNotOptimize(solve_ik(m, d, far, JointVector::Zero(6), q_out).status);
    benchmark::DoNotOptimize(q_out.data());
  }
}
BENCHMARK(BM_SolveIkUnreachable)->Unit(benchmark::kMicrosecond);

/// The worst case by construction: an unreachable target spends the whole iteration budget.
void BM_InverseKinematicsUnreachable(benchmark::State& state) {
  const RobotModel m = kr6();
  RobotData d(m);
  Eigen::Isometry3d far = Eigen::Isometry3d::Identity();
  far.translation() = Eigen::Vector3d(3.0, 0.0, 0.4);
  JointVector q_out(m.dof());
  int iterations = 0;
  for (auto _ : state) {
    const IkResult r = inverse_kinematics(m, d, far, JointVector::Zero(6), q_out);
    iterations = r.iterations;
    benchmark::DoNotOptimize(q_out.data());
  }
  state.counters["iterations"] = iterations;
}
BENCHMARK(BM_InverseKinematicsUnreachable)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
