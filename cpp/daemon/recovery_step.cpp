#include "recovery_step.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "coman/core/feedforward.hpp"
#include "coman/core/planar_dynamics.hpp"

namespace coman::daemon {

namespace {
// The quintic rest-to-rest blend 10 s^3 - 15 s^4 + 6 s^5 and the lift bump
// (729 / 16) s^2 (1 - s)^4: 1 at s = 1/3, zero rate at both ends and zero acceleration at
// touchdown.  The lift is early and the descent slow: the stance foot has rolled onto its toe,
// so the whole robot is pitched forward and the swing foot meets the ground before the swing's
// end, while still descending (with the symmetric 64 s^3 (1 - s)^3 and step_max_rate, more
// landings tripped the FT-range and link-acceleration checks: docs/experiments.md, "Pushes").
constexpr double kReach = 0.995;   // the legs' hip-ankle distance at most this of their length
constexpr double kPi = 3.14159265358979323846;
double blend(double s) { return s * s * s * (10.0 + s * (-15.0 + 6.0 * s)); }
double bump(double s) {
  const double u = 1.0 - s, u2 = u * u;
  return 729.0 / 16.0 * s * s * u2 * u2;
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
  plan_for(cfg_.time, q0, xi, p, omega);
  if (cfg_.max_rate <= 0.0) return;
  // Stretch the swing so that the fastest drive's reference rate stays under max_rate (the
  // drives saturate at 24 V otherwise); the longer swing moves the capture point on, so the
  // plan is made again for the stretched time until the time settles (the length is clamped
  // to max_length, so it does after a few rounds).
  for (int i = 0; i < 8; ++i) {
    const double T = std::max(cfg_.time, peak_rate_per_s() / cfg_.max_rate);
    if (T <= time_ * (1.0 + 1e-4)) break;
    plan_for(T, q0, xi, p, omega);
  }
}

double RecoveryStep::peak_rate_per_s() const {
  constexpr int kSamples = 100;
  double peak = 0.0;
  Vec6 prev = posture(0.0);
  for (int i = 1; i <= kSamples; ++i) {
    const Vec6 q = posture(static_cast<double>(i) / kSamples);
    peak = std::max(peak, (q - prev).cwiseAbs().maxCoeff() * kSamples);
    prev = q;
  }
  return peak;
}

void RecoveryStep::plan_for(double T, const Vec6& q0, double xi, double p, double omega) {
  time_ = T;
  // Where the capture point will be at touchdown with the CoP held at p (LIP).
  const double xi_td = p + (xi - p) * std::exp(omega * T);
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
  const double T = time_, s = std::clamp(s_time / T, 0.0, 1.0);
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

double RecoveryStep::knee_lift_height(double hip_x, double hip_z, double sole_x, double s) const {
  const double l1 = thigh_, l2 = shank_;
  const double ux = hip_x - sole_x, uz0 = hip_z - foot_;
  // The ground-level leg's knee (straight if the ground is out of reach), then bent further.
  const double c0 = (ux * ux + uz0 * uz0 - l1 * l1 - l2 * l2) / (2.0 * l1 * l2);
  const double sn = std::sin(kPi * s);
  const double k = std::acos(std::clamp(c0, -1.0, 1.0)) + cfg_.knee_lift * sn * sn;
  // The hip-ankle distance with that knee, the ankle straight below the same x.
  const double d2 = l1 * l1 + l2 * l2 + 2.0 * l1 * l2 * std::cos(k);
  return uz0 - std::sqrt(std::max(d2 - ux * ux, 0.0));
}

Vec6 RecoveryStep::posture(double s) const {
  const double b = blend(s);
  const double hx = hip0_x_ + b * (hip1_x_ - hip0_x_), hz = hip0_z_ + b * (hip1_z_ - hip0_z_);
  const Eigen::Vector3d l = leg(hx, hz, 0.0, 0.0);
  const double lift = cfg_.knee_lift > 0.0 ? knee_lift_height(hx, hz, b * length_, s) : cfg_.height * bump(s);
  const Eigen::Vector3d r = leg(hx, hz, b * length_, lift);
  Vec6 q;
  q << l[0], l[1], l[2], r[2], r[1], r[0];
  return q + (1.0 - b) * offset0_;
}

void RecoveryStep::reference(double s_time, JointReference& r) const {
  const double T = time_;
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
