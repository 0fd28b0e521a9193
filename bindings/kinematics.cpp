// Python bindings of the robot model: loading, forward and inverse kinematics, capsules.
//
// The Python RobotModel owns a C++ RobotModel and the RobotData workspace built from it, so nothing it
// hands out can outlive what it refers to (KDL's Python binding segfaults when a chain dies first).
#include <array>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <pybind11/stl.h>

#include "bindings.hpp"
#include "ssvplan/opw_kinematics.hpp"
#include "ssvplan/robot_model.hpp"

namespace ssvplan::py {

namespace {

/// A 4x4 homogeneous rigid transform; None gives the identity.
Eigen::Isometry3d pose_from(const pyb::handle& value, const char* name) {
  if (value.is_none()) return Eigen::Isometry3d::Identity();
  const auto array = checked_array(value, name, {4, 4});
  const double* p = array.data();
  Eigen::Matrix4d m;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) m(r, c) = p[4 * r + c];
  if (m(3, 0) != 0.0 || m(3, 1) != 0.0 || m(3, 2) != 0.0 || m(3, 3) != 1.0)
    throw pyb::value_error(std::string(name) + ": last row must be (0, 0, 0, 1)");
  const Eigen::Matrix3d r = m.topLeftCorner<3, 3>();
  if (!((r * r.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() < 1e-9) || !(r.determinant() > 0))
    throw pyb::value_error(std::string(name) + ": rotation part is not orthonormal with determinant +1");
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = r;
  pose.translation() = m.topRightCorner<3, 1>();
  return pose;
}

pyb::array_t<double> vector_array(const JointVector& v) {
  pyb::array_t<double> out(v.size());
  for (Eigen::Index i = 0; i < v.size(); ++i) out.mutable_data()[i] = v[i];
  return out;
}

/// One bool per capsule of the model (link capsules, then the tool capsule when set): `flag(i)`.
template <class Flag>
pyb::array_t<bool> per_capsule(const RobotModel& model, Flag flag) {
  pyb::array_t<bool> out(model.capsule_count());
  for (int i = 0; i < model.capsule_count(); ++i) out.mutable_data()[i] = flag(i);
  return out;
}

Eigen::Matrix4d matrix(const Eigen::Isometry3d& pose) {
  Eigen::Matrix4d m = pose.matrix();
  m.row(3) << 0.0, 0.0, 0.0, 1.0;
  return m;
}

/// The data of out, which must be a writable C-contiguous float64 array of exactly that shape; else ValueError.
double* writable_float64(const pyb::handle& out, const char* name, std::initializer_list<pyb::ssize_t> shape) {
  const double* data = float64_data(out, shape);
  if (data == nullptr || !pyb::reinterpret_borrow<pyb::array>(out).writeable())
    throw pyb::value_error(std::string(name) + ": expected a writable C-contiguous float64 array of shape (" + [&] {
      std::string s;
      for (pyb::ssize_t extent : shape) s += (s.empty() ? "" : ", ") + std::to_string(extent);
      return s;
    }() + ")");
  return const_cast<double*>(data);
}

/// The tool pose for q (model.dof() finite values): the chain pass of forward_kinematics without the
/// capsules it also places, so fk() pays for what it returns. Leaves the robot's workspace untouched.
Eigen::Isometry3d tool_pose_for(const RobotModel& model, const double* q) noexcept {
  const KinematicChain& chain = model.chain();
  if (chain.segment_count() == 0) return model.base_pose();
  std::array<Eigen::Isometry3d, kMaxSegments> frames;
  chain_forward(chain, model.base_pose(), q, frames.data());
  return frames[static_cast<std::size_t>(chain.segment_count() - 1)];
}

/// The 4x4 homogeneous matrix of pose, row-major, into p[0..16).
void write_pose(const Eigen::Isometry3d& pose, double* p) noexcept {
  const Eigen::Matrix4d m = matrix(pose);
  for (int a = 0; a < 4; ++a)
    for (int b = 0; b < 4; ++b) p[4 * a + b] = m(a, b);
}

std::string fspath(const pyb::handle& value, const char* name) {
  try {
    return pyb::str(pyb::module_::import("os").attr("fspath")(value)).cast<std::string>();
  } catch (const pyb::error_already_set&) {
    throw pyb::value_error(std::string(name) + ": expected a str or os.PathLike");
  }
}

std::vector<CapsuleSpec> capsule_specs_from(const pyb::handle& value) {
  if (value.is_none()) return {};
  if (pyb::isinstance<pyb::str>(value) || pyb::hasattr(value, "__fspath__")) {
    const std::string path = fspath(value, "capsules");
    try {
      return RobotModel::read_capsule_file(path);
    } catch (const std::exception& e) {
      throw pyb::value_error(e.what());
    }
  }
  if (!pyb::isinstance<pyb::sequence>(value))
    throw pyb::value_error("capsules: expected None, a TOML path or a list of dicts");
  std::vector<CapsuleSpec> specs;
  const auto seq = pyb::reinterpret_borrow<pyb::sequence>(value);
  for (std::size_t i = 0; i < seq.size(); ++i) {
    const std::string where = "capsules[" + std::to_string(i) + "]";
    const pyb::object item = seq[i];
    if (!pyb::isinstance<pyb::dict>(item)) throw pyb::value_error(where + ": expected a dict");
    const auto d = pyb::reinterpret_borrow<pyb::dict>(item);
    for (const auto& kv : d) {
      const std::string key = pyb::str(kv.first).cast<std::string>();
      if (key != "name" && key != "link" && key != "p0" && key != "p1" && key != "radius" && key != "checked")
        throw pyb::value_error(where + ": unknown key '" + key + "'");
    }
    const auto require = [&](const char* key) {
      if (!d.contains(key)) throw pyb::value_error(where + ": missing key '" + key + "'");
      return d[key];
    };
    CapsuleSpec spec;
    spec.name = pyb::str(require("name")).cast<std::string>();
    spec.link = pyb::str(require("link")).cast<std::string>();
    spec.p0 = checked_vector3(require("p0"), (where + ".p0").c_str());
    spec.p1 = checked_vector3(require("p1"), (where + ".p1").c_str());
    const pyb::object radius = require("radius");
    try {
      spec.radius = radius.cast<double>();
    } catch (const pyb::cast_error&) {
      throw pyb::value_error(where + ".radius: expected a number");
    }
    if (!std::isfinite(spec.radius)) throw pyb::value_error(where + ".radius: NaN or infinite value");
    if (d.contains("checked")) spec.checked = pyb::bool_(d["checked"]).cast<bool>();
    specs.push_back(spec);
  }
  return specs;
}

/// Runs a loader and turns every setup exception into ValueError (the message names the file/field).
template <class F>
PyRobot load(F&& loader) {
  try {
    return PyRobot(loader());
  } catch (const pyb::error_already_set&) {
    throw;
  } catch (const std::exception& e) {
    throw pyb::value_error(e.what());
  }
}

/// Checks the Python arguments (ValueError naming them), then runs the noexcept IK.
IkResult solve_ik(PyRobot& r, const pyb::handle& pose, const pyb::handle& q_seed, bool hold_orientation,
                  bool position_only, int max_iterations, double position_tolerance_m, double orientation_tolerance_rad,
                  JointVector& q) {
  const Eigen::Isometry3d target = pose_from(pose, "pose");
  const JointVector seed = joint_vector_from(q_seed, "q_seed", r.model.dof());
  if (hold_orientation && position_only)
    throw pyb::value_error("hold_orientation and position_only exclude each other");
  if (max_iterations < 0) throw pyb::value_error("max_iterations: must be >= 0");
  if (!(position_tolerance_m > 0.0)) throw pyb::value_error("position_tolerance_m: must be > 0");
  if (!(orientation_tolerance_rad > 0.0)) throw pyb::value_error("orientation_tolerance_rad: must be > 0");
  IkOptions options;
  options.mode =
      hold_orientation ? IkMode::PositionHoldSeedOrientation : (position_only ? IkMode::PositionOnly : IkMode::Pose);
  options.max_iterations = max_iterations;
  options.position_tolerance_m = position_tolerance_m;
  options.orientation_tolerance_rad = orientation_tolerance_rad;
  q = seed;
  return inverse_kinematics(r.model, r.data, target, seed, q, options);
}

}  // namespace

void bind_kinematics(pyb::module_& m) {
  pyb::enum_<IkStatus>(m, "IkStatus", "Outcome of RobotModel.ik_detailed (negative: error, q untouched).")
      .value("Converged", IkStatus::Converged)
      .value("NotConverged", IkStatus::NotConverged)
      .value("JointLimits", IkStatus::JointLimits)
      .value("ErrorInvalidInput", IkStatus::ErrorInvalidInput)
      .value("ErrorUnreachable", IkStatus::ErrorUnreachable)
      .value("ErrorOutsideLimits", IkStatus::ErrorOutsideLimits);

  pyb::class_<IkResult>(m, "IkResult", "Status and residuals of one inverse-kinematics solve.")
      .def_readonly("status", &IkResult::status)
      .def_readonly("position_error_m", &IkResult::position_error_m, "|p_target - p| at the returned q (m).")
      .def_readonly("orientation_error_rad", &IkResult::orientation_error_rad,
                    "Angle of R_target R^T at the returned q (rad).")
      .def_readonly("iterations", &IkResult::iterations, "Jacobian solves spent.")
      .def("__repr__", [](const IkResult& r) {
        char buffer[160];
        std::snprintf(buffer, sizeof buffer,
                      "(status=%s, position_error_m=%.3g, orientation_error_rad=%.3g, iterations=%d)",
                      to_string(r.status), r.position_error_m, r.orientation_error_rad, r.iterations);
        return std::string("IkResult") + buffer;
      });

  pyb::class_<PyRobot>(m, "RobotModel",
                       "A robot: kinematic chain from a URDF, joint limits, link capsules and a base pose in the "
                       "world frame. Metres, radians, seconds. The tool frame is the tip link's frame.")
      .def_static(
          "from_urdf",
          [](const pyb::handle& path_or_xml, const std::string& base_link, const std::string& tip_link,
             const pyb::handle& capsules, const pyb::handle& base_pose) {
            const std::vector<CapsuleSpec> specs = capsule_specs_from(capsules);
            const Eigen::Isometry3d base = pose_from(base_pose, "base_pose");
            bool is_xml = false;
            std::string text;
            if (pyb::isinstance<pyb::str>(path_or_xml)) {
              text = path_or_xml.cast<std::string>();
              const auto first = text.find_first_not_of(" \t\r\n");
              is_xml = first != std::string::npos && text[first] == '<';
            } else {
              text = fspath(path_or_xml, "path_or_xml");
            }
            return load([&] {
              return is_xml ? RobotModel::from_urdf_string(text, base_link, tip_link, specs, base)
                            : RobotModel::from_urdf_file(text, base_link, tip_link, specs, base);
            });
          },
          pyb::arg("path_or_xml"), pyb::arg("base_link"), pyb::arg("tip_link"), pyb::arg("capsules") = pyb::none(),
          pyb::arg("base_pose") = pyb::none(),
          "Loads the chain base_link -> tip_link of a URDF (a path, or XML text starting with '<'). capsules: None, "
          "a TOML path with [[capsules]] tables, or a list of dicts {name, link, p0, p1, radius, checked=True}. "
          "base_pose: 4x4 homogeneous matrix (world <- base link) or None for the identity. ValueError on bad input.")
      .def_static(
          "from_description",
          [](const pyb::handle& toml_path, const pyb::handle& base_pose) {
            const std::string path = fspath(toml_path, "toml_path");
            const Eigen::Isometry3d base = pose_from(base_pose, "base_pose");
            return load([&] { return RobotModel::from_description_file(path, base); });
          },
          pyb::arg("toml_path"), pyb::arg("base_pose") = pyb::none(),
          "Loads a robot description TOML ([robot] urdf/base_link/tip_link, [[capsules]], [joints.<name>] a_max).")
      .def_property_readonly("name", [](const PyRobot& r) { return r.model.name(); })
      .def_property_readonly("num_joints", [](const PyRobot& r) { return r.model.dof(); })
      .def_property_readonly("joint_names", [](const PyRobot& r) { return r.model.joint_names(); })
      .def_property_readonly(
          "joint_types",
          [](const PyRobot& r) {
            std::vector<std::string> types;
            const KinematicChain& chain = r.model.chain();
            for (int i = 0; i < chain.segment_count(); ++i)
              if (chain.segment(i).q_index >= 0) types.emplace_back(to_string(chain.segment(i).type));
            return types;
          },
          "'revolute' or 'prismatic' for each joint, in q order (a prismatic joint's q is in m, its limits in m/s "
          "and m/s^2).")
      .def_property_readonly("base_link", [](const PyRobot& r) { return r.model.base_link(); })
      .def_property_readonly("tip_link", [](const PyRobot& r) { return r.model.tip_link(); })
      .def_property_readonly(
          "lower", [](const PyRobot& r) { return vector_array(r.model.lower()); },
          "Lower position limits (rad or m; -inf for continuous joints).")
      .def_property_readonly(
          "upper", [](const PyRobot& r) { return vector_array(r.model.upper()); },
          "Upper position limits (rad or m; +inf for continuous joints).")
      .def_property_readonly(
          "v_max", [](const PyRobot& r) { return vector_array(r.model.v_max()); },
          "Velocity limits from the URDF (rad/s or m/s; inf where none is given).")
      .def_property_readonly(
          "a_max",
          [](const PyRobot& r) -> pyb::object {
            if (!r.model.has_a_max()) return pyb::none();
            return vector_array(r.model.a_max());
          },
          "Acceleration limits from the description (rad/s^2; inf for joints without one), or None.")
      .def_property(
          "base_pose", [](const PyRobot& r) { return matrix(r.model.base_pose()); },
          [](PyRobot& r, const pyb::handle& pose) {
            const Eigen::Isometry3d base = pose_from(pose, "base_pose");
            r.model.set_base_pose(base);
          },
          "World <- base link, 4x4 homogeneous matrix.")
      .def_property_readonly(
          "link_names", [](const PyRobot& r) { return r.model.segment_link_names(); },
          "Frame of every chain segment (the child link of each joint, moving or fixed).")
      .def_property_readonly("capsule_names",
                             [](const PyRobot& r) {
                               std::vector<std::string> names;
                               for (int i = 0; i < r.model.capsule_count(); ++i)
                                 names.push_back(r.model.capsule_name(i));
                               return names;
                             })
      .def_property_readonly(
          "capsule_checked",
          [](const PyRobot& r) { return per_capsule(r.model, [&](int i) { return r.model.capsule_checked(i); }); },
          "True for the capsules that take part in robot-robot checks.")
      .def_property_readonly(
          "capsule_fixed",
          [](const PyRobot& r) { return per_capsule(r.model, [&](int i) { return r.model.capsule_fixed(i); }); },
          "True for the capsules whose shape no joint changes (the base link's, and those a joint only turns "
          "about their own axis): they stand where the robot is mounted and are not checked against obstacles.")
      .def(
          "fk",
          [](PyRobot& r, const pyb::handle& q, const pyb::handle& out) -> pyb::object {
            const int n = r.model.dof();
            if (pyb::array::check_(q) && pyb::detail::array_proxy(q.ptr())->nd == 2) {  // a batch (K, n)
              const auto qs = checked_array(q, "q", {-1, n});
              const pyb::ssize_t count = qs.shape(0);
              pyb::object result;
              double* p = nullptr;
              if (out.is_none()) {
                pyb::array_t<double> fresh({count, pyb::ssize_t{4}, pyb::ssize_t{4}});
                p = fresh.mutable_data();
                result = std::move(fresh);
              } else {
                p = writable_float64(out, "out", {count, 4, 4});
                result = pyb::reinterpret_borrow<pyb::object>(out);
              }
              for (pyb::ssize_t k = 0; k < count; ++k)
                write_pose(tool_pose_for(r.model, qs.data() + k * n), p + 16 * k);
              return result;
            }
            const double* data = float64_data(q, {n});
            JointVector converted;
            if (data == nullptr || !all_finite(data, n)) {
              converted = joint_vector_from(q, "q", n);
              data = converted.data();
            }
            const Eigen::Isometry3d pose = tool_pose_for(r.model, data);
            if (out.is_none()) {
              // One new array written in place: casting an Eigen matrix copies it to the heap and wraps
              // it in a capsule-owned array (two allocations and a capsule per call).
              pyb::array_t<double> fresh({pyb::ssize_t{4}, pyb::ssize_t{4}});
              write_pose(pose, fresh.mutable_data());
              return std::move(fresh);
            }
            write_pose(pose, writable_float64(out, "out", {4, 4}));
            return pyb::reinterpret_borrow<pyb::object>(out);
          },
          pyb::arg("q"), pyb::arg("out") = pyb::none(),
          "Tool (tip link) pose in the world for joint vector q, 4x4; for a batch q of shape (K, n), the K "
          "poses (K, 4, 4). out: a writable float64 array of that shape to fill and return instead of a new "
          "one (for loops).")
      .def(
          "frames",
          [](PyRobot& r, const pyb::handle& q, const pyb::handle& out) -> pyb::object {
            const JointVector qv = joint_vector_from(q, "q", r.model.dof());
            forward_kinematics(r.model, r.data, qv);
            const int n = r.model.dof();
            pyb::object result;
            double* p = nullptr;
            if (out.is_none()) {
              pyb::array_t<double> fresh({n + 1, 4, 4});
              p = fresh.mutable_data();
              result = std::move(fresh);
            } else {
              p = writable_float64(out, "out", {n + 1, 4, 4});
              result = pyb::reinterpret_borrow<pyb::object>(out);
            }
            for (int k = 0; k <= n; ++k)
              write_pose(k == 0 ? r.data.base_pose_world : r.data.joint_frame(k - 1), p + 16 * k);
            return result;
          },
          pyb::arg("q"), pyb::arg("out") = pyb::none(),
          "World poses (n+1, 4, 4): [0] the base link, [j+1] the frame of joint j's child link (the URDF joint "
          "frame, after its motion). The tool frame is fk(q). out: a writable float64 (n+1, 4, 4) array to fill "
          "and return instead of a new one.")
      .def(
          "capsules",
          [](PyRobot& r, const pyb::handle& q) {
            const JointVector qv = joint_vector_from(q, "q", r.model.dof());
            forward_kinematics(r.model, r.data, qv);
            const int count = r.data.capsule_count();
            pyb::array_t<double> segments({count, 2, 3});
            pyb::array_t<double> radii(count);
            double* s = segments.mutable_data();
            for (int i = 0; i < count; ++i) {
              const Capsule& c = r.data.capsules()[i];
              for (int a = 0; a < 3; ++a) {
                s[6 * i + a] = c.p0[a];
                s[6 * i + 3 + a] = c.p1[a];
              }
              radii.mutable_data()[i] = c.radius;
            }
            return pyb::make_tuple(segments, radii);
          },
          pyb::arg("q"), "World capsules for q: segments (m, 2, 3) and radii (m,), in capsule_names order.")
      .def(
          "ik",
          [](PyRobot& r, const pyb::handle& pose, const pyb::handle& q_seed, bool hold_orientation, bool position_only,
             const IntArg& max_iterations, double position_tolerance_m, double orientation_tolerance_rad) {
            JointVector q;
            const IkResult result =
                solve_ik(r, pose, q_seed, hold_orientation, position_only, int32_from(max_iterations, "max_iterations"),
                         position_tolerance_m, orientation_tolerance_rad, q);
            pyb::array_t<double> residual(2);
            residual.mutable_data()[0] = result.position_error_m;
            residual.mutable_data()[1] = result.orientation_error_rad;
            return pyb::make_tuple(vector_array(q), result.status == IkStatus::Converged, residual);
          },
          pyb::arg("pose"), pyb::arg("q_seed"), pyb::kw_only(), pyb::arg("hold_orientation") = false,
          pyb::arg("position_only") = false, pyb::arg("max_iterations") = IkOptions{}.max_iterations,
          pyb::arg("position_tolerance_m") = IkOptions{}.position_tolerance_m,
          pyb::arg("orientation_tolerance_rad") = IkOptions{}.orientation_tolerance_rad,
          "Inverse kinematics of a 4x4 tool pose in the world, seeded from q_seed: returns (q, ok, residual) "
          "with residual = [position error (m), orientation error (rad)] at q. q is always within the limits; "
          "failures are reported (ok False), never raised. hold_orientation: reach pose's position with the "
          "orientation the robot has at q_seed; position_only: orientation free.")
      .def(
          "ik_detailed",
          [](PyRobot& r, const pyb::handle& pose, const pyb::handle& q_seed, bool hold_orientation, bool position_only,
             const IntArg& max_iterations, double position_tolerance_m, double orientation_tolerance_rad) {
            JointVector q;
            const IkResult result =
                solve_ik(r, pose, q_seed, hold_orientation, position_only, int32_from(max_iterations, "max_iterations"),
                         position_tolerance_m, orientation_tolerance_rad, q);
            return pyb::make_tuple(vector_array(q), result);
          },
          pyb::arg("pose"), pyb::arg("q_seed"), pyb::kw_only(), pyb::arg("hold_orientation") = false,
          pyb::arg("position_only") = false, pyb::arg("max_iterations") = IkOptions{}.max_iterations,
          pyb::arg("position_tolerance_m") = IkOptions{}.position_tolerance_m,
          pyb::arg("orientation_tolerance_rad") = IkOptions{}.orientation_tolerance_rad,
          "Like ik() but returns (q, IkResult) with the status and iteration count.")
      .def_property_readonly(
          "ik_kind", [](const PyRobot& r) { return std::string(to_string(r.model.ik_kind())); },
          "'opw' when the robot has a closed-form IK (six revolute joints, ortho-parallel base, spherical wrist; "
          "detected from the chain and confirmed numerically, or given by [ik.opw]), else 'numeric'.")
      .def_property_readonly(
          "opw_parameters",
          [](const PyRobot& r) -> pyb::object {
            if (r.model.ik_kind() != IkKind::Opw) return pyb::none();
            const OpwParameters& p = r.model.opw_kinematics().parameters;
            pyb::dict d;
            d["a1_m"] = p.a1;
            d["a2_m"] = p.a2;
            d["b_m"] = p.b;
            d["c1_m"] = p.c1;
            d["c2_m"] = p.c2;
            d["c3_m"] = p.c3;
            d["c4_m"] = p.c4;
            d["offsets_rad"] = std::vector<double>(p.offsets_rad.begin(), p.offsets_rad.end());
            d["sign_corrections"] = std::vector<int>(p.sign_corrections.begin(), p.sign_corrections.end());
            return std::move(d);
          },
          "The OPW parameters (the keys of an [ik.opw] table) when ik_kind is 'opw', else None. They describe the "
          "chain from an OPW base frame to an OPW flange frame, which may differ from the base and tip links by "
          "fixed transforms.")
      .def(
          "ik_solutions",
          [](PyRobot& r, const pyb::handle& pose, const pyb::handle& seed) {
            if (pose.is_none()) throw pyb::value_error("pose: expected a 4x4 homogeneous matrix, got None");
            const Eigen::Isometry3d target = pose_from(pose, "pose");
            const JointVector q_seed =
                seed.is_none() ? JointVector::Zero(r.model.dof()) : joint_vector_from(seed, "seed", r.model.dof());
            if (r.model.ik_kind() != IkKind::Opw)
              throw pyb::value_error("ik_solutions: robot '" + r.model.name() +
                                     "' has no closed-form IK (ik_kind 'numeric'); use ik(pose, q_seed)");
            OpwSolutions solutions;
            opw_inverse(r.model.opw_kinematics(), r.model.base_pose().inverse(Eigen::Isometry) * target,
                        OpwJoints(q_seed), OpwJoints(r.model.lower()), OpwJoints(r.model.upper()), solutions);
            pyb::array_t<double> out({solutions.count, 6});
            double* o = out.mutable_data();
            for (int i = 0; i < solutions.count; ++i)
              for (int j = 0; j < 6; ++j) o[6 * i + j] = solutions.q[static_cast<std::size_t>(i)][j];
            return out;
          },
          pyb::arg("pose"), pyb::arg("seed") = pyb::none(),
          "All joint vectors within the limits whose tool frame is the 4x4 world pose, as a (k, n) array, nearest "
          "to seed (Euclidean joint distance; None: the zero vector) first, each angle unwrapped by whole turns "
          "towards the seed where the limits allow. k = 0 when the pose is unreachable or only reachable outside "
          "the limits. At a singular pose the free joint keeps the seed's value. Only for ik_kind 'opw' "
          "(ValueError otherwise).")
      .def(
          "set_tool_capsule",
          [](PyRobot& r, const pyb::handle& p0, const pyb::handle& p1, double radius) {
            const Eigen::Vector3d a = checked_vector3(p0, "p0");
            const Eigen::Vector3d b = checked_vector3(p1, "p1");
            if (!std::isfinite(radius)) throw pyb::value_error("radius: NaN or infinite value");
            if (radius < 0.0) throw pyb::value_error("radius: must be >= 0, got " + std::to_string(radius));
            r.model.set_tool_capsule(a, b, radius);
          },
          pyb::arg("p0"), pyb::arg("p1"), pyb::arg("radius"),
          "Tool/workpiece capsule, end points in the tool frame (m); always checked; listed last as 'tool'.")
      .def("clear_tool_capsule", [](PyRobot& r) { r.model.clear_tool_capsule(); })
      .def("__repr__", [](const PyRobot& r) {
        return "RobotModel('" + r.model.name() + "', " + std::to_string(r.model.dof()) + " joints, " +
               std::to_string(r.model.capsule_count()) + " capsules, " + r.model.base_link() + " -> " +
               r.model.tip_link() + ")";
      });
}

}  // namespace ssvplan::py
