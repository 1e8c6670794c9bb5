// Planar floating-base rigid-body dynamics of the whole sagittal robot (9 DOF): the upper
// body's (x, z, pitch) and the six leg joints, for the contact plant.  Same conventions as
// coman_core's planar algorithms (x forward, z up, rotations about +y, rotate(phi, .)
// body -> world, E r = (r_z, -r_x) the velocity of r for a unit pitch rate), but the tree
// is rooted at the upper body and not fixed: coman_core's fixed-capacity models stop at 6
// DOF and are rooted at a foot.
//
// Generalised coordinates q = [x, z, phi, q_LA, q_LK, q_LH, q_RH, q_RK, q_RA]: the
// upper-body frame origin (the hip axis) and pitch in the world, then the physical joint
// angles in drive order (a positive angle turns the URDF child about +y).
//
//   M(q) vdot + b(q, v) = tau + sum_c J_c^T F_c,    b = C(q, v) v + dU/dq
//
// Composite-rigid-body closed forms (h_k = sum_{b in subtree(k)} m_b (c_b - p_k), K_k the
// rotational inertia of subtree(k) about p_k; the base pitch is the rotation of the whole
// tree about p_0):  M_xx = M_zz = m, M_x,k = h_k,z, M_z,k = -h_k,x,
// M_kj = K_k + h_k . (p_k - p_j) (k in subtree(j)), 0 across legs.
// b by one outward pass with q_ddot = 0 and the base accelerating upwards at g.
// Positions are taken relative to p_0 so that nothing loses precision far from the origin.
#pragma once

#include <Eigen/Cholesky>
#include <array>
#include <string>

#include "coman/core/coman_models.hpp"
#include "coman/core/planar_dynamics.hpp"

namespace coman::sim {

constexpr int kFloatDof = 9;
constexpr int kFloatBodies = 7;
using Vec9 = Eigen::Matrix<double, kFloatDof, 1>;
using Mat9 = Eigen::Matrix<double, kFloatDof, kFloatDof>;

// Generalised index of drive i's joint.
constexpr int coord_of_drive(int drive) { return 3 + drive; }

struct FloatingBody {
  std::string link;
  int parent = -1;          // body index; -1 for the upper body
  int coord = 2;            // generalised coordinate that turns it (upper body: pitch)
  Vec2 joint_in_parent = Vec2::Zero();   // joint point in the parent's frame
  double mass = 0.0;
  Vec2 com = Vec2::Zero();  // body frame (= URDF link frame, origin on the joint axis)
  double inertia = 0.0;     // pitch inertia about the CoM
};

struct FloatingBaseModel {
  // 0 upper body, 1-3 left thigh, shank, foot, 4-6 right thigh, shank, foot.
  std::array<FloatingBody, kFloatBodies> bodies;
  // Bodies from the upper body down to body b (inclusive): their coordinates move b.
  std::array<std::array<int, 4>, kFloatBodies> chain{};
  std::array<int, kFloatBodies> chain_len{};
  std::array<int, 2> foot{{3, 6}};          // body index of the left, right foot
  std::array<Vec2, 2> sole{}, ft_sensor{};  // foot frame (from the URDF's fixed frames)
  double total_mass = 0.0;
  double gravity = 9.81;
  // The coordinates as a tree for the factorisation of M: coord_parent[i] is the next
  // coordinate towards the root (x <- z <- pitch <- each hip <- knee <- ankle; -1 for x),
  // leaf_first lists every coordinate after all the coordinates below it.
  std::array<int, kFloatDof> coord_parent{};
  std::array<int, kFloatDof> leaf_first{};
  // coord_parent unrolled: the coordinates above i, nearest first (num_above[i] of them).
  std::array<std::array<int, kFloatDof>, kFloatDof> above{};
  std::array<int, kFloatDof> num_above{};
  bool in_subtree(int b, int k) const;      // body b is k or below k
};

// From the robot description and the joint / link names of the configuration.
FloatingBaseModel build_floating_base_model(const ComanModels& models);

struct FloatingBaseData {
  std::array<double, kFloatBodies> phi{}, omega{};
  std::array<double, kFloatBodies> cos_phi{}, sin_phi{};   // of phi, once per fb_kinematics
  std::array<Vec2, kFloatBodies> origin{};      // joint point = body frame origin, world
  std::array<Vec2, kFloatBodies> com{};         // world
  std::array<Vec2, kFloatBodies> origin_vel{}, com_vel{};
  // Workspace.
  std::array<double, kFloatBodies> sub_mass{}, sub_rot{};
  std::array<Vec2, kFloatBodies> sub_mr{}, acc{}, sub_f{};
  std::array<double, kFloatBodies> sub_n{};
  Mat9 M = Mat9::Zero();
  Vec9 bias = Vec9::Zero();
  Mat9 factor = Mat9::Zero();   // fb_factor: L (below the diagonal, row = deeper) and D
};

// Positions and velocities of every body.
void fb_kinematics(const FloatingBaseModel& m, FloatingBaseData& d, const Vec9& q, const Vec9& v);
// After fb_kinematics:
const Mat9& fb_mass_matrix(const FloatingBaseModel& m, FloatingBaseData& d);
// M's entries that fb_factor reads (the diagonal, and each coordinate's row against the
// coordinates above it), the same values as fb_mass_matrix's, written into d.factor (the
// other entries keep what they held), so that M + h B is formed and factored there
// (fb_factor_in_place) without clearing, mirroring and copying the 9 x 9 matrix.
void fb_mass_matrix_for_factor(const FloatingBaseModel& m, FloatingBaseData& d);
const Vec9& fb_bias(const FloatingBaseModel& m, FloatingBaseData& d);   // C v + dU/dq
double fb_kinetic_energy(const FloatingBaseModel& m, const FloatingBaseData& d);
double fb_potential_energy(const FloatingBaseModel& m, const FloatingBaseData& d);
Vec2 fb_com(const FloatingBaseModel& m, const FloatingBaseData& d);
Vec2 fb_com_velocity(const FloatingBaseModel& m, const FloatingBaseData& d);

// rotate(phi_b, r) with body b's cached cos and sin.
inline Vec2 fb_rotate(const FloatingBaseData& d, int body, const Vec2& r) {
  const double c = d.cos_phi[body], s = d.sin_phi[body];
  return Vec2(c * r[0] + s * r[1], -s * r[0] + c * r[1]);
}
inline Vec2 fb_point(const FloatingBaseData& d, int body, const Vec2& local) {
  return d.origin[body] + fb_rotate(d, body, local);
}
inline Vec2 fb_point_velocity(const FloatingBaseData& d, int body, const Vec2& world_point) {
  const Vec2 r = world_point - d.origin[body];
  return d.origin_vel[body] + d.omega[body] * Vec2(r[1], -r[0]);
}
// M = L^T D L with L's sparsity that of the coordinate tree (Featherstone's LTDL, RBDA
// sec. 6.5): an entry M_ki is nonzero only when one of k, i is above the other, so the
// factor has no fill-in and costs O(n d^2) for depth d, not O(n^3).  Reads only those
// entries of A (any matrix with M's pattern: M + h B with B from forces on single bodies'
// chains); false if a pivot is not positive and finite.
bool fb_factor(const FloatingBaseModel& m, const Mat9& A, FloatingBaseData& d);
// fb_factor of what d.factor holds (the same operations, without the copy of A).
bool fb_factor_in_place(const FloatingBaseModel& m, FloatingBaseData& d);
// A^{-1} b with the factor of the last fb_factor.
Vec9 fb_solve(const FloatingBaseModel& m, const FloatingBaseData& d, const Vec9& b);

// B += sum_i cz_i jz_i^T jz_i + cx_i jx_i^T jx_i for the Jacobian rows jx_i, jz_i of the n
// (0..2) world points r[i] of body b (the implicit damping of contact points' normal and
// tangential forces, cz = -dF_z/dz_dot, cx = -dF_x/dx_dot; a coefficient <= 0 adds
// nothing), only the entries fb_factor reads: B(i, j) with i the deeper of i, j (the other
// triangle keeps its values).  Each entry gets point 0's terms, then point 1's.
void fb_add_points_damping(const FloatingBaseModel& m, const FloatingBaseData& d, int body, int n,
                           const Vec2* r, const double* cz, const double* cx, Mat9& B);
// gen += J^T F for a world force F at world point r of body b.
void fb_add_point_force(const FloatingBaseModel& m, const FloatingBaseData& d, int body,
                        const Vec2& r, const Vec2& F, Vec9& gen);

}  // namespace coman::sim
