// alpha of eq. (6): sup over the joint-limit box of || d tau_g / dq ||_2, by a global
// search (corners, centre and seeded random starts, then bounded pattern-search
// refinement of the best candidates).  A lower bound that converges to the supremum;
// the test compares it with an independent optimiser.
#pragma once

#include <cstdint>

#include "coman/core/planar_model.hpp"

namespace coman {

struct GravityBoundOptions {
  int random_starts = 256;
  int refine = 16;               // best candidates refined locally
  std::uint64_t seed = 20180301;
  double step_tol = 1e-10;       // rad, pattern-search stopping step
};

struct GravityBound {
  double alpha = 0.0;
  VecN q_at_max;                 // where the supremum is attained
  long evaluations = 0;
};

// || d tau_g/dq (q) ||_2 (largest |eigenvalue| of the symmetric Jacobian).
double gravity_jacobian_norm(const PlanarModel& model, const VecN& q);

GravityBound gravity_hessian_bound(const PlanarModel& model,
                                   const GravityBoundOptions& options = {});

}  // namespace coman
