// Desired joint motion at one instant, in drive order (LA LK LH RH RK RA): the set-point
// q_d and, for tracking, its time derivatives up to the fourth (the feed-forward of
// eq. (C1) needs theta_d and its second derivative, hence q_d''''.).  In double support
// left and right entries of a joint must agree (the DS model moves both legs together).
#pragma once

#include "coman/core/types.hpp"

namespace coman {

struct JointReference {
  Vec6 q = Vec6::Zero();     // rad
  Vec6 qd = Vec6::Zero();    // rad/s
  Vec6 qdd = Vec6::Zero();   // rad/s^2
  Vec6 q3 = Vec6::Zero();    // rad/s^3
  Vec6 q4 = Vec6::Zero();    // rad/s^4

  static JointReference setpoint(const Vec6& q) {
    JointReference r;
    r.q = q;
    return r;
  }
  bool all_finite() const {
    return q.allFinite() && qd.allFinite() && qdd.allFinite() && q3.allFinite() && q4.allFinite();
  }
};

}  // namespace coman
