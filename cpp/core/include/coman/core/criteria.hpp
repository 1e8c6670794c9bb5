// The paper's stability criteria for a gain set (Section 4, Appendix B/C).
//   gamma     eq. (15): N (D + K_VT K_m2) - (K_VT K_j2)^2 / 4               (PDD, SS)
//   gamma_0   eq. (16): the same per drive with N0 of the joint it drives   (PDD, DS)
//   gamma_LQR eq. (21) with W = P, X = -P, Y = K_VT K_j1 - P, Z = K_VT K_m1 + P:
//             W Z - (Y + X)^2 / 4                                          (PPDD)
//   dissipation (full form): lambda_min of the symmetric part of
//             [[N, 0], [K_VT K_j2 S, D + K_VT K_m2]]  (eq. B7's matrix; the paper's eq. 16
//             mixes a 3x3 N0 with the 6x6 D, so for DS this full 9x9 form is the check)
// All per drive, in drive order.
#pragma once

#include <Eigen/Core>

#include "coman/core/controller.hpp"

namespace coman {

Vec6 gamma_pdd(const FlexibleJointModel& fm, const PhaseGains& g);        // eq. (15)/(16)
Vec6 gamma_lqr(const FlexibleJointModel& fm, const PhaseGains& g);        // eq. (21)
Eigen::MatrixXd dissipation_matrix(const FlexibleJointModel& fm, const PhaseGains& g);
Eigen::MatrixXd stiffness_matrix_lqr(const FlexibleJointModel& fm, const PhaseGains& g);  // T_S_LQR

}  // namespace coman
