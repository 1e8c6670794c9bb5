// The daemon's CoP estimate (coman_core cop.hpp) from the simulated FT sensors equals the
// simulated robot's true CoP: standing, rocked by a push, and in single support; and the
// switching-condition margin of eqs. (24)-(27).
#include <gtest/gtest.h>

#include "coman/core/cop.hpp"
#include "coman/core/feedforward.hpp"
#include "coman/sim/plant_registry.hpp"
#include "test_support.hpp"

using namespace coman;

namespace {

TEST(CopEstimate, MatchesTheContactPlantsTrueCop) {
  auto models = coman::test::stock_models();
  auto plant = sim::make_plant("contact", models);
  plant->reset(sim::InitialState{});
  sim::Push p;
  p.magnitude = 20.0;
  p.start = 0.2;
  p.duration = 0.1;
  plant->add_push(p);
  const FlexibleJointModel& ds = models->ds;
  PlanarData d(ds.rigid);
  int compared = 0;
  double worst = 0.0, travel_min = 1.0, travel_max = -1.0;
  for (int k = 0; k < 1500; ++k) {
    // Hold the motors where they are: the robot rocks on its feet after the push.
    plant->step(Vec6::Zero());   // 0 V: back-EMF damping only; the robot sags and rocks
    const auto& tr = plant->truth();
    if (plant->fallen() || !std::isfinite(tr.cop_x)) continue;
    const CopEstimate c = estimate_cop(ds, d, plant->sensors(), to_model_coordinates(ds, plant->sensors().q));
    if (!c.valid) continue;
    // The plant's world has its origin under the left ankle at reset, as the DS model's.
    worst = std::max(worst, std::abs(c.x - tr.cop_x));
    travel_min = std::min(travel_min, tr.cop_x);
    travel_max = std::max(travel_max, tr.cop_x);
    ++compared;
  }
  EXPECT_GT(compared, 200);
  EXPECT_GT(travel_max - travel_min, 0.005);   // the CoP really moved
  EXPECT_LT(worst, 2e-3);                       // feet stay nearly flat: model pose ~ plant pose
}

TEST(CopEstimate, ReducedPlantSingleSupportIsExact) {
  auto models = coman::test::stock_models();
  auto plant = sim::make_plant("reduced", models);
  sim::InitialState s;
  s.phase = Phase::LSS;
  s.q << -0.05, 0.3, -0.2, -0.3, 0.4, -0.1;
  plant->reset(s);
  PlanarData d(models->lss.rigid);
  for (int k = 0; k < 200; ++k) {
    plant->step(Vec6::Constant(0.5));
    const CopEstimate c = estimate_cop(models->lss, d, plant->sensors(),
                                       to_model_coordinates(models->lss, plant->sensors().q));
    ASSERT_TRUE(c.valid);
    EXPECT_FALSE(c.right_loaded);
    EXPECT_NEAR(c.x, plant->truth().cop_x, 1e-9);
  }
}

TEST(SwitchingCondition, MarginOfEq27) {
  SwitchingCondition sc;
  sc.alpha_cop = 0.5;
  const double eps = SwitchingCondition::edge_distance(0.01, -0.05, 0.09);
  EXPECT_DOUBLE_EQ(eps, 0.06);                            // eq. (24): nearer edge, the heel
  EXPECT_GT(sc.margin(eps, 0.1, 0.05), 0.0);              // 0.05 * 0.1 < 0.5 * 0.06
  EXPECT_LT(sc.margin(eps, 1.0, 0.05), 0.0);              // a fast CoP violates eq. (27)
  EXPECT_LT(SwitchingCondition::edge_distance(0.1, -0.05, 0.09), 0.0);   // outside the polygon
}

}  // namespace
