// sin and cos of one angle together, inline, for the contact plant's kinematic passes
// (seven body pitches per pass, five passes per 1 ms tick: libm's sincos was the largest
// single cost of the walk tick, docs/performance.md).  The argument is reduced by pi/2
// (Cody-Waite, pi/2 as a 33-bit head and a 53-bit tail: exact head products for the
// |x| < 2^20 pi/2 this path takes) to r = y0 + y1 in [-pi/4, pi/4]; on that interval
// sin and cos are odd and even polynomials whose minimax coefficients are the published
// ones of fdlibm's kernels (Sun Microsystems 1993), evaluated here by Horner's rule, with
// the reduction's tail taken in to first order (sin(y0 + y1) = sin y0 + y1 cos y0, cos(y0 + y1)
// = cos y0 - y1 sin y0) and cos's leading 1 - y0^2/2 summed with its rounding error recovered
// (Dekker's Fast2Sum): under one ulp from the exact values (tests/cpp/test_sincos.cpp checks
// them against long-double libm on a grid and on random angles).  Angles far from [-100, 100]
// rad, close to a multiple of pi/2 where the reduction cancels, or not finite take libm's
// std::sin / std::cos.
#pragma once

#include <cmath>

namespace coman::sim {

namespace sincos_detail {

// sin(x + y) for |x| <= pi/4, |y| << ulp(x): x + x^3 P(x^2) + y (1 - x^2/2), the small
// terms summed first and added to x last.
inline double kernel_sin(double x, double y) {
  constexpr double S1 = -1.66666666666666324348e-01, S2 = 8.33333333332248946124e-03,
                   S3 = -1.98412698298579493134e-04, S4 = 2.75573137070700676789e-06,
                   S5 = -2.50507602534068634195e-08, S6 = 1.58969099521155010221e-10;
  if (std::fabs(x) < 0x1p-27) return x;   // x^3/6 under half an ulp of x (and -0 stays -0)
  const double z = x * x;
  const double p = S1 + z * (S2 + z * (S3 + z * (S4 + z * (S5 + z * S6))));
  return x + (x * z * p + y * (1.0 - 0.5 * z));
}

// cos(x + y) for |x| <= pi/4: (1 - x^2/2) + x^4 Q(x^2) - x y, the first difference as a
// rounded value a and its exact error e.
inline double kernel_cos(double x, double y) {
  constexpr double C1 = 4.16666666666666019037e-02, C2 = -1.38888888888741095749e-03,
                   C3 = 2.48015872894767294178e-05, C4 = -2.75573143513906633035e-07,
                   C5 = 2.08757232129817482790e-09, C6 = -1.13596475577881948265e-11;
  const double z = x * x, h = 0.5 * z;
  const double q = C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * C6))));
  const double a = 1.0 - h;
  const double e = (1.0 - a) - h;   // 1 - h = a + e exactly (1 >= h)
  return a + (e + (z * z * q - x * y));
}

}  // namespace sincos_detail

inline void fast_sincos(double x, double& s, double& c) {
  using namespace sincos_detail;
  constexpr double kPio4 = 0.785398163397448279;   // below pi/4: |x| <= it needs no reduction
  constexpr double kInvPio2 = 6.36619772367581382433e-01;
  constexpr double kPio2Head = 1.57079632673412561417e+00;   // 33 bits: fn * head exact
  constexpr double kPio2Tail = 6.07710050650619224932e-11;   // pi/2 - head
  const double ax = std::fabs(x);
  if (ax <= kPio4) {
    s = kernel_sin(x, 0.0);
    c = kernel_cos(x, 0.0);
    return;
  }
  if (!(ax <= 100.0)) {   // large or not finite
    s = std::sin(x);
    c = std::cos(x);
    return;
  }
  constexpr double kToInt = 6755399441055744.0;   // 1.5 * 2^52: adding it rounds to an integer
  const double fn = (x * kInvPio2 + kToInt) - kToInt;   // round to nearest (no SSE4.1 roundsd)
  const double r = x - fn * kPio2Head;   // exact
  const double w = fn * kPio2Tail;
  const double y0 = r - w;
  if (std::fabs(y0) < 1e-6) {   // near a multiple of pi/2: the two-term reduction cancels
    s = std::sin(x);
    c = std::cos(x);
    return;
  }
  const double y1 = (r - y0) - w;
  const double sr = kernel_sin(y0, y1), cr = kernel_cos(y0, y1);
  switch (static_cast<int>(fn) & 3) {
    case 0: s = sr, c = cr; break;
    case 1: s = cr, c = -sr; break;
    case 2: s = -sr, c = -cr; break;
    default: s = -cr, c = sr; break;
  }
}

}  // namespace coman::sim
