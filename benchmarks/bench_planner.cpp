// Planner::step for the paper scenario (2 robots x 6 joints): mean, p99 and max, split into cycles
// with and without a conflict (IK runs only in a conflict), without (0) and with (1) the guard; and the
// controller's cycle, Planner::update with measured states, in the cell (the same robots over a table,
// a fixture rail, a fence and the floor), guard on; and a crowded cell of 8 KR6 R700 in two facing rows
// (28 pairs, guard on, preset "recommended" with the coordination layer running beside the cycle in real
// time), and the coordination layer's compute time per result for 4 KR6 on a circle. The cell's cycle
// runs with the preset's coordination layer on (1) and off (0); every cycle benchmark also times a fixed
// 5 us job between its cycles (FloorJob), the machine's floor in the same seconds.
//
//   ./build/bench/benchmarks/bench_planner --benchmark_repetitions=3
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>
#include <vector>

#include "../examples/paper_scenario.hpp"
#include "crowded_cells.hpp"

namespace {

using ssvplan_bench::deg;
using ssvplan_bench::kr6_at;
using ssvplan_bench::rows8;

/// The machine's floor under the cycles' timing: a fixed chain of dependent multiply-adds, calibrated to
/// take `ns` when nothing interrupts it. Timed between the cycles, call by call like them, its p99 is
/// what this machine adds at the 99th percentile to a job of that length in the same seconds
/// (preemption, interrupts, the hypervisor), whatever the job computes. It works in registers only, so
/// it leaves the cycles' caches as they were.
class FloorJob {
 public:
  explicit FloorJob(double ns) {
    double fastest = 1e300;  // the fastest of 200 runs of 10000 steps: the time per step
    for (int r = 0; r < 200; ++r) {
      const auto t0 = std::chrono::steady_clock::now();
      run(10000);
      fastest =
          std::min(fastest, std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - t0).count());
    }
    steps_ = static_cast<std::int64_t>(ns / (fastest / 10000.0));
  }
  /// Runs the job once and returns its wall-clock time (ns).
  double timed() {
    const auto t0 = std::chrono::steady_clock::now();
    run(steps_);
    return std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - t0).count();
  }

 private:
  void run(std::int64_t steps) {
    for (std::int64_t k = 0; k < steps; ++k) x_ = x_ * 0.999999 + 1e-9;
    benchmark::DoNotOptimize(x_);
  }
  std::int64_t steps_{0};
  double x_{1.0};
};

constexpr double kFloorNs = 5000.0;  // the free-cycle target of the cell and of the paper scenario

struct Split {
  std::vector<double> conflict_ns, free_ns, floor_ns;
  // Deterministic work per cycle, summed: guard evaluations (FK + inflated clearances) and exact
  // capsule-obstacle queries, and the largest number of guard evaluations in one cycle.
  struct Work {
    double evaluations{0.0}, queries{0.0}, cycles{0.0}, max_evaluations{0.0};
  } conflict_work, free_work;
};

void report(benchmark::State& state, Split& split) {
  const auto stats = [&](std::vector<double>& v, const char* name) {
    if (v.empty()) return;
    std::sort(v.begin(), v.end());
    double mean = 0.0;
    for (double x : v) mean += x / static_cast<double>(v.size());
    state.counters[std::string(name) + "_mean_us"] = mean * 1e-3;
    state.counters[std::string(name) + "_p99_us"] =
        v[static_cast<std::size_t>(0.99 * static_cast<double>(v.size() - 1))] * 1e-3;
    state.counters[std::string(name) + "_max_us"] = v.back() * 1e-3;
    state.counters[std::string(name) + "_cycles"] = static_cast<double>(v.size());
    state.counters[std::string(name) + "_p999_us"] =
        v[static_cast<std::size_t>(0.999 * static_cast<double>(v.size() - 1))] * 1e-3;
  };
  stats(split.conflict_ns, "conflict");
  stats(split.free_ns, "free");
  stats(split.floor_ns, "floor5us");
  const auto work = [&](const Split::Work& w, const char* name) {
    if (w.cycles == 0.0) return;
    state.counters[std::string(name) + "_guard_evals"] = w.evaluations / w.cycles;
    state.counters[std::string(name) + "_guard_evals_max"] = w.max_evaluations;
    state.counters[std::string(name) + "_obstacle_queries"] = w.queries / w.cycles;
  };
  work(split.conflict_work, "conflict");
  work(split.free_work, "free");
}

/// A cycle is a conflict cycle when a robot pair or a robot and an obstacle are in conflict (IK runs).
bool in_conflict(const ssvplan::Planner& planner) {
  const ssvplan::CycleDiagnostics& d = planner.diagnostics();
  bool conflict = false;
  for (int p = 0; p < planner.pair_count(); ++p) conflict |= d.pairs[static_cast<std::size_t>(p)].conflict;
  for (int i = 0; i < planner.robot_count(); ++i) conflict |= d.robots[static_cast<std::size_t>(i)].obstacle_conflict;
  return conflict;
}

// Runs the scenario from the start to the end again and again, timing each cycle with steady_clock, and
// after each cycle the 5 us floor job (counters floor5us_*: the machine's state in the same seconds).
template <class Cycle>
void run(benchmark::State& state, ssvplan::Planner& planner, Cycle cycle) {
  Split split;
  split.conflict_ns.reserve(1 << 20);
  split.free_ns.reserve(1 << 20);
  split.floor_ns.reserve(1 << 20);
  FloorJob floor(kFloorNs);
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    const ssvplan::PlannerStatus status = cycle();
    const auto t1 = std::chrono::steady_clock::now();
    const double ns = std::chrono::duration<double, std::nano>(t1 - t0).count();
    if (split.conflict_ns.size() < split.conflict_ns.capacity() && split.free_ns.size() < split.free_ns.capacity()) {
      const bool conflict = in_conflict(planner);
      (conflict ? split.conflict_ns : split.free_ns).push_back(ns);
      Split::Work& w = conflict ? split.conflict_work : split.free_work;
      const ssvplan::CycleDiagnostics& d = planner.diagnostics();
      w.evaluations += d.guard_evaluations;
      w.queries += d.obstacle_queries;
      w.cycles += 1.0;
      w.max_evaluations = std::max(w.max_evaluations, static_cast<double>(d.guard_evaluations));
    }
    if (status == ssvplan::PlannerStatus::Finished) planner.reset();
    if (split.floor_ns.size() < split.floor_ns.capacity()) split.floor_ns.push_back(floor.timed());
  }
  report(state, split);
}

// The paper scenario's cycle, step() with the coordination layer in real-time mode, as a controller runs
// it: its results take effect when the worker is done, and the cycle never waits. (With the preset's
// fixed latencies, step() is a reproducible simulation and waits for a result that is due: that wait
// is the worker's compute time, not the cycle's.) Arguments: the guard (1 on), the layer (1 on; 0 off,
// so that its worker does not load the other vCPU while the cycle is timed).
void BM_PlannerStep(benchmark::State& state) {
  ssvplan::PlannerSettings s = paper_scenario::settings(0.004, state.range(0) != 0);
  s.coordination = state.range(1) != 0;
  s.coordination_latency_s = 0.0;
  s.coordination_order_latency_s = 0.0;
  ssvplan::Planner planner(paper_scenario::paper_robots(), s);
  run(state, planner, [&] { return planner.step(); });
}

// The controller's cycle in the cell: measured positions in (here the last commands), commands out.
// Argument 1: the preset's coordination layer on (its worker thread plans on the other core while the
// cycle is timed); 0: off.
void BM_CellControllerCycle(benchmark::State& state) {
  ssvplan::PlannerSettings s = paper_scenario::settings(0.004, true);
  s.coordination = state.range(0) != 0;
  ssvplan::Planner planner(paper_scenario::paper_robots(), s, paper_scenario::cell_obstacles());
  ssvplan::CycleInput input;
  ssvplan::CycleOutput output;
  run(state, planner, [&] {
    for (int i = 0; i < planner.robot_count(); ++i)
      input.robots[static_cast<std::size_t>(i)].position = planner.position(i);
    return planner.update(input, output);
  });
}
BENCHMARK(BM_CellControllerCycle)->Arg(1)->Arg(0)->MinTime(2.0);

BENCHMARK(BM_PlannerStep)->Args({0, 1})->Args({1, 1})->Args({1, 0})->MinTime(2.0);

// The real-time cycle of 8 robots (28 pairs), guard on, the coordination layer on (real-time mode: its
// results, stall answers and priority orders alike, take effect when the worker is done; the cycle
// never waits).
void BM_EightRobotCycle(benchmark::State& state) {
  ssvplan::PlannerSettings s = ssvplan::PlannerSettings::preset("recommended");
  s.coordination_latency_s = 0.0;
  s.coordination_order_latency_s = 0.0;
  ssvplan::Planner planner(rows8(), s);
  run(state, planner, [&] { return planner.step(); });
  state.counters["coordination_requests"] = static_cast<double>(planner.coordination_stats().requests);
}
BENCHMARK(BM_EightRobotCycle)->MinTime(2.0);

// The coordination layer's compute time per result for 4 KR6 on a circle (radius 0.45 m) facing the
// centre, each sweeping joint 1 from -50 to +50 deg (a cell where the local method stalls), with the
// shipped settings (budget included) and the fixed latency: the median and max over the results.
void BM_CoordinationFourRobots(benchmark::State& state) {
  std::vector<ssvplan::PlannerRobot> robots;
  const ssvplan::JointVector v = ssvplan::JointVector::Constant(6, 3.0), a = ssvplan::JointVector::Constant(6, 15.0);
  for (int i = 0; i < 4; ++i) {
    const double angle = M_PI / 2 * i;
    robots.push_back({"R" + std::to_string(i), kr6_at(0.45 * std::cos(angle), 0.45 * std::sin(angle), angle + M_PI),
                      deg({-50, -75, 100, 0, 65, 0}), deg({50, -75, 100, 0, 65, 0}), v, a, 0});
  }
  ssvplan::Planner planner(robots, ssvplan::PlannerSettings::preset("recommended"));
  std::vector<double> compute_ms;
  std::int64_t seen = 0;
  for (auto _ : state) {
    const ssvplan::PlannerStatus status = planner.step();
    const ssvplan::CoordinationStats& c = planner.coordination_stats();
    const std::int64_t results = c.applied + c.unchanged + c.discarded;
    if (results > seen) compute_ms.push_back(1e3 * c.last_compute_s);
    seen = results;
    if (status == ssvplan::PlannerStatus::Finished || planner.diagnostics().time_s > 6.0) {
      planner.reset();
      seen = 0;
    }
  }
  std::sort(compute_ms.begin(), compute_ms.end());
  if (!compute_ms.empty()) {
    state.counters["results"] = static_cast<double>(compute_ms.size());
    state.counters["compute_median_ms"] = compute_ms[compute_ms.size() / 2];
    state.counters["compute_max_ms"] = compute_ms.back();
  }
}
BENCHMARK(BM_CoordinationFourRobots)->Iterations(6000);

}  // namespace

BENCHMARK_MAIN();
