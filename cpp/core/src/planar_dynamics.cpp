// Planar closed-form rigid-body algorithms (see planar_dynamics.hpp for the formulas).
#include "coman/core/planar_dynamics.hpp"

namespace coman {

namespace {

// E r: velocity of point r for a unit pitch rate about +y, (x, z) -> (z, -x).
inline Vec2 perp(const Vec2& r) { return Vec2(r[1], -r[0]); }

// Subtree mass, first and second moments (about the world origin).
void subtree_sums(const PlanarModel& model, PlanarData& d) {
  for (int i = 0; i < model.nq; ++i) {
    const PlanarBody& b = model.bodies[i];
    d.sub_mass[i] = b.mass;
    d.sub_mc[i] = b.mass * d.com[i];
    d.sub_rot[i] = b.inertia + b.mass * d.com[i].squaredNorm();
  }
  for (int i = model.nq - 1; i >= 0; --i) {
    const int p = model.bodies[i].parent;
    if (p < 0) continue;
    d.sub_mass[p] += d.sub_mass[i];
    d.sub_mc[p] += d.sub_mc[i];
    d.sub_rot[p] += d.sub_rot[i];
  }
}

// h_k = sum_{b in subtree(k)} m_b (c_b - p_k)
inline Vec2 first_moment(const PlanarData& d, int k) {
  return d.sub_mc[k] - d.sub_mass[k] * d.joint_pos[k];
}

inline int deeper(const PlanarModel& model, int k, int j) {
  if (model.is_ancestor(j, k)) return k;
  if (model.is_ancestor(k, j)) return j;
  return -1;
}

}  // namespace

PlanarData::PlanarData(const PlanarModel& model)
    : M(MatN::Zero(model.nq, model.nq)),
      C(MatN::Zero(model.nq, model.nq)),
      dtau_g(MatN::Zero(model.nq, model.nq)),
      tau_g(VecN::Zero(model.nq)),
      c_qdot(VecN::Zero(model.nq)) {}

void forward_kinematics(const PlanarModel& model, PlanarData& d, const VecN& q) {
  // One cos/sin per body, reused by its three rotations (and by its children).
  auto rot = [](double c, double s, const Vec2& r) {
    return Vec2(c * r[0] + s * r[1], -s * r[0] + c * r[1]);
  };
  for (int i = 0; i < model.nq; ++i) {
    const PlanarBody& b = model.bodies[i];
    const bool root = b.parent < 0;
    const double phi_p = root ? 0.0 : d.phi[b.parent];
    const double cp = root ? 1.0 : d.cos_phi[b.parent], sp = root ? 0.0 : d.sin_phi[b.parent];
    const Vec2& o_p = root ? model.base_origin_world : d.origin[b.parent];
    d.joint_pos[i] = o_p + rot(cp, sp, b.joint_in_parent);
    d.phi[i] = phi_p + b.sign * q[i];
    const double c = std::cos(d.phi[i]), s = std::sin(d.phi[i]);
    d.cos_phi[i] = c;
    d.sin_phi[i] = s;
    d.origin[i] = d.joint_pos[i] - rot(c, s, b.joint_in_body);
    d.com[i] = d.origin[i] + rot(c, s, b.com);
  }
}

void forward_velocities(const PlanarModel& model, PlanarData& d, const VecN& q, const VecN& v) {
  forward_kinematics(model, d, q);
  velocities_after_kinematics(model, d, v);
}

void velocities_after_kinematics(const PlanarModel& model, PlanarData& d, const VecN& v) {
  for (int i = 0; i < model.nq; ++i) {
    const PlanarBody& b = model.bodies[i];
    if (b.parent < 0) {
      d.joint_vel[i].setZero();
      d.omega[i] = b.sign * v[i];
    } else {
      const int p = b.parent;
      d.joint_vel[i] = d.joint_vel[p] + d.omega[p] * perp(d.joint_pos[i] - d.joint_pos[p]);
      d.omega[i] = d.omega[p] + b.sign * v[i];
    }
    d.com_vel[i] = d.joint_vel[i] + d.omega[i] * perp(d.com[i] - d.joint_pos[i]);
  }
}

const MatN& mass_matrix(const PlanarModel& model, PlanarData& d, const VecN& q) {
  forward_kinematics(model, d, q);
  subtree_sums(model, d);
  return mass_matrix_after_kinematics(model, d);
}

const MatN& mass_matrix_after_kinematics(const PlanarModel& model, PlanarData& d) {
  d.M.setZero(model.nq, model.nq);
  for (int i = 0; i < model.nq; ++i) {
    const Vec2& pi = d.joint_pos[i];
    const Vec2 hi = first_moment(d, i);
    // rotational inertia of subtree(i) about p_i
    const double Ki = d.sub_rot[i] - 2.0 * pi.dot(d.sub_mc[i]) + d.sub_mass[i] * pi.squaredNorm();
    const double si = model.bodies[i].sign;
    for (int j = 0; j <= i; ++j) {
      if (!model.is_ancestor(j, i)) continue;
      const double mij = si * model.bodies[j].sign * (Ki + hi.dot(pi - d.joint_pos[j]));
      d.M(i, j) = mij;
      d.M(j, i) = mij;
    }
  }
  return d.M;
}

const VecN& gravity_torque(const PlanarModel& model, PlanarData& d, const VecN& q) {
  forward_kinematics(model, d, q);
  subtree_sums(model, d);
  return gravity_after_kinematics(model, d);
}

const VecN& gravity_after_kinematics(const PlanarModel& model, PlanarData& d) {
  d.tau_g.resize(model.nq);
  for (int k = 0; k < model.nq; ++k)
    d.tau_g[k] = model.gravity * model.bodies[k].sign * first_moment(d, k)[0];  // eq. (6) sign
  return d.tau_g;
}

const MatN& gravity_jacobian(const PlanarModel& model, PlanarData& d, const VecN& q) {
  forward_kinematics(model, d, q);
  subtree_sums(model, d);
  d.dtau_g.setZero(model.nq, model.nq);
  for (int k = 0; k < model.nq; ++k) {
    for (int j = 0; j <= k; ++j) {
      const int dd = deeper(model, k, j);
      if (dd < 0) continue;
      const double val =
          model.gravity * model.bodies[k].sign * model.bodies[j].sign * first_moment(d, dd)[1];
      d.dtau_g(k, j) = val;
      d.dtau_g(j, k) = val;
    }
  }
  return d.dtau_g;
}

const MatN& coriolis_matrix(const PlanarModel& model, PlanarData& d, const VecN& q,
                            const VecN& v) {
  forward_velocities(model, d, q, v);
  subtree_sums(model, d);
  for (int i = 0; i < model.nq; ++i) {
    const double m = model.bodies[i].mass;
    d.sub_mv[i] = m * d.com_vel[i];
    d.sub_cv[i] = m * d.com[i].dot(d.com_vel[i]);
  }
  for (int i = model.nq - 1; i >= 0; --i) {
    const int p = model.bodies[i].parent;
    if (p < 0) continue;
    d.sub_mv[p] += d.sub_mv[i];
    d.sub_cv[p] += d.sub_cv[i];
  }
  d.C.setZero(model.nq, model.nq);
  for (int k = 0; k < model.nq; ++k) {
    for (int j = 0; j < model.nq; ++j) {
      const int dd = deeper(model, k, j);
      if (dd < 0) continue;
      const Vec2& pk = d.joint_pos[k];
      const Vec2& pj_dot = d.joint_vel[j];
      // sum_{b in subtree(dd)} m_b (c_b - p_k) . (cdot_b - pdot_j)
      const double s = d.sub_cv[dd] - pk.dot(d.sub_mv[dd]) - pj_dot.dot(d.sub_mc[dd]) +
                       d.sub_mass[dd] * pk.dot(pj_dot);
      d.C(k, j) = model.bodies[k].sign * model.bodies[j].sign * s;
    }
  }
  return d.C;
}

const VecN& coriolis_times_velocity(const PlanarModel& model, PlanarData& d, const VecN& q,
                                    const VecN& v) {
  forward_velocities(model, d, q, v);
  return coriolis_after_velocities(model, d);
}

const VecN& coriolis_after_velocities(const PlanarModel& model, PlanarData& d) {
  // With qddot = 0 every angular acceleration vanishes: a(r) = a(p) - omega^2 (r - p).
  for (int i = 0; i < model.nq; ++i) {
    const PlanarBody& b = model.bodies[i];
    if (b.parent < 0) {
      d.joint_acc[i].setZero();
    } else {
      const int p = b.parent;
      d.joint_acc[i] =
          d.joint_acc[p] - d.omega[p] * d.omega[p] * (d.joint_pos[i] - d.joint_pos[p]);
    }
    d.com_acc[i] = d.joint_acc[i] - d.omega[i] * d.omega[i] * (d.com[i] - d.joint_pos[i]);
    d.sub_f[i] = b.mass * d.com_acc[i];
    d.sub_n[i] = perp(d.com[i]).dot(d.sub_f[i]);
  }
  for (int i = model.nq - 1; i >= 0; --i) {
    const int p = model.bodies[i].parent;
    if (p < 0) continue;
    d.sub_f[p] += d.sub_f[i];
    d.sub_n[p] += d.sub_n[i];
  }
  d.c_qdot.resize(model.nq);
  for (int k = 0; k < model.nq; ++k)
    d.c_qdot[k] = model.bodies[k].sign * (d.sub_n[k] - perp(d.joint_pos[k]).dot(d.sub_f[k]));
  return d.c_qdot;
}

void kinematics_and_subtree_sums(const PlanarModel& model, PlanarData& d, const VecN& q,
                                 const VecN& v) {
  forward_velocities(model, d, q, v);
  subtree_sums(model, d);
}

double potential_energy(const PlanarModel& model, PlanarData& d, const VecN& q) {
  forward_kinematics(model, d, q);
  double u = model.base_mass * model.base_com_world[1];
  for (int i = 0; i < model.nq; ++i) u += model.bodies[i].mass * d.com[i][1];
  return model.gravity * u;
}

double kinetic_energy(const PlanarModel& model, PlanarData& d, const VecN& q, const VecN& v) {
  forward_velocities(model, d, q, v);
  double t = 0.0;
  for (int i = 0; i < model.nq; ++i) {
    const PlanarBody& b = model.bodies[i];
    t += 0.5 * (b.mass * d.com_vel[i].squaredNorm() + b.inertia * d.omega[i] * d.omega[i]);
  }
  return t;
}

Vec2 com_position_after_kinematics(const PlanarModel& model, const PlanarData& d) {
  Vec2 s = model.base_mass * model.base_com_world;
  for (int i = 0; i < model.nq; ++i) s += model.bodies[i].mass * d.com[i];
  return s / model.total_mass;
}

Vec2 com_velocity_after_velocities(const PlanarModel& model, const PlanarData& d) {
  Vec2 s = Vec2::Zero();
  for (int i = 0; i < model.nq; ++i) s += model.bodies[i].mass * d.com_vel[i];
  return s / model.total_mass;
}

Vec2 com_position(const PlanarModel& model, PlanarData& d, const VecN& q) {
  forward_kinematics(model, d, q);
  return com_position_after_kinematics(model, d);
}

Vec2 com_velocity(const PlanarModel& model, PlanarData& d, const VecN& q, const VecN& v) {
  forward_velocities(model, d, q, v);
  return com_velocity_after_velocities(model, d);
}

Vec2 frame_position_after_kinematics(const PlanarModel& model, const PlanarData& d, int frame) {
  const PlanarFrame& f = model.frames[frame];
  if (f.body < 0) return model.base_origin_world + f.pos;
  return d.origin[f.body] + rotate_body(d, f.body, f.pos);
}

FrameJacobian frame_jacobian_after_kinematics(const PlanarModel& model, const PlanarData& d, int frame) {
  FrameJacobian J = FrameJacobian::Zero(3, model.nq);
  const PlanarFrame& f = model.frames[frame];
  if (f.body < 0) return J;
  const Vec2 x = frame_position_after_kinematics(model, d, frame);
  for (int k = f.body; k >= 0; k = model.bodies[k].parent) {   // the path, frame's body first
    const double s = model.bodies[k].sign;
    J.col(k) << s * perp(x - d.joint_pos[k]), s;
  }
  return J;
}

Vec2 frame_position(const PlanarModel& model, PlanarData& d, const VecN& q, int frame) {
  if (model.frames[frame].body >= 0) forward_kinematics(model, d, q);
  return frame_position_after_kinematics(model, d, frame);
}

double frame_pitch(const PlanarModel& model, PlanarData& d, const VecN& q, int frame) {
  const PlanarFrame& f = model.frames[frame];
  if (f.body < 0) return 0.0;
  forward_kinematics(model, d, q);
  return d.phi[f.body];
}

}  // namespace coman
