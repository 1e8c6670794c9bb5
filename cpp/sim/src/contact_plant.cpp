// Contact plant: floating-base SEA robot on compliant heel/toe contacts (docs/sim.md).
#include "coman/sim/contact_plant.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "coman/sim/ft.hpp"

namespace coman::sim {

namespace {

inline double clamp(double x, double lo, double hi) { return std::min(std::max(x, lo), hi); }

}  // namespace

ContactPlant::ContactPlant(std::shared_ptr<const ComanModels> models, const PlantOptions& o)
    : Plant(std::move(models), o, "contact", 2e-4, Integrator::SemiImplicitEuler),
      fbm_(build_floating_base_model(*models_)) {
  if (integrator_ == Integrator::Verlet)
    throw OptionsError("PlantOptions.integrator = velocity-verlet: the contact plant integrates with "
                       "semi-implicit Euler (implicit contact damping) or rk4");
  drive_ = SeaDrive::from(models_->config.sea);
  const ContactOptions& c = opt_.contact;
  for (int f = 0; f < 2; ++f) {
    local_[2 * f] = fbm_.sole[f] + Vec2(c.heel_x, 0.0);
    local_[2 * f + 1] = fbm_.sole[f] + Vec2(c.toe_x, 0.0);
  }
  reset(InitialState{});
}

void ContactPlant::kinematics(const Vec9& q, const Vec9& v) {
  // The step's first pass is at the state the last synthesise passed (the same bits):
  // fbd_'s kinematics are still those (nothing else writes them).
  if (kin_valid_ && std::memcmp(q.data(), kin_q_.data(), sizeof(double) * kFloatDof) == 0 &&
      std::memcmp(v.data(), kin_v_.data(), sizeof(double) * kFloatDof) == 0)
    return;
  fb_kinematics(fbm_, fbd_, q, v);
  kin_q_ = q;
  kin_v_ = v;
  kin_valid_ = true;
}

void ContactPlant::contacts(bool commit, Vec9* gen, Mat9* B, bool record, double b_scale) {
  const ContactOptions& c = opt_.contact;
  // The damping of a foot's loaded points goes into B in one pass after its toe.
  Vec2 dr[2];
  double dz[2], dx[2];
  int nd = 0;
  for (int i = 0; i < kPoints; ++i) {
    const int body = fbm_.foot[i / 2];
    const Vec2 r = fb_point(fbd_, body, local_[i]);
    const Vec2 rv = fb_point_velocity(fbd_, body, r);
    const double depth = -r[1];
    Vec2 F = Vec2::Zero();
    bool sliding = false;
    if (c.ground && depth > 0.0) {
      const double fn = std::max(0.0, c.stiffness * depth * (1.0 - c.damping * rv[1]));
      if (commit && !anchored_[i]) {
        anchored_[i] = true;
        anchor_[i] = r[0];
      }
      const double u = anchored_[i] ? r[0] - anchor_[i] : 0.0;
      const double cap = c.friction * fn;
      const double trial = -c.tangential_stiffness * u - c.tangential_damping * rv[0];
      F = Vec2(clamp(trial, -cap, cap), fn);
      sliding = std::abs(trial) > cap;
      if (B) {   // only the triangle fb_factor reads (fb_add_points_damping)
        const double cn = fn > 0.0 ? b_scale * c.stiffness * depth * c.damping : 0.0;   // -dF_n/dzdot
        const double ct = sliding ? 0.0 : b_scale * c.tangential_damping;                // -dF_t/dxdot
        if (cn > 0.0 || ct > 0.0) dr[nd] = r, dz[nd] = cn, dx[nd] = ct, ++nd;
      }
      if (commit && c.tangential_stiffness * std::abs(u) > cap)   // slip: drag the anchor
        anchor_[i] = r[0] - std::copysign(cap / c.tangential_stiffness, u);
      if (gen) fb_add_point_force(fbm_, fbd_, body, r, F, *gen);
    } else if (commit) {
      anchored_[i] = false;
    }
    if (i % 2 == 1 && nd > 0) {
      fb_add_points_damping(fbm_, fbd_, body, nd, dr, dz, dx, *B);
      nd = 0;
    }
    if (record) {
      ContactPoint& p = cp_[i];
      p.pos = r;
      p.vel = rv;
      p.force = F;
      p.depth = depth;
      p.loaded = F[1] > 0.0;
      p.sliding = sliding;
    }
  }
}

void ContactPlant::dynamics(double t, const Vec9& q, const Vec9& v, const Vec6& th,
                            const Vec6& thd, const Vec6& V, bool commit, double implicit_h,
                            Vec9& vdot, Vec6& thdd) {
  kinematics(q, v);
  // M + h B is formed in the factor's storage, only the entries fb_factor reads (its
  // lower triangle, row = the deeper coordinate) and factored there.
  fb_mass_matrix_for_factor(fbm_, fbd_);
  Mat9& M = fbd_.factor;
  Vec9 gen = -fb_bias(fbm_, fbd_);
  // The series-elastic drives (sea_drive.hpp): the link torque on each joint now, the
  // motor accelerations (with the imperfections' torque-constant drop and motor friction;
  // identities when off).
  Vec6 link_torque;
  sea_drive(drive_, drives_, q.segment<6>(3), v.segment<6>(3), th, thd, V, h_, link_torque, thdd);
  gen.segment<6>(3) += link_torque;
  if (implicit_h > 0.0) {
    // Implicit damping: M + h B, B = -d(force)/d(velocity) of link friction and contacts
    // (accumulated straight into M, scaled by h).
    M.diagonal().segment<6>(3) += implicit_h * drive_.N;
    contacts(commit, &gen, &M, false, implicit_h);
  } else {
    contacts(commit, &gen, nullptr, false);
  }
  for_each_push(t, [&](const Vec2& F, const Vec2& point) {
    fb_add_point_force(fbm_, fbd_, 0, fb_point(fbd_, 0, point), F, gen);
  });
  if (opt_.contact.lock_joints) {
    vdot.setZero();
    vdot.head<3>() = M.topLeftCorner<3, 3>().llt().solve(gen.head<3>());   // LLT reads the lower triangle
    thdd.setZero();
    return;
  }
  fb_factor_in_place(fbm_, fbd_);   // tree-sparse L^T D L (M + h B keeps M's pattern)
  vdot = fb_solve(fbm_, fbd_, gen);
}

void ContactPlant::accelerations(const Vec6& V, Vec9& vdot, Vec6& thdd) {
  // commit = false: the friction anchors are read, not advanced.
  dynamics(time(), st_.q, st_.v, st_.theta, st_.theta_dot, V, false, 0.0, vdot, thdd);
}

void ContactPlant::advance(const Vec6& V) {
  Vec9 q = st_.q, v = st_.v;
  Vec6 th = st_.theta, thd = st_.theta_dot;
  const double h = h_;
  const double t_begin = time();
  Vec9 a1, a2, a3, a4;
  Vec6 b1, b2, b3, b4;
  for (int s = 0; s < substeps_; ++s) {
    const double t = t_begin + s * h;
    if (integrator_ == Integrator::RK4) {
      dynamics(t, q, v, th, thd, V, true, 0.0, a1, b1);
      const Vec9 q2 = q + 0.5 * h * v, v2 = v + 0.5 * h * a1;
      const Vec6 th2 = th + 0.5 * h * thd, thd2 = thd + 0.5 * h * b1;
      dynamics(t + 0.5 * h, q2, v2, th2, thd2, V, false, 0.0, a2, b2);
      const Vec9 q3 = q + 0.5 * h * v2, v3 = v + 0.5 * h * a2;
      const Vec6 th3 = th + 0.5 * h * thd2, thd3 = thd + 0.5 * h * b2;
      dynamics(t + 0.5 * h, q3, v3, th3, thd3, V, false, 0.0, a3, b3);
      const Vec9 q4 = q + h * v3, v4 = v + h * a3;
      const Vec6 th4 = th + h * thd3, thd4 = thd + h * b3;
      dynamics(t + h, q4, v4, th4, thd4, V, false, 0.0, a4, b4);
      q += (h / 6.0) * (v + 2.0 * v2 + 2.0 * v3 + v4);
      v += (h / 6.0) * (a1 + 2.0 * a2 + 2.0 * a3 + a4);
      th += (h / 6.0) * (thd + 2.0 * thd2 + 2.0 * thd3 + thd4);
      thd += (h / 6.0) * (b1 + 2.0 * b2 + 2.0 * b3 + b4);
    } else {
      dynamics(t, q, v, th, thd, V, true, h, a1, b1);
      v += h * a1;
      thd += h * b1;
      q += h * v;
      th += h * thd;
    }
    if (opt_.contact.lock_joints) {   // exact: no drift of the held coordinates
      q.segment<6>(3) = locked_q_.segment<6>(3);
      v.segment<6>(3).setZero();
    }
  }
  st_.q = q;
  st_.v = v;
  st_.theta = th;
  st_.theta_dot = thd;
}

void ContactPlant::save_own(OwnStateWriter& w) const {
  for (int i = 0; i < kPoints; ++i) w.put(anchor_[i]);
  for (int i = 0; i < kPoints; ++i) w.put(anchored_[i]);
  w.put(locked_q_);
}

void ContactPlant::restore_own(OwnStateReader& r) {
  for (int i = 0; i < kPoints; ++i) r.get(anchor_[i]);
  for (int i = 0; i < kPoints; ++i) r.get(anchored_[i]);
  r.get(locked_q_);
}

void ContactPlant::reset(const InitialState& s) {
  begin_reset(s);
  anchor_.fill(0.0);
  anchored_.fill(false);
  const ContactOptions& c = opt_.contact;
  const int foot = s.phase == Phase::RSS ? 1 : 0;
  set_drive_order_motors(s);
  Vec9 q = Vec9::Zero(), v = Vec9::Zero();
  q.segment<6>(3) = s.q;
  v.segment<6>(3) = c.lock_joints ? Vec6::Zero() : s.qdot;
  // Foot flat: its pitch phi_b + (hip + knee + ankle) = 0.
  const int fb = fbm_.foot[foot];
  double sum_q = 0.0, sum_v = 0.0;
  for (int i = 1; i < fbm_.chain_len[fb]; ++i) {
    sum_q += q[fbm_.bodies[fbm_.chain[fb][i]].coord];
    sum_v += v[fbm_.bodies[fbm_.chain[fb][i]].coord];
  }
  q[2] = -sum_q;
  v[2] = -sum_v;
  kinematics(q, v);
  // Static contact: the weight (DS: half per foot) on the placed foot's heel and toe by
  // the lever rule about the CoM (clamped to the sole), each point sunk by F / k, the foot
  // pitched by the difference (a few fixed-point passes: the pitch moves the CoM).  Exact
  // at rest for a CoM inside the sole, so a standing robot starts without a transient.
  const double pitch0 = q[2];
  double z_sole = 0.0;
  if (c.ground) {
    const double w = fbm_.total_mass * fbm_.gravity / (s.phase == Phase::DS ? 2.0 : 1.0);
    for (int it = 0; it < 4; ++it) {
      const Vec2 sole0 = fb_point(fbd_, fb, fbm_.sole[foot]);
      const double cxw = fb_com(fbm_, fbd_)[0] - sole0[0];
      const double lam = clamp((cxw - c.heel_x) / (c.toe_x - c.heel_x), 0.0, 1.0);
      const double d_heel = (1.0 - lam) * w / c.stiffness, d_toe = lam * w / c.stiffness;
      const double beta = (d_toe - d_heel) / (c.toe_x - c.heel_x);
      z_sole = -d_heel + beta * c.heel_x;
      q[2] = pitch0 + beta;
      kinematics(q, v);
    }
  }
  const Vec2 sole = fb_point(fbd_, fb, fbm_.sole[foot]);
  q[0] = -sole[0];
  q[1] = -sole[1] + z_sole;
  // Base velocity that keeps the placed foot at rest, plus the requested perturbation.
  v[0] = -fbd_.origin_vel[fb][0];
  v[1] = -fbd_.origin_vel[fb][1];
  v.head<3>() += s.base_velocity;
  st_.q = q;
  st_.v = v;
  locked_q_ = q;
  finish_tick(true);
}

void ContactPlant::set_state(const Vec9& q, const Vec9& v, const Vec6& theta,
                             const Vec6& theta_dot) {
  if (!q.allFinite() || !v.allFinite() || !theta.allFinite() || !theta_dot.allFinite())
    throw OptionsError("set_state: state must be finite");
  st_.q = q;
  st_.v = v;
  st_.theta = theta;
  st_.theta_dot = theta_dot;
  locked_q_ = q;
  anchored_.fill(false);
  st_.fallen = false;
  st_.fall_reason = FallReason::None;
  st_.fall_time = std::numeric_limits<double>::quiet_NaN();
  finish_tick(false);
}

void ContactPlant::perturb_velocity(const Vec6& dqdot, const Vec3& dbase) {
  if (!dqdot.allFinite() || !dbase.allFinite())
    throw OptionsError("perturb_velocity: values must be finite");
  if (!opt_.contact.lock_joints) st_.v.segment<6>(3) += dqdot;
  st_.v.head<3>() += dbase;
  finish_tick(false);
}

double ContactPlant::energy() {
  kinematics(st_.q, st_.v);
  const Vec6 defl = backlash_theta(drives_, st_.theta, st_.q.segment<6>(3)) - st_.q.segment<6>(3);
  double e = fb_kinetic_energy(fbm_, fbd_) + fb_potential_energy(fbm_, fbd_) +
             0.5 * st_.theta_dot.dot(drive_.J.cwiseProduct(st_.theta_dot)) +
             0.5 * defl.dot(drive_.P.cwiseProduct(defl));
  const ContactOptions& c = opt_.contact;
  if (c.ground)
    for (int i = 0; i < kPoints; ++i) {
      const Vec2 r = fb_point(fbd_, fbm_.foot[i / 2], local_[i]);
      if (-r[1] > 0.0) {
        e += 0.5 * c.stiffness * r[1] * r[1];
        if (anchored_[i]) {
          const double u = r[0] - anchor_[i];
          e += 0.5 * c.tangential_stiffness * u * u;
        }
      }
    }
  return e;
}

void ContactPlant::synthesise(SensorFrame& f, PlantTruth& tr) {
  kinematics(st_.q, st_.v);
  contacts(false, nullptr, nullptr, true);
  tr = PlantTruth{};
  tr.time = time();
  tr.tick = st_.tick;
  tr.com = fb_com(fbm_, fbd_);
  tr.com_vel = fb_com_velocity(fbm_, fbd_);
  tr.upper_body_pos = fbd_.origin[0];
  tr.upper_body_pitch = fbd_.phi[0];

  double num = 0.0, den = 0.0, lo = 1e300, hi = -1e300;
  f.q = st_.q.segment<6>(3);
  f.qdot = st_.v.segment<6>(3);
  f.theta = st_.theta;
  f.theta_dot = st_.theta_dot;
  f.tau = sea_joint_torque_sensor(drive_, drives_, f.q, st_.theta);
  for (int side = 0; side < 2; ++side) {
    FootTruth& ft = side == 0 ? tr.left : tr.right;
    const int body = fbm_.foot[side];
    const Vec2 S = fb_point(fbd_, body, fbm_.ft_sensor[side]);
    Vec2 F = Vec2::Zero();
    double tau_S = 0.0, fnum = 0.0;
    for (int k = 0; k < 2; ++k) {
      const ContactPoint& p = cp_[2 * side + k];
      if (!p.loaded) continue;
      F += p.force;
      tau_S += moment_at(p.force, 0.0, p.pos, S);
      // Moment-free point on z = 0: x F_z - z F_x.
      fnum += p.pos[0] * p.force[1] - p.pos[1] * p.force[0];
      lo = std::min(lo, p.pos[0]);
      hi = std::max(hi, p.pos[0]);
      ++ft.points;
    }
    ft.heel = cp_[2 * side].loaded;
    ft.toe = cp_[2 * side + 1].loaded;
    ft.contact = ft.points > 0;
    ft.force = F;
    ft.sole = fb_point(fbd_, body, fbm_.sole[side]);
    ft.pitch = fbd_.phi[body];
    if (F[1] > 0.0) ft.cop_x = fnum / F[1];
    num += fnum;
    den += F[1];
    (side == 0 ? f.ft_left : f.ft_right) = wrench_at(F, tau_S, S, S, fbd_.phi[body]);
  }
  contact_phase_and_cop(tr, num, den, lo, hi, st_.phase);
}

}  // namespace coman::sim
