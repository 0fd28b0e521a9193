// The cell's cycle: the planner's cycle, then per robot the program runner and the interlock's releases,
// then the requests and grants of the next motions (they take effect in the next planner cycle).
#include "cell_internal.hpp"

namespace ssvplan {

PlannerStatus Cell::Impl::after_planner_cycle(PlannerStatus status) noexcept {
  if (status == PlannerStatus::ErrorInvalidInput) return status;
  ++cycle;
  const double dt = planner.settings().cycle_time_s;
  const int n = static_cast<int>(runs.size());
  for (int i = 0; i < n; ++i) advance_program(i, dt);
  for (int i = 0; i < n; ++i) release_zones(i);
  dispatch();
  return status;
}

PlannerStatus Cell::update(const CycleInput& input, CycleOutput& output) noexcept {
  return impl_->after_planner_cycle(impl_->planner.update(input, output));
}

PlannerStatus Cell::step() noexcept {
  // The planner's simulated cycle (Planner::step()), not update() with ideal measurements: the
  // coordination layer's results then fall on the same cycle in every run, as for a Planner alone.
  return impl_->after_planner_cycle(impl_->planner.step());
}

}  // namespace ssvplan
