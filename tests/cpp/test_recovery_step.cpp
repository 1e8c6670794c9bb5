// The recovery step's plan (cpp/daemon/recovery_step.hpp): the reference starts at the
// standing setpoint, ends with the feet the planned length apart and both soles flat, lifts
// the swing foot in between, and the length follows the LIP capture point at touchdown.
#include <gtest/gtest.h>

#include <cmath>

#include "coman/core/feedforward.hpp"
#include "coman/core/planar_dynamics.hpp"
#include "recovery_step.hpp"
#include "test_support.hpp"

using namespace coman;
using namespace coman::daemon;

// The trigger with step_pin_time: the capture point beyond the edge steps only once the
// measured CoP has sat on that edge for pin_time (a short shove's foot rolls briefly and in-place
// balance recovers it); a bounce off the edge shorter than EdgePin::kGap keeps the count, a
// longer one restarts it.
TEST(RecoveryStep, TriggersOnlyWithTheCopPinnedOnThatEdge) {
  const auto models = test::stock_models();
  RecoveryStepConfig c;
  c.enabled = true;
  c.trigger_margin = -0.02;
  c.pin_time = 0.1;
  RecoveryStep st(c, models->lss, models->rss);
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
  // Mid-swing the swing sole is lifted by the configured height.
  st.reference(0.5 * c.time, r);
  PlanarData d(models->lss.rigid);
  const Vec2 sole = frame_position(models->lss.rigid, d, to_model_coordinates(models->lss, r.q),
                                   models->lss.swing_sole_frame);
  EXPECT_NEAR(sole[1], c.height, 1e-6);
  EXPECT_GT(r.qd.cwiseAbs().maxCoeff(), 0.1);   // the rates are filled
  // A capture point behind the heel steps back, at least min_length.
  st.plan(Vec6::Zero(), -0.06, -0.05, omega);
  EXPECT_LE(st.length(), -c.min_length);
}
