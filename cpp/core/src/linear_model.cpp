#include "coman/core/linear_model.hpp"

#include <Eigen/LU>

#include "coman/core/planar_dynamics.hpp"

namespace coman {

LinearModel linearize(const FlexibleJointModel& fm, const VecN& q_star, bool with_gravity) {
  const int n = fm.nq(), nx = n + kNumDrives;
  PlanarData d(fm.rigid);
  Eigen::MatrixXd ML = Eigen::MatrixXd::Zero(nx, nx), PL = ML, NL = ML;
  ML.topLeftCorner(n, n) = mass_matrix(fm.rigid, d, q_star);
  ML.bottomRightCorner(kNumDrives, kNumDrives) = fm.J.asDiagonal();
  const Eigen::MatrixXd S = fm.S;
  const Eigen::MatrixXd P = fm.P.asDiagonal();
  PL.topLeftCorner(n, n) = S.transpose() * P * S;
  if (with_gravity) PL.topLeftCorner(n, n) -= Eigen::MatrixXd(gravity_jacobian(fm.rigid, d, q_star));
  PL.topRightCorner(n, kNumDrives) = -S.transpose() * P;
  PL.bottomLeftCorner(kNumDrives, n) = -P * S;
  PL.bottomRightCorner(kNumDrives, kNumDrives) = P;
  NL.topLeftCorner(n, n) = fm.N.asDiagonal();
  NL.bottomRightCorner(kNumDrives, kNumDrives) = fm.D.asDiagonal();
  const Eigen::MatrixXd Minv = ML.inverse();
  LinearModel lm;
  lm.A = Eigen::MatrixXd::Zero(2 * nx, 2 * nx);
  lm.A.topRightCorner(nx, nx).setIdentity();
  lm.A.bottomLeftCorner(nx, nx) = -Minv * PL;
  lm.A.bottomRightCorner(nx, nx) = -Minv * NL;
  Eigen::MatrixXd Em = Eigen::MatrixXd::Zero(nx, kNumDrives);
  Em.bottomRows(kNumDrives) = fm.KVT.asDiagonal();
  lm.B = Eigen::MatrixXd::Zero(2 * nx, kNumDrives);
  lm.B.bottomRows(nx) = Minv * Em;
  return lm;
}

Eigen::MatrixXd structured_feedback(const FlexibleJointModel& fm, const PhaseGains& g) {
  const int n = fm.nq(), nx = n + kNumDrives;
  const Eigen::MatrixXd S = fm.S;
  Eigen::MatrixXd K = Eigen::MatrixXd::Zero(kNumDrives, 2 * nx);
  K.leftCols(n) = g.K_j1.asDiagonal() * S;
  K.block(0, n, kNumDrives, kNumDrives) = g.K_m1.asDiagonal();
  K.block(0, nx, kNumDrives, n) = g.K_j2.asDiagonal() * S;
  K.block(0, nx + n, kNumDrives, kNumDrives) = g.K_m2.asDiagonal();
  return K;
}

PhaseGains decentralise(const FlexibleJointModel& fm, const Eigen::MatrixXd& K) {
  const int n = fm.nq(), nx = n + kNumDrives;
  PhaseGains g;
  for (int h = 0; h < kNumDrives; ++h) {
    const int joint = fm.drive_joint[h];
    g.K_j1[h] = K(h, joint);
    g.K_m1[h] = K(h, n + h);
    g.K_j2[h] = K(h, nx + joint);
    g.K_m2[h] = K(h, nx + n + h);
  }
  return g;
}

ControllerLinearization linearize_controller(const FlexibleJointModel& fm, ControllerType type,
                                             const PhaseGains& gains, const VecN& q_star) {
  const PhaseGains g = effective_gains(type, gains);
  PlanarData d(fm.rigid);
  const Eigen::MatrixXd G = gravity_jacobian(fm.rigid, d, q_star);
  const Eigen::MatrixXd S = fm.S, Sp = fm.St_pinv;
  ControllerLinearization c;
  c.K = structured_feedback(fm, g);
  // V = K_m1 (theta_d(q_d) - theta) + K_j1 (S q_d - S q) - ... + V_mff(q_d), with
  // d theta_d / d q_d = S - P^-1 (S^T)^+ G and d V_mff / d q_d = -K_VT^-1 (S^T)^+ G.
  const Eigen::MatrixXd SpG = Sp * G;
  c.L = g.K_m1.asDiagonal() * (S - fm.P.cwiseInverse().asDiagonal() * SpG) +
        Eigen::MatrixXd(g.K_j1.asDiagonal() * S) - fm.KVT.cwiseInverse().asDiagonal() * SpG;
  return c;
}

ClosedLoop closed_loop(const FlexibleJointModel& fm, ControllerType type, const PhaseGains& gains,
                       const VecN& q_star) {
  const LinearModel lm = linearize(fm, q_star, true);
  const ControllerLinearization c = linearize_controller(fm, type, gains, q_star);
  ClosedLoop cl;
  cl.A = lm.A - lm.B * c.K;
  cl.B = lm.B * c.L;
  const int n = fm.nq();
  cl.C = Eigen::MatrixXd::Zero(n, lm.A.rows());
  cl.C.leftCols(n).setIdentity();
  return cl;
}

}  // namespace coman
