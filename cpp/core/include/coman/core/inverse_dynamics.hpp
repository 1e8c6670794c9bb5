// Planar recursive Newton-Euler inverse dynamics, templated on the scalar so the same code
// runs on doubles and on time jets (jet.hpp):
//   tau = M(q) a + C(q, v) v - tau_g(q)          (rigid part of eq. 1 / 3, no friction)
// Forward pass: angular rate/acceleration and point accelerations with gravity entered as
// an upward base acceleration; backward pass: subtree force moments about each joint.
// Allocation-free: fixed-capacity arrays only.
#pragma once

#include <array>
#include <cmath>

#include "coman/core/planar_model.hpp"

namespace coman {

template <class S>
struct Planar2 {
  S x{}, z{};
};

template <class S>
inline Planar2<S> operator+(const Planar2<S>& a, const Planar2<S>& b) { return {a.x + b.x, a.z + b.z}; }
template <class S>
inline Planar2<S> operator-(const Planar2<S>& a, const Planar2<S>& b) { return {a.x - b.x, a.z - b.z}; }
template <class S>
inline Planar2<S> scale(const S& k, const Planar2<S>& a) { return {k * a.x, k * a.z}; }
// E r: velocity of point r for a unit pitch rate about +y, (x, z) -> (z, -x).
template <class S>
inline Planar2<S> perp(const Planar2<S>& r) { return {r.z, -r.x}; }
template <class S>
inline S dot(const Planar2<S>& a, const Planar2<S>& b) { return a.x * b.x + a.z * b.z; }

inline void sin_cos(double a, double& sn, double& cs) {
  sn = std::sin(a);
  cs = std::cos(a);
}
inline double scaled(double k, double a) { return k * a; }

// Q, V, A, Out: indexable by [i] with i < model.nq, element type S.  One sine and cosine
// per body (its pose's rotation, reused by its CoM and its children's joints), and the
// model's constants (masses, inertias, joint signs, body vectors) multiplied as doubles
// (scaled): on doubles the same operations as without, on jets the same values up to the
// sign of an exact zero (tests/cpp/test_feedforward_to_the_bit.cpp keeps the plain form).
template <class S, class Q, class V, class A, class Out>
void inverse_dynamics(const PlanarModel& m, const Q& q, const V& v, const A& a, Out& tau) {
  std::array<S, kMaxBodies> phi, om, al, cs, sn;
  std::array<Planar2<S>, kMaxBodies> p, c, ap, f;
  std::array<S, kMaxBodies> n;
  const Planar2<S> base_acc{S(0.0), S(m.gravity)};   // gravity as an upward base acceleration
  auto rot = [&](int k, const Vec2& r) {   // R(phi_k) r
    return Planar2<S>{scaled(r[0], cs[k]) + scaled(r[1], sn[k]), scaled(r[1], cs[k]) - scaled(r[0], sn[k])};
  };
  auto kscale = [](double k, const Planar2<S>& x) { return Planar2<S>{scaled(k, x.x), scaled(k, x.z)}; };
  for (int i = 0; i < m.nq; ++i) {
    const PlanarBody& b = m.bodies[i];
    const double sg = b.sign;
    if (b.parent < 0) {
      phi[i] = scaled(sg, q[i]);
      om[i] = scaled(sg, v[i]);
      al[i] = scaled(sg, a[i]);
      p[i] = Planar2<S>{S(m.base_origin_world[0] + b.joint_in_parent[0]),
                        S(m.base_origin_world[1] + b.joint_in_parent[1])};
      ap[i] = base_acc;
    } else {
      const int pa = b.parent;
      // joint point: parent's joint point + R(phi_p) (joint_in_parent - parent's joint_in_body)
      p[i] = p[pa] + rot(pa, b.joint_in_parent - m.bodies[pa].joint_in_body);
      const Planar2<S> r = p[i] - p[pa];
      ap[i] = ap[pa] + scale(al[pa], perp(r)) - scale(om[pa] * om[pa], r);
      phi[i] = phi[pa] + scaled(sg, q[i]);
      om[i] = om[pa] + scaled(sg, v[i]);
      al[i] = al[pa] + scaled(sg, a[i]);
    }
    sin_cos(phi[i], sn[i], cs[i]);
    c[i] = p[i] + rot(i, b.com - b.joint_in_body);
    const Planar2<S> rc = c[i] - p[i];
    const Planar2<S> acc = ap[i] + scale(al[i], perp(rc)) - scale(om[i] * om[i], rc);
    f[i] = kscale(b.mass, acc);
    n[i] = scaled(b.inertia, al[i]) + dot(perp(c[i]), f[i]);   // moment about the world origin
  }
  for (int i = m.nq - 1; i >= 0; --i) {
    const int pa = m.bodies[i].parent;
    tau[i] = scaled(m.bodies[i].sign, n[i] - dot(perp(p[i]), f[i]));
    if (pa >= 0) {
      f[pa] = f[pa] + f[i];
      n[pa] = n[pa] + n[i];
    }
  }
}

}  // namespace coman
