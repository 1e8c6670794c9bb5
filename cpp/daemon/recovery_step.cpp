#include "recovery_step.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "coman/core/feedforward.hpp"
#include "coman/core/planar_dynamics.hpp"

namespace coman::daemon {

namespace {
// The quintic rest-to-rest blend 10 s^3 - 15 s^4 + 6 s^5 and the lift bump 64 s^3 (1 - s)^3
// (1 at mid-swing; both with zero rate and acceleration at the ends).
constexpr double kReach = 0.995;   // the legs' hip-ankle distance at most this of their length
double blend(double s) { return s * s * s * (10.0 + s * (-15.0 + 6.0 * s)); }
double bump(double s) {
  const double u = s * (1.0 - s);
  return 64.0 * u * u * u;
}
}  // namespace

RecoveryStep::RecoveryStep(const RecoveryStepConfig& cfg, const FlexibleJointModel& lss,
                           const FlexibleJointModel& rss)
    : cfg_(cfg), lss_(&lss), rss_(&rss), data_(std::make_unique<PlanarData>(lss.rigid)),
      rss_data_(std::make_unique<PlanarData>(rss.rigid)) {
  PlanarData& d = *data_;
  const VecN q0 = to_model_coordinates(lss, Vec6::Zero());
  const auto z = [&](const char* name) {
    const int f = lss.rigid.frame_index(name);
    if (f < 0) throw std::runtime_error(std::string("recovery step: the LSS model has no frame ") + name);
    return frame_position(lss.rigid, d, q0, f)[1];
  };
  foot_ = z("l_foot");
  shank_ = z("l_shank") - foot_;
  thigh_ = z("l_thigh") - z("l_shank");
  hip_frame_ = lss.rigid.frame_index("l_thigh");
}

Eigen::Vector3d RecoveryStep::leg(double hip_x, double hip_z, double sole_x, double sole_z) const {
  const double ux = hip_x - sole_x, uz = hip_z - (sole_z + foot_);
  const double l1 = thigh_, l2 = shank_;
  const double c = (ux * ux + uz * uz - l1 * l1 - l2 * l2) / (2.0 * l1 * l2);
  const double qk = std::acos(std::clamp(c, -1.0, 1.0));
  const double gam = std::atan2(l2 * std::sin(qk), l1 + l2 * std::cos(qk));
  const double qh = std::atan2(ux, uz) - gam;
  return {-(qh + qk), qk, qh};
}

void RecoveryStep::plan(const Vec6& q0, double xi, double p, double omega) {
  // Where the capture point will be at touchdown with the CoP held at p (LIP).
  const double xi_td = p + (xi - p) * std::exp(omega * cfg_.time);
  // Forward when the capture point left by the toe (p > 0), backward by the heel.
  const bool forward = p > 0.0;
  const double mag = std::clamp(forward ? xi_td : -xi_td, cfg_.min_length, cfg_.max_length);
  length_ = forward ? mag : -mag;
  // The hip where q0's left leg has it (sole flat at the origin), then over the feet's middle,
  // kReach of the reach (the knees off their singularity).
  const Vec2 hip = frame_position(lss_->rigid, *data_, to_model_coordinates(*lss_, q0), hip_frame_);
  hip0_x_ = hip[0];
  hip0_z_ = hip[1];
  const double reach = kReach * (shank_ + thigh_), half = 0.5 * length_;
  hip1_x_ = half;
  hip1_z_ = std::min(hip0_z_, foot_ + std::sqrt(std::max(reach * reach - half * half, 0.0)));
  // The two-link solution at the start against q0 (a setpoint that is not exactly upright and
  // flat-soled): blended out along the swing, so the reference starts at q0 without a step.
  offset0_.setZero();
  offset0_ = q0 - posture(0.0);
  q_end_ = posture(1.0);
}

double RecoveryStep::land(const Vec6& q_meas) {
  const double x = -frame_position(rss_->rigid, *rss_data_, to_model_coordinates(*rss_, q_meas), rss_->swing_sole_frame)[0];
  const double mag = std::clamp(std::abs(x), cfg_.min_length, cfg_.max_length);
  length_ = x < 0.0 ? -mag : mag;
  const double reach = kReach * (shank_ + thigh_), half = 0.5 * length_;
  const double hz = std::min(hip0_z_, foot_ + std::sqrt(std::max(reach * reach - half * half, 0.0)));
  const Eigen::Vector3d l = leg(half, hz, 0.0, 0.0), r = leg(half, hz, length_, 0.0);
  q_end_ << l[0], l[1], l[2], r[2], r[1], r[0];
  q_land_ = q_meas;
  return length_;
}

void RecoveryStep::settle_reference(double s_time, JointReference& r) const {
  const double T = cfg_.time, s = std::clamp(s_time / T, 0.0, 1.0);
  const Vec6 d = q_end_ - q_land_;
  r = JointReference::setpoint(q_land_ + blend(s) * d);
  // d/ds and d2/ds2 of the quintic blend 10 s^3 - 15 s^4 + 6 s^5.
  const double b1 = 30.0 * s * s * (1.0 - s) * (1.0 - s), b2 = 60.0 * s * (1.0 - s) * (1.0 - 2.0 * s);
  r.qd = d * (b1 / T);
  r.qdd = d * (b2 / (T * T));
}

double RecoveryStep::swing_sole_x(const Vec6& q) const {
  return frame_position(lss_->rigid, *data_, to_model_coordinates(*lss_, q), lss_->swing_sole_frame)[0];
}

Vec6 RecoveryStep::posture(double s) const {
  const double b = blend(s);
  const double hx = hip0_x_ + b * (hip1_x_ - hip0_x_), hz = hip0_z_ + b * (hip1_z_ - hip0_z_);
  const Eigen::Vector3d l = leg(hx, hz, 0.0, 0.0);
  const Eigen::Vector3d r = leg(hx, hz, b * length_, cfg_.height * bump(s));
  Vec6 q;
  q << l[0], l[1], l[2], r[2], r[1], r[0];
  return q + (1.0 - b) * offset0_;
}

void RecoveryStep::reference(double s_time, JointReference& r) const {
  const double T = cfg_.time;
  const double s = std::clamp(s_time / T, 0.0, 1.0);
  r = JointReference::setpoint(posture(s));
  if (s <= 0.0 || s >= 1.0) return;
  // Rates by central differences of the analytic posture (h in s).
  const double h = 1e-4;
  const Vec6 qp = posture(std::min(s + h, 1.0)), qm = posture(std::max(s - h, 0.0));
  const double span = std::min(s + h, 1.0) - std::max(s - h, 0.0);
  r.qd = (qp - qm) / (span * T);
  r.qdd = (qp - 2.0 * r.q + qm) / (h * h * T * T);
}

}  // namespace coman::daemon
