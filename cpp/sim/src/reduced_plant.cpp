// Reduced plant: the switched DS / LSS / RSS flexible-joint models (docs/sim.md).
#include "coman/sim/reduced_plant.hpp"

#include <cmath>

#include "coman/sim/ft.hpp"

namespace coman::sim {

namespace {

inline Vec2 perp(const Vec2& r) { return Vec2(r[1], -r[0]); }   // E r, as in coman_core

// The motor position the springs see: theta - offset (the frozen DS leg offsets), through
// the gear backlash of the imperfections when there is one.
inline Vec6 spring_theta(const FlexibleJointModel& fm, const VecN& q, const Vec6& theta, const Vec6& offset,
                         const DriveImperfections& dr) {
  return dr.backlash_half > 0.0 ? backlash_theta(dr, theta - offset, drive_side(fm, q)) : Vec6(theta - offset);
}

// Motor equation (2)/(4) of coman_core (the springs act on S q - (theta - offset)), with the
// imperfections' torque-constant drop and motor friction (identity when off).  The link
// accelerations do not depend on V, so the plant reuses the link part of one evaluation for
// a new voltage and recomputes only this.
inline Vec6 motor_acc(const FlexibleJointModel& fm, const VecN& q, const Vec6& theta,
                      const Vec6& theta_dot, const Vec6& V, const Vec6& offset,
                      const DriveImperfections& dr, double h) {
  const Vec6 a = flexible_motor_accelerations(fm, q, spring_theta(fm, q, theta, offset, dr), theta_dot,
                                              effective_volts(dr, V));
  return motor_friction(dr, a, theta_dot, fm.J, h);
}

int need_frame(const PlanarModel& m, const std::string& name) {
  const int f = m.frame_index(name);
  if (f < 0) throw OptionsError("reduced plant: model " + m.name + " has no frame '" + name + "'");
  return f;
}

}  // namespace

Vec2 com_acceleration_after_kinematics(const PlanarModel& m, PlanarData& d, const VecN& v,
                                       const VecN& qdd) {
  velocities_after_kinematics(m, d, v);
  std::array<double, kMaxBodies> alpha{};
  Vec2 f = Vec2::Zero();
  for (int i = 0; i < m.nq; ++i) {
    const PlanarBody& b = m.bodies[i];
    if (b.parent < 0) {
      alpha[i] = b.sign * qdd[i];
      d.joint_acc[i].setZero();
    } else {
      const int p = b.parent;
      const Vec2 r = d.joint_pos[i] - d.joint_pos[p];
      alpha[i] = alpha[p] + b.sign * qdd[i];
      d.joint_acc[i] = d.joint_acc[p] + alpha[p] * perp(r) - d.omega[p] * d.omega[p] * r;
    }
    const Vec2 rc = d.com[i] - d.joint_pos[i];
    d.com_acc[i] = d.joint_acc[i] + alpha[i] * perp(rc) - d.omega[i] * d.omega[i] * rc;
    f += b.mass * d.com_acc[i];
  }
  return f / m.total_mass;
}

ReducedPlant::ReducedPlant(std::shared_ptr<const ComanModels> models, const PlantOptions& o)
    : Plant(std::move(models), o, "reduced", 1e-3, Integrator::Verlet),
      data_{{PlanarData(models_->ds.rigid), PlanarData(models_->lss.rigid),
             PlanarData(models_->rss.rigid)}} {
  const RobotConfig& rc = models_->config.robot;
  for (Phase p : {Phase::DS, Phase::LSS, Phase::RSS}) {
    const int i = static_cast<int>(p);
    const PlanarModel& m = model_of(p).rigid;
    const FootNames& sup = p == Phase::RSS ? rc.right : rc.left;
    const FootNames& sw = p == Phase::RSS ? rc.left : rc.right;
    ub_frame_[i] = need_frame(m, rc.upper_body);
    sole_frame_[i] = need_frame(m, sup.sole);
    ft_frame_[i] = need_frame(m, sup.ft_sensor);
    swing_sole_frame_[i] = p == Phase::DS ? -1 : need_frame(m, sw.sole);
  }
  reset(InitialState{});
}

void ReducedPlant::link_acc(double t, const VecN& q, const VecN& v, const Vec6& th,
                            const Vec6& /*thd: the link equation has no motor velocity*/, VecN& qdd) {
  const FlexibleJointModel& fm = model();
  PlanarData& d = data();
  // Springs act on S q + offset - theta (offset: frozen leg offsets in DS, zero in SS).
  flexible_link_accelerations(fm, d, q, v, spring_theta(fm, q, th, ds_offset_, drives_), qdd);
  // Pushes: J^T F on the kinematics of q and the factor of M that the call above left in d.
  bool any = false;
  VecN gen = VecN::Zero(fm.nq());
  const PlanarFrame& ub = fm.rigid.frames[ub_frame_[static_cast<int>(st_.phase)]];
  for_each_push(t, [&](const Vec2& F, const Vec2& point) {
    any = true;
    const Vec2 r = d.origin[ub.body] + rotate(d.phi[ub.body], ub.pos + point);
    for (int j = 0; j < fm.nq(); ++j)
      if (fm.rigid.is_ancestor(j, ub.body))
        gen[j] += fm.rigid.bodies[j].sign * perp(r - d.joint_pos[j]).dot(F);
  });
  if (any) qdd += d.mass_factor.solve(gen);
}

void ReducedPlant::refresh_cache() {
  const int n = model().nq();
  link_acc(time(), st_.q.head(n), st_.v.head(n), st_.theta, st_.theta_dot, qdd_);
}

void ReducedPlant::accelerations(const Vec6& V, VecN& qdd, Vec6& thdd) {
  const int n = model().nq();
  const VecN q = st_.q.head(n), v = st_.v.head(n);
  link_acc(time(), q, v, st_.theta, st_.theta_dot, qdd);
  thdd = motor_acc(model(), q, st_.theta, st_.theta_dot, V, ds_offset_, drives_, h_);
}

double ReducedPlant::energy() {
  const int n = model().nq();
  const VecN q = st_.q.head(n);
  return flexible_energy(model(), data(), q, st_.v.head(n), spring_theta(model(), q, st_.theta, ds_offset_, drives_),
                         st_.theta_dot);
}

void ReducedPlant::advance(const Vec6& V) {
  const FlexibleJointModel& fm = model();
  const int n = fm.nq();
  VecN q = st_.q.head(n), v = st_.v.head(n);
  Vec6 th = st_.theta, thd = st_.theta_dot;
  const double h = h_;
  const double t_begin = time();
  for (int s = 0; s < substeps_; ++s) {
    const double t = t_begin + s * h;
    if (integrator_ == Integrator::RK4) {
      // Classical RK4; k1's link part is the cached acceleration of the current state.
      const VecN a1 = qdd_;
      const Vec6 b1 = motor_acc(fm, q, th, thd, V, ds_offset_, drives_, h_);
      VecN q2 = q + 0.5 * h * v, v2 = v + 0.5 * h * a1, a2;
      Vec6 th2 = th + 0.5 * h * thd, thd2 = thd + 0.5 * h * b1;
      link_acc(t + 0.5 * h, q2, v2, th2, thd2, a2);
      const Vec6 b2 = motor_acc(fm, q2, th2, thd2, V, ds_offset_, drives_, h_);
      VecN q3 = q + 0.5 * h * v2, v3 = v + 0.5 * h * a2, a3;
      Vec6 th3 = th + 0.5 * h * thd2, thd3 = thd + 0.5 * h * b2;
      link_acc(t + 0.5 * h, q3, v3, th3, thd3, a3);
      const Vec6 b3 = motor_acc(fm, q3, th3, thd3, V, ds_offset_, drives_, h_);
      VecN q4 = q + h * v3, v4 = v + h * a3, a4;
      Vec6 th4 = th + h * thd3, thd4 = thd + h * b3;
      link_acc(t + h, q4, v4, th4, thd4, a4);
      const Vec6 b4 = motor_acc(fm, q4, th4, thd4, V, ds_offset_, drives_, h_);
      q += (h / 6.0) * (v + 2.0 * v2 + 2.0 * v3 + v4);
      v += (h / 6.0) * (a1 + 2.0 * a2 + 2.0 * a3 + a4);
      th += (h / 6.0) * (thd + 2.0 * thd2 + 2.0 * thd3 + thd4);
      thd += (h / 6.0) * (b1 + 2.0 * b2 + 2.0 * b3 + b4);
    } else if (integrator_ == Integrator::Verlet) {
      // Velocity Verlet (kick-drift-kick); the accelerations at the new positions take the
      // velocities predicted by a full kick with the old ones (O(h^2) off, so the scheme
      // stays second order with one evaluation per step).
      const Vec6 b0 = motor_acc(fm, q, th, thd, V, ds_offset_, drives_, h_);
      const VecN vh = v + 0.5 * h * qdd_;
      const Vec6 thdh = thd + 0.5 * h * b0;
      q += h * vh;
      th += h * thdh;
      const VecN vp = vh + 0.5 * h * qdd_;
      const Vec6 thdp = thdh + 0.5 * h * b0;
      link_acc(t + h, q, vp, th, thdp, qdd_);
      v = vh + 0.5 * h * qdd_;
      thd = thdh + 0.5 * h * motor_acc(fm, q, th, thdp, V, ds_offset_, drives_, h_);
      continue;
    } else {
      // Semi-implicit (symplectic) Euler: velocities first, positions with the new velocities.
      const Vec6 b = motor_acc(fm, q, th, thd, V, ds_offset_, drives_, h_);
      v += h * qdd_;
      thd += h * b;
      q += h * v;
      th += h * thd;
    }
    link_acc(t + h, q, v, th, thd, qdd_);   // for the next substep and the FT synthesis
  }
  st_.q.head(n) = q;
  st_.v.head(n) = v;
  st_.theta = th;
  st_.theta_dot = thd;
}

void ReducedPlant::reset(const InitialState& s) {
  begin_reset(s);
  const FlexibleJointModel& fm = model();
  const int n = fm.nq();
  // Model coordinates: the least-squares solution of S q = q_drive (DS: left/right mean;
  // SS: the permutation).  S^+ = (St_pinv)^T.
  st_.q.setZero();
  st_.v.setZero();
  ds_offset_.setZero();
  st_.q.head(n) = fm.St_pinv.transpose() * s.q;
  st_.v.head(n) = fm.St_pinv.transpose() * s.qdot;
  if (s.motors_at_equilibrium) {
    st_.theta = static_motor_positions(fm, data(), st_.q.head(n));
    st_.theta_dot.setZero();
  } else {
    st_.theta = s.theta;
    st_.theta_dot = s.theta_dot;
  }
  refresh_cache();
  finish_tick(true);
}

void ReducedPlant::set_phase(Phase p) {
  const Phase old = st_.phase;
  if (p == old) return;
  if (old != Phase::DS && p != Phase::DS)
    throw OptionsError(std::string("set_phase: ") + phase_name(old) + " -> " + phase_name(p) +
                       " directly is not supported (each SS model assumes its own foot flat on "
                       "the ground); switch through DS");
  const FlexibleJointModel& from = model_of(old);
  const FlexibleJointModel& to = model_of(p);
  const Vec6 qd = from.S * st_.q.head(from.nq()) + ds_offset_;
  const Vec6 vd = from.S * st_.v.head(from.nq());
  VecState q = VecState::Zero(), v = VecState::Zero();
  if (p == Phase::DS) {
    // The support leg's joints (ankle, knee, hip) become the lumped DS joints; the swing
    // leg keeps its angles as frozen offsets (feet apart) and takes the support leg's
    // velocities: touchdown stops the foot (an inelastic impact).
    const bool left = old == Phase::LSS;
    const int idx[3] = {left ? kLA : kRA, left ? kLK : kRK, left ? kLH : kRH};
    for (int j = 0; j < 3; ++j) {
      q[j] = qd[idx[j]];
      v[j] = vd[idx[j]];
    }
    ds_offset_ = qd - to.S * q.head(to.nq());
  } else {
    // DS -> SS: S_m q0 + offsets is the drive-order vector; the SS model order is S^T of it.
    q.head(to.nq()) = to.S.transpose() * qd;
    v.head(to.nq()) = to.S.transpose() * vd;
    ds_offset_.setZero();
  }
  st_.phase = p;
  st_.q = q;
  st_.v = v;
  refresh_cache();
  finish_tick(false);
}

void ReducedPlant::save_own(OwnStateWriter& w) const {
  w.put(ds_offset_);
  for (int i = 0; i < kMaxStateDof; ++i) w.put(i < qdd_.size() ? qdd_[i] : 0.0);
}

void ReducedPlant::restore_own(OwnStateReader& r) {
  r.get(ds_offset_);
  VecState qdd;
  r.get(qdd);
  qdd_ = qdd.head(model().nq());
}

void ReducedPlant::on_restore() {
  const int n = model().nq();
  forward_kinematics(model().rigid, data(), st_.q.head(n));   // synthesise reads the positions
}

void ReducedPlant::perturb_velocity(const Vec6& dqdot, const Vec3& dbase) {
  if (!dqdot.allFinite() || !dbase.allFinite())
    throw OptionsError("perturb_velocity: values must be finite");
  if (dbase.squaredNorm() != 0.0)
    throw OptionsError("perturb_velocity: the reduced plant has a fixed base; dbase must be zero");
  const FlexibleJointModel& fm = model();
  st_.v.head(fm.nq()) += fm.St_pinv.transpose() * dqdot;
  refresh_cache();
  finish_tick(false);
}

void ReducedPlant::synthesise(SensorFrame& f, PlantTruth& tr) {
  const FlexibleJointModel& fm = model();
  const PlanarModel& m = fm.rigid;
  PlanarData& d = data();
  const int n = fm.nq();
  const int pi = static_cast<int>(st_.phase);
  const VecN q = st_.q.head(n), v = st_.v.head(n);
  const double g = m.gravity;

  // The positions in d are those of st_.q: every path that changes the state ends in
  // link_acc (or forward_kinematics on restore) at the final q; only the velocities (the
  // integrator evaluated qdd_ at a predicted v) are recomputed.
  const Vec2 a_com = com_acceleration_after_kinematics(m, d, v, qdd_);
  Vec2 mc = m.base_mass * m.base_com_world, mv = Vec2::Zero();
  for (int i = 0; i < n; ++i) {
    mc += m.bodies[i].mass * d.com[i];
    mv += m.bodies[i].mass * d.com_vel[i];
  }
  Vec2 f_push = Vec2::Zero();
  for_each_push(time(), [&](const Vec2& F, const Vec2&) { f_push += F; });

  // Ground reaction on the support foot (feet), world: momentum rate minus gravity and push.
  const double M = m.total_mass;
  const Vec2 F(M * a_com[0] - f_push[0], M * (a_com[1] + g) - f_push[1]);
  // Support-ankle equation: joint 0 torque on the foot (actuators minus link friction).
  const Vec6 u = fm.P.cwiseProduct(spring_theta(fm, q, st_.theta, ds_offset_, drives_) - drive_side(fm, q));
  const double tau_ankle = fm.S.col(0).dot(u) - fm.N[0] * v[0];
  const Vec2 A = d.joint_pos[0];
  const double tau_A = -tau_ankle - m.base_mass * g * (m.base_com_world[0] - A[0]);

  const Vec2 S = m.base_origin_world + m.frames[ft_frame_[pi]].pos;     // FT sensor, world
  const Vec2 sole = m.base_origin_world + m.frames[sole_frame_[pi]].pos;
  const Wrench w = wrench_at(F, tau_A, A, S, 0.0);   // support foot flat: foot = world frame
  const double cop = cop_on_ground(F, tau_A, A, 0.0);

  tr = PlantTruth{};
  tr.time = time();
  tr.tick = st_.tick;
  tr.phase = st_.phase;
  tr.com = mc / M;
  tr.com_vel = mv / M;
  const PlanarFrame& ub = m.frames[ub_frame_[pi]];
  tr.upper_body_pitch = d.phi[ub.body];
  tr.upper_body_pos = d.origin[ub.body] + rotate(d.phi[ub.body], ub.pos);
  tr.cop_x = cop;
  const ContactOptions& c = opt_.contact;
  tr.cop_in_support = std::isfinite(cop) && cop >= sole[0] + c.heel_x && cop <= sole[0] + c.toe_x;

  FootTruth sup;
  sup.contact = true;
  sup.points = 2;
  sup.heel = sup.toe = true;
  sup.sole = sole;
  sup.pitch = 0.0;
  Wrench w_sup = w, w_sw = Wrench::Zero();
  FootTruth sw;
  if (st_.phase == Phase::DS) {
    sup.force = 0.5 * F;
    sup.cop_x = cop;
    sw = sup;
    w_sup *= 0.5;
    w_sw = w_sup;
  } else {
    sup.force = F;
    sup.cop_x = cop;
    const PlanarFrame& ss = m.frames[swing_sole_frame_[pi]];
    sw.sole = d.origin[ss.body] + rotate(d.phi[ss.body], ss.pos);
    sw.pitch = d.phi[ss.body];
  }
  const bool right_support = st_.phase == Phase::RSS;
  tr.left = right_support ? sw : sup;
  tr.right = right_support ? sup : sw;

  f.q = drive_side(fm, q) + ds_offset_;
  f.qdot = drive_side(fm, v);
  f.theta = st_.theta;
  f.theta_dot = st_.theta_dot;
  f.tau = drives_.backlash_half > 0.0 ? u : Vec6(fm.P.cwiseProduct(st_.theta - f.q));   // through the backlash
  f.ft_left = right_support ? w_sw : w_sup;
  f.ft_right = right_support ? w_sup : w_sw;
}

}  // namespace coman::sim
