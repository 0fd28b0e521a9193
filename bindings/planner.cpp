// Python bindings of the planner: PlannerRobot, PlannerSettings and Planner.
#include <pybind11/native_enum.h>
#include <pybind11/stl.h>

#include <cmath>
#include <functional>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <limits>

#include <stdexcept>
#include <string>
#include <vector>

#include "bindings.hpp"
#include "run_log.hpp"
#include "ssvplan/planner.hpp"
#include "ssvplan/solve_ik.hpp"

namespace ssvplan::py {
namespace {  // internal linkage, as pybind11's own types (hidden visibility): Typed holds a pyb::object

/// A Python object returned as it is, with the type hint Hint::name in the signature (pybind11 writes
/// `object` for a plain pyb::object), so that pybind11-stubgen's stubs say what it is.
template <class Hint>
struct Typed {
  pyb::object value;
};

struct FloatHint {
  static constexpr auto name = pyb::detail::const_name("float");
};
struct BoolHint {
  static constexpr auto name = pyb::detail::const_name("bool");
};
struct IntHint {
  static constexpr auto name = pyb::detail::const_name("int");
};
struct ArrayHint {
  static constexpr auto name = pyb::detail::const_name("numpy.typing.NDArray[numpy.float64]");
};
struct FloatOrArrayHint {
  static constexpr auto name = pyb::detail::const_name("float | numpy.typing.NDArray[numpy.float64]");
};
struct ModeHint {
  static constexpr auto name =
      pyb::detail::const_name("typing.Literal['ssv', 'none', 'zone_blocking', 'stop_and_wait']");
};
struct PriorityRuleHint {
  static constexpr auto name =
      pyb::detail::const_name("typing.Literal['task_then_goal', 'task_then_blocking', 'fixed']");
};
struct StrategyHint {
  static constexpr auto name = pyb::detail::const_name("typing.Literal['rollouts', 'ompl', 'best']");
};
struct ArrayLikeHint {
  static constexpr auto name = pyb::detail::const_name("numpy.typing.ArrayLike");
};
struct FloatOrArrayLikeHint {
  static constexpr auto name = pyb::detail::const_name("float | numpy.typing.ArrayLike");
};
struct IntSequenceHint {
  static constexpr auto name = pyb::detail::const_name("collections.abc.Sequence[int]");
};
struct IntListHint {
  static constexpr auto name = pyb::detail::const_name("list[int]");
};
struct CycleDiagnosticsHint {
  static constexpr auto name = pyb::detail::const_name("ssvplan.diagnostics.CycleDiagnostics");
};

}  // namespace
}  // namespace ssvplan::py

namespace pybind11::detail {
template <class Hint>
struct type_caster<ssvplan::py::Typed<Hint>> {
  PYBIND11_TYPE_CASTER(ssvplan::py::Typed<Hint>, Hint::name);
  // Any object loads (the function checks it and raises ValueError naming the argument).
  bool load(handle source, bool) {
    value.value = reinterpret_borrow<object>(source);
    return true;
  }
  static handle cast(const ssvplan::py::Typed<Hint>& typed, return_value_policy, handle) {
    return typed.value.inc_ref();
  }
};
}  // namespace pybind11::detail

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
  throw pyb::value_error("priority_rule: expected 'task_then_goal', 'task_then_blocking' or 'fixed', got '" + name +
                         "'");
}

const char* rule_name(PriorityRule rule) {
  switch (rule) {
    case PriorityRule::Fixed: return "fixed";
    case PriorityRule::TaskThenGoalBlockingThenGoalDistance: return "task_then_blocking";
    case PriorityRule::TaskThenGoalDistance: break;
  }
  return "task_then_goal";
}

CoordinationStrategy strategy_from(const std::string& name) {
  if (name == "rollouts") return CoordinationStrategy::Rollouts;
  if (name == "ompl") return CoordinationStrategy::Ompl;
  if (name == "best") return CoordinationStrategy::Best;
  throw pyb::value_error("coordination_strategy: expected 'rollouts', 'ompl' or 'best', got '" + name + "'");
}

const char* strategy_name(CoordinationStrategy strategy) {
  switch (strategy) {
    case CoordinationStrategy::Ompl: return "ompl";
    case CoordinationStrategy::Best: return "best";
    case CoordinationStrategy::Rollouts: break;
  }
  return "rollouts";
}

JointVector joint_vector(const pyb::handle& value, const char* name, int expected) {
  if (value.is_none()) return JointVector{};
  return joint_vector_from(value, name, expected);
}

double as_number(const pyb::handle& v, const std::string& name);

JointVector limit_vector(const pyb::handle& value, const char* name, int expected) {
  if (value.is_none()) return JointVector{};
  if (is_boolean(value) || is_real_number(value)) {  // as_number() refuses the booleans, naming the argument
    const double v = as_number(value, name);
    return JointVector::Constant(expected, v);
  }
  return joint_vector(value, name, expected);
}

Eigen::VectorXd to_numpy(const JointVector& v) { return Eigen::VectorXd(v); }

/// The robot index; else IndexOutOfRangeError naming it and the range (an int of any size).
int check_robot(const Planner& planner, const IntArg& robot) {
  if (!robot.fits() || robot.value < 0 || robot.value >= planner.robot_count())
    throw_index_error("robot: index " + robot.str() + " out of range (planner has " +
                      std::to_string(planner.robot_count()) + " robots)");
  return robot.value;
}

pyb::object capsule_name(const Planner& planner, int robot, int capsule) {
  if (capsule < 0) return pyb::none();
  return pyb::str(planner.model(robot).capsule_name(capsule));
}

pyb::object pair_object(const pyb::handle& cls, const Planner& planner, const PairDiagnostics& p) {
  pyb::dict d;
  d["robots"] = pyb::make_tuple(p.robot_a, p.robot_b);
  d["clearance_m"] = p.clearance_m;
  d["capsules"] =
      pyb::make_tuple(capsule_name(planner, p.robot_a, p.capsule_a), capsule_name(planner, p.robot_b, p.capsule_b));
  d["conflict"] = p.conflict;
  d["activation_m"] = p.activation_m;
  d["both_modify"] = p.both_modify;
  d["predicted_clearance_m"] = p.predicted_clearance_m;
  d["lookahead_clearance_m"] = p.lookahead_clearance_m;
  d["point_a"] = Eigen::Vector3d(p.point_a);
  d["point_b"] = Eigen::Vector3d(p.point_b);
  d["direction"] = Eigen::Vector3d(p.direction);
  return cls.attr("_from_fields")(d);
}

pyb::object robot_object(const pyb::handle& cls, const Planner& planner, int robot, const RobotDiagnostics& r) {
  pyb::dict d;
  d["index"] = robot;
  d["name"] = planner.robot_name(robot);
  d["status"] = r.status;
  d["rank"] = r.rank;
  d["yielded"] = r.yielded;
  d["modified"] = r.modified;
  d["waiting"] = r.waiting;
  d["holds_zone"] = r.holds_zone;
  d["at_goal"] = r.at_goal;
  d["boosted"] = r.boosted;
  d["braking"] = r.braking;
  d["stalled_s"] = r.stalled_s;
  d["ik_status"] = r.ik_status;
  d["ik_iterations"] = r.ik_iterations;
  d["filter_status"] = r.filter_status;
  d["goal_distance_m"] = r.goal_distance_m;
  d["goal_blocking_m"] = r.goal_blocking_m;
  d["via_point"] = Eigen::Vector3d(r.via_point);
  d["obstacle_clearance_m"] = r.obstacle_clearance_m;
  d["obstacle"] = r.obstacle >= 0 ? pyb::object(pyb::str(planner.obstacle_name(r.obstacle))) : pyb::none();
  d["obstacle_capsule"] = capsule_name(planner, robot, r.obstacle_capsule);
  d["obstacle_conflict"] = r.obstacle_conflict;
  d["tracking_error_rad"] = r.tracking_error_rad;
  d["ik_status_text"] = to_string(r.ik_status);
  d["filter_status_text"] = to_string(r.filter_status);
  return cls.attr("_from_fields")(d);
}

/// The typed ssvplan.diagnostics.CycleDiagnostics of the last cycle (Python dataclasses, built here once,
/// through _from_fields: a dict of every field, without the dataclass __init__).
pyb::object cycle_object(const Planner& p) {
  const pyb::module_ types = pyb::module_::import("ssvplan.diagnostics");
  const pyb::object pair_cls = types.attr("PairDiagnostics");
  const pyb::object robot_cls = types.attr("RobotDiagnostics");
  const CycleDiagnostics& c = p.diagnostics();
  pyb::tuple pairs(c.pair_count), robots(c.robot_count);
  for (int k = 0; k < c.pair_count; ++k)
    pairs[static_cast<std::size_t>(k)] = pair_object(pair_cls, p, c.pairs[static_cast<std::size_t>(k)]);
  for (int k = 0; k < c.robot_count; ++k)
    robots[static_cast<std::size_t>(k)] = robot_object(robot_cls, p, k, c.robots[static_cast<std::size_t>(k)]);
  pyb::dict d;
  d["cycle"] = c.cycle;
  d["time_s"] = c.time_s;
  d["status"] = c.status;
  d["min_clearance_m"] = c.min_clearance_m;
  d["min_obstacle_clearance_m"] = c.min_obstacle_clearance_m;
  d["step_time_s"] = c.step_time_s;
  d["guard_evaluations"] = c.guard_evaluations;
  d["pairs"] = pairs;
  d["robots"] = robots;
  return types.attr("CycleDiagnostics").attr("_from_fields")(d);
}

/// Planner.diagnostics is built on the first access after a cycle and kept in the instance's __dict__
/// under this key until the next step(), run() or reset() drops it.
constexpr const char* kDiagnosticsCache = "_diagnostics_cache";

void drop_diagnostics(const pyb::handle& self) {
  pyb::dict attributes = self.attr("__dict__");
  if (attributes.contains(kDiagnosticsCache)) pyb::delattr(self, kDiagnosticsCache);
}

/// The Python type of a setting (for the property's signature, and so the stubs).
enum class SettingKind { Float, Bool, Int, Mode, PriorityRule, Strategy, Vector3, FloatOrArray, IntList };

/// One Python-visible setting: its name, doc, how to read it and how to set it from a Python value
/// (with a ValueError naming the setting for a value of the wrong type or range).
struct SettingField {
  const char* name;
  const char* doc;
  SettingKind kind;
  std::function<pyb::object(const PlannerSettings&)> get;
  std::function<void(PlannerSettings&, const pyb::handle&)> set;
};

double as_number(const pyb::handle& v, const std::string& name) {
  if (is_boolean(v) || !is_real_number(v))
    throw pyb::value_error(name + ": expected a number, got " + pyb::repr(v).cast<std::string>());
  const double value = PyFloat_AsDouble(v.ptr());
  if (value == -1.0 && PyErr_Occurred()) {  // an int beyond the double range (OverflowError)
    PyErr_Clear();
    throw pyb::value_error(name + ": expected a number within the range of a float, got " +
                           pyb::repr(v).cast<std::string>());
  }
  return value;
}

int as_int(const pyb::handle& v, const std::string& name) {
  // A Python int, or an integer with __index__ (numpy.int64); not a bool, a float, numpy's bool or an array.
  if (is_boolean(v) || pyb::isinstance<pyb::array>(v) ||
      !(pyb::isinstance<pyb::int_>(v) || PyIndex_Check(v.ptr()) != 0))
    throw pyb::value_error(name + ": expected an integer, got " + pyb::repr(v).cast<std::string>());
  const auto index = pyb::reinterpret_steal<pyb::object>(PyNumber_Index(v.ptr()));
  if (!index) {
    PyErr_Clear();
    throw pyb::value_error(name + ": expected an integer, got " + pyb::repr(v).cast<std::string>());
  }
  int overflow = 0;
  const long long value = PyLong_AsLongLongAndOverflow(index.ptr(), &overflow);
  if (overflow != 0 || value < std::numeric_limits<int>::min() || value > std::numeric_limits<int>::max())
    throw pyb::value_error(name + ": expected an integer of 32 bits, got " + pyb::repr(v).cast<std::string>());
  return static_cast<int>(value);
}

bool as_bool(const pyb::handle& v, const std::string& name) {
  if (!pyb::isinstance<pyb::bool_>(v))
    throw pyb::value_error(name + ": expected true or false, got " + pyb::repr(v).cast<std::string>());
  return v.cast<bool>();
}

std::string as_str(const pyb::handle& v, const std::string& name) {
  if (!pyb::isinstance<pyb::str>(v))
    throw pyb::value_error(name + ": expected a string, got " + pyb::repr(v).cast<std::string>());
  return v.cast<std::string>();
}

// clang-format off
#define SSVPLAN_NUMBER(field_name, doc)                                                                        \
  SettingField{#field_name, doc, SettingKind::Float,                                                           \
               [](const PlannerSettings& s) -> pyb::object { return pyb::float_(s.field_name); },            \
               [](PlannerSettings& s, const pyb::handle& v) { s.field_name = as_number(v, #field_name); }}
#define SSVPLAN_BOOL(field_name, doc)                                                                          \
  SettingField{#field_name, doc, SettingKind::Bool,                                                            \
               [](const PlannerSettings& s) -> pyb::object { return pyb::bool_(s.field_name); },             \
               [](PlannerSettings& s, const pyb::handle& v) { s.field_name = as_bool(v, #field_name); }}
#define SSVPLAN_INT(field_name, doc)                                                                           \
  SettingField{#field_name, doc, SettingKind::Int,                                                             \
               [](const PlannerSettings& s) -> pyb::object { return pyb::int_(s.field_name); },              \
               [](PlannerSettings& s, const pyb::handle& v) { s.field_name = as_int(v, #field_name); }}
// clang-format on

const std::vector<SettingField>& setting_fields() {
  static const std::vector<SettingField> fields = {
      SSVPLAN_NUMBER(cycle_time_s, "control period Ts (s)"),
      SettingField{"mode", "'ssv', 'none', 'zone_blocking' or 'stop_and_wait'", SettingKind::Mode,
                   [](const PlannerSettings& s) -> pyb::object { return pyb::str(to_string(s.mode)); },
                   [](PlannerSettings& s, const pyb::handle& v) { s.mode = mode_from(as_str(v, "mode")); }},
      SSVPLAN_NUMBER(activation_margin_m, "d_act: react when the clearance is below it (m)"),
      SSVPLAN_NUMBER(via_gain, "k in l = k |d_act - clearance|"),
      SSVPLAN_NUMBER(lookahead_s, "brake-aware activation: extrapolation time (s), 0 = the paper"),
      SSVPLAN_NUMBER(max_via_length_m, "cap of the via displacement l (m), inf = the paper"),
      SSVPLAN_NUMBER(slide_length_m, "slide of the via point across tau towards the goal (m)"),
      SSVPLAN_NUMBER(via_turn_rad,
                     "turn of the via point's tool orientation towards the goal's (rad), 0 = the paper (current "
                     "orientation)"),
      SSVPLAN_NUMBER(program_target_clearance_m,
                     "Cell programs: start towards a target only with this clearance to the other robots' goals (m), "
                     "0 = off"),
      SSVPLAN_NUMBER(deadlock_swap_s, "stall time before a robot ranks first (s), 0 = off"),
      SSVPLAN_BOOL(guard, "guaranteed separation: command only states every robot can brake from"),
      SSVPLAN_NUMBER(guard_margin_m, "clearance the guard keeps (m)"),
      SSVPLAN_NUMBER(guard_escape_m,
                     "the guard's escape (m): commands keep guard_margin_m + this, or guard_margin_m with a rest state "
                     "no closer than now; 0 = off"),
      SSVPLAN_INT(guard_max_evaluations, "interval evaluations per guard check"),
      SettingField{
          "tracking_tolerance_rad", "how far a real joint may be from its command (rad): one number, or one per joint",
          SettingKind::FloatOrArray,
          [](const PlannerSettings& s) -> pyb::object {
            if (s.tracking_tolerance_per_joint_rad.size() != 0)
              return pyb::cast(Eigen::VectorXd(s.tracking_tolerance_per_joint_rad));
            return pyb::float_(s.tracking_tolerance_rad);
          },
          [](PlannerSettings& s, const pyb::handle& v) {
            if (is_boolean(v) || is_real_number(v)) {
              s.tracking_tolerance_rad = as_number(v, "tracking_tolerance_rad");
              s.tracking_tolerance_per_joint_rad = JointVector{};
            } else {
              const auto array = checked_array(v, "tracking_tolerance_rad", {-1});
              if (array.shape(0) > kMaxDof)
                throw pyb::value_error("tracking_tolerance_rad: at most " + std::to_string(kMaxDof) + " values");
              JointVector t(array.shape(0));
              for (int j = 0; j < t.size(); ++j) t[j] = array.at(j);
              s.tracking_tolerance_per_joint_rad = t;
            }
          }},
      SSVPLAN_INT(latency_cycles, "cycles between a command and the measurement that reflects it"),
      SSVPLAN_BOOL(synchronized, "time-synchronized joints in the filters"),
      SSVPLAN_BOOL(predict_both_modify, "the paper's check whether the higher-priority robot modifies too"),
      SettingField{
          "priority_rule", "'task_then_goal', 'task_then_blocking' or 'fixed'", SettingKind::PriorityRule,
          [](const PlannerSettings& s) -> pyb::object { return pyb::str(rule_name(s.priority_rule)); },
          [](PlannerSettings& s, const pyb::handle& v) { s.priority_rule = rule_from(as_str(v, "priority_rule")); }},
      SettingField{"fixed_order", "robot indices, highest priority first (priority_rule 'fixed')", SettingKind::IntList,
                   [](const PlannerSettings& s) -> pyb::object { return pyb::cast(s.fixed_order); },
                   [](PlannerSettings& s, const pyb::handle& v) {
                     try {
                       s.fixed_order = v.cast<std::vector<int>>();
                     } catch (const pyb::cast_error&) {
                       throw pyb::value_error("fixed_order: expected a list of robot indices");
                     }
                   }},
      SettingField{"zone_min", "lower corner of the zone_blocking box (m)", SettingKind::Vector3,
                   [](const PlannerSettings& s) -> pyb::object { return pyb::cast(Eigen::Vector3d(s.zone.min)); },
                   [](PlannerSettings& s, const pyb::handle& v) { s.zone.min = checked_vector3(v, "zone_min"); }},
      SettingField{"zone_max", "upper corner of the zone_blocking box (m)", SettingKind::Vector3,
                   [](const PlannerSettings& s) -> pyb::object { return pyb::cast(Eigen::Vector3d(s.zone.max)); },
                   [](PlannerSettings& s, const pyb::handle& v) { s.zone.max = checked_vector3(v, "zone_max"); }},
      SettingField{
          "ik_max_iterations", "iteration budget of the via-point IK", SettingKind::Int,
          [](const PlannerSettings& s) -> pyb::object { return pyb::int_(s.ik.max_iterations); },
          [](PlannerSettings& s, const pyb::handle& v) { s.ik.max_iterations = as_int(v, "ik_max_iterations"); }},
      SSVPLAN_INT(goal_blocking_max_cycles, "bound of the goal-blocking simulation per robot in set_goal"),
      SSVPLAN_INT(zone_precompute_max_cycles, "bound of the setup simulations (zone borders, goal blocking)"),
      SSVPLAN_BOOL(coordination, "coordination layer: rollouts of priority orders and retreats when robots stall"),
      SSVPLAN_NUMBER(coordination_stall_s, "stall time before the coordination layer is asked (s)"),
      SSVPLAN_NUMBER(coordination_horizon_s, "simulated time of each coordination rollout (s)"),
      SSVPLAN_NUMBER(coordination_budget_s, "wall-clock budget of the coordination worker per request (s)"),
      SSVPLAN_NUMBER(coordination_latency_s,
                     "a coordination result takes effect this long after its snapshot (s); 0 = when ready"),
      SSVPLAN_NUMBER(coordination_hold_s, "how long a coordination result holds at most (s)"),
      SSVPLAN_BOOL(coordination_on_goal,
                   "coordination layer also when goals change: rollouts of priority orders to the goals"),
      SSVPLAN_NUMBER(coordination_order_horizon_s, "simulated time of each priority-order rollout (s)"),
      SSVPLAN_NUMBER(coordination_order_latency_s,
                     "a priority order found on new goals takes effect this long after its snapshot (s); 0 = when "
                     "ready"),
      SettingField{
          "coordination_strategy",
          "how the coordination layer looks for a way out: 'rollouts', 'ompl' (composite-space RRT-Connect, "
          "needs a build with OMPL: ssvplan.has_ompl) or 'best' (both, by the rollout score)",
          SettingKind::Strategy,
          [](const PlannerSettings& s) -> pyb::object { return pyb::str(strategy_name(s.coordination_strategy)); },
          [](PlannerSettings& s, const pyb::handle& v) {
            s.coordination_strategy = strategy_from(as_str(v, "coordination_strategy"));
          }},
  };
  return fields;
}

#undef SSVPLAN_NUMBER
#undef SSVPLAN_BOOL
#undef SSVPLAN_INT

const SettingField& field(const std::string& name) {
  for (const SettingField& f : setting_fields())
    if (name == f.name) return f;
  std::string known;
  for (const SettingField& f : setting_fields()) known += (known.empty() ? "" : ", ") + std::string(f.name);
  throw pyb::value_error("unknown planner setting '" + name + "' (known: " + known + ")");
}

void set_setting(PlannerSettings& s, const std::string& name, const pyb::handle& value) {
  if (name == "preset") throw pyb::value_error("preset: give it as the first argument of PlannerSettings");
  field(name).set(s, value);
}

PlannerSettings settings_preset(const std::string& name) {
  try {
    return PlannerSettings::preset(name);
  } catch (const std::invalid_argument& error) {
    throw pyb::value_error(error.what());
  }
}

/// A read-write property of PlannerSettings whose signatures (and so the stubs) name the type it reads
/// as (Get) and the types it takes (Set).
template <class Get, class Set = Get>
void def_setting(pyb::class_<PlannerSettings>& c, const SettingField& f) {
  const std::string name = f.name;
  c.def_property(
      f.name, [name](const PlannerSettings& s) { return Typed<Get>{field(name).get(s)}; },
      [name](PlannerSettings& s, const Typed<Set>& v) { set_setting(s, name, v.value); }, f.doc);
}

/// The measured joint positions (and optionally velocities) handed to step(): one array or None each.
CycleInput cycle_input(const Planner& p, const pyb::handle& measured, const pyb::handle& velocities) {
  CycleInput input;
  const auto read = [&](const pyb::handle& list, const char* name, bool velocity) {
    if (list.is_none()) return;
    if (!pyb::isinstance<pyb::sequence>(list) || pyb::len(list) != static_cast<std::size_t>(p.robot_count()))
      throw pyb::value_error(std::string(name) + ": expected a list of " + std::to_string(p.robot_count()) +
                             " joint arrays (or None each)");
    const pyb::sequence seq = pyb::reinterpret_borrow<pyb::sequence>(list);
    for (int i = 0; i < p.robot_count(); ++i) {
      const pyb::object item = seq[static_cast<std::size_t>(i)];
      if (item.is_none()) continue;
      const std::string label = std::string(name) + "[" + std::to_string(i) + "]";
      // NaN is passed through on purpose: the planner reports that robot as 'error' and brakes it.
      const auto array = pyb::array_t<double, pyb::array::c_style | pyb::array::forcecast>::ensure(item);
      if (!array || array.ndim() != 1 || array.shape(0) != p.model(i).dof())
        throw pyb::value_error(label + ": expected " + std::to_string(p.model(i).dof()) + " joint values");
      JointVector q(p.model(i).dof());
      for (int j = 0; j < q.size(); ++j) q[j] = array.at(j);
      if (velocity)
        input.robots[static_cast<std::size_t>(i)].velocity = q;
      else
        input.robots[static_cast<std::size_t>(i)].position = q;
    }
  };
  read(measured, "measured", false);
  read(velocities, "measured_velocity", true);
  return input;
}

void raise_if_invalid(PlannerStatus status, const std::string& what) {
  if (status == PlannerStatus::ErrorInvalidInput) throw pyb::value_error(what);
}

/// set_goal()'s Rejected as a ValueError naming the capsule and the obstacle: the goal is closer to an
/// obstacle than the construction allows (guard_margin_m + guard_escape_m with the guard, contact without).
void raise_if_rejected_goal(const Planner& p, PlannerStatus status, int robot, const JointVector& goal) {
  if (status != PlannerStatus::Rejected) return;
  const auto mm = [](double metres) {
    char text[32];
    std::snprintf(text, sizeof text, "%.1f mm", metres * 1000.0);
    return std::string(text);
  };
  const PlannerSettings& s = p.settings();
  const double need = s.guard ? s.guard_margin_m + s.guard_escape_m : 0.0;
  const std::string limit = (s.guard ? "guard_margin_m + guard_escape_m (" : "contact (") + mm(need) +
                            "): the robot could never reach it; goal unchanged";
  const RobotModel& model = p.model(robot);
  RobotData at(model);
  forward_kinematics(model, at, goal);
  for (int k = 0; k < at.capsule_count(); ++k) {
    if (model.capsule_fixed(k)) continue;
    for (int o = 0; o < p.obstacle_count(); ++o) {
      const double clearance = capsule_obstacle_clearance(at.capsules()[k], p.obstacle(o)).clearance;
      if (clearance >= need) continue;
      throw pyb::value_error("goal: capsule '" + model.capsule_name(k) + "' of robot " + std::to_string(robot) +
                             " would rest " + mm(clearance) + " from obstacle '" + p.obstacle_name(o) +
                             "', closer than " + limit);
    }
  }
  throw pyb::value_error("goal: rejected by the planner for robot " + std::to_string(robot) + "; goal unchanged");
}

}  // namespace

void bind_planner(pyb::module_& m) {
  // Python enums built from the C++ ones: names are the C++ to_string() texts, values the C++ codes. Their
  // base (ssvplan._status.StatusEnum) is an IntEnum whose members also equal their names.
  pyb::native_enum<PlannerStatus> planner_status_enum(m, "PlannerStatus", "ssvplan._status.StatusEnum",
                                                      "What Planner.step() returns (and run()'s log codes).");
  for (PlannerStatus s : {PlannerStatus::Ok, PlannerStatus::Avoiding, PlannerStatus::IkFailed, PlannerStatus::Finished,
                          PlannerStatus::Fault, PlannerStatus::Rejected, PlannerStatus::ErrorInvalidInput})
    planner_status_enum.value(to_string(s), s);
  planner_status_enum.finalize();
  pyb::native_enum<RobotStatus> robot_status_enum(m, "RobotStatus", "ssvplan._status.StatusEnum",
                                                  "What one robot did in the last cycle (Planner.robot_status).");
  for (RobotStatus s : {RobotStatus::Moving, RobotStatus::Avoiding, RobotStatus::Waiting, RobotStatus::Braking,
                        RobotStatus::Arrived, RobotStatus::Disabled, RobotStatus::TrackingError, RobotStatus::Error})
    robot_status_enum.value(to_string(s), s);
  robot_status_enum.finalize();

  pyb::class_<PlannerRobot>(m, "PlannerRobot", "One robot handed to the Planner (setup).")
      .def(pyb::init([](const PyRobot& robot, const pyb::handle& start, const pyb::handle& goal,
                        const pyb::handle& v_max, const pyb::handle& a_max, const IntArg& task_priority,
                        const std::string& name) {
             PlannerRobot r{name, robot.model, {}, {}, {}, {}, int32_from(task_priority, "task_priority")};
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

  pyb::class_<PlannerSettings> settings_class(
      m, "PlannerSettings",
      "Settings of the Planner (SI units). PlannerSettings(preset='paper', **settings): a "
      "named preset ('paper' or 'recommended'), then every keyword overrides it. Every "
      "setting is also a read-write attribute.");
  settings_class
      .def(pyb::init([](const std::string& preset, const pyb::kwargs& kwargs) {
             PlannerSettings s = settings_preset(preset);
             for (const auto& item : kwargs) set_setting(s, item.first.cast<std::string>(), item.second);
             return s;
           }),
           pyb::arg("preset") = "paper")
      .def_static("preset", &settings_preset, pyb::arg("name"),
                  "The shipped settings by name: 'paper' (the source paper's method) or 'recommended' (everything "
                  "beyond the paper that the task suite shows best, the guard included).")
      .def_static("preset_names", &PlannerSettings::preset_names)
      .def_property_readonly_static("setting_names",
                                    [](const pyb::object&) {
                                      std::vector<std::string> names;
                                      for (const SettingField& f : setting_fields()) names.emplace_back(f.name);
                                      return names;
                                    })
      .def("to_dict",
           [](const PlannerSettings& s) {
             pyb::dict d;
             for (const SettingField& f : setting_fields()) d[f.name] = f.get(s);
             return d;
           })
      .def(
          "__eq__",
          [](const PlannerSettings& a, const pyb::object& other) -> pyb::object {
            if (!pyb::isinstance<PlannerSettings>(other))
              return pyb::reinterpret_borrow<pyb::object>(Py_NotImplemented);
            const PlannerSettings& b = other.cast<const PlannerSettings&>();
            const pyb::object array_equal = pyb::module_::import("numpy").attr("array_equal");
            for (const SettingField& f : setting_fields()) {
              const pyb::object x = f.get(a);
              const pyb::object y = f.get(b);
              const bool same = pyb::isinstance<pyb::array>(x) || pyb::isinstance<pyb::array>(y)
                                    ? array_equal(x, y).cast<bool>()
                                    : x.equal(y);
              if (!same) return pyb::bool_(false);
            }
            return pyb::bool_(true);
          },
          pyb::arg("other"), "Equal when every setting is (arrays element by element).")
      .def("__copy__", [](const PlannerSettings& s) { return PlannerSettings(s); })
      .def(
          "__deepcopy__", [](const PlannerSettings& s, const pyb::dict&) { return PlannerSettings(s); },
          pyb::arg("memo"))
      .def(pyb::pickle(
          [](const PlannerSettings& s) {
            pyb::dict d;
            for (const SettingField& f : setting_fields()) d[f.name] = f.get(s);
            return d;
          },
          [](const pyb::dict& d) {
            PlannerSettings s;
            for (const auto& item : d) set_setting(s, item.first.cast<std::string>(), item.second);
            return s;
          }))
      .def("__repr__", [](const PlannerSettings& s) {
        std::string out = "PlannerSettings(";
        bool first = true;
        for (const SettingField& f : setting_fields()) {
          out += (first ? "" : ", ") + std::string(f.name) + "=" + pyb::repr(f.get(s)).cast<std::string>();
          first = false;
        }
        return out + ")";
      });
  for (const SettingField& f : setting_fields()) {
    switch (f.kind) {
      case SettingKind::Float: def_setting<FloatHint>(settings_class, f); break;
      case SettingKind::Bool: def_setting<BoolHint>(settings_class, f); break;
      case SettingKind::Int: def_setting<IntHint>(settings_class, f); break;
      case SettingKind::Mode: def_setting<ModeHint>(settings_class, f); break;
      case SettingKind::PriorityRule: def_setting<PriorityRuleHint>(settings_class, f); break;
      case SettingKind::Strategy: def_setting<StrategyHint>(settings_class, f); break;
      case SettingKind::Vector3: def_setting<ArrayHint, ArrayLikeHint>(settings_class, f); break;
      case SettingKind::FloatOrArray: def_setting<FloatOrArrayHint, FloatOrArrayLikeHint>(settings_class, f); break;
      case SettingKind::IntList: def_setting<IntListHint, IntSequenceHint>(settings_class, f); break;
    }
  }

  pyb::class_<NamedObstacle>(m, "Obstacle",
                             "A static obstacle of the cell (world frame, metres): Obstacle.plane(point, normal), "
                             ".sphere(center, radius), .capsule(p0, p1, radius), .box(center, size, rotation=None).")
      .def_static(
          "plane",
          [](const pyb::handle& point, const pyb::handle& normal, const std::string& name) {
            const Eigen::Vector3d n = checked_vector3(normal, "normal");
            if (!(n.norm() > 1e-12)) throw pyb::value_error("normal: must not be the zero vector");
            return NamedObstacle{name, Obstacle::plane(checked_vector3(point, "point"), n)};
          },
          pyb::arg("point"), pyb::arg("normal"), pyb::kw_only(), pyb::arg("name") = "",
          "Half-space: the solid side is behind the plane through `point`, `normal` points out of it.")
      .def_static(
          "sphere",
          [](const pyb::handle& center, double radius, const std::string& name) {
            if (!(std::isfinite(radius) && radius >= 0.0))
              throw pyb::value_error("radius: must be finite and >= 0, got " + std::to_string(radius));
            return NamedObstacle{name, Obstacle::sphere(checked_vector3(center, "center"), radius)};
          },
          pyb::arg("center"), pyb::arg("radius"), pyb::kw_only(), pyb::arg("name") = "")
      .def_static(
          "capsule",
          [](const pyb::handle& p0, const pyb::handle& p1, double radius, const std::string& name) {
            if (!(std::isfinite(radius) && radius >= 0.0))
              throw pyb::value_error("radius: must be finite and >= 0, got " + std::to_string(radius));
            return NamedObstacle{name, Obstacle::capsule(checked_vector3(p0, "p0"), checked_vector3(p1, "p1"), radius)};
          },
          pyb::arg("p0"), pyb::arg("p1"), pyb::arg("radius"), pyb::kw_only(), pyb::arg("name") = "")
      .def_static(
          "box",
          [](const pyb::handle& center, const pyb::handle& size, const pyb::handle& rotation, const std::string& name) {
            const Eigen::Vector3d extent = checked_vector3(size, "size");
            if ((extent.array() < 0.0).any()) throw pyb::value_error("size: every edge length must be >= 0");
            Eigen::Matrix3d r = Eigen::Matrix3d::Identity();
            if (!rotation.is_none()) {
              const auto array = checked_array(rotation, "rotation", {3, 3});
              for (int i = 0; i < 3; ++i)
                for (int j = 0; j < 3; ++j) r(i, j) = array.at(i, j);
              if (!((r * r.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() < 1e-9) ||
                  !(r.determinant() > 0.0))
                throw pyb::value_error("rotation: expected an orthonormal 3x3 matrix with determinant +1");
            }
            return NamedObstacle{name, Obstacle::box(checked_vector3(center, "center"), extent, r)};
          },
          pyb::arg("center"), pyb::arg("size"), pyb::arg("rotation") = pyb::none(), pyb::kw_only(),
          pyb::arg("name") = "", "Oriented box: centre, full edge lengths, rotation (world from box).")
      .def_readwrite("name", &NamedObstacle::name)
      .def_property_readonly("type", [](const NamedObstacle& o) { return to_string(o.shape.type); })
      .def_property_readonly(
          "center", [](const NamedObstacle& o) { return Eigen::Vector3d(o.shape.center); },
          "plane: its point; sphere, box: centre; capsule: p0 (m)")
      .def_property_readonly("p1", [](const NamedObstacle& o) { return Eigen::Vector3d(o.shape.p1); })
      .def_property_readonly("normal", [](const NamedObstacle& o) { return Eigen::Vector3d(o.shape.normal); })
      .def_property_readonly("size", [](const NamedObstacle& o) { return Eigen::Vector3d(2.0 * o.shape.half_size); })
      .def_property_readonly("rotation", [](const NamedObstacle& o) { return Eigen::Matrix3d(o.shape.rotation); })
      .def_property_readonly("radius", [](const NamedObstacle& o) { return o.shape.radius; })
      .def(
          "clearance",
          [](const NamedObstacle& o, const pyb::handle& p0, const pyb::handle& p1, double radius) {
            if (!(std::isfinite(radius) && radius >= 0.0)) throw pyb::value_error("radius: must be finite and >= 0");
            return capsule_obstacle_clearance(Capsule{checked_vector3(p0, "p0"), checked_vector3(p1, "p1"), radius},
                                              o.shape);
          },
          pyb::arg("p0"), pyb::arg("p1"), pyb::arg("radius"),
          "Signed clearance of the capsule p0-p1 (radius) to this obstacle (m, negative inside), as a "
          "ClearanceResult (point_a on the capsule axis, point_b on the obstacle, direction away from it).")
      .def("__repr__", [](const NamedObstacle& o) {
        return "Obstacle." + std::string(to_string(o.shape.type)) + "(name='" + o.name + "')";
      });

  // dynamic_attr: the instance's __dict__ holds the diagnostics of the current cycle (see drop_diagnostics).
  pyb::class_<Planner>(m, "Planner",
                       "The paper's dynamic motion planner: step() runs one control cycle (ideal tracking).",
                       pyb::dynamic_attr())
      .def(pyb::init([](const std::vector<PlannerRobot>& robots, const PlannerSettings& settings,
                        const std::vector<NamedObstacle>& obstacles) {
             try {
               return std::make_unique<Planner>(robots, settings, obstacles);
             } catch (const std::invalid_argument& error) {
               throw pyb::value_error(error.what());
             }
           }),
           pyb::arg("robots"), pyb::arg("settings") = PlannerSettings{},
           pyb::arg("obstacles") = std::vector<NamedObstacle>{})
      .def(
          "step",
          [](const pyb::object& self, const pyb::handle& measured, const pyb::handle& measured_velocity) {
            Planner& p = self.cast<Planner&>();
            drop_diagnostics(self);
            if (measured.is_none() && measured_velocity.is_none()) return p.step();
            const CycleInput input = cycle_input(p, measured, measured_velocity);
            CycleOutput output;
            return p.update(input, output);
          },
          pyb::arg("measured") = pyb::none(), pyb::arg("measured_velocity") = pyb::none(),
          "One control cycle. measured: None (ideal tracking) or one joint-position array (or None) per robot, "
          "as the drives measured them; measured_velocity likewise (optional). Returns a PlannerStatus: ok, "
          "avoiding, ik_failed, finished, fault or invalid_input (each also equals its name as a string); commands are "
          "position(i), "
          "velocity(i), acceleration(i), and robot_status(i) says what each robot did.")
      .def(
          "robot_status",
          [](const Planner& p, const IntArg& robot_arg) {
            const int robot = check_robot(p, robot_arg);
            return p.robot_status(robot);
          },
          pyb::arg("robot"),
          "A RobotStatus: moving, avoiding, waiting, braking, arrived, disabled, tracking_error or error (each also "
          "equals its name as a string).")
      .def(
          "reset",
          [](const pyb::object& self) {
            drop_diagnostics(self);
            self.cast<Planner&>().reset();
          },
          "Back to the start configurations at rest, construction-time goals and tools.")
      .def(
          "set_goal",
          [](Planner& p, const IntArg& robot_arg, const pyb::handle& goal) {
            const int robot = check_robot(p, robot_arg);
            const auto array = pyb::array_t<double, pyb::array::c_style | pyb::array::forcecast>::ensure(goal);
            if (array && array.ndim() == 2) {
              const auto pose = checked_array(goal, "goal", {4, 4});
              Eigen::Isometry3d target = Eigen::Isometry3d::Identity();
              for (int r = 0; r < 4; ++r)
                for (int c = 0; c < 4; ++c) target.matrix()(r, c) = pose.at(r, c);
              const PlannerStatus st = p.set_goal_pose(robot, target);
              raise_if_invalid(st, "goal: not a valid 4x4 tool pose (finite, orthonormal rotation, last row 0 0 0 1)");
              if (st == PlannerStatus::Rejected) {
                // The planner's IK solution, found again: the same solver, options and seed (the command).
                RobotData scratch(p.model(robot));
                JointVector q = p.position(robot);
                solve_ik(p.model(robot), scratch, target, p.position(robot), q, p.settings().goal_ik);
                raise_if_rejected_goal(p, st, robot, q);
              }
              if (st == PlannerStatus::IkFailed)
                throw pyb::value_error("goal: tool pose not reachable within the joint limits of robot " +
                                       std::to_string(robot) + " (IK from the current command did not converge)");
              return;
            }
            const JointVector q = joint_vector(goal, "goal", p.model(robot).dof());
            const PlannerStatus st = p.set_goal(robot, q);
            raise_if_invalid(st, "goal: outside the joint limits of robot " + std::to_string(robot));
            raise_if_rejected_goal(p, st, robot, q);
          },
          pyb::arg("robot"), pyb::arg("goal"),
          "New goal: a joint vector (rad) or a 4x4 world tool pose (IK from the current command). Resets the "
          "robot's stall timer. ValueError (goal unchanged) for a goal outside the limits, or where a capsule "
          "would be closer to an obstacle than guard_margin_m + guard_escape_m (contact without the guard).")
      .def(
          "set_task_priority",
          [](Planner& p, const IntArg& robot_arg, const IntArg& priority) {
            const int robot = check_robot(p, robot_arg);
            p.set_task_priority(robot, int32_from(priority, "priority"));
          },
          pyb::arg("robot"), pyb::arg("priority"), "Task priority (larger = more important, e.g. holding a workpiece).")
      .def(
          "set_tool_capsule",
          [](Planner& p, const IntArg& robot_arg, const pyb::handle& p0, const pyb::handle& p1, double radius) {
            const int robot = check_robot(p, robot_arg);
            if (!(std::isfinite(radius) && radius >= 0.0))
              throw pyb::value_error("radius: must be finite and >= 0 (0 removes the tool capsule), got " +
                                     std::to_string(radius));
            const PlannerStatus st =
                p.set_tool_capsule(robot, checked_vector3(p0, "p0"), checked_vector3(p1, "p1"), radius);
            raise_if_invalid(st, "p0, p1, radius: invalid tool capsule");
            return st;
          },
          pyb::arg("robot"), pyb::arg("p0"), pyb::arg("p1"), pyb::arg("radius"),
          "Tool/workpiece capsule in the tool frame (m); radius 0 removes it. Returns PlannerStatus ok, or rejected "
          "when, with the guard, it would be closer than guard_margin_m to a robot or obstacle now.")
      .def(
          "set_speed_override",
          [](Planner& p, const IntArg& robot_arg, double fraction) {
            const int robot = check_robot(p, robot_arg);
            if (!(fraction >= 0.0 && fraction <= 1.0))
              throw pyb::value_error("fraction: expected a value in [0, 1], got " + std::to_string(fraction));
            p.set_speed_override(robot, fraction);
          },
          pyb::arg("robot"), pyb::arg("fraction"), "Scales v_max by fraction in [0, 1]; 0 holds the robot.")
      .def(
          "set_enabled",
          [](Planner& p, const IntArg& robot_arg, bool on) {
            const int robot = check_robot(p, robot_arg);
            p.set_enabled(robot, on);
          },
          pyb::arg("robot"), pyb::arg("on"),
          "Disabled robots brake to rest and hold; the others avoid them. Enabling clears a tracking error.")
      .def(
          "enabled",
          [](const Planner& p, const IntArg& robot_arg) {
            const int robot = check_robot(p, robot_arg);
            return p.enabled(robot);
          },
          pyb::arg("robot"))
      .def(
          "task_priority",
          [](const Planner& p, const IntArg& robot_arg) {
            const int robot = check_robot(p, robot_arg);
            return p.task_priority(robot);
          },
          pyb::arg("robot"))
      .def(
          "speed_override",
          [](const Planner& p, const IntArg& robot_arg) {
            const int robot = check_robot(p, robot_arg);
            return p.speed_override(robot);
          },
          pyb::arg("robot"))
      .def_property_readonly("obstacle_count", &Planner::obstacle_count)
      .def_property_readonly("obstacle_names",
                             [](const Planner& p) {
                               std::vector<std::string> names;
                               for (int o = 0; o < p.obstacle_count(); ++o) names.push_back(p.obstacle_name(o));
                               return names;
                             })
      .def_property_readonly("obstacles",
                             [](const Planner& p) {
                               std::vector<NamedObstacle> out;
                               for (int o = 0; o < p.obstacle_count(); ++o)
                                 out.push_back(NamedObstacle{p.obstacle_name(o), p.obstacle(o)});
                               return out;
                             })
      .def_property_readonly(
          "settings", [](const Planner& p) { return p.settings(); }, "A copy of the settings.")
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
      .def(
          "position",
          [](const Planner& p, const IntArg& robot) {
            const int i = check_robot(p, robot);
            return to_numpy(p.position(i));
          },
          pyb::arg("robot"))
      .def(
          "velocity",
          [](const Planner& p, const IntArg& robot) {
            const int i = check_robot(p, robot);
            return to_numpy(p.velocity(i));
          },
          pyb::arg("robot"))
      .def(
          "acceleration",
          [](const Planner& p, const IntArg& robot) {
            const int i = check_robot(p, robot);
            return to_numpy(p.acceleration(i));
          },
          pyb::arg("robot"))
      .def(
          "reference",
          [](const Planner& p, const IntArg& robot) {
            const int i = check_robot(p, robot);
            return to_numpy(p.reference(i));
          },
          pyb::arg("robot"))
      .def(
          "goal",
          [](const Planner& p, const IntArg& robot) {
            const int i = check_robot(p, robot);
            return to_numpy(p.goal(i));
          },
          pyb::arg("robot"))
      .def(
          "v_max",
          [](const Planner& p, const IntArg& robot) {
            const int i = check_robot(p, robot);
            return to_numpy(p.v_max(i));
          },
          pyb::arg("robot"))
      .def(
          "a_max",
          [](const Planner& p, const IntArg& robot) {
            const int i = check_robot(p, robot);
            return to_numpy(p.a_max(i));
          },
          pyb::arg("robot"))
      .def(
          "model",
          [](const Planner& p, const IntArg& robot) {
            const int i = check_robot(p, robot);
            return PyRobot(p.model(i));
          },
          pyb::arg("robot"), "A copy of robot i's model.")
      .def("update_kinematics", &Planner::update_kinematics,
           "Recompute FK for the current commanded state (tool_pose/capsules then describe it).")
      .def(
          "tool_pose",
          [](const Planner& p, const IntArg& robot) {
            const int i = check_robot(p, robot);
            return Eigen::Matrix4d(p.data(i).tool_pose().matrix());
          },
          pyb::arg("robot"), "4x4 world tool pose at the last kinematics update.")
      .def(
          "capsules",
          [](const Planner& p, const IntArg& robot) {
            const int i = check_robot(p, robot);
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
      .def(
          "capsule_names",
          [](const Planner& p, const IntArg& robot) {
            const int i = check_robot(p, robot);
            std::vector<std::string> names;
            for (int k = 0; k < p.model(i).capsule_count(); ++k) names.push_back(p.model(i).capsule_name(k));
            return names;
          },
          pyb::arg("robot"), "Names of robot i's capsules (the tool capsule last, as 'tool'), all of them checked.")
      .def(
          "checked_capsule_names",
          [](const Planner& p, const IntArg& robot) {
            const int i = check_robot(p, robot);
            std::vector<std::string> names;
            for (int k = 0; k < p.model(i).capsule_count(); ++k) names.push_back(p.model(i).capsule_name(k));
            return names;
          },
          pyb::arg("robot"), "Same as capsule_names (every capsule is checked); kept for older scripts.")
      .def(
          "coordination_stats",
          [](const Planner& p) {
            const CoordinationStats& c = p.coordination_stats();
            pyb::dict d;
            d["requests"] = c.requests;
            d["goal_requests"] = c.goal_requests;
            d["applied"] = c.applied;
            d["unchanged"] = c.unchanged;
            d["discarded"] = c.discarded;
            d["over_budget"] = c.over_budget;
            d["compute_s_total"] = c.compute_s_total;
            d["compute_s_max"] = c.compute_s_max;
            d["last_compute_s"] = c.last_compute_s;
            d["active_s"] = c.active_s;
            d["pending"] = c.pending;
            d["active"] = c.active;
            d["leader"] = c.leader;
            d["retreat_robot"] = c.retreat_robot;
            pyb::list order;
            for (int k = 0; k < c.order_count; ++k) order.append(c.order[static_cast<std::size_t>(k)]);
            d["order"] = order;
            d["plans"] = c.plans;
            d["plan_failures"] = c.plan_failures;
            d["waypoints"] = c.waypoints;
            return d;
          },
          "How often and how long the coordination layer worked (since construction or reset): requests, "
          "results applied / unchanged / discarded, requests over budget, worker compute time (s), time a "
          "result was in force (s), and the result in force now (leader, retreat_robot; -1 = none; order: the "
          "priority order, highest first, empty = none). goal_requests: requests made because goals changed.")
      .def(
          "pair_clearances",
          [](const Planner& p, const IntArg& pair_arg) {
            if (!pair_arg.fits() || pair_arg.value < 0 || pair_arg.value >= p.pair_count())
              throw_index_error("pair: index " + pair_arg.str() + " out of range (planner has " +
                                std::to_string(p.pair_count()) + " pairs)");
            const int pair = pair_arg.value;
            const PairDiagnostics& pd = p.diagnostics().pairs[static_cast<std::size_t>(pair)];
            const int na = p.data(pd.robot_a).capsule_count();
            const int nb = p.data(pd.robot_b).capsule_count();
            pyb::array_t<double> out({na, nb});
            auto o = out.mutable_unchecked<2>();
            const double* values = p.pair_clearances(pair);
            for (int a = 0; a < na; ++a)
              for (int b = 0; b < nb; ++b) o(a, b) = values[a * nb + b];
            return out;
          },
          pyb::arg("pair"), "Clearance (m) of every capsule pair of robot pair `pair` in the last cycle (na, nb).")
      .def(
          "run",
          [](const pyb::object& self, const IntArg& max_cycles_arg, bool stop_when_finished) {
            Planner& p = self.cast<Planner&>();
            drop_diagnostics(self);
            const int max_cycles = int32_from(max_cycles_arg, "max_cycles");
            if (max_cycles < 0) throw pyb::value_error("max_cycles: must be >= 0, got " + std::to_string(max_cycles));
            RunLog log(p, /*pair_clearances=*/true, /*pad_tool=*/false);
            const auto data_of = [&](int i) -> const RobotData& { return p.data(i); };
            {
              pyb::gil_scoped_release release;
              p.update_kinematics();
              log.record_state(p, data_of, p.diagnostics().time_s);
              for (int cycle = 0; cycle < max_cycles; ++cycle) {
                const PlannerStatus st = p.step();
                log.record_cycle(st, p.diagnostics());
                if (st == PlannerStatus::ErrorInvalidInput) break;
                p.update_kinematics();
                log.record_state(p, data_of, p.diagnostics().time_s);
                if (stop_when_finished && st == PlannerStatus::Finished) break;
              }
            }
            return log.to_dict();
          },
          pyb::arg("max_cycles"), pyb::arg("stop_when_finished") = true,
          "Runs up to max_cycles cycles in C++ and returns the log as numpy arrays: t (K,), q/qd/qdd "
          "(K, robots, dof), tcp (K, robots, 3), min_clearance (K,), at_goal (K, robots), per cycle "
          "step_time_s, guard_evaluations (the guard's interval evaluations), status (PlannerStatus codes), "
          "yielded/modified/waiting/braking (cycles, robots), and "
          "pair_clearances "
          "(per robot pair (K, na, nb), every capsule), obstacle_clearance (K, robots) with obstacle_pair (K, robots, "
          "2: capsule, obstacle index; -1 without obstacles) and robot_status (cycles, robots; RobotStatus codes). "
          "State k is the one after k cycles.")
      .def_property_readonly(
          "diagnostics",
          [](const pyb::object& self) {
            pyb::dict attributes = self.attr("__dict__");
            if (attributes.contains(kDiagnosticsCache))
              return Typed<CycleDiagnosticsHint>{attributes[kDiagnosticsCache]};
            pyb::object d = cycle_object(self.cast<const Planner&>());
            attributes[kDiagnosticsCache] = d;
            return Typed<CycleDiagnosticsHint>{d};
          },
          "The last cycle as an ssvplan.diagnostics.CycleDiagnostics (status, clearances per robot pair, who "
          "yielded, ranks, IK and filter status, step time), built once per cycle; the old dict keys still read.");
}

}  // namespace ssvplan::py
