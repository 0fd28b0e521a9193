// Bindings of the cell controller: robot programs (ProgramTarget, RobotProgram), the interference-zone
// interlock and its motion checks, and Cell (a Planner running programs), with a C++ run loop that logs
// what the scenario runner and the Gantt chart need.
#include <pybind11/stl.h>

#include <algorithm>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "bindings.hpp"
#include "run_log.hpp"
#include "ssvplan/cell.hpp"
#include "ssvplan/interference_zones.hpp"

namespace ssvplan::py {

namespace {

/// The robot index; else IndexOutOfRangeError naming it and the range (an int of any size).
int check_robot_index(const Cell& cell, const IntArg& robot) {
  if (!robot.fits() || robot.value < 0 || robot.value >= cell.robot_count())
    throw_index_error("robot: expected 0.." + std::to_string(cell.robot_count() - 1) + ", got " + robot.str());
  return robot.value;
}

std::vector<int> zone_list(std::uint32_t mask) {
  std::vector<int> out;
  for (int z = 0; z < kMaxZones; ++z)
    if (mask >> z & 1u) out.push_back(z);
  return out;
}

/// The Planner's per-cycle diagnostics cache (bound in planner.cpp) is stale after a cell cycle. Casting
/// the planner's address finds its Python object when one exists (else makes a new one, without a cache).
void drop_planner_cache(const pyb::object& self) {
  pyb::object planner = pyb::cast(&self.cast<Cell&>().planner(), pyb::return_value_policy::reference);
  pyb::dict planner_attributes = planner.attr("__dict__");
  if (planner_attributes.contains("_diagnostics_cache")) pyb::delattr(planner, "_diagnostics_cache");
}

const Obstacle& zone_box(const pyb::handle& zone) {
  const NamedObstacle& z = zone.cast<const NamedObstacle&>();
  if (z.shape.type != ObstacleType::Box) throw pyb::value_error("zone: expected an Obstacle.box");
  return z.shape;
}

}  // namespace

void bind_cell(pyb::module_& m) {
  pyb::class_<ProgramTarget>(m, "ProgramTarget", "One entry of a robot program.")
      .def(pyb::init([](const pyb::handle& joints, double dwell_s, const pyb::handle& attach, bool detach,
                        const pyb::handle& task_priority, double speed) {
             ProgramTarget t;
             const auto array = checked_array(joints, "joints", {-1});
             if (array.shape(0) > kMaxDof)  // before JointVector(n): its storage holds kMaxDof values
               throw pyb::value_error("joints: too many values (" + std::to_string(array.shape(0)) + ", at most " +
                                      std::to_string(kMaxDof) + ")");
             t.joints = JointVector(array.shape(0));
             for (pyb::ssize_t j = 0; j < array.shape(0); ++j) t.joints[j] = array.data()[j];
             if (!(std::isfinite(dwell_s) && dwell_s >= 0.0)) throw pyb::value_error("dwell_s: must be >= 0");
             if (!(speed > 0.0 && speed <= 1.0)) throw pyb::value_error("speed: must be in (0, 1]");
             t.dwell_s = dwell_s;
             t.speed = speed;
             t.detach = detach;
             if (!attach.is_none()) {
               if (!pyb::isinstance<pyb::sequence>(attach) || pyb::isinstance<pyb::str>(attach) ||
                   pyb::isinstance<pyb::bytes>(attach) || PyByteArray_Check(attach.ptr()) || pyb::len(attach) != 3)
                 throw pyb::value_error("attach: expected (p0, p1, radius), got " +
                                        pyb::repr(attach).cast<std::string>());
               const auto parts = pyb::reinterpret_borrow<pyb::sequence>(attach);
               if (!is_real_number(parts[2]))
                 throw pyb::value_error("attach: radius must be a number, got " +
                                        pyb::repr(parts[2]).cast<std::string>());
               const double radius = PyFloat_AsDouble(pyb::object(parts[2]).ptr());
               if (radius == -1.0 && PyErr_Occurred() != nullptr) {  // an int beyond the range of a double
                 PyErr_Clear();
                 throw pyb::value_error("attach: radius must be a number within the range of a float");
               }
               if (!(std::isfinite(radius) && radius > 0.0)) throw pyb::value_error("attach: radius must be > 0");
               t.attach = true;
               t.workpiece =
                   Capsule{checked_vector3(parts[0], "attach p0"), checked_vector3(parts[1], "attach p1"), radius};
             }
             if (t.attach && t.detach) throw pyb::value_error("attach and detach: give one of them");
             if (!task_priority.is_none()) {
               t.has_task_priority = true;
               IntArg priority;
               try {
                 priority = task_priority.cast<IntArg>();
               } catch (const pyb::cast_error&) {  // was a RuntimeError naming nothing
                 throw pyb::value_error("task_priority: expected an integer or None, got " +
                                        pyb::repr(task_priority).cast<std::string>());
               }
               t.task_priority = int32_from(priority, "task_priority");
             }
             return t;
           }),
           pyb::arg("joints"), pyb::kw_only(), pyb::arg("dwell_s") = 0.0, pyb::arg("attach") = pyb::none(),
           pyb::arg("detach") = false, pyb::arg("task_priority") = pyb::none(), pyb::arg("speed") = 1.0,
           "joints (rad); dwell_s at the target; attach = (p0, p1, radius): a workpiece capsule in the tool frame "
           "picked after the dwell (raises the task priority by 1 unless task_priority is given); detach: place it; "
           "speed (0, 1]: speed override of the motion to this target.")
      .def_property_readonly("joints", [](const ProgramTarget& t) { return Eigen::VectorXd(t.joints); })
      .def_readonly("dwell_s", &ProgramTarget::dwell_s)
      .def_readonly("attach", &ProgramTarget::attach)
      .def_readonly("detach", &ProgramTarget::detach)
      .def_readonly("speed", &ProgramTarget::speed)
      .def_property_readonly("task_priority", [](const ProgramTarget& t) -> pyb::object {
        if (t.has_task_priority) return pyb::object(pyb::int_(t.task_priority));
        return pyb::object(pyb::none());
      });

  pyb::class_<RobotProgram>(m, "RobotProgram", "A robot's program: targets run in order, `cycles` times.")
      .def(pyb::init([](std::vector<ProgramTarget> targets, const IntArg& cycles_arg) {
             const int cycles = int32_from(cycles_arg, "cycles");
             if (cycles < 1) throw pyb::value_error("cycles: must be >= 1");
             return RobotProgram{std::move(targets), cycles};
           }),
           pyb::arg("targets") = std::vector<ProgramTarget>{}, pyb::arg("cycles") = 1)
      .def_readonly("targets", &RobotProgram::targets)
      .def_readonly("cycles", &RobotProgram::cycles);

  m.def(
      "motion_touches_zone",
      [](const PyRobot& robot, const pyb::handle& q_from, const pyb::handle& q_to, const pyb::handle& zone,
         bool synchronized, double margin_m, const IntArg& max_evaluations) {
        const int n = robot.model.dof();
        const JointVector a = joint_vector_from(q_from, "q_from", n);
        const JointVector b = joint_vector_from(q_to, "q_to", n);
        const Obstacle& box = zone_box(zone);
        RobotData data(robot.model);
        MotionCheckOptions options;
        options.synchronized = synchronized;
        options.margin_m = margin_m;
        options.max_evaluations = int32_from(max_evaluations, "max_evaluations");
        return motion_touches_zone(robot.model, data, a, b, box, options).touches;
      },
      pyb::arg("model"), pyb::arg("q_from"), pyb::arg("q_to"), pyb::arg("zone"), pyb::kw_only(),
      pyb::arg("synchronized") = false, pyb::arg("margin_m") = 0.0, pyb::arg("max_evaluations") = 48,
      "Whether a rest-to-rest motion q_from -> q_to (straight in joint space) can bring a capsule of the robot "
      "within margin_m of the zone (an Obstacle.box), proven over the whole motion; True when not proven.");
  m.def(
      "motion_capsule_bounds",
      [](const PyRobot& robot, const pyb::handle& q_from, const pyb::handle& q_to, bool synchronized,
         const IntArg& pieces_arg) {
        const int n = robot.model.dof();
        const JointVector a = joint_vector_from(q_from, "q_from", n);
        const JointVector b = joint_vector_from(q_to, "q_to", n);
        const int pieces = int32_from(pieces_arg, "pieces");
        if (pieces < 1) throw pyb::value_error("pieces: must be >= 1");
        RobotData data(robot.model);
        Eigen::Matrix<double, 3, kMaxCapsules> lower, upper;
        motion_capsule_bounds(robot.model, data, a, b, synchronized, pieces, 1e-6, lower, upper);
        const int c = robot.model.capsule_count();
        Eigen::MatrixXd lo = lower.leftCols(c).transpose(), hi = upper.leftCols(c).transpose();
        return pyb::make_tuple(lo, hi);
      },
      pyb::arg("model"), pyb::arg("q_from"), pyb::arg("q_to"), pyb::kw_only(), pyb::arg("synchronized") = false,
      pyb::arg("pieces") = 8,
      "World axis-aligned bounds (lower, upper), each (capsules, 3), of every capsule over a rest-to-rest motion "
      "q_from -> q_to (radius included): from `pieces` sub-segments when synchronized, else the whole joint box.");

  pyb::class_<Cell>(m, "Cell", "A Planner whose robots run programs, with an optional interference-zone interlock.",
                    pyb::dynamic_attr())
      .def(pyb::init([](const std::vector<PlannerRobot>& robots, const PlannerSettings& settings,
                        const std::vector<NamedObstacle>& obstacles, std::vector<RobotProgram> programs,
                        const std::vector<NamedObstacle>& zones, bool interlock, double zone_margin_m) {
             std::vector<InterferenceZone> z;
             for (const NamedObstacle& o : zones) z.push_back(InterferenceZone{o.name, o.shape});
             CellSettings s;
             s.interlock = interlock;
             s.zone_margin_m = zone_margin_m;
             try {
               return std::make_unique<Cell>(Planner(robots, settings, obstacles), std::move(programs), std::move(z),
                                             s);
             } catch (const std::invalid_argument& error) {
               throw pyb::value_error(error.what());
             }
           }),
           pyb::arg("robots"), pyb::arg("settings") = PlannerSettings{},
           pyb::arg("obstacles") = std::vector<NamedObstacle>{}, pyb::kw_only(),
           pyb::arg("programs") = std::vector<RobotProgram>{}, pyb::arg("zones") = std::vector<NamedObstacle>{},
           pyb::arg("interlock") = false, pyb::arg("zone_margin_m") = 0.0,
           "robots, settings, obstacles: as Planner; programs: one RobotProgram per robot (an empty one: the robot "
           "keeps its goal); zones: Obstacle.box shapes; interlock: the interference-zone interlock (mode none, no "
           "guard); zone_margin_m: a capsule this close to a zone is inside it. ValueError names robot, entry, field.")
      .def_property_readonly(
          "planner", [](Cell& c) -> Planner& { return c.planner(); }, pyb::return_value_policy::reference_internal,
          "The Planner the cell drives (live changes and accessors; do not set goals behind the programs' back).")
      .def(
          "step",
          [](const pyb::object& self) {
            drop_planner_cache(self);
            return self.cast<Cell&>().step();
          },
          "One cycle with ideal tracking: the planner's cycle, then the programs and the interlock.")
      .def_property_readonly("robot_count", &Cell::robot_count)
      .def_property_readonly("zone_count", &Cell::zone_count)
      .def_property_readonly("finished", &Cell::finished, "Every program done (robots without one: at their goal).")
      .def_property_readonly("time_s", &Cell::time_s)
      .def(
          "zone_holder",
          [](const Cell& c, const IntArg& zone) {
            if (!zone.fits() || zone.value < 0 || zone.value >= c.zone_count())
              throw_index_error("zone: index " + zone.str() + " out of range (cell has " +
                                std::to_string(c.zone_count()) + " zones)");
            return c.zone_holder(zone.value);
          },
          pyb::arg("zone"), "The robot holding the zone, -1 if free.")
      .def(
          "zones_held",
          [](const Cell& c, const IntArg& robot_arg) {
            const int robot = check_robot_index(c, robot_arg);
            return zone_list(c.zones_held(robot));
          },
          pyb::arg("robot"))
      .def(
          "motion_zones",
          [](const Cell& c, const IntArg& robot_arg, const IntArg& target, bool first_cycle) {
            const int robot = check_robot_index(c, robot_arg);
            if (!target.fits() || target.value < 0 || target.value >= c.target_count(robot))
              throw_index_error("target: index " + target.str() + " out of range (robot " + std::to_string(robot) +
                                " has " + std::to_string(c.target_count(robot)) + " program targets)");
            return zone_list(c.motion_zones(robot, target.value, first_cycle));
          },
          pyb::arg("robot"), pyb::arg("target"), pyb::arg("first_cycle") = false,
          "Zones the motion to `target` can touch (interlock only).")
      .def(
          "state",
          [](const Cell& c, const IntArg& robot_arg) {
            const int robot = check_robot_index(c, robot_arg);
            return std::string(to_string(c.state(robot)));
          },
          pyb::arg("robot"), "moving, dwelling, waiting_for_zone, waiting_for_target, done or no_program.")
      .def(
          "target_count",
          [](const Cell& c, const IntArg& robot_arg) {
            const int robot = check_robot_index(c, robot_arg);
            return c.target_count(robot);
          },
          pyb::arg("robot"), "Targets in the robot's program (0 without a program).")
      .def(
          "has_program",
          [](const Cell& c, const IntArg& robot_arg) {
            const int robot = check_robot_index(c, robot_arg);
            return c.has_program(robot);
          },
          pyb::arg("robot"))
      .def(
          "target_index",
          [](const Cell& c, const IntArg& robot_arg) {
            const int robot = check_robot_index(c, robot_arg);
            return c.target_index(robot);
          },
          pyb::arg("robot"))
      .def(
          "cycles_completed",
          [](const Cell& c, const IntArg& robot_arg) {
            const int robot = check_robot_index(c, robot_arg);
            return c.cycles_completed(robot);
          },
          pyb::arg("robot"))
      .def(
          "program_completed",
          [](const Cell& c, const IntArg& robot_arg) {
            const int robot = check_robot_index(c, robot_arg);
            return c.program_completed(robot);
          },
          pyb::arg("robot"))
      .def(
          "waiting_s",
          [](const Cell& c, const IntArg& robot_arg) {
            const int robot = check_robot_index(c, robot_arg);
            return c.waiting_s(robot);
          },
          pyb::arg("robot"), "Time waiting for a zone plus time held by the planner on the way (s).")
      .def(
          "zone_waiting_s",
          [](const Cell& c, const IntArg& robot_arg) {
            const int robot = check_robot_index(c, robot_arg);
            return c.zone_waiting_s(robot);
          },
          pyb::arg("robot"))
      .def(
          "cycle_end_times_s",
          [](const Cell& c, const IntArg& robot_arg) {
            const int robot = check_robot_index(c, robot_arg);
            return c.cycle_end_times_s(robot);
          },
          pyb::arg("robot"), "Simulated time at which each completed program cycle ended (s).")
      .def(
          "run",
          [](const pyb::object& self, const IntArg& max_cycles_arg, bool stop_when_finished, bool pair_clearances) {
            Cell& cell = self.cast<Cell&>();
            drop_planner_cache(self);
            const int max_cycles = int32_from(max_cycles_arg, "max_cycles");
            if (max_cycles < 0) throw pyb::value_error("max_cycles: must be >= 0");
            Planner& p = cell.planner();
            const int robots = p.robot_count();
            const int zones = cell.zone_count();
            RunLog log(p, pair_clearances, /*pad_tool=*/true);
            std::vector<int> cell_state, target, holder, priority;
            std::vector<double> tool;  // per state and robot: the tool capsule in the flange frame, NaN if none
            // Its own kinematics: the planner's are those of the cycle's commanded positions.
            std::vector<RobotData> data;
            for (int i = 0; i < robots; ++i) data.emplace_back(p.model(i));
            const auto data_of = [&](int i) -> const RobotData& { return data[static_cast<std::size_t>(i)]; };
            const auto record = [&](double time_s) {
              for (int i = 0; i < robots; ++i) {
                forward_kinematics(p.model(i), data[static_cast<std::size_t>(i)], p.position(i));
                cell_state.push_back(static_cast<int>(cell.state(i)));
                target.push_back(cell.target_index(i));
                priority.push_back(p.task_priority(i));
                const RobotModel& model = p.model(i);
                const bool has_tool = model.has_tool_capsule();
                const Capsule c = has_tool ? model.capsule_local(model.link_capsule_count()) : Capsule{};
                const double nan = std::numeric_limits<double>::quiet_NaN();
                for (int a = 0; a < 3; ++a) tool.push_back(has_tool ? c.p0[a] : nan);
                for (int a = 0; a < 3; ++a) tool.push_back(has_tool ? c.p1[a] : nan);
                tool.push_back(has_tool ? c.radius : nan);
              }
              for (int z = 0; z < zones; ++z) holder.push_back(cell.zone_holder(z));
              log.record_state(p, data_of, time_s);
            };
            {
              pyb::gil_scoped_release release;
              record(p.diagnostics().time_s);
              for (int c = 0; c < max_cycles; ++c) {
                const PlannerStatus st = cell.step();
                log.record_cycle(st, p.diagnostics());
                if (st == PlannerStatus::ErrorInvalidInput) break;
                record(p.diagnostics().time_s);
                if (stop_when_finished && cell.finished()) break;
              }
            }
            const pyb::ssize_t states = log.states();
            const pyb::ssize_t r = robots;
            pyb::dict out = log.to_dict();
            out["cell_state"] = to_array<int>(cell_state, {states, r});
            out["target"] = to_array<int>(target, {states, r});
            out["task_priority"] = to_array<int>(priority, {states, r});
            out["zone_holder"] = to_array<int>(holder, {states, static_cast<pyb::ssize_t>(zones)});
            out["tool_capsule"] = to_array<double>(tool, {states, r, 7});
            return out;
          },
          pyb::arg("max_cycles"), pyb::arg("stop_when_finished") = true, pyb::arg("pair_clearances") = true,
          "Runs up to max_cycles cell cycles in C++ and returns the log as Planner.run does (t, q, qd, qdd, tcp, "
          "min_clearance, at_goal, step_time_s, guard_evaluations, status, robot_status, "
          "yielded/modified/waiting/braking, "
          "pair_clearances (per robot pair (K, na, nb), the tool slot NaN while empty; (0, na, nb) without "
          "pair_clearances), obstacle_clearance, obstacle_pair) plus per state cell_state (CellRobotState codes: 0 "
          "moving, 1 dwelling, 2 waiting_for_zone, 3 done, 4 no_program, 5 waiting_for_target), target, task_priority "
          "(K, robots), "
          "tool_capsule (K, robots, 7: p0, p1 in the flange frame and the radius, NaN without a tool; the "
          "workpiece while one is held) and zone_holder (K, zones; -1 free). Stops when every program is done "
          "(stop_when_finished).");
}

}  // namespace ssvplan::py
