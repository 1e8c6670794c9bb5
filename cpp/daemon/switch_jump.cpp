#include "switch_jump.hpp"

#include "coman/core/feedforward.hpp"

namespace coman::daemon {
namespace {

// The law's pieces for one controller (controller.cpp's update, term by term), its options'
// shifts added.
struct Pieces {
  Vec6 link_ref, link_rate, link, link_vel;   // S q_d, S qd_d, S q, S qd in drive order
  Vec6 theta, theta_dot, v_ff;                // theta_d, thd_d, V_mff
  Vec6 deflection, deflection_rate;           // theta_d - S q_d, thd_d - S qd_d
};

Pieces pieces(const SwitchSide& c, const SensorFrame& s, const JointReference& r, bool rates) {
  const FlexibleJointModel& m = *c.model;
  LawShift d = c.legs;
  d += c.ff;
  Pieces p;
  p.link_ref = m.S * c.out->motor.q_link + d.link_ref;
  p.link_rate = (rates ? Vec6(m.S * to_model_coordinates(m, r.qd)) : Vec6::Zero()) + d.link_rate;
  p.link = m.S * to_model_coordinates(m, s.q) + d.link;
  p.link_vel = m.S * to_model_coordinates(m, s.qdot) + d.link_vel;
  p.theta = c.out->motor.theta + d.theta;
  p.theta_dot = c.out->motor.theta_dot + d.theta_dot;
  p.v_ff = c.out->motor.v_ff + d.v_ff;
  p.deflection = p.theta - p.link_ref;
  p.deflection_rate = p.theta_dot - p.link_rate;
  return p;
}

}  // namespace

SwitchJumpTerms decompose_switch_jump(const SwitchSide& from, const SwitchSide& to, const SensorFrame& s,
                                      const JointReference& r, bool rates) {
  SwitchJumpTerms t;
  const Vec6 legs_from = from.legs.volts(*from.gains), legs_to = to.legs.volts(*to.gains);
  const Vec6 ff_from = from.ff.volts(*from.gains), ff_to = to.ff.volts(*to.gains);
  t.ds_legs = legs_to - legs_from;
  t.ds_feedforward = ff_to - ff_from;
  t.total = (to.out->unsaturated + legs_to + ff_to) - (from.out->unsaturated + legs_from + ff_from);
  // The split is the paper's law's: a controller whose output carries no motor reference of
  // its model (a registered one, controller_registry.hpp) leaves only the total.
  auto paper_law = [](const SwitchSide& c) { return c.out->motor.q_link.size() == c.model->S.cols(); };
  if (!paper_law(from) || !paper_law(to)) {
    t.decomposed = false;
    return t;
  }
  const Pieces a = pieces(from, s, r, rates), b = pieces(to, s, r, rates);
  const PhaseGains &ga = *from.gains, &gb = *to.gains;
  t.feedforward = (b.v_ff - a.v_ff) + gb.K_m1.cwiseProduct(b.deflection - a.deflection) +
                  gb.K_m2.cwiseProduct(b.deflection_rate - a.deflection_rate);
  t.averaging = gb.K_m1.cwiseProduct(b.link_ref - a.link_ref) + gb.K_m2.cwiseProduct(b.link_rate - a.link_rate) +
                gb.K_j1.cwiseProduct((b.link_ref - b.link) - (a.link_ref - a.link)) +
                gb.K_j2.cwiseProduct((b.link_rate - b.link_vel) - (a.link_rate - a.link_vel));
  t.gains = (gb.K_m1 - ga.K_m1).cwiseProduct(a.theta - s.theta) +
            (gb.K_m2 - ga.K_m2).cwiseProduct(a.theta_dot - s.theta_dot) +
            (gb.K_j1 - ga.K_j1).cwiseProduct(a.link_ref - a.link) +
            (gb.K_j2 - ga.K_j2).cwiseProduct(a.link_rate - a.link_vel);
  return t;
}

}  // namespace coman::daemon
