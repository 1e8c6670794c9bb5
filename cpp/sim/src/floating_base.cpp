// Planar floating-base dynamics of the whole robot (see floating_base.hpp).
#include "coman/sim/floating_base.hpp"

#include <algorithm>
#include <cmath>
#include <map>

#include "coman/core/errors.hpp"
#include "coman/core/sensor_frame.hpp"

namespace coman::sim {

namespace {

inline Vec2 perp(const Vec2& r) { return Vec2(r[1], -r[0]); }
inline Vec2 xz(const Eigen::Vector3d& v) { return Vec2(v.x(), v.z()); }

// A link and everything attached to it through fixed joints (URDF child direction), with
// each link's frame offset in the first link's frame.
void rigid_group(const RobotDescription& r, const std::string& link, const Vec2& off,
                 std::map<std::string, Vec2>& out) {
  out[link] = off;
  for (const auto& j : r.joints)
    if (j.type == JointInfo::Type::Fixed && j.parent == link)
      rigid_group(r, j.child, off + xz(j.origin), out);
}

FloatingBody lumped_body(const RobotDescription& r, const std::string& link,
                         std::map<std::string, Vec2>& frames) {
  frames.clear();
  rigid_group(r, link, Vec2::Zero(), frames);
  FloatingBody b;
  b.link = link;
  Vec2 first = Vec2::Zero();
  for (const auto& [name, off] : frames) {
    const LinkInfo* l = r.find_link(name);
    b.mass += l->mass;
    first += l->mass * (off + xz(l->com));
  }
  if (!(b.mass > 0.0)) throw ModelError(r.source + ": link '" + link + "' has no mass");
  b.com = first / b.mass;
  for (const auto& [name, off] : frames) {
    const LinkInfo* l = r.find_link(name);
    if (l->mass <= 0.0) continue;
    b.inertia += l->inertia(1, 1) + l->mass * (off + xz(l->com) - b.com).squaredNorm();
  }
  return b;
}

}  // namespace

bool FloatingBaseModel::in_subtree(int b, int k) const {
  for (int i = 0; i < chain_len[b]; ++i)
    if (chain[b][i] == k) return true;
  return false;
}

FloatingBaseModel build_floating_base_model(const ComanModels& models) {
  const RobotDescription& r = models.robot;
  const RobotConfig& rc = models.config.robot;
  const auto& j = rc.joints;
  FloatingBaseModel m;
  m.gravity = rc.gravity;
  std::map<std::string, Vec2> frames;
  m.bodies[0] = lumped_body(r, rc.upper_body, frames);
  m.bodies[0].parent = -1;
  m.bodies[0].coord = 2;
  std::map<std::string, Vec2> parent_frames = frames;   // upper body's rigid group
  // Legs: hip, knee, ankle from the upper body outwards.
  const int drives[2][3] = {{kLH, kLK, kLA}, {kRH, kRK, kRA}};
  for (int side = 0; side < 2; ++side) {
    const FootNames& fn = side == 0 ? rc.left : rc.right;
    int parent = 0;
    std::map<std::string, Vec2> pf = parent_frames;
    for (int k = 0; k < 3; ++k) {
      const int drive = drives[side][k];
      const JointInfo* ji = r.find_joint(j[drive]);
      if (!ji || ji->type != JointInfo::Type::Revolute)
        throw ModelError(r.source + ": joint '" + j[drive] + "' must be a revolute joint");
      const auto it = pf.find(ji->parent);
      if (it == pf.end())
        throw ModelError(r.source + ": joint '" + ji->name + "' must hang from link '" +
                         m.bodies[parent].link +
                         "' (the contact plant's tree runs upper body -> hip -> knee -> ankle)");
      const int b = 1 + 3 * side + k;
      m.bodies[b] = lumped_body(r, ji->child, frames);
      m.bodies[b].parent = parent;
      m.bodies[b].coord = coord_of_drive(drive);
      m.bodies[b].joint_in_parent = it->second + xz(ji->origin);
      parent = b;
      pf = frames;
    }
    if (m.bodies[parent].link != fn.foot)
      throw ModelError(r.source + ": the ankle joint '" + j[drives[side][2]] + "' moves '" +
                       m.bodies[parent].link + "', not the configured foot '" + fn.foot + "'");
    const auto so = pf.find(fn.sole), ft = pf.find(fn.ft_sensor);
    if (so == pf.end() || ft == pf.end())
      throw ModelError(r.source + ": frames '" + fn.sole + "' and '" + fn.ft_sensor +
                       "' must be fixed to foot '" + fn.foot + "'");
    m.sole[side] = so->second;
    m.ft_sensor[side] = ft->second;
  }
  m.total_mass = 0.0;
  for (int b = 0; b < kFloatBodies; ++b) {
    m.total_mass += m.bodies[b].mass;
    // chain: ancestors root first, then b
    int tmp[4], n = 0;
    for (int i = b; i >= 0; i = m.bodies[i].parent) tmp[n++] = i;
    m.chain_len[b] = n;
    for (int i = 0; i < n; ++i) m.chain[b][i] = tmp[n - 1 - i];
  }
  // Coordinate tree: x <- z <- pitch (the upper body), each joint below its parent body's.
  m.coord_parent[0] = -1;
  m.coord_parent[1] = 0;
  m.coord_parent[2] = 1;
  for (int b = 1; b < kFloatBodies; ++b)
    m.coord_parent[m.bodies[b].coord] = m.bodies[m.bodies[b].parent].coord;
  std::array<int, kFloatDof> depth{};
  for (int i = 0; i < kFloatDof; ++i)
    for (int j = m.coord_parent[i]; j >= 0; j = m.coord_parent[j]) ++depth[i];
  for (int i = 0; i < kFloatDof; ++i) {
    m.num_above[i] = 0;
    for (int j = m.coord_parent[i]; j >= 0; j = m.coord_parent[j]) m.above[i][m.num_above[i]++] = j;
  }
  for (int i = 0; i < kFloatDof; ++i) m.leaf_first[i] = i;
  std::stable_sort(m.leaf_first.begin(), m.leaf_first.end(),
                   [&](int a, int b) { return depth[a] > depth[b]; });
  return m;
}

bool fb_factor(const FloatingBaseModel& m, const Mat9& A, FloatingBaseData& d) {
  Mat9& H = d.factor;
  H = A;
  bool ok = true;
  for (int k : m.leaf_first) {   // eliminate k from its ancestors (its descendants are done)
    const double hkk = H(k, k);
    if (!(hkk > 0.0) || !std::isfinite(hkk)) ok = false;
    const double inv = 1.0 / hkk;
    const auto& up = m.above[k];
    const int n = m.num_above[k];
    for (int a = 0; a < n; ++a) {
      const int i = up[a];
      const double f = H(k, i) * inv;
      for (int b = a; b < n; ++b) H(i, up[b]) -= f * H(k, up[b]);   // i and the coordinates above it
      H(k, i) = f;   // L_ki
    }
  }
  return ok;
}

Vec9 fb_solve(const FloatingBaseModel& m, const FloatingBaseData& d, const Vec9& b) {
  const Mat9& H = d.factor;
  Vec9 x = b;
  for (int k : m.leaf_first)   // L^T y = b: y_k is final once its descendants are subtracted
    for (int a = 0; a < m.num_above[k]; ++a) x[m.above[k][a]] -= H(k, m.above[k][a]) * x[k];
  for (int k = 0; k < kFloatDof; ++k) x[k] /= H(k, k);   // D
  for (int n = kFloatDof - 1; n >= 0; --n) {   // L x = z, root first
    const int k = m.leaf_first[n];
    for (int a = 0; a < m.num_above[k]; ++a) x[k] -= H(k, m.above[k][a]) * x[m.above[k][a]];
  }
  return x;
}

void fb_kinematics(const FloatingBaseModel& m, FloatingBaseData& d, const Vec9& q, const Vec9& v) {
  for (int b = 0; b < kFloatBodies; ++b) {
    const FloatingBody& fb = m.bodies[b];
    if (fb.parent < 0) {
      d.origin[b] = Vec2(q[0], q[1]);
      d.origin_vel[b] = Vec2(v[0], v[1]);
      d.phi[b] = q[2];
      d.omega[b] = v[2];
    } else {
      const int p = fb.parent;
      d.origin[b] = d.origin[p] + fb_rotate(d, p, fb.joint_in_parent);
      d.origin_vel[b] = d.origin_vel[p] + d.omega[p] * perp(d.origin[b] - d.origin[p]);
      d.phi[b] = d.phi[p] + q[fb.coord];
      d.omega[b] = d.omega[p] + v[fb.coord];
    }
    const double phi = d.phi[b];   // one cos/sin per body (parents come first)
    const double c = std::cos(phi), s = std::sin(phi);
    d.cos_phi[b] = c;
    d.sin_phi[b] = s;
    d.com[b] = d.origin[b] + fb_rotate(d, b, fb.com);
    d.com_vel[b] = d.origin_vel[b] + d.omega[b] * perp(d.com[b] - d.origin[b]);
  }
}

const Mat9& fb_mass_matrix(const FloatingBaseModel& m, FloatingBaseData& d) {
  const Vec2 p0 = d.origin[0];
  for (int b = 0; b < kFloatBodies; ++b) {
    const FloatingBody& fb = m.bodies[b];
    const Vec2 r = d.com[b] - p0;
    d.sub_mass[b] = fb.mass;
    d.sub_mr[b] = fb.mass * r;
    d.sub_rot[b] = fb.inertia + fb.mass * r.squaredNorm();
  }
  for (int b = kFloatBodies - 1; b > 0; --b) {
    const int p = m.bodies[b].parent;
    d.sub_mass[p] += d.sub_mass[b];
    d.sub_mr[p] += d.sub_mr[b];
    d.sub_rot[p] += d.sub_rot[b];
  }
  Mat9& M = d.M;
  M.setZero();
  M(0, 0) = M(1, 1) = d.sub_mass[0];
  for (int k = 0; k < kFloatBodies; ++k) {
    const int ck = m.bodies[k].coord;
    const Vec2 rk = d.origin[k] - p0;
    const Vec2 h = d.sub_mr[k] - d.sub_mass[k] * rk;
    const double K = d.sub_rot[k] - 2.0 * rk.dot(d.sub_mr[k]) + d.sub_mass[k] * rk.squaredNorm();
    M(0, ck) = M(ck, 0) = h[1];
    M(1, ck) = M(ck, 1) = -h[0];
    for (int i = 0; i < m.chain_len[k]; ++i) {
      const int jb = m.chain[k][i];
      const int cj = m.bodies[jb].coord;
      const double val = K + h.dot(rk - (d.origin[jb] - p0));
      M(ck, cj) = M(cj, ck) = val;
    }
  }
  return M;
}

const Vec9& fb_bias(const FloatingBaseModel& m, FloatingBaseData& d) {
  const Vec2 p0 = d.origin[0];
  for (int b = 0; b < kFloatBodies; ++b) {
    const FloatingBody& fb = m.bodies[b];
    if (fb.parent < 0) {
      d.acc[b] = Vec2(0.0, m.gravity);   // gravity as an upward base acceleration
    } else {
      const int p = fb.parent;
      d.acc[b] = d.acc[p] - d.omega[p] * d.omega[p] * (d.origin[b] - d.origin[p]);
    }
    const Vec2 rc = d.com[b] - d.origin[b];
    const Vec2 f = fb.mass * (d.acc[b] - d.omega[b] * d.omega[b] * rc);
    d.sub_f[b] = f;
    d.sub_n[b] = perp(d.com[b] - p0).dot(f);
  }
  for (int b = kFloatBodies - 1; b > 0; --b) {
    const int p = m.bodies[b].parent;
    d.sub_f[p] += d.sub_f[b];
    d.sub_n[p] += d.sub_n[b];
  }
  d.bias[0] = d.sub_f[0][0];
  d.bias[1] = d.sub_f[0][1];
  for (int k = 0; k < kFloatBodies; ++k)
    d.bias[m.bodies[k].coord] = d.sub_n[k] - perp(d.origin[k] - p0).dot(d.sub_f[k]);
  return d.bias;
}

double fb_kinetic_energy(const FloatingBaseModel& m, const FloatingBaseData& d) {
  double t = 0.0;
  for (int b = 0; b < kFloatBodies; ++b)
    t += 0.5 * (m.bodies[b].mass * d.com_vel[b].squaredNorm() +
                m.bodies[b].inertia * d.omega[b] * d.omega[b]);
  return t;
}

double fb_potential_energy(const FloatingBaseModel& m, const FloatingBaseData& d) {
  double u = 0.0;
  for (int b = 0; b < kFloatBodies; ++b) u += m.bodies[b].mass * d.com[b][1];
  return m.gravity * u;
}

Vec2 fb_com(const FloatingBaseModel& m, const FloatingBaseData& d) {
  Vec2 s = Vec2::Zero();
  for (int b = 0; b < kFloatBodies; ++b) s += m.bodies[b].mass * d.com[b];
  return s / m.total_mass;
}

Vec2 fb_com_velocity(const FloatingBaseModel& m, const FloatingBaseData& d) {
  Vec2 s = Vec2::Zero();
  for (int b = 0; b < kFloatBodies; ++b) s += m.bodies[b].mass * d.com_vel[b];
  return s / m.total_mass;
}

void fb_add_point_force(const FloatingBaseModel& m, const FloatingBaseData& d, int body,
                        const Vec2& r, const Vec2& F, Vec9& gen) {
  gen[0] += F[0];
  gen[1] += F[1];
  for (int i = 0; i < m.chain_len[body]; ++i) {
    const int jb = m.chain[body][i];
    gen[m.bodies[jb].coord] += perp(r - d.origin[jb]).dot(F);
  }
}

}  // namespace coman::sim
