// The cell's cycle: the planner's cycle, then per robot the program runner and the interlock's releases,
// then the requests and grants of the next motions (they take effect in the next planner cycle).
#include "cell_internal.hpp"

namespace ssvplan {

PlannerStatus Cell::update(const CycleInput& input, CycleOutput& output) noexcept {
  Impl& impl = *impl_;
  const PlannerStatus status = impl.planner.update(input, output);
  if (status == PlannerStatus::ErrorInvalidInput) return status;
  ++impl.cycle;
  const double dt = impl.planner.settings().cycle_time_s;
  const int n = static_cast<int>(impl.runs.size());
  for (int i = 0; i < n; ++i) impl.advance_program(i, dt);
  for (int i = 0; i < n; ++i) impl.release_zones(i);
  impl.dispatch();
  return status;
}

PlannerStatus Cell::step() noexcept {
  return update(impl_->ideal, impl_->output);  // no measurements: ideal tracking
}

}  // namespace ssvplan
