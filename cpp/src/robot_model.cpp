#include "ssvplan/robot_model.hpp"

#include <cmath>
#include <filesystem>
#include <limits>
#include <random>
#include <set>
#include <sstream>
#include <stdexcept>

#include <toml++/toml.h>

#include "opw_from_chain.hpp"
#include "urdf_chain.hpp"

namespace ssvplan {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

JointVector to_joint_vector(const std::vector<double>& v) {
  JointVector out(static_cast<Eigen::Index>(v.size()));
  for (std::size_t i = 0; i < v.size(); ++i) out[static_cast<Eigen::Index>(i)] = v[i];
  return out;
}

void check_pose(const Eigen::Isometry3d& pose, const std::string& what) {
  if (!pose.matrix().allFinite()) throw std::invalid_argument(what + ": contains NaN or infinite values");
  if (!within_max_coordinate(pose.translation()))
    throw std::invalid_argument(what + ": translation beyond 2^101 m (kMaxCoordinate, about 2.5e30)");
  const Eigen::Matrix3d r = pose.linear();
  if (!((r * r.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() < 1e-9) || !(r.determinant() > 0.0))
    throw std::invalid_argument(what + ": rotation is not orthonormal with determinant +1");
  const auto bottom = pose.matrix().row(3);
  if (bottom(0) != 0.0 || bottom(1) != 0.0 || bottom(2) != 0.0 || bottom(3) != 1.0)
    throw std::invalid_argument(what + ": last row is not (0, 0, 0, 1)");
}

RobotModel from_urdf_xml(const std::string& xml, const std::string& source, const std::string& name,
                         const std::string& base_link, const std::string& tip_link,
                         const std::vector<CapsuleSpec>& capsule_specs, const Eigen::Isometry3d& base_pose) {
  const auto urdf_model = detail::parse_urdf(xml, source);
  detail::UrdfChainInfo info;
  const KDL::Chain kdl_chain = detail::kdl_chain_from_urdf(*urdf_model, base_link, tip_link, source, info);
  if (kdl_chain.getNrOfJoints() == 0)
    throw std::invalid_argument(source + ": chain '" + base_link + "' -> '" + tip_link + "' has no moving joint");
  if (kdl_chain.getNrOfJoints() > static_cast<unsigned>(kMaxDof))
    throw std::invalid_argument(source + ": chain has " + std::to_string(kdl_chain.getNrOfJoints()) +
                                " joints, more than kMaxDof = " + std::to_string(kMaxDof));
  if (kdl_chain.getNrOfSegments() > static_cast<unsigned>(kMaxSegments))
    throw std::invalid_argument(source + ": chain has " + std::to_string(kdl_chain.getNrOfSegments()) +
                                " segments, more than kMaxSegments = " + std::to_string(kMaxSegments));
  KinematicChain chain = detail::kinematic_chain_from_kdl(kdl_chain);
  return RobotModel(name.empty() ? urdf_model->getName() : name, chain, base_link, tip_link, info.joint_names,
                    info.segment_links, to_joint_vector(info.lower), to_joint_vector(info.upper),
                    to_joint_vector(info.v_max), capsule_specs, base_pose);
}

// ---- TOML helpers: every error names the file and the field.

std::string field(const std::string& file, const std::string& path) { return file + ": " + path; }

void check_keys(const toml::table& table, const std::set<std::string>& allowed, const std::string& where) {
  for (const auto& [key, value] : table) {
    (void)value;
    if (!allowed.count(std::string(key.str())))
      throw std::invalid_argument(where + ": unknown key '" + std::string(key.str()) + "'");
  }
}

std::string get_string(const toml::table& table, const char* key, const std::string& where) {
  const auto node = table[key];
  if (!node) throw std::invalid_argument(where + ": missing key '" + key + "'");
  const auto value = node.value<std::string>();
  if (!value || !node.is_string()) throw std::invalid_argument(where + "." + key + ": expected a string");
  return *value;
}

double get_number(const toml::node_view<const toml::node> node, const std::string& where) {
  if (!node.is_number()) throw std::invalid_argument(where + ": expected a number");
  const double value = *node.value<double>();
  if (!std::isfinite(value)) throw std::invalid_argument(where + ": NaN or infinite value");
  return value;
}

Eigen::Vector3d get_vector3(const toml::table& table, const char* key, const std::string& where) {
  const auto node = table[key];
  if (!node) throw std::invalid_argument(where + ": missing key '" + key + "'");
  const toml::array* array = node.as_array();
  if (!array || array->size() != 3)
    throw std::invalid_argument(where + "." + key + ": expected an array of 3 numbers (metres)");
  Eigen::Vector3d v;
  for (int i = 0; i < 3; ++i)
    v[i] = get_number(toml::node_view<const toml::node>(array->get(static_cast<std::size_t>(i))),
                      where + "." + key + "[" + std::to_string(i) + "]");
  return v;
}

std::vector<CapsuleSpec> capsules_from_table(const toml::table& root, const std::string& file) {
  std::vector<CapsuleSpec> specs;
  const auto node = root["capsules"];
  if (!node) return specs;
  const toml::array* array = node.as_array();
  if (!array) throw std::invalid_argument(field(file, "capsules") + ": expected an array of tables [[capsules]]");
  for (std::size_t i = 0; i < array->size(); ++i) {
    const std::string where = field(file, "capsules[" + std::to_string(i) + "]");
    const toml::table* t = array->get(i)->as_table();
    if (!t) throw std::invalid_argument(where + ": expected a table");
    check_keys(*t, {"name", "link", "p0", "p1", "radius", "checked"}, where);
    CapsuleSpec spec;
    spec.name = get_string(*t, "name", where);
    spec.link = get_string(*t, "link", where);
    spec.p0 = get_vector3(*t, "p0", where);
    spec.p1 = get_vector3(*t, "p1", where);
    const auto radius = (*t)["radius"];
    if (!radius) throw std::invalid_argument(where + ": missing key 'radius'");
    spec.radius = get_number(radius, where + ".radius");
    if (const auto checked = (*t)["checked"]) {
      if (!checked.is_boolean()) throw std::invalid_argument(where + ".checked: expected true or false");
      spec.checked = *checked.value<bool>();
    }
    specs.push_back(spec);
  }
  return specs;
}

/// The [ik.opw] table: every key required, lengths in metres, offsets in radians, signs +1 or -1.
OpwParameters opw_table(const toml::table& t, const std::string& where) {
  check_keys(t, {"a1_m", "a2_m", "b_m", "c1_m", "c2_m", "c3_m", "c4_m", "offsets_rad", "sign_corrections"}, where);
  OpwParameters p;
  const auto length = [&](const char* key) {
    const auto node = t[key];
    if (!node) throw std::invalid_argument(where + ": missing key '" + key + "'");
    return get_number(node, where + "." + key);
  };
  p.a1 = length("a1_m");
  p.a2 = length("a2_m");
  p.b = length("b_m");
  p.c1 = length("c1_m");
  p.c2 = length("c2_m");
  p.c3 = length("c3_m");
  p.c4 = length("c4_m");
  if (p.c2 == 0.0) throw std::invalid_argument(where + ".c2_m: must not be 0");
  if (p.a2 == 0.0 && p.c3 == 0.0) throw std::invalid_argument(where + ".c3_m: a2_m and c3_m must not both be 0");
  const auto six = [&](const char* key) -> const toml::array& {
    const auto node = t[key];
    if (!node) throw std::invalid_argument(where + ": missing key '" + key + "'");
    const toml::array* array = node.as_array();
    if (!array || array->size() != 6)
      throw std::invalid_argument(where + "." + key + ": expected an array of 6 values");
    return *array;
  };
  const toml::array& offsets = six("offsets_rad");
  for (std::size_t j = 0; j < 6; ++j)
    p.offsets_rad[j] = get_number(toml::node_view<const toml::node>(offsets.get(j)),
                                  where + ".offsets_rad[" + std::to_string(j) + "]");
  const toml::array& signs = six("sign_corrections");
  for (std::size_t j = 0; j < 6; ++j) {
    const std::string sw = where + ".sign_corrections[" + std::to_string(j) + "]";
    const double v = get_number(toml::node_view<const toml::node>(signs.get(j)), sw);
    if (v != 1.0 && v != -1.0) throw std::invalid_argument(sw + ": expected 1 or -1");
    p.sign_corrections[j] = v > 0.0 ? 1 : -1;
  }
  return p;
}

toml::table parse_toml_file(const std::string& path) {
  const std::string text = detail::read_text_file(path, "robot description");
  try {
    return toml::parse(text, path);
  } catch (const toml::parse_error& e) {
    std::ostringstream message;
    message << path << ":" << e.source().begin.line << ":" << e.source().begin.column
            << ": TOML syntax error: " << e.description();
    throw std::invalid_argument(message.str());
  }
}

}  // namespace

RobotModel::RobotModel(std::string name, KinematicChain chain, std::string base_link, std::string tip_link,
                       std::vector<std::string> joint_names, std::vector<std::string> segment_links, JointVector lower,
                       JointVector upper, JointVector v_max, const std::vector<CapsuleSpec>& capsule_specs,
                       const Eigen::Isometry3d& base_pose)
    : name_(std::move(name)),
      chain_(chain),
      base_link_(std::move(base_link)),
      tip_link_(std::move(tip_link)),
      joint_names_(std::move(joint_names)),
      segment_links_(std::move(segment_links)),
      lower_(std::move(lower)),
      upper_(std::move(upper)),
      v_max_(std::move(v_max)) {
  const auto n = static_cast<std::size_t>(chain_.dof());
  if (joint_names_.size() != n || static_cast<std::size_t>(lower_.size()) != n ||
      static_cast<std::size_t>(upper_.size()) != n || static_cast<std::size_t>(v_max_.size()) != n)
    throw std::invalid_argument("robot '" + name_ + "': expected " + std::to_string(n) +
                                " joint names and limits, got " + std::to_string(joint_names_.size()));
  if (segment_links_.size() != static_cast<std::size_t>(chain_.segment_count()))
    throw std::invalid_argument("robot '" + name_ + "': expected " + std::to_string(chain_.segment_count()) +
                                " segment link names, got " + std::to_string(segment_links_.size()));
  for (std::size_t j = 0; j < n; ++j) {
    const auto i = static_cast<Eigen::Index>(j);
    if (std::isnan(lower_[i]) || std::isnan(upper_[i]) || !(lower_[i] <= upper_[i]))
      throw std::invalid_argument("robot '" + name_ + "': joint '" + joint_names_[j] + "': bad limits");
    if (!(v_max_[i] > 0.0))
      throw std::invalid_argument("robot '" + name_ + "': joint '" + joint_names_[j] + "': v_max must be > 0");
  }
  a_max_ = JointVector::Constant(static_cast<Eigen::Index>(n), kInf);
  set_base_pose(base_pose);

  if (capsule_specs.size() > static_cast<std::size_t>(kMaxCapsules - 1))
    throw std::invalid_argument("robot '" + name_ + "': " + std::to_string(capsule_specs.size()) +
                                " capsules, at most kMaxCapsules - 1 = " + std::to_string(kMaxCapsules - 1) +
                                " (one place is kept for the tool capsule)");
  std::set<std::string> names;
  for (std::size_t c = 0; c < capsule_specs.size(); ++c) {
    const CapsuleSpec& spec = capsule_specs[c];
    const std::string where = "robot '" + name_ + "': capsule '" + spec.name + "'";
    if (spec.name.empty())
      throw std::invalid_argument("robot '" + name_ + "': capsule " + std::to_string(c) + " has no name");
    if (spec.name == kToolCapsuleName)
      throw std::invalid_argument(where + ": the name is reserved for the tool capsule");
    if (!names.insert(spec.name).second) throw std::invalid_argument(where + ": duplicate name");
    if (!spec.p0.allFinite() || !spec.p1.allFinite() || !std::isfinite(spec.radius))
      throw std::invalid_argument(where + ": NaN or infinite value");
    if (!is_valid(Capsule{spec.p0, spec.p1, std::abs(spec.radius)}))
      throw std::invalid_argument(where + ": a coordinate or the radius beyond 2^101 m (kMaxCoordinate, about 2.5e30)");
    if (spec.radius < 0.0) throw std::invalid_argument(where + ": negative radius " + std::to_string(spec.radius));
    int frame = -2;
    if (spec.link == base_link_) {
      frame = -1;
    } else {
      for (std::size_t s = 0; s < segment_links_.size(); ++s)
        if (segment_links_[s] == spec.link) frame = static_cast<int>(s);
    }
    if (frame == -2) {
      std::string known = base_link_;
      for (const auto& l : segment_links_) known += ", " + l;
      throw std::invalid_argument(where + ": unknown link '" + spec.link + "' (links of the chain: " + known + ")");
    }
    capsule_frame_[c] = frame;
    capsule_local_[c] = Capsule{spec.p0, spec.p1, spec.radius};
    capsule_checked_[c] = spec.checked;
  }
  capsule_specs_ = capsule_specs;
  link_capsule_count_ = static_cast<int>(capsule_specs.size());
  find_fixed_capsules();

  const detail::OpwDerivation opw = detail::detect_opw(chain_, lower_, upper_);
  if (opw.ok) {
    ik_kind_ = IkKind::Opw;
    opw_ = opw.kinematics;
  }
}

RobotModel RobotModel::from_urdf_file(const std::string& urdf_path, const std::string& base_link,
                                      const std::string& tip_link, const std::vector<CapsuleSpec>& capsule_specs,
                                      const Eigen::Isometry3d& base_pose) {
  const std::string xml = detail::read_text_file(urdf_path, "URDF");
  return from_urdf_xml(xml, urdf_path, "", base_link, tip_link, capsule_specs, base_pose);
}

RobotModel RobotModel::from_urdf_string(const std::string& urdf_xml, const std::string& base_link,
                                        const std::string& tip_link, const std::vector<CapsuleSpec>& capsule_specs,
                                        const Eigen::Isometry3d& base_pose) {
  return from_urdf_xml(urdf_xml, "<urdf string>", "", base_link, tip_link, capsule_specs, base_pose);
}

std::vector<CapsuleSpec> RobotModel::read_capsule_file(const std::string& toml_path) {
  return capsules_from_table(parse_toml_file(toml_path), toml_path);
}

RobotModel RobotModel::from_description_file(const std::string& toml_path, const Eigen::Isometry3d& base_pose) {
  const toml::table root = parse_toml_file(toml_path);
  check_keys(root, {"robot", "joints", "capsules", "ik"}, toml_path);
  const toml::table* robot = root["robot"].as_table();
  if (!robot) throw std::invalid_argument(field(toml_path, "robot") + ": missing table [robot]");
  const std::string where = field(toml_path, "robot");
  check_keys(*robot, {"name", "urdf", "base_link", "tip_link"}, where);
  const std::string urdf_file = get_string(*robot, "urdf", where);
  const std::string base_link = get_string(*robot, "base_link", where);
  const std::string tip_link = get_string(*robot, "tip_link", where);
  const std::string name =
      (*robot)["name"] ? get_string(*robot, "name", where) : std::filesystem::path(toml_path).stem().string();
  std::filesystem::path urdf_path(urdf_file);
  if (urdf_path.is_relative()) urdf_path = std::filesystem::path(toml_path).parent_path() / urdf_path;

  const std::vector<CapsuleSpec> specs = capsules_from_table(root, toml_path);
  // A URDF that cannot be read is named with the description's field that names it.
  const std::string xml = [&] {
    try {
      return detail::read_text_file(urdf_path.string(), "URDF");
    } catch (const std::runtime_error& e) {
      throw std::runtime_error(field(toml_path, "robot.urdf") + ": " + e.what());
    }
  }();
  RobotModel model = [&] {
    try {
      return from_urdf_xml(xml, urdf_path.string(), name, base_link, tip_link, specs, base_pose);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(toml_path + ": " + e.what());
    }
  }();

  if (const auto joints_node = root["joints"]) {
    const toml::table* joints = joints_node.as_table();
    if (!joints) throw std::invalid_argument(field(toml_path, "joints") + ": expected a table [joints.<name>]");
    JointVector a_max = model.a_max();
    for (const auto& [key, value] : *joints) {
      const std::string joint(key.str());
      const std::string jw = field(toml_path, "joints." + joint);
      int index = -1;
      for (std::size_t j = 0; j < model.joint_names_.size(); ++j)
        if (model.joint_names_[j] == joint) index = static_cast<int>(j);
      if (index < 0) throw std::invalid_argument(jw + ": no moving joint of that name in the chain");
      const toml::table* t = value.as_table();
      if (!t) throw std::invalid_argument(jw + ": expected a table");
      check_keys(*t, {"a_max"}, jw);
      if (const auto a = (*t)["a_max"]) {
        const double v = get_number(a, jw + ".a_max");
        if (!(v > 0.0)) throw std::invalid_argument(jw + ".a_max: must be > 0 (rad/s^2 or m/s^2)");
        a_max[index] = v;
        model.has_a_max_ = true;
      }
    }
    model.a_max_ = a_max;
  }

  if (const auto ik_node = root["ik"]) {
    const toml::table* ik = ik_node.as_table();
    if (!ik) throw std::invalid_argument(field(toml_path, "ik") + ": expected a table [ik]");
    check_keys(*ik, {"opw"}, field(toml_path, "ik"));
    if (const auto opw_node = (*ik)["opw"]) {
      const std::string ow = field(toml_path, "ik.opw");
      const toml::table* t = opw_node.as_table();
      if (!t) throw std::invalid_argument(ow + ": expected a table [ik.opw]");
      model.set_opw_from_table(opw_table(*t, ow), ow);
    }
  }
  // Last, so that every other error of the file is named first. A robot without capsules is invisible to
  // the planner: no distance to it would ever be computed.
  if (specs.empty())
    throw std::invalid_argument(field(toml_path, "capsules") +
                                ": no [[capsules]]: the planner could keep no distance to this robot "
                                "(`ssvplan fit-capsules URDF` fits them)");
  return model;
}

void RobotModel::set_opw_from_table(const OpwParameters& table, const std::string& where) {
  if (chain_.dof() != 6)
    throw std::invalid_argument(where + ": the chain has " + std::to_string(chain_.dof()) +
                                " joints; OPW kinematics need 6 revolute joints");
  OpwKinematics kinematics;
  kinematics.parameters = table;
  const detail::OpwCheck check = detail::check_opw(chain_, kinematics, lower_, upper_);
  if (!detail::opw_check_passes(check)) {
    std::string reason;
    const std::vector<detail::OpwFieldMismatch> fields = detail::opw_table_mismatches(chain_, table, reason);
    std::ostringstream message;
    message.precision(12);
    message << where;
    if (!fields.empty()) {
      message << "." << fields.front().field << ": " << fields.front().table_value << " does not match the chain '"
              << base_link_ << "' -> '" << tip_link_ << "', which gives " << fields.front().chain_value;
      for (std::size_t i = 1; i < fields.size(); ++i)
        message << "; " << fields[i].field << ": " << fields[i].table_value << " (chain: " << fields[i].chain_value
                << ")";
    } else {
      message << ": does not describe the chain '" << base_link_ << "' -> '" << tip_link_ << "'"
              << (reason.empty() ? std::string() : " (" + reason + ")");
    }
    message << ". OPW FK differs from the chain by up to " << check.position_error_m << " m and "
            << check.orientation_error_rad << " rad. The table must describe the chain from its base frame to "
            << "its tip frame, with no further transform; without [ik.opw], ssvplan derives the parameters.";
    throw std::invalid_argument(message.str());
  }
  ik_kind_ = IkKind::Opw;
  opw_ = kinematics;
}

void RobotModel::set_a_max(const JointVector& a_max) {
  if (a_max.size() != dof())
    throw std::invalid_argument("robot '" + name_ + "': a_max: expected " + std::to_string(dof()) + " values, got " +
                                std::to_string(a_max.size()));
  for (int j = 0; j < dof(); ++j)
    if (!(a_max[j] > 0.0))  // +inf allowed (no limit), NaN rejected
      throw std::invalid_argument("robot '" + name_ + "': a_max of joint '" +
                                  joint_names_[static_cast<std::size_t>(j)] + "' must be > 0");
  a_max_ = a_max;
  has_a_max_ = true;
}

void RobotModel::set_base_pose(const Eigen::Isometry3d& base_pose) {
  check_pose(base_pose, "robot '" + name_ + "': base_pose");
  base_pose_ = base_pose;
}

const std::string& RobotModel::capsule_name(int i) const noexcept {
  return i >= link_capsule_count_ ? tool_capsule_name_ : capsule_specs_[static_cast<std::size_t>(i)].name;
}

void RobotModel::find_fixed_capsules() {
  // FK at the zero pose (clipped to the limits), at the middle of the limits and at 16 seeded random joint
  // vectors within them (ranges cut to one turn). A capsule on a moving link is fixed when both its end
  // points stay within 1e-9 m of their zero-pose place in every sample: they are polynomials in the
  // joints' sines and cosines, so end points that stay put over 17 random samples stay put everywhere.
  constexpr double kPi = 3.14159265358979323846;
  const JointVector lo = lower_.cwiseMax(-kPi);
  const JointVector hi = upper_.cwiseMin(kPi);
  std::array<Eigen::Isometry3d, kMaxSegments> reference{};
  std::array<Eigen::Isometry3d, kMaxSegments> sample{};
  const JointVector zero = JointVector::Zero(lo.size()).cwiseMax(lo).cwiseMin(hi);
  chain_forward(chain_, Eigen::Isometry3d::Identity(), zero.data(), reference.data());
  for (int c = 0; c < link_capsule_count_; ++c) capsule_fixed_[static_cast<std::size_t>(c)] = true;
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (int n = 0; n < 17; ++n) {
    JointVector q = 0.5 * (lo + hi);
    if (n > 0)
      for (Eigen::Index j = 0; j < q.size(); ++j) q[j] = lo[j] + unit(rng) * (hi[j] - lo[j]);
    chain_forward(chain_, Eigen::Isometry3d::Identity(), q.data(), sample.data());
    for (int c = 0; c < link_capsule_count_; ++c) {
      const int frame = capsule_frame_[static_cast<std::size_t>(c)];
      if (frame < 0) continue;  // the base link
      const Capsule& local = capsule_local_[static_cast<std::size_t>(c)];
      const auto f = static_cast<std::size_t>(frame);
      const bool stays = (reference[f] * local.p0 - sample[f] * local.p0).norm() <= 1e-9 &&
                         (reference[f] * local.p1 - sample[f] * local.p1).norm() <= 1e-9;
      capsule_fixed_[static_cast<std::size_t>(c)] = capsule_fixed_[static_cast<std::size_t>(c)] && stays;
    }
  }
}

void RobotModel::set_tool_capsule(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1, double radius) {
  if (!p0.allFinite() || !p1.allFinite() || !std::isfinite(radius))
    throw std::invalid_argument("robot '" + name_ + "': tool capsule: NaN or infinite value");
  if (radius < 0.0)
    throw std::invalid_argument("robot '" + name_ + "': tool capsule: negative radius " + std::to_string(radius));
  if (!is_valid(Capsule{p0, p1, radius}))
    throw std::invalid_argument("robot '" + name_ +
                                "': tool capsule: a coordinate or the radius beyond 2^101 m "
                                "(kMaxCoordinate, about 2.5e30)");
  tool_capsule_ = Capsule{p0, p1, radius};
  has_tool_capsule_ = true;
}

RobotData::RobotData(const RobotModel& model)
    : dof(model.dof()),
      segment_count(model.chain().segment_count()),
      base_pose_world(model.base_pose()),
      jacobian(6, model.dof()),
      q_work(model.dof()),
      q_trial(model.dof()) {
  for (int j = 0; j < dof; ++j) joint_segments[static_cast<std::size_t>(j)] = model.chain().joint_segment(j);
  jacobian.setZero();
  q_work.setZero();
  q_trial.setZero();
  forward_kinematics(model, *this, JointVector::Zero(dof));
}

}  // namespace ssvplan
