// Shared helpers for the C++ tests.
#pragma once

#include <random>
#include <string>

#include "coman/core/coman_models.hpp"
#include "coman/core/flexible_joint.hpp"

namespace coman::test {

inline std::string source_path(const std::string& rel) { return std::string(COMAN_SOURCE_DIR) + "/" + rel; }

inline std::shared_ptr<const ComanModels> stock_models() {
  static auto m = load_coman_models(source_path("config/coman.yaml"));
  return m;
}

// Uniform sample inside the joint-limit box.
inline VecN random_q(const PlanarModel& m, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  VecN q(m.nq);
  for (int i = 0; i < m.nq; ++i) q[i] = m.lower[i] + u(rng) * (m.upper[i] - m.lower[i]);
  return q;
}

inline VecN random_v(int n, std::mt19937_64& rng, double scale = 2.0) {
  std::uniform_real_distribution<double> u(-scale, scale);
  VecN v(n);
  for (int i = 0; i < n; ++i) v[i] = u(rng);
  return v;
}

}  // namespace coman::test

namespace coman::test {
// Drive-order values -> the model's link coordinates (mean of the legs in DS).
inline VecN to_model(const FlexibleJointModel& fm, const Vec6& x) {
  const VecN counts = fm.S.colwise().sum().transpose();
  return (fm.S.transpose() * x).cwiseQuotient(counts);
}
}  // namespace coman::test
