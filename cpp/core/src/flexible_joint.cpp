#include "coman/core/flexible_joint.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <cmath>

namespace coman {

const char* phase_name(Phase p) {
  switch (p) {
    case Phase::DS: return "DS";
    case Phase::LSS: return "LSS";
    case Phase::RSS: return "RSS";
  }
  return "?";
}

bool parse_phase(const std::string& name, Phase& p) {
  for (Phase q : {Phase::DS, Phase::LSS, Phase::RSS})
    if (name == phase_name(q)) {
      p = q;
      return true;
    }
  return false;
}

FlexibleJointModel make_flexible_joint_model(Phase phase, PlanarModel rigid, const MatS& S,
                                             const SeaParams& sea) {
  FlexibleJointModel fm;
  fm.phase = phase;
  fm.rigid = std::move(rigid);
  fm.S = S;
  const Eigen::MatrixXd St = S.transpose();
  fm.St_pinv = St.completeOrthogonalDecomposition().pseudoInverse();
  fm.P = sea.P;
  fm.J = sea.J;
  fm.D = sea.D;
  fm.KVT = sea.KVT;
  fm.N = (S.transpose() * sea.N.asDiagonal() * S).diagonal();
  fm.voltage_limit = sea.voltage_limit;
  fm.S_is_selection = true;
  for (int i = 0; i < kNumDrives; ++i) {
    int col = -1, nonzero = 0;
    for (int j = 0; j < S.cols(); ++j)
      if (S(i, j) != 0.0) {
        ++nonzero;
        if (col < 0) col = j;
      }
    if (nonzero != 1 || S(i, col) != 1.0) fm.S_is_selection = false;
    fm.drive_joint[i] = col < 0 ? 0 : col;
  }
  for (int j = 0; j < S.cols(); ++j) fm.joint_drives[static_cast<std::size_t>(j)] = S.col(j).sum();
  fm.St_pinv_is_selection = fm.S_is_selection;
  for (int i = 0; i < kNumDrives; ++i)
    for (int j = 0; j < fm.St_pinv.cols(); ++j) {
      const double e = fm.St_pinv(i, j);
      if (j == fm.drive_joint[i]) fm.St_pinv_entry[i] = e;
      if ((j == fm.drive_joint[i]) != (e != 0.0) || !std::isfinite(e)) fm.St_pinv_is_selection = false;
    }
  return fm;
}

void flexible_link_accelerations(const FlexibleJointModel& fm, PlanarData& d, const VecN& q,
                                 const VecN& v, const Vec6& theta, VecN& qdd) {
  const PlanarModel& m = fm.rigid;
  const Vec6 spring = fm.P.cwiseProduct(drive_side(fm, q) - theta);   // P (S q - theta)
  kinematics_and_subtree_sums(m, d, q, v);                            // one kinematic pass
  VecN rhs = gravity_after_kinematics(m, d);                          // eq. (1)/(3):
  rhs -= fm.N.cwiseProduct(v);                                        // M qdd = tau_g - N qd
  rhs -= coriolis_after_velocities(m, d);                             //   - C qd
  rhs -= joint_side(fm, spring);                                      //   - S^T P (S q - theta)
  d.mass_factor.compute(mass_matrix_after_kinematics(m, d));
  qdd = d.mass_factor.solve(rhs);
}

void flexible_forward_dynamics(const FlexibleJointModel& fm, PlanarData& d, const VecN& q,
                               const VecN& v, const Vec6& theta, const Vec6& theta_dot,
                               const Vec6& V, VecN& qdd, Vec6& theta_dd) {
  flexible_link_accelerations(fm, d, q, v, theta, qdd);
  theta_dd = flexible_motor_accelerations(fm, q, theta, theta_dot, V);
}

double flexible_energy(const FlexibleJointModel& fm, PlanarData& d, const VecN& q, const VecN& v,
                       const Vec6& theta, const Vec6& theta_dot) {
  const Vec6 defl = drive_side(fm, q) - theta;
  return kinetic_energy(fm.rigid, d, q, v) + 0.5 * theta_dot.dot(fm.J.cwiseProduct(theta_dot)) +
         potential_energy(fm.rigid, d, q) + 0.5 * defl.dot(fm.P.cwiseProduct(defl));
}

MatF flexible_inertia(const FlexibleJointModel& fm, PlanarData& d, const VecN& q) {
  const int n = fm.nq();
  MatF out = MatF::Zero(fm.nx(), fm.nx());
  out.topLeftCorner(n, n) = mass_matrix(fm.rigid, d, q);
  out.bottomRightCorner(kNumDrives, kNumDrives) = fm.J.asDiagonal();
  return out;
}

MatF stiffness_matrix(const FlexibleJointModel& fm, const Vec6& K_m1) {
  const int n = fm.nq();
  MatF T = MatF::Zero(fm.nx(), fm.nx());
  const Mat6 P = fm.P.asDiagonal();
  T.topLeftCorner(n, n) = fm.S.transpose() * P * fm.S;
  T.topRightCorner(n, kNumDrives) = -fm.S.transpose() * P;
  T.bottomLeftCorner(kNumDrives, n) = -P * fm.S;
  T.bottomRightCorner(kNumDrives, kNumDrives) = (fm.KVT.cwiseProduct(K_m1) + fm.P).asDiagonal();
  return T;
}

double min_eigenvalue_sym(const Eigen::Ref<const Eigen::MatrixXd>& A) {
  const Eigen::MatrixXd Hs = 0.5 * (A + A.transpose());
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(Hs, Eigen::EigenvaluesOnly);
  return es.eigenvalues().minCoeff();
}

}  // namespace coman
