// walk.gain_blend's schedule (cpp/daemon/gain_blend.hpp): the weights of the neighbouring
// single supports' gains over a double support, and the blend of the gain sets.
#include <gtest/gtest.h>

#include "gain_blend.hpp"

using namespace coman;
using namespace coman::daemon;

namespace {

GainBlendPlan plan(double width, double t_in, double t_end, bool prev, bool next) {
  GainBlendPlan p;
  p.width = width;
  p.t_in = t_in;
  p.t_end = t_end;
  p.has_prev = prev;
  p.has_next = next;
  p.prev = Phase::LSS;
  p.next = Phase::RSS;
  return p;
}

}  // namespace

// A long double support: K_prev at its start, K_DS from t_in + W to t_end - W, K_next from
// t_end on, smoothsteps between (half way at the ramps' middles); never both at once.
TEST(GainBlend, WeightsRampFromThePreviousPhaseAndToTheNext) {
  const GainBlendPlan p = plan(0.05, 1.0, 1.4, true, true);
  EXPECT_DOUBLE_EQ(gain_blend_weights(p, 1.0).prev, 1.0);
  EXPECT_NEAR(gain_blend_weights(p, 1.025).prev, 0.5, 1e-12);
  EXPECT_DOUBLE_EQ(gain_blend_weights(p, 1.05).prev, 0.0);
  EXPECT_DOUBLE_EQ(gain_blend_weights(p, 1.2).prev + gain_blend_weights(p, 1.2).next, 0.0);
  EXPECT_NEAR(gain_blend_weights(p, 1.35).next, 0.0, 1e-12);
  EXPECT_NEAR(gain_blend_weights(p, 1.375).next, 0.5, 1e-12);
  EXPECT_DOUBLE_EQ(gain_blend_weights(p, 1.4).next, 1.0);
  EXPECT_DOUBLE_EQ(gain_blend_weights(p, 1.6).next, 1.0);   // a late switch: held
  for (double t = 0.9; t < 1.7; t += 0.001) {
    const GainBlendWeights w = gain_blend_weights(p, t);
    EXPECT_TRUE(w.prev == 0.0 || w.next == 0.0) << t;
    EXPECT_GE(w.prev, 0.0);
    EXPECT_LE(w.prev, 1.0);
    EXPECT_GE(w.next, 0.0);
    EXPECT_LE(w.next, 1.0);
  }
}

// A double support shorter than 2 W meets K_DS at its middle only; without a previous or next
// phase that side stays at K_DS; width 0 is off.
TEST(GainBlend, ShortDoubleSupportsMeetTheDsGainsAtTheirMiddleAndOffIsOff) {
  const GainBlendPlan p = plan(0.1, 0.0, 0.1, true, true);
  EXPECT_DOUBLE_EQ(gain_blend_weights(p, 0.0).prev, 1.0);
  EXPECT_DOUBLE_EQ(gain_blend_weights(p, 0.05).prev, 0.0);
  EXPECT_DOUBLE_EQ(gain_blend_weights(p, 0.05).next, 0.0);
  EXPECT_NEAR(gain_blend_weights(p, 0.025).prev, 0.5, 1e-12);
  EXPECT_NEAR(gain_blend_weights(p, 0.075).next, 0.5, 1e-12);
  EXPECT_DOUBLE_EQ(gain_blend_weights(p, 0.1).next, 1.0);
  const GainBlendPlan start = plan(0.1, 0.0, 0.5, false, true);   // a walk's first DS
  EXPECT_DOUBLE_EQ(gain_blend_weights(start, 0.0).prev, 0.0);
  const GainBlendPlan last = plan(0.1, 0.0, 0.5, true, false);    // the walk's last DS
  EXPECT_DOUBLE_EQ(gain_blend_weights(last, 0.45).next, 0.0);
  EXPECT_DOUBLE_EQ(gain_blend_weights(last, 0.2).prev, 0.0);
  const GainBlendPlan off = plan(0.0, 0.0, 0.5, true, true);
  EXPECT_DOUBLE_EQ(gain_blend_weights(off, 0.0).prev, 0.0);
  EXPECT_DOUBLE_EQ(gain_blend_weights(off, 0.5).next, 0.0);
}

// The blend is K_DS + w (K_side - K_DS) gain by gain: K_prev / K_next at weight 1.
TEST(GainBlend, BlendedGainsLieOnTheSegmentToTheSideWeighted) {
  PhaseGains ds, lss, rss;
  ds.K_m1 = Vec6::Constant(89.4);
  ds.K_m2 = Vec6::Constant(1.0);
  ds.K_j1 = Vec6::Constant(10.0);
  ds.K_j2 = Vec6::Constant(0.5);
  lss.K_m1 = Vec6::Constant(44.3);
  lss.K_m2 = Vec6::Constant(2.0);
  lss.K_j1 = Vec6::Constant(20.0);
  lss.K_j2 = Vec6::Constant(0.0);
  rss = lss;
  rss.K_m1[0] = 60.0;
  const PhaseGains a = blend_gains(ds, lss, rss, {1.0, 0.0});
  EXPECT_NEAR((a.K_m1 - lss.K_m1).norm() + (a.K_m2 - lss.K_m2).norm() + (a.K_j1 - lss.K_j1).norm() +
                  (a.K_j2 - lss.K_j2).norm(), 0.0, 1e-12);
  const PhaseGains b = blend_gains(ds, lss, rss, {0.0, 1.0});
  EXPECT_NEAR(b.K_m1[0], 60.0, 1e-12);
  const PhaseGains h = blend_gains(ds, lss, rss, {0.0, 0.5});
  EXPECT_NEAR(h.K_m1[1], 0.5 * (89.4 + 44.3), 1e-12);
  EXPECT_NEAR(h.K_j2[3], 0.25, 1e-12);
  const PhaseGains z = blend_gains(ds, lss, rss, {0.0, 0.0});
  EXPECT_EQ(z.K_m1, ds.K_m1);
}
