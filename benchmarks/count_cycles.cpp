// A fixed number of planner cycles, for instruction counts that do not depend on the machine's load:
//
//   valgrind --tool=callgrind --callgrind-out-file=cg.out build/bench/benchmarks/count_cycles rows8 3000
//   callgrind_annotate --inclusive=yes cg.out | grep 'Planner::step()'
//
// Planner::step()'s inclusive count over the cycles it ran (printed) is the work per cycle; Google
// Benchmark's loops run for a time instead, so their cycles differ from run to run. Cells: rows8 (the
// 8-robot cell of bench_planner, preset "recommended"), paper (the paper scenario, guard on) and cell
// (the same robots over a table, a fixture rail, a fence and the floor). The coordination layer is off:
// its worker's rollouts call step() on their own thread, and callgrind would count them in. A finished
// run starts again. Also printed: the guard's interval evaluations over the cycles, and a hash of every
// commanded joint position (its bits), which tells a change that keeps the trajectory from one that does
// not.
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "cycle_cells.hpp"

int main(int argc, char** argv) {
  const std::string cell = argc > 1 ? argv[1] : "";
  const int cycles = argc > 2 ? std::atoi(argv[2]) : 0;
  if (!ssvplan_bench::is_cycle_cell(cell) || cycles <= 0) {
    std::fprintf(stderr, "usage: count_cycles rows8|paper|cell CYCLES\n");
    return 2;
  }
  ssvplan::Planner planner = ssvplan_bench::cycle_cell_planner(cell);
  int restarts = 0;
  double closest = 1e9;
  long long evaluations = 0;
  std::uint64_t hash = 14695981039346656037ULL;  // FNV-1a over the positions' bytes
  for (int k = 0; k < cycles; ++k) {
    const ssvplan::PlannerStatus status = planner.step();
    if (status == ssvplan::PlannerStatus::ErrorInvalidInput) return 1;
    closest = std::min(closest, planner.diagnostics().min_clearance_m);
    evaluations += planner.diagnostics().guard_evaluations;
    for (int i = 0; i < planner.robot_count(); ++i) {
      const auto& q = planner.position(i);
      for (Eigen::Index j = 0; j < q.size(); ++j) {
        unsigned char bytes[sizeof(double)];
        std::memcpy(bytes, &q[j], sizeof(double));
        for (unsigned char byte : bytes) hash = (hash ^ byte) * 1099511628211ULL;
      }
    }
    if (status == ssvplan::PlannerStatus::Finished) {
      planner.reset();
      ++restarts;
    }
  }
  std::printf(
      "%s: %d cycles (%d restarts), closest robot-robot clearance %.6f m, %lld guard evaluations, "
      "trajectory hash %016llx\n",
      cell.c_str(), cycles, restarts, closest, evaluations, static_cast<unsigned long long>(hash));
  return 0;
}
