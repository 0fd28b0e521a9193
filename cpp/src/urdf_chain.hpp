// Private to ssvplan::kinematics (and its tests): URDF parsing with urdfdom, the urdfdom -> KDL chain
// conversion and the KDL -> KinematicChain conversion. Not installed: KDL types stay out of the API.
#pragma once

#include <string>
#include <vector>

#include <kdl/chain.hpp>
#include <urdf_model/model.h>
#include <urdf_world/types.h>

#include "ssvplan/kinematic_chain.hpp"

namespace ssvplan::detail {

/// Joint data of the chain that KDL does not keep (names, limits), in chain order of moving joints.
struct UrdfChainInfo {
  std::vector<std::string> joint_names;    ///< moving joints
  std::vector<std::string> segment_links;  ///< child link of every segment (moving and fixed)
  std::vector<double> lower;               ///< rad or m; -inf for continuous joints
  std::vector<double> upper;               ///< rad or m; +inf for continuous joints
  std::vector<double> v_max;               ///< rad/s or m/s; +inf when the URDF gives none (or 0)
};

/// Parses URDF XML with urdfdom. Its console_bridge messages are captured (not printed) and become part of
/// the std::invalid_argument thrown when parsing fails; `source` names the file in messages.
urdf::ModelInterfaceSharedPtr parse_urdf(const std::string& xml, const std::string& source);

/// Reads a whole file; std::runtime_error naming the path when it cannot be read.
std::string read_text_file(const std::string& path, const char* what);

/// Builds the KDL chain base_link -> tip_link (one KDL segment per URDF joint, named after its child
/// link; KDL's convention: joint axis and origin in the parent frame, frame-to-tip = joint origin).
/// Throws std::invalid_argument for a missing link, a tip not below the base, an unsupported joint type
/// (floating, planar, unknown, mimic), NaN/inf values or a zero axis.
KDL::Chain kdl_chain_from_urdf(const urdf::ModelInterface& model, const std::string& base_link,
                               const std::string& tip_link, const std::string& source, UrdfChainInfo& info);

/// Converts any KDL chain (all KDL joint types, scale 1, offset 0) to the KDL-free KinematicChain.
KinematicChain kinematic_chain_from_kdl(const KDL::Chain& chain);

}  // namespace ssvplan::detail
