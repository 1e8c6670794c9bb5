// Shared helpers for the C++ tests.
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <random>
#include <string>

#include "coman/core/coman_models.hpp"
#include "coman/core/flexible_joint.hpp"

namespace coman::test {

inline std::string source_path(const std::string& rel) { return std::string(COMAN_SOURCE_DIR) + "/" + rel; }

// A scratch file path no other test process can share: ctest runs each test in its own process,
// two at a time, so a fixed name in the temporary directory is a race between tests (two walk
// tests once read each other's half-written trajectory file).
inline std::string scratch_path(const std::string& name) {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const std::string test = info ? std::string(info->test_suite_name()) + "." + info->name() : "none";
  return ::testing::TempDir() + "coman_" + std::to_string(::getpid()) + "_" + test + "_" + name;
}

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
