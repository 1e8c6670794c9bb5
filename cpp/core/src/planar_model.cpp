// Builds a planar tree rooted at the support foot from the URDF description.
#include "coman/core/planar_model.hpp"

#include <set>

#include "coman/core/errors.hpp"

namespace coman {

int PlanarModel::frame_index(const std::string& n) const {
  for (std::size_t i = 0; i < frames.size(); ++i)
    if (frames[i].name == n) return static_cast<int>(i);
  return -1;
}

namespace {

Vec2 xz(const Eigen::Vector3d& v) { return Vec2(v.x(), v.z()); }

struct Group {  // links rigidly attached to one body, with their frame offsets
  std::vector<std::pair<std::string, Vec2>> links;
};

// Collects `start` and every link reached from it through fixed joints.
Group rigid_group(const RobotDescription& robot, const std::string& start, const Vec2& offset,
                  std::set<std::string>& taken) {
  Group g;
  std::vector<std::pair<std::string, Vec2>> stack{{start, offset}};
  taken.insert(start);
  while (!stack.empty()) {
    auto [link, off] = stack.back();
    stack.pop_back();
    g.links.emplace_back(link, off);
    for (const auto& j : robot.joints) {
      if (j.type != JointInfo::Type::Fixed) continue;
      if (j.parent == link && !taken.count(j.child)) {
        taken.insert(j.child);
        stack.emplace_back(j.child, off + xz(j.origin));
      } else if (j.child == link && !taken.count(j.parent)) {
        taken.insert(j.parent);
        stack.emplace_back(j.parent, off - xz(j.origin));
      }
    }
  }
  return g;
}

struct Lumped {
  double mass = 0.0;
  Vec2 com = Vec2::Zero();
  double inertia = 0.0;
};

Lumped lump(const RobotDescription& robot, const Group& g, const PlanarModelSpec& spec) {
  Lumped out;
  Vec2 first = Vec2::Zero();
  for (const auto& [name, off] : g.links) {
    const LinkInfo* l = robot.find_link(name);
    const auto it = spec.mass_multiplier.find(name);
    const double k = it == spec.mass_multiplier.end() ? 1.0 : it->second;
    const double m = l->mass * k;
    out.mass += m;
    first += m * (off + xz(l->com));
  }
  if (out.mass <= 0.0) return out;
  out.com = first / out.mass;
  for (const auto& [name, off] : g.links) {
    const LinkInfo* l = robot.find_link(name);
    const auto it = spec.mass_multiplier.find(name);
    const double k = it == spec.mass_multiplier.end() ? 1.0 : it->second;
    if (l->mass <= 0.0) continue;
    const Vec2 d = off + xz(l->com) - out.com;
    out.inertia += k * (l->inertia(1, 1) + l->mass * d.squaredNorm());
  }
  return out;
}

}  // namespace

PlanarModel build_planar_model(const RobotDescription& robot, const PlanarModelSpec& spec) {
  const std::string where = robot.source + ": model '" + spec.name + "'";
  if (!robot.find_link(spec.root_link))
    throw ModelError(where + ": root link '" + spec.root_link + "' is not in the URDF");
  if (spec.joints.empty() || static_cast<int>(spec.joints.size()) > kMaxDof)
    throw ModelError(where + ": expected 1.." + std::to_string(kMaxDof) + " joints, got " +
                     std::to_string(spec.joints.size()));
  for (const auto& [link, k] : spec.mass_multiplier) {
    if (!robot.find_link(link))
      throw ModelError(where + ": mass multiplier names link '" + link + "', not in the URDF");
    if (!(k > 0.0)) throw ModelError(where + ": mass multiplier of '" + link + "' must be > 0");
  }

  PlanarModel m;
  m.name = spec.name;
  m.nq = static_cast<int>(spec.joints.size());
  m.joint_names = spec.joints;
  m.joint_labels = spec.joint_labels.empty() ? spec.joints : spec.joint_labels;
  if (static_cast<int>(m.joint_labels.size()) != m.nq)
    throw ModelError(where + ": joint_labels must have one entry per joint");
  m.gravity = spec.gravity;
  m.base_link = spec.root_link;
  m.lower.resize(m.nq);
  m.upper.resize(m.nq);

  std::set<std::string> taken;
  // link -> (body index, offset of the link frame in the body frame)
  std::map<std::string, std::pair<int, Vec2>> placed;

  const Group base = rigid_group(robot, spec.root_link, Vec2::Zero(), taken);
  for (const auto& [name, off] : base.links) {
    placed[name] = {-1, off};
    m.frames.push_back({name, -1, off});
  }
  const int anchor = m.frame_index(spec.anchor_frame);
  if (anchor < 0)
    throw ModelError(where + ": anchor frame '" + spec.anchor_frame +
                     "' is not rigidly attached to root link '" + spec.root_link + "'");
  m.base_origin_world = -m.frames[anchor].pos;
  const Lumped lb = lump(robot, base, spec);
  m.base_mass = lb.mass;
  m.base_com_world = m.base_origin_world + lb.com;
  m.base_inertia = lb.inertia;
  m.total_mass = lb.mass;

  for (int i = 0; i < m.nq; ++i) {
    const JointInfo* j = robot.find_joint(spec.joints[i]);
    if (!j) throw ModelError(where + ": joint '" + spec.joints[i] + "' is not in the URDF");
    if (j->type != JointInfo::Type::Revolute)
      throw ModelError(where + ": joint '" + j->name + "' must be revolute");
    PlanarBody b;
    std::string moving;
    Vec2 moving_offset = Vec2::Zero();
    const auto pp = placed.find(j->parent);
    const auto pc = placed.find(j->child);
    if (pp != placed.end() && pc == placed.end()) {  // URDF order: child moves
      moving = j->child;
      b.parent = pp->second.first;
      b.sign = 1.0;
      b.joint_in_parent = pp->second.second + xz(j->origin);
      b.joint_in_body = Vec2::Zero();
    } else if (pc != placed.end() && pp == placed.end()) {  // reversed: parent moves
      moving = j->parent;
      b.parent = pc->second.first;
      b.sign = -1.0;
      b.joint_in_parent = pc->second.second;
      b.joint_in_body = xz(j->origin);
    } else {
      throw ModelError(where + ": joint '" + j->name +
                       "' does not connect the tree built so far to a new link (joint order "
                       "must run outwards from the root)");
    }
    (void)moving_offset;
    const Group g = rigid_group(robot, moving, Vec2::Zero(), taken);
    for (const auto& [name, off] : g.links) {
      placed[name] = {i, off};
      m.frames.push_back({name, i, off});
    }
    const Lumped l = lump(robot, g, spec);
    if (!(l.mass > 0.0))
      throw ModelError(where + ": body moved by joint '" + j->name + "' has no mass");
    b.link = moving;
    b.mass = l.mass;
    b.com = l.com;
    b.inertia = l.inertia;
    m.total_mass += l.mass;
    m.lower[i] = j->lower;
    m.upper[i] = j->upper;
    m.ancestor_mask[i] = (b.parent >= 0 ? m.ancestor_mask[b.parent] : 0u) | (1u << i);
    m.bodies.push_back(b);
  }
  return m;
}

}  // namespace coman
