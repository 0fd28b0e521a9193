// ns per NonlinearFilter::step for 1, 6 and 12 joints (fixed and run-time size), on a reference that
// jumps to a new random target every 500 cycles and moves sinusoidally in between, so that every branch
// of the filter (bang, coast, landing, tracking, at rest) is exercised.
//
//   cmake -S . -B build/bench -G Ninja -DSSVPLAN_BUILD_BENCHMARKS=ON && cmake --build build/bench
//   ./build/bench/benchmarks/bench_filter --benchmark_repetitions=5 --benchmark_report_aggregates_only
//
// Reference point: Ruckig 0.19 with infinite jerk, about 1 us per 6-DoF update.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>
#include <vector>

#include "ssvplan/nonlinear_filter.hpp"

namespace {

constexpr std::size_t kCycles = 8192;  // pre-computed references, cycled

template <int Dof>
void BM_FilterStep(benchmark::State& state) {
  using Filter = ssvplan::NonlinearFilter<Dof>;
  using Vector = typename Filter::Vector;
  const int n = Dof == Eigen::Dynamic ? static_cast<int>(state.range(0)) : Dof;
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  std::vector<Vector> references(kCycles, Vector::Zero(n));
  Vector target = Vector::Zero(n);
  for (std::size_t k = 0; k < kCycles; ++k) {
    if (k % 500 == 0)
      for (int i = 0; i < n; ++i) target[i] = 2.0 * unit(rng);
    const double wobble = k % 1000 < 500 ? 0.0 : 0.2 * std::sin(0.01 * static_cast<double>(k));
    references[k] = target + Vector::Constant(n, wobble);
  }
  Filter filter(Vector::Constant(n, 2.0), Vector::Constant(n, 15.0), 1e-3, state.range(1) != 0);
  filter.reset(Vector::Zero(n));
  std::size_t k = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(filter.step(references[k++ & (kCycles - 1)]));
    benchmark::DoNotOptimize(filter.position().data());
  }
  state.counters["joints"] = n;
}

BENCHMARK(BM_FilterStep<1>)->Name("BM_FilterStep/fixed/1")->Args({1, 0});
BENCHMARK(BM_FilterStep<6>)->Name("BM_FilterStep/fixed/6")->Args({6, 0});
BENCHMARK(BM_FilterStep<12>)->Name("BM_FilterStep/fixed/12")->Args({12, 0});
BENCHMARK(BM_FilterStep<6>)->Name("BM_FilterStep/fixed/6/synchronized")->Args({6, 1});
BENCHMARK(BM_FilterStep<Eigen::Dynamic>)->Name("BM_FilterStep/dynamic")->ArgsProduct({{1, 6, 12}, {0, 1}});

// Worst case: every call timed alone with steady_clock (whose own cost, ~20-30 ns, is included), so that
// the slowest of millions of cycles shows up, not only the mean.
void BM_FilterStepWorstCase(benchmark::State& state) {
  using Filter = ssvplan::DynamicNonlinearFilter;
  const int n = static_cast<int>(state.range(0));
  std::mt19937_64 rng(43);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  Filter filter(ssvplan::JointVector::Constant(n, 2.0), ssvplan::JointVector::Constant(n, 15.0), 1e-3);
  filter.reset(ssvplan::JointVector::Zero(n));
  ssvplan::JointVector target = ssvplan::JointVector::Zero(n);
  std::vector<double> durations_ns;
  durations_ns.reserve(1 << 20);
  long k = 0;
  for (auto _ : state) {
    if (k++ % 500 == 0)
      for (int i = 0; i < n; ++i) target[i] = 2.0 * unit(rng);
    const auto start = std::chrono::steady_clock::now();
    benchmark::DoNotOptimize(filter.step(target));
    const auto stop = std::chrono::steady_clock::now();
    if (durations_ns.size() < durations_ns.capacity())
      durations_ns.push_back(std::chrono::duration<double, std::nano>(stop - start).count());
  }
  std::sort(durations_ns.begin(), durations_ns.end());
  if (!durations_ns.empty()) {
    state.counters["p50_ns"] = durations_ns[durations_ns.size() / 2];
    state.counters["p99_ns"] = durations_ns[durations_ns.size() * 99 / 100];
    state.counters["max_ns"] = durations_ns.back();
  }
}
BENCHMARK(BM_FilterStepWorstCase)->Arg(1)->Arg(6)->Arg(12);

}  // namespace

BENCHMARK_MAIN();
