#include "coman/core/criteria.hpp"

namespace coman {

Vec6 gamma_pdd(const FlexibleJointModel& fm, const PhaseGains& g) {
  Vec6 out;
  for (int h = 0; h < kNumDrives; ++h) {
    const double kj2 = fm.KVT[h] * g.K_j2[h];
    out[h] = fm.N[fm.drive_joint[h]] * (fm.D[h] + fm.KVT[h] * g.K_m2[h]) - kj2 * kj2 / 4.0;
  }
  return out;
}

Vec6 gamma_lqr(const FlexibleJointModel& fm, const PhaseGains& g) {
  Vec6 out;
  for (int h = 0; h < kNumDrives; ++h) {
    const double W = fm.P[h], X = -fm.P[h], Y = fm.KVT[h] * g.K_j1[h] - fm.P[h],
                 Z = fm.KVT[h] * g.K_m1[h] + fm.P[h];
    out[h] = W * Z - (Y + X) * (Y + X) / 4.0;
  }
  return out;
}

Eigen::MatrixXd dissipation_matrix(const FlexibleJointModel& fm, const PhaseGains& g) {
  const int n = fm.nq(), nx = n + kNumDrives;
  Eigen::MatrixXd Dm = Eigen::MatrixXd::Zero(nx, nx);
  Dm.topLeftCorner(n, n) = fm.N.asDiagonal();
  Dm.bottomLeftCorner(kNumDrives, n) = fm.KVT.cwiseProduct(g.K_j2).asDiagonal() * Eigen::MatrixXd(fm.S);
  Dm.bottomRightCorner(kNumDrives, kNumDrives) = (fm.D + fm.KVT.cwiseProduct(g.K_m2)).asDiagonal();
  return Dm;
}

Eigen::MatrixXd stiffness_matrix_lqr(const FlexibleJointModel& fm, const PhaseGains& g) {
  const int n = fm.nq(), nx = n + kNumDrives;
  const Eigen::MatrixXd S = fm.S;
  const Eigen::MatrixXd P = fm.P.asDiagonal();
  Eigen::MatrixXd T = Eigen::MatrixXd::Zero(nx, nx);
  T.topLeftCorner(n, n) = S.transpose() * P * S;
  T.topRightCorner(n, kNumDrives) = -S.transpose() * P;
  T.bottomLeftCorner(kNumDrives, n) = (fm.KVT.cwiseProduct(g.K_j1).asDiagonal() * S) - P * S;
  T.bottomRightCorner(kNumDrives, kNumDrives) = (fm.KVT.cwiseProduct(g.K_m1) + fm.P).asDiagonal();
  return T;
}

}  // namespace coman
