// URDF -> RobotDescription with the checks the planar models rely on.
#include "coman/core/robot_description.hpp"

#include <cmath>
#include <fstream>
#include <sstream>
#include <urdf_model/model.h>
#include <urdf_parser/urdf_parser.h>

#include "coman/core/errors.hpp"
#include "coman/core/input_file.hpp"

namespace coman {

const LinkInfo* RobotDescription::find_link(const std::string& n) const {
  for (const auto& l : links)
    if (l.name == n) return &l;
  return nullptr;
}

const JointInfo* RobotDescription::find_joint(const std::string& n) const {
  for (const auto& j : joints)
    if (j.name == n) return &j;
  return nullptr;
}

double RobotDescription::total_mass() const {
  double m = 0.0;
  for (const auto& l : links) m += l.mass;
  return m;
}

namespace {

[[noreturn]] void fail(const std::string& file, const std::string& what) {
  throw ModelError(file + ": " + what);
}

bool finite3(const urdf::Vector3& v) {
  return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

}  // namespace

RobotDescription load_urdf(const std::string& path) {
  if (const std::string why = unreadable_file_reason(path); !why.empty())
    fail(path, "cannot open URDF file (" + why + ")");
  std::ifstream in(path);
  if (!in) fail(path, "cannot open URDF file");
  std::stringstream buf;
  buf << in.rdbuf();
  urdf::ModelInterfaceSharedPtr urdf = urdf::parseURDF(buf.str());
  if (!urdf) fail(path, "not a valid URDF (urdfdom could not parse it; see its message above)");

  RobotDescription out;
  out.source = path;
  out.name = urdf->getName();
  if (urdf->getRoot()) out.root = urdf->getRoot()->name;

  std::vector<urdf::LinkSharedPtr> links;
  urdf->getLinks(links);
  for (const auto& l : links) {
    LinkInfo li;
    li.name = l->name;
    if (l->inertial) {
      const auto& in_ = *l->inertial;
      li.has_inertial = true;
      li.mass = in_.mass;
      if (!std::isfinite(li.mass) || li.mass <= 0.0)
        fail(path, "link '" + l->name + "': inertial mass must be finite and > 0 (got " +
                       std::to_string(in_.mass) + ")");
      if (!finite3(in_.origin.position))
        fail(path, "link '" + l->name + "': inertial origin must be finite");
      double r, p, y;
      in_.origin.rotation.getRPY(r, p, y);
      if (std::abs(r) > 1e-12 || std::abs(p) > 1e-12 || std::abs(y) > 1e-12)
        fail(path, "link '" + l->name + "': inertial origin rpy must be 0 (planar model)");
      li.com = {in_.origin.position.x, in_.origin.position.y, in_.origin.position.z};
      li.inertia << in_.ixx, in_.ixy, in_.ixz, in_.ixy, in_.iyy, in_.iyz, in_.ixz, in_.iyz, in_.izz;
      if (!li.inertia.allFinite() || in_.ixx <= 0 || in_.iyy <= 0 || in_.izz <= 0)
        fail(path, "link '" + l->name + "': inertia ixx, iyy, izz must be finite and > 0");
    }
    out.links.push_back(li);
  }

  for (const auto& [name, j] : urdf->joints_) {
    JointInfo ji;
    ji.name = name;
    ji.parent = j->parent_link_name;
    ji.child = j->child_link_name;
    const auto& o = j->parent_to_joint_origin_transform;
    if (!finite3(o.position)) fail(path, "joint '" + name + "': origin must be finite");
    double r, p, y;
    o.rotation.getRPY(r, p, y);
    if (std::abs(r) > 1e-12 || std::abs(p) > 1e-12 || std::abs(y) > 1e-12)
      fail(path, "joint '" + name + "': origin rpy must be 0 (planar sagittal model)");
    ji.origin = {o.position.x, o.position.y, o.position.z};
    switch (j->type) {
      case urdf::Joint::FIXED:
        ji.type = JointInfo::Type::Fixed;
        break;
      case urdf::Joint::REVOLUTE: {
        ji.type = JointInfo::Type::Revolute;
        ji.axis = {j->axis.x, j->axis.y, j->axis.z};
        if (std::abs(ji.axis.x()) > 1e-12 || std::abs(ji.axis.z()) > 1e-12 ||
            std::abs(ji.axis.y() - 1.0) > 1e-12)
          fail(path, "joint '" + name + "': axis must be (0 1 0), the sagittal pitch axis");
        if (!j->limits) fail(path, "joint '" + name + "': revolute joint needs <limit>");
        ji.lower = j->limits->lower;
        ji.upper = j->limits->upper;
        if (!std::isfinite(ji.lower) || !std::isfinite(ji.upper) || !(ji.lower < ji.upper))
          fail(path, "joint '" + name + "': limits must be finite with lower < upper");
        break;
      }
      default:
        fail(path, "joint '" + name + "': only revolute and fixed joints are supported");
    }
    out.joints.push_back(ji);
  }
  return out;
}

}  // namespace coman
