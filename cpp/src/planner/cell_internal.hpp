// What the cell's rule files share: Cell::Impl, its per-robot state split by rule, and the rules' entry
// points. Each rule lives in its own file under cpp/src/planner/:
//   cell_setup.cpp  construction, validation of programs and zones, accessors
//   program.cpp     the program runner: arrival, dwell, attach/detach, task priority, next target, timing
//   interlock.cpp   the interference-zone interlock: its setup (the zone masks of every program motion,
//                   checked over the whole motion), release, request, grant, start of a motion
//   target_clearance.cpp  the program target clearance: which ready robot may head for its next target
//   cell_cycle.cpp  the cycle that composes them
// Nothing here allocates after construction; every rule is noexcept.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "ssvplan/cell.hpp"

namespace ssvplan {

struct Cell::Impl {
  Impl(Planner p, CellSettings s) : planner(std::move(p)), settings(s) {}

  /// The program runner's state of one robot.
  struct Run {
    RobotProgram program{};
    bool has_program{false};
    CellRobotState state{CellRobotState::NoProgram};
    int target{0};      // index into program.targets
    int cycle{0};       // cycles completed
    bool ready{false};  // at rest, its next motion (to `target`) not yet started
    double dwell_left_s{0.0};
    int base_priority{0};
    bool has_tool{false};  // the construction-time tool capsule
    Capsule tool{};
    double waiting_s{0.0};
    double zone_waiting_s{0.0};
    std::vector<double> cycle_end_s{};  // reserved at setup: program.cycles entries
    // On its way to a target: the closest its tool came to the target, and for how long it came no closer.
    double best_goal_distance_m{0.0};
    double no_progress_s{0.0};
  };

  /// A moving robot that came no closer to its target for this long (1 mm) is taken as staying where it
  /// is by the target clearance's wait-breaking (dispatch()): a robot waiting for it to arrive and leave
  /// again may wait for ever when its own resting place is what keeps it from arriving.
  static constexpr double kStuckMovingS = 1.0;
  static constexpr double kProgressM = 1e-3;

  /// The interlock's state of one robot: zone masks of every motion (computed at setup) and a scratch FK.
  struct Interlock {
    std::vector<std::uint32_t> first_mask{};   // motion to target i in the first cycle
    std::vector<std::uint32_t> steady_mask{};  // ... in later cycles
    std::uint32_t end_mask{0};                 // bit z: the robot rests inside zone z where its program ends
    RobotData data;                            // FK of the current command
    RobotData scratch;                         // the release check's workspace
    explicit Interlock(const RobotModel& model) : data(model), scratch(model) {}
  };

  Planner planner;
  CellSettings settings;
  std::vector<InterferenceZone> zones{};
  ZoneTable table{};
  std::vector<Run> runs{};
  std::vector<Interlock> interlocks{};
  std::vector<RobotData> goal_data{};  // target_clearance.cpp: FK of each robot's target or goal
  std::int64_t cycle{0};

  // ---- program.cpp
  /// After the planner's cycle: arrival, dwell, the target's attach/detach/priority, the next target.
  void advance_program(int robot, double dt) noexcept;
  /// Starts the motion to the robot's current target (speed override, goal).
  void start_motion(int robot) noexcept;
  std::uint32_t motion_mask(int robot) const noexcept;

  // ---- interlock.cpp
  /// Setup (throws std::invalid_argument naming robot, entry and zone): the zone masks of every program
  /// motion, the zones each program ends in (refused where another robot's motions need them), and the
  /// zones robots start in, which they hold from the start.
  void setup_interlock();
  /// Releases the zones the robot no longer occupies and will not touch on the rest of its motion.
  void release_zones(int robot) noexcept;
  /// Requests, grants and starts the next motions of every ready robot.
  void dispatch() noexcept;
  /// The cell's part of a cycle after the planner's (update() or step()): programs, releases, dispatch.
  PlannerStatus after_planner_cycle(PlannerStatus status) noexcept;

  // ---- target_clearance.cpp
  /// The robots whose goal the robot's current target comes closer to than
  /// PlannerSettings::program_target_clearance_m (bit j for robot j; 0: clear, and always 0 when the
  /// setting is 0), and in `closest` the smallest of those clearances over every other robot (+inf when
  /// the setting is 0).
  std::uint32_t target_blockers(int robot, double& closest) noexcept;
};

/// The tool capsule of `model` after program entry t (attach/detach; has_tool and tool: the robot's
/// construction-time tool).
void apply_program_tool(RobotModel& model, const ProgramTarget& t, bool has_tool, const Capsule& tool);

/// Of the `waiting` robots (bits), those whose wait cannot end: each is blocked (blockers[i], from
/// Cell::Impl::target_blockers) only by other such robots or by `fixed` ones, whose goals no program will
/// change (done, or without a program). Two robots each waiting for the other's resting place to clear
/// are such a set; so is one waiting for a robot that has finished where it stands.
std::uint32_t endless_waits(const std::array<std::uint32_t, kMaxRobots>& blockers, std::uint32_t waiting,
                            std::uint32_t fixed) noexcept;

}  // namespace ssvplan
