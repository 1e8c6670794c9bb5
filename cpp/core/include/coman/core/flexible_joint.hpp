// Flexible-joint (series-elastic) model of one walking phase, paper eqs. (1)-(4):
//   M(q) qdd + N qd + C(q, qd) qd + S^T P (S q - theta) = tau_g(q)       (1), (3)
//   J thdd + D thd - P S q + P theta = K_VT V                           (2), (4)
// S (drives x link DOF) assigns drives to joints: a permutation in single support, the
// over-actuation matrix S_m of eq. (5) (two drives per joint) in double support.  The
// motor vectors are always in the robot's drive order (LA LK LH RH RK RA).
#pragma once

#include <array>

#include "coman/core/coman_config.hpp"
#include "coman/core/planar_dynamics.hpp"
#include "coman/core/planar_model.hpp"

namespace coman {

enum class Phase { DS = 0, LSS = 1, RSS = 2 };
const char* phase_name(Phase p);
// "DS", "LSS", "RSS" -> p; false (p untouched) for anything else.
bool parse_phase(const std::string& name, Phase& p);

struct FlexibleJointModel {
  Phase phase = Phase::DS;
  PlanarModel rigid;
  MatS S;            // drives x n, eq. (5) transposed
  MatS St_pinv;      // (S^T)^+, Moore-Penrose pseudoinverse of S^T (drives x n), eq. (12)
  Vec6 P, J, D, KVT; // per drive
  VecN N;            // link friction in link coordinates, S^T diag(N_drive) S (diagonal)
  double voltage_limit = 24.0;
  int swing_ankle_frame = -1;   // -1 in double support
  int swing_sole_frame = -1;
  int support_sole_frame = -1;
  int left_ft_frame = -1, right_ft_frame = -1;   // FT sensor frames; DS: left only (feet together)

  // Drive i acts on joint drive_joint[i] (its row's first non-zero).  When every row of S
  // has a single entry equal to 1 (true of the DS, LSS and RSS models) S is this index
  // map, and products with S read entries instead of multiplying by a 6 x n matrix of
  // mostly zeros.
  bool S_is_selection = false;
  std::array<int, kNumDrives> drive_joint{};
  std::array<double, kMaxDof> joint_drives{};   // drives on each joint (S's column sums)
  // (S^T)^+ with one non-zero per row, at drive_joint[i] (St_pinv_entry[i]; the stock
  // models: 1 or 1/2 exactly, from the decomposition): products with it read entries.
  bool St_pinv_is_selection = false;
  std::array<double, kNumDrives> St_pinv_entry{};

  int nq() const { return rigid.nq; }
  int nx() const { return rigid.nq + kNumDrives; }   // size of q_F = [q; theta]
};

// S q: the link angles seen by each drive.
inline Vec6 drive_side(const FlexibleJointModel& fm, const VecN& q) {
  if (!fm.S_is_selection) return fm.S * q;
  Vec6 out;
  for (int i = 0; i < kNumDrives; ++i) out[i] = q[fm.drive_joint[i]];
  return out;
}

// (S^T)^+ f: joint torques f shared out to the drives (eq. 12).  The index form has the
// product's bits (its other terms are products with exact zeros) up to the sign of an
// exactly zero result.
inline Vec6 drive_share(const FlexibleJointModel& fm, const VecN& f) {
  if (!fm.St_pinv_is_selection) return fm.St_pinv * f;
  Vec6 out;
  for (int i = 0; i < kNumDrives; ++i) out[i] = fm.St_pinv_entry[i] * f[fm.drive_joint[i]];
  return out;
}

// S^T u: drive torques u summed onto the joints they act on.
inline VecN joint_side(const FlexibleJointModel& fm, const Vec6& u) {
  if (!fm.S_is_selection) return fm.S.transpose() * u;
  VecN out = VecN::Zero(fm.nq());
  for (int i = 0; i < kNumDrives; ++i) out[fm.drive_joint[i]] += u[i];
  return out;
}

FlexibleJointModel make_flexible_joint_model(Phase phase, PlanarModel rigid, const MatS& S,
                                             const SeaParams& sea);

// Link accelerations of eq. (1)/(3) alone (they do not depend on V); data.mass_factor
// holds the factor of M afterwards.  No allocation.
void flexible_link_accelerations(const FlexibleJointModel& fm, PlanarData& data, const VecN& q,
                                 const VecN& v, const Vec6& theta, VecN& qdd);
// Motor accelerations of eq. (2)/(4).
inline Vec6 flexible_motor_accelerations(const FlexibleJointModel& fm, const VecN& q,
                                         const Vec6& theta, const Vec6& theta_dot, const Vec6& V) {
  const Vec6 spring = fm.P.cwiseProduct(drive_side(fm, q) - theta);   // P (S q - theta)
  return (fm.KVT.cwiseProduct(V) - fm.D.cwiseProduct(theta_dot) + spring).cwiseQuotient(fm.J);
}
// Accelerations of eqs. (1)-(4) for motor voltages V: the two above.  No allocation.
void flexible_forward_dynamics(const FlexibleJointModel& fm, PlanarData& data, const VecN& q,
                               const VecN& v, const Vec6& theta, const Vec6& theta_dot,
                               const Vec6& V, VecN& qdd, Vec6& theta_dd);

// Stored energy: link + motor kinetic, gravity, springs.
double flexible_energy(const FlexibleJointModel& fm, PlanarData& data, const VecN& q,
                       const VecN& v, const Vec6& theta, const Vec6& theta_dot);

// blkdiag(M_J(q), J) of eq. (B6).
MatF flexible_inertia(const FlexibleJointModel& fm, PlanarData& data, const VecN& q);

// Overall stiffness: T_S of eq. (9) in single support, T_D of eq. (13) in double support:
//   [[S^T P S, -S^T P], [-P S, K_VT K_m1 + P]]   (K_m1 per drive, V/rad)
MatF stiffness_matrix(const FlexibleJointModel& fm, const Vec6& K_m1);

// Smallest eigenvalue of the symmetric part of a square matrix.
double min_eigenvalue_sym(const Eigen::Ref<const Eigen::MatrixXd>& A);

}  // namespace coman
