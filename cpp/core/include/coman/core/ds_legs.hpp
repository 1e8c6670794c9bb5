// Double support with the feet apart (docs/daemon.md, "Double support with the feet apart").
//
// The paper's DS model has the feet together: it lumps the two legs into one, so the DS
// law sees the mean of the legs, q0 = (S^T S)^-1 S^T q, and gives both drives of a joint
// the same motor reference.  Between steps the feet are apart and the legs' references
// differ (by up to 0.4 rad on the paper walk), so each motor is driven towards the other
// leg's angle as much as towards its own and the legs fight through the ground.
//
// Choice: each leg's own reference and measurement through its own drives.  The DS law is
// linear in theta_d, thd_d, q_d, qd_d and V_mff, so running it per leg (theta_d of a drive
// shifted by its leg's deviation from the mean, the DS torque split kept) is the lumped
// output plus the same law applied to the deviations dx = x - S x0 (zero for equal legs):
//   dV = K_m1 dq_d + K_j1 (dq_d - dq) + K_m2 dqd_d + K_j2 (dqd_d - dqd)
//        + K_VT^-1 (J dqdd_d + D dqd_d)                         (tracking feed-forward on)
//   dV = K_m1 dq_d + K_j1 (dq_d - dq) - K_j2 dqd                 (off: set-point law)
// with the controller's effective gains (K_j1 = 0 for A, K_j1 = K_j2 = 0 for C).  The
// controllers themselves are unchanged; the daemon adds dV in double support.
#pragma once

#include "coman/core/controller.hpp"
#include "coman/core/reference.hpp"
#include "coman/core/sensor_frame.hpp"

namespace coman {

// x - S q0 for drive-order x: each drive's half-difference from the other leg's drive of
// the same joint (drive i pairs with 5 - i).
Vec6 leg_deviation(const Vec6& x);

// A change of the law's inputs, per drive: the motor reference (theta_d, thd_d, V_mff) and the
// link terms (S q_d, S qd_d and the measured S q, S qd the law feeds back).  The law is linear
// in them, so the voltage it adds is volts(g); the switch-jump split (cpp/daemon/switch_jump.hpp)
// adds them to the law's own inputs.
struct LawShift {
  Vec6 theta = Vec6::Zero(), theta_dot = Vec6::Zero(), v_ff = Vec6::Zero();
  Vec6 link_ref = Vec6::Zero(), link_rate = Vec6::Zero(), link = Vec6::Zero(), link_vel = Vec6::Zero();
  Vec6 volts(const PhaseGains& g) const {
    return g.K_m1.cwiseProduct(theta) + g.K_j1.cwiseProduct(link_ref - link) + g.K_m2.cwiseProduct(theta_dot) +
           g.K_j2.cwiseProduct(link_rate - link_vel) + v_ff;
  }
  LawShift& operator+=(const LawShift& o) {
    theta += o.theta, theta_dot += o.theta_dot, v_ff += o.v_ff, link_ref += o.link_ref;
    link_rate += o.link_rate, link += o.link, link_vel += o.link_vel;
    return *this;
  }
};

// The per-leg law as a shift of the lumped one's inputs: each leg's deviation from the mean.
LawShift ds_leg_shift(const FlexibleJointModel& ds, bool tracking, const JointReference& r, const SensorFrame& s);

// dV above for the DS model `ds` (its J, D, K_VT), gains `g` (effective), on frame s:
// ds_leg_shift(...).volts(g).
Vec6 ds_leg_correction(const FlexibleJointModel& ds, const PhaseGains& g, bool tracking,
                       const JointReference& r, const SensorFrame& s);

}  // namespace coman
