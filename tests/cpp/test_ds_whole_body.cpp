// The whole-body double-support feed-forward (coman/core/ds_whole_body.hpp, issue 13): the
// DS law with the per-leg term and the whole-body term, at the load share of a single-support
// model, is that model's law exactly (the same gains), so the feed-forward meets the SS one at
// a switch; between, the share moves smoothly; and the term is independent of the legs' law.
#include <gtest/gtest.h>

#include "coman/core/controller.hpp"
#include "coman/core/ds_legs.hpp"
#include "coman/core/ds_whole_body.hpp"
#include "coman/core/gains.hpp"
#include "test_support.hpp"

using namespace coman;

namespace {

// Legs apart (the paper walk's DS has them up to 0.38 rad apart), moving, off their reference.
void legs_apart(JointReference& r, SensorFrame& s) {
  r.q << -0.39, 0.75, -0.36, -0.05, 0.40, -0.10;
  r.qd << 0.1, -0.2, 0.3, -0.1, 0.2, 0.05;
  r.qdd << 1.0, -2.0, 0.5, 0.3, -0.4, 0.2;
  r.q3 << 3.0, 1.0, -2.0, 0.5, 0.0, 1.0;
  r.q4 << -5.0, 2.0, 1.0, 0.0, 3.0, -1.0;
  s.q = r.q + Vec6(0.01, -0.02, 0.005, 0.015, -0.01, 0.02);
  s.qdot = r.qd + Vec6(0.1, 0.0, -0.1, 0.05, 0.2, 0.0);
  s.theta = s.q + Vec6(0.03, -0.02, 0.01, 0.02, 0.04, -0.01);
  s.theta_dot = s.qdot + Vec6(0.2, -0.1, 0.0, 0.1, 0.0, 0.3);
}

}  // namespace

TEST(DsWholeBody, AtASingleSupportShareTheDsLawIsThatSingleSupportLaw) {
  const auto models = test::stock_models();
  const GainSet gains = load_gains(test::source_path("config/gains.yaml"));
  JointReference r;
  SensorFrame s;
  legs_apart(r, s);
  for (ControllerType t : {ControllerType::A, ControllerType::B, ControllerType::C}) {
    for (unsigned terms : {kFfExact, kFfGravityOnly}) {
      const bool tracking = terms == kFfExact;
      const PhaseGains g = gains.get(Phase::DS, t);   // the same gains on both sides
      GravityCompensationController ds(models->ds, t, g, tracking, Saturation{});
      ControlOutput o;
      ds.compute(s, r, o);
      const Vec6 legs = ds_leg_correction(models->ds, ds.gains(), tracking, r, s);
      MotorReference wb, scratch;
      for (const auto& [share, ss_model] : {std::pair{0.0, &models->lss}, std::pair{1.0, &models->rss}}) {
        GravityCompensationController ss(*ss_model, t, g, tracking, Saturation{});
        ControlOutput os;
        ss.compute(s, r, os);
        whole_body_ds_reference(models->lss, models->rss, share, r, terms, scratch, wb);
        const Vec6 v = o.unsaturated + legs + ds_whole_body_correction(models->ds, ds.gains(), terms, o.motor, wb, r);
        EXPECT_LT((v - os.unsaturated).cwiseAbs().maxCoeff(), 1e-9)
            << controller_name(t) << (tracking ? " exact" : " gravity") << " share " << share;
        // ... while the paper's DS feed-forward differs from it by volts (the equal split).
        EXPECT_GT((o.unsaturated + legs - os.unsaturated).cwiseAbs().maxCoeff(), 0.5);
      }
    }
  }
}

TEST(DsWholeBody, TheBlendIsLinearInTheShareAndTheScheduleIsSmooth) {
  const auto models = test::stock_models();
  JointReference r;
  SensorFrame s;
  legs_apart(r, s);
  MotorReference l, rr, half, scratch;
  whole_body_ds_reference(models->lss, models->rss, 0.0, r, kFfExact, scratch, l);
  whole_body_ds_reference(models->lss, models->rss, 1.0, r, kFfExact, scratch, rr);
  whole_body_ds_reference(models->lss, models->rss, 0.5, r, kFfExact, scratch, half);
  EXPECT_LT((half.v_ff - 0.5 * (l.v_ff + rr.v_ff)).norm(), 1e-12);
  EXPECT_LT((half.theta - 0.5 * (l.theta + rr.theta)).norm(), 1e-12);
  // The support leg carries the robot: its knee and hip springs deflect more than the swing
  // leg's in each SS model, so the two ends differ.
  EXPECT_GT((l.theta - rr.theta).cwiseAbs().maxCoeff(), 1e-3);
  EXPECT_EQ(ds_right_share(0.0, 1.0, 2.0, 2.5, 1.9), 0.0);
  EXPECT_EQ(ds_right_share(0.0, 1.0, 2.0, 2.5, 2.6), 1.0);
  EXPECT_DOUBLE_EQ(ds_right_share(0.0, 1.0, 2.0, 2.5, 2.25), 0.5);
  EXPECT_DOUBLE_EQ(ds_right_share(1.0, 0.5, 2.0, 2.0, 2.0), 0.5);   // an empty interval: at its end
  // its rate is zero at both ends (smoothstep): the feed-forward leaves each switch smoothly
  const double h = 1e-6;
  EXPECT_LT(std::abs(ds_right_share(0.0, 1.0, 2.0, 2.5, 2.0 + h) / h), 1e-4);
  EXPECT_LT(std::abs((1.0 - ds_right_share(0.0, 1.0, 2.0, 2.5, 2.5 - h)) / h), 1e-4);
}

// The whole-body term replaces only the load part of the DS motor reference: with the paper's
// lumped law (no per-leg term) the motor reference stays on the legs' mean.
TEST(DsWholeBody, TheTermDoesNotMoveTheLumpedLawOffTheMeanOfTheLegs) {
  const auto models = test::stock_models();
  const GainSet gains = load_gains(test::source_path("config/gains.yaml"));
  JointReference r;
  SensorFrame s;
  legs_apart(r, s);
  GravityCompensationController ds(models->ds, ControllerType::A, gains.get(Phase::DS, ControllerType::A), true,
                                   Saturation{});
  ControlOutput o;
  ds.compute(s, r, o);
  MotorReference wb, scratch;
  whole_body_ds_reference(models->lss, models->rss, 0.3, r, kFfExact, scratch, wb);
  // The correction is K_m1 times the deflection's change plus V_mff's: the lumped law with it
  // references S q_mean + the whole-body deflection, and that deflection is the SS blend's.
  const Vec6 dv = ds_whole_body_correction(models->ds, ds.gains(), kFfExact, o.motor, wb, r);
  const Vec6 defl_wb = wb.theta - r.q, defl_ds = o.motor.theta - models->ds.S * o.motor.q_link;
  const Vec6 rate_wb = wb.theta_dot - r.qd, rate_ds = o.motor.theta_dot - models->ds.S * to_model_coordinates(models->ds, r.qd);
  const Vec6 mdev = (models->ds.J.cwiseProduct(leg_deviation(r.qdd)) + models->ds.D.cwiseProduct(leg_deviation(r.qd)))
                        .cwiseQuotient(models->ds.KVT);
  const Vec6 expect = ds.gains().K_m1.cwiseProduct(defl_wb - defl_ds) + ds.gains().K_m2.cwiseProduct(rate_wb - rate_ds) +
                      (wb.v_ff - o.motor.v_ff - mdev);
  EXPECT_LT((dv - expect).cwiseAbs().maxCoeff(), 1e-9);
}
