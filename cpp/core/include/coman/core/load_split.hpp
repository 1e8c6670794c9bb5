#pragma once
// The load split between the feet in double support: the foot-force difference control of
// Kajita, Morisawa, Miura, Nakaoka, Harada, Kaneko, Kanehiro and Yokoi 2010, "Biped walking
// stabilization based on linear inverted pendulum tracking", IROS (docs/daemon.md, "Walking").
// The difference of the feet's vertical forces, right minus left, is regulated to the
// planned split through a difference dz of the legs' vertical references (the right sole
// dz / 2 down, the left dz / 2 up, each relative to the pelvis):
//     dz' = gain (df_d - df) - dz / leak_time,      |dz| <= max_offset,
//     df = f_R - f_L,   df_d = (2 s_R - 1) (f_L + f_R),
// s_R the right foot's planned share, the lever rule of two supports for the planned ZMP p
// between the ankles,
//     s_R = clamp((p - x_L) / (x_R - x_L), 0, 1),
// so that at the end of a double support, with p at the new support foot, the foot that
// lifts next is unloaded before the plan lifts it.  Pure functions, no allocation.
#include <algorithm>
#include <cmath>

namespace coman {

struct LoadSplitGains {
  double gain = 0.0;          // m/(N s) of dz rate per N of force-difference error (0: off)
  double leak_time = 0.0;     // s, dz returns to 0 (0: no leak)
  double max_offset = 0.0;    // m, |dz|
  double min_spread = 0.05;   // m, ankles closer than this: the ZMP says nothing of the split
};

// The right foot's planned share of the load from the planned ZMP between the ankles (world
// x); `fallback` when the ankles are closer than min_spread (feet side by side).
inline double planned_right_share(double zmp, double x_left, double x_right, double fallback,
                                  double min_spread) {
  const double spread = x_right - x_left;
  if (!(std::abs(spread) >= min_spread)) return std::clamp(fallback, 0.0, 1.0);
  return std::clamp((zmp - x_left) / spread, 0.0, 1.0);
}

// dz' of the law above for the measured vertical forces (N) and the right share; the caller
// integrates and bounds dz (it holds the offsets per leg).
inline double load_split_rate(const LoadSplitGains& g, double share_right, double f_left,
                              double f_right, double dz) {
  const double total = std::max(0.0, f_left) + std::max(0.0, f_right);
  const double df_d = (2.0 * share_right - 1.0) * total;
  const double df = std::max(0.0, f_right) - std::max(0.0, f_left);
  return g.gain * (df_d - df) - (g.leak_time > 0.0 ? dz / g.leak_time : 0.0);
}

}  // namespace coman
