#include "coman/core/feedforward.hpp"

#include "coman/core/inverse_dynamics.hpp"
#include "coman/core/jet.hpp"

namespace coman {

VecN to_model_coordinates(const FlexibleJointModel& fm, const Vec6& x) {
  // (S^T S) is diagonal (each drive moves one joint): divide by the drive count per joint.
  const VecN counts = fm.S.colwise().sum().transpose();
  return (fm.S.transpose() * x).cwiseQuotient(counts);
}

void motor_reference(const FlexibleJointModel& fm, const JointReference& ref, bool tracking,
                     MotorReference& out) {
  const int n = fm.nq();
  out.q_link = to_model_coordinates(fm, ref.q);
  std::array<Jet2, kMaxDof> q, v, a, tau;
  VecN qd, qdd;   // model coordinates of the reference rates (tracking only)
  if (tracking) {
    qd = to_model_coordinates(fm, ref.qd);
    qdd = to_model_coordinates(fm, ref.qdd);
    const VecN q3 = to_model_coordinates(fm, ref.q3);
    const VecN q4 = to_model_coordinates(fm, ref.q4);
    for (int i = 0; i < n; ++i) {
      q[i] = Jet2(out.q_link[i], qd[i], qdd[i]);
      v[i] = Jet2(qd[i], qdd[i], q3[i]);
      a[i] = Jet2(qdd[i], q3[i], q4[i]);
    }
  } else {
    for (int i = 0; i < n; ++i) q[i] = Jet2(out.q_link[i]);
  }
  inverse_dynamics<Jet2>(fm.rigid, q, v, a, tau);   // M a + C v - tau_g, with jets
  // f = tau + N v (link coordinates) -> drive side through (S^T)^+ and P^-1
  VecN f0(n), f1(n), f2(n);
  for (int i = 0; i < n; ++i) {
    const Jet2 fi = tau[i] + Jet2(fm.N[i]) * v[i];
    f0[i] = fi.v;
    f1[i] = fi.d;
    f2[i] = fi.dd;
  }
  const Vec6 Sq = fm.S * out.q_link;
  const Vec6 Sqd = tracking ? Vec6(fm.S * qd) : Vec6::Zero();
  const Vec6 Sqdd = tracking ? Vec6(fm.S * qdd) : Vec6::Zero();
  const Vec6 defl = (fm.St_pinv * f0).cwiseQuotient(fm.P);   // theta_d - S q_d
  out.theta = Sq + defl;
  out.theta_dot = Sqd + (fm.St_pinv * f1).cwiseQuotient(fm.P);
  out.theta_ddot = Sqdd + (fm.St_pinv * f2).cwiseQuotient(fm.P);
  out.v_ff = (fm.J.cwiseProduct(out.theta_ddot) + fm.D.cwiseProduct(out.theta_dot) +
              fm.P.cwiseProduct(defl))
                 .cwiseQuotient(fm.KVT);
}

}  // namespace coman
