// A small closed-loop integrator for controller tests: the nonlinear flexible-joint model
// of a phase (eqs. 1-4) driven by a JointController, RK4.  `zoh` holds the voltage over
// each control period (as on the robot); otherwise the controller is evaluated at every
// RK4 stage (the continuous-time law the proofs are about).
#pragma once

#include <functional>

#include "coman/core/controller.hpp"
#include "coman/core/planar_dynamics.hpp"

namespace coman::test {

struct FlexState {
  VecN q, v;
  Vec6 th, thd;
};

inline FlexState axpy(const FlexState& s, double h, const FlexState& k) {
  return {s.q + h * k.q, s.v + h * k.v, s.th + h * k.th, s.thd + h * k.thd};
}

// Drive-order sensor frame of a model state (link values mapped through S).
inline SensorFrame sense(const FlexibleJointModel& fm, const FlexState& s) {
  SensorFrame f;
  f.q = fm.S * s.q;
  f.qdot = fm.S * s.v;
  f.theta = s.th;
  f.theta_dot = s.thd;
  f.tau = fm.P.cwiseProduct(s.th - f.q);
  return f;
}

class ClosedLoopSim {
 public:
  using RefFn = std::function<JointReference(double)>;
  ClosedLoopSim(const FlexibleJointModel& fm, JointController& c, RefFn ref, double dt, bool zoh)
      : fm_(fm), c_(c), ref_(std::move(ref)), dt_(dt), zoh_(zoh), d_(fm.rigid) {}

  FlexState deriv(const FlexState& s, const Vec6& V) {
    FlexState k;
    VecN qdd;
    Vec6 thdd;
    flexible_forward_dynamics(fm_, d_, s.q, s.v, s.th, s.thd, V, qdd, thdd);
    k.q = s.v;
    k.v = qdd;
    k.th = s.thd;
    k.thd = thdd;
    return k;
  }
  Vec6 volts(const FlexState& s, double t) {
    c_.compute(sense(fm_, s), ref_(t), out_);
    max_abs_v_ = std::max(max_abs_v_, out_.volts.cwiseAbs().maxCoeff());
    return out_.volts;
  }
  void step(FlexState& s, double& t) {
    const Vec6 V0 = volts(s, t);
    auto V = [&](const FlexState& x, double tt) { return zoh_ ? V0 : volts(x, tt); };
    const FlexState k1 = deriv(s, V0);
    const FlexState s2 = axpy(s, 0.5 * dt_, k1);
    const FlexState k2 = deriv(s2, V(s2, t + 0.5 * dt_));
    const FlexState s3 = axpy(s, 0.5 * dt_, k2);
    const FlexState k3 = deriv(s3, V(s3, t + 0.5 * dt_));
    const FlexState s4 = axpy(s, dt_, k3);
    const FlexState k4 = deriv(s4, V(s4, t + dt_));
    s.q += dt_ / 6 * (k1.q + 2 * k2.q + 2 * k3.q + k4.q);
    s.v += dt_ / 6 * (k1.v + 2 * k2.v + 2 * k3.v + k4.v);
    s.th += dt_ / 6 * (k1.th + 2 * k2.th + 2 * k3.th + k4.th);
    s.thd += dt_ / 6 * (k1.thd + 2 * k2.thd + 2 * k3.thd + k4.thd);
    t += dt_;
  }
  double max_abs_volts() const { return max_abs_v_; }
  const ControlOutput& last() const { return out_; }

 private:
  const FlexibleJointModel& fm_;
  JointController& c_;
  RefFn ref_;
  double dt_;
  bool zoh_;
  PlanarData d_;
  ControlOutput out_;
  double max_abs_v_ = 0.0;
};

}  // namespace coman::test
