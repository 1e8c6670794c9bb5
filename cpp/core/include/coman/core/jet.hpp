// Second-order time jets: a scalar together with its first and second time derivatives,
// propagated exactly by the chain rule.  Used to differentiate the link equation along a
// desired trajectory for the tracking feed-forward of eq. (C1) (theta_d, its rate and
// acceleration) without finite differences.
#pragma once

#include <cmath>

namespace coman {

struct Jet2 {
  double v = 0.0;   // value
  double d = 0.0;   // d/dt
  double dd = 0.0;  // d2/dt2

  Jet2() = default;
  constexpr Jet2(double value) : v(value) {}  // NOLINT: constants promote implicitly
  constexpr Jet2(double value, double d1, double d2) : v(value), d(d1), dd(d2) {}

  Jet2& operator+=(const Jet2& o) { v += o.v; d += o.d; dd += o.dd; return *this; }
  Jet2& operator-=(const Jet2& o) { v -= o.v; d -= o.d; dd -= o.dd; return *this; }
};

inline Jet2 operator+(Jet2 a, const Jet2& b) { return a += b; }
inline Jet2 operator-(Jet2 a, const Jet2& b) { return a -= b; }
inline Jet2 operator-(const Jet2& a) { return {-a.v, -a.d, -a.dd}; }
inline Jet2 operator*(const Jet2& a, const Jet2& b) {
  return {a.v * b.v, a.d * b.v + a.v * b.d, a.dd * b.v + 2.0 * a.d * b.d + a.v * b.dd};
}
inline Jet2 sin(const Jet2& a) {
  const double s = std::sin(a.v), c = std::cos(a.v);
  return {s, c * a.d, c * a.dd - s * a.d * a.d};
}
inline Jet2 cos(const Jet2& a) {
  const double s = std::sin(a.v), c = std::cos(a.v);
  return {c, -s * a.d, -s * a.dd - c * a.d * a.d};
}
// sin(a) and cos(a) from one sine and one cosine of the value (the same bits as the two
// functions above, which each take both).
inline void sin_cos(const Jet2& a, Jet2& sn, Jet2& cs) {
  const double s = std::sin(a.v), c = std::cos(a.v);
  sn = {s, c * a.d, c * a.dd - s * a.d * a.d};
  cs = {c, -s * a.d, -s * a.dd - c * a.d * a.d};
}
// k a for a constant k: the product with Jet2(k) without its terms in k's zero derivatives
// (k a.d + 0 a.v is k a.d; the two can differ only in the sign of an exact zero).
inline Jet2 scaled(double k, const Jet2& a) { return {k * a.v, k * a.d, k * a.dd}; }

}  // namespace coman
