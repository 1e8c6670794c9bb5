#include "coman/core/ds_whole_body.hpp"

#include "coman/core/smoothstep.hpp"

#include <algorithm>


namespace coman {

void whole_body_ds_reference(const FlexibleJointModel& lss, const FlexibleJointModel& rss, double right_share,
                             const JointReference& r, unsigned terms, MotorReference& scratch, MotorReference& out) {
  motor_reference(lss, r, terms, out);
  motor_reference(rss, r, terms, scratch);
  const double a = right_share;
  out.theta += a * (scratch.theta - out.theta);
  out.theta_dot += a * (scratch.theta_dot - out.theta_dot);
  out.theta_ddot += a * (scratch.theta_ddot - out.theta_ddot);
  out.v_ff += a * (scratch.v_ff - out.v_ff);
}

LawShift ds_whole_body_shift(const FlexibleJointModel& ds, unsigned terms, const MotorReference& ds_ref,
                             const MotorReference& wb, const JointReference& r) {
  // Both references are S q_d + deflection: the whole-body one on each leg's own q_d, the
  // DS one on the legs' mean, so their difference less the legs' deviation from the mean
  // (leg_deviation) is the change of the deflection alone; likewise the rates when the
  // feed-forward has them, and V_mff's motor terms on those rates.
  const bool rates = terms & kFfRates;
  const Vec6 dq = leg_deviation(r.q);
  const Vec6 dqd = rates ? leg_deviation(r.qd) : Vec6::Zero();
  const Vec6 dqdd = rates ? leg_deviation(r.qdd) : Vec6::Zero();
  Vec6 motor_dev = Vec6::Zero();
  if (terms & kFfMotorInertia) motor_dev += ds.J.cwiseProduct(dqdd);
  if (terms & kFfMotorDamping) motor_dev += ds.D.cwiseProduct(dqd);
  LawShift d;
  d.theta = wb.theta - ds_ref.theta - dq;
  d.theta_dot = wb.theta_dot - ds_ref.theta_dot - dqd;
  d.v_ff = wb.v_ff - ds_ref.v_ff - motor_dev.cwiseQuotient(ds.KVT);
  return d;
}

Vec6 ds_whole_body_correction(const FlexibleJointModel& ds, const PhaseGains& g, unsigned terms,
                              const MotorReference& ds_ref, const MotorReference& wb, const JointReference& r) {
  return ds_whole_body_shift(ds, terms, ds_ref, wb, r).volts(g);
}

double ds_right_share(double from, double to, double t0, double t1, double t) {
  if (!(t1 > t0)) return t >= t1 ? to : from;
  return from + (to - from) * smoothstep((t - t0) / (t1 - t0));
}

}  // namespace coman
