// Planar floating-base dynamics of the whole robot (see floating_base.hpp).
#include "coman/sim/floating_base.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <stdexcept>

#include "coman/core/errors.hpp"
#include "coman/core/sensor_frame.hpp"
#include "coman/sim/sincos.hpp"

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

// The tree build_floating_base_model makes, at compile time (it checks its own against
// these), so that the per-step routines below run with constant indices in fully unrolled
// loops: the same operations in the same order as the loops over the model's tables, so
// the same results to the bit, without the index loads and loop control.
// Bodies: 0 upper body, 1-3 left thigh, shank, foot, 4-6 right; coordinates in drive order.
constexpr int kParent[kFloatBodies] = {-1, 0, 1, 2, 0, 4, 5};
constexpr int kCoord[kFloatBodies] = {2, 3 + kLH, 3 + kLK, 3 + kLA, 3 + kRH, 3 + kRK, 3 + kRA};
constexpr int kChainLen[kFloatBodies] = {1, 2, 3, 4, 2, 3, 4};
constexpr int kChain[kFloatBodies][4] = {{0}, {0, 1}, {0, 1, 2}, {0, 1, 2, 3}, {0, 4}, {0, 4, 5}, {0, 4, 5, 6}};
// Coordinate tree: x <- z <- pitch <- hip <- knee <- ankle on each side.
constexpr int kLeafFirst[kFloatDof] = {3 + kLA, 3 + kRA, 3 + kLK, 3 + kRK, 3 + kLH, 3 + kRH, 2, 1, 0};
constexpr int kNumAbove[kFloatDof] = {0, 1, 2, 5, 4, 3, 3, 4, 5};
constexpr int kAbove[kFloatDof][5] = {{},
                                      {0},
                                      {1, 0},
                                      {3 + kLK, 3 + kLH, 2, 1, 0},
                                      {3 + kLH, 2, 1, 0},
                                      {2, 1, 0},
                                      {2, 1, 0},
                                      {3 + kRH, 2, 1, 0},
                                      {3 + kRK, 3 + kRH, 2, 1, 0}};

void check_compiled_tree(const FloatingBaseModel& m) {
  bool same = true;
  for (int b = 0; b < kFloatBodies; ++b) {
    same = same && m.bodies[b].parent == kParent[b] && m.bodies[b].coord == kCoord[b] &&
           m.chain_len[b] == kChainLen[b];
    for (int i = 0; i < m.chain_len[b] && same; ++i) same = m.chain[b][i] == kChain[b][i];
  }
  for (int i = 0; i < kFloatDof; ++i) {
    same = same && m.leaf_first[i] == kLeafFirst[i] && m.num_above[i] == kNumAbove[i];
    for (int a = 0; a < m.num_above[i] && same; ++a) same = m.above[i][a] == kAbove[i][a];
  }
  if (!same) throw std::logic_error("build_floating_base_model: the tree differs from floating_base.cpp's compiled one");
}

// Eliminates coordinate K from its ancestors (Featherstone's LTDL step, RBDA sec. 6.5).
template <int K>
inline void eliminate(Mat9& H, bool& ok) {
  constexpr int n = kNumAbove[K];
  const double hkk = H(K, K);
  if (!(hkk > 0.0) || !std::isfinite(hkk)) ok = false;
  const double inv = 1.0 / hkk;
#pragma GCC unroll 8
  for (int a = 0; a < n; ++a) {
    const int i = kAbove[K][a];
    const double f = H(K, i) * inv;
#pragma GCC unroll 8
    for (int b = a; b < n; ++b) H(i, kAbove[K][b]) -= f * H(K, kAbove[K][b]);   // i and the coordinates above it
    H(K, i) = f;   // L_Ki
  }
}

// L^T y = b step of coordinate K, and L x = z step (fb_solve).
template <int K>
inline void solve_up(const Mat9& H, Vec9& x) {
#pragma GCC unroll 8
  for (int a = 0; a < kNumAbove[K]; ++a) x[kAbove[K][a]] -= H(K, kAbove[K][a]) * x[K];
}
template <int K>
inline void solve_down(const Mat9& H, Vec9& x) {
#pragma GCC unroll 8
  for (int a = 0; a < kNumAbove[K]; ++a) x[K] -= H(K, kAbove[K][a]) * x[kAbove[K][a]];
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
  check_compiled_tree(m);
  return m;
}

bool fb_factor(const FloatingBaseModel& m, const Mat9& A, FloatingBaseData& d) {
  d.factor = A;
  return fb_factor_in_place(m, d);
}

bool fb_factor_in_place(const FloatingBaseModel&, FloatingBaseData& d) {
  Mat9& H = d.factor;
  bool ok = true;
  // kLeafFirst's order: each coordinate after its descendants.
  eliminate<3 + kLA>(H, ok);
  eliminate<3 + kRA>(H, ok);
  eliminate<3 + kLK>(H, ok);
  eliminate<3 + kRK>(H, ok);
  eliminate<3 + kLH>(H, ok);
  eliminate<3 + kRH>(H, ok);
  eliminate<2>(H, ok);
  eliminate<1>(H, ok);
  eliminate<0>(H, ok);
  return ok;
}

Vec9 fb_solve(const FloatingBaseModel&, const FloatingBaseData& d, const Vec9& b) {
  const Mat9& H = d.factor;
  Vec9 x = b;
  // L^T y = b, leaf first: y_k is final once its descendants are subtracted.
  solve_up<3 + kLA>(H, x);
  solve_up<3 + kRA>(H, x);
  solve_up<3 + kLK>(H, x);
  solve_up<3 + kRK>(H, x);
  solve_up<3 + kLH>(H, x);
  solve_up<3 + kRH>(H, x);
  solve_up<2>(H, x);
  solve_up<1>(H, x);
  for (int k = 0; k < kFloatDof; ++k) x[k] /= H(k, k);   // D
  // L x = z, root first.
  solve_down<1>(H, x);
  solve_down<2>(H, x);
  solve_down<3 + kRH>(H, x);
  solve_down<3 + kLH>(H, x);
  solve_down<3 + kRK>(H, x);
  solve_down<3 + kLK>(H, x);
  solve_down<3 + kRA>(H, x);
  solve_down<3 + kLA>(H, x);
  return x;
}

namespace {

// Body b's trig, CoM and CoM velocity once its origin, pitch and rates are set.
inline void body_rest(const FloatingBody& fb, FloatingBaseData& d, int b) {
  double c, s;   // one cos/sin per body (parents come first), inline (sincos.hpp)
  fast_sincos(d.phi[b], s, c);
  d.cos_phi[b] = c;
  d.sin_phi[b] = s;
  d.com[b] = d.origin[b] + fb_rotate(d, b, fb.com);
  d.com_vel[b] = d.origin_vel[b] + d.omega[b] * perp(d.com[b] - d.origin[b]);
}

}  // namespace

void fb_kinematics(const FloatingBaseModel& m, FloatingBaseData& d, const Vec9& q, const Vec9& v) {
  d.origin[0] = Vec2(q[0], q[1]);
  d.origin_vel[0] = Vec2(v[0], v[1]);
  d.phi[0] = q[2];
  d.omega[0] = v[2];
  body_rest(m.bodies[0], d, 0);
#pragma GCC unroll 8
  for (int b = 1; b < kFloatBodies; ++b) {
    const FloatingBody& fb = m.bodies[b];
    const int p = kParent[b];
    d.origin[b] = d.origin[p] + fb_rotate(d, p, fb.joint_in_parent);
    d.origin_vel[b] = d.origin_vel[p] + d.omega[p] * perp(d.origin[b] - d.origin[p]);
    d.phi[b] = d.phi[p] + q[kCoord[b]];
    d.omega[b] = d.omega[p] + v[kCoord[b]];
    body_rest(fb, d, b);
  }
}

namespace {

// M = sum over the subtrees (floating_base.hpp's closed forms), into M: Full, every entry
// (both triangles, zeros included); otherwise only the entries fb_factor reads, M(ck, cj)
// with cj the coordinate of k or of a body above k.  The same values either way.
template <bool Full>
inline void mass_matrix(const FloatingBaseModel& m, FloatingBaseData& d, Mat9& M) {
  const Vec2 p0 = d.origin[0];
#pragma GCC unroll 8
  for (int b = 0; b < kFloatBodies; ++b) {
    const FloatingBody& fb = m.bodies[b];
    const Vec2 r = d.com[b] - p0;
    d.sub_mass[b] = fb.mass;
    d.sub_mr[b] = fb.mass * r;
    d.sub_rot[b] = fb.inertia + fb.mass * r.squaredNorm();
  }
#pragma GCC unroll 8
  for (int b = kFloatBodies - 1; b > 0; --b) {
    const int p = kParent[b];
    d.sub_mass[p] += d.sub_mass[b];
    d.sub_mr[p] += d.sub_mr[b];
    d.sub_rot[p] += d.sub_rot[b];
  }
  if (Full) M.setZero();
  M(0, 0) = M(1, 1) = d.sub_mass[0];
  if (!Full) M(1, 0) = 0.0;
#pragma GCC unroll 8
  for (int k = 0; k < kFloatBodies; ++k) {
    const int ck = kCoord[k];
    const Vec2 rk = d.origin[k] - p0;
    const Vec2 h = d.sub_mr[k] - d.sub_mass[k] * rk;
    const double K = d.sub_rot[k] - 2.0 * rk.dot(d.sub_mr[k]) + d.sub_mass[k] * rk.squaredNorm();
    M(ck, 0) = h[1];
    M(ck, 1) = -h[0];
    if (Full) M(0, ck) = h[1], M(1, ck) = -h[0];
#pragma GCC unroll 4
    for (int i = 0; i < kChainLen[k]; ++i) {
      const int jb = kChain[k][i];
      const int cj = kCoord[jb];
      const double val = K + h.dot(rk - (d.origin[jb] - p0));
      M(ck, cj) = val;
      if (Full) M(cj, ck) = val;
    }
  }
}

}  // namespace

const Mat9& fb_mass_matrix(const FloatingBaseModel& m, FloatingBaseData& d) {
  mass_matrix<true>(m, d, d.M);
  return d.M;
}

void fb_mass_matrix_for_factor(const FloatingBaseModel& m, FloatingBaseData& d) {
  mass_matrix<false>(m, d, d.factor);
}

const Vec9& fb_bias(const FloatingBaseModel& m, FloatingBaseData& d) {
  const Vec2 p0 = d.origin[0];
  d.acc[0] = Vec2(0.0, m.gravity);   // gravity as an upward base acceleration
#pragma GCC unroll 8
  for (int b = 0; b < kFloatBodies; ++b) {
    const FloatingBody& fb = m.bodies[b];
    if (b > 0) {
      const int p = kParent[b > 0 ? b : 1];
      d.acc[b] = d.acc[p] - d.omega[p] * d.omega[p] * (d.origin[b] - d.origin[p]);
    }
    const Vec2 rc = d.com[b] - d.origin[b];
    const Vec2 f = fb.mass * (d.acc[b] - d.omega[b] * d.omega[b] * rc);
    d.sub_f[b] = f;
    d.sub_n[b] = perp(d.com[b] - p0).dot(f);
  }
#pragma GCC unroll 8
  for (int b = kFloatBodies - 1; b > 0; --b) {
    const int p = kParent[b];
    d.sub_f[p] += d.sub_f[b];
    d.sub_n[p] += d.sub_n[b];
  }
  d.bias[0] = d.sub_f[0][0];
  d.bias[1] = d.sub_f[0][1];
#pragma GCC unroll 8
  for (int k = 0; k < kFloatBodies; ++k)
    d.bias[kCoord[k]] = d.sub_n[k] - perp(d.origin[k] - p0).dot(d.sub_f[k]);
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

namespace {

template <int Body>
inline void add_point_force(const FloatingBaseData& d, const Vec2& r, const Vec2& F, Vec9& gen) {
  gen[0] += F[0];
  gen[1] += F[1];
#pragma GCC unroll 4
  for (int i = 0; i < kChainLen[Body]; ++i) {
    const int jb = kChain[Body][i];
    gen[kCoord[jb]] += perp(r - d.origin[jb]).dot(F);
  }
}

// The implicit damping of np points of body Body (world points r[p], coefficients cz[p],
// cx[p]): per point, B += cz jz jz^T + cx jx jx^T with the point's Jacobian rows
// x -> [1 0 | (r - p_j)_z], z -> [0 1 | -(r - p_j)_x] over the columns (the root's x, z,
// then the chain's coordinates root first), only the entries fb_factor reads (B(i, j), i
// the deeper).  Each entry gets the points' terms in point order, each term as the loop
// over the full rows formed it (cz jz_b jz_a, then cx jx_b jx_a), except the terms that
// are exactly zero (a 0 entry of the x or z column), which are not added, and the factors
// 1, which are not multiplied: the same sums for finite values (up to the sign of an
// exactly zero entry of M).
// NP points; All: every coefficient > 0 (the common case, no per-term tests).
template <int Body, int NP, bool All>
inline void points_damping(const FloatingBaseData& d, const Vec2* r, const double* cz, const double* cx, Mat9& B) {
  constexpr int nc = kChainLen[Body];
  constexpr std::array<int, 4> col = [] {
    std::array<int, 4> c{};
    for (int k = 0; k < nc; ++k) c[k] = kCoord[kChain[Body][k]];
    return c;
  }();
  double jx[NP][nc], jz[NP][nc];
  bool z[NP], x[NP];
#pragma GCC unroll 2
  for (int p = 0; p < NP; ++p) {
#pragma GCC unroll 4
    for (int k = 0; k < nc; ++k) {
      const Vec2 rr = r[p] - d.origin[kChain[Body][k]];
      jx[p][k] = rr[1], jz[p][k] = -rr[0];
    }
    z[p] = All || cz[p] > 0.0;
    x[p] = All || cx[p] > 0.0;
  }
#pragma GCC unroll 2
  for (int p = 0; p < NP; ++p) {   // x, z rows: jx = (1, 0), jz = (0, 1) there
    if (x[p]) B(0, 0) += cx[p];
    if (z[p]) B(1, 1) += cz[p];
  }
#pragma GCC unroll 4
  for (int b = 0; b < nc; ++b) {
    double& ex = B(col[b], 0);
    double& ez = B(col[b], 1);
#pragma GCC unroll 2
    for (int p = 0; p < NP; ++p) {
      if (x[p]) ex += cx[p] * jx[p][b];
      if (z[p]) ez += cz[p] * jz[p][b];
    }
#pragma GCC unroll 4
    for (int a = 0; a <= b; ++a) {
      double& e = B(col[b], col[a]);
#pragma GCC unroll 2
      for (int p = 0; p < NP; ++p) {
        if (z[p]) e += cz[p] * jz[p][b] * jz[p][a];
        if (x[p]) e += cx[p] * jx[p][b] * jx[p][a];
      }
    }
  }
}

template <int Body>
inline void add_points_damping(const FloatingBaseData& d, int np, const Vec2* r, const double* cz,
                               const double* cx, Mat9& B) {
  bool all = true;
  for (int p = 0; p < np; ++p) all = all && cz[p] > 0.0 && cx[p] > 0.0;
  if (np == 2)
    all ? points_damping<Body, 2, true>(d, r, cz, cx, B) : points_damping<Body, 2, false>(d, r, cz, cx, B);
  else if (np == 1)
    all ? points_damping<Body, 1, true>(d, r, cz, cx, B) : points_damping<Body, 1, false>(d, r, cz, cx, B);
}

}  // namespace

void fb_add_points_damping(const FloatingBaseModel&, const FloatingBaseData& d, int body, int n,
                           const Vec2* r, const double* cz, const double* cx, Mat9& B) {
  if (n < 0 || n > 2) throw std::out_of_range("fb_add_points_damping: 0, 1 or 2 points");
  switch (body) {
    case 3: return add_points_damping<3>(d, n, r, cz, cx, B);
    case 6: return add_points_damping<6>(d, n, r, cz, cx, B);
    case 0: return add_points_damping<0>(d, n, r, cz, cx, B);
    case 1: return add_points_damping<1>(d, n, r, cz, cx, B);
    case 2: return add_points_damping<2>(d, n, r, cz, cx, B);
    case 4: return add_points_damping<4>(d, n, r, cz, cx, B);
    case 5: return add_points_damping<5>(d, n, r, cz, cx, B);
    default: throw std::out_of_range("fb_add_points_damping: no body " + std::to_string(body));
  }
}

void fb_add_point_force(const FloatingBaseModel&, const FloatingBaseData& d, int body,
                        const Vec2& r, const Vec2& F, Vec9& gen) {
  switch (body) {   // the feet (the contacts) and the upper body (pushes) first
    case 3: return add_point_force<3>(d, r, F, gen);
    case 6: return add_point_force<6>(d, r, F, gen);
    case 0: return add_point_force<0>(d, r, F, gen);
    case 1: return add_point_force<1>(d, r, F, gen);
    case 2: return add_point_force<2>(d, r, F, gen);
    case 4: return add_point_force<4>(d, r, F, gen);
    case 5: return add_point_force<5>(d, r, F, gen);
    default: throw std::out_of_range("fb_add_point_force: no body " + std::to_string(body));
  }
}

}  // namespace coman::sim
