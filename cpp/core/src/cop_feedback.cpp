#include "coman/core/cop_feedback.hpp"

#include <algorithm>
#include <cmath>

#include "coman/core/sensor_frame.hpp"

namespace coman {

double cop_command_margin(double alpha_cop, double t_s, double v_cop, double min_margin,
                          double polygon_length) {
  // eq. (27): t_s v_CoP < alpha_CoP eps  <=>  eps > t_s v_CoP / alpha_CoP.
  const double m = std::max(min_margin, t_s * std::abs(v_cop) / alpha_cop);
  return std::min(m, 0.5 * polygon_length);
}

double clamp_into_polygon(double p, double heel, double toe, double margin) {
  const double lo = heel + margin, hi = toe - margin;
  if (!(lo < hi)) return 0.5 * (heel + toe);
  return std::clamp(p, lo, hi);
}

void cop_feedback_step(const CopFeedbackGains& g, const CopFeedbackInput& in, double dt,
                       CopFeedbackState& s, CopFeedbackOutput& out) {
  out.margin = cop_command_margin(in.alpha_cop, in.t_s, in.v_cop, g.min_margin, in.toe - in.heel);
  out.cop_desired = dcm_cop_command(in.zmp_ref, in.dcm, in.dcm_ref, g.k_dcm, in.omega);
  out.cop_command = clamp_into_polygon(out.cop_desired, in.heel, in.toe, out.margin);
  const double excess = out.cop_desired - out.cop_command;

  // Ankle admittance: a CoP behind its command leans the legs back (which first moves the
  // CoP forward); no measurement, no correction.
  double lean_rate = in.cop_valid ? -g.ankle_admittance * (out.cop_command - in.cop) : 0.0;
  // Anti-windup: while the polygon cannot take p_d, yielding towards the excess would only
  // carry the CoM further out over the edge the CoP already sits on.
  if (excess * lean_rate > 0.0) lean_rate = 0.0;
  if (in.leak && g.ankle_leak_time > 0.0) lean_rate -= s.lean / g.ankle_leak_time;
  const double lean = std::clamp(s.lean + dt * lean_rate, -g.max_lean, g.max_lean);
  s.lean_rate = (lean - s.lean) / dt;
  s.lean = lean;

  if (g.hip_accel_gain > 0.0) {
    // Part 4: a CMP offset through the trunk's angular acceleration.  The ankle saturated
    // (the measured CoP on an edge) asks at least hip_edge_excess towards that edge.
    double e = excess;
    if (in.cop_valid && g.hip_edge_excess > 0.0) {
      if (in.cop >= in.toe - g.hip_edge_band) e = std::max(e, g.hip_edge_excess);
      if (in.cop <= in.heel + g.hip_edge_band) e = std::min(e, -g.hip_edge_excess);
    }
    double rate = s.trunk_rate + dt * hip_trunk_accel(g, e, s.trunk, s.trunk_rate, dt);
    double trunk = s.trunk + dt * rate;
    if (std::abs(trunk) > g.max_trunk) {   // on the bound: held there
      trunk = std::clamp(trunk, -g.max_trunk, g.max_trunk);
      rate = 0.0;
    }
    s.trunk_accel = (rate - s.trunk_rate) / dt;
    s.trunk_rate = rate;
    s.trunk = trunk;
    return;
  }
  // Hip strategy: the trunk pitches towards what the polygon could not take, then returns.
  s.trunk_accel = 0.0;
  double trunk_rate = g.hip_gain * excess;
  if (g.hip_leak_time > 0.0) trunk_rate -= s.trunk / g.hip_leak_time;
  const double trunk = std::clamp(s.trunk + dt * trunk_rate, -g.max_trunk, g.max_trunk);
  s.trunk_rate = (trunk - s.trunk) / dt;
  s.trunk = trunk;
}

double hip_trunk_accel(const CopFeedbackGains& g, double e, double trunk, double trunk_rate,
                       double dt) {
  const double T = std::max(g.hip_return_time, 1e-3);
  const double a = g.max_trunk_accel;
  double acc = g.hip_accel_gain * e - trunk / (T * T) - 2.0 * trunk_rate / T;
  // Brake (bang-bang, Pratt et al. 2006) to stop at the bound: the rate towards it is kept
  // to what full deceleration can still stop there, in this discrete time (x_{k+1} = x_k +
  // dt v_{k+1}: v^2 / 2a + v dt / 2 <= the way left).
  const auto stoppable = [&](double left) {
    const double h = 0.5 * a * dt;
    return -h + std::sqrt(h * h + 2.0 * a * std::max(left, 0.0));
  };
  acc = std::min(acc, (stoppable(g.max_trunk - trunk) - trunk_rate) / dt);
  acc = std::max(acc, (-stoppable(g.max_trunk + trunk) - trunk_rate) / dt);
  return std::clamp(acc, -a, a);
}

PostureOffsets posture_offsets(const PlanarModel& m) {
  // Body pitch = sum of sign_j q_j over the joints from the left foot (planar tree,
  // drive order LA LK LH RH RK RA = model order of the LSS model).
  PostureOffsets o;
  const auto s = [&](int j) { return m.bodies[static_cast<std::size_t>(j)].sign; };
  // Left shank and thigh lean by 1 rad (knee unchanged), trunk pitch unchanged.
  o.lean_left[kLA] = 1.0 / s(0);
  o.lean_left[kLH] = -1.0 / s(2);
  // Right thigh and shank lean by 1 rad with the trunk unchanged, right foot pitch unchanged.
  o.lean_right[kRH] = 1.0 / s(3);
  o.lean_right[kRA] = -1.0 / s(5);
  // Trunk pitch by 1 rad, both thighs keeping their orientation.
  o.trunk[kLH] = 1.0 / s(2);
  o.trunk[kRH] = -1.0 / s(3);
  return o;
}

void apply_posture_offsets(const PostureOffsets& o, const PostureOffsetValues& v, JointReference& r) {
  r.q += v.lean_left * o.lean_left + v.lean_right * o.lean_right + v.trunk * o.trunk;
  r.qd += v.lean_left_rate * o.lean_left + v.lean_right_rate * o.lean_right + v.trunk_rate * o.trunk;
  r.qdd += v.trunk_accel * o.trunk;
}

}  // namespace coman
