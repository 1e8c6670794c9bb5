#include "coman/core/controller.hpp"

#include "coman/core/errors.hpp"
#include "coman/core/planar_dynamics.hpp"

namespace coman {

const char* controller_name(ControllerType t) {
  switch (t) {
    case ControllerType::A: return "A";
    case ControllerType::B: return "B";
    case ControllerType::C: return "C";
  }
  return "?";
}

const char* controller_description(ControllerType t) {
  switch (t) {
    case ControllerType::A: return "PDD + desired gravity compensation";
    case ControllerType::B: return "PPDD + desired gravity compensation";
    case ControllerType::C: return "PD + desired gravity compensation";
  }
  return "?";
}

std::uint8_t Saturation::apply(Vec6& v) const {
  std::uint8_t mask = 0;
  for (int i = 0; i < kNumDrives; ++i) {
    if (!std::isfinite(v[i])) {
      v[i] = 0.0;
      mask |= static_cast<std::uint8_t>(1u << i);
    } else if (v[i] > limit[i]) {
      v[i] = limit[i];
      mask |= static_cast<std::uint8_t>(1u << i);
    } else if (v[i] < -limit[i]) {
      v[i] = -limit[i];
      mask |= static_cast<std::uint8_t>(1u << i);
    }
  }
  return mask;
}

PhaseGains effective_gains(ControllerType type, const PhaseGains& g) {
  PhaseGains e = g;
  if (type == ControllerType::A) e.K_j1.setZero();
  if (type == ControllerType::C) {
    e.K_j1.setZero();
    e.K_j2.setZero();
  }
  return e;
}

GravityCompensationController::GravityCompensationController(const FlexibleJointModel& model,
                                                             ControllerType type,
                                                             const PhaseGains& gains,
                                                             bool tracking_feedforward,
                                                             const Saturation& saturation)
    : model_(model), type_(type), gains_(effective_gains(type, gains)),
      terms_(tracking_feedforward ? kFfExact : kFfGravityOnly), sat_(saturation) {
  // Every command path ends in this saturation: an unbounded or inverted limit is refused.
  if (!saturation.limit.allFinite() || !(saturation.limit.minCoeff() > 0.0))
    throw ConfigError("controller: voltage limit must be finite and > 0 for every drive");
}

void GravityCompensationController::update(const SensorFrame& s, const JointReference& r,
                                            ControlOutput& out) {
  out.fault = kFaultNone;
  if (!s.all_finite()) out.fault |= kFaultSensorNonFinite;
  if (!r.all_finite()) out.fault |= kFaultReferenceNonFinite;
  if (out.fault != kFaultNone) {
    out.volts.setZero();
    out.unsaturated.setZero();
    out.saturated = 0;
    return;
  }
  motor_reference(model_, r, terms_, out.motor);
  const FlexibleJointModel& m = model_;
  // Link feedback in drive coordinates: S q with q the model's link state (drive_side: S as
  // its index map, the same bits as the product for these means, never -0).
  const Vec6 Sq = drive_side(m, to_model_coordinates(m, s.q));
  const Vec6 Sqd = drive_side(m, to_model_coordinates(m, s.qdot));
  const Vec6 Sq_d = drive_side(m, out.motor.q_link);
  const Vec6 Sqd_d = (terms_ & kFfRates) ? drive_side(m, to_model_coordinates(m, r.qd)) : Vec6::Zero();
  const PhaseGains& g = gains_;
  Vec6 v = g.K_m1.cwiseProduct(out.motor.theta - s.theta) + g.K_j1.cwiseProduct(Sq_d - Sq) +
           g.K_m2.cwiseProduct(out.motor.theta_dot - s.theta_dot) +
           g.K_j2.cwiseProduct(Sqd_d - Sqd) + out.motor.v_ff;
  out.unsaturated = v;
  if (!v.allFinite()) out.fault |= kFaultOutputNonFinite;
  out.saturated = sat_.apply(v);
  out.volts = v;
}

Vec6 GravityCompensationController::gravity_compensation(const Vec6& q_d_drive) const {
  // eq. (8)/(12): u_gc = -K_VT^-1 (K_VT K_m1 P^-1 + I) (S^T)^+ tau_g(q_d)
  PlanarData d(model_.rigid);
  const VecN q = to_model_coordinates(model_, q_d_drive);
  const Vec6 t = model_.St_pinv * gravity_torque(model_.rigid, d, q);
  const Vec6 k = model_.KVT.cwiseProduct(gains_.K_m1).cwiseQuotient(model_.P) + Vec6::Ones();
  return -(k.cwiseProduct(t)).cwiseQuotient(model_.KVT);
}

}  // namespace coman
