#include "switch_jump.hpp"

#include "coman/core/feedforward.hpp"

namespace coman::daemon {
namespace {

// The law's pieces for one controller (controller.cpp's update, term by term).
struct Pieces {
  Vec6 link_ref, link_rate, link, link_vel;   // S q_d, S qd_d, S q, S qd in drive order
  Vec6 deflection, deflection_rate;           // theta_d - S q_d, thd_d - S qd_d
};

Pieces pieces(const SwitchSide& c, const SensorFrame& s, const JointReference& r, bool rates) {
  const FlexibleJointModel& m = *c.model;
  Pieces p;
  p.link_ref = m.S * c.out->motor.q_link;
  p.link_rate = rates ? Vec6(m.S * to_model_coordinates(m, r.qd)) : Vec6::Zero();
  p.link = m.S * to_model_coordinates(m, s.q);
  p.link_vel = m.S * to_model_coordinates(m, s.qdot);
  p.deflection = c.out->motor.theta - p.link_ref;
  p.deflection_rate = c.out->motor.theta_dot - p.link_rate;
  return p;
}

}  // namespace

SwitchJumpTerms decompose_switch_jump(const SwitchSide& from, const SwitchSide& to, const SensorFrame& s,
                                      const JointReference& r, bool rates) {
  SwitchJumpTerms t;
  t.ds_legs = to.ds_legs - from.ds_legs;
  t.total = (to.out->unsaturated + to.ds_legs) - (from.out->unsaturated + from.ds_legs);
  // The split is the paper's law's: a controller whose output carries no motor reference of
  // its model (a registered one, controller_registry.hpp) leaves only the total.
  auto paper_law = [](const SwitchSide& c) { return c.out->motor.q_link.size() == c.model->S.cols(); };
  if (!paper_law(from) || !paper_law(to)) {
    t.decomposed = false;
    return t;
  }
  const Pieces a = pieces(from, s, r, rates), b = pieces(to, s, r, rates);
  const PhaseGains &ga = *from.gains, &gb = *to.gains;
  t.feedforward = (to.out->motor.v_ff - from.out->motor.v_ff) +
                  gb.K_m1.cwiseProduct(b.deflection - a.deflection) +
                  gb.K_m2.cwiseProduct(b.deflection_rate - a.deflection_rate);
  t.averaging = gb.K_m1.cwiseProduct(b.link_ref - a.link_ref) + gb.K_m2.cwiseProduct(b.link_rate - a.link_rate) +
                gb.K_j1.cwiseProduct((b.link_ref - b.link) - (a.link_ref - a.link)) +
                gb.K_j2.cwiseProduct((b.link_rate - b.link_vel) - (a.link_rate - a.link_vel));
  t.gains = (gb.K_m1 - ga.K_m1).cwiseProduct(from.out->motor.theta - s.theta) +
            (gb.K_m2 - ga.K_m2).cwiseProduct(from.out->motor.theta_dot - s.theta_dot) +
            (gb.K_j1 - ga.K_j1).cwiseProduct(a.link_ref - a.link) +
            (gb.K_j2 - ga.K_j2).cwiseProduct(a.link_rate - a.link_vel);
  return t;
}

}  // namespace coman::daemon
