// The cells that count_cycles and cycle_tiers run: rows8 (the 8-robot cell of bench_planner, preset
// "recommended"), paper (the paper scenario, guard on) and cell (the same robots over a table, a
// fixture rail, a fence and the floor). The coordination layer is off: its worker's rollouts call
// step() on their own thread, and every run of a cell is then the same.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "../examples/paper_scenario.hpp"
#include "crowded_cells.hpp"

namespace ssvplan_bench {

inline bool is_cycle_cell(const std::string& name) { return name == "rows8" || name == "paper" || name == "cell"; }

/// The planner of cell `name` (is_cycle_cell(name) must hold).
inline ssvplan::Planner cycle_cell_planner(const std::string& name) {
  std::vector<ssvplan::PlannerRobot> robots;
  ssvplan::PlannerSettings settings;
  std::vector<ssvplan::NamedObstacle> obstacles;
  if (name == "rows8") {
    robots = rows8();
    settings = ssvplan::PlannerSettings::preset("recommended");
  } else {
    robots = paper_scenario::paper_robots();
    settings = paper_scenario::settings(0.004, true);
    if (name == "cell") obstacles = paper_scenario::cell_obstacles();
  }
  settings.coordination = false;
  return ssvplan::Planner(std::move(robots), settings, std::move(obstacles));
}

}  // namespace ssvplan_bench
