// The interference-zone interlock: a robot holds a zone from the grant of a motion that can touch it
// until none of its capsules is inside it and the rest of its motion cannot touch it; a robot ready for
// its next motion requests every zone the motion can touch and starts only once all are granted. Without
// the interlock, a ready robot starts once its next target is clear of the other robots' goals
// (target_clearance.cpp); with it, the zones alone sequence the robots.
#include <array>
#include <stdexcept>
#include <string>

#include "cell_internal.hpp"

namespace ssvplan {

void Cell::Impl::setup_interlock() {
  const int n = planner.robot_count();
  MotionCheckOptions options;
  options.synchronized = planner.settings().synchronized;
  options.max_evaluations = settings.motion_check_max_evaluations;
  options.margin_m = settings.zone_margin_m;
  for (int i = 0; i < n; ++i) {
    interlocks.emplace_back(planner.model(i));
    Interlock& il = interlocks.back();
    const Run& run = runs[static_cast<std::size_t>(i)];
    if (!run.has_program) continue;
    const std::size_t m = run.program.targets.size();
    il.first_mask.assign(m, 0);
    il.steady_mask.assign(m, 0);
    // The tool capsule changes along the program: each motion is checked with the capsules it carries.
    RobotModel model = planner.model(i);
    for (int pass = 0; pass < 2; ++pass) {
      for (std::size_t e = 0; e < m; ++e) {
        const JointVector& from = e > 0 ? run.program.targets[e - 1].joints
                                        : (pass == 0 ? planner.position(i) : run.program.targets[m - 1].joints);
        RobotData data(model);
        std::uint32_t mask = 0;
        for (std::size_t z = 0; z < zones.size(); ++z)
          if (motion_touches_zone(model, data, from, run.program.targets[e].joints, zones[z].box, options).touches)
            mask |= 1u << z;
        (pass == 0 ? il.first_mask : il.steady_mask)[e] = mask;
        apply_program_tool(model, run.program.targets[e], run.has_tool, run.tool);
      }
    }
    // Where the program ends the robot rests, and a robot resting inside a zone keeps it for good.
    RobotData data(model);
    forward_kinematics(model, data, run.program.targets[m - 1].joints);
    for (std::size_t z = 0; z < zones.size(); ++z)
      if (robot_in_zone(data, zones[z].box, settings.zone_margin_m)) il.end_mask |= 1u << z;
  }
  for (int i = 0; i < n; ++i) {
    const std::uint32_t end = interlocks[static_cast<std::size_t>(i)].end_mask;
    for (int j = 0; j < n && end != 0; ++j) {
      const Interlock& other = interlocks[static_cast<std::size_t>(j)];
      std::uint32_t needed = 0;
      for (std::size_t e = 0; e < other.first_mask.size(); ++e) needed |= other.first_mask[e] | other.steady_mask[e];
      const std::uint32_t shared = j == i ? 0u : end & needed;
      if (shared == 0) continue;
      int z = 0;
      while (!(shared >> z & 1u)) ++z;
      const std::size_t last = runs[static_cast<std::size_t>(i)].program.targets.size() - 1;
      throw std::invalid_argument(
          "robot " + std::to_string(i) + " '" + planner.robot_name(i) + "' program[" + std::to_string(last) +
          "].joints: the program ends inside zone '" + zones[static_cast<std::size_t>(z)].name +
          "' (a robot resting in a zone keeps it), which the motions of robot " + std::to_string(j) + " '" +
          planner.robot_name(j) + "' need: '" + planner.robot_name(j) + "' could wait for it for ever");
    }
  }
  // A robot that starts inside a zone holds it from the start (two robots starting in one zone: an error).
  for (int i = 0; i < n; ++i) {
    Interlock& il = interlocks[static_cast<std::size_t>(i)];
    forward_kinematics(planner.model(i), il.data, planner.position(i));
    for (std::size_t z = 0; z < zones.size(); ++z) {
      if (!robot_in_zone(il.data, zones[z].box, settings.zone_margin_m)) continue;
      const int other = table.holder(static_cast<int>(z));
      if (other >= 0)
        throw std::invalid_argument("robot " + std::to_string(i) + " '" + planner.robot_name(i) +
                                    "' start: inside zone '" + zones[z].name + "' where robot '" +
                                    planner.robot_name(other) + "' starts too");
      table.request(i, 1u << z, 0, -1);
      table.grant();
    }
  }
}

void Cell::Impl::release_zones(int robot) noexcept {
  if (!settings.interlock) return;
  const std::uint32_t held = table.held(robot);
  if (held == 0) return;
  Interlock& il = interlocks[static_cast<std::size_t>(robot)];
  const Run& run = runs[static_cast<std::size_t>(robot)];
  const RobotModel& model = planner.model(robot);
  const JointVector& q = planner.position(robot);
  forward_kinematics(model, il.data, q);
  const bool moving = run.has_program && run.state == CellRobotState::Moving;
  for (int z = 0; z < table.zone_count(); ++z) {
    if (!(held >> z & 1u)) continue;
    const Obstacle& box = zones[static_cast<std::size_t>(z)].box;
    if (robot_in_zone(il.data, box, settings.zone_margin_m)) continue;
    if (moving) {
      // The rest of the motion runs from here to the goal, each joint monotone (on the segment when
      // synchronized): the same check as at setup, on the remaining part.
      MotionCheckOptions options;
      options.synchronized = planner.settings().synchronized;
      options.max_evaluations = settings.release_check_max_evaluations;
      options.margin_m = settings.zone_margin_m;
      if (motion_touches_zone(model, il.scratch, q, planner.goal(robot), box, options).touches) continue;
    }
    table.release(robot, z);
  }
}

void Cell::Impl::dispatch() noexcept {
  const int n = static_cast<int>(runs.size());
  if (!settings.interlock) {
    // Ready robots by task priority (higher first), then index: of two whose next targets overlap, the
    // first starts and the second then waits for its goal (target_clearance.cpp), unless that wait could
    // never end.
    std::array<int, kMaxRobots> order{};
    int count = 0;
    for (int i = 0; i < n && count < kMaxRobots; ++i) {
      if (!runs[static_cast<std::size_t>(i)].ready) continue;
      const int priority = planner.task_priority(i);
      int at = count++;
      while (at > 0 && planner.task_priority(order[static_cast<std::size_t>(at - 1)]) < priority) {
        order[static_cast<std::size_t>(at)] = order[static_cast<std::size_t>(at - 1)];
        --at;
      }
      order[static_cast<std::size_t>(at)] = i;
    }
    std::array<std::uint32_t, kMaxRobots> blockers{};
    std::array<double, kMaxRobots> closest{};
    std::uint32_t waiting = 0;
    for (int k = 0; k < count; ++k) {
      const int i = order[static_cast<std::size_t>(k)];
      blockers[static_cast<std::size_t>(i)] = target_blockers(i, closest[static_cast<std::size_t>(i)]);
      if (blockers[static_cast<std::size_t>(i)] == 0) {
        start_motion(i);
      } else {
        runs[static_cast<std::size_t>(i)].state = CellRobotState::WaitingForTarget;
        waiting |= std::uint32_t{1} << i;
      }
    }
    if (waiting == 0) return;
    // Waits that cannot end (robots waiting for each other's resting places, or for a robot that stays
    // where it is: done, without a program, or on its way but no closer to its target for
    // kStuckMovingS): one of them starts anyway, the one whose target keeps the most clearance to the
    // others' goals (the first in the order above of equals), so that it does not head for a place
    // another robot stands on. The clearance only sequences targets; the ssv rule and the guard keep the
    // robots apart on the way, as without it.
    std::uint32_t fixed = 0;
    for (int j = 0; j < n; ++j) {
      const Run& other = runs[static_cast<std::size_t>(j)];
      const bool stuck_moving = other.state == CellRobotState::Moving && other.no_progress_s >= kStuckMovingS;
      if (other.state == CellRobotState::Done || other.state == CellRobotState::NoProgram || stuck_moving)
        fixed |= std::uint32_t{1} << j;
    }
    const std::uint32_t stuck = endless_waits(blockers, waiting, fixed);
    int chosen = -1;
    for (int k = 0; k < count && stuck != 0; ++k) {
      const int i = order[static_cast<std::size_t>(k)];
      if ((stuck >> i & 1u) &&
          (chosen < 0 || closest[static_cast<std::size_t>(i)] > closest[static_cast<std::size_t>(chosen)]))
        chosen = i;
    }
    if (chosen >= 0) start_motion(chosen);
    return;
  }
  for (int i = 0; i < n; ++i) {
    const Run& run = runs[static_cast<std::size_t>(i)];
    if (run.ready && !table.pending(i)) table.request(i, motion_mask(i), planner.task_priority(i), cycle);
  }
  const std::uint32_t granted = table.grant();
  for (int i = 0; i < n; ++i)
    if (granted >> i & 1u) start_motion(i);
}

}  // namespace ssvplan
