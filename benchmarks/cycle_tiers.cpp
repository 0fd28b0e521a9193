// The deterministic part of the planner's cycle time: the same run again and again, and for every cycle
// index the best of its times over the passes. Preemption and cache misses from other processes fall
// out (a cycle is slow in every pass only if its work is), which a shared VM's wall-clock p99 cannot
// tell apart:
//
//   build/bench/benchmarks/cycle_tiers paper 60
//
// Cells as in count_cycles: rows8, paper (guard on), cell (the paper's robots over a table, a fixture
// rail, a fence and the floor). The coordination layer is off, so every pass is the same run. A third
// argument `update` times the controller's cycle, Planner::update() with the last commands as the
// measured positions (as bench_planner's BM_CellControllerCycle), instead of step(). Prints, for free
// cycles and conflict cycles (a robot pair, or a robot and an obstacle, in conflict: bench_planner's
// split), the mean, 99th percentile and largest of the per-index best times, and the slowest indices
// with their guard evaluations.
//
//   build/bench/benchmarks/cycle_tiers cell 300 update
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <utility>
#include <vector>

#include "cycle_cells.hpp"

namespace {

struct Cycle {
  double best_us{1e300};
  int guard_evaluations{0};
  bool conflict{false};
};

void report(const char* tier, const std::vector<Cycle>& cycles, bool conflict) {
  std::vector<std::pair<double, int>> times;  // (best us, index)
  for (std::size_t k = 0; k < cycles.size(); ++k)
    if (cycles[k].conflict == conflict) times.emplace_back(cycles[k].best_us, static_cast<int>(k));
  if (times.empty()) {
    std::printf("%s cycles: none\n", tier);
    return;
  }
  std::sort(times.begin(), times.end());
  double mean = 0.0;
  for (const auto& t : times) mean += t.first / static_cast<double>(times.size());
  const auto p99 = times[static_cast<std::size_t>(0.99 * static_cast<double>(times.size() - 1))].first;
  std::printf("%s cycles: %zu, best per index: mean %.2f us, p99 %.2f us, max %.2f us; slowest:", tier, times.size(),
              mean, p99, times.back().first);
  for (std::size_t n = 0; n < std::min<std::size_t>(5, times.size()); ++n) {
    const auto& [us, k] = times[times.size() - 1 - n];
    std::printf(" k=%d %.2f us (%d guard evaluations)", k, us, cycles[static_cast<std::size_t>(k)].guard_evaluations);
  }
  std::printf("\n");
}

}  // namespace

int main(int argc, char** argv) {
  const std::string cell = argc > 1 ? argv[1] : "";
  const int passes = argc > 2 ? std::atoi(argv[2]) : 0;
  const bool update = argc > 3 && std::string(argv[3]) == "update";
  if (!ssvplan_bench::is_cycle_cell(cell) || passes <= 0 || (argc > 3 && !update) || argc > 4) {
    std::fprintf(stderr, "usage: cycle_tiers rows8|paper|cell PASSES [update]\n");
    return 2;
  }
  ssvplan::Planner planner = ssvplan_bench::cycle_cell_planner(cell);
  constexpr int kMaxCycles = 20000;  // a run that has not finished by then is cut there, every pass
  std::vector<Cycle> cycles;
  ssvplan::CycleInput input;
  ssvplan::CycleOutput output;
  for (int pass = 0; pass < passes; ++pass) {
    planner.reset();
    for (int k = 0; k < kMaxCycles; ++k) {
      if (update)
        for (int i = 0; i < planner.robot_count(); ++i)
          input.robots[static_cast<std::size_t>(i)].position = planner.position(i);
      const auto start = std::chrono::steady_clock::now();
      const ssvplan::PlannerStatus status = update ? planner.update(input, output) : planner.step();
      const auto stop = std::chrono::steady_clock::now();
      if (status == ssvplan::PlannerStatus::ErrorInvalidInput) return 1;
      if (static_cast<int>(cycles.size()) <= k) {
        Cycle c;
        c.guard_evaluations = planner.diagnostics().guard_evaluations;
        for (int p = 0; p < planner.pair_count(); ++p)
          c.conflict = c.conflict || planner.diagnostics().pairs[p].conflict;
        for (int i = 0; i < planner.robot_count(); ++i)
          c.conflict = c.conflict || planner.diagnostics().robots[static_cast<std::size_t>(i)].obstacle_conflict;
        cycles.push_back(c);
      }
      Cycle& c = cycles[static_cast<std::size_t>(k)];
      c.best_us = std::min(c.best_us, std::chrono::duration<double, std::micro>(stop - start).count());
      if (status == ssvplan::PlannerStatus::Finished) break;
    }
  }
  std::printf("%s (%s): %zu cycles a run, best of %d passes per cycle index\n", cell.c_str(),
              update ? "update()" : "step()", cycles.size(), passes);
  report("free", cycles, false);
  report("conflict", cycles, true);
  return 0;
}
