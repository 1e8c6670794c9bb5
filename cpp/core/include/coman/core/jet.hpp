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

}  // namespace coman
