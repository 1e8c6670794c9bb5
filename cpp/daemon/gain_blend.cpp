#include "gain_blend.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "coman/core/smoothstep.hpp"

namespace coman::daemon {

GainBlendWeights gain_blend_weights(const GainBlendPlan& p, double t) {
  GainBlendWeights w;
  if (!(p.width > 0.0)) return w;
  const bool end_known = p.has_next && std::isfinite(p.t_end);
  const double mid = end_known ? 0.5 * (p.t_in + p.t_end) : std::numeric_limits<double>::infinity();
  if (p.has_prev) {
    const double a_end = std::min(p.t_in + p.width, mid);
    w.prev = a_end > p.t_in ? 1.0 - smoothstep((t - p.t_in) / (a_end - p.t_in)) : (t < p.t_in ? 1.0 : 0.0);
  }
  if (end_known) {
    const double b_start = std::max(p.t_end - p.width, mid);
    w.next = p.t_end > b_start ? smoothstep((t - b_start) / (p.t_end - b_start)) : (t >= p.t_end ? 1.0 : 0.0);
  }
  // The two ramps meet at mid at the earliest, where both are zero; a t_end before t_in
  // (a switch planned in the past) gives next alone.
  if (w.next > 0.0) w.prev = 0.0;
  return w;
}

PhaseGains blend_gains(const PhaseGains& ds, const PhaseGains& prev, const PhaseGains& next, const GainBlendWeights& w) {
  PhaseGains g = ds;
  if (w.prev > 0.0) {
    g.K_m1 += w.prev * (prev.K_m1 - ds.K_m1);
    g.K_m2 += w.prev * (prev.K_m2 - ds.K_m2);
    g.K_j1 += w.prev * (prev.K_j1 - ds.K_j1);
    g.K_j2 += w.prev * (prev.K_j2 - ds.K_j2);
  }
  if (w.next > 0.0) {
    g.K_m1 += w.next * (next.K_m1 - ds.K_m1);
    g.K_m2 += w.next * (next.K_m2 - ds.K_m2);
    g.K_j1 += w.next * (next.K_j1 - ds.K_j1);
    g.K_j2 += w.next * (next.K_j2 - ds.K_j2);
  }
  return g;
}

}  // namespace coman::daemon
