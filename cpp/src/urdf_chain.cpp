#include "urdf_chain.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <mutex>
#include <set>
#include <sstream>
#include <stdexcept>

#include <console_bridge/console.h>
#include <kdl/frames.hpp>
#include <kdl/joint.hpp>
#include <kdl/segment.hpp>
#include <urdf_parser/urdf_parser.h>

#include "ssvplan/capsule.hpp"

namespace ssvplan::detail {

namespace {

/// Collects console_bridge messages (urdfdom's error reports) instead of printing them.
class CapturingOutputHandler : public console_bridge::OutputHandler {
 public:
  void log(const std::string& text, console_bridge::LogLevel level, const char* /*filename*/, int /*line*/) override {
    if (level < console_bridge::CONSOLE_BRIDGE_LOG_WARN) return;
    if (!messages_.empty()) messages_ += "; ";
    messages_ += text;
  }
  const std::string& messages() const noexcept { return messages_; }

 private:
  std::string messages_;
};

/// Installs a CapturingOutputHandler for its lifetime. console_bridge's handler is process-global, so a
/// mutex serialises parses that run concurrently.
class ScopedCapture {
 public:
  ScopedCapture() : lock_(mutex()) { console_bridge::useOutputHandler(&handler_); }
  ~ScopedCapture() { console_bridge::restorePreviousOutputHandler(); }
  ScopedCapture(const ScopedCapture&) = delete;
  ScopedCapture& operator=(const ScopedCapture&) = delete;
  const std::string& messages() const noexcept { return handler_.messages(); }

 private:
  static std::mutex& mutex() {
    static std::mutex m;
    return m;
  }
  std::lock_guard<std::mutex> lock_;
  CapturingOutputHandler handler_;
};

bool finite(const urdf::Vector3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

const char* urdf_type_name(int type) {
  switch (type) {
    case urdf::Joint::REVOLUTE: return "revolute";
    case urdf::Joint::CONTINUOUS: return "continuous";
    case urdf::Joint::PRISMATIC: return "prismatic";
    case urdf::Joint::FLOATING: return "floating";
    case urdf::Joint::PLANAR: return "planar";
    case urdf::Joint::FIXED: return "fixed";
    default: return "unknown";
  }
}

}  // namespace

std::string read_text_file(const std::string& path, const char* what) {
  // An ifstream opens a directory and reads it as empty (a directory given as a description file was
  // "missing table [robot]"; blind test).
  std::error_code error;
  if (std::filesystem::is_directory(path, error))
    throw std::runtime_error(std::string(what) + " '" + path + "': is a directory, not a file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(std::string(what) + " '" + path + "': cannot open file");
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw std::runtime_error(std::string(what) + " '" + path + "': read error");
  return text.str();
}

urdf::ModelInterfaceSharedPtr parse_urdf(const std::string& xml, const std::string& source) {
  urdf::ModelInterfaceSharedPtr model;
  std::string messages;
  {
    ScopedCapture capture;
    try {
      model = urdf::parseURDF(xml);
    } catch (const std::exception& e) {
      // urdfdom throws from a few number conversions instead of logging.
      throw std::invalid_argument(source + ": malformed URDF: " + e.what() +
                                  (capture.messages().empty() ? "" : " (" + capture.messages() + ")"));
    }
    messages = capture.messages();
  }
  if (!model)
    throw std::invalid_argument(
        source + ": malformed URDF: " + (messages.empty() ? std::string("urdfdom could not parse it") : messages));
  return model;
}

KDL::Chain kdl_chain_from_urdf(const urdf::ModelInterface& model, const std::string& base_link,
                               const std::string& tip_link, const std::string& source, UrdfChainInfo& info) {
  const auto base = model.getLink(base_link);
  if (!base)
    throw std::invalid_argument(source + ": base link '" + base_link + "' not found in robot '" + model.getName() +
                                "'");
  const auto tip = model.getLink(tip_link);
  if (!tip)
    throw std::invalid_argument(source + ": tip link '" + tip_link + "' not found in robot '" + model.getName() + "'");
  if (base_link == tip_link)
    throw std::invalid_argument(source + ": tip link '" + tip_link + "' is the base link: empty chain");

  // A URDF is a tree: urdfdom keeps one of a link's parent joints and does not look for loops.
  std::map<std::string, std::string> parent_of;  // child link -> joint
  for (const auto& [name, joint] : model.joints_) {
    if (!joint) continue;
    const auto [at, inserted] = parent_of.emplace(joint->child_link_name, name);
    if (!inserted)
      throw std::invalid_argument(source + ": joint '" + name + "'.child: link '" + joint->child_link_name +
                                  "' has two parent joints ('" + at->second + "' and '" + name + "')");
  }
  // Walk up from the tip; the joints met on the way, reversed, are the chain.
  std::vector<urdf::JointConstSharedPtr> joints;
  std::set<std::string> visited;
  for (urdf::LinkConstSharedPtr link = tip; link->name != base_link;) {
    if (!link->parent_joint)
      throw std::invalid_argument(source + ": tip link '" + tip_link + "' is not below base link '" + base_link + "'");
    if (!visited.insert(link->name).second)
      throw std::invalid_argument(source + ": joint '" + link->parent_joint->name + "': the links above tip link '" +
                                  tip_link + "' form a loop through link '" + link->name +
                                  "' (a URDF is a tree), and base link '" + base_link + "' is not on the way");
    joints.push_back(link->parent_joint);
    const auto parent = model.getLink(link->parent_joint->parent_link_name);
    if (!parent)
      throw std::invalid_argument(source + ": joint '" + link->parent_joint->name + "' has unknown parent link '" +
                                  link->parent_joint->parent_link_name + "'");
    link = parent;
  }

  info = UrdfChainInfo{};
  KDL::Chain chain;
  for (auto it = joints.rbegin(); it != joints.rend(); ++it) {
    const urdf::Joint& j = **it;
    const std::string where = source + ": joint '" + j.name + "'";
    if (j.mimic) throw std::invalid_argument(where + ": mimic joints are not supported");
    const urdf::Pose& o = j.parent_to_joint_origin_transform;
    if (!finite(o.position) || !std::isfinite(o.rotation.x) || !std::isfinite(o.rotation.y) ||
        !std::isfinite(o.rotation.z) || !std::isfinite(o.rotation.w))
      throw std::invalid_argument(where + ": origin has a NaN or infinite value");
    if (!within_max_coordinate(Eigen::Vector3d(o.position.x, o.position.y, o.position.z)))
      throw std::invalid_argument(where + ": origin xyz beyond 2^101 m (kMaxCoordinate, about 2.5e30)");
    const KDL::Frame origin(KDL::Rotation::Quaternion(o.rotation.x, o.rotation.y, o.rotation.z, o.rotation.w),
                            KDL::Vector(o.position.x, o.position.y, o.position.z));
    KDL::Joint kdl_joint(j.name, KDL::Joint::Fixed);
    if (j.type == urdf::Joint::REVOLUTE || j.type == urdf::Joint::CONTINUOUS || j.type == urdf::Joint::PRISMATIC) {
      if (!finite(j.axis)) throw std::invalid_argument(where + ": axis has a NaN or infinite value");
      KDL::Vector axis(j.axis.x, j.axis.y, j.axis.z);
      const double norm = axis.Norm();
      if (!(norm > 1e-12)) throw std::invalid_argument(where + ": axis is zero");
      axis = origin.M * (axis / norm);
      const bool prismatic = j.type == urdf::Joint::PRISMATIC;
      kdl_joint = KDL::Joint(j.name, origin.p, axis, prismatic ? KDL::Joint::TransAxis : KDL::Joint::RotAxis);

      double lower = -std::numeric_limits<double>::infinity();
      double upper = std::numeric_limits<double>::infinity();
      double velocity = std::numeric_limits<double>::infinity();
      if (j.limits) {
        const urdf::JointLimits& l = *j.limits;
        if (!std::isfinite(l.lower) || !std::isfinite(l.upper) || !std::isfinite(l.velocity))
          throw std::invalid_argument(where + ": limit has a NaN or infinite value");
        if (j.type != urdf::Joint::CONTINUOUS) {
          if (l.lower > l.upper)
            throw std::invalid_argument(where + ": lower limit " + std::to_string(l.lower) + " is above upper limit " +
                                        std::to_string(l.upper));
          lower = l.lower;
          upper = l.upper;
        }
        if (l.velocity < 0.0) throw std::invalid_argument(where + ": negative velocity limit");
        if (l.velocity > 0.0) velocity = l.velocity;
      } else if (j.type != urdf::Joint::CONTINUOUS) {
        throw std::invalid_argument(where + ": " + urdf_type_name(j.type) + " joint without <limit>");
      }
      info.joint_names.push_back(j.name);
      info.lower.push_back(lower);
      info.upper.push_back(upper);
      info.v_max.push_back(velocity);
    } else if (j.type != urdf::Joint::FIXED) {
      throw std::invalid_argument(where + ": unsupported joint type '" + urdf_type_name(j.type) +
                                  "' (supported: revolute, continuous, prismatic, fixed)");
    }
    chain.addSegment(KDL::Segment(j.child_link_name, kdl_joint, origin));
    info.segment_links.push_back(j.child_link_name);
  }
  return chain;
}

KinematicChain kinematic_chain_from_kdl(const KDL::Chain& chain) {
  KinematicChain out;
  for (unsigned int i = 0; i < chain.getNrOfSegments(); ++i) {
    const KDL::Segment& seg = chain.getSegment(i);
    const KDL::Joint& joint = seg.getJoint();
    const KDL::Frame tip = seg.getFrameToTip();
    ChainSegment s;
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) s.origin.linear()(r, c) = tip.M(r, c);
      s.origin.translation()[r] = tip.p(r);
    }
    // KDL moves the segment as joint.pose(q) * f_tip, the joint's motion expressed in the parent frame;
    // conjugating by f_tip gives the same motion in the segment frame: axis M^T a through f_tip^-1 o.
    switch (joint.getType()) {
      case KDL::Joint::Fixed: s.type = JointType::Fixed; break;
      case KDL::Joint::RotAxis:
      case KDL::Joint::RotX:
      case KDL::Joint::RotY:
      case KDL::Joint::RotZ: s.type = JointType::Revolute; break;
      default: s.type = JointType::Prismatic; break;
    }
    if (s.type != JointType::Fixed) {
      const KDL::Vector axis = tip.M.Inverse() * joint.JointAxis();
      const KDL::Vector point = tip.Inverse() * joint.JointOrigin();
      s.axis = Eigen::Vector3d(axis.x(), axis.y(), axis.z());
      s.axis_point =
          s.type == JointType::Revolute ? Eigen::Vector3d(point.x(), point.y(), point.z()) : Eigen::Vector3d::Zero();
      if (s.axis_point.norm() < 1e-15) s.axis_point.setZero();
    }
    out.add_segment(s);
    // KDL hides a joint's scale and offset: detect them by comparing the motion at a test angle.
    const double q_test = 0.7;
    const KDL::Frame expected = seg.pose(q_test);
    const Eigen::Isometry3d got = s.origin * joint_motion(out.segment(out.segment_count() - 1), q_test);
    double diff = 0.0;
    for (int r = 0; r < 3; ++r) {
      diff = std::max(diff, std::abs(got.translation()[r] - expected.p(r)));
      for (int c = 0; c < 3; ++c) diff = std::max(diff, std::abs(got.linear()(r, c) - expected.M(r, c)));
    }
    if (!(diff < 1e-9))
      throw std::invalid_argument("KDL chain: segment '" + seg.getName() + "' joint '" + joint.getName() +
                                  "' has a scale or offset other than 1 and 0 (not supported)");
  }
  return out;
}

}  // namespace ssvplan::detail
