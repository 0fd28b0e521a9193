// Cell setup: validation of programs and zones (errors name robot, entry and field), then the interlock's
// setup (interlock.cpp), and the accessors.
#include <cassert>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "cell_internal.hpp"
#include "planner_internal.hpp"

namespace ssvplan {

namespace {

std::string where(const Planner& planner, int robot, int entry) {
  std::ostringstream out;
  out << "robot " << robot << " '" << planner.robot_name(robot) << "' program[" << entry << "]";
  return out.str();
}

void check_rest(const Planner& planner, const std::string& at, const RobotData& data, const RobotModel& model);

void check_target(const Planner& planner, int robot, int entry, const ProgramTarget& t, RobotData& data,
                  RobotModel& model) {
  const std::string at = where(planner, robot, entry);
  if (t.joints.size() != model.dof())
    throw std::invalid_argument(at + ".joints: expected " + std::to_string(model.dof()) + " values, got " +
                                std::to_string(t.joints.size()));
  if (!t.joints.allFinite()) throw std::invalid_argument(at + ".joints: must be finite");
  for (int j = 0; j < model.dof(); ++j)
    if (t.joints[j] < model.lower()[j] || t.joints[j] > model.upper()[j])
      throw std::invalid_argument(at + ".joints: joint " + std::to_string(j) + " is outside its limits");
  if (!std::isfinite(t.dwell_s) || t.dwell_s < 0.0) throw std::invalid_argument(at + ".dwell_s: must be >= 0");
  if (!(t.speed > 0.0 && t.speed <= 1.0)) throw std::invalid_argument(at + ".speed: must be in (0, 1]");
  if (t.attach && !(t.workpiece.radius > 0.0 && is_valid(t.workpiece)))
    throw std::invalid_argument(at +
                                ".attach: the workpiece needs finite end points and a radius > 0, all below 2^101 m "
                                "(kMaxCoordinate)");
  if (t.attach && t.detach) throw std::invalid_argument(at + ": attach and detach in one entry");
  forward_kinematics(model, data, t.joints);
  check_rest(planner, at + ".joints", data, model);
}

/// The capsules at `data` (a resting place of the program) against the obstacles: a target closer than the
/// guard lets a robot rest would be waited for for ever.
void check_rest(const Planner& planner, const std::string& at, const RobotData& data, const RobotModel& model) {
  const double need = internal::guard_rest_margin(planner.settings());
  for (int o = 0; o < planner.obstacle_count(); ++o)
    for (int k = 0; k < data.capsule_count(); ++k) {
      if (model.capsule_fixed(k)) continue;  // fixed capsules rest on their mounting
      const double clearance = capsule_obstacle_clearance(data.capsules()[k], planner.obstacle(o)).clearance;
      if (!(clearance >= 0.0))
        throw std::invalid_argument(at + ": capsule '" + model.capsule_name(k) + "' is in contact with obstacle '" +
                                    planner.obstacle_name(o) + "'");
      if (clearance < need) {
        std::ostringstream out;
        out << at << ": capsule '" << model.capsule_name(k) << "' is " << clearance * 1000.0 << " mm from obstacle '"
            << planner.obstacle_name(o) << "', closer than guard_margin_m + guard_escape_m (" << need * 1000.0
            << " mm): the guard cannot let the robot rest there";
        throw std::invalid_argument(out.str());
      }
    }
}

/// With the guard, the way from `from` to target `entry` of a program (see internal::blocked_first_joint_way).
void check_way(const Planner& planner, int robot, int entry, const std::string& from, const JointVector& a,
               const JointVector& b, double need, const RobotModel& model) {
  const std::string blocked = internal::blocked_first_joint_way(
      model, a, b, need, planner.obstacle_count(), [&](int o) -> const Obstacle& { return planner.obstacle(o); },
      [&](int o) { return planner.obstacle_name(o); });
  if (!blocked.empty())
    throw std::invalid_argument(where(planner, robot, entry) + ".joints: on the way from " + from + ", " + blocked);
}

}  // namespace

/// The tool capsule of the model after entry t of a program (attach/detach).
void apply_program_tool(RobotModel& model, const ProgramTarget& t, bool has_tool, const Capsule& tool) {
  if (t.detach) {
    if (has_tool)
      model.try_set_tool_capsule(tool);
    else
      model.clear_tool_capsule();
  }
  if (t.attach) model.try_set_tool_capsule(t.workpiece);
}

Cell::Cell(Planner planner, std::vector<RobotProgram> programs, std::vector<InterferenceZone> zones,
           CellSettings settings)
    : impl_(std::make_unique<Impl>(std::move(planner), settings)) {
  Impl& impl = *impl_;
  Planner& p = impl.planner;
  const int n = p.robot_count();
  if (programs.size() > static_cast<std::size_t>(n))
    throw std::invalid_argument("cell: " + std::to_string(programs.size()) + " programs for " + std::to_string(n) +
                                " robots");
  if (zones.size() > static_cast<std::size_t>(kMaxZones))
    throw std::invalid_argument("cell: at most " + std::to_string(kMaxZones) + " zones, got " +
                                std::to_string(zones.size()));
  for (std::size_t z = 0; z < zones.size(); ++z) {
    const Obstacle& b = zones[z].box;
    const std::string at = "zone " + std::to_string(z) + " '" + zones[z].name + "'";
    if (b.type != ObstacleType::Box) throw std::invalid_argument(at + ": must be a box");
    if (!(b.half_size.minCoeff() > 0.0) || !b.half_size.allFinite() || !b.center.allFinite())
      throw std::invalid_argument(at + ".size_m: every edge length must be > 0 and finite");
    if (!within_max_coordinate(b.center))
      throw std::invalid_argument(at + ".center_m: a coordinate beyond 2^101 m (kMaxCoordinate, about 2.5e30)");
    if (!within_max_coordinate(b.half_size))
      throw std::invalid_argument(at + ".size_m: half an edge beyond 2^101 m (kMaxCoordinate, about 2.5e30)");
    if (!is_valid(b)) throw std::invalid_argument(at + ".rpy_deg: the rotation is not orthonormal");
  }
  if (!(std::isfinite(settings.zone_margin_m) && settings.zone_margin_m >= 0.0))
    throw std::invalid_argument("cell: zone_margin_m must be >= 0");
  if (settings.interlock && (p.settings().mode != PlannerMode::None || p.settings().guard))
    throw std::invalid_argument(
        "cell: the interlock needs mode none without guard (avoidance would leave the checked motions)");
  impl.zones = std::move(zones);
  impl.table.reset(static_cast<int>(impl.zones.size()));
  impl.runs.resize(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    Impl::Run& run = impl.runs[static_cast<std::size_t>(i)];
    const RobotModel& model = p.model(i);
    run.base_priority = p.task_priority(i);
    run.has_tool = model.has_tool_capsule();
    if (run.has_tool) run.tool = model.capsule_local(model.link_capsule_count());
    if (static_cast<std::size_t>(i) >= programs.size() || programs[static_cast<std::size_t>(i)].targets.empty()) {
      run.state = CellRobotState::NoProgram;
      continue;
    }
    run.program = std::move(programs[static_cast<std::size_t>(i)]);
    if (run.program.cycles < 1)
      throw std::invalid_argument("robot " + std::to_string(i) + " '" + p.robot_name(i) + "' cycles: must be >= 1");
    RobotModel scratch_model = model;
    RobotData data(scratch_model);
    bool has_tool = run.has_tool;
    Capsule tool = run.tool;
    const bool guarded = p.settings().guard;
    const double need = internal::guard_rest_margin(p.settings());
    const auto& targets = run.program.targets;
    for (std::size_t e = 0; e < targets.size(); ++e) {
      check_target(p, i, static_cast<int>(e), targets[e], data, scratch_model);
      if (guarded) {
        const std::string from = e == 0 ? std::string("the start") : "program[" + std::to_string(e - 1) + "]";
        check_way(p, i, static_cast<int>(e), from, e == 0 ? p.position(i) : targets[e - 1].joints, targets[e].joints,
                  need, scratch_model);
      }
      apply_program_tool(scratch_model, targets[e], has_tool, tool);
      data = RobotData(scratch_model);
      if (targets[e].attach || targets[e].detach) {  // the robot rests there with the new tool too
        forward_kinematics(scratch_model, data, targets[e].joints);
        check_rest(p, where(p, i, static_cast<int>(e)) + (targets[e].attach ? ".attach" : ".detach"), data,
                   scratch_model);
      }
    }
    if (guarded && run.program.cycles > 1)  // the next cycle starts from the last target
      check_way(p, i, 0, "program[" + std::to_string(targets.size() - 1) + "] (the next cycle)", targets.back().joints,
                targets.front().joints, need, scratch_model);
    run.has_program = true;
    run.ready = true;
    run.state = CellRobotState::WaitingForZone;
    run.cycle_end_s.reserve(static_cast<std::size_t>(run.program.cycles));
  }
  if (impl.settings.interlock) impl.setup_interlock();
  impl.goal_data.reserve(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) impl.goal_data.emplace_back(p.model(i));
  // Every program robot holds where it is until its first motion starts.
  for (int i = 0; i < n; ++i)
    if (impl.runs[static_cast<std::size_t>(i)].has_program) p.set_goal(i, p.position(i));
  impl.dispatch();
}

Cell::~Cell() = default;
Cell::Cell(Cell&&) noexcept = default;
Cell& Cell::operator=(Cell&&) noexcept = default;

namespace {
/// An accessor's index, checked in debug builds: its precondition is 0 <= index < size (cell.hpp).
std::size_t at(int index, std::size_t size) noexcept {
  assert(index >= 0 && static_cast<std::size_t>(index) < size && "ssvplan::Cell accessor: index out of range");
  static_cast<void>(size);
  return static_cast<std::size_t>(index);
}
}  // namespace

Planner& Cell::planner() noexcept { return impl_->planner; }
const Planner& Cell::planner() const noexcept { return impl_->planner; }
const CellSettings& Cell::settings() const noexcept { return impl_->settings; }
int Cell::robot_count() const noexcept { return static_cast<int>(impl_->runs.size()); }
int Cell::zone_count() const noexcept { return static_cast<int>(impl_->zones.size()); }
const InterferenceZone& Cell::zone(int zone) const noexcept { return impl_->zones[at(zone, impl_->zones.size())]; }
int Cell::zone_holder(int zone) const noexcept { return impl_->table.holder(zone); }
std::uint32_t Cell::zones_held(int robot) const noexcept { return impl_->table.held(robot); }
std::uint32_t Cell::motion_zones(int robot, int target, bool first_cycle) const noexcept {
  const Impl& impl = *impl_;
  if (robot < 0 || robot >= robot_count() || impl.interlocks.empty()) return 0;
  const Impl::Interlock& il = impl.interlocks[static_cast<std::size_t>(robot)];
  if (target < 0 || target >= static_cast<int>(il.first_mask.size())) return 0;
  return first_cycle ? il.first_mask[static_cast<std::size_t>(target)]
                     : il.steady_mask[static_cast<std::size_t>(target)];
}
int Cell::target_count(int robot) const noexcept {
  if (robot < 0 || robot >= robot_count()) return 0;
  const Impl::Run& run = impl_->runs[at(robot, impl_->runs.size())];
  return run.has_program ? static_cast<int>(run.program.targets.size()) : 0;
}
bool Cell::has_program(int robot) const noexcept { return impl_->runs[at(robot, impl_->runs.size())].has_program; }
CellRobotState Cell::state(int robot) const noexcept { return impl_->runs[at(robot, impl_->runs.size())].state; }
int Cell::target_index(int robot) const noexcept { return impl_->runs[at(robot, impl_->runs.size())].target; }
int Cell::cycles_completed(int robot) const noexcept { return impl_->runs[at(robot, impl_->runs.size())].cycle; }
bool Cell::program_completed(int robot) const noexcept {
  return impl_->runs[at(robot, impl_->runs.size())].state == CellRobotState::Done;
}
bool Cell::finished() const noexcept {
  const Impl& impl = *impl_;
  for (int i = 0; i < robot_count(); ++i) {
    const Impl::Run& run = impl.runs[static_cast<std::size_t>(i)];
    if (run.has_program ? run.state != CellRobotState::Done
                        : !impl.planner.diagnostics().robots[static_cast<std::size_t>(i)].at_goal)
      return false;
  }
  return true;
}
double Cell::zone_waiting_s(int robot) const noexcept {
  return impl_->runs[at(robot, impl_->runs.size())].zone_waiting_s;
}
double Cell::waiting_s(int robot) const noexcept { return impl_->runs[at(robot, impl_->runs.size())].waiting_s; }
const std::vector<double>& Cell::cycle_end_times_s(int robot) const noexcept {
  return impl_->runs[at(robot, impl_->runs.size())].cycle_end_s;
}
double Cell::time_s() const noexcept { return impl_->planner.diagnostics().time_s; }

}  // namespace ssvplan
