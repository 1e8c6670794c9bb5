// Plant::step() (and what a real-time loop calls around it: sensors(), truth(), a policy,
// save/restore, set_phase) must not touch the heap.  Global operator new is replaced and,
// on glibc, the malloc family wrapped (Eigen's dynamic storage calls malloc directly).
#include <gtest/gtest.h>

#include "alloc_counter.hpp"
#include "sim_test_support.hpp"

using namespace coman;
using namespace coman::sim;

namespace {

using coman::test::AllocCounter;

__attribute__((noinline)) void allocate_something() {
  auto* v = new std::vector<double>(100);
  delete v;
}

TEST(SimNoAllocation, CounterSeesAnAllocation) {
  AllocCounter c;
  allocate_something();
  EXPECT_GE(c.stop(), 1);
}

TEST(SimNoAllocation, StepAndTheCallsAroundIt) {
  auto models = coman::test::stock_models();
  for (const std::string k : {"reduced", "contact", "mujoco"}) {
    for (Integrator integ : {Integrator::Default, Integrator::RK4}) {
      if (k == "mujoco" && integ == Integrator::RK4) continue;   // MuJoCo's own integrator only
      PlantOptions o;
      o.integrator = integ;
      o.sensors.noise = true;
      o.sensors.quantise = true;
      o.sensors.delay_one_tick = true;
      auto p = make_plant(k, models, o);
      BaselineMotorPd pd(models);
      pd.add_setpoint(0.05, coman::test::fig2_setpoint());
      Push push;
      push.magnitude = 10.0;
      push.start = 0.02;
      push.duration = 0.05;
      p->add_push(push);
      Vec6 V;
      double sink = 0.0;
      PlantState saved;
      AllocCounter c;
      for (int i = 0; i < 100; ++i) {
        pd.compute(p->sensors(), p->time(), V);
        p->step(V);
        // (cop_x is NaN while no foot is loaded: the MuJoCo robot's heels bounce off for a
        // few ms after this violent step from straight legs.)
        const double cop = p->truth().cop_x;
        sink += p->sensors().ft_left[2] + (std::isfinite(cop) ? cop : 0.0) + p->energy();
        if (i == 30) saved = p->save();
        if (k == "reduced" && i == 40) p->set_phase(Phase::LSS);
        if (k == "reduced" && i == 60) p->set_phase(Phase::DS);
        if (i == 70) p->perturb_velocity(Vec6::Constant(0.01));
      }
      p->restore(saved);
      p->step(V);
      const long n = c.stop();
      EXPECT_EQ(n, 0) << k << " " << integrator_name(integ);
      EXPECT_TRUE(std::isfinite(sink));
    }
  }
}

}  // namespace
