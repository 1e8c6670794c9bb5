// The unactuated, undamped flexible-joint model (eqs. 1-4 with V = 0, D = N = 0) is
// conservative: its stored energy (link + motor kinetic, gravity, springs) must stay
// constant.  Integrated with classical RK4 at a fine step for 10 s.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <algorithm>
#include <cstdio>
#include <random>

#include "coman/core/flexible_joint.hpp"
#include "test_support.hpp"

using namespace coman;

namespace {

struct State {
  VecN q, v;
  Vec6 th, thd;
};

State deriv(const FlexibleJointModel& fm, PlanarData& d, const State& s) {
  State k;
  VecN qdd;
  Vec6 thdd;
  flexible_forward_dynamics(fm, d, s.q, s.v, s.th, s.thd, Vec6::Zero(), qdd, thdd);
  k.q = s.v;
  k.v = qdd;
  k.th = s.thd;
  k.thd = thdd;
  return k;
}

State axpy(const State& s, double h, const State& k) {
  return {s.q + h * k.q, s.v + h * k.v, s.th + h * k.th, s.thd + h * k.thd};
}

class Conservative : public ::testing::TestWithParam<Phase> {};

TEST_P(Conservative, EnergyConservedOverTenSeconds) {
  FlexibleJointModel fm = coman::test::stock_models()->model(GetParam());
  fm.D.setZero();
  fm.N.setZero();
  PlanarData d(fm.rigid);
  std::mt19937_64 rng(11);
  State s;
  // A moderate posture and deflection: springs wound up, links and motors moving.
  s.q = 0.3 * coman::test::random_q(fm.rigid, rng);
  s.v = coman::test::random_v(fm.nq(), rng, 0.5);
  s.th = fm.S * s.q + 0.05 * Vec6::Random();
  s.thd = 0.5 * Vec6::Random();
  const double e0 = flexible_energy(fm, d, s.q, s.v, s.th, s.thd);
  const double dt = 5e-5, T = 10.0;
  double max_rel = 0.0;
  const int steps = static_cast<int>(T / dt + 0.5);
  for (int i = 0; i < steps; ++i) {
    const State k1 = deriv(fm, d, s);
    const State k2 = deriv(fm, d, axpy(s, 0.5 * dt, k1));
    const State k3 = deriv(fm, d, axpy(s, 0.5 * dt, k2));
    const State k4 = deriv(fm, d, axpy(s, dt, k3));
    s.q += dt / 6 * (k1.q + 2 * k2.q + 2 * k3.q + k4.q);
    s.v += dt / 6 * (k1.v + 2 * k2.v + 2 * k3.v + k4.v);
    s.th += dt / 6 * (k1.th + 2 * k2.th + 2 * k3.th + k4.th);
    s.thd += dt / 6 * (k1.thd + 2 * k2.thd + 2 * k3.thd + k4.thd);
    if (i % 100 == 0 || i == steps - 1) {
      const double e = flexible_energy(fm, d, s.q, s.v, s.th, s.thd);
      max_rel = std::max(max_rel, std::abs(e - e0) / std::abs(e0));
    }
  }
  std::printf("[%s] E0 = %.6f J, max |E - E0| / |E0| over 10 s = %.3e\n", phase_name(GetParam()),
              e0, max_rel);
  EXPECT_LT(max_rel, 1e-6);
  // The motion is not trivial: the state travelled.
  EXPECT_GT((s.q - 0.3 * s.q).norm(), 0.0);
}

// The same system with its damping restored must lose energy: the check can fail.
TEST_P(Conservative, DampingDissipates) {
  const FlexibleJointModel& fm = coman::test::stock_models()->model(GetParam());
  PlanarData d(fm.rigid);
  std::mt19937_64 rng(12);
  State s;
  s.q = 0.3 * coman::test::random_q(fm.rigid, rng);
  s.v = coman::test::random_v(fm.nq(), rng, 0.5);
  s.th = fm.S * s.q;
  s.thd = Vec6::Zero();
  const double e0 = flexible_energy(fm, d, s.q, s.v, s.th, s.thd);
  const double dt = 5e-5;
  for (int i = 0; i < 4000; ++i) {
    const State k1 = deriv(fm, d, s);
    const State k2 = deriv(fm, d, axpy(s, 0.5 * dt, k1));
    const State k3 = deriv(fm, d, axpy(s, 0.5 * dt, k2));
    const State k4 = deriv(fm, d, axpy(s, dt, k3));
    s.q += dt / 6 * (k1.q + 2 * k2.q + 2 * k3.q + k4.q);
    s.v += dt / 6 * (k1.v + 2 * k2.v + 2 * k3.v + k4.v);
    s.th += dt / 6 * (k1.th + 2 * k2.th + 2 * k3.th + k4.th);
    s.thd += dt / 6 * (k1.thd + 2 * k2.thd + 2 * k3.thd + k4.thd);
  }
  EXPECT_LT(flexible_energy(fm, d, s.q, s.v, s.th, s.thd), e0 - 1e-3);
}

INSTANTIATE_TEST_SUITE_P(Phases, Conservative, ::testing::Values(Phase::DS, Phase::LSS, Phase::RSS),
                         [](const auto& info) { return std::string(phase_name(info.param)); });

}  // namespace

// The accelerations satisfy eqs. (1)-(4) themselves: the residuals
//   M qdd + N qd + C qd + S^T P (S q - theta) - tau_g   and   J thdd + D thd - P (S q - theta) - K_VT V
// vanish at random states and voltages, with M, C, tau_g from the separate closed forms
// (not the factor flexible_forward_dynamics solves with).
class EquationsOfMotion : public ::testing::TestWithParam<Phase> {};

TEST_P(EquationsOfMotion, AccelerationsSatisfyThem) {
  const FlexibleJointModel& fm = coman::test::stock_models()->model(GetParam());
  PlanarData d(fm.rigid), ref(fm.rigid);
  std::mt19937_64 rng(13);
  double worst_link = 0.0, worst_motor = 0.0;
  for (int k = 0; k < 200; ++k) {
    const VecN q = coman::test::random_q(fm.rigid, rng), v = coman::test::random_v(fm.nq(), rng);
    const Vec6 th = fm.S * q + 0.1 * Vec6::Random(), thd = Vec6::Random(), V = 24.0 * Vec6::Random();
    VecN qdd;
    Vec6 thdd;
    flexible_forward_dynamics(fm, d, q, v, th, thd, V, qdd, thdd);
    const Vec6 spring = fm.P.cwiseProduct(fm.S * q - th);
    const VecN link = mass_matrix(fm.rigid, ref, q) * qdd + fm.N.cwiseProduct(v) +
                      coriolis_times_velocity(fm.rigid, ref, q, v) + fm.S.transpose() * spring -
                      gravity_torque(fm.rigid, ref, q);
    const Vec6 motor = fm.J.cwiseProduct(thdd) + fm.D.cwiseProduct(thd) - spring - fm.KVT.cwiseProduct(V);
    worst_link = std::max(worst_link, link.cwiseAbs().maxCoeff() / (1.0 + spring.cwiseAbs().maxCoeff()));
    worst_motor = std::max(worst_motor, motor.cwiseAbs().maxCoeff() / (1.0 + spring.cwiseAbs().maxCoeff()));
  }
  std::printf("[%s] eq. (1)/(3) residual %.2e, eq. (2)/(4) residual %.2e (relative)\n",
              phase_name(GetParam()), worst_link, worst_motor);
  EXPECT_LT(worst_link, 1e-10);
  EXPECT_LT(worst_motor, 1e-10);
}

INSTANTIATE_TEST_SUITE_P(Phases, EquationsOfMotion, ::testing::Values(Phase::DS, Phase::LSS, Phase::RSS),
                         [](const auto& i) { return std::string(phase_name(i.param)); });

// SmallLdlt against Eigen's LLT on random SPD matrices of every size up to 6 (3 and 6 take
// the fixed-count loops, the others the run-time ones); a matrix that is not positive
// definite is flagged.
TEST(SmallLdlt, SolvesLikeEigenAndFlagsIndefiniteMatrices) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int n = 1; n <= kMaxDof; ++n) {
    for (int trial = 0; trial < 50; ++trial) {
      MatN B(n, n);
      VecN b(n);
      for (int i = 0; i < n; ++i) {
        b[i] = u(rng);
        for (int j = 0; j < n; ++j) B(i, j) = u(rng);
      }
      const MatN A = B * B.transpose() + 0.1 * MatN::Identity(n, n);
      SmallLdlt f;
      ASSERT_TRUE(f.compute(A).ok());
      EXPECT_EQ(f.size(), n);
      const VecN x = f.solve(b), ref = A.llt().solve(b);
      EXPECT_LT((x - ref).norm(), 1e-10 * (1.0 + ref.norm())) << "n = " << n;
    }
    MatN I = MatN::Identity(n, n);
    I(n - 1, n - 1) = -1.0;
    EXPECT_FALSE(SmallLdlt().compute(I).ok()) << "n = " << n;
  }
}
