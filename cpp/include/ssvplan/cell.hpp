// A cell controller on top of the Planner: every robot runs a program (an ordered list of targets, each
// with a dwell, an optional workpiece to attach or detach, a task priority and a speed), repeated a
// number of cycles, and optionally an interference-zone interlock (interference_zones.hpp) between the
// robots, as vendors' controllers do.
//
// Per cycle (update): the planner's cycle runs first; then, per robot, an arrival at its target starts
// the dwell; at its end the target's detach/attach (Planner::set_tool_capsule: the workpiece takes the
// tool capsule's slot, detach gives the construction-time tool capsule back), its task priority (default:
// one above the robot's construction-time priority while a workpiece is held: the paper's rule) and the
// next target follow. With the interlock, held zones a robot no longer occupies and will not touch on the
// rest of its motion are released, and then every robot ready for its next motion requests the zones that
// motion can touch (checked over the whole motion at setup, since every motion goes rest to rest from one
// target to the next) and starts it only once they are granted: set_speed_override (the target's speed)
// and set_goal take effect in the next cycle. Without the interlock and with
// PlannerSettings::program_target_clearance_m > 0, a robot ready for its next motion first waits at its
// current target until that target keeps the clearance to every other robot's goal (ready robots are
// taken by task priority, then index, so that of two robots whose next targets overlap the first starts
// and the second waits for it). Waits that cannot end (each waiting robot blocked only by other waiting
// robots, or by robots that are done or have no program) are broken: the one of them whose target keeps
// the most clearance starts.
//
// The interlock is sound only for motions that go straight in joint space (PlannerMode::None, no guard,
// no via points): with avoidance a robot may leave the motion the check covered. Cell refuses the
// interlock with another mode.
//
// Real time: update() and step() are noexcept and allocate nothing; their cost is the planner's cycle
// plus, with the interlock, per robot one FK, one zone check per zone and at most
// CellSettings::release_check_max_evaluations FKs; with the program target clearance, per robot ready for
// its next motion one FK per robot and one capsule clearance per pair of moving capsules. Construction
// validates and throws std::invalid_argument naming the robot, the program entry and the field. Units:
// metres, radians, seconds.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "ssvplan/capsule.hpp"
#include "ssvplan/interference_zones.hpp"
#include "ssvplan/planner.hpp"
#include "ssvplan/types.hpp"

namespace ssvplan {

/// One entry of a robot program.
struct ProgramTarget {
  JointVector joints{};  ///< the target (rad / m), within the limits
  double dwell_s{0.0};   ///< rest at the target before the next motion (s), >= 0
  bool attach{false};    ///< pick: after the dwell, the workpiece capsule becomes the tool capsule
  Capsule workpiece{};   ///< tool frame, radius > 0 (attach only)
  bool detach{false};    ///< place: after the dwell, the construction-time tool capsule comes back
  bool has_task_priority{false};
  int task_priority{0};  ///< after the dwell, when has_task_priority (overrides the attach/detach default)
  double speed{1.0};     ///< speed override (0, 1] of the motion to this target
};

/// A robot's program; no targets = no program (the robot keeps the planner's goal).
struct RobotProgram {
  std::vector<ProgramTarget> targets{};
  int cycles{1};  ///< how many times the whole list runs, >= 1
};

struct CellSettings {
  /// The interference-zone interlock (requires PlannerMode::None without guard).
  bool interlock{false};
  double zone_margin_m{0.0};  ///< a capsule closer than this to a zone is inside it (m), >= 0
  /// Evaluations of the motion check at setup (per motion and zone) and of the release check per cycle.
  int motion_check_max_evaluations{96};
  int release_check_max_evaluations{8};
};

/// What a robot of the cell does.
enum class CellRobotState : int {
  Moving = 0,          ///< on its way to its current target
  Dwelling = 1,        ///< rests at its target for dwell_s (or retries a refused attach)
  WaitingForZone = 2,  ///< rests at its target until its zone request is granted
  Done = 3,            ///< completed every cycle of its program
  NoProgram = 4,       ///< no program: the planner's goal
  /// Rests at its target until its next target keeps PlannerSettings::program_target_clearance_m to the
  /// other robots' goals.
  WaitingForTarget = 5,
};

constexpr const char* to_string(CellRobotState state) noexcept {
  switch (state) {
    case CellRobotState::Moving: return "moving";
    case CellRobotState::Dwelling: return "dwelling";
    case CellRobotState::WaitingForZone: return "waiting_for_zone";
    case CellRobotState::Done: return "done";
    case CellRobotState::NoProgram: return "no_program";
    case CellRobotState::WaitingForTarget: return "waiting_for_target";
  }
  return "unknown";
}

class Cell {
 public:
  /// Takes the planner over. programs: one per robot (or fewer: the rest have none); zones: at most
  /// kMaxZones. Every program robot first heads for its first target (from its planner start). Throws
  /// std::invalid_argument naming robot, entry and field: joints of the wrong size, outside the limits or
  /// with a capsule in contact with an obstacle; a negative or non-finite dwell_s; speed outside (0, 1];
  /// attach without a positive radius; cycles < 1; a zone of zero size; the interlock with a mode other
  /// than None or with the guard.
  Cell(Planner planner, std::vector<RobotProgram> programs, std::vector<InterferenceZone> zones = {},
       CellSettings settings = {});
  ~Cell();
  Cell(Cell&&) noexcept;
  Cell& operator=(Cell&&) noexcept;
  Cell(const Cell&) = delete;
  Cell& operator=(const Cell&) = delete;

  /// The controller's cycle: the planner's update, then the programs and the interlock. noexcept.
  PlannerStatus update(const CycleInput& input, CycleOutput& output) noexcept;
  /// One simulated cycle with ideal tracking (Planner::step(): reproducible, the coordination layer's
  /// results take effect on the same cycle in every run). noexcept, no allocation.
  PlannerStatus step() noexcept;

  /// Accessors. Precondition: a robot index is in [0, robot_count()), a zone index in [0, zone_count()),
  /// as for std::vector::operator[]: out of range is undefined behaviour, stopped by an assert in builds
  /// without NDEBUG (zone_holder, motion_zones and target_count also answer for any index, as documented).
  /// The Python bindings check every index (IndexOutOfRangeError).
  Planner& planner() noexcept;
  const Planner& planner() const noexcept;
  const CellSettings& settings() const noexcept;
  int robot_count() const noexcept;
  int zone_count() const noexcept;
  const InterferenceZone& zone(int zone) const noexcept;
  /// The robot holding the zone, -1 if free.
  int zone_holder(int zone) const noexcept;
  /// Bit z: the robot holds zone z.
  std::uint32_t zones_held(int robot) const noexcept;
  /// Bit z: zone z may be touched by the robot's motion to target `target` (from the previous target; the
  /// first motion of the program from the start).
  std::uint32_t motion_zones(int robot, int target, bool first_cycle) const noexcept;
  bool has_program(int robot) const noexcept;
  /// Targets in the robot's program (0 without a program, or for a robot index out of range).
  int target_count(int robot) const noexcept;
  CellRobotState state(int robot) const noexcept;
  int target_index(int robot) const noexcept;  ///< the target it heads for or rests at
  int cycles_completed(int robot) const noexcept;
  bool program_completed(int robot) const noexcept;
  /// Every program robot done (robots without a program: at their goal).
  bool finished() const noexcept;
  /// Time the robot spent waiting for a zone (s).
  double zone_waiting_s(int robot) const noexcept;
  /// Time it waited in all: for a zone or a clear target, plus held by the planner (waiting, braking) while
  /// on its way.
  double waiting_s(int robot) const noexcept;
  /// Simulated time at which each program cycle ended (s), in order.
  const std::vector<double>& cycle_end_times_s(int robot) const noexcept;
  /// Simulated time (s) of the last cycle.
  double time_s() const noexcept;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace ssvplan
