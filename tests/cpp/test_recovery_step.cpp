// The recovery step's plan (cpp/daemon/recovery_step.hpp): the reference starts at the
// standing setpoint, ends with the feet the planned length apart and both soles flat, lifts
// the swing foot in between, and the length follows the LIP capture point at touchdown.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "coman/core/feedforward.hpp"
#include "coman/core/planar_dynamics.hpp"
#include "recovery_step.hpp"
#include "test_support.hpp"

using namespace coman;
using namespace coman::daemon;

namespace {
// The trigger of the tests below: 20 mm beyond the edge, the CoP pinned there for 0.1 s.
RecoveryStepConfig pinned_trigger() {
  RecoveryStepConfig c;
  c.enabled = true;
  c.trigger_margin = -0.02;
  c.pin_time = 0.1;
  return c;
}
}  // namespace

// The trigger with step_pin_time: the capture point beyond the edge steps only once the
// measured CoP has sat on that edge for pin_time (a short shove's foot rolls briefly and in-place
// balance recovers it); a bounce off the edge shorter than EdgePin::kGap keeps the count, a
// longer one restarts it.
TEST(RecoveryStep, TriggersOnlyWithTheCopPinnedOnThatEdge) {
  const auto models = test::stock_models();
  RecoveryStep st(pinned_trigger(), models->lss, models->rss);
  EXPECT_FALSE(st.wanted(0.08, -0.05, 0.09, 0.099, 0.0));
  EXPECT_TRUE(st.wanted(0.08, -0.05, 0.09, 0.1, 0.0));
  EXPECT_FALSE(st.wanted(0.06, -0.05, 0.09, 1.0, 0.0));    // the capture point inside: no step
  EXPECT_FALSE(st.wanted(0.08, -0.05, 0.09, 0.0, 1.0));    // pinned on the other edge
  EXPECT_TRUE(st.wanted(-0.04, -0.05, 0.09, 0.0, 0.1));    // backward
  EdgePin pin;
  const double dt = 1e-3;
  for (int i = 0; i < 60; ++i) pin.update(true, dt);
  for (int i = 0; i < 15; ++i) pin.update(false, dt);       // a 15 ms bounce
  for (int i = 0; i < 40; ++i) pin.update(true, dt);
  EXPECT_NEAR(pin.on_s, 0.1, 1e-9);
  for (int i = 0; i < 25; ++i) pin.update(false, dt);       // off for 25 ms: over
  EXPECT_EQ(pin.on_s, 0.0);
  pin.update(true, dt);
  EXPECT_NEAR(pin.on_s, dt, 1e-12);
}

// The pin keeps the largest capture point of its stretch on the edge: the flat-foot estimate
// reads low once the foot rolls (controller C, 0.4 m/s: it peaks as the CoP reaches the toe,
// then falls back inside the sole while the robot tips over), and the trigger takes the peak.
TEST(RecoveryStep, ThePinKeepsThePeakCapturePointOfItsStretch) {
  const auto models = test::stock_models();
  RecoveryStep st(pinned_trigger(), models->lss, models->rss);
  EdgePin pin;
  const double dt = 1e-3;
  pin.update(false, dt, 0.2);
  EXPECT_EQ(pin.peak, EdgePin::kNone);                      // not on the edge: no peak
  pin.update(true, dt, 0.086);                              // the foot still flat: the estimate is right
  for (int i = 0; i < 99; ++i) pin.update(true, dt, 0.05);  // rolled: it reads 50 mm
  EXPECT_DOUBLE_EQ(pin.peak, 0.086);
  EXPECT_FALSE(st.wanted(0.05, 0.05, -0.05, 0.09, pin.on_s, 0.0));        // the current value: no step
  EXPECT_TRUE(st.wanted(std::max(0.05, pin.peak), 0.05, -0.05, 0.09, pin.on_s, 0.0));
  for (int i = 0; i < 25; ++i) pin.update(false, dt, 0.05);   // off the edge: the stretch is over
  EXPECT_EQ(pin.peak, EdgePin::kNone);
  pin.update(true, dt, 0.03);
  EXPECT_DOUBLE_EQ(pin.peak, 0.03);                          // a new stretch starts from its own value
}

// step_max_rate: the swing is stretched so that no drive's reference rate exceeds it (the
// drives saturate at 24 V otherwise); off, the configured time is kept.
TEST(RecoveryStep, TheSwingIsStretchedToTheDrivesRateBound) {
  const auto models = test::stock_models();
  RecoveryStepConfig c;
  c.enabled = true;
  c.time = 0.3;
  c.min_length = 0.18;
  c.max_length = 0.2;
  RecoveryStep st(c, models->lss, models->rss);
  Vec6 q0;
  q0 << 0.02, -0.03, 0.01, 0.01, -0.03, 0.02;
  const auto peak_rate = [&](const RecoveryStep& s) {
    double m = 0.0;
    JointReference r;
    for (int i = 1; i < 300; ++i) {
      s.reference(s.time() * i / 300.0, r);
      m = std::max(m, r.qd.cwiseAbs().maxCoeff());
    }
    return m;
  };
  st.plan(q0, 0.1, 0.09, 4.5);
  EXPECT_DOUBLE_EQ(st.time(), 0.3);
  const double fast = peak_rate(st);
  c.max_rate = 0.5 * fast;
  RecoveryStep slow(c, models->lss, models->rss);
  slow.plan(q0, 0.1, 0.09, 4.5);
  EXPECT_GT(slow.time(), 0.3);
  EXPECT_LE(peak_rate(slow), 1.02 * c.max_rate);
  EXPECT_GT(peak_rate(slow), 0.9 * c.max_rate);   // not stretched more than it takes
}

TEST(RecoveryStep, StartsAtTheSetpointAndLandsTheFootWhereTheCapturePointWillBe) {
  const auto models = test::stock_models();
  RecoveryStepConfig c;
  c.enabled = true;
  c.time = 0.3;
  c.max_length = 0.25;
  c.min_length = 0.05;
  c.trigger_margin = 0.005;
  RecoveryStep st(c, models->lss, models->rss);
  EXPECT_TRUE(st.wanted(0.096, -0.05, 0.09));
  EXPECT_FALSE(st.wanted(0.09, -0.05, 0.09));
  const double omega = 5.25, xi = 0.0966, p = 0.09;
  st.plan(Vec6::Zero(), xi, p, omega);
  const double xi_td = p + (xi - p) * std::exp(omega * c.time);
  EXPECT_NEAR(st.length(), xi_td, 1e-12);
  JointReference r;
  // Touchdown where planned: the settling keeps the feet where they are.
  st.reference(c.time, r);
  EXPECT_NEAR(st.land(r.q), xi_td, 1e-6);
  st.plan(Vec6::Zero(), xi, p, omega);
  st.reference(0.0, r);
  EXPECT_LT(r.q.cwiseAbs().maxCoeff(), 1e-9);   // no step of the reference at the start
  st.reference(c.time, r);
  EXPECT_NEAR(st.swing_sole_x(r.q), st.length(), 1e-6);
  // Soles flat: each leg's ankle + knee + hip = 0 (trunk upright, trajectory.py Kinematics.leg).
  EXPECT_NEAR(r.q[0] + r.q[1] + r.q[2], 0.0, 1e-9);
  EXPECT_NEAR(r.q[5] + r.q[4] + r.q[3], 0.0, 1e-9);
  // A third into the swing the swing sole is lifted by the configured height (the early lift).
  st.reference(c.time / 3.0, r);
  PlanarData d(models->lss.rigid);
  const Vec2 sole = frame_position(models->lss.rigid, d, to_model_coordinates(models->lss, r.q),
                                   models->lss.swing_sole_frame);
  EXPECT_NEAR(sole[1], c.height, 1e-6);
  EXPECT_GT(r.qd.cwiseAbs().maxCoeff(), 0.1);   // the rates are filled
  // A capture point behind the heel steps back, at least min_length.
  st.plan(Vec6::Zero(), -0.06, -0.05, omega);
  EXPECT_LE(st.length(), -c.min_length);
}

// step_knee_lift: the swing foot's lift made by the swing knee (k_lift sin^2(pi s) beyond the
// ground-level leg's knee) instead of a lift in z.  From the nearly straight standing legs a lift
// in z asks the knee for a rate that grows as the leg's slack shrinks (dz = l k^2 / 4), so under
// the same rate bound the knee-lift swing is shorter; the sole still clears the ground in the
// swing and lands on it, flat, where planned.
TEST(RecoveryStep, TheKneeLiftSwingIsShorterUnderTheRateBoundAndClearsTheGround) {
  const auto models = test::stock_models();
  RecoveryStepConfig c;
  c.enabled = true;
  c.time = 0.2;
  c.min_length = 0.18;
  c.max_length = 0.2;
  c.height = 0.03;
  c.max_rate = 5.0;
  Vec6 q0;
  q0 << -0.03, -0.03, -0.25, -0.25, -0.03, -0.03;   // the trunk pitched by the hip strategy
  RecoveryStep z_lift(c, models->lss, models->rss);
  z_lift.plan(q0, 0.1, 0.09, 5.26);
  c.knee_lift = 0.6;
  RecoveryStep knee(c, models->lss, models->rss);
  knee.plan(q0, 0.1, 0.09, 5.26);
  EXPECT_LT(knee.time(), 0.8 * z_lift.time());
  PlanarData d(models->lss.rigid);
  const auto sole = [&](const Vec6& q) {
    return frame_position(models->lss.rigid, d, to_model_coordinates(models->lss, q), models->lss.swing_sole_frame);
  };
  JointReference r;
  double peak_rate = 0.0, lowest_mid = 1.0;
  for (int i = 1; i < 200; ++i) {
    const double s = i / 200.0;
    knee.reference(s * knee.time(), r);
    peak_rate = std::max(peak_rate, r.qd.cwiseAbs().maxCoeff());
    if (s > 0.2 && s < 0.8) lowest_mid = std::min(lowest_mid, sole(r.q)[1]);
  }
  EXPECT_LE(peak_rate, 1.02 * c.max_rate);
  EXPECT_GT(lowest_mid, 0.003);   // off the ground through the middle of the swing
  knee.reference(knee.time(), r);
  EXPECT_NEAR(sole(r.q)[1], 0.0, 1e-9);
  EXPECT_NEAR(knee.swing_sole_x(r.q), knee.length(), 1e-6);
  EXPECT_NEAR(r.q[5] + r.q[4] + r.q[3], 0.0, 1e-9);   // the swing sole flat
  // Half-way, where the knee is bent furthest, the sole is over 10 mm up.
  knee.reference(0.5 * knee.time(), r);
  const Vec2 s_mid = sole(r.q);
  EXPECT_GT(s_mid[1], 0.01);
}
