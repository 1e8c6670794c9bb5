// Rigid-body algorithms on a PlanarModel, as free functions over a workspace.  None of
// them allocates: PlanarData holds fixed-capacity storage sized for the largest model.
//
// Closed forms used (planar tree, revolute joints about +y, s_k = joint sign, p_k joint
// point, h_k = sum_{b in subtree(k)} m_b (c_b - p_k), K_k rotational inertia of the
// subtree about p_k):
//   M_ij      = s_i s_j (K_i + h_i . (p_i - p_j))       (i in subtree of j)
//   tau_g,k   = g s_k h_k,x                              (tau_g = -dU/dq, paper eq. 6)
//   dtau_g/dq = g s_k s_j h_d,z, d the deeper of k, j    (symmetric, = -d2U/dq2)
//   C         = sum_b m_b Jc_b^T dJc_b/dt                (Mdot - 2C skew-symmetric)
#pragma once

#include <array>
#include <cmath>

#include "coman/core/planar_model.hpp"
#include "coman/core/small_ldlt.hpp"

namespace coman {

struct PlanarData {
  explicit PlanarData(const PlanarModel& model);

  // Kinematics (world frame).
  std::array<double, kMaxBodies> phi{};     // body pitch angle (rad)
  std::array<double, kMaxBodies> cos_phi{}, sin_phi{};
  std::array<Vec2, kMaxBodies> joint_pos{}; // joint points p_i
  std::array<Vec2, kMaxBodies> origin{};    // body frame origins
  std::array<Vec2, kMaxBodies> com{};       // body CoMs c_i
  // Velocities (set by the functions that take v).
  std::array<double, kMaxBodies> omega{};
  std::array<Vec2, kMaxBodies> joint_vel{};
  std::array<Vec2, kMaxBodies> com_vel{};
  // Subtree sums.
  std::array<double, kMaxBodies> sub_mass{};
  std::array<Vec2, kMaxBodies> sub_mc{};     // sum m c
  std::array<double, kMaxBodies> sub_rot{};  // sum (I + m |c|^2) about the world origin
  std::array<Vec2, kMaxBodies> sub_mv{};     // sum m cdot
  std::array<double, kMaxBodies> sub_cv{};   // sum m c . cdot
  std::array<Vec2, kMaxBodies> joint_acc{};  // velocity-product accelerations (C qdot)
  std::array<Vec2, kMaxBodies> com_acc{};
  std::array<Vec2, kMaxBodies> sub_f{};      // sum m a
  std::array<double, kMaxBodies> sub_n{};    // sum m E(c) . a

  MatN M;          // inertia matrix M_J(q)
  MatN C;          // Coriolis matrix C(q, qdot)
  MatN dtau_g;     // d tau_g / dq
  VecN tau_g;      // gravity torque, paper sign
  VecN c_qdot;     // C(q, qdot) qdot
  SmallLdlt mass_factor;   // L D L^T of M, left by flexible_link_accelerations
};

void forward_kinematics(const PlanarModel& model, PlanarData& data, const VecN& q);
// Also fills joint and CoM velocities; calls forward_kinematics.
void forward_velocities(const PlanarModel& model, PlanarData& data, const VecN& q, const VecN& v);
// Joint and CoM velocities for v on the kinematics already in data (forward_kinematics of
// the same q): what forward_velocities does after its forward_kinematics.
void velocities_after_kinematics(const PlanarModel& model, PlanarData& data, const VecN& v);

const MatN& mass_matrix(const PlanarModel& model, PlanarData& data, const VecN& q);
const VecN& gravity_torque(const PlanarModel& model, PlanarData& data, const VecN& q);
const MatN& gravity_jacobian(const PlanarModel& model, PlanarData& data, const VecN& q);
const MatN& coriolis_matrix(const PlanarModel& model, PlanarData& data, const VecN& q,
                            const VecN& v);
// O(n) recursion; equals coriolis_matrix(q, v) * v.
const VecN& coriolis_times_velocity(const PlanarModel& model, PlanarData& data, const VecN& q,
                                    const VecN& v);

// One kinematic pass for several quantities at the same (q, v): call this, then any of the
// *_after_* functions (they read the kinematics and subtree sums it left in `data`).
void kinematics_and_subtree_sums(const PlanarModel& model, PlanarData& data, const VecN& q,
                                 const VecN& v);
const MatN& mass_matrix_after_kinematics(const PlanarModel& model, PlanarData& data);
const VecN& gravity_after_kinematics(const PlanarModel& model, PlanarData& data);
// Needs the velocities of kinematics_and_subtree_sums (overwrites the force sums only).
const VecN& coriolis_after_velocities(const PlanarModel& model, PlanarData& data);

double potential_energy(const PlanarModel& model, PlanarData& data, const VecN& q);
double kinetic_energy(const PlanarModel& model, PlanarData& data, const VecN& q, const VecN& v);
Vec2 com_position(const PlanarModel& model, PlanarData& data, const VecN& q);
Vec2 com_velocity(const PlanarModel& model, PlanarData& data, const VecN& q, const VecN& v);
// The same on the kinematics already in data (forward_kinematics, resp. forward_velocities,
// of the same q and v): one pass for both, e.g. a DCM x + xdot / omega.
Vec2 com_position_after_kinematics(const PlanarModel& model, const PlanarData& data);
Vec2 com_velocity_after_velocities(const PlanarModel& model, const PlanarData& data);
// World position and pitch of a named frame (index from PlanarModel::frame_index).
Vec2 frame_position(const PlanarModel& model, PlanarData& data, const VecN& q, int frame);
double frame_pitch(const PlanarModel& model, PlanarData& data, const VecN& q, int frame);
// frame_position on the kinematics already in data (forward_kinematics of the same q).
Vec2 frame_position_after_kinematics(const PlanarModel& model, const PlanarData& data, int frame);
// d (x, z, pitch) / dq of a frame on the kinematics already in data (forward_kinematics of
// q), 3 x nq: a joint k on the path from the base to the frame's body moves the frame's
// point x as a rotation about its joint point, column s_k (E (x - p_k), 1) with
// E r = (r_z, -r_x); every other column is zero.
using FrameJacobian = Eigen::Matrix<double, 3, Eigen::Dynamic, 0, 3, kMaxDof>;
FrameJacobian frame_jacobian_after_kinematics(const PlanarModel& model, const PlanarData& data, int frame);

// Planar rotation by a pitch angle about +y acting on (x, z).
inline Vec2 rotate(double phi, const Vec2& r) {
  const double c = std::cos(phi), s = std::sin(phi);
  return Vec2(c * r[0] + s * r[1], -s * r[0] + c * r[1]);
}
// rotate(d.phi[body], r) with the body's cos and sin from the kinematic pass d holds (the
// same products, no second cos/sin).
inline Vec2 rotate_body(const PlanarData& d, int body, const Vec2& r) {
  const double c = d.cos_phi[body], s = d.sin_phi[body];
  return Vec2(c * r[0] + s * r[1], -s * r[0] + c * r[1]);
}

}  // namespace coman
