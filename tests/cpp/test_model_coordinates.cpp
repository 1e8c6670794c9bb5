// The shortcuts of the per-tick kinematics (bench/count_instructions counts them): the
// drive -> model coordinates by S's index map, and the CoM / frame queries on kinematics
// already computed, each equal to the bit to the general form it replaces.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "coman/core/feedforward.hpp"
#include "coman/core/planar_dynamics.hpp"
#include "test_support.hpp"

using namespace coman;

namespace {

const FlexibleJointModel& model(Phase p) { return coman::test::stock_models()->model(p); }

// (S^T S)^-1 S^T x by the matrix products.
VecN matrix_form(const FlexibleJointModel& fm, const Vec6& x) {
  const VecN counts = fm.S.colwise().sum().transpose();
  return (fm.S.transpose() * x).cwiseQuotient(counts);
}

Vec6 random_drive_values(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Vec6 x;
  for (int i = 0; i < kNumDrives; ++i) x[i] = u(rng);   // unequal legs: DS averages them
  return x;
}

}  // namespace

TEST(ModelCoordinates, IndexMapEqualsTheMatrixFormOnEveryModel) {
  std::mt19937_64 rng(11);
  for (Phase p : {Phase::DS, Phase::LSS, Phase::RSS}) {
    const FlexibleJointModel& fm = model(p);
    ASSERT_TRUE(fm.S_is_selection) << phase_name(p);   // the shortcut is taken
    for (int k = 0; k < 200; ++k) {
      const Vec6 x = random_drive_values(rng);
      const VecN a = to_model_coordinates(fm, x), b = matrix_form(fm, x);
      ASSERT_EQ(a.size(), fm.nq());
      for (int j = 0; j < fm.nq(); ++j) ASSERT_EQ(a[j], b[j]) << phase_name(p) << " joint " << j;
      // A posture S maps onto: back exactly (single support: S is a permutation).
      if (p != Phase::DS) {
        const Vec6 back = drive_side(fm, a);
        for (int i = 0; i < kNumDrives; ++i) ASSERT_EQ(back[i], x[i]);
      }
    }
  }
}

TEST(ModelCoordinates, NonFiniteEntryReachesEveryJointAsTheMatrixFormDoes) {
  for (Phase p : {Phase::DS, Phase::LSS}) {
    Vec6 x = Vec6::Constant(0.1);
    x[1] = std::numeric_limits<double>::quiet_NaN();   // LK
    const VecN a = to_model_coordinates(model(p), x);
    for (int j = 0; j < a.size(); ++j) EXPECT_TRUE(std::isnan(a[j])) << phase_name(p) << " joint " << j;
  }
}

TEST(ModelCoordinates, AfterKinematicsQueriesEqualTheFullOnes) {
  std::mt19937_64 rng(5);
  for (Phase p : {Phase::DS, Phase::LSS, Phase::RSS}) {
    const FlexibleJointModel& fm = model(p);
    const PlanarModel& m = fm.rigid;
    PlanarData d(m), e(m);
    for (int k = 0; k < 50; ++k) {
      const VecN q = to_model_coordinates(fm, random_drive_values(rng));
      const VecN v = to_model_coordinates(fm, 3.0 * random_drive_values(rng));
      const Vec2 c = com_position(m, d, q), cv = com_velocity(m, d, q, v);
      forward_velocities(m, e, q, v);
      EXPECT_EQ(com_position_after_kinematics(m, e), c);
      EXPECT_EQ(com_velocity_after_velocities(m, e), cv);
      for (int f = 0; f < static_cast<int>(m.frames.size()); ++f)
        EXPECT_EQ(frame_position_after_kinematics(m, e, f), frame_position(m, d, q, f)) << m.frames[f].name;
    }
  }
}
