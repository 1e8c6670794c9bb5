// Linearisation of a phase model about a configuration (paper eq. 18): Coriolis terms drop
// out, the inertia is inverted.  State x = [q; theta; qd; thetad] (link coordinates of
// the model, then the six drives), input u = V (drive order).
//   M_L xdd + N_L xd + P_L x = E_m K_VT u,
//   M_L = blkdiag(M(q*), J), N_L = blkdiag(N, D),
//   P_L = [[S^T P S - G, -S^T P], [-P S, P]],  G = d tau_g/dq (q*) (zero when gravity is
//   left out, as the paper does for the LQR design).
// Closed loops of the controllers about the same point, with the set-point reference as
// input, give the link-side bandwidths of Tables 6-8 and the eigenvalue checks.
#pragma once

#include <Eigen/Core>

#include "coman/core/controller.hpp"

namespace coman {

struct LinearModel {
  Eigen::MatrixXd A;   // 2(n+6) x 2(n+6)
  Eigen::MatrixXd B;   // 2(n+6) x 6
};

LinearModel linearize(const FlexibleJointModel& fm, const VecN& q_star, bool with_gravity);

// State feedback of a controller law about q*: u = -K x + L dq_d (+ constants that cancel
// at the equilibrium).  K is 6 x 2(n+6), L is 6 x n.
struct ControllerLinearization {
  Eigen::MatrixXd K;
  Eigen::MatrixXd L;
};
ControllerLinearization linearize_controller(const FlexibleJointModel& fm, ControllerType type,
                                             const PhaseGains& gains, const VecN& q_star);

// Closed loop x' = A_cl x + B_cl dq_d, y = C_cl x = q (link coordinates).
struct ClosedLoop {
  Eigen::MatrixXd A, B, C;
};
ClosedLoop closed_loop(const FlexibleJointModel& fm, ControllerType type, const PhaseGains& gains,
                       const VecN& q_star);

// Decentralised (per-drive) gains from a full state-feedback matrix K (6 x 2(n+6)): the
// entries of K that a diagonal PPDD law can realise: drive h, its own motor states and the
// link states of the joint it drives (paper's decentralisation, truncation).
PhaseGains decentralise(const FlexibleJointModel& fm, const Eigen::MatrixXd& K);
// The inverse: the structured K of per-drive gains (u = -K x).
Eigen::MatrixXd structured_feedback(const FlexibleJointModel& fm, const PhaseGains& g);

}  // namespace coman
