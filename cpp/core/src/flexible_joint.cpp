#include "coman/core/flexible_joint.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/QR>

namespace coman {

const char* phase_name(Phase p) {
  switch (p) {
    case Phase::DS: return "DS";
    case Phase::LSS: return "LSS";
    case Phase::RSS: return "RSS";
  }
  return "?";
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
  return fm;
}

void flexible_forward_dynamics(const FlexibleJointModel& fm, PlanarData& d, const VecN& q,
                               const VecN& v, const Vec6& theta, const Vec6& theta_dot,
                               const Vec6& V, VecN& qdd, Vec6& theta_dd) {
  const PlanarModel& m = fm.rigid;
  const Vec6 spring = fm.P.cwiseProduct(fm.S * q - theta);   // P (S q - theta)
  kinematics_and_subtree_sums(m, d, q, v);                    // one kinematic pass
  VecN rhs = gravity_after_kinematics(m, d);
  rhs -= fm.N.cwiseProduct(v);
  rhs -= coriolis_after_velocities(m, d);
  rhs.noalias() -= fm.S.transpose() * spring;
  d.llt.compute(mass_matrix_after_kinematics(m, d));
  qdd = d.llt.solve(rhs);
  theta_dd = (fm.KVT.cwiseProduct(V) - fm.D.cwiseProduct(theta_dot) + spring).cwiseQuotient(fm.J);
}

double flexible_energy(const FlexibleJointModel& fm, PlanarData& d, const VecN& q, const VecN& v,
                       const Vec6& theta, const Vec6& theta_dot) {
  const Vec6 defl = fm.S * q - theta;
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
