// The contact plant's per-step rigid-body routines (floating_base.cpp) run on a tree fixed
// at compile time, with unrolled loops.  They must give what the loops over the model's own
// tables gave, to the bit: the reference implementations below are those loops (the code
// before the unrolling, kept here as the specification), compared on random states with
// every entry's bits equal.
#include <gtest/gtest.h>

#include <cstring>
#include <limits>
#include <random>

#include "coman/sim/sincos.hpp"
#include "sim_test_support.hpp"

using namespace coman;
using namespace coman::sim;
using coman::test::stock_models;

namespace {

inline Vec2 perp(const Vec2& r) { return Vec2(r[1], -r[0]); }

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }
template <class M>
int bit_mismatches(const M& a, const M& b) {
  int n = 0;
  for (Eigen::Index i = 0; i < a.size(); ++i) n += same_bits(a.data()[i], b.data()[i]) ? 0 : 1;
  return n;
}
int bit_mismatches(const Vec2& a, const Vec2& b) { return !same_bits(a[0], b[0]) + !same_bits(a[1], b[1]); }

void ref_kinematics(const FloatingBaseModel& m, FloatingBaseData& d, const Vec9& q, const Vec9& v) {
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
    double c, s;   // the plant's sin/cos (tests/cpp/test_sincos.cpp tests it against libm's)
    fast_sincos(d.phi[b], s, c);
    d.cos_phi[b] = c;
    d.sin_phi[b] = s;
    d.com[b] = d.origin[b] + fb_rotate(d, b, fb.com);
    d.com_vel[b] = d.origin_vel[b] + d.omega[b] * perp(d.com[b] - d.origin[b]);
  }
}

Mat9 ref_mass_matrix(const FloatingBaseModel& m, FloatingBaseData& d) {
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
  Mat9 M = Mat9::Zero();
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

Vec9 ref_bias(const FloatingBaseModel& m, FloatingBaseData& d) {
  const Vec2 p0 = d.origin[0];
  for (int b = 0; b < kFloatBodies; ++b) {
    const FloatingBody& fb = m.bodies[b];
    if (fb.parent < 0) {
      d.acc[b] = Vec2(0.0, m.gravity);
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
  Vec9 bias;
  bias[0] = d.sub_f[0][0];
  bias[1] = d.sub_f[0][1];
  for (int k = 0; k < kFloatBodies; ++k) bias[m.bodies[k].coord] = d.sub_n[k] - perp(d.origin[k] - p0).dot(d.sub_f[k]);
  return bias;
}

bool ref_factor(const FloatingBaseModel& m, const Mat9& A, Mat9& H) {
  H = A;
  bool ok = true;
  for (int k : m.leaf_first) {
    const double hkk = H(k, k);
    if (!(hkk > 0.0) || !std::isfinite(hkk)) ok = false;
    const double inv = 1.0 / hkk;
    const auto& up = m.above[k];
    const int n = m.num_above[k];
    for (int a = 0; a < n; ++a) {
      const int i = up[a];
      const double f = H(k, i) * inv;
      for (int b = a; b < n; ++b) H(i, up[b]) -= f * H(k, up[b]);
      H(k, i) = f;
    }
  }
  return ok;
}

Vec9 ref_solve(const FloatingBaseModel& m, const Mat9& H, const Vec9& b) {
  Vec9 x = b;
  for (int k : m.leaf_first)
    for (int a = 0; a < m.num_above[k]; ++a) x[m.above[k][a]] -= H(k, m.above[k][a]) * x[k];
  for (int k = 0; k < kFloatDof; ++k) x[k] /= H(k, k);
  for (int n = kFloatDof - 1; n >= 0; --n) {
    const int k = m.leaf_first[n];
    for (int a = 0; a < m.num_above[k]; ++a) x[k] -= H(k, m.above[k][a]) * x[m.above[k][a]];
  }
  return x;
}

void ref_add_point_force(const FloatingBaseModel& m, const FloatingBaseData& d, int body, const Vec2& r,
                         const Vec2& F, Vec9& gen) {
  gen[0] += F[0];
  gen[1] += F[1];
  for (int i = 0; i < m.chain_len[body]; ++i) {
    const int jb = m.chain[body][i];
    gen[m.bodies[jb].coord] += perp(r - d.origin[jb]).dot(F);
  }
}

// The contact plant's damping of one point (its loops over the model's chain, every term
// added, zeros and all).
void ref_add_point_damping(const FloatingBaseModel& m, const FloatingBaseData& d, int body, const Vec2& r,
                           double cz, double cx, Mat9& B) {
  int cols[6];
  double jx[6], jz[6];
  int n = 0;
  cols[n] = 0, jx[n] = 1.0, jz[n] = 0.0, ++n;
  cols[n] = 1, jx[n] = 0.0, jz[n] = 1.0, ++n;
  for (int k = 0; k < m.chain_len[body]; ++k) {
    const int jb = m.chain[body][k];
    const Vec2 rr = r - d.origin[jb];
    cols[n] = m.bodies[jb].coord, jx[n] = rr[1], jz[n] = -rr[0], ++n;
  }
  const bool z = cz > 0.0, x = cx > 0.0;
  for (int b = 0; b < n; ++b)
    for (int a = 0; a <= b; ++a) {
      double& e = B(cols[b], cols[a]);
      if (z) e += cz * jz[b] * jz[a];
      if (x) e += cx * jx[b] * jx[a];
    }
}

Vec9 random9(std::mt19937_64& rng, double scale) {
  std::uniform_real_distribution<double> u(-scale, scale);
  Vec9 v;
  for (int i = 0; i < 9; ++i) v[i] = u(rng);
  return v;
}

// A random floating-base state: joint angles and rates, the base far from the origin too.
void random_state(std::mt19937_64& rng, Vec9& q, Vec9& v) {
  q = random9(rng, 1.2);
  v = random9(rng, 3.0);
  q[0] *= 50.0;
}

}  // namespace

TEST(FloatingBaseToTheBit, KinematicsMassMatrixBiasFactorSolveAndPointForces) {
  auto models = stock_models();
  const FloatingBaseModel m = build_floating_base_model(*models);
  FloatingBaseData d, r;
  std::mt19937_64 rng(41);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int mismatches = 0, compared = 0;
  for (int k = 0; k < 300; ++k) {
    Vec9 q, v;
    random_state(rng, q, v);
    fb_kinematics(m, d, q, v);
    ref_kinematics(m, r, q, v);
    for (int b = 0; b < kFloatBodies; ++b) {
      mismatches += bit_mismatches(d.origin[b], r.origin[b]) + bit_mismatches(d.com[b], r.com[b]) +
                    bit_mismatches(d.origin_vel[b], r.origin_vel[b]) + bit_mismatches(d.com_vel[b], r.com_vel[b]) +
                    !same_bits(d.phi[b], r.phi[b]) + !same_bits(d.omega[b], r.omega[b]);
      compared += 10;
    }
    const Mat9 M = fb_mass_matrix(m, d), Mr = ref_mass_matrix(m, r);
    const Vec9 bias = fb_bias(m, d), bias_r = ref_bias(m, r);
    mismatches += bit_mismatches(M, Mr) + bit_mismatches(bias, bias_r);
    compared += 81 + 9;
    // M + h B with the damping of one or two loaded points (as the contact plant adds it).
    Mat9 A = M;
    for (int f = 0; f < 2; ++f)
      if (k % 3 != f) {
        const int foot = m.foot[f];
        const Vec2 p = fb_point(d, foot, m.sole[f] + Vec2(u(rng) * 0.05, 0.0));
        Vec9 jx = Vec9::Zero(), jz = Vec9::Zero(), jx_r = Vec9::Zero(), jz_r = Vec9::Zero();
        fb_add_point_force(m, d, foot, p, Vec2(1.0, 0.3), jx);
        fb_add_point_force(m, d, foot, p, Vec2(-0.2, 1.0), jz);
        ref_add_point_force(m, r, foot, p, Vec2(1.0, 0.3), jx_r);
        ref_add_point_force(m, r, foot, p, Vec2(-0.2, 1.0), jz_r);
        mismatches += bit_mismatches(jx, jx_r) + bit_mismatches(jz, jz_r);
        compared += 18;
        A += 2e-4 * (4e3 * jz * jz.transpose() + 1.9e3 * jx * jx.transpose());
      }
    // The damping as the contact plant adds it (sliding points: no tangential part).
    Mat9 Bd = M, Bd_r = M;
    for (int f = 0; f < 2; ++f) {
      const int np = (k + f) % 3;   // 0, 1 or 2 loaded points on this foot
      Vec2 p[2];
      double cz[2], cx[2];
      for (int pt = 0; pt < np; ++pt) {
        p[pt] = fb_point(d, m.foot[f], m.sole[f] + Vec2(u(rng) * 0.1, 0.0));
        cz[pt] = (k + pt) % 5 == 1 ? 0.0 : 2e-4 * 4e3 * (1.0 + u(rng));
        cx[pt] = (k + pt) % 4 == 0 ? 0.0 : 2e-4 * 1.9e3;
        ref_add_point_damping(m, r, m.foot[f], p[pt], cz[pt], cx[pt], Bd_r);
      }
      fb_add_points_damping(m, d, m.foot[f], np, p, cz, cx, Bd);
    }
    mismatches += bit_mismatches(Bd, Bd_r);
    compared += 81;
    Mat9 H;
    const bool ok_r = ref_factor(m, A, H);
    ASSERT_EQ(fb_factor(m, A, d), ok_r);
    mismatches += bit_mismatches(d.factor, H);
    const Vec9 b = random9(rng, 10.0);
    mismatches += bit_mismatches(fb_solve(m, d, b), ref_solve(m, H, b));
    compared += 81 + 9;
  }
  std::printf("%d of %d values differ from the reference loops' in any bit\n", mismatches, compared);
  EXPECT_EQ(mismatches, 0);
  // A pivot that is not positive is still reported.
  Mat9 bad = Mat9::Identity();
  bad(3 + kRK, 3 + kRK) = -1.0;
  EXPECT_FALSE(fb_factor(m, bad, d));
}

// The contact plant forms M + h B in the factor's storage and factors it there
// (fb_mass_matrix_for_factor, fb_factor_in_place): only the entries fb_factor reads are
// written, the others keep what they held (here NaN), and the factor and the solves are
// those of fb_factor on the full M + h B to the bit.
TEST(FloatingBaseToTheBit, InPlaceFactorIsTheFullMatrixFactor) {
  auto models = stock_models();
  const FloatingBaseModel m = build_floating_base_model(*models);
  FloatingBaseData d, r;
  std::mt19937_64 rng(43);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int mismatches = 0, compared = 0;
  for (int k = 0; k < 200; ++k) {
    Vec9 q, v;
    random_state(rng, q, v);
    fb_kinematics(m, d, q, v);
    fb_kinematics(m, r, q, v);
    Mat9 full = fb_mass_matrix(m, r);
    d.factor.setConstant(std::numeric_limits<double>::quiet_NaN());
    fb_mass_matrix_for_factor(m, d);
    Mat9& inplace = d.factor;
    for (int i = 3; i < kFloatDof; ++i) {
      const double h = 2e-4 * (1.0 + u(rng));
      full(i, i) += h;
      inplace(i, i) += h;
    }
    for (int f = 0; f < 2; ++f) {
      const int np = (k + f) % 3;
      Vec2 p[2];
      double cz[2], cx[2];
      for (int pt = 0; pt < np; ++pt) {
        p[pt] = fb_point(d, m.foot[f], m.sole[f] + Vec2(u(rng) * 0.1, 0.0));
        cz[pt] = (k + pt) % 5 == 1 ? 0.0 : 2e-4 * 4e3 * (1.0 + u(rng));
        cx[pt] = (k + pt) % 4 == 0 ? 0.0 : 2e-4 * 1.9e3;
      }
      fb_add_points_damping(m, r, m.foot[f], np, p, cz, cx, full);
      fb_add_points_damping(m, d, m.foot[f], np, p, cz, cx, inplace);
    }
    const bool ok = fb_factor_in_place(m, d);
    const Mat9 H = d.factor;
    ASSERT_EQ(fb_factor(m, full, r), ok);
    for (int i = 0; i < kFloatDof; ++i) {   // the pattern: the diagonal and each row against the coordinates above
      mismatches += !same_bits(H(i, i), r.factor(i, i));
      ++compared;
      for (int a = 0; a < m.num_above[i]; ++a) {
        mismatches += !same_bits(H(i, m.above[i][a]), r.factor(i, m.above[i][a]));
        ++compared;
      }
    }
    const Vec9 b = random9(rng, 10.0);
    mismatches += bit_mismatches(fb_solve(m, d, b), fb_solve(m, r, b));
    compared += 9;
    EXPECT_TRUE(fb_solve(m, d, b).allFinite());
  }
  std::printf("%d of %d values differ from the full matrix's factor in any bit\n", mismatches, compared);
  EXPECT_EQ(mismatches, 0);
  d.factor = Mat9::Identity();
  d.factor(3 + kRK, 3 + kRK) = -1.0;
  EXPECT_FALSE(fb_factor_in_place(m, d));
}
