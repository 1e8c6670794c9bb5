#include "coman/core/ds_legs.hpp"

namespace coman {

Vec6 leg_deviation(const Vec6& x) {
  Vec6 d;
  for (int i = 0; i < kNumDrives; ++i) d[i] = 0.5 * (x[i] - x[kNumDrives - 1 - i]);
  return d;
}

Vec6 ds_leg_correction(const FlexibleJointModel& ds, const PhaseGains& g, bool tracking,
                       const JointReference& r, const SensorFrame& s) {
  const Vec6 dq_d = leg_deviation(r.q), dq = leg_deviation(s.q), dqd = leg_deviation(s.qdot);
  Vec6 v = g.K_m1.cwiseProduct(dq_d) + g.K_j1.cwiseProduct(dq_d - dq);
  if (!tracking) return v - g.K_j2.cwiseProduct(dqd);
  const Vec6 dqd_d = leg_deviation(r.qd), dqdd_d = leg_deviation(r.qdd);
  return v + g.K_m2.cwiseProduct(dqd_d) + g.K_j2.cwiseProduct(dqd_d - dqd) +
         (ds.J.cwiseProduct(dqdd_d) + ds.D.cwiseProduct(dqd_d)).cwiseQuotient(ds.KVT);
}

}  // namespace coman
