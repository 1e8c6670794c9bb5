#include "coman/core/gravity_bound.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <random>
#include <vector>

#include "coman/core/planar_dynamics.hpp"

namespace coman {

namespace {

double norm_at(const PlanarModel& m, PlanarData& d, const VecN& q) {
  Eigen::SelfAdjointEigenSolver<MatN> es(gravity_jacobian(m, d, q), Eigen::EigenvaluesOnly);
  return es.eigenvalues().cwiseAbs().maxCoeff();
}

}  // namespace

double gravity_jacobian_norm(const PlanarModel& model, const VecN& q) {
  PlanarData d(model);
  return norm_at(model, d, q);
}

GravityBound gravity_hessian_bound(const PlanarModel& m, const GravityBoundOptions& opt) {
  PlanarData d(m);
  const int n = m.nq;
  GravityBound out;
  std::vector<std::pair<double, VecN>> cand;
  auto eval = [&](const VecN& q) {
    ++out.evaluations;
    return norm_at(m, d, q);
  };
  // Corners of the box and its centre.
  for (unsigned mask = 0; mask < (1u << n); ++mask) {
    VecN q(n);
    for (int i = 0; i < n; ++i) q[i] = (mask >> i) & 1u ? m.upper[i] : m.lower[i];
    cand.emplace_back(eval(q), q);
  }
  const VecN centre = 0.5 * (m.lower + m.upper);
  cand.emplace_back(eval(centre), centre);
  std::mt19937_64 rng(opt.seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int s = 0; s < opt.random_starts; ++s) {
    VecN q(n);
    for (int i = 0; i < n; ++i) q[i] = m.lower[i] + u(rng) * (m.upper[i] - m.lower[i]);
    cand.emplace_back(eval(q), q);
  }
  std::sort(cand.begin(), cand.end(),
            [](const auto& a, const auto& b) { return a.first > b.first; });
  const int k = std::min<int>(opt.refine, static_cast<int>(cand.size()));
  out.alpha = -1.0;
  for (int c = 0; c < k; ++c) {
    VecN q = cand[c].second;
    double f = cand[c].first;
    // Bounded compass search: try +-h on each coordinate, halve h when nothing improves.
    double h = 0.25 * (m.upper - m.lower).maxCoeff();
    while (h > opt.step_tol) {
      bool improved = false;
      for (int i = 0; i < n; ++i) {
        for (double dir : {1.0, -1.0}) {
          VecN t = q;
          t[i] = std::clamp(q[i] + dir * h, m.lower[i], m.upper[i]);
          if (t[i] == q[i]) continue;
          const double ft = eval(t);
          if (ft > f) {
            f = ft;
            q = t;
            improved = true;
          }
        }
      }
      if (!improved) h *= 0.5;
    }
    if (f > out.alpha) {
      out.alpha = f;
      out.q_at_max = q;
    }
  }
  return out;
}

}  // namespace coman
