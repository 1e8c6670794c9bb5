#include "coman/core/ds_legs.hpp"

namespace coman {

Vec6 leg_deviation(const Vec6& x) {
  Vec6 d;
  for (int i = 0; i < kNumDrives; ++i) d[i] = 0.5 * (x[i] - x[kNumDrives - 1 - i]);
  return d;
}

LawShift ds_leg_shift(const FlexibleJointModel& ds, bool tracking, const JointReference& r, const SensorFrame& s) {
  LawShift d;
  d.theta = d.link_ref = leg_deviation(r.q);
  d.link = leg_deviation(s.q);
  d.link_vel = leg_deviation(s.qdot);
  if (!tracking) return d;   // the set-point law: no reference rates
  const Vec6 dqd_d = leg_deviation(r.qd), dqdd_d = leg_deviation(r.qdd);
  d.theta_dot = d.link_rate = dqd_d;
  d.v_ff = (ds.J.cwiseProduct(dqdd_d) + ds.D.cwiseProduct(dqd_d)).cwiseQuotient(ds.KVT);
  return d;
}

Vec6 ds_leg_correction(const FlexibleJointModel& ds, const PhaseGains& g, bool tracking,
                       const JointReference& r, const SensorFrame& s) {
  return ds_leg_shift(ds, tracking, r, s).volts(g);
}

}  // namespace coman
