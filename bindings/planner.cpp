// Python bindings of the planner: PlannerRobot, PlannerSettings and Planner.
#include <pybind11/stl.h>

#include <algorithm>
#include <cstdint>
#include <limits>

#include <stdexcept>
#include <string>
#include <vector>

#include "bindings.hpp"
#include "ssvplan/planner.hpp"

namespace ssvplan::py {

namespace {

PlannerMode mode_from(const std::string& name) {
  if (name == "ssv") return PlannerMode::Ssv;
  if (name == "none") return PlannerMode::None;
  if (name == "zone_blocking") return PlannerMode::ZoneBlocking;
  if (name == "stop_and_wait") return PlannerMode::StopAndWait;
  throw pyb::value_error("mode: expected one of 'ssv', 'none', 'zone_blocking', 'stop_and_wait', got '" + name + "'");
}

PriorityRule rule_from(const std::string& name) {
  if (name == "task_then_goal") return PriorityRule::TaskThenGoalDistance;
  if (name == "fixed") return PriorityRule::Fixed;
  if (name == "task_then_blocking") return PriorityRule::TaskThenGoalBlockingThenGoalDistance;
  throw pyb::value_error("priority_rule: expected 'task_then_goal', 'task_then_blocking' or 'fixed', got '" +
                         name + "'");
}

const char* rule_name(PriorityRule rule) {
  switch (rule) {
    case PriorityRule::Fixed: return "fixed";
    case PriorityRule::TaskThenGoalBlockingThenGoalDistance: return "task_then_blocking";
    case PriorityRule::TaskThenGoalDistance: break;
  }
  return "task_then_goal";
}

JointVector joint_vector(const pyb::handle& value, const char* name, int expected) {
  if (value.is_none()) return JointVector{};
  return joint_vector_from(value, name, expected);
}

JointVector limit_vector(const pyb::handle& value, const char* name, int expected) {
  if (value.is_none()) return JointVector{};
  if (pyb::isinstance<pyb::float_>(value) || pyb::isinstance<pyb::int_>(value)) {
    const double v = value.cast<double>();
    return JointVector::Constant(expected, v);
  }
  return joint_vector(value, name, expected);
}

Eigen::VectorXd to_numpy(const JointVector& v) { return Eigen::VectorXd(v); }

void check_robot(const Planner& planner, int robot) {
  if (robot < 0 || robot >= planner.robot_count())
    throw pyb::index_error("robot: index " + std::to_string(robot) + " out of range (planner has " +
                           std::to_string(planner.robot_count()) + " robots)");
}

pyb::dict pair_dict(const Planner& planner, const PairDiagnostics& p) {
  pyb::dict d;
  d["robots"] = pyb::make_tuple(p.robot_a, p.robot_b);
  d["clearance_m"] = p.clearance_m;
  const auto capsule_name = [&](int robot, int capsule) -> pyb::object {
    if (capsule < 0) return pyb::none();
    return pyb::str(planner.model(robot).capsule_name(capsule));
  };
  d["capsules"] = pyb::make_tuple(capsule_name(p.robot_a, p.capsule_a), capsule_name(p.robot_b, p.capsule_b));
  d["conflict"] = p.conflict;
  d["both_modify"] = p.both_modify;
  d["predicted_clearance_m"] = p.predicted_clearance_m;
  d["lookahead_clearance_m"] = p.lookahead_clearance_m;
  d["point_a"] = Eigen::Vector3d(p.point_a);
  d["point_b"] = Eigen::Vector3d(p.point_b);
  d["direction"] = Eigen::Vector3d(p.direction);
  return d;
}

pyb::dict robot_dict(const RobotDiagnostics& r) {
  pyb::dict d;
  d["rank"] = r.rank;
  d["yielded"] = r.yielded;
  d["modified"] = r.modified;
  d["waiting"] = r.waiting;
  d["holds_zone"] = r.holds_zone;
  d["at_goal"] = r.at_goal;
  d["boosted"] = r.boosted;
  d["braking"] = r.braking;
  d["stalled_s"] = r.stalled_s;
  d["ik_status"] = to_string(r.ik_status);
  d["ik_iterations"] = r.ik_iterations;
  d["filter_status"] = to_string(r.filter_status);
  d["goal_distance_m"] = r.goal_distance_m;
  d["goal_blocking_m"] = r.goal_blocking_m;
  d["via_point"] = Eigen::Vector3d(r.via_point);
  return d;
}

}  // namespace

void bind_planner(pyb::module_& m) {
  pyb::class_<PlannerRobot>(m, "PlannerRobot", "One robot handed to the Planner (setup).")
      .def(pyb::init([](const PyRobot& robot, const pyb::handle& start, const pyb::handle& goal,
                        const pyb::handle& v_max, const pyb::handle& a_max, int task_priority,
                        const std::string& name) {
             PlannerRobot r{name, robot.model, {}, {}, {}, {}, task_priority};
             const int n = robot.model.dof();
             r.start = joint_vector(start, "start", n);
             r.goal = joint_vector(goal, "goal", n);
             if (r.start.size() == 0) throw pyb::value_error("start: a joint vector is required");
             if (r.goal.size() == 0) throw pyb::value_error("goal: a joint vector is required");
             r.v_max = limit_vector(v_max, "v_max", n);
             r.a_max = limit_vector(a_max, "a_max", n);
             return r;
           }),
           pyb::arg("model"), pyb::arg("start"), pyb::arg("goal"), pyb::arg("v_max") = pyb::none(),
           pyb::arg("a_max") = pyb::none(), pyb::arg("task_priority") = 0, pyb::arg("name") = "",
           "model: RobotModel (copied); start, goal: joint vectors (rad); v_max (rad/s), a_max (rad/s^2): "
           "a float for every joint or one value per joint, None = the model's; task_priority: larger = "
           "more important (e.g. 1 while holding a workpiece).")
      .def_readonly("name", &PlannerRobot::name)
      .def_readonly("task_priority", &PlannerRobot::task_priority)
      .def_property_readonly("start", [](const PlannerRobot& r) { return to_numpy(r.start); })
      .def_property_readonly("goal", [](const PlannerRobot& r) { return to_numpy(r.goal); });

  pyb::class_<PlannerSettings>(m, "PlannerSettings", "Settings of the Planner (SI units).")
      .def(pyb::init([](double cycle_time_s, const std::string& mode, double activation_margin_m, double via_gain,
                        double lookahead_s, double max_via_length_m, double deadlock_swap_s, double slide_length_m, bool guard, double guard_margin_m,
                        int guard_max_evaluations, bool synchronized, bool predict_both_modify, const std::string& priority_rule,
                        const std::vector<int>& fixed_order, const pyb::handle& zone_min,
                        const pyb::handle& zone_max, int ik_max_iterations) {
             PlannerSettings s;
             s.cycle_time_s = cycle_time_s;
             s.mode = mode_from(mode);
             s.activation_margin_m = activation_margin_m;
             s.via_gain = via_gain;
             s.lookahead_s = lookahead_s;
             s.max_via_length_m = max_via_length_m;
             s.deadlock_swap_s = deadlock_swap_s;
             s.slide_length_m = slide_length_m;
             s.guard = guard;
             s.guard_margin_m = guard_margin_m;
             s.guard_max_evaluations = guard_max_evaluations;
             s.synchronized = synchronized;
             s.predict_both_modify = predict_both_modify;
             s.priority_rule = rule_from(priority_rule);
             s.fixed_order = fixed_order;
             if (!zone_min.is_none()) s.zone.min = checked_vector3(zone_min, "zone_min");
             if (!zone_max.is_none()) s.zone.max = checked_vector3(zone_max, "zone_max");
             s.ik.max_iterations = ik_max_iterations;
             return s;
           }),
           pyb::kw_only(), pyb::arg("cycle_time_s") = 0.004, pyb::arg("mode") = "ssv",
           pyb::arg("activation_margin_m") = 0.0, pyb::arg("via_gain") = 1.5, pyb::arg("lookahead_s") = 0.0,
           pyb::arg("max_via_length_m") = std::numeric_limits<double>::infinity(), pyb::arg("deadlock_swap_s") = 0.0,
           pyb::arg("slide_length_m") = 0.0,
           pyb::arg("guard") = false, pyb::arg("guard_margin_m") = PlannerSettings{}.guard_margin_m,
           pyb::arg("guard_max_evaluations") = PlannerSettings{}.guard_max_evaluations,
           pyb::arg("synchronized") = false,
           pyb::arg("predict_both_modify") = true, pyb::arg("priority_rule") = "task_then_goal",
           pyb::arg("fixed_order") = std::vector<int>{}, pyb::arg("zone_min") = pyb::none(),
           pyb::arg("zone_max") = pyb::none(), pyb::arg("ik_max_iterations") = PlannerSettings{}.ik.max_iterations)
      .def_readonly("cycle_time_s", &PlannerSettings::cycle_time_s)
      .def_property_readonly("mode", [](const PlannerSettings& s) { return to_string(s.mode); })
      .def_readonly("activation_margin_m", &PlannerSettings::activation_margin_m)
      .def_readonly("via_gain", &PlannerSettings::via_gain)
      .def_readonly("lookahead_s", &PlannerSettings::lookahead_s)
      .def_readonly("max_via_length_m", &PlannerSettings::max_via_length_m)
      .def_readonly("deadlock_swap_s", &PlannerSettings::deadlock_swap_s)
      .def_readonly("slide_length_m", &PlannerSettings::slide_length_m)
      .def_readonly("guard", &PlannerSettings::guard)
      .def_readonly("guard_margin_m", &PlannerSettings::guard_margin_m)
      .def_readonly("guard_max_evaluations", &PlannerSettings::guard_max_evaluations)
      .def_readonly("synchronized", &PlannerSettings::synchronized)
      .def_readonly("predict_both_modify", &PlannerSettings::predict_both_modify)
      .def_property_readonly("priority_rule", [](const PlannerSettings& s) { return rule_name(s.priority_rule); })
      .def_readonly("fixed_order", &PlannerSettings::fixed_order);

  pyb::class_<Planner>(m, "Planner",
                       "The paper's dynamic motion planner: step() runs one control cycle (ideal tracking).")
      .def(pyb::init([](const std::vector<PlannerRobot>& robots, const PlannerSettings& settings) {
             try {
               return std::make_unique<Planner>(robots, settings);
             } catch (const std::invalid_argument& error) {
               throw pyb::value_error(error.what());
             }
           }),
           pyb::arg("robots"), pyb::arg("settings") = PlannerSettings{})
      .def("step", [](Planner& p) { return std::string(to_string(p.step())); },
           "One control cycle; returns 'ok', 'avoiding', 'ik_failed', 'finished' or 'invalid_input'.")
      .def("reset", &Planner::reset, "Back to the start configurations at rest.")
      .def("set_goal",
           [](Planner& p, int robot, const pyb::handle& goal) {
             check_robot(p, robot);
             const JointVector q = joint_vector(goal, "goal", p.model(robot).dof());
             if (p.set_goal(robot, q) != PlannerStatus::Ok)
               throw pyb::value_error("goal: outside the joint limits of robot " + std::to_string(robot));
           },
           pyb::arg("robot"), pyb::arg("goal"))
      .def_property_readonly("robot_count", &Planner::robot_count)
      .def_property_readonly("pair_count", &Planner::pair_count)
      .def_property_readonly("robot_names",
                             [](const Planner& p) {
                               std::vector<std::string> names;
                               for (int i = 0; i < p.robot_count(); ++i) names.push_back(p.robot_name(i));
                               return names;
                             })
      .def_property_readonly("pairs",
                             [](const Planner& p) {
                               std::vector<std::pair<int, int>> pairs;
                               for (int i = 0; i < p.robot_count(); ++i)
                                 for (int j = i + 1; j < p.robot_count(); ++j) pairs.emplace_back(i, j);
                               return pairs;
                             })
      .def("position", [](const Planner& p, int i) { check_robot(p, i); return to_numpy(p.position(i)); }, pyb::arg("robot"))
      .def("velocity", [](const Planner& p, int i) { check_robot(p, i); return to_numpy(p.velocity(i)); }, pyb::arg("robot"))
      .def("acceleration", [](const Planner& p, int i) { check_robot(p, i); return to_numpy(p.acceleration(i)); }, pyb::arg("robot"))
      .def("reference", [](const Planner& p, int i) { check_robot(p, i); return to_numpy(p.reference(i)); }, pyb::arg("robot"))
      .def("goal", [](const Planner& p, int i) { check_robot(p, i); return to_numpy(p.goal(i)); }, pyb::arg("robot"))
      .def("v_max", [](const Planner& p, int i) { check_robot(p, i); return to_numpy(p.v_max(i)); }, pyb::arg("robot"))
      .def("a_max", [](const Planner& p, int i) { check_robot(p, i); return to_numpy(p.a_max(i)); }, pyb::arg("robot"))
      .def("model", [](const Planner& p, int i) { check_robot(p, i); return PyRobot(p.model(i)); }, pyb::arg("robot"),
           "A copy of robot i's model.")
      .def("update_kinematics", &Planner::update_kinematics,
           "Recompute FK for the current commanded state (tool_pose/capsules then describe it).")
      .def("tool_pose",
           [](const Planner& p, int i) {
             check_robot(p, i);
             return Eigen::Matrix4d(p.data(i).tool_pose().matrix());
           },
           pyb::arg("robot"), "4x4 world tool pose at the last kinematics update.")
      .def("capsules",
           [](const Planner& p, int i) {
             check_robot(p, i);
             const RobotData& d = p.data(i);
             const int n = d.capsule_count();
             pyb::array_t<double> segments({n, 2, 3});
             pyb::array_t<double> radii(n);
             auto s = segments.mutable_unchecked<3>();
             auto r = radii.mutable_unchecked<1>();
             for (int k = 0; k < n; ++k) {
               for (int c = 0; c < 3; ++c) {
                 s(k, 0, c) = d.capsules()[k].p0[c];
                 s(k, 1, c) = d.capsules()[k].p1[c];
               }
               r(k) = d.capsules()[k].radius;
             }
             return pyb::make_tuple(segments, radii);
           },
           pyb::arg("robot"), "World capsules (segments (m, 2, 3), radii (m,)) at the last kinematics update.")
      .def("checked_capsule_names",
           [](const Planner& p, int i) {
             check_robot(p, i);
             std::vector<std::string> names;
             const RobotData& d = p.data(i);
             for (int k = 0; k < d.checked_capsule_count(); ++k)
               names.push_back(p.model(i).capsule_name(d.checked_capsule_index(k)));
             return names;
           },
           pyb::arg("robot"))
      .def("pair_clearances",
           [](const Planner& p, int pair) {
             if (pair < 0 || pair >= p.pair_count()) throw pyb::index_error("pair: index out of range");
             const PairDiagnostics& pd = p.diagnostics().pairs[static_cast<std::size_t>(pair)];
             const int na = p.data(pd.robot_a).checked_capsule_count();
             const int nb = p.data(pd.robot_b).checked_capsule_count();
             pyb::array_t<double> out({na, nb});
             auto o = out.mutable_unchecked<2>();
             const double* values = p.pair_clearances(pair);
             for (int a = 0; a < na; ++a)
               for (int b = 0; b < nb; ++b) o(a, b) = values[a * nb + b];
             return out;
           },
           pyb::arg("pair"),
           "Clearance (m) of every checked capsule pair of robot pair `pair` in the last cycle (na, nb).")
      .def(
          "run",
          [](Planner& p, int max_cycles, bool stop_when_finished) {
            if (max_cycles < 0) throw pyb::value_error("max_cycles: must be >= 0, got " + std::to_string(max_cycles));
            const int robots = p.robot_count();
            int dof = 0;
            for (int i = 0; i < robots; ++i) dof = std::max(dof, p.model(i).dof());
            std::vector<double> t, q, qd, qdd, tcp, min_clear, step_time;
            std::vector<std::uint8_t> at_goal, yielded, modified, waiting, braking;
            std::vector<int> status;
            std::vector<std::vector<double>> pairs(static_cast<std::size_t>(p.pair_count()));
            std::vector<std::pair<int, int>> pair_shape;
            for (int a = 0; a < robots; ++a)
              for (int b = a + 1; b < robots; ++b)
                pair_shape.emplace_back(p.data(a).checked_capsule_count(), p.data(b).checked_capsule_count());
            const auto record_state = [&](double time_s) {
              p.update_kinematics();
              t.push_back(time_s);
              for (int i = 0; i < robots; ++i) {
                const int n = p.model(i).dof();
                for (int j = 0; j < dof; ++j) {
                  q.push_back(j < n ? p.position(i)[j] : 0.0);
                  qd.push_back(j < n ? p.velocity(i)[j] : 0.0);
                  qdd.push_back(j < n ? p.acceleration(i)[j] : 0.0);
                }
                const Eigen::Vector3d x = p.data(i).tool_pose().translation();
                tcp.insert(tcp.end(), {x.x(), x.y(), x.z()});
              }
            };
            const auto record_clearances = [&]() {
              double best = std::numeric_limits<double>::infinity();
              int k = 0;
              for (int a = 0; a < robots; ++a)
                for (int b = a + 1; b < robots; ++b, ++k) {
                  const RobotData& da = p.data(a);
                  const RobotData& db = p.data(b);
                  const auto [na, nb] = pair_shape[static_cast<std::size_t>(k)];
                  for (int x = 0; x < na; ++x)
                    for (int y = 0; y < nb; ++y) {
                      const double c = capsule_clearance(da.checked_capsules()[x], db.checked_capsules()[y]).clearance;
                      pairs[static_cast<std::size_t>(k)].push_back(c);
                      best = std::min(best, c);
                    }
                }
              min_clear.push_back(best);
            };
            {
              pyb::gil_scoped_release release;
              record_state(p.diagnostics().time_s);
              record_clearances();
              for (int i = 0; i < robots; ++i) at_goal.push_back(0);
              for (int cycle = 0; cycle < max_cycles; ++cycle) {
                const PlannerStatus st = p.step();
                const CycleDiagnostics& d = p.diagnostics();
                status.push_back(static_cast<int>(st));
                step_time.push_back(d.step_time_s);
                for (int i = 0; i < robots; ++i) {
                  const RobotDiagnostics& rd = d.robots[static_cast<std::size_t>(i)];
                  yielded.push_back(rd.yielded);
                  modified.push_back(rd.modified);
                  waiting.push_back(rd.waiting);
                  braking.push_back(rd.braking);
                  at_goal.push_back(rd.at_goal);
                }
                if (st == PlannerStatus::ErrorInvalidInput) break;
                record_state(d.time_s);
                record_clearances();
                if (stop_when_finished && st == PlannerStatus::Finished) break;
              }
            }
            const pyb::ssize_t states = static_cast<pyb::ssize_t>(t.size());
            const pyb::ssize_t cycles = static_cast<pyb::ssize_t>(status.size());
            const auto array = [](std::vector<double>& v, std::vector<pyb::ssize_t> shape) {
              pyb::array_t<double> out(shape);
              std::copy(v.begin(), v.end(), out.mutable_data());
              return out;
            };
            const auto flags = [](std::vector<std::uint8_t>& v, std::vector<pyb::ssize_t> shape) {
              pyb::array_t<bool> out(shape);
              bool* o = out.mutable_data();
              for (std::size_t i = 0; i < v.size(); ++i) o[i] = v[i] != 0;
              return out;
            };
            pyb::dict out;
            out["t"] = array(t, {states});
            out["q"] = array(q, {states, robots, dof});
            out["qd"] = array(qd, {states, robots, dof});
            out["qdd"] = array(qdd, {states, robots, dof});
            out["tcp"] = array(tcp, {states, robots, 3});
            out["min_clearance"] = array(min_clear, {states});
            out["step_time_s"] = array(step_time, {cycles});
            out["at_goal"] = flags(at_goal, {states, robots});
            out["yielded"] = flags(yielded, {cycles, robots});
            out["modified"] = flags(modified, {cycles, robots});
            out["waiting"] = flags(waiting, {cycles, robots});
            out["braking"] = flags(braking, {cycles, robots});
            pyb::array_t<int> status_array(cycles);
            std::copy(status.begin(), status.end(), status_array.mutable_data());
            out["status"] = status_array;
            pyb::list pair_list;
            for (std::size_t k = 0; k < pairs.size(); ++k)
              pair_list.append(array(pairs[k], {states, pair_shape[k].first, pair_shape[k].second}));
            out["pair_clearances"] = pair_list;
            return out;
          },
          pyb::arg("max_cycles"), pyb::arg("stop_when_finished") = true,
          "Runs up to max_cycles cycles in C++ and returns the log as numpy arrays: t (K,), q/qd/qdd "
          "(K, robots, dof), tcp (K, robots, 3), min_clearance (K,), at_goal (K, robots), per cycle "
          "step_time_s, status (codes), yielded/modified/waiting/braking (cycles, robots), and pair_clearances "
          "(per robot pair (K, na, nb), checked capsules). State k is the one after k cycles.")
      .def_property_readonly(
          "diagnostics",
          [](const Planner& p) {
            const CycleDiagnostics& c = p.diagnostics();
            pyb::dict d;
            d["cycle"] = c.cycle;
            d["time_s"] = c.time_s;
            d["status"] = to_string(c.status);
            d["min_clearance_m"] = c.min_clearance_m;
            d["step_time_s"] = c.step_time_s;
            d["guard_evaluations"] = c.guard_evaluations;
            pyb::list pairs, robots;
            for (int k = 0; k < c.pair_count; ++k) pairs.append(pair_dict(p, c.pairs[static_cast<std::size_t>(k)]));
            for (int k = 0; k < c.robot_count; ++k) robots.append(robot_dict(c.robots[static_cast<std::size_t>(k)]));
            d["pairs"] = pairs;
            d["robots"] = robots;
            return d;
          },
          "The last cycle: status, clearances per robot pair, who yielded, ranks, IK and filter status, step time.");
}

}  // namespace ssvplan::py
