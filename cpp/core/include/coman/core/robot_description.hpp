// The robot as read from URDF: links with inertia, joints with origin and axis.
// A neutral, library-independent description; planar models are built from it.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

namespace coman {

struct LinkInfo {
  std::string name;
  double mass = 0.0;                 // kg; 0 for a massless frame
  Eigen::Vector3d com = Eigen::Vector3d::Zero();        // m, in the link frame
  Eigen::Matrix3d inertia = Eigen::Matrix3d::Zero();    // kg m^2, about the CoM
  bool has_inertial = false;
};

struct JointInfo {
  enum class Type { Revolute, Fixed };
  std::string name;
  Type type = Type::Fixed;
  std::string parent;
  std::string child;
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();     // m, child frame origin in parent frame
  Eigen::Vector3d axis = Eigen::Vector3d::UnitY();
  double lower = 0.0;                                   // rad
  double upper = 0.0;                                   // rad
};

struct RobotDescription {
  std::string source;   // file it was read from
  std::string name;
  std::string root;     // root link of the URDF tree
  std::vector<LinkInfo> links;
  std::vector<JointInfo> joints;

  const LinkInfo* find_link(const std::string& name) const;
  const JointInfo* find_joint(const std::string& name) const;
  double total_mass() const;
};

// Reads and validates a URDF for the planar sagittal models: every joint revolute about
// the y axis or fixed, no rotated origins, masses and inertias positive and finite.
// Throws ModelError naming the file and the offending link or joint.
RobotDescription load_urdf(const std::string& path);

}  // namespace coman
