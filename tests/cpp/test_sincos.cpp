// The contact plant's inline sin/cos (coman/sim/sincos.hpp) against long-double libm
// (x87 extended precision: 11 more bits than a double) and against libm's double
// functions: under one ulp from the extended-precision values everywhere, on a grid over
// [-100, 100] rad, random angles, the reduction's boundaries and the fall-back cases.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include "coman/sim/sincos.hpp"

using coman::sim::fast_sincos;

namespace {

// |a - exact| in units of the last place of the double nearest exact.
double ulp_error(double a, long double exact) {
  const double e = static_cast<double>(exact);
  const double ulp = std::nextafter(std::fabs(e), std::numeric_limits<double>::infinity()) - std::fabs(e);
  return static_cast<double>(std::fabs(static_cast<long double>(a) - exact) / ulp);
}

std::vector<double> angles() {
  std::vector<double> x;
  for (int i = -200000; i <= 200000; ++i) x.push_back(i * 5e-4);   // [-100, 100]
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-3.5, 3.5), w(-100.0, 100.0);
  for (int i = 0; i < 200000; ++i) x.push_back(u(rng));
  for (int i = 0; i < 50000; ++i) x.push_back(w(rng));
  const double pio4 = 0.785398163397448279, pio2 = 1.57079632679489661923;
  for (int k = -63; k <= 63; ++k)   // the reduction's boundaries and its fall-back near k pi/2
    for (double d : {-1e-5, -1e-6, -1e-7, -1e-12, 0.0, 1e-12, 1e-7, 1e-6, 1e-5}) {
      x.push_back(k * pio2 + d);
      x.push_back(k * pio2 + pio4 + d);
      x.push_back(std::nextafter(k * pio2 + pio4, 0.0));
    }
  for (double v : {1e-300, 1e-20, 1e-8, 0.1, 99.999, 100.0, 100.001, 1e3, 1e6, 1e22}) {
    x.push_back(v);
    x.push_back(-v);
  }
  return x;
}

}  // namespace

TEST(FastSinCos, UnderOneUlpOfTheExtendedPrecisionValues) {
  double worst_s = 0.0, worst_c = 0.0, libm_s = 0.0, libm_c = 0.0;
  long same = 0, n = 0;
  for (double x : angles()) {
    double s, c;
    fast_sincos(x, s, c);
    const long double xs = sinl(static_cast<long double>(x)), xc = cosl(static_cast<long double>(x));
    worst_s = std::max(worst_s, ulp_error(s, xs));
    worst_c = std::max(worst_c, ulp_error(c, xc));
    libm_s = std::max(libm_s, ulp_error(std::sin(x), xs));
    libm_c = std::max(libm_c, ulp_error(std::cos(x), xc));
    same += (s == std::sin(x)) + (c == std::cos(x));
    n += 2;
  }
  std::printf("%ld values: worst error sin %.3f ulp, cos %.3f ulp (libm %.3f, %.3f); %.2f %% equal to libm's\n", n,
              worst_s, worst_c, libm_s, libm_c, 100.0 * same / n);
  EXPECT_LT(worst_s, 1.0);
  EXPECT_LT(worst_c, 1.0);
}

TEST(FastSinCos, ZerosAndNonFiniteAsLibm) {
  double s, c;
  fast_sincos(0.0, s, c);
  EXPECT_EQ(s, 0.0);
  EXPECT_FALSE(std::signbit(s));
  EXPECT_EQ(c, 1.0);
  fast_sincos(-0.0, s, c);
  EXPECT_TRUE(std::signbit(s));
  EXPECT_EQ(c, 1.0);
  for (double x : {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity(),
                   -std::numeric_limits<double>::infinity()}) {
    fast_sincos(x, s, c);
    EXPECT_TRUE(std::isnan(s)) << x;
    EXPECT_TRUE(std::isnan(c)) << x;
  }
}
