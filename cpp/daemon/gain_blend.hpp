// walk.gain_blend (issue 13; docs/controllers.md "Switching jumps", "The gain blend"): the
// double-support controller's gains blended with the single-support phases' next to it, so
// that the gain part of the raw switch jump, (K_to - K_from) e, is zero at every switch.
//
// With W = walk.gain_blend > 0, over a double support entered at t_in from single-support
// phase `prev` (none at a walk's start) and left into `next` by t_end (the next switch's
// t_d - early_window, as the whole-body load share; none when no switch follows) the DS law
// runs with K(t) = K_DS + a(t) (K_prev - K_DS) + b(t) (K_next - K_DS), per drive and per gain
// (K_m1, K_m2, K_j1, K_j2), where
//   a = 1 - smoothstep((t - t_in) / (a_end - t_in)),   a_end   = min(t_in + W, mid)
//   b = smoothstep((t - b_start) / (t_end - b_start)),  b_start = max(t_end - W, mid)
// and mid = (t_in + t_end) / 2: a double support shorter than 2 W reaches K_DS at its middle
// only.  At most one of a, b is non-zero, so K(t) always lies on a segment K_DS -> K_LSS or
// K_DS -> K_RSS (the set whose closed-loop eigenvalues python -m coman.gain_blend checks on
// the DS model).  At t_in K = K_prev, from t_end on K = K_next: the DS law's gains equal the
// single-support law's at both switches.  The blend lives in double support only; single
// support runs its own gains.  Nothing here allocates.
#pragma once

#include <limits>

#include "coman/core/controller.hpp"
#include "coman/core/flexible_joint.hpp"

namespace coman::daemon {

// Which side's gains a blend weight refers to: a single-support phase, or none.
struct GainBlendPlan {
  double width = 0.0;                                      // W, s (0: off)
  double t_in = 0.0;                                       // the double support's start, s
  double t_end = std::numeric_limits<double>::infinity();  // K_next reached (inf: no next)
  bool has_prev = false, has_next = false;
  Phase prev = Phase::LSS, next = Phase::LSS;
};

// The weights (a, b) of prev and next at time t (both 0 when the plan is off).
struct GainBlendWeights {
  double prev = 0.0, next = 0.0;
};
GainBlendWeights gain_blend_weights(const GainBlendPlan& p, double t);

// ds + w.prev (prev - ds) + w.next (next - ds), gain by gain.
PhaseGains blend_gains(const PhaseGains& ds, const PhaseGains& prev, const PhaseGains& next, const GainBlendWeights& w);

}  // namespace coman::daemon
