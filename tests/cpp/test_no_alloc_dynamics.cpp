// The dynamics routines the real-time loop calls must not touch the heap.  Global
// operator new is replaced to count allocations made while the routines run.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

#include "coman/core/flexible_joint.hpp"
#include "coman/core/planar_dynamics.hpp"
#include "test_support.hpp"

#include "alloc_counter.hpp"

using namespace coman;

namespace {

using coman::test::AllocCounter;

TEST(NoAllocation, CounterSeesAnAllocation) {
  // The instrument works: a std::vector allocation is counted.
  AllocCounter c;
  auto* v = new std::vector<double>(100);
  const long n = c.count();
  delete v;
  EXPECT_GE(n, 1);
}

TEST(NoAllocation, DynamicsRoutines) {
  auto models = coman::test::stock_models();
  for (Phase p : {Phase::DS, Phase::LSS, Phase::RSS}) {
    const FlexibleJointModel& fm = models->model(p);
    const PlanarModel& m = fm.rigid;
    PlanarData d(m);
    std::mt19937_64 rng(7);
    const VecN q = coman::test::random_q(m, rng), v = coman::test::random_v(m.nq, rng);
    const Vec6 th = fm.S * q, thd = Vec6::Zero(), V = Vec6::Constant(1.0);
    VecN qdd;
    Vec6 thdd;
    double sink = 0.0;
    AllocCounter c;
    for (int i = 0; i < 10; ++i) {
      sink += mass_matrix(m, d, q).sum();
      sink += gravity_torque(m, d, q).sum();
      sink += gravity_jacobian(m, d, q).sum();
      sink += coriolis_matrix(m, d, q, v).sum();
      sink += coriolis_times_velocity(m, d, q, v).sum();
      sink += potential_energy(m, d, q) + kinetic_energy(m, d, q, v);
      sink += com_position(m, d, q).sum() + com_velocity(m, d, q, v).sum();
      flexible_forward_dynamics(fm, d, q, v, th, thd, V, qdd, thdd);
      sink += qdd.sum() + thdd.sum();
      sink += flexible_energy(fm, d, q, v, th, thd);
    }
    EXPECT_EQ(c.count(), 0) << phase_name(p);
    EXPECT_TRUE(std::isfinite(sink));
  }
}

}  // namespace
