// Planar (sagittal) rigid-body tree model, Pinocchio-style: the model is constant, the
// workspace (PlanarData, planar_dynamics.hpp) is mutable.  One moving body per joint,
// bodies in topological order, body i driven by joint i; the base body (support foot)
// is fixed to the ground.
//
// Conventions: planar vectors are (x forward, z up); every joint turns about +y, so the
// rotation by angle phi maps (x, z) -> (cos phi x + sin phi z, -sin phi x + cos phi z).
// q are the robot's physical joint angles (as the encoders read them); a joint whose
// URDF parent/child order is reversed because the tree is rooted at the support foot
// enters with sign -1.
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "coman/core/robot_description.hpp"
#include "coman/core/types.hpp"

namespace coman {

struct PlanarBody {
  std::string link;        // URDF link this body is
  int parent = -1;         // parent body index; -1 = the fixed base
  double sign = 1.0;       // +1 joint turns this body as URDF child, -1 reversed
  Vec2 joint_in_parent = Vec2::Zero();  // joint point, parent body frame (m)
  Vec2 joint_in_body = Vec2::Zero();    // same point, this body's frame (m)
  double mass = 0.0;       // kg (after the model's mass multipliers)
  Vec2 com = Vec2::Zero(); // m, body frame
  double inertia = 0.0;    // pitch inertia about the CoM, kg m^2
};

struct PlanarFrame {
  std::string name;
  int body = -1;           // -1 = base
  Vec2 pos = Vec2::Zero(); // in the body frame (m)
};

// What to build: rooted at `root_link`, moving through `joints` (model order, which must
// be topological from the root), mass multipliers for lumped links (DS model: x2).
struct PlanarModelSpec {
  std::string name;
  std::string root_link;
  std::string anchor_frame;      // a frame of the root placed at the world origin (the sole)
  std::vector<std::string> joints;
  std::vector<std::string> joint_labels;   // optional display names (default: joints)
  std::map<std::string, double> mass_multiplier;
  double gravity = 9.81;
};

struct PlanarModel {
  std::string name;
  int nq = 0;
  std::vector<std::string> joint_names;   // URDF joints, model order
  std::vector<std::string> joint_labels;
  std::vector<PlanarBody> bodies;         // size nq
  std::vector<PlanarFrame> frames;        // named points (soles, sensors, tops)
  std::string base_link;
  double base_mass = 0.0;
  Vec2 base_com_world = Vec2::Zero();
  double base_inertia = 0.0;
  Vec2 base_origin_world = Vec2::Zero();  // world position of the base frame origin
  VecN lower, upper;                      // joint limits, model order (rad)
  double gravity = 9.81;                  // m/s^2
  double total_mass = 0.0;                // kg, base included
  // ancestor_mask[i] bit j set when joint j is an ancestor of (or is) body i.
  std::array<std::uint32_t, kMaxBodies> ancestor_mask{};

  bool is_ancestor(int j, int i) const { return (ancestor_mask[i] >> j) & 1u; }
  int frame_index(const std::string& name) const;   // -1 when absent
};

// Builds a planar model from a validated description; throws ModelError naming the
// missing link, joint or frame, or a joint order that is not topological.
PlanarModel build_planar_model(const RobotDescription& robot, const PlanarModelSpec& spec);

}  // namespace coman
